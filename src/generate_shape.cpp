// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// generate_shape: writes a degraded ground-truth shape (doc/evaluation.md) as an .xyz with normals,
// for the README's example and for trying the tool without data.
//
//   generate_shape SHAPE OUTPUT.xyz [--points N] [--period P] [--amplitude A] [--noise F] [--seed S]

#include "psr/evaluation.h"
#include "psr/io.h"

#include <iostream>
#include <sstream>
#include <string>

int main(int argc, char** argv)
{
  if(argc < 3)
  {
    std::cerr << "usage: generate_shape SHAPE OUTPUT.xyz [--points N] [--period P] [--amplitude A] [--noise F]"
                 " [--seed S]\n  shapes:";
    for(const std::string& s : psr::shape_names())
      std::cerr << " " << s;
    std::cerr << "\n";
    return 2;
  }
  try
  {
    std::size_t points = 30000;
    double period = 0.08, amplitude = 0.01, noise = 0.0001;
    unsigned long seed = 1;
    for(int i = 3; i + 1 < argc; i += 2)
    {
      const std::string a = argv[i];
      std::istringstream v(argv[i + 1]);
      bool ok = false;
      if(a == "--points")
        ok = static_cast<bool>(v >> points);
      else if(a == "--period")
        ok = static_cast<bool>(v >> period);
      else if(a == "--amplitude")
        ok = static_cast<bool>(v >> amplitude);
      else if(a == "--noise")
        ok = static_cast<bool>(v >> noise);
      else if(a == "--seed")
        ok = static_cast<bool>(v >> seed);
      if(!ok)
      {
        std::cerr << "generate_shape: bad option " << a << "\n";
        return 2;
      }
    }
    auto shape = psr::make_shape(argv[1], period, amplitude);
    psr::Degradation d;
    d.keep_fraction = 0.1;
    d.noise_fraction = noise;
    d.seed = seed;
    const psr::Oriented_points truth = shape->sample(points * 10, seed);
    const psr::Oriented_points scan = psr::degrade(truth, shape->diagonal(), d);
    psr::write_point_set(argv[2], scan);
    std::cout << "wrote " << scan.size() << " points of " << shape->name() << " (texture period " << period
              << ", amplitude " << amplitude << ", noise " << noise * 100 << "% of the diagonal) to " << argv[2]
              << "\n";
    return 0;
  }
  catch(const std::exception& e)
  {
    std::cerr << "generate_shape: " << e.what() << "\n";
    return 1;
  }
}
