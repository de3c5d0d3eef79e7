// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Author(s) : The Point_set_super_resolution authors
//
// The settings of a run: what CGAL::super_resolve_point_set()'s named parameters give
// (read_settings(), the one place they are read and checked) and the evaluation's switches.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SETTINGS_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SETTINGS_H

#include <CGAL/Point_set_super_resolution/parameters.h>
#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>
#include <CGAL/Point_set_super_resolution/internal/Projection.h>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/tags.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace CGAL {

template <typename Point, typename Vector> class Point_set_3;

namespace Point_set_super_resolution {
namespace internal {

struct Settings;

/// Another scan of a multi-scan run, not registered with the one super-resolved: its points and normals and
/// its scan index (the value of the named parameter `scan_index_map`, for the report and the errors).
struct Source_scan
{
  long long scan_index = 0;
  std::vector<Vec3> points, normals;
};

/// Sees the pipeline's intermediate results, for diagnostics against a ground truth (the benchmark's
/// `--diagnose`). Each hook is called once, from one thread, after its stage; the default does nothing.
struct Stage_observer
{
  virtual ~Stage_observer() = default;
  /// after the similar-patch search; `s` holds the parameters the run resolved
  virtual void similar_patches(const Settings& /*s*/, const Patch_set& /*patches*/, const Point_index& /*index*/,
                               const std::vector<std::vector<Match>>& /*matches*/)
  {}
  /// after the super-resolved patches
  virtual void super_resolved_patches(const Super_resolved_surface& /*surface*/) {}
  /// after the projection of the candidates
  virtual void candidates(const std::vector<Vec3>& /*points*/) {}
};

/// Everything the pipeline needs, with the defaults resolved where they do not depend on the data.
struct Settings
{
  double patch_radius = 0;      // 0: 3 average spacings
  double similarity_radius = 0; // 0: from the data
  int lr_side = 0;              // 0: from the patch radius
  int sr_side = 0;              // 0: from the similarity weights
  std::size_t max_similar = 16;
  std::size_t output_count = 0; // 0: natural density
  bool robust = true;
  bool registration = true;
  bool kernel_heights = true;        // fine fields by kernel regression (else local linear, similar patches merged)
  bool anisotropic_kernel = true;    // the kernel longer along one-directional detail (ablation: false)
  bool wave_kernel = true;           // the waves of a periodic detail in the kernel (ablation: false)
  bool crease_kernel = true;         // a shorter kernel across a crease (ablation: false)
  bool relaxation = true;            // Lloyd's relaxation of the output on the surface (ablation: false)
  bool base_frames = true;           // quadrics fitted over three patch radii (ablation: false, over one)
  bool similar_prior = false;        // the similar patches' samples as the kernel's prior mean (ablation: true)
  bool merge_similar_samples = true; // stage 4b: fine fields refitted with the similar patches' samples
  Kernel_parameters kernel;          // resolved by the pipeline when kernel_heights
  int threads = 1;
  Stage_observer* observer = nullptr; ///< diagnostics only: does not change the result
};

/// `x` with its six significant digits, for messages (a scan may be in metres or in micrometres).
inline std::string significant(double x)
{
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", x);
  return buffer;
}

/// Whether `PointRange` carries normals that CGAL's named-parameter helper takes by default: a
/// `CGAL::Point_set_3` (its normal map, if it has one: check_default_normal_map()).
template <typename PointRange> struct Has_default_normal_map : std::false_type
{};
template <typename Point, typename Vector> struct Has_default_normal_map<Point_set_3<Point, Vector>> : std::true_type
{};
template <typename PointRange> void check_default_normal_map(const PointRange&) {}
template <typename Point, typename Vector> void check_default_normal_map(const Point_set_3<Point, Vector>& points)
{
  if(!points.has_normal_map())
    throw Invalid_input("the Point_set_3 has no normal map: add oriented normals (add_normal_map(), then e.g. "
                        "CGAL::jet_estimate_normals() and CGAL::mst_orient_normals()) or give a normal_map");
}

/// A named parameter's value as given (a `std::optional` of it is unwrapped: empty means absent), or
/// nothing when absent.
template <typename T, typename K> std::optional<T> given_value(const K& k)
{
  return static_cast<T>(k);
}
template <typename T, typename K> std::optional<T> given_value(const std::optional<K>& k)
{
  return k ? std::optional<T>(static_cast<T>(*k)) : std::nullopt;
}
template <typename T, typename NamedParameters, typename Tag>
std::optional<T> given_parameter(const NamedParameters& np, Tag tag)
{
  if constexpr(CGAL::parameters::is_default_parameter<NamedParameters, Tag>::value)
    return std::nullopt;
  else
    return given_value<T>(CGAL::parameters::get_parameter(np, tag));
}

/// The settings of `CGAL::super_resolve_point_set()` from its named parameters, checked: the one place
/// they are read. A parameter that is absent takes its automatic value (0 in the settings); one that is
/// given must be valid, 0 included.
template <typename ConcurrencyTag, typename NamedParameters> Settings read_settings(const NamedParameters& np)
{
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  Settings s;
  s.threads = 0; // absent: all cores (Sequential_tag: one)
  const auto length = [](const char* name, std::optional<double> v, double& to) {
    if(!v)
      return;
    if(!(*v > 0) || !std::isfinite(*v))
      throw Invalid_parameter(name, "must be a positive finite number, got " + significant(*v));
    to = *v;
  };
  // an integer in [lo, hi] (beyond hi too when hi < 0), or what the message says
  const auto integer = [](const char* name, std::optional<long long> v, long long lo, long long hi,
                          const std::string& what, auto& to) {
    if(!v)
      return;
    if(*v < lo || (hi >= 0 && *v > hi))
      throw Invalid_parameter(name, what + std::to_string(*v));
    to = static_cast<std::remove_reference_t<decltype(to)>>(*v);
  };
  length("patch_radius", given_parameter<double>(np, internal_np::patch_radius), s.patch_radius);
  length("similarity_radius", given_parameter<double>(np, internal_np::similarity_radius), s.similarity_radius);
  integer("number_of_low_resolution_bins", given_parameter<long long>(np, internal_np::number_of_low_resolution_bins),
          2, 64, "the grid side must be in [2, 64], got ", s.lr_side);
  integer("number_of_super_resolution_bins",
          given_parameter<long long>(np, internal_np::number_of_super_resolution_bins), 2, 256,
          "the grid side must be in [2, 256], got ", s.sr_side);
  if(s.lr_side > 0 && s.sr_side > 0 && s.sr_side < s.lr_side)
    throw Invalid_parameter("number_of_super_resolution_bins",
                            "must not be smaller than number_of_low_resolution_bins");
  integer("maximum_number_of_similar_patches",
          given_parameter<long long>(np, internal_np::maximum_number_of_similar_patches), 0, 4096,
          "must be in [0, 4096], got ", s.max_similar);
  integer("number_of_output_points", given_parameter<long long>(np, CGAL::internal_np::number_of_output_points), 0, -1,
          "must not be negative, got ", s.output_count);
  integer("number_of_threads", given_parameter<long long>(np, internal_np::number_of_threads), 0, 4096,
          "must be in [0, 4096], got ", s.threads);
  if(std::is_same<ConcurrencyTag, Sequential_tag>::value)
    s.threads = 1;
  s.robust = choose_parameter(get_parameter(np, internal_np::robust), true);
  s.registration = choose_parameter(get_parameter(np, internal_np::registration), true);
  s.merge_similar_samples = choose_parameter(get_parameter(np, internal_np::merge_similar_samples), true);
  const Evaluation_switches e =
      choose_parameter(get_parameter(np, internal_np::evaluation_switches), Evaluation_switches());
  s.kernel_heights = e.kernel_heights;
  s.anisotropic_kernel = e.anisotropic_kernel;
  s.wave_kernel = e.wave_kernel;
  s.crease_kernel = e.crease_kernel;
  s.relaxation = e.relaxation;
  s.base_frames = e.base_frames;
  s.similar_prior = e.similar_prior;
  s.observer = e.observer;
  return s;
}

/// The points and normals of `points` as the named parameters `np` map them (a `CGAL::Point_set_3`'s own
/// maps by default), in internal types.
template <typename ConcurrencyTag, typename PointRange, typename NamedParameters>
void read_oriented_points(const PointRange& points, const NamedParameters& np, std::vector<Vec3>& pts,
                          std::vector<Vec3>& nrm)
{
  typedef Point_set_processing_3_np_helper<PointRange, NamedParameters> NP_helper;
  typedef typename NP_helper::Const_point_map PointMap;
  typedef typename NP_helper::Normal_map NormalMap;
  typedef typename NP_helper::Geom_traits Kernel;
  typedef typename Kernel::Point_3 Point;
  typedef typename Kernel::Vector_3 Vector;

  // (NP_helper::has_normal_map() changed its signature in CGAL 6; this form works in 5.5 and 6)
  constexpr bool normals_given =
      !CGAL::parameters::is_default_parameter<NamedParameters, CGAL::internal_np::normal_t>::value;
  static_assert(normals_given || Has_default_normal_map<PointRange>::value,
                "Error: super_resolve_point_set() needs oriented normals: give a normal_map");
#ifndef _OPENMP
  static_assert(!std::is_same<ConcurrencyTag, Parallel_tag>::value,
                "Error: super_resolve_point_set<Parallel_tag>() needs OpenMP (compile with it, e.g. link "
                "OpenMP::OpenMP_CXX), or use Sequential_tag");
#endif
  if constexpr(!normals_given)
    check_default_normal_map(points);

  PointMap point_map = NP_helper::get_const_point_map(points, np);
  NormalMap normal_map = NP_helper::get_normal_map(points, np);
  pts.clear();
  nrm.clear();
  pts.reserve(points.size());
  nrm.reserve(points.size());
  for(const auto& e : points)
  {
    const Point& p = get(point_map, e);
    const Vector& v = get(normal_map, e);
    pts.emplace_back(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
    nrm.emplace_back(CGAL::to_double(v.x()), CGAL::to_double(v.y()), CGAL::to_double(v.z()));
  }
}

/// read_oriented_points(), and with the named parameter `scan_index_map` (multi-scan) the points of scan
/// index 0 only, those of every other index in `others` (one scan per index, in increasing index); without it
/// `others` is empty. Invalid_input when no point has the index 0.
template <typename ConcurrencyTag, typename PointRange, typename NamedParameters>
void read_scans(const PointRange& points, const NamedParameters& np, std::vector<Vec3>& pts, std::vector<Vec3>& nrm,
                std::vector<Source_scan>& others)
{
  read_oriented_points<ConcurrencyTag>(points, np, pts, nrm);
  others.clear();
  const auto scan_map = CGAL::parameters::get_parameter(np, internal_np::scan_index_map);
  if constexpr(!std::is_same<std::remove_cv_t<decltype(scan_map)>, CGAL::internal_np::Param_not_found>::value)
  {
    std::map<long long, std::size_t> slot; // scan index -> position in `others`
    std::vector<long long> index;
    index.reserve(pts.size());
    for(const auto& e : points)
    {
      const long long k = static_cast<long long>(get(scan_map, e));
      index.push_back(k);
      if(k != 0)
        slot.emplace(k, 0);
    }
    std::size_t position = 0;
    for(auto& s : slot)
    {
      s.second = position++;
      Source_scan scan;
      scan.scan_index = s.first;
      others.push_back(scan);
    }
    std::size_t kept = 0;
    for(std::size_t i = 0; i < pts.size(); ++i)
      if(index[i] == 0)
      {
        pts[kept] = pts[i];
        nrm[kept] = nrm[i];
        ++kept;
      }
      else
      {
        Source_scan& scan = others[slot[index[i]]];
        scan.points.push_back(pts[i]);
        scan.normals.push_back(nrm[i]);
      }
    pts.resize(kept);
    nrm.resize(kept);
    if(kept == 0)
      throw Invalid_input("no point has the scan index 0 (scan_index_map): the scan to super-resolve");
  }
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL

#endif // CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SETTINGS_H
