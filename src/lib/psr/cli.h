// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The super_resolve tool's command line, parsed apart from main() so that tests and the fuzz target can
// call it.

#ifndef PSR_CLI_H
#define PSR_CLI_H

#include "psr/io.h"
#include "psr/qsr.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace psr {

/// A command line the tool refuses; the message is one line for the user.
struct Usage_error : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

struct Tool_options
{
  std::string input, output;
  /// multi-scan: the other scans, which lend their patches to the input's super-resolution (no registration)
  std::vector<std::string> other_inputs;
  Qsr_options qsr;
  std::string method = "qsr";
  bool remove_outliers = false;
  bool quiet = false;
  bool help = false;    ///< -h or --help: print `tool_usage` and stop
  bool version = false; ///< --version: print `tool_version` and stop
  bool explain = false; ///< --explain: print the parameters a run would choose, and why, and stop (no output)
};

extern const char* const tool_usage;
/// "super_resolve (Point_set_super_resolution) 0.1.0", the project's version
extern const char* const tool_version;

/// Parses the arguments (without the program name). Throws Usage_error for an unknown option, a missing
/// or malformed value, a missing input or output, an output that is not .xyz or .ply, or an output that
/// is the input file (the same path, or another name of the same file).
Tool_options parse_arguments(const std::vector<std::string>& args);

/// What the tool does to the points of a file before super-resolving them: drops points with non-finite
/// coordinates; estimates normals (jet fitting) and orients them (MST) when the file has none; orients
/// normals whose signs are not consistent (see orientation_conflict_fraction()), dropping zero or
/// non-finite ones; removes outliers if asked. Returns the messages to show the user, one line each
/// ("warning: " first for a warning). Throws File_error when no point is left or there are too few to
/// estimate normals; `name` names the input in messages.
std::vector<std::string> prepare_points(Read_result& in, bool remove_outliers, const std::string& name);

} // namespace psr

#endif
