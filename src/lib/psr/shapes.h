// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Ground-truth surfaces with oriented normals and a known distance function, sampled at any count.
// Each is a parametric surface X(s, t) = B(s, t) + h(s, t) N_B(s, t): a base shape carrying an optional
// repeated displacement h (the geometric texture).

#ifndef PSR_SHAPES_H
#define PSR_SHAPES_H

#include "psr/points.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace psr {

/// A ground-truth surface: samples with oriented normals, and the exact distance to it.
class Shape
{
public:
  virtual ~Shape();
  virtual std::string name() const = 0;
  /// `count` points uniformly distributed by area, with unit normals; deterministic for a seed
  virtual Oriented_points sample(std::size_t count, std::uint64_t seed) const = 0;
  /// distance from q to the surface (exact up to numerical precision)
  virtual double distance(const Vec3& q) const = 0;
  /// surface area, bounding-box diagonal
  virtual double area() const = 0;
  virtual double diagonal() const = 0;
  /// the period of the texture in units of length (0: no texture); used to choose sampling densities
  double texture_period = 0;
  double texture_amplitude = 0;
};

/// A parametric surface over [s0, s1] x [t0, t1] (periodic in s and/or t when said).
class Parametric_shape : public Shape
{
public:
  /// position on the surface at parameters (s, t)
  virtual Vec3 position(double s, double t) const = 0;
  /// a direction on the outer side of the surface at (s, t), to orient normals (zero: as parametrised)
  virtual Vec3 outside(double, double) const { return Vec3::Zero(); }
  double s0 = 0, s1 = 1, t0 = 0, t1 = 1;
  bool periodic_s = false, periodic_t = false;

  /// unit normal at (s, t), from the derivatives (orientation: the base shape's outside / +z)
  Vec3 normal(double s, double t) const;
  /// area element |X_s x X_t|
  double area_element(double s, double t) const;
  Oriented_points sample(std::size_t count, std::uint64_t seed) const override;
  /// by Gauss-Newton from the nearest points of a dense parameter grid
  double distance(const Vec3& q) const override;
  double area() const override;
  double diagonal() const override;

  struct Distance_index;

protected:
  void wrap(double& s, double& t) const;

private:
  mutable std::shared_ptr<Distance_index> m_index;
  const Distance_index& index() const;
};

/// z = A sin(2 pi x / period) over the square [0, side]^2 (a sweep surface, the paper's Figure 11)
std::unique_ptr<Shape> make_sinusoid_plane(double side, double period, double amplitude);
/// a cylinder of radius R and height H whose radius varies as R + A sin(2 pi z / period) (Figure 11)
std::unique_ptr<Shape> make_sinusoid_cylinder(double radius, double height, double period, double amplitude);
/// a sphere of radius R with an egg-crate bump texture A cos(w x) cos(w y) cos(w z), w = 2 pi / period
std::unique_ptr<Shape> make_bumpy_sphere(double radius, double period, double amplitude);
/// a torus (radii R > a) knurled with A sin(n_u u) sin(n_v v), integer counts closest to the period
std::unique_ptr<Shape> make_knurled_torus(double R, double a, double period, double amplitude);
/// a smooth torus without texture
std::unique_ptr<Shape> make_smooth_torus(double R, double a);

/// A triangle mesh (.off, .ply, .obj or .stl, read with CGAL::IO::read_polygon_soup; polygons are fanned
/// into triangles), centred and scaled to a diagonal of 2, carrying, when `amplitude` is not 0, the
/// repeated displacement A cos(w x) cos(w y) cos(w z) (w = 2 pi / period) along its vertex normals after
/// midpoint subdivision down to edges of period / 8. The displaced mesh is the truth: samples uniform by
/// area with the normals of their triangles, exact distance by an AABB tree. Triangles are oriented
/// consistently (CGAL::Polygon_mesh_processing::orient_polygon_soup) and outwards when the mesh is
/// closed. Throws std::runtime_error for a file without triangles. With `smooth` (and an amplitude), the
/// displacement is carried by the mesh's Loop subdivision surface (CGAL::Subdivision_method_3::Loop_subdivision()
/// down to edges of period / 8) instead of its flat facets: a coarse mesh is then the smooth object it samples,
/// not a polyhedron whose creases are at the sampling's scale (CGAL's 162-vertex sphere.off at 4,000 points:
/// QSR 0.00092 on its facets, 0.00038 on its Loop surface); throws std::runtime_error for a mesh that is not
/// manifold.
std::unique_ptr<Shape> make_mesh_shape(const std::string& path, double period, double amplitude, bool smooth = false);
/// The same from triangles in memory (indices into `vertices`).
std::unique_ptr<Shape> make_mesh_shape(const std::vector<Vec3>& vertices,
                                       const std::vector<std::vector<std::size_t>>& polygons, double period,
                                       double amplitude, const std::string& name, bool smooth = false);

/// Every generator by name: sinusoid-plane, sinusoid-cylinder, bumpy-sphere, knurled-torus, smooth-torus,
/// "mesh:FILE" for make_mesh_shape(FILE, ...) and "smooth-mesh:FILE" for make_mesh_shape(FILE, ..., true).
/// Sizes are set so that each shape has a diagonal of about 2 and its texture a period of `period`.
std::unique_ptr<Shape> make_shape(const std::string& name, double period, double amplitude);
std::vector<std::string> shape_names();

} // namespace psr

#endif
