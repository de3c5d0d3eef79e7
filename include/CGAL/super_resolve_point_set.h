// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Author(s) : The Point_set_super_resolution authors

#ifndef CGAL_SUPER_RESOLVE_POINT_SET_H
#define CGAL_SUPER_RESOLVE_POINT_SET_H

#include <CGAL/Point_set_super_resolution/parameters.h>
#include <CGAL/Point_set_super_resolution/internal/Descriptor.h>
#include <CGAL/Point_set_super_resolution/internal/Memory.h>
#include <CGAL/Point_set_super_resolution/internal/Parallel.h>
#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>
#include <CGAL/Point_set_super_resolution/internal/Poisson_resampling.h>
#include <CGAL/Point_set_super_resolution/internal/Projection.h>
#include <CGAL/Point_set_super_resolution/internal/Similar_samples.h>
#include <CGAL/Point_set_super_resolution/internal/Similarity_search.h>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/Point_set_processing_3/internal/Callback_wrapper.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/Real_timer.h>
#include <CGAL/tags.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iterator>
#include <limits>
#include <new>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace CGAL {

template <typename Point, typename Vector> class Point_set_3;

/// \cond SKIP_IN_MANUAL
namespace Point_set_super_resolution {
namespace internal {

struct Settings;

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
  bool kernel_heights = true;         // fine fields by kernel regression (else local linear, similar patches merged)
  bool anisotropic_kernel = true;     // the kernel longer along one-directional detail (ablation: false)
  bool wave_kernel = true;            // the waves of a periodic detail in the kernel (ablation: false)
  bool base_frames = true;            // quadrics fitted over three patch radii (ablation: false, over one)
  bool similar_prior = false;         // the similar patches' samples as the kernel's prior mean (ablation: true)
  bool merge_similar_samples = false; // stage 4b: fine fields refitted with the similar patches' samples
  Kernel_parameters kernel;           // resolved by the pipeline when kernel_heights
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

/// The corners of the axis-aligned bounding box of `points` (not empty).
inline void bounding_box(const std::vector<Vec3>& points, Vec3& lo, Vec3& hi)
{
  lo = hi = points[0];
  for(const Vec3& p : points)
  {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
}

/// Refuses point sets that span less than a surface: too few, identical or collinear points, or
/// coordinates at a scale the fits' powers of distances leave double precision at (spans over 1e30 or
/// under 1e-30: a 2,000-point torus is fitted at every scale from 1e-40 to 1e30 and at neither 1e-50 nor 1e40).
inline void check_spread(const std::vector<Vec3>& points)
{
  if(points.size() < 10)
    throw Invalid_input("at least 10 points with finite coordinates and normals are needed, got " +
                        std::to_string(points.size()));
  // halves, so that neither the centre nor the extent overflows at any finite coordinate
  Vec3 lo, hi;
  bounding_box(points, lo, hi);
  const Vec3 centre = 0.5 * lo + 0.5 * hi;
  const double half_extent = (0.5 * hi - 0.5 * lo).maxCoeff();
  if(!(half_extent > 0))
    throw Invalid_input("all points are identical");
  if(half_extent > 0.5e30 || half_extent < 0.5e-30)
    throw Invalid_input("the points span " + significant(2 * half_extent) +
                        ": the fits' powers of distances leave double precision at that scale (spans from 1e-30 "
                        "to 1e30 are handled); rescale the coordinates");
  // the covariance of the points scaled to [-1, 1]
  Vec3 mean = Vec3::Zero();
  for(const Vec3& p : points)
    mean += (0.5 * p - 0.5 * centre) / half_extent;
  mean /= double(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for(const Vec3& p : points)
  {
    const Vec3 q = (0.5 * p - 0.5 * centre) / half_extent - mean;
    cov += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues(); // ascending
  if(!(ev[1] > 1e-12 * ev[2]))
    throw Invalid_input("all points are collinear: there is no surface to fit");
}

/// The surface's area, from the density at each point: pi d_8^2 / 8 per point, `d_8` its distance to its
/// 8th neighbour (each share clamped to 4 times the median share, so that outliers do not inflate it).
inline double surface_area(const std::vector<Vec3>& points, const Point_index& index)
{
  const std::size_t n = points.size();
  std::vector<double> share(n);
  std::vector<std::pair<std::uint32_t, double>> nn;
  for(std::size_t i = 0; i < n; ++i)
  {
    index.knn_query(points[i], 9, nn); // the point itself and 8 neighbours
    share[i] = CGAL_PI * nn.back().second / 8.;
  }
  std::vector<double> sorted = share;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double cap = 4. * sorted[n / 2];
  double area = 0;
  for(double a : share)
    area += std::min(a, cap);
  return area;
}

/// What one pass over the 6 nearest neighbours of every point measures.
struct Neighbourhood_statistics
{
  /// per point, the quantity `CGAL::compute_average_spacing()` averages with 6 neighbours (the distances
  /// to the point itself and its 6 nearest neighbours, averaged over 7), averaged over the points whose
  /// own spacing is at most 4 times the median one. On clean data no point is left out and it is CGAL's
  /// value; far outliers, whose spacing is huge, do not inflate it.
  double average_spacing = 0;
  /// the fraction of pairs (a point, one of its 6 nearest neighbours lying near its tangent plane) whose
  /// normals point to opposite sides: n_i . n_j < -0.5. Oriented normals give 0 away from sheets closer
  /// than the spacing; normals with random signs give about 0.5.
  double orientation_conflict_fraction = 0;
};

/// Both statistics in one pass, on `threads` threads (the result does not depend on it). Polls
/// `progress` for cancellation (and reports to it: give it a stage of zero width to keep the
/// caller's progress where it is).
inline Neighbourhood_statistics neighbourhood_statistics(const std::vector<Vec3>& points,
                                                         const std::vector<Vec3>& normals, const Point_index& index,
                                                         int threads, Progress& progress)
{
  const std::size_t n = points.size();
  std::vector<double> sp(n, 0.);
  std::vector<std::uint8_t> pairs(n, 0), conflicts(n, 0);
  std::vector<std::vector<std::pair<std::uint32_t, double>>> nn(static_cast<std::size_t>(std::max(threads, 1)));
  parallel_for(n, std::max(threads, 1), progress, [&](std::size_t i, int t) {
    index.knn_query(points[i], 7, nn[t]); // the point itself and 6 neighbours, averaged over 7 as CGAL does
    double sum = 0;
    for(const auto& d : nn[t])
    {
      sum += std::sqrt(d.second);
      const std::uint32_t j = d.first;
      if(j == i)
        continue;
      const Vec3 e = points[j] - points[i];
      if(std::abs(normals[i].dot(e)) > 0.5 * e.norm())
        continue; // across the surface rather than along it
      ++pairs[i];
      if(normals[i].dot(normals[j]) < -0.5)
        ++conflicts[i];
    }
    sp[i] = nn[t].empty() ? 0. : sum / double(nn[t].size());
  });
  Neighbourhood_statistics st;
  if(n == 0 || progress.cancelled())
    return st;
  std::vector<double> sorted = sp;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double cap = 4. * sorted[sorted.size() / 2];
  double sum = 0;
  std::size_t count = 0, pair_count = 0, conflict_count = 0;
  for(std::size_t i = 0; i < n; ++i)
  {
    if(sp[i] <= cap)
    {
      sum += sp[i];
      ++count;
    }
    pair_count += pairs[i];
    conflict_count += conflicts[i];
  }
  st.average_spacing = count ? sum / double(count) : 0.;
  st.orientation_conflict_fraction = pair_count ? double(conflict_count) / double(pair_count) : 0.;
  return st;
}

/// `Neighbourhood_statistics::orientation_conflict_fraction` alone.
inline double orientation_conflict_fraction(const std::vector<Vec3>& points, const std::vector<Vec3>& normals,
                                            const Point_index& index, int threads = 1)
{
  Progress none(nullptr);
  return neighbourhood_statistics(points, normals, index, threads, none).orientation_conflict_fraction;
}

/// The pipeline on one scan of clean points (finite, unit normals), in internal types.
/// Returns false when cancelled.
inline bool super_resolve_clean(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, Settings s,
                                Progress& progress, Super_resolution_report& report, std::vector<Vec3>& out_points,
                                std::vector<Vec3>& out_normals)
{
  CGAL::Real_timer timer;
  auto stage_done = [&](const char* name) {
    report.stage_seconds.emplace_back(name, timer.time());
    timer.reset();
  };
  timer.start();
  check_spread(points);
  const std::size_t n = points.size();
  const int threads = s.threads;

  // parameters from the data
  Point_index index(points);
  progress.begin_stage(0., 0.); // cancellable, and the progress stays at 0
  const Neighbourhood_statistics stats = neighbourhood_statistics(points, normals, index, threads, progress);
  if(progress.cancelled())
    return false;
  const double spacing = stats.average_spacing;
  if(!(spacing > 0) || !std::isfinite(spacing))
    throw Invalid_input("the average spacing of the points is zero");
  report.average_spacing = spacing;
  report.orientation_conflict_fraction = stats.orientation_conflict_fraction;
  if(report.orientation_conflict_fraction > maximum_orientation_conflict_fraction)
    throw Invalid_input("the normals are not consistently oriented: " +
                        std::to_string(static_cast<int>(std::lround(100 * report.orientation_conflict_fraction))) +
                        "% of neighbouring normals point to opposite sides of the surface; orient them first, "
                        "e.g. with CGAL::mst_orient_normals()");
  // stage 4b runs (and widens the default patches)
  const bool merge = s.merge_similar_samples && s.kernel_heights && s.max_similar > 0;
  if(s.patch_radius == 0)
  {
    s.patch_radius = 3. * spacing;
    if(merge)
      // the curvature of the frames a default run fits, over three patch radii
      s.patch_radius =
          merge_patch_radius(spacing, median_frames(points, normals, index, 3. * s.patch_radius).curvature);
  }
  if(s.lr_side == 0)
  {
    // m_lr^2 = the mean number of points within the patch radius (paper section 7.1)
    const std::size_t stride = std::max<std::size_t>(1, n / 2000);
    std::vector<std::uint32_t> nb;
    double sum = 0;
    std::size_t cnt = 0;
    for(std::size_t i = 0; i < n; i += stride, ++cnt)
    {
      index.radius_query(points[i], s.patch_radius, nb);
      sum += double(nb.size());
    }
    s.lr_side = std::max(3, std::min(16, static_cast<int>(std::lround(std::sqrt(sum / double(cnt))))));
    if(s.sr_side > 0 && s.sr_side < s.lr_side)
      s.lr_side = s.sr_side;
  }
  // Refuse what cannot fit: here, before the large allocations, if even the smallest fine grid the
  // run can choose (m_sr >= m_lr) would not fit; once m_sr is known (after the similar patches), with it.
  double samples_per_patch = 0;
  {
    std::vector<std::uint32_t> nb;
    const std::size_t stride = std::max<std::size_t>(1, n / 200);
    double gathered = 0, cnt = 0;
    Patch_parameters probe;
    probe.radius = s.patch_radius;
    probe.lr_side = s.lr_side;
    for(std::size_t i = 0; i < n; i += stride, ++cnt)
    {
      index.radius_query(points[i], probe.gather_radius(), nb);
      gathered += double(nb.size());
    }
    samples_per_patch = gathered / cnt;
  }
  // the peak for fine grid side `sr`, and what of it is still to be allocated after the similar patches;
  // the output's size is known: the given one, or one point per fine bin over the surface (stage 5), at
  // most 1.3 n (m_sr / m_lr)^2 (a patch radius far below the spacing, which no patch can be fitted with and
  // is refused for it, would otherwise ask for trillions of points and be refused for memory)
  const double area = surface_area(points, index);
  auto output_bound = [&](int sr) {
    const double d_sr = sr_grid(s.patch_radius, sr).bin_width;
    return s.output_count > 0 ? double(s.output_count)
                              : std::min(std::round(area / (d_sr * d_sr)),
                                         1.3 * double(n) * double(sr * sr) / double(s.lr_side * s.lr_side));
  };
  auto check_memory = [&](int sr, bool after_similar_patches) {
    const std::size_t out = static_cast<std::size_t>(output_bound(sr));
    const double need = estimated_peak_bytes(n, samples_per_patch, s.lr_side, sr, s.max_similar, out);
    const double held = after_similar_patches
                            ? estimated_bytes_held_before_synthesis(n, samples_per_patch, s.lr_side, s.max_similar)
                            : 0.;
    report.estimated_memory_bytes = need;
    const double have = available_bytes();
    if(need - held > have)
      throw Insufficient_memory("this run needs about " + gibibytes(need) + " and " + gibibytes(have + held) +
                                " are available (" + std::to_string(n) + " points, " + std::to_string(sr) +
                                "^2 fine bins, " + std::to_string(out) + " output points)");
  };
  check_memory(s.sr_side > 0 ? s.sr_side : s.lr_side, false);
  Patch_parameters pp;
  pp.radius = s.patch_radius;
  pp.lr_side = s.lr_side;
  pp.robust = s.robust;
  if(!s.base_frames)
    pp.frame_radius = s.patch_radius;
  const double frame_residual = median_frame_residual(points, normals, index, s.patch_radius);
  report.median_frame_residual = frame_residual / spacing;
  pp.robust_frames = s.robust && frames_need_l1(frame_residual, spacing);
  report.robust_frames = pp.robust_frames;
  report.patch_radius = s.patch_radius;
  report.number_of_low_resolution_bins = s.lr_side;
  report.robust = s.robust;
  report.registration = s.registration;
  report.maximum_number_of_similar_patches = static_cast<unsigned int>(s.max_similar);
  report.number_of_threads = threads;
  stage_done("parameters");

  // stages 1 and 2: frames and descriptors
  progress.begin_stage(0.0, 0.25);
  Patch_set patches;
  build_patch_set(points, normals, index, pp, threads, progress, patches);
  if(progress.cancelled())
    return false;
  std::size_t valid_patches = 0;
  for(std::uint8_t v : patches.patch_valid)
    valid_patches += v;
  report.number_of_patches = valid_patches;
  if(valid_patches == 0)
  {
    Vec3 lo, hi;
    bounding_box(points, lo, hi);
    const double diagonal = (hi - lo).norm();
    if(s.patch_radius > 0.5 * diagonal)
      throw Invalid_input("no patch could be fitted: the patch radius (" + significant(s.patch_radius) +
                          ") is larger than the point set (its bounding box's diagonal is " + significant(diagonal) +
                          "); a patch is a small part of the surface");
    throw Invalid_input("no patch could be fitted: the patch radius (" + significant(s.patch_radius) +
                        ") holds fewer than 6 points around every point, or the points are degenerate");
  }
  stage_done("frames and descriptors");

  // stage 3: similar patches
  progress.begin_stage(0.25, 0.05);
  const std::vector<const Patch_set*> sources{&patches};
  Descriptor_index dindex(sources);
  if(s.similarity_radius == 0)
  {
    // the median over patches of the distance to their 8th most similar patch
    const std::size_t stride = std::max<std::size_t>(1, n / 1000);
    const std::size_t samples = (n + stride - 1) / stride;
    std::vector<double> kth(samples, std::numeric_limits<double>::quiet_NaN());
    std::vector<std::vector<Match>> m(threads);
    parallel_for(samples, threads, progress, [&](std::size_t k, int t) {
      const std::size_t i = k * stride;
      if(!patches.patch_valid[i])
        return;
      dindex.query(0, static_cast<std::uint32_t>(i), std::numeric_limits<double>::infinity(), 8, m[t]);
      if(m[t].size() == 8)
        kth[k] = m[t].back().distance;
    });
    if(progress.cancelled())
      return false;
    kth.erase(std::remove_if(kth.begin(), kth.end(), [](double x) { return !std::isfinite(x); }), kth.end());
    if(kth.empty())
      s.similarity_radius = 1e-3 * s.patch_radius;
    else
    {
      std::nth_element(kth.begin(), kth.begin() + kth.size() / 2, kth.end());
      s.similarity_radius = std::max(kth[kth.size() / 2], 1e-9 * s.patch_radius);
    }
  }
  report.similarity_radius = s.similarity_radius;
  stage_done("similarity radius");
  progress.begin_stage(0.3, 0.2);
  std::vector<std::vector<Match>> matches(n);
  std::vector<double> weight_sum(n, 0.);
  std::vector<std::uint8_t> approximate(n, 0);
  parallel_for(n, threads, progress, [&](std::size_t i, int) {
    if(!patches.patch_valid[i] || s.max_similar == 0)
      return;
    std::vector<Match>& mi = matches[i];
    approximate[i] = !dindex.query(0, static_cast<std::uint32_t>(i), s.similarity_radius, s.max_similar, mi);
    for(Match& m : mi)
    {
      m.weight = static_cast<float>(similarity_weight(m.distance, s.similarity_radius));
      if(s.registration)
        register_descriptors(patches.descriptor(i), patches.descriptor_valid(i), patches.descriptor(m.patch),
                             patches.descriptor_valid(m.patch), patches.lr_grid, m.flipped, m);
      weight_sum[i] += m.weight;
    }
  });
  if(progress.cancelled())
    return false;
  double sum_w = 0, sum_c = 0;
  for(std::size_t i = 0; i < n; ++i)
    if(patches.patch_valid[i])
    {
      sum_w += 1. + weight_sum[i];
      sum_c += double(matches[i].size());
    }
  report.number_of_approximate_searches =
      static_cast<std::size_t>(std::count(approximate.begin(), approximate.end(), std::uint8_t(1)));
  report.mean_similarity_weight_sum = sum_w / double(valid_patches);
  report.mean_number_of_similar_patches = sum_c / double(valid_patches);
  if(s.sr_side == 0)
  {
    // m_sr = sqrt(K) m_lr (paper section 7.1), from the low resolution up to three times it (K = 9): the
    // fine grid and its cost grow as m_sr^2
    const double K = report.mean_similarity_weight_sum;
    s.sr_side = static_cast<int>(std::lround(std::sqrt(K) * s.lr_side));
    s.sr_side = std::max(s.lr_side, std::min(3 * s.lr_side, s.sr_side));
  }
  report.number_of_super_resolution_bins = s.sr_side;
  check_memory(s.sr_side, true);
  // the kernel of the fine heights, by leave-one-out over the patches' own samples
  if(s.kernel_heights)
    s.kernel = choose_kernel(patches, s.patch_radius, spacing, 150);
  s.kernel.anisotropic = s.anisotropic_kernel;
  s.kernel.waves = s.wave_kernel;
  report.kernel_length = s.kernel.length;
  report.kernel_nugget = s.kernel.length > 0 ? s.kernel.nugget : 0.;
  if(s.observer)
    s.observer->similar_patches(s, patches, index, matches);
  stage_done("similar patches");

  // stage 4: super-resolved patches (and 4b, when asked, shares its span of the progress)
  progress.begin_stage(0.5, merge ? 0.1 : 0.25);
  Super_resolved_surface surface;
  surface.patches = &patches;
  surface.centres = &index;
  surface.grid = sr_grid(s.patch_radius, s.sr_side);
  surface.sigma = proximity_scale(patches.lr_grid.bin_width);
  const int nsr = surface.grid.size();
  surface.heights.assign(n * nsr, 0.f);
  surface.bin_valid.assign(n * nsr, 0);
  surface.patch_valid.assign(n, 0);
  if(merge && s.kernel.length > 0)
    surface.anisotropy.assign(n, Kernel_anisotropy());
  {
    struct Ws
    {
      std::vector<Weighted_sample> scratch;
      Height_field_workspace hf;
      Height_field field;
    };
    std::vector<Ws> ws(threads);
    const std::vector<std::uint32_t> no_sets;
    std::vector<std::uint8_t> used_similar(n, 0);
    parallel_for(n, threads, progress, [&](std::size_t i, int t) {
      if(!patches.patch_valid[i])
        return;
      Height_field& f = ws[t].field;
      // The kernel field takes the similar patches' samples as its prior mean only when asked: the
      // leave-one-out test that admits the prior patch by patch lets in priors that are worse, and
      // without them the shapes are as accurate (the knurled torus at 0.1% noise 1% less) or more (10,000 points,
      // period 4: up to 4% on the textures, 12% on the smooth torus at 0.01% noise and 28% at 0.1%; doc/results.md,
      // session 12). The similar patches still set the fine grid (m_sr, from their weights).
      std::vector<Match> none;
      std::vector<Match>& used = s.kernel_heights && !s.similar_prior ? none : matches[i];
      used_similar[i] = synthesize_patch(sources, 0, static_cast<std::uint32_t>(i), used, no_sets, surface.grid,
                                         s.robust, 0, patches.lr_grid.bin_width, f, ws[t].scratch, ws[t].hf, s.kernel,
                                         surface.anisotropy.empty() ? nullptr : &surface.anisotropy[i]);
      if(f.number_of_valid_bins() == 0)
        return;
      surface.patch_valid[i] = 1;
      std::copy(f.height.begin(), f.height.end(), surface.heights.begin() + i * nsr);
      std::copy(f.valid.begin(), f.valid.end(), surface.bin_valid.begin() + i * nsr);
    });
    report.number_of_patches_using_similar_patches =
        static_cast<std::size_t>(std::count(used_similar.begin(), used_similar.end(), std::uint8_t(1)));
  }
  if(progress.cancelled())
    return false;
  std::vector<std::vector<Match>>().swap(matches);
  if(merge)
  {
    stage_done("super-resolved patches");
    // stage 4b: the similar patches found again on the fine fields, in every orientation, lend their samples
    progress.begin_stage(0.6, 0.15);
    // two fifths of the patches, spread over the surface, refitted within 5 spacings of their centres; the
    // projection combines those, as many of them as it did of all the patches
    const std::vector<std::uint8_t> refit =
        spread_patches(points, index, surface.patch_valid, merge_patch_spacing * spacing);
    Similar_samples_parameters merge_parameters;
    merge_parameters.refit = &refit;
    merge_parameters.fit_radius = merge_fit_spacings * spacing;
    const Similar_samples_summary summary =
        merge_similar_samples(patches, surface, s.kernel, s.robust, merge_parameters, threads, progress);
    if(progress.cancelled())
      return false;
    const std::size_t combined = static_cast<std::size_t>(std::count(refit.begin(), refit.end(), std::uint8_t(1)));
    surface.combined = refit;
    surface.k = static_cast<unsigned int>(std::min<double>(
        double(n), std::lround(double(surface.k) * double(n) / double(std::max<std::size_t>(1, combined)))));
    report.number_of_patches_with_merged_samples = summary.patches_merged;
    report.mean_number_of_merged_samples = summary.mean_similar_samples;
  }
  if(s.observer)
    s.observer->super_resolved_patches(surface);
  stage_done(merge ? "merged similar samples" : "super-resolved patches");

  // stage 5: candidates projected onto the super-resolved surface
  progress.begin_stage(0.75, 0.2);
  const double d_sr = surface.grid.bin_width;
  const double natural = area / (d_sr * d_sr); // one point per fine bin
  const std::size_t target = s.output_count > 0 ? s.output_count : static_cast<std::size_t>(std::lround(natural));
  // about three candidates per output point, as dense everywhere: a jittered grid over each input
  // point's restricted Voronoi cell
  const double candidate_spacing = std::sqrt(area / (3. * double(std::max<std::size_t>(target, 1))));
  std::vector<std::vector<Vec3>> cand_p(n), cand_n(n);
  std::vector<std::uint8_t> kept_input(n, 0);
  {
    struct Ws
    {
      std::vector<Vec3> c;
      std::vector<std::pair<std::uint32_t, double>> nn;
      Super_resolved_surface::Workspace pw;
    };
    std::vector<Ws> ws(threads);
    const double max_move = patches.lr_grid.bin_width;
    parallel_for(n, threads, progress, [&](std::size_t i, int t) {
      ws[t].c.clear();
      index.knn_query(points[i], 1 + hull_neighbours, ws[t].nn); // the point itself first
      Local_frame f = patches.frames[i];
      if(!surface.patch_valid[i])
      {
        // no fine field: the tangent plane of its normal, projected onto its neighbours' patches
        f = Local_frame();
        f.origin = points[i];
        f.n = normals[i].normalized();
        f.t1 = f.n.unitOrthogonal();
        f.t2 = f.n.cross(f.t1);
      }
      // a cell reaches the distance to the 8th nearest neighbour at most (its border is cut by
      // cell_candidates())
      const double reach = std::sqrt(ws[t].nn[std::min<std::size_t>(8, ws[t].nn.size() - 1)].second);
      cell_candidates(surface, i, f, points, ws[t].nn, candidate_spacing, std::min(s.patch_radius, reach), ws[t].c);
      for(const Vec3& c : ws[t].c)
      {
        Vec3 p, nn;
        if(!surface.project(c, p, nn, ws[t].pw))
          continue;
        if((p - c).norm() > max_move)
          continue;
        cand_p[i].push_back(p);
        cand_n[i].push_back(nn);
      }
      std::size_t close = 0; // of its 12 nearest, within the patch radius: an isolated point is an outlier
      for(std::size_t q = 0; q < std::min(1 + cell_neighbours, ws[t].nn.size()); ++q)
        close += ws[t].nn[q].first != i && ws[t].nn[q].second <= s.patch_radius * s.patch_radius;
      if(cand_p[i].empty() && close >= 6)
      {
        // no patch serves this cell of a surface: the input point itself covers it
        kept_input[i] = 1;
        cand_p[i].push_back(points[i]);
        cand_n[i].push_back(normals[i].normalized());
      }
    });
  }
  if(progress.cancelled())
    return false;
  report.number_of_input_points_kept =
      static_cast<std::size_t>(std::count(kept_input.begin(), kept_input.end(), std::uint8_t(1)));
  std::vector<Vec3> cp, cn;
  for(std::size_t i = 0; i < n; ++i)
  {
    cp.insert(cp.end(), cand_p[i].begin(), cand_p[i].end());
    cn.insert(cn.end(), cand_n[i].begin(), cand_n[i].end());
    std::vector<Vec3>().swap(cand_p[i]);
    std::vector<Vec3>().swap(cand_n[i]);
  }
  report.number_of_candidates = cp.size();
  if(s.observer)
    s.observer->candidates(cp);
  stage_done("projection");

  // stage 6: resampling
  progress.begin_stage(0.95, 0.05);
  std::vector<std::uint32_t> kept;
  if(s.output_count == 0)
  {
    report.resampling_method = "sample elimination to a radius";
    kept = eliminate_samples(cp, 0, area, d_sr, threads, &progress);
  }
  else if(uses_cgal_poisson_eliminate())
  {
    report.resampling_method = "CGAL::poisson_eliminate";
#ifdef CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE
    kept = eliminate_samples_with_cgal(cp, target, area); // cannot be cancelled while it runs
    progress.report(1.);
#endif
  }
  else
  {
    report.resampling_method = "sample elimination to a count";
    kept = eliminate_samples(cp, target, area, 0., threads, &progress);
  }
  if(progress.cancelled())
    return false;
  out_points.clear();
  out_normals.clear();
  out_points.reserve(kept.size());
  out_normals.reserve(kept.size());
  for(std::uint32_t k : kept)
  {
    out_points.push_back(cp[k]);
    out_normals.push_back(cn[k]);
  }
  report.number_of_output_points = out_points.size();
  stage_done("resampling");
  progress.report(1.);
  return true;
}

/// The pipeline on one scan: drops the points with non-finite coordinates or normals, or zero normals,
/// resolves the thread count, runs the stages. Settings with 0 take their automatic values.
/// Returns false when the callback cancelled the run (`report.cancelled` is then set).
inline bool super_resolve(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, Settings s,
                          const std::function<bool(double)>& callback, Super_resolution_report& report,
                          std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals)
{
  if(s.threads == 0)
    s.threads = available_threads();
  std::vector<Vec3> pts, nrm;
  pts.reserve(points.size());
  nrm.reserve(points.size());
  std::size_t dropped = 0;
  for(std::size_t i = 0; i < points.size(); ++i)
  {
    const double len = normals[i].norm();
    if(!points[i].allFinite() || !normals[i].allFinite() || !(len > 0) || !std::isfinite(len))
    {
      ++dropped;
      continue;
    }
    pts.push_back(points[i]);
    nrm.push_back(normals[i] / len);
  }
  // exact duplicates carry no information and would halve the average spacing: keep the first of each
  std::size_t duplicates = 0;
  {
    std::vector<std::uint32_t> order(pts.size());
    for(std::size_t i = 0; i < order.size(); ++i)
      order[i] = static_cast<std::uint32_t>(i);
    auto less = [&](std::uint32_t a, std::uint32_t b) {
      const Vec3 &p = pts[a], &q = pts[b];
      return p.x() < q.x() ||
             (p.x() == q.x() && (p.y() < q.y() || (p.y() == q.y() && (p.z() < q.z() || (p.z() == q.z() && a < b)))));
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<std::uint8_t> keep(pts.size(), 1);
    for(std::size_t k = 1; k < order.size(); ++k)
      if(pts[order[k]] == pts[order[k - 1]])
      {
        keep[order[k]] = 0;
        ++duplicates;
      }
    if(duplicates > 0)
    {
      std::size_t w = 0;
      for(std::size_t i = 0; i < pts.size(); ++i)
        if(keep[i])
        {
          pts[w] = pts[i];
          nrm[w] = nrm[i];
          ++w;
        }
      pts.resize(w);
      nrm.resize(w);
    }
  }
  report = Super_resolution_report();
  report.number_of_input_points = points.size();
  report.number_of_dropped_points = dropped;
  report.number_of_duplicate_points = duplicates;
  Progress progress(callback);
  out_points.clear();
  out_normals.clear();
  bool done = false;
  try
  {
    done = super_resolve_clean(pts, nrm, s, progress, report, out_points, out_normals);
  }
  catch(const std::bad_alloc&)
  {
    // the estimate of the memory guard passed, the system did not: the documented refusal, not a crash
    out_points.clear();
    out_normals.clear();
    throw Insufficient_memory("an allocation failed during the run, although its estimate (" +
                              std::to_string(static_cast<long long>(report.estimated_memory_bytes / 1048576.)) +
                              " MiB) fitted the memory available; try fewer output points or smaller grids");
  }
  if(!done)
  {
    report.cancelled = true;
    out_points.clear();
    out_normals.clear();
  }
  return done;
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
  s.merge_similar_samples = choose_parameter(get_parameter(np, internal_np::merge_similar_samples), false);
  const Evaluation_switches e =
      choose_parameter(get_parameter(np, internal_np::evaluation_switches), Evaluation_switches());
  s.kernel_heights = e.kernel_heights;
  s.anisotropic_kernel = e.anisotropic_kernel;
  s.wave_kernel = e.wave_kernel;
  s.base_frames = e.base_frames;
  s.similar_prior = e.similar_prior;
  s.observer = e.observer;
  return s;
}

} // namespace internal
} // namespace Point_set_super_resolution
/// \endcond

/**
   \ingroup PkgPointSetSuperResolutionAlgorithms

   Super-resolves a point set with oriented normals by exploiting its local self-similarities
   (QSR, \cgalCite{hamdi-cherif2018super}): each point's neighbourhood is described by a height field
   over its local quadric (fitted over three patch radii, so that it is the surface under the detail),
   similar neighbourhoods are found all over the point set and set the resolution of a finer height
   field, which is fitted around each point (a kernel regression of its own measurements, with the waves
   of a periodic detail), and the resulting surface is resampled into a
   denser point set with normals, from candidates spread evenly over each input point's Voronoi cell.

   The input is not modified; the output points are new points on the super-resolved surface.
   Normals of the input must be oriented (consistently over the surface); they orient the output.
   Normals whose signs disagree between neighbours on more than
   `Point_set_super_resolution::maximum_orientation_conflict_fraction` of the nearest-neighbour pairs
   are refused (orient them first, e.g. with `CGAL::mst_orient_normals()`); the fraction measured is in
   the `report`.
   Points or normals with non-finite coordinates, and zero normals, are ignored (their count is in the
   `report`).

   \tparam ConcurrencyTag enables sequential versus parallel algorithm. Possible values are
   `Sequential_tag`, `Parallel_tag` and `Parallel_if_available_tag`; parallelism uses OpenMP, with the
   number of threads of `number_of_threads`. The output does not depend on the number of threads.
   \tparam PointRange is a model of `ConstRange`. The value type of its iterator is the key type of the
   named parameters `point_map` and `normal_map`.
   \tparam OutputIterator type of the output iterator, whose value type is
   `std::pair<geom_traits::Point_3, geom_traits::Vector_3>`.

   \param points input point range
   \param output iterator where the output points and their normals are written
   \param np an optional sequence of named parameters among the ones listed below. A chain that starts
   from `CGAL::Point_set_super_resolution::parameters` takes this package's parameters and \cgal's in
   any order; a chain of `CGAL::parameters` takes \cgal's alone.

   \cgalNamedParamsBegin
     \cgalParamNBegin{point_map}
       \cgalParamDescription{a property map associating points to the elements of the point set `points`}
       \cgalParamType{a model of `ReadablePropertyMap` whose value type is `geom_traits::Point_3`}
       \cgalParamDefault{`CGAL::Identity_property_map<geom_traits::Point_3>`; the point map of a `CGAL::Point_set_3`}
     \cgalParamNEnd
     \cgalParamNBegin{normal_map}
       \cgalParamDescription{a property map associating oriented normals to the elements of `points`}
       \cgalParamType{a model of `ReadablePropertyMap` whose value type is `geom_traits::Vector_3`}
       \cgalParamDefault{the normal map of a `CGAL::Point_set_3` (refused with `Invalid_input` if it has
                         none)}
       \cgalParamExtra{required for other ranges (a compile-time error without it)}
     \cgalParamNEnd
     \cgalParamNBegin{patch_radius}
       \cgalParamDescription{the radius `r` of the patches: the half-width of the descriptor grids
                             (the quadric frames are fitted within `3 r`). It sets the scale of the details
                             that are compared: about one period of the repeated texture.}
       \cgalParamType{floating scalar value}
       \cgalParamDefault{`0`, meaning 3 times the average spacing (`CGAL::compute_average_spacing()`,
                         6 neighbours); with `merge_similar_samples`, 5 times where the surface's
                         median radius of curvature is at least 10 spacings, half that radius where it
                         is between 6 and 10, and 3 times below}
     \cgalParamNEnd
     \cgalParamNBegin{similarity_radius}
       \cgalParamDescription{the radius `r_sim` of the similarity search: patches whose RMS height
                             difference is at most `r_sim` are similar, with weight
                             `exp(-d^2 / (2 r_sim^2))`}
       \cgalParamType{floating scalar value}
       \cgalParamDefault{`0`, meaning the median, over up to 1000 patches, of the distance of a patch to
                         its 8th most similar patch}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_low_resolution_bins}
       \cgalParamDescription{the side `m_lr` of the low-resolution grid (`m_lr^2` bins)}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning the square root of the mean number of points within the patch
                         radius, in [3, 16] (paper, section 7.1)}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_super_resolution_bins}
       \cgalParamDescription{the side `m_sr` of the super-resolution grid}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning `sqrt(K) m_lr` with `K` the mean sum of similarity weights (paper,
                         section 7.1), clamped to [`m_lr`, `3 m_lr`]}
     \cgalParamNEnd
     \cgalParamNBegin{maximum_number_of_similar_patches}
       \cgalParamDescription{at most this many similar patches, the most similar, are found for each
                             patch; their similarity weights set the super-resolution grid (the fine
                             heights are fitted to the patch's own points: the similar patches' points
                             made them no more accurate, see doc/results.md); `0` keeps the fine grid
                             at `m_lr`}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`16`}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_output_points}
       \cgalParamDescription{the number of output points, reached exactly by sample elimination when the
                             candidates are enough: `CGAL::poisson_eliminate()` with CGAL 6.1 or later
                             (one thread; a cancellation waits for its end), the package's own
                             elimination otherwise or with `CGAL_PSR_NO_CGAL_POISSON_ELIMINATE` defined}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning a Poisson-disk sampling of radius `d_sr = 2 r / m_sr`, the width of
                         the super-resolution bins}
     \cgalParamNEnd
     \cgalParamNBegin{robust}
       \cgalParamDescription{robust fits as in the paper: L1 quadrics by IRLS where the noise is heavy
                             (the median residual of least-squares quadrics over 0.3 average spacings;
                             below it, on a detail, least squares are more accurate), descriptor heights
                             by local planes reweighted with Huber's function, fine heights (a kernel
                             regression) with samples far off the fit down-weighted, robust projection;
                             `false` uses least squares throughout}
       \cgalParamType{Boolean}
       \cgalParamDefault{`true`}
     \cgalParamNEnd
     \cgalParamNBegin{registration}
       \cgalParamDescription{register each similar patch onto the query patch (in-plane shift and height
                             offset, on the low-resolution grids) before lifting its points; not in the
                             paper}
       \cgalParamType{Boolean}
       \cgalParamDefault{`true`}
     \cgalParamNEnd
     \cgalParamNBegin{merge_similar_samples}
       \cgalParamDescription{after the fine fields, find each patch's similar patches again on them, in
                             every orientation (descriptors invariant under turns and mirrors, then an
                             exact comparison in 16 orientations, registered on the fine fields), and fit
                             its fine field again on its own samples and those of its four most similar
                             patches (registered on the fine fields before they are ranked), over wider
                             patches (see `patch_radius`); all of it twice, the second time on the
                             merged fields. More accurate where the detail repeats (textured shapes of
                             4,000 points: 0.25 to 0.86 of the error without it at 0.01% noise, 0.60 to
                             0.77 at 0.1%; the bumpy sphere 0.22 and 0.56) and slower (6.6 times on a
                             20,000-point knurled torus: 153 s against 23 s on 2 cores);
                             not in the paper, and not yet the default (a smooth torus at 0.1% noise is
                             3% less accurate with it)}
       \cgalParamType{Boolean}
       \cgalParamDefault{`false`}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_threads}
       \cgalParamDescription{threads used with `Parallel_tag`}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning OpenMP's default (all cores)}
     \cgalParamNEnd
     \cgalParamNBegin{callback}
       \cgalParamDescription{a mechanism to get feedback on the advancement of the algorithm while it's
                             running and to interrupt it if needed}
       \cgalParamType{an instance of `std::function<bool(double)>`.}
       \cgalParamDefault{unused}
       \cgalParamExtra{It is called regularly, from one thread, with the advancement (between 0. and 1.)
                       as parameter. If it returns `false`, the algorithm stops as soon as possible and
                       writes no point to `output`.}
     \cgalParamNEnd
     \cgalParamNBegin{report}
       \cgalParamDescription{where to write what the call did: parameters used, counts, stage times}
       \cgalParamType{`CGAL::Point_set_super_resolution::Super_resolution_report*`}
       \cgalParamDefault{`nullptr`}
     \cgalParamNEnd
     \cgalParamNBegin{geom_traits}
       \cgalParamDescription{an instance of a geometric traits class}
       \cgalParamType{a model of `Kernel`}
       \cgalParamDefault{a \cgal Kernel deduced from the point type, using `CGAL::Kernel_traits`}
     \cgalParamNEnd
   \cgalNamedParamsEnd

   \return the output iterator past the last point written.

   \throws CGAL::Point_set_super_resolution::Invalid_parameter if a parameter is out of range (the
   message names it).
   \throws CGAL::Point_set_super_resolution::Invalid_input if the points hold no surface to fit: fewer
   than 10 valid points, all identical or collinear, normals not consistently oriented, or no patch
   radius holding enough points.
   \throws CGAL::Point_set_super_resolution::Insufficient_memory if the run's estimated memory exceeds
   what is available (the machine's available memory, or the process's address-space limit): at the
   start if even the smallest fine grid (`m_sr = m_lr`) would not fit, else once `m_sr` is known,
   after the similar-patch search and before the fine grids and the output are allocated; and if an
   allocation fails during the run all the same (no `std::bad_alloc` escapes).
*/
template <typename ConcurrencyTag, typename PointRange, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
OutputIterator super_resolve_point_set(const PointRange& points, OutputIterator output,
                                       const NamedParameters& np = parameters::default_values())
{
  namespace PSR = Point_set_super_resolution;
  using parameters::choose_parameter;
  using parameters::get_parameter;

  typedef Point_set_processing_3_np_helper<PointRange, NamedParameters> NP_helper;
  typedef typename NP_helper::Const_point_map PointMap;
  typedef typename NP_helper::Normal_map NormalMap;
  typedef typename NP_helper::Geom_traits Kernel;
  typedef typename Kernel::Point_3 Point;
  typedef typename Kernel::Vector_3 Vector;

  // (NP_helper::has_normal_map() changed its signature in CGAL 6; this form works in 5.5 and 6)
  constexpr bool normals_given = !parameters::is_default_parameter<NamedParameters, internal_np::normal_t>::value;
  static_assert(normals_given || PSR::internal::Has_default_normal_map<PointRange>::value,
                "Error: super_resolve_point_set() needs oriented normals: give a normal_map");
#ifndef _OPENMP
  static_assert(!std::is_same<ConcurrencyTag, Parallel_tag>::value,
                "Error: super_resolve_point_set<Parallel_tag>() needs OpenMP (compile with it, e.g. link "
                "OpenMP::OpenMP_CXX), or use Sequential_tag");
#endif
  if constexpr(!normals_given)
    PSR::internal::check_default_normal_map(points);

  PointMap point_map = NP_helper::get_const_point_map(points, np);
  NormalMap normal_map = NP_helper::get_normal_map(points, np);

  const PSR::internal::Settings s = PSR::internal::read_settings<ConcurrencyTag>(np);
  PSR::Super_resolution_report* report_ptr = choose_parameter(get_parameter(np, PSR::internal_np::report),
                                                              static_cast<PSR::Super_resolution_report*>(nullptr));
  const std::function<bool(double)> callback =
      choose_parameter(get_parameter(np, internal_np::callback), std::function<bool(double)>());

  std::vector<PSR::internal::Vec3> pts, nrm;
  pts.reserve(points.size());
  nrm.reserve(points.size());
  for(const auto& e : points)
  {
    const Point& p = get(point_map, e);
    const Vector& v = get(normal_map, e);
    pts.emplace_back(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
    nrm.emplace_back(CGAL::to_double(v.x()), CGAL::to_double(v.y()), CGAL::to_double(v.z()));
  }
  PSR::Super_resolution_report local_report;
  PSR::Super_resolution_report& report = report_ptr ? *report_ptr : local_report;
  std::vector<PSR::internal::Vec3> out_p, out_n;
  if(!PSR::internal::super_resolve(pts, nrm, s, callback, report, out_p, out_n))
    return output;
  for(std::size_t i = 0; i < out_p.size(); ++i)
    *output++ = std::make_pair(Point(out_p[i].x(), out_p[i].y(), out_p[i].z()),
                               Vector(out_n[i].x(), out_n[i].y(), out_n[i].z()));
  return output;
}

} // namespace CGAL

#endif // CGAL_SUPER_RESOLVE_POINT_SET_H
