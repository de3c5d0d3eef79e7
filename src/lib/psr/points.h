// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The point type the tool, the baselines and the evaluation share: positions with normals.

#ifndef PSR_POINTS_H
#define PSR_POINTS_H

#include <Eigen/Dense>

#include <vector>

namespace psr {

typedef Eigen::Vector3d Vec3;

struct Oriented_point
{
  Vec3 p, n;
};
typedef std::vector<Oriented_point> Oriented_points;

/// The positions of `pts`, in order.
inline std::vector<Vec3> positions(const Oriented_points& pts)
{
  std::vector<Vec3> v;
  v.reserve(pts.size());
  for(const Oriented_point& p : pts)
    v.push_back(p.p);
  return v;
}

} // namespace psr

#endif
