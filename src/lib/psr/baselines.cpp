// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/baselines.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Point_set_super_resolution/internal/Point_index.h>
#include <CGAL/Point_set_super_resolution/internal/Poisson_resampling.h>
#include <CGAL/edge_aware_upsample_point_set.h>
#include <CGAL/property_map.h>

#include <cmath>
#include <stdexcept>

namespace psr {

namespace {
namespace PSRI = CGAL::Point_set_super_resolution::internal;

struct Neighbourhoods
{
  std::vector<Vec3> p, n;
  PSRI::Point_index index;
  double spacing = 0;
  explicit Neighbourhoods(const Oriented_points& input)
  {
    for(const Oriented_point& q : input)
    {
      p.push_back(q.p);
      n.push_back(q.n.normalized());
    }
    index.reset(p);
    std::vector<std::pair<std::uint32_t, double>> nn;
    for(const Vec3& q : p)
    {
      index.knn_query(q, 7, nn);
      double s = 0;
      for(std::size_t k = 1; k < nn.size(); ++k)
        s += std::sqrt(nn[k].second);
      spacing += s / double(nn.size() - 1);
    }
    spacing /= double(p.size());
  }
};

inline double phi(double d2, double h2)
{
  const double t = 1. - d2 / h2;
  return t > 0 ? t * t * t * t : 0.;
}

/// One APSS fit at x and the projection of x onto the fitted sphere (or plane); false if no support.
bool apss_step(const Neighbourhoods& N, const Vec3& x, double h, std::vector<std::uint32_t>& nb, Vec3& out,
               Vec3& normal)
{
  N.index.radius_query(x, h, nb);
  if(nb.size() < 4)
    return false;
  const double h2 = h * h;
  double W = 0, PP = 0, PN = 0;
  Vec3 P = Vec3::Zero(), Nn = Vec3::Zero();
  for(std::uint32_t i : nb)
  {
    const Vec3 q = N.p[i] - x; // centred at x for conditioning
    const double w = phi(q.squaredNorm(), h2);
    W += w;
    P += w * q;
    Nn += w * N.n[i];
    PP += w * q.squaredNorm();
    PN += w * q.dot(N.n[i]);
  }
  if(!(W > 0))
    return false;
  const double den = PP / W - P.squaredNorm() / (W * W);
  const double u4 = std::abs(den) > 1e-300 ? 0.5 * (PN / W - P.dot(Nn) / (W * W)) / den : 0.;
  const Vec3 u = (Nn - 2. * u4 * P) / W;
  const double u0 = -(u.dot(P) + u4 * PP) / W;
  Vec3 y;
  if(std::abs(u4) * h < 1e-9 * u.norm())
  { // a plane u0 + u.y = 0
    if(!(u.squaredNorm() > 0))
      return false;
    y = -u0 * u / u.squaredNorm();
  }
  else
  {
    const Vec3 c = -u / (2. * u4);
    const double r2 = c.squaredNorm() - u0 / u4;
    if(!(r2 > 0) || !(c.squaredNorm() > 0))
      return false;
    y = c - std::sqrt(r2) * c.normalized();
  }
  Vec3 g = u + 2. * u4 * y;
  if(g.dot(Nn) < 0)
    g = -g;
  out = x + y;
  normal = g.normalized();
  return out.allFinite() && normal.allFinite();
}

/// RIMLS potential f and its gradient at x; false if no support.
bool rimls_potential(const Neighbourhoods& N, const Vec3& x, double h, const Mls_options& o,
                     std::vector<std::uint32_t>& nb, double& f, Vec3& grad)
{
  N.index.radius_query(x, h, nb);
  if(nb.size() < 4)
    return false;
  const double h2 = h * h, sr = o.sigma_r * h;
  f = 0;
  grad = Vec3::Zero();
  for(int it = 0; it < o.max_fitting_iterations; ++it)
  {
    double sw = 0, sf = 0;
    Vec3 sgw = Vec3::Zero(), sgf = Vec3::Zero(), sn = Vec3::Zero();
    for(std::uint32_t i : nb)
    {
      const Vec3 px = x - N.p[i];
      const double fx = px.dot(N.n[i]);
      double alpha = 1.;
      if(it > 0)
        alpha =
            std::exp(-std::pow((fx - f) / sr, 2)) * std::exp(-(N.n[i] - grad).squaredNorm() / (o.sigma_n * o.sigma_n));
      const double t = 1. - px.squaredNorm() / h2;
      if(t <= 0)
        continue;
      const double w = alpha * t * t * t * t;
      const Vec3 gw = alpha * (-8. / h2) * t * t * t * px;
      sw += w;
      sgw += gw;
      sf += w * fx;
      sgf += gw * fx;
      sn += w * N.n[i];
    }
    if(!(sw > 0))
      return false;
    f = sf / sw;
    grad = (sgf - f * sgw + sn) / sw;
  }
  return std::isfinite(f) && grad.allFinite() && grad.squaredNorm() > 0;
}

template <typename Step>
Oriented_points project_all(const Oriented_points& candidates, double tolerance, int max_iterations, Step step)
{
  Oriented_points out(candidates.size());
  std::vector<std::uint8_t> ok(candidates.size(), 0);
#pragma omp parallel
  {
    std::vector<std::uint32_t> nb;
#pragma omp for schedule(dynamic, 256)
    for(long long k = 0; k < static_cast<long long>(candidates.size()); ++k)
    {
      Vec3 x = candidates[k].p, n = candidates[k].n;
      bool good = false;
      for(int it = 0; it < max_iterations; ++it)
      {
        Vec3 y, m;
        if(!step(x, nb, y, m))
          break;
        const double move = (y - x).norm();
        x = y;
        n = m;
        good = true;
        if(move < tolerance)
          break;
      }
      if(good)
      {
        out[k] = Oriented_point{x, n};
        ok[k] = 1;
      }
    }
  }
  Oriented_points kept;
  for(std::size_t k = 0; k < out.size(); ++k)
    if(ok[k])
      kept.push_back(out[k]);
  return kept;
}

} // namespace

Oriented_points near_surface_candidates(const Oriented_points& input, std::size_t count)
{
  return local_fit_upsample(input, count);
}

Oriented_points apss_project(const Oriented_points& input, const Oriented_points& candidates, const Mls_options& o)
{
  const Neighbourhoods N(input);
  const double h = o.scale_in_spacings * N.spacing;
  return project_all(
      candidates, o.projection_accuracy * N.spacing, o.max_projection_iterations,
      [&](const Vec3& x, std::vector<std::uint32_t>& nb, Vec3& y, Vec3& n) { return apss_step(N, x, h, nb, y, n); });
}

Oriented_points rimls_project(const Oriented_points& input, const Oriented_points& candidates, const Mls_options& o)
{
  const Neighbourhoods N(input);
  const double h = o.scale_in_spacings * N.spacing;
  return project_all(candidates, o.projection_accuracy * N.spacing, o.max_projection_iterations,
                     [&](const Vec3& x, std::vector<std::uint32_t>& nb, Vec3& y, Vec3& n) {
                       double f;
                       Vec3 g;
                       if(!rimls_potential(N, x, h, o, nb, f, g))
                         return false;
                       y = x - f * g / g.squaredNorm();
                       n = g.normalized();
                       return y.allFinite();
                     });
}

Oriented_points edge_aware_upsample(const Oriented_points& input, std::size_t count)
{
  typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
  typedef std::pair<K::Point_3, K::Vector_3> PN;
  std::vector<PN> pts;
  for(const Oriented_point& p : input)
    pts.emplace_back(K::Point_3(p.p.x(), p.p.y(), p.p.z()), K::Vector_3(p.n.x(), p.n.y(), p.n.z()));
  const Neighbourhoods N(input);
  std::vector<PN> added;
  CGAL::edge_aware_upsample_point_set<CGAL::Sequential_tag>(
      pts, std::back_inserter(added),
      CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
          .normal_map(CGAL::Second_of_pair_property_map<PN>())
          .sharpness_angle(25.)
          .edge_sensitivity(0.)
          .neighbor_radius(3. * N.spacing)
          .number_of_output_points(static_cast<unsigned int>(count)));
  Oriented_points out = input;
  for(const PN& p : added)
  {
    Vec3 n(p.second.x(), p.second.y(), p.second.z());
    out.push_back(Oriented_point{Vec3(p.first.x(), p.first.y(), p.first.z()), n.normalized()});
  }
  return out;
}

Oriented_points upsample(const std::string& method, const Oriented_points& input, std::size_t count)
{
  if(method == "apss")
    return apss_project(input, near_surface_candidates(input, count));
  if(method == "rimls")
    return rimls_project(input, near_surface_candidates(input, count));
  if(method == "ear")
    return edge_aware_upsample(input, count);
  if(method == "local-fit")
    return local_fit_upsample(input, count);
  throw std::invalid_argument("unknown baseline '" + method + "'");
}

Oriented_points local_fit_upsample(const Oriented_points& input, std::size_t count, unsigned int k)
{
  const std::vector<Vec3> pts = positions(input);
  PSRI::Point_index index(pts);
  typedef CGAL::Monge_via_jet_fitting<PSRI::Local_kernel> Monge;
  std::vector<std::pair<std::uint32_t, double>> nn;
  double area = 0, spacing = 0;
  for(const Vec3& p : pts)
  {
    index.knn_query(p, 9, nn);
    area += 3.14159265358979323846 * nn.back().second / 8.;
    spacing += std::sqrt(nn[1].second);
  }
  spacing /= double(pts.size());
  std::vector<Vec3> cand;
  std::vector<Vec3> cand_n;
  // candidates on a small grid around each point: about 4 times the target count
  const double per_point = 4. * double(count) / double(pts.size());
  const int g = std::max(2, static_cast<int>(std::ceil(std::sqrt(per_point))));
  for(std::size_t i = 0; i < pts.size(); ++i)
  {
    index.knn_query(pts[i], k, nn);
    std::vector<PSRI::Local_kernel::Point_3> local;
    for(const auto& c : nn)
    {
      const Vec3 q = pts[c.first] - pts[i];
      local.emplace_back(q.x(), q.y(), q.z());
    }
    if(local.size() < 6)
      continue;
    Monge fit;
    Monge::Monge_form f = fit(local.begin(), local.end(), 2, 2);
    f.comply_wrt_given_normal(PSRI::Local_kernel::Vector_3(input[i].n.x(), input[i].n.y(), input[i].n.z()));
    const auto o = f.origin();
    const auto d1 = f.maximal_principal_direction(), d2 = f.minimal_principal_direction(), nv = f.normal_direction();
    const Vec3 O = pts[i] + Vec3(o.x(), o.y(), o.z()), D1(d1.x(), d1.y(), d1.z()), D2(d2.x(), d2.y(), d2.z()),
               N(nv.x(), nv.y(), nv.z());
    const double k1 = f.principal_curvatures(0), k2 = f.principal_curvatures(1);
    for(int a = 0; a < g; ++a)
      for(int b = 0; b < g; ++b)
      {
        const double x = ((a + 0.5) / g - 0.5) * spacing, y = ((b + 0.5) / g - 0.5) * spacing;
        const double z = 0.5 * (k1 * x * x + k2 * y * y);
        cand.push_back(O + x * D1 + y * D2 + z * N);
        cand_n.push_back((N - k1 * x * D1 - k2 * y * D2).normalized());
      }
  }
  const std::vector<std::uint32_t> kept = PSRI::eliminate_samples(cand, count, area, 0., PSRI::available_threads());
  Oriented_points out;
  for(std::uint32_t i : kept)
    out.push_back(Oriented_point{cand[i], cand_n[i]});
  return out;
}

} // namespace psr
