// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Patch coordinates over a quadric: geodesically equidistant grids (paper section 4).
//
// A point near a patch is written (u, v, h): (u, v) are the arc lengths, along the parabolas
// c1(x) = k1 x^2 / 2 and c2(y) = k2 y^2 / 2, of the parameters (x, y) of its foot point on the quadric,
// and h is its signed distance to the quadric. Bin centres sit at u, v = (i - (m - 1) / 2) d, so adjacent
// centres are geodesically equidistant along both curves, as in the paper; a point's coordinates are
// computed once from its exact foot point, which is what the paper approximates with a tangent plane
// at each bin.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_GEODESIC_GRID_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_GEODESIC_GRID_H

#include <CGAL/Point_set_super_resolution/internal/Local_frame.h>

#include <cmath>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// Arc length of the parabola `z = k x^2 / 2` from 0 to `x`.
inline double parabola_arc_length(double k, double x)
{
  const double kx = k * x;
  if(std::abs(kx) < 1e-6)
    return x * (1. + kx * kx / 6.);
  return 0.5 * (x * std::sqrt(1. + kx * kx) + std::asinh(kx) / k);
}

/// Inverse of `parabola_arc_length(k, .)`, by Newton's method (the function is convex-monotone).
inline double parabola_parameter(double k, double s)
{
  double x = s;
  if(std::abs(k * s) < 1e-6)
    return s * (1. - k * k * s * s / 6.);
  // a good start: the arc grows like |k| x^2 / 2 for large |k x|
  if(std::abs(k * s) > 1.)
    x = (s > 0 ? 1. : -1.) * std::sqrt(2. * std::abs(s) / std::abs(k));
  for(int it = 0; it < 30; ++it)
  {
    const double f = parabola_arc_length(k, x) - s;
    const double df = std::sqrt(1. + k * k * x * x);
    const double step = f / df;
    x -= step;
    if(std::abs(step) <= 1e-14 * (1. + std::abs(x)))
      break;
  }
  return x;
}

/// Coordinates (u, v, h) of a point in the patch coordinates of `frame`.
struct Patch_point
{
  float u, v, h;
};

/// Foot point of the local point `l` on the quadric of `frame`, by the fixed point of the normal equations
/// `x' (1 + (Q - z) k1) = x` and `y' (1 + (Q - z) k2) = y`; returns false where it does not converge.
inline bool quadric_foot_point(const Local_frame& f, const Vec3& l, double& x, double& y)
{
  x = l.x();
  y = l.y();
  for(int it = 0; it < 20; ++it)
  {
    const double q = f.quadric(x, y) - l.z();
    const double dx = 1. + q * f.k1, dy = 1. + q * f.k2;
    if(std::abs(dx) < 0.2 || std::abs(dy) < 0.2)
      return false; // near a focal point of the quadric: the point is not over this patch
    const double nx = l.x() / dx, ny = l.y() / dy;
    const double change = std::abs(nx - x) + std::abs(ny - y);
    x = nx;
    y = ny;
    if(change <= 1e-13 * (std::abs(x) + std::abs(y)))
      break;
  }
  return std::isfinite(x) && std::isfinite(y);
}

/// The patch coordinates of the world point `p`; false when it has no foot point on the quadric.
inline bool to_patch_coordinates(const Local_frame& f, const Vec3& p, double& u, double& v, double& h)
{
  const Vec3 l = f.to_local(p);
  double x, y;
  if(!quadric_foot_point(f, l, x, y))
    return false;
  const Vec3 foot(x, y, f.quadric(x, y));
  const Vec3 nq = f.local_quadric_normal(x, y);
  h = (l - foot).dot(nq);
  u = parabola_arc_length(f.k1, x);
  v = parabola_arc_length(f.k2, y);
  return std::isfinite(h);
}

/// The world point at patch coordinates (u, v, h) of `frame`, and the quadric's unit normal there.
inline Vec3 from_patch_coordinates(const Local_frame& f, double u, double v, double h, Vec3* quadric_normal = nullptr)
{
  const double x = parabola_parameter(f.k1, u), y = parabola_parameter(f.k2, v);
  const Vec3 nq = f.local_quadric_normal(x, y);
  if(quadric_normal)
    *quadric_normal = (nq.x() * f.t1 + nq.y() * f.t2 + nq.z() * f.n);
  return f.to_world(Vec3(x, y, f.quadric(x, y)) + h * nq);
}

/// A square grid of `side x side` bins of width `bin_width` in patch coordinates, centred on the
/// patch's origin: bin (i, j) has centre u = (i - (side - 1) / 2) w, v = (j - (side - 1) / 2) w.
/// Bins are stored row-major, index `i * side + j`.
struct Grid_geometry
{
  int side = 0;
  double bin_width = 0;
  int size() const { return side * side; }
  double centre(int i) const { return (i - 0.5 * (side - 1)) * bin_width; }
  /// continuous bin index of a coordinate
  double index(double u) const { return u / bin_width + 0.5 * (side - 1); }
};

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
