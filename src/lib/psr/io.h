// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Point set files: .xyz (3 or 6 columns), .ply and .off in, .xyz and binary .ply out.

#ifndef PSR_IO_H
#define PSR_IO_H

#include "psr/points.h"

#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

namespace psr {

/// A file that cannot be read or written; the message is one line for the user.
class File_error : public std::runtime_error
{
public:
  explicit File_error(const std::string& what) : std::runtime_error(what) {}
};

struct Read_result
{
  Oriented_points points;
  bool has_normals = false;          ///< the file carried normals (not all zero)
  std::size_t skipped_lines = 0;     ///< unparsable lines of an .xyz file
  std::string first_skipped;         ///< the first of them and why ("line 3: 4 numbers (expected 3 or 6)")
  std::vector<std::string> warnings; ///< what the reader did that the user must know (one line each)
};

/// The message for a file `name` read as `r` that holds no point: why, when lines were skipped
/// ("'f.xyz' holds no point: its 12 data lines are unreadable (the first, line 1: 4 numbers (expected 3 or 6))").
std::string no_point_message(const Read_result& r, const std::string& name);

/// Reads a point set; throws File_error if the file is missing, a directory, or unreadable.
Read_result read_point_set(const std::string& path);

/// Reads a point set of format `ext` (".xyz", ".ply", ".off") from a stream; `path` names it in messages.
/// Throws File_error if it is not a valid point set of that format.
Read_result read_point_set(std::istream& in, const std::string& ext, const std::string& path);

/// Writes `points` with normals, .xyz (x y z nx ny nz) or binary .ply chosen by the extension. The file
/// is written under a temporary name and renamed, so it appears complete or not at all.
/// Throws File_error when it cannot be written.
void write_point_set(const std::string& path, const Oriented_points& points);

/// Throws File_error unless write_point_set() can write `path` (its format, its folder): creates and
/// removes the temporary file, so that a run does not fail on its output after minutes of work.
void check_writable(const std::string& path);

/// The temporary path write_point_set() uses for `path` (so that a signal handler can remove it).
std::string temporary_path(const std::string& path);

/// Lower-case extension with the dot, "" if none.
std::string extension(const std::string& path);

} // namespace psr

#endif
