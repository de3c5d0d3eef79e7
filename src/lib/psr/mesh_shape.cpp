// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Ground truth from any triangle mesh, with an optional repeated displacement.

#include "psr/shapes.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/AABB_tree.h>
#if CGAL_VERSION_NR >= CGAL_VERSION_NUMBER(6, 0, 0)
#include <CGAL/AABB_traits_3.h>
#include <CGAL/AABB_triangle_primitive_3.h>
#else
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_triangle_primitive.h>
#endif
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_mesh_to_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Subdivision_method_3/subdivision_methods_3.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

namespace psr {

namespace {

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef std::vector<K::Triangle_3>::const_iterator Triangle_iterator;
#if CGAL_VERSION_NR >= CGAL_VERSION_NUMBER(6, 0, 0) // the _3 names of CGAL 6; the old ones are deprecated
typedef CGAL::AABB_triangle_primitive_3<K, Triangle_iterator> Primitive;
typedef CGAL::AABB_tree<CGAL::AABB_traits_3<K, Primitive>> Tree;
#else
typedef CGAL::AABB_triangle_primitive<K, Triangle_iterator> Primitive;
typedef CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>> Tree;
#endif
typedef std::array<std::size_t, 3> Triangle;

const double pi = 3.14159265358979323846;

K::Point_3 to_point(const Vec3& p)
{
  return K::Point_3(p.x(), p.y(), p.z());
}

/// One midpoint subdivision (each triangle into 4), sharing the midpoints of shared edges.
void subdivide(std::vector<Vec3>& v, std::vector<Triangle>& t)
{
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> mid;
  auto midpoint = [&](std::size_t a, std::size_t b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    const auto it = mid.find(key);
    if(it != mid.end())
      return it->second;
    v.push_back(0.5 * (v[a] + v[b]));
    mid.emplace(key, v.size() - 1);
    return v.size() - 1;
  };
  std::vector<Triangle> out;
  out.reserve(4 * t.size());
  for(const Triangle& f : t)
  {
    const std::size_t ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
    out.push_back({f[0], ab, ca});
    out.push_back({ab, f[1], bc});
    out.push_back({ca, bc, f[2]});
    out.push_back({ab, bc, ca});
  }
  t.swap(out);
}

/// `steps` Loop subdivisions (CGAL::Subdivision_method_3::Loop_subdivision()): the facets of a coarse mesh
/// become its smooth limit surface. Throws std::runtime_error where the triangles are not a manifold mesh.
void loop_subdivide(std::vector<Vec3>& v, std::vector<Triangle>& t, int steps, const std::string& name)
{
  typedef CGAL::Surface_mesh<K::Point_3> Mesh;
  std::vector<K::Point_3> points;
  for(const Vec3& p : v)
    points.push_back(to_point(p));
  std::vector<std::vector<std::size_t>> soup;
  for(const Triangle& f : t)
    soup.push_back({f[0], f[1], f[2]});
  if(!CGAL::Polygon_mesh_processing::is_polygon_soup_a_polygon_mesh(soup))
    throw std::runtime_error("mesh '" + name + "' is not a manifold mesh: it has no Loop subdivision surface");
  Mesh mesh;
  CGAL::Polygon_mesh_processing::polygon_soup_to_polygon_mesh(points, soup, mesh);
  CGAL::Subdivision_method_3::Loop_subdivision(mesh, CGAL::parameters::number_of_iterations(steps));
  points.clear();
  soup.clear();
  CGAL::Polygon_mesh_processing::polygon_mesh_to_polygon_soup(mesh, points, soup);
  v.clear();
  for(const K::Point_3& p : points)
    v.emplace_back(p.x(), p.y(), p.z());
  t.clear();
  for(const auto& f : soup)
    t.push_back({f[0], f[1], f[2]});
}

class Mesh_shape : public Shape
{
public:
  Mesh_shape(std::vector<Vec3> v, std::vector<Triangle> t, std::string name)
      : m_name(std::move(name)), m_vertices(std::move(v)), m_triangles(std::move(t))
  {
    m_cumulative.reserve(m_triangles.size());
    double total = 0;
    for(const Triangle& f : m_triangles)
    {
      const Vec3 &a = m_vertices[f[0]], &b = m_vertices[f[1]], &c = m_vertices[f[2]];
      total += 0.5 * (b - a).cross(c - a).norm();
      m_cumulative.push_back(total);
      m_cgal.emplace_back(to_point(a), to_point(b), to_point(c));
    }
    m_area = total;
    m_tree.insert(m_cgal.begin(), m_cgal.end());
    m_tree.build();
    m_tree.accelerate_distance_queries();
    Vec3 lo = m_vertices.front(), hi = lo;
    for(const Vec3& p : m_vertices)
    {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    m_diagonal = (hi - lo).norm();
  }
  std::string name() const override { return m_name; }
  double area() const override { return m_area; }
  double diagonal() const override { return m_diagonal; }
  double distance(const Vec3& q) const override { return std::sqrt(m_tree.squared_distance(to_point(q))); }
  Oriented_points sample(std::size_t count, std::uint64_t seed) const override
  {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(0., 1.);
    Oriented_points out;
    out.reserve(count);
    while(out.size() < count)
    {
      const double x = U(rng) * m_area;
      std::size_t k = static_cast<std::size_t>(std::lower_bound(m_cumulative.begin(), m_cumulative.end(), x) -
                                               m_cumulative.begin());
      k = std::min(k, m_triangles.size() - 1);
      const Triangle& f = m_triangles[k];
      const Vec3 &a = m_vertices[f[0]], &b = m_vertices[f[1]], &c = m_vertices[f[2]];
      const Vec3 n = (b - a).cross(c - a);
      if(!(n.norm() > 0))
        continue; // a degenerate triangle has no area to be drawn from; rounding can still pick it
      // uniform in the triangle
      const double r1 = std::sqrt(U(rng)), r2 = U(rng);
      out.push_back(Oriented_point{(1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c, n.normalized()});
    }
    return out;
  }

private:
  std::string m_name;
  std::vector<Vec3> m_vertices;
  std::vector<Triangle> m_triangles;
  std::vector<double> m_cumulative;
  std::vector<K::Triangle_3> m_cgal;
  Tree m_tree;
  double m_area = 0, m_diagonal = 0;
};

} // namespace

std::unique_ptr<Shape> make_mesh_shape(const std::vector<Vec3>& vertices,
                                       const std::vector<std::vector<std::size_t>>& polygons, double period,
                                       double amplitude, const std::string& name, bool smooth)
{
  // a consistent orientation (CGAL duplicates vertices where the soup is not orientable)
  std::vector<K::Point_3> points;
  for(const Vec3& p : vertices)
  {
    if(!p.allFinite())
      throw std::runtime_error("mesh '" + name + "' has a vertex with non-finite coordinates");
    points.push_back(to_point(p));
  }
  std::vector<std::vector<std::size_t>> soup;
  for(const auto& poly : polygons)
  {
    if(poly.size() < 3)
      continue;
    for(std::size_t i : poly)
      if(i >= vertices.size())
        throw std::runtime_error("mesh '" + name + "' has a polygon with a vertex index out of range");
    for(std::size_t k = 1; k + 1 < poly.size(); ++k) // fan
      soup.push_back({poly[0], poly[k], poly[k + 1]});
  }
  if(soup.empty())
    throw std::runtime_error("mesh '" + name + "' has no triangle");
  CGAL::Polygon_mesh_processing::orient_polygon_soup(points, soup);
  std::vector<Vec3> v;
  for(const K::Point_3& p : points)
    v.emplace_back(p.x(), p.y(), p.z());
  std::vector<Triangle> t;
  for(const auto& f : soup)
    t.push_back({f[0], f[1], f[2]});
  // outwards when closed: a positive signed volume (for an open mesh the sign is only consistent)
  double volume = 0;
  for(const Triangle& f : t)
    volume += v[f[0]].dot(v[f[1]].cross(v[f[2]]));
  if(volume < 0)
    for(Triangle& f : t)
      std::swap(f[1], f[2]);
  // centred, diagonal 2
  Vec3 lo = v.front(), hi = lo;
  for(const Vec3& p : v)
  {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double diag = (hi - lo).norm();
  if(!(diag > 0))
    throw std::runtime_error("mesh '" + name + "' is a single point");
  const Vec3 centre = 0.5 * (lo + hi);
  for(Vec3& p : v)
    p = (p - centre) * (2. / diag);
  if(amplitude != 0)
  {
    if(!(period > 0))
      throw std::invalid_argument("a displaced mesh needs a positive period");
    auto longest_edge = [&]() {
      double e = 0;
      for(const Triangle& f : t)
        for(int k = 0; k < 3; ++k)
          e = std::max(e, (v[f[k]] - v[f[(k + 1) % 3]]).norm());
      return e;
    };
    if(smooth) // Loop subdivisions down to edges of period / 8 (each one halves them)
    {
      const double ratio = longest_edge() / (period / 8.);
      const int steps = ratio > 1 ? int(std::ceil(std::log2(ratio))) : 0;
      if(double(t.size()) * std::pow(4., steps) > 4000000. * 4)
        throw std::runtime_error("mesh '" + name +
                                 "': the displacement period is too small for this mesh (over 16 "
                                 "million triangles)");
      if(steps > 0)
        loop_subdivide(v, t, steps, name);
    }
    while(longest_edge() > period / 8.)
    {
      if(t.size() > 4000000)
        throw std::runtime_error("mesh '" + name +
                                 "': the displacement period is too small for this mesh (over 16 "
                                 "million triangles)");
      subdivide(v, t);
    }
    // area-weighted vertex normals, then the displacement along them
    std::vector<Vec3> n(v.size(), Vec3::Zero());
    for(const Triangle& f : t)
    {
      const Vec3 fn = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
      for(int k = 0; k < 3; ++k)
        n[f[k]] += fn;
    }
    const double w = 2 * pi / period;
    for(std::size_t i = 0; i < v.size(); ++i)
      if(n[i].norm() > 0)
      {
        const Vec3 p = v[i];
        v[i] = p + amplitude * std::cos(w * p.x()) * std::cos(w * p.y()) * std::cos(w * p.z()) * n[i].normalized();
      }
  }
  auto shape = std::make_unique<Mesh_shape>(std::move(v), std::move(t), name);
  shape->texture_period = amplitude != 0 ? period : 0;
  shape->texture_amplitude = amplitude;
  return shape;
}

std::unique_ptr<Shape> make_mesh_shape(const std::string& path, double period, double amplitude, bool smooth)
{
  std::vector<K::Point_3> points;
  std::vector<std::vector<std::size_t>> polygons;
  bool ok = false;
  {
    // CGAL's readers report on std::cerr; the message here is one line
    std::ostringstream sink;
    std::streambuf* old = std::cerr.rdbuf(sink.rdbuf());
    try
    {
      ok = CGAL::IO::read_polygon_soup(path, points, polygons);
    }
    catch(...)
    {
      ok = false;
    }
    std::cerr.rdbuf(old);
  }
  if(!ok || points.empty())
    throw std::runtime_error("cannot read the mesh '" + path + "' (.off, .ply, .obj or .stl)");
  std::vector<Vec3> v;
  for(const K::Point_3& p : points)
    v.emplace_back(p.x(), p.y(), p.z());
  const std::size_t slash = path.find_last_of('/');
  return make_mesh_shape(v, polygons, period, amplitude,
                         std::string(smooth ? "smooth mesh " : "mesh ") +
                             (slash == std::string::npos ? path : path.substr(slash + 1)),
                         smooth);
}

} // namespace psr
