// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// libFuzzer target: an .xyz file read, prepared as the tool does (non-finite points dropped, normals
// estimated or oriented) and super-resolved, on one thread at a small output size. The run gives points
// with finite coordinates and unit normals, or the input is refused with psr::File_error or one of the
// library's documented exceptions; anything else is a bug.

#include "psr/cli.h"
#include "psr/io.h"
#include "psr/qsr.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size), std::ios::binary);
  psr::Read_result r;
  try
  {
    r = psr::read_point_set(in, ".xyz", "fuzz input");
  }
  catch(const psr::File_error&)
  {
    return 0;
  }
  if(r.points.size() > 2000)
    return 0;
  try
  {
    psr::prepare_points(r, false, "fuzz input");
  }
  catch(const psr::File_error&)
  {
    return 0;
  }
  psr::Qsr_options o;
  o.threads = 1;
  o.output_count = 4 * r.points.size() + 1;
  try
  {
    const psr::Oriented_points out = psr::super_resolve(r.points, o);
    for(const psr::Oriented_point& p : out)
      if(!p.p.allFinite() || !(std::abs(p.n.norm() - 1) < 1e-6))
        std::abort();
  }
  catch(const CGAL::Point_set_super_resolution::Super_resolution_error&)
  {}
  return 0;
}
