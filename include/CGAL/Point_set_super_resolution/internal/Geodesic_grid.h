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

/// Foot point (x, y, Q(x, y)) of the local point `l` on the quadric of `frame`: the root of the normal
/// equations `x (1 + (Q - z) k1) = l_x`, `y (1 + (Q - z) k2) = l_y`, by damped Newton from (l_x, l_y).
/// Returns false where it does not converge, and for points at or beyond the quadric's focal surface
/// (1 + (Q - z) k <= 0.2), whose normal projection is not the nearest point: on a strongly curved
/// patch these are points of the surface's far side.
inline bool quadric_foot_point(const Local_frame& f, const Vec3& l, double& x, double& y)
{
  const double k1 = f.k1, k2 = f.k2;
  auto residual = [&](double a, double b, double& r1, double& r2) {
    const double q = f.quadric(a, b) - l.z();
    r1 = a * (1. + q * k1) - l.x();
    r2 = b * (1. + q * k2) - l.y();
    return r1 * r1 + r2 * r2;
  };
  x = l.x();
  y = l.y();
  const double scale = std::abs(l.x()) + std::abs(l.y()) + std::abs(l.z()) + 1e-300;
  const double tolerance = 1e-24 * scale * scale;
  double r1, r2;
  double e = residual(x, y, r1, r2);
  for(int it = 0; it < 40 && e > tolerance; ++it)
  {
    const double q = f.quadric(x, y) - l.z();
    const double a11 = 1. + q * k1 + k1 * k1 * x * x, a22 = 1. + q * k2 + k2 * k2 * y * y, a12 = k1 * k2 * x * y;
    const double det = a11 * a22 - a12 * a12;
    if(!(std::abs(det) > 1e-300))
      return false;
    const double sx = (a22 * r1 - a12 * r2) / det, sy = (a11 * r2 - a12 * r1) / det;
    double lambda = 1.;
    bool improved = false;
    for(int b = 0; b < 30; ++b, lambda *= 0.5)
    {
      double n1, n2;
      const double ne = residual(x - lambda * sx, y - lambda * sy, n1, n2);
      if(ne < e)
      {
        x -= lambda * sx;
        y -= lambda * sy;
        e = ne;
        r1 = n1;
        r2 = n2;
        improved = true;
        break;
      }
    }
    if(!improved)
      break;
  }
  if(!(e <= 1e-16 * scale * scale) || !std::isfinite(x) || !std::isfinite(y))
    return false;
  const double q = f.quadric(x, y) - l.z();
  return 1. + q * k1 > 0.2 && 1. + q * k2 > 0.2;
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
