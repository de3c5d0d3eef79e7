// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/evaluation.h"

#include <CGAL/Point_set_super_resolution/internal/Point_index.h>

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
namespace PSRI = CGAL::Point_set_super_resolution::internal;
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

Multi_scan make_multi_scan(const Oriented_points& truth, double diagonal, const Multi_scan_options& o)
{
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> U(0., 1.);
  std::normal_distribution<double> G(0., 1.);
  Multi_scan m;
  std::vector<Vec3> facing_normal(truth.size());
  for(std::size_t i = 0; i < truth.size(); ++i)
    facing_normal[i] = truth[i].n;
  if(o.smoothing_radius > 0)
  {
    const PSRI::Point_index index(positions(truth));
#pragma omp parallel
    {
      std::vector<std::uint32_t> near;
#pragma omp for schedule(dynamic, 256)
      for(long long i = 0; i < static_cast<long long>(truth.size()); ++i)
      {
        index.radius_query(truth[i].p, o.smoothing_radius, near);
        Vec3 sum = Vec3::Zero();
        for(std::uint32_t j : near)
          sum += truth[j].n;
        if(sum.norm() > 0)
          facing_normal[i] = sum.normalized();
      }
    }
  }
  const double golden = 3.14159265358979323846 * (3. - std::sqrt(5.));
  for(std::size_t k = 0; k < o.scans; ++k)
  {
    // the golden-angle spiral over the sphere of directions, scan k its k-th point
    const double z = 1. - (2. * double(k) + 1.) / double(o.scans), r = std::sqrt(std::max(0., 1. - z * z));
    const Vec3 view = Vec3(r * std::cos(golden * double(k)), r * std::sin(golden * double(k)), z).normalized();
    Oriented_points seen;
    for(std::size_t i = 0; i < truth.size(); ++i)
      if(facing_normal[i].dot(view) > o.facing)
        seen.push_back(truth[i]);
    Degradation d;
    d.keep_fraction = o.keep_fraction * (k == 0 ? 1. : 0.75 + 0.5 * U(rng));
    d.noise_fraction = o.noise_fraction * (k == 0 ? 1. : 0.75 + 0.5 * U(rng));
    d.seed = o.seed * 1000 + k;
    Oriented_points scan = degrade(seen, diagonal, d);
    if(k == 0)
      m.target_truth = seen;
    else
    {
      // a random rotation (a uniform unit quaternion) and a translation of up to 10 diagonals
      const Eigen::Quaterniond q = Eigen::Quaterniond(G(rng), G(rng), G(rng), G(rng)).normalized();
      const Eigen::Matrix3d R = q.toRotationMatrix();
      const Vec3 t = 10. * diagonal * Vec3(2. * U(rng) - 1., 2. * U(rng) - 1., 2. * U(rng) - 1.);
      for(Oriented_point& p : scan)
      {
        p.p = R * p.p + t;
        p.n = R * p.n;
      }
    }
    m.scans.push_back(std::move(scan));
  }
  return m;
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

} // namespace psr
