// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/qsr.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/super_resolve_point_set.h>

#include <boost/function_output_iterator.hpp>

namespace psr {

double orientation_conflict_fraction(const Oriented_points& points)
{
  namespace PSRI = CGAL::Point_set_super_resolution::internal;
  std::vector<PSRI::Vec3> p, n;
  for(const Oriented_point& q : points)
    if(q.p.allFinite() && q.n.allFinite() && q.n.norm() > 0)
    {
      p.push_back(q.p);
      n.push_back(q.n.normalized());
    }
  if(p.size() < 8)
    return 0.;
  const PSRI::Point_index index(p);
  return PSRI::orientation_conflict_fraction(p, n, index, PSRI::available_threads());
}

namespace {

typedef CGAL::Exact_predicates_inexact_constructions_kernel Kernel;

/// Readable property maps of an Oriented_point's position and normal, as the kernel's types.
struct Position_map
{
  typedef Oriented_point key_type;
  typedef Kernel::Point_3 value_type;
  typedef value_type reference;
  typedef boost::readable_property_map_tag category;
  friend value_type get(Position_map, const Oriented_point& q) { return value_type(q.p.x(), q.p.y(), q.p.z()); }
};
struct Normal_map
{
  typedef Oriented_point key_type;
  typedef Kernel::Vector_3 value_type;
  typedef value_type reference;
  typedef boost::readable_property_map_tag category;
  friend value_type get(Normal_map, const Oriented_point& q) { return value_type(q.n.x(), q.n.y(), q.n.z()); }
};

/// A point of a multi-scan call, with its scan's index (0: the scan super-resolved).
struct Scanned_point
{
  Oriented_point q;
  long long scan = 0;
};
struct Scanned_position_map
{
  typedef Scanned_point key_type;
  typedef Kernel::Point_3 value_type;
  typedef value_type reference;
  typedef boost::readable_property_map_tag category;
  friend value_type get(Scanned_position_map, const Scanned_point& s) { return get(Position_map(), s.q); }
};
struct Scanned_normal_map
{
  typedef Scanned_point key_type;
  typedef Kernel::Vector_3 value_type;
  typedef value_type reference;
  typedef boost::readable_property_map_tag category;
  friend value_type get(Scanned_normal_map, const Scanned_point& s) { return get(Normal_map(), s.q); }
};
struct Scan_map
{
  typedef Scanned_point key_type;
  typedef long long value_type;
  typedef value_type reference;
  typedef boost::readable_property_map_tag category;
  friend value_type get(Scan_map, const Scanned_point& s) { return s.scan; }
};

/// Calls `f` with the named parameters of `o` (those it leaves absent, absent), without the point and normal
/// maps.
template <typename F> void with_settings(const Qsr_options& o, Report* report, F&& f)
{
  namespace PSRP = CGAL::Point_set_super_resolution::parameters;
  f(PSRP::patch_radius(o.patch_radius)
        .similarity_radius(o.similarity_radius)
        .number_of_low_resolution_bins(o.lr_side)
        .number_of_super_resolution_bins(o.sr_side)
        .maximum_number_of_similar_patches(o.max_similar)
        .robust(o.robust)
        .registration(o.registration)
        .merge_similar_samples(o.merge_similar_samples)
        .number_of_threads(o.threads)
        .report(report)
        .evaluation_switches(o.evaluation)
        .number_of_output_points(o.output_count)
        .callback(o.callback));
}

/// Calls `f` with the named parameters of `o` and the maps of an Oriented_point.
template <typename F> void with_named_parameters(const Qsr_options& o, Report* report, F&& f)
{
  with_settings(o, report, [&](const auto& np) { f(np.point_map(Position_map()).normal_map(Normal_map())); });
}

} // namespace

Oriented_points super_resolve(const Oriented_points& input, const Qsr_options& o, Report* report)
{
  Oriented_points result;
  auto out = boost::make_function_output_iterator([&](const std::pair<Kernel::Point_3, Kernel::Vector_3>& q) {
    result.push_back(
        Oriented_point{Vec3(q.first.x(), q.first.y(), q.first.z()), Vec3(q.second.x(), q.second.y(), q.second.z())});
  });
  with_named_parameters(o, report,
                        [&](const auto& np) { CGAL::super_resolve_point_set<CGAL::Parallel_tag>(input, out, np); });
  return result;
}

Oriented_points super_resolve_scans(const std::vector<Oriented_points>& scans, const Qsr_options& o, Report* report)
{
  std::vector<Scanned_point> all;
  for(std::size_t k = 0; k < scans.size(); ++k)
    for(const Oriented_point& q : scans[k])
      all.push_back(Scanned_point{q, static_cast<long long>(k)});
  Oriented_points result;
  auto out = boost::make_function_output_iterator([&](const std::pair<Kernel::Point_3, Kernel::Vector_3>& q) {
    result.push_back(
        Oriented_point{Vec3(q.first.x(), q.first.y(), q.first.z()), Vec3(q.second.x(), q.second.y(), q.second.z())});
  });
  with_settings(o, report, [&](const auto& np) {
    CGAL::super_resolve_point_set<CGAL::Parallel_tag>(
        all, out, np.point_map(Scanned_position_map()).normal_map(Scanned_normal_map()).scan_index_map(Scan_map()));
  });
  return result;
}

Report estimate_parameters(const Oriented_points& input, const Qsr_options& o)
{
  Report report;
  with_named_parameters(o, nullptr, [&](const auto& np) {
    report = CGAL::estimate_super_resolution_parameters<CGAL::Parallel_tag>(input, np);
  });
  return report;
}

void check_options(const Qsr_options& o)
{
  with_named_parameters(o, nullptr, [](const auto& np) {
    CGAL::Point_set_super_resolution::internal::read_settings<CGAL::Parallel_tag>(np);
  });
}

} // namespace psr
