// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/shapes.h"

#include <CGAL/Point_set_super_resolution/internal/Point_index.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <random>
#include <stdexcept>

namespace psr {

namespace {
const double pi = 3.14159265358979323846;
}

struct Parametric_shape::Distance_index
{
  int G = 0;
  std::vector<Vec3> points;
  std::vector<std::pair<double, double>> params;
  CGAL::Point_set_super_resolution::internal::Point_index tree;
};

Shape::~Shape() = default;

void Parametric_shape::wrap(double& s, double& t) const
{
  const double ls = s1 - s0, lt = t1 - t0;
  if(periodic_s)
    s = s0 + std::fmod(std::fmod(s - s0, ls) + ls, ls);
  else
    s = std::min(s1, std::max(s0, s));
  if(periodic_t)
    t = t0 + std::fmod(std::fmod(t - t0, lt) + lt, lt);
  else
    t = std::min(t1, std::max(t0, t));
}

static void derivatives(const Parametric_shape& S, double s, double t, Vec3& Xs, Vec3& Xt)
{
  const double hs = 1e-6 * (S.s1 - S.s0), ht = 1e-6 * (S.t1 - S.t0);
  Xs = (S.position(s + hs, t) - S.position(s - hs, t)) / (2 * hs);
  Xt = (S.position(s, t + ht) - S.position(s, t - ht)) / (2 * ht);
}

Vec3 Parametric_shape::normal(double s, double t) const
{
  Vec3 Xs, Xt;
  derivatives(*this, s, t, Xs, Xt);
  Vec3 n = Xs.cross(Xt);
  const double l = n.norm();
  if(!(l > 0))
  { // degenerate parametrisation (a pole): use a nearby point
    derivatives(*this, s, t + 1e-4 * (t1 - t0) * (t < 0.5 * (t0 + t1) ? 1 : -1), Xs, Xt);
    n = Xs.cross(Xt);
  }
  if(n.dot(outside(s, t)) < 0)
    n = -n;
  return n.normalized();
}

double Parametric_shape::area_element(double s, double t) const
{
  Vec3 Xs, Xt;
  derivatives(*this, s, t, Xs, Xt);
  return Xs.cross(Xt).norm();
}

double Parametric_shape::area() const
{
  const int G = 400;
  double a = 0;
  const double ds = (s1 - s0) / G, dt = (t1 - t0) / G;
  for(int i = 0; i < G; ++i)
    for(int j = 0; j < G; ++j)
      a += area_element(s0 + (i + 0.5) * ds, t0 + (j + 0.5) * dt) * ds * dt;
  return a;
}

double Parametric_shape::diagonal() const
{
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  const int G = 200;
  for(int i = 0; i <= G; ++i)
    for(int j = 0; j <= G; ++j)
    {
      const Vec3 p = position(s0 + (s1 - s0) * i / G, t0 + (t1 - t0) * j / G);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  return (hi - lo).norm();
}

Oriented_points Parametric_shape::sample(std::size_t count, std::uint64_t seed) const
{
  // rejection sampling against the largest area element
  double amax = 0;
  const int G = 200;
  for(int i = 0; i <= G; ++i)
    for(int j = 0; j <= G; ++j)
      amax = std::max(amax, area_element(s0 + (s1 - s0) * i / G, t0 + (t1 - t0) * j / G));
  amax *= 1.2;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0., 1.);
  Oriented_points out;
  out.reserve(count);
  while(out.size() < count)
  {
    const double s = s0 + (s1 - s0) * U(rng), t = t0 + (t1 - t0) * U(rng);
    if(U(rng) * amax > area_element(s, t))
      continue;
    out.push_back(Oriented_point{position(s, t), normal(s, t)});
  }
  return out;
}

const Parametric_shape::Distance_index& Parametric_shape::index() const
{
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  if(!m_index)
  {
    auto idx = std::make_shared<Distance_index>();
    idx->G = 700;
    const int G = idx->G;
    for(int i = 0; i <= G; ++i)
      for(int j = 0; j <= G; ++j)
      {
        const double s = s0 + (s1 - s0) * i / G, t = t0 + (t1 - t0) * j / G;
        idx->points.push_back(position(s, t));
        idx->params.emplace_back(s, t);
      }
    idx->tree.reset(idx->points);
    m_index = idx;
  }
  return *m_index;
}

double Parametric_shape::distance(const Vec3& q) const
{
  const Distance_index& idx = index();
  std::vector<std::pair<std::uint32_t, double>> nn;
  idx.tree.knn_query(q, 4, nn);
  double best = std::numeric_limits<double>::infinity();
  for(const auto& c : nn)
  {
    double s = idx.params[c.first].first, t = idx.params[c.first].second;
    double d2 = (position(s, t) - q).squaredNorm();
    // Gauss-Newton on |X(s, t) - q|^2
    for(int it = 0; it < 30; ++it)
    {
      Vec3 Xs, Xt;
      derivatives(*this, s, t, Xs, Xt);
      const Vec3 r = position(s, t) - q;
      Eigen::Matrix2d A;
      A << Xs.dot(Xs), Xs.dot(Xt), Xs.dot(Xt), Xt.dot(Xt);
      const Eigen::Vector2d g(Xs.dot(r), Xt.dot(r));
      if(std::abs(A.determinant()) < 1e-300)
        break;
      Eigen::Vector2d step = A.ldlt().solve(-g);
      if(!step.allFinite())
        break;
      // backtracking
      double lambda = 1.;
      bool improved = false;
      for(int b = 0; b < 8; ++b)
      {
        double ns = s + lambda * step[0], nt = t + lambda * step[1];
        wrap(ns, nt);
        const double nd2 = (position(ns, nt) - q).squaredNorm();
        if(nd2 < d2)
        {
          s = ns;
          t = nt;
          d2 = nd2;
          improved = true;
          break;
        }
        lambda *= 0.5;
      }
      if(!improved || lambda * step.norm() < 1e-14 * (s1 - s0 + t1 - t0))
        break;
    }
    best = std::min(best, d2);
  }
  return std::sqrt(best);
}

namespace {

class Displaced_shape : public Parametric_shape
{
public:
  typedef std::function<Vec3(double, double)> Map;
  typedef std::function<double(double, double, const Vec3&)> Height;
  Displaced_shape(std::string name, Map base, Map base_normal, Height h)
      : m_name(std::move(name)), m_base(std::move(base)), m_base_normal(std::move(base_normal)), m_h(std::move(h))
  {}
  std::string name() const override { return m_name; }
  Vec3 outside(double s, double t) const override { return m_base_normal(s, t); }
  Vec3 position(double s, double t) const override
  {
    const Vec3 b = m_base(s, t);
    return m_h ? Vec3(b + m_h(s, t, b) * m_base_normal(s, t)) : b;
  }

private:
  std::string m_name;
  Map m_base, m_base_normal;
  Height m_h;
};

} // namespace

std::unique_ptr<Shape> make_sinusoid_plane(double side, double period, double amplitude)
{
  auto S = std::make_unique<Displaced_shape>(
      "sinusoid-plane", [](double s, double t) -> Vec3 { return Vec3(s, t, 0); },
      [](double, double) -> Vec3 { return Vec3(0, 0, 1); },
      [=](double s, double, const Vec3&) { return amplitude * std::sin(2 * pi * s / period); });
  S->s1 = side;
  S->t1 = side;
  S->texture_period = period;
  S->texture_amplitude = amplitude;
  return S;
}

std::unique_ptr<Shape> make_sinusoid_cylinder(double radius, double height, double period, double amplitude)
{
  auto S = std::make_unique<Displaced_shape>(
      "sinusoid-cylinder",
      [=](double s, double t) -> Vec3 { return Vec3(radius * std::cos(s), radius * std::sin(s), t); },
      [](double s, double) -> Vec3 { return Vec3(std::cos(s), std::sin(s), 0); },
      [=](double, double t, const Vec3&) { return amplitude * std::sin(2 * pi * t / period); });
  S->s1 = 2 * pi;
  S->t1 = height;
  S->periodic_s = true;
  S->texture_period = period;
  S->texture_amplitude = amplitude;
  return S;
}

std::unique_ptr<Shape> make_bumpy_sphere(double radius, double period, double amplitude)
{
  const double w = 2 * pi / period;
  auto dir = [](double s, double t) -> Vec3 {
    return Vec3(std::sin(t) * std::cos(s), std::sin(t) * std::sin(s), std::cos(t));
  };
  auto S = std::make_unique<Displaced_shape>(
      "bumpy-sphere", [=](double s, double t) -> Vec3 { return radius * dir(s, t); }, dir,
      [=](double, double, const Vec3& b) {
        return amplitude * std::cos(w * b.x()) * std::cos(w * b.y()) * std::cos(w * b.z());
      });
  S->s1 = 2 * pi;
  S->t1 = pi;
  S->periodic_s = true;
  S->texture_period = period;
  S->texture_amplitude = amplitude;
  return S;
}

static std::unique_ptr<Shape> torus(const std::string& name, double R, double a, double period, double amplitude)
{
  // integer numbers of periods around both circles
  const double nu = period > 0 ? std::max(1., std::round(2 * pi * R / period)) : 0;
  const double nv = period > 0 ? std::max(1., std::round(2 * pi * a / period)) : 0;
  auto base = [=](double s, double t) -> Vec3 {
    return Vec3((R + a * std::cos(t)) * std::cos(s), (R + a * std::cos(t)) * std::sin(s), a * std::sin(t));
  };
  auto bn = [](double s, double t) -> Vec3 {
    return Vec3(std::cos(t) * std::cos(s), std::cos(t) * std::sin(s), std::sin(t));
  };
  Displaced_shape::Height h;
  if(amplitude != 0)
    h = [=](double s, double t, const Vec3&) { return amplitude * std::sin(nu * s) * std::sin(nv * t); };
  auto S = std::make_unique<Displaced_shape>(name, base, bn, h);
  S->s1 = 2 * pi;
  S->t1 = 2 * pi;
  S->periodic_s = S->periodic_t = true;
  S->texture_period = period;
  S->texture_amplitude = amplitude;
  return S;
}

std::unique_ptr<Shape> make_knurled_torus(double R, double a, double period, double amplitude)
{
  return torus("knurled-torus", R, a, period, amplitude);
}

std::unique_ptr<Shape> make_smooth_torus(double R, double a)
{
  return torus("smooth-torus", R, a, 0, 0);
}

std::vector<std::string> shape_names()
{
  return {"sinusoid-plane", "sinusoid-cylinder", "bumpy-sphere", "knurled-torus", "smooth-torus"};
}

std::unique_ptr<Shape> make_shape(const std::string& name, double period, double amplitude)
{
  if(name == "sinusoid-plane")
    return make_sinusoid_plane(1.4, period, amplitude);
  if(name == "sinusoid-cylinder")
    return make_sinusoid_cylinder(0.4, 1.6, period, amplitude);
  if(name == "bumpy-sphere")
    return make_bumpy_sphere(0.6, period, amplitude);
  if(name == "knurled-torus")
    return make_knurled_torus(0.6, 0.25, period, amplitude);
  if(name == "smooth-torus")
    return make_smooth_torus(0.6, 0.25);
  if(name.compare(0, 5, "mesh:") == 0)
    return make_mesh_shape(name.substr(5), period, amplitude);
  if(name.compare(0, 12, "smooth-mesh:") == 0)
    return make_mesh_shape(name.substr(12), period, amplitude, true);
  throw std::invalid_argument("unknown shape '" + name + "'");
}

} // namespace psr
