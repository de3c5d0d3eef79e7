// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// generate_shape: writes a degraded ground-truth shape (doc/evaluation.md) as an .xyz with normals,
// for the README's example and for trying the tool without data.
//
//   generate_shape SHAPE OUTPUT.xyz [--points N] [--period P] [--amplitude A] [--noise F] [--seed S]
//
// SHAPE is a generator (sinusoid-plane, ...) or mesh:FILE for any triangle mesh (.off, .ply, .obj, .stl),
// scaled to a diagonal of 2 and displaced by the texture when the amplitude is not 0, or smooth-mesh:FILE,
// the texture on the mesh's Loop subdivision surface rather than on its facets.

#include "psr/evaluation.h"
#include "psr/io.h"

#include <cmath>
#include <iostream>
#include <random>
#include <sstream>
#include <string>

int main(int argc, char** argv)
{
  if(argc < 3)
  {
    std::cerr << "usage: generate_shape SHAPE OUTPUT.xyz [--points N] [--period P] [--amplitude A] [--noise F]"
                 " [--keep F] [--outliers F] [--seed S]\n  N points are kept (F = 0.1 of the truth), F outliers added\n"
                 "  shapes:";
    for(const std::string& s : psr::shape_names())
      std::cerr << " " << s;
    std::cerr << " mesh:FILE (a triangle mesh, .off/.ply/.obj/.stl) smooth-mesh:FILE (its Loop subdivision "
                 "surface)\n";
    return 2;
  }
  try
  {
    std::size_t points = 30000;
    double period = 0.08, amplitude = 0.01, noise = 0.0001, keep = 0.1, outliers = 0;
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
      else if(a == "--keep")
        ok = static_cast<bool>(v >> keep) && keep > 0 && keep <= 1;
      else if(a == "--outliers")
        ok = static_cast<bool>(v >> outliers) && outliers >= 0;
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
    d.keep_fraction = keep;
    d.noise_fraction = noise;
    d.seed = seed;
    const psr::Oriented_points truth = shape->sample(static_cast<std::size_t>(std::ceil(double(points) / keep)), seed);
    psr::Oriented_points scan = psr::degrade(truth, shape->diagonal(), d);
    // far outliers: a fraction of the points, uniform in the bounding box grown by half its diagonal
    {
      psr::Vec3 lo = scan.front().p, hi = lo;
      for(const auto& p : scan)
      {
        lo = lo.cwiseMin(p.p);
        hi = hi.cwiseMax(p.p);
      }
      const double grow = 0.5 * (hi - lo).norm();
      std::mt19937_64 rng(seed + 7);
      std::uniform_real_distribution<double> U(0, 1);
      const std::size_t count = static_cast<std::size_t>(outliers * double(scan.size()));
      for(std::size_t k = 0; k < count; ++k)
      {
        const psr::Vec3 q(lo.x() - grow + U(rng) * (hi.x() - lo.x() + 2 * grow),
                          lo.y() - grow + U(rng) * (hi.y() - lo.y() + 2 * grow),
                          lo.z() - grow + U(rng) * (hi.z() - lo.z() + 2 * grow));
        scan.push_back(psr::Oriented_point{q, psr::Vec3(0, 0, 1)});
      }
    }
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
