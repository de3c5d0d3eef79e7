// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// libFuzzer target: the super_resolve command line. The bytes are split at NUL characters into the
// arguments. The parser accepts them or refuses them with psr::Usage_error; what it accepts is a
// valid setting for the library (it never throws Invalid_parameter for it).

#include "psr/cli.h"

#include "psr/qsr.h"

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  std::vector<std::string> args(1);
  for(std::size_t i = 0; i < size; ++i)
    if(data[i] == 0)
      args.emplace_back();
    else
      args.back().push_back(static_cast<char>(data[i]));
  try
  {
    const psr::Tool_options t = psr::parse_arguments(args);
    if(t.help || t.version)
      return 0;
    // an output is required, but for --explain, which writes none
    if(t.input.empty() || (t.output.empty() && !t.explain) || t.input == t.output)
      std::abort();
    try
    {
      psr::check_options(t.qsr); // as CGAL::super_resolve_point_set() reads them
    }
    catch(const CGAL::Point_set_super_resolution::Invalid_parameter& e)
    {
      // the only setting the parser cannot see alone: sr below lr, refused by the library with its name
      if(e.parameter() != "number_of_super_resolution_bins")
        std::abort();
    }
  }
  catch(const psr::Usage_error&)
  {}
  return 0;
}
