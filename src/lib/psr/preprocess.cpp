// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/preprocess.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_super_resolution/internal/Point_index.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>
#include <CGAL/remove_outliers.h>

#include <algorithm>
#include <cmath>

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
} // namespace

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

} // namespace psr
