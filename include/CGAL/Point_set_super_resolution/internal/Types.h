// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The internal point type and kernel every stage shares.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_TYPES_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_TYPES_H

#include <CGAL/Simple_cartesian.h>

#include <Eigen/Dense>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

typedef Eigen::Vector3d Vec3;
typedef CGAL::Simple_cartesian<double> Local_kernel;

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif // CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_TYPES_H
