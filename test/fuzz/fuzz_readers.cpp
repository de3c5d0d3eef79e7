// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// libFuzzer target: the point-set readers on arbitrary bytes, in the format PSR_FUZZ_FORMAT (".xyz",
// ".ply" or ".off"). A reader may accept the bytes or refuse them with psr::File_error; anything else
// (another exception, a crash, a sanitizer report, a hang) is a bug.

#include "psr/io.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#ifndef PSR_FUZZ_FORMAT
#error "define PSR_FUZZ_FORMAT"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size), std::ios::binary);
  try
  {
    const psr::Read_result r = psr::read_point_set(in, PSR_FUZZ_FORMAT, "fuzz input");
    // what is accepted is consistent: normals are said to be there only when some are not zero
    if(r.has_normals)
    {
      bool any = false;
      for(const psr::Oriented_point& p : r.points)
        any = any || p.n.squaredNorm() > 0 || !p.n.allFinite();
      if(!any)
        std::abort();
    }
  }
  catch(const psr::File_error&)
  {}
  return 0;
}
