// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/evaluation.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Point_set_super_resolution/internal/Point_index.h>
#include <CGAL/Point_set_super_resolution/internal/Poisson_resampling.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/remove_outliers.h>
#include <CGAL/property_map.h>

#if defined(__linux__)
#include <malloc.h>
#endif

#include <fstream>
#include <string>

#include <algorithm>
#include <cmath>
#include <random>

namespace psr {

namespace {
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef std::pair<K::Point_3, K::Vector_3> PN;
namespace PSRI = CGAL::Point_set_super_resolution::internal;

std::vector<PN> to_cgal(const Oriented_points& pts)
{
  std::vector<PN> v;
  v.reserve(pts.size());
  for(const Oriented_point& p : pts)
    v.emplace_back(K::Point_3(p.p.x(), p.p.y(), p.p.z()), K::Vector_3(p.n.x(), p.n.y(), p.n.z()));
  return v;
}
Oriented_point from_cgal(const PN& p)
{
  return Oriented_point{Vec3(p.first.x(), p.first.y(), p.first.z()), Vec3(p.second.x(), p.second.y(), p.second.z())};
}
std::vector<Vec3> positions(const Oriented_points& pts)
{
  std::vector<Vec3> v;
  v.reserve(pts.size());
  for(const Oriented_point& p : pts)
    v.push_back(p.p);
  return v;
}
} // namespace

namespace {
/// a "Vm...:" line of /proc/self/status, in bytes (-1 if absent)
double proc_status_bytes(const std::string& key)
{
  std::ifstream in("/proc/self/status");
  std::string k;
  double value;
  std::string unit;
  while(in >> k)
  {
    if(k == key)
      return (in >> value) ? value * 1024. : -1.;
    std::getline(in, unit);
  }
  return -1.;
}
} // namespace

Peak_memory::Peak_memory()
{
#if defined(__linux__)
  malloc_trim(0);
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.close();
  m_start = proc_status_bytes("VmRSS:");
  // the reset worked if the high-water mark is back to the current resident size
  const double hwm = proc_status_bytes("VmHWM:");
  m_available = clear.good() && m_start > 0 && hwm > 0 && hwm <= 1.05 * m_start + 4096. * 256;
#endif
}

double Peak_memory::peak_bytes() const
{
  if(!m_available)
    return 0.;
  return std::max(0., proc_status_bytes("VmHWM:") - m_start);
}

double rms(const std::vector<double>& v)
{
  if(v.empty())
    return 0;
  double s = 0;
  for(double x : v)
    s += x * x;
  return std::sqrt(s / double(v.size()));
}

void estimate_normals(Oriented_points& points, unsigned int k)
{
  std::vector<PN> v = to_cgal(points);
  CGAL::jet_estimate_normals<CGAL::Sequential_tag>(v, k,
                                                   CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
                                                       .normal_map(CGAL::Second_of_pair_property_map<PN>()));
  for(std::size_t i = 0; i < v.size(); ++i)
    points[i].n = from_cgal(v[i]).n.normalized();
}

std::size_t orient_normals_mst(Oriented_points& points, unsigned int k)
{
  std::vector<PN> v = to_cgal(points);
  auto first_unoriented = CGAL::mst_orient_normals(v, k,
                                                   CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
                                                       .normal_map(CGAL::Second_of_pair_property_map<PN>()));
  const std::size_t unoriented = static_cast<std::size_t>(std::distance(first_unoriented, v.end()));
  points.clear();
  for(const PN& p : v)
    points.push_back(from_cgal(p));
  return unoriented;
}

std::vector<std::vector<std::uint32_t>> separate_parts(const Oriented_points& points, unsigned int k, double reach,
                                                       double& link)
{
  const std::size_t n = points.size();
  std::vector<std::vector<std::uint32_t>> parts;
  link = 0;
  if(n == 0)
    return parts;
  const PSRI::Point_index index(positions(points));
  // two passes over the neighbours (the median, then the links) rather than all of them kept
  std::vector<std::pair<std::uint32_t, double>> near;
  std::vector<double> kth(n, 0.);
  for(std::size_t i = 0; i < n; ++i)
  {
    index.knn_query(points[i].p, k + 1, near); // the point itself first
    kth[i] = near.empty() ? 0. : std::sqrt(near.back().second);
  }
  std::nth_element(kth.begin(), kth.begin() + n / 2, kth.end());
  link = reach * kth[n / 2];
  // union-find, the smaller index as the root
  std::vector<std::uint32_t> root(n);
  for(std::size_t i = 0; i < n; ++i)
    root[i] = static_cast<std::uint32_t>(i);
  auto find = [&](std::uint32_t i) {
    while(root[i] != i)
      i = root[i] = root[root[i]];
    return i;
  };
  for(std::size_t i = 0; i < n; ++i)
  {
    index.knn_query(points[i].p, k + 1, near);
    for(const auto& q : near)
      if(std::sqrt(q.second) <= link)
      {
        const std::uint32_t a = find(static_cast<std::uint32_t>(i)), b = find(q.first);
        if(a != b)
          root[std::max(a, b)] = std::min(a, b);
      }
  }
  std::vector<std::int64_t> part_of(n, -1);
  for(std::size_t i = 0; i < n; ++i)
  {
    const std::uint32_t r = find(static_cast<std::uint32_t>(i));
    if(part_of[r] < 0)
    {
      part_of[r] = static_cast<std::int64_t>(parts.size());
      parts.emplace_back();
    }
    parts[static_cast<std::size_t>(part_of[r])].push_back(static_cast<std::uint32_t>(i));
  }
  return parts;
}

std::size_t remove_outliers(Oriented_points& points, unsigned int k)
{
  if(points.size() <= k)
    return 0;
  // indices carried along, so that the kept points keep their order
  typedef std::pair<K::Point_3, std::size_t> PI;
  std::vector<PI> v;
  for(std::size_t i = 0; i < points.size(); ++i)
    v.emplace_back(K::Point_3(points[i].p.x(), points[i].p.y(), points[i].p.z()), i);
  const auto pm = CGAL::First_of_pair_property_map<PI>();
  // the mean distance to the same k neighbours as remove_outliers() measures: twice the mean distance
  // to 6 neighbours took 5% of a clean scan (99 points of a 2,000-point torus)
  const double spacing = CGAL::compute_average_spacing<CGAL::Sequential_tag>(v, k, CGAL::parameters::point_map(pm));
  auto first_removed = CGAL::remove_outliers<CGAL::Sequential_tag>(
      v, k, CGAL::parameters::point_map(pm).threshold_percent(5.).threshold_distance(2. * spacing));
  std::vector<std::uint8_t> keep(points.size(), 0);
  for(auto it = v.begin(); it != first_removed; ++it)
    keep[it->second] = 1;
  Oriented_points kept;
  for(std::size_t i = 0; i < points.size(); ++i)
    if(keep[i])
      kept.push_back(points[i]);
  const std::size_t removed = points.size() - kept.size();
  points.swap(kept);
  return removed;
}

Oriented_points degrade(const Oriented_points& truth, double diagonal, const Degradation& d)
{
  std::mt19937_64 rng(d.seed);
  std::uniform_real_distribution<double> U(0., 1.);
  std::normal_distribution<double> G(0., 1.);
  Oriented_points kept, reference;
  const double sigma = d.noise_fraction * diagonal;
  for(const Oriented_point& p : truth)
  {
    if(U(rng) >= d.keep_fraction)
      continue;
    Oriented_point q = p;
    if(sigma > 0)
      q.p += sigma * Vec3(G(rng), G(rng), G(rng));
    kept.push_back(q);
    reference.push_back(p);
  }
  if(d.normal_neighbors > 0 && kept.size() > d.normal_neighbors)
  {
    estimate_normals(kept, d.normal_neighbors);
    for(std::size_t i = 0; i < kept.size(); ++i)
      if(kept[i].n.dot(reference[i].n) < 0)
        kept[i].n = -kept[i].n;
  }
  return kept;
}

Metrics measure(const Oriented_points& output, const Oriented_points& truth,
                const std::function<double(const Vec3&)>& distance_to_surface)
{
  Metrics m;
  m.size = output.size();
  if(output.empty())
    return m;
  PSRI::Point_index out_index(positions(output));
  std::vector<double> cov(truth.size());
  std::vector<std::pair<std::uint32_t, double>> nn;
  for(std::size_t i = 0; i < truth.size(); ++i)
  {
    out_index.knn_query(truth[i].p, 1, nn);
    cov[i] = std::sqrt(nn.front().second);
  }
  m.coverage = rms(cov);
  std::vector<double> acc(output.size());
#pragma omp parallel for schedule(dynamic, 256)
  for(long long i = 0; i < static_cast<long long>(output.size()); ++i)
    acc[i] = distance_to_surface(output[i].p);
  m.accuracy = rms(acc);
  std::vector<double> sorted = acc;
  const std::size_t k99 = std::min(sorted.size() - 1, static_cast<std::size_t>(0.99 * double(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + k99, sorted.end());
  m.p99 = sorted[k99];
  PSRI::Point_index truth_index(positions(truth));
  double ang = 0;
  for(const Oriented_point& p : output)
  {
    truth_index.knn_query(p.p, 1, nn);
    const double c = std::max(-1., std::min(1., p.n.normalized().dot(truth[nn.front().first].n)));
    ang += std::acos(c) * 180. / 3.14159265358979323846;
  }
  m.mean_normal_error_deg = ang / double(output.size());
  return m;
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
