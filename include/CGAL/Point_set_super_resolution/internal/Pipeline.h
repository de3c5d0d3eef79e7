// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Author(s) : The Point_set_super_resolution authors
//
// The pipeline of CGAL::super_resolve_point_set() on one scan, in internal types: Pipeline::run() is
// the data flow, descriptors -> similar patches -> fine fields (-> merged similar samples) -> projection
// -> resampling, one stage function each. Other scans (multi-scan) lend their patches to the merge.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PIPELINE_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PIPELINE_H

#include <CGAL/Point_set_super_resolution/parameters.h>
#include <CGAL/Point_set_super_resolution/internal/Descriptor.h>
#include <CGAL/Point_set_super_resolution/internal/Memory.h>
#include <CGAL/Point_set_super_resolution/internal/Parallel.h>
#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>
#include <CGAL/Point_set_super_resolution/internal/Poisson_resampling.h>
#include <CGAL/Point_set_super_resolution/internal/Projection.h>
#include <CGAL/Point_set_super_resolution/internal/Settings.h>
#include <CGAL/Point_set_super_resolution/internal/Similar_samples.h>
#include <CGAL/Point_set_super_resolution/internal/Similarity_search.h>

#include <CGAL/Real_timer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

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

/// One run of the pipeline on clean points (finite, unit normals), in internal types: run() is the
/// whole data flow, one stage function per stage, each owning its loop and its parallelism and leaving
/// its results in the members the next one reads.
class Pipeline
{
public:
  /// `other_scans` (multi-scan): scans whose patches the merge (stage 4b) searches too, in their own
  /// coordinates; every parameter is chosen on `points` alone, as in a run without them.
  Pipeline(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, const Settings& settings,
           Progress& progress, Super_resolution_report& report,
           const std::vector<Source_scan>& other_scans = std::vector<Source_scan>())
      : points(points), normals(normals), s(settings), progress(progress), report(report), n(points.size()),
        threads(settings.threads), other_scans(other_scans)
  {
    for(const Source_scan& o : other_scans)
      other_points += o.points.size();
  }

  /// The own samples' leave-one-out errors (alone, merged) of a merge that was refused, if it was: run()
  /// then returned false without being cancelled, and a run without the merge is to be made.
  const std::optional<std::pair<double, double>>& refused_merge() const { return refused_merge_errors; }

  /// Returns false when cancelled, or when the merge was refused (refused_merge()).
  bool run(std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals)
  {
    return choose_the_parameters() && describe_the_other_scans() && super_resolve_the_patches() &&
           (!merge || merge_similar_patches_samples()) && project_candidates() && resample(out_points, out_normals);
  }

  /// The stages up to the last parameter chosen (the fine grid, from the similar patches), each with
  /// its reason in the report. Returns false when cancelled.
  bool choose_the_parameters()
  {
    timer.start();
    return measure_the_points() && choose_the_grids() && describe_the_patches() && choose_the_similarity_radius() &&
           find_similar_patches();
  }

private:
  void because(const char* parameter, const std::string& reason)
  {
    report.parameter_reasons.emplace_back(parameter, reason);
  }

  void stage_done(const char* name)
  {
    report.stage_seconds.emplace_back(name, timer.time());
    timer.reset();
  }

  /// The spacing and the normals' orientation, from the 6 nearest neighbours of every point.
  bool measure_the_points()
  {
    check_spread(points);
    // parameters from the data
    index.reset(points);
    progress.begin_stage(0., 0.); // cancellable, and the progress stays at 0
    const Neighbourhood_statistics stats = neighbourhood_statistics(points, normals, index, threads, progress);
    if(progress.cancelled())
      return false;
    spacing = stats.average_spacing;
    if(!(spacing > 0) || !std::isfinite(spacing))
      throw Invalid_input("the average spacing of the points is zero");
    report.average_spacing = spacing;
    report.orientation_conflict_fraction = stats.orientation_conflict_fraction;
    if(report.orientation_conflict_fraction > maximum_orientation_conflict_fraction)
      throw Invalid_input("the normals are not consistently oriented: " +
                          std::to_string(static_cast<int>(std::lround(100 * report.orientation_conflict_fraction))) +
                          "% of neighbouring normals point to opposite sides of the surface; orient them first, "
                          "e.g. with CGAL::mst_orient_normals()");
    return true;
  }

  /// Whether the merge runs, and the patch radius: 3 spacings, or wider for the merge.
  void choose_the_patch_radius()
  {
    // stage 4b runs (and widens the default patches) where the scan has a detail for it
    merge = s.merge_similar_samples && s.kernel_heights && s.max_similar > 0;
    if(merge)
    {
      const Kernel_parameters k = probe_kernel(3. * spacing);
      merge = !is_smoothest_kernel(k, spacing);
      report.merge_similar_samples = merge;
      because("merge_similar_samples",
              std::string(merge ? "on" : "off") + ": the kernel that leave-one-out chooses over the own samples of " +
                  "the patches of a run without it (length " + significant(k.length) + ", nugget " +
                  significant(k.nugget) + ") is " +
                  (merge ? "not the smoothest, so the scan has a detail to recover"
                         : "the smoothest (4 spacings long or a nugget of 1000): no detail at the sampling's "
                           "scale for similar patches to add"));
    }
    else
    {
      report.merge_similar_samples = false;
      because("merge_similar_samples",
              s.merge_similar_samples ? "off: no kernel heights or no similar patches" : "given: off");
    }
    if(s.patch_radius == 0)
    {
      s.patch_radius = 3. * spacing;
      if(merge)
      {
        const double curvature = surface_curvature(frames_over(3. * s.patch_radius), frames_over(4. * spacing));
        s.patch_radius = merge_patch_radius(spacing, curvature);
        because("patch_radius", "for the merge, 6 average spacings (" + significant(spacing) +
                                    ") but at most half the frames' median radius of curvature (" +
                                    (curvature > 0 ? significant(1. / curvature) : std::string("none")) +
                                    ") and at least 3 spacings");
      }
      else
        because("patch_radius", "3 average spacings (" + significant(spacing) + ")");
    }
    else
      because("patch_radius", "given");
  }

  /// The kernel that choose_kernel() chooses in a default run without the merge, whose patches have
  /// radius `radius`: those patches built for the 150 it probes only (the same ones, with the grid side
  /// and frames such a run takes), so that a scan the merge does not run on gets that run's output.
  /// Against the merge on an untextured torus of 4,000 points (4 spacings here at 0.01 to 0.5% noise): 0.000111
  /// -> 0.000101, 0.000804 -> 0.000729, 0.00415 -> 0.00393; a bumpy sphere at 0.5% (a nugget of 1000): 0.00464 ->
  /// 0.00453; every other textured shape keeps the merge (doc/results.md, session 39).
  Kernel_parameters probe_kernel(double radius)
  {
    double mean_count = 0, frame_residual = 0;
    const Patch_parameters probe = patch_parameters(radius, default_lr_side(radius, mean_count), frame_residual);
    const std::size_t stride = std::max<std::size_t>(1, n / 150);
    const std::size_t count = (n + stride - 1) / stride;
    Patch_set probed;
    probed.lr_grid = probe.lr_grid();
    probed.frames.assign(count, Local_frame());
    probed.patch_valid.assign(count, 0);
    std::vector<std::vector<Patch_point>> samples(count);
    const Patch_builder builder{points, normals, index, probe};
    std::vector<Patch_builder::Workspace> ws(threads);
    parallel_for(count, threads, progress, [&](std::size_t k, int t) {
      if(!builder.build(k * stride, probed.frames[k], samples[k], ws[t].field, ws[t]))
        samples[k].clear();
      else
        probed.patch_valid[k] = 1;
    });
    store_samples(samples, probed);
    return choose_kernel(probed, radius, spacing, count);
  }

  /// The default side of the low-resolution grid for patches of radius `radius`: the square root of the
  /// mean number of points within it (`mean_count`, paper section 7.1), within [3, 16].
  int default_lr_side(double radius, double& mean_count) const
  {
    const std::size_t stride = std::max<std::size_t>(1, n / 2000);
    std::vector<std::uint32_t> nb;
    double sum = 0;
    std::size_t cnt = 0;
    for(std::size_t i = 0; i < n; i += stride, ++cnt)
    {
      index.radius_query(points[i], radius, nb);
      sum += double(nb.size());
    }
    mean_count = sum / double(cnt);
    return std::max(3, std::min(16, static_cast<int>(std::lround(std::sqrt(mean_count)))));
  }

  /// median_frames() over `radius`, computed once per radius: the choices of the patch radius and of the
  /// frames' fit ask for the same radii (9 spacings three times in a run with the merge). The cache is a
  /// deque, whose elements stay where they are when another is added: callers hold two of the references at once.
  const Frame_medians& frames_over(double radius) const
  {
    for(const auto& known : frame_medians)
      if(known.first == radius)
        return known.second;
    frame_medians.emplace_back(radius, median_frames(points, normals, index, radius));
    return frame_medians.back().second;
  }

  /// The patches' parameters for radius `radius` and grid side `lr_side`: the frames' fit radius, and L1
  /// or least-squares frames from the median residual of least-squares ones (`frame_residual`).
  Patch_parameters patch_parameters(double radius, int lr_side, double& frame_residual) const
  {
    Patch_parameters p;
    p.radius = radius;
    p.lr_side = lr_side;
    p.robust = s.robust;
    if(!s.base_frames)
      p.frame_radius = radius;
    else
    {
      // three patch radii, at most the smaller radius of curvature of the frames fitted so, and half that
      // where the quadrics over it do not model the surface
      const double wide =
          frame_fit_radius(radius, frames_over(Patch_parameters::fit_radius_factor * radius).smaller_curvature);
      p.frame_radius = modelled_fit_radius(wide, frames_over(wide).residual, frames_over(0.5 * wide).residual, spacing);
    }
    frame_residual = frames_over(radius).residual;
    p.robust_frames = s.robust && frames_need_l1(frame_residual, spacing);
    return p;
  }

  /// The low-resolution grid and the frames' fit, and the memory guard's first check.
  bool choose_the_grids()
  {
    choose_the_patch_radius();
    if(s.lr_side == 0)
    {
      // m_lr^2 = the mean number of points within the patch radius (paper section 7.1)
      double mean_count = 0;
      s.lr_side = default_lr_side(s.patch_radius, mean_count);
      if(s.sr_side > 0 && s.sr_side < s.lr_side)
        s.lr_side = s.sr_side;
      because("number_of_low_resolution_bins",
              "the square root of the mean number of points within the patch radius (" + significant(mean_count) +
                  "), within [3, 16]" + (s.sr_side > 0 ? " and at most number_of_super_resolution_bins" : ""));
    }
    else
      because("number_of_low_resolution_bins", "given");
    // Refuse what cannot fit: here, before the large allocations, if even the smallest fine grid the
    // run can choose (m_sr >= m_lr) would not fit; once m_sr is known (after the similar patches), with it.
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
    area = surface_area(points, index);
    check_memory(s.sr_side > 0 ? s.sr_side : s.lr_side, false);
    double frame_residual = 0;
    pp = patch_parameters(s.patch_radius, s.lr_side, frame_residual);
    report.frame_radius = pp.fit_radius();
    report.median_frame_residual = frame_residual / spacing;
    report.robust_frames = pp.robust_frames;
    because("robust", s.robust ? std::string(pp.robust_frames ? "L1 frames: " : "least-squares frames: ") +
                                     "the median residual of least-squares quadrics is " +
                                     significant(report.median_frame_residual) + " spacings (L1 above 0.3)"
                               : "given: least squares throughout");
    report.patch_radius = s.patch_radius;
    report.number_of_low_resolution_bins = s.lr_side;
    report.robust = s.robust;
    report.registration = s.registration;
    report.maximum_number_of_similar_patches = static_cast<unsigned int>(s.max_similar);
    report.number_of_threads = threads;
    stage_done("parameters");
    return true;
  }

  /// The output's size for fine grid side `sr`: the given one, or one point per fine bin over the
  /// surface (stage 5), at most 1.3 n (m_sr / m_lr)^2 (a patch radius far below the spacing, which no
  /// patch can be fitted with and is refused for it, would otherwise ask for trillions of points and be
  /// refused for memory).
  double output_bound(int sr) const
  {
    const double d = sr_grid(s.patch_radius, sr).bin_width;
    return s.output_count > 0 ? double(s.output_count)
                              : std::min(std::round(area / (d * d)),
                                         1.3 * double(n) * double(sr * sr) / double(s.lr_side * s.lr_side));
  }

  /// Refuses a run whose peak for fine grid side `sr` would not fit, counting what of it is still to be
  /// allocated after the similar patches.
  void check_memory(int sr, bool after_similar_patches)
  {
    const std::size_t out = static_cast<std::size_t>(output_bound(sr));
    // the other scans' patches, descriptors and fine fields are held as this scan's are (not their output)
    const double need = estimated_peak_bytes(n + (merge ? other_points : 0), samples_per_patch, s.lr_side, sr,
                                             s.max_similar, out, merge);
    const double held = after_similar_patches
                            ? estimated_bytes_held_before_synthesis(n, samples_per_patch, s.lr_side, s.max_similar)
                            : 0.;
    report.estimated_memory_bytes = need;
    const double have = available_bytes();
    if(need - held > have)
      throw Insufficient_memory("this run needs about " + gibibytes(need) + " and " + gibibytes(have + held) +
                                " are available (" + std::to_string(n) + " points, " + std::to_string(sr) +
                                "^2 fine bins, " + std::to_string(out) + " output points)");
  }

  /// Stages 1 and 2: frames and descriptors.
  bool describe_the_patches()
  {
    progress.begin_stage(0.0, 0.25);
    build_patch_set(points, normals, index, pp, threads, progress, patches);
    if(progress.cancelled())
      return false;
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
    return true;
  }

  /// Stage 3, first: the descriptors' index and, by default, the similarity radius.
  bool choose_the_similarity_radius()
  {
    progress.begin_stage(0.25, 0.05);
    sources = {&patches};
    dindex.emplace(sources);
    if(s.similarity_radius != 0)
      because("similarity_radius", "given");
    else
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
        dindex->query(0, static_cast<std::uint32_t>(i), std::numeric_limits<double>::infinity(), 8, m[t]);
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
      because("similarity_radius", "the median, over " + std::to_string(kth.size()) +
                                       " patches, of the descriptor distance to their 8th most similar patch");
    }
    report.similarity_radius = s.similarity_radius;
    stage_done("similarity radius");
    return true;
  }

  /// Stage 3: each patch's similar patches, registered; they set the fine grid (m_sr), then the kernel
  /// of the fine heights is chosen.
  bool find_similar_patches()
  {
    progress.begin_stage(0.3, 0.2);
    matches.assign(n, std::vector<Match>());
    std::vector<double> weight_sum(n, 0.);
    std::vector<std::uint8_t> approximate(n, 0);
    parallel_for(n, threads, progress, [&](std::size_t i, int) {
      if(!patches.patch_valid[i] || s.max_similar == 0)
        return;
      std::vector<Match>& mi = matches[i];
      approximate[i] = !dindex->query(0, static_cast<std::uint32_t>(i), s.similarity_radius, s.max_similar, mi);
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
      because("number_of_super_resolution_bins",
              "sqrt(K) m_lr, K = " + significant(K) +
                  " the mean sum of the similarity weights (self included), within [m_lr, 3 m_lr]");
    }
    else
      because("number_of_super_resolution_bins", "given");
    report.number_of_super_resolution_bins = s.sr_side;
    check_memory(s.sr_side, true);
    // the kernel of the fine heights, by leave-one-out over the patches' own samples
    if(s.kernel_heights)
      s.kernel = choose_kernel(patches, s.patch_radius, spacing, 150);
    s.kernel.anisotropic = s.anisotropic_kernel;
    s.kernel.waves = s.wave_kernel;
    s.kernel.creases = s.crease_kernel;
    report.kernel_length = s.kernel.length;
    report.kernel_nugget = s.kernel.length > 0 ? s.kernel.nugget : 0.;
    because("kernel", s.kernel_heights
                          ? "length " + significant(s.kernel.length) + " and nugget " + significant(s.kernel.nugget) +
                                " by leave-one-out over the own samples of up to 150 patches"
                          : "none: local linear heights (evaluation switch)");
    if(s.observer)
      s.observer->similar_patches(s, patches, index, matches);
    stage_done("similar patches");
    return true;
  }

  /// Stages 1 and 2 on the other scans (multi-scan), with this scan's patch parameters: their patches follow
  /// this scan's in `patches` (`layout`), for stages 4 and 4b; stage 3 and the parameters were this scan's alone.
  /// Without the merge nothing of them is used.
  bool describe_the_other_scans()
  {
    report.number_of_scans = 1 + other_scans.size();
    report.scans.assign(1, Super_resolution_report::Scan_summary());
    report.scans[0].number_of_points = n;
    report.scans[0].number_of_patches = valid_patches;
    for(const Source_scan& o : other_scans)
    {
      Super_resolution_report::Scan_summary summary;
      summary.scan_index = o.scan_index;
      summary.number_of_points = o.points.size();
      report.scans.push_back(summary);
    }
    if(other_scans.empty())
      return true;
    if(!merge)
    {
      because("other scans",
              "unused: the merge of similar samples, through which they lend their patches, does not run");
      return true;
    }
    progress.begin_stage(0.5, 0.);
    for(std::size_t k = 0; k < other_scans.size(); ++k)
    {
      const Source_scan& o = other_scans[k];
      other_index.emplace_back(new Point_index());
      Point_index& idx = *other_index.back();
      idx.reset(o.points);
      const Neighbourhood_statistics stats = neighbourhood_statistics(o.points, o.normals, idx, threads, progress);
      if(progress.cancelled())
        return false;
      if(stats.orientation_conflict_fraction > maximum_orientation_conflict_fraction)
        throw Invalid_input(
            "the normals of the scan of index " + std::to_string(o.scan_index) + " are not consistently oriented: " +
                std::to_string(static_cast<int>(std::lround(100 * stats.orientation_conflict_fraction))) +
                "% of neighbouring normals point to opposite sides of the surface; orient them first",
            o.scan_index);
      Patch_set other;
      build_patch_set(o.points, o.normals, idx, pp, threads, progress, other);
      if(progress.cancelled())
        return false;
      std::size_t valid = 0;
      for(std::uint8_t v : other.patch_valid)
        valid += v;
      report.scans[k + 1].number_of_patches = valid;
      append_patches(other);
      layout.first.push_back(patches.size() - other.size());
      layout.centres.push_back(&idx);
    }
    stage_done("other scans' frames and descriptors");
    return true;
  }

  /// `other`'s patches after those of `patches` (the same grids).
  void append_patches(const Patch_set& other)
  {
    const std::size_t base = patches.samples.size();
    patches.frames.insert(patches.frames.end(), other.frames.begin(), other.frames.end());
    patches.patch_valid.insert(patches.patch_valid.end(), other.patch_valid.begin(), other.patch_valid.end());
    patches.sample_offset.pop_back(); // this set's end is the other's start
    for(std::size_t off : other.sample_offset)
      patches.sample_offset.push_back(base + off);
    patches.samples.insert(patches.samples.end(), other.samples.begin(), other.samples.end());
    patches.heights.insert(patches.heights.end(), other.heights.begin(), other.heights.end());
    patches.bin_valid.insert(patches.bin_valid.end(), other.bin_valid.begin(), other.bin_valid.end());
  }

  /// After the merge, what stages 5 and 6 read is this scan's patches alone, as in a run without other scans.
  void drop_the_other_scans()
  {
    if(layout.scans() == 1)
      return;
    const int nsr = surface.grid.size();
    patches.frames.resize(n);
    patches.patch_valid.resize(n);
    patches.sample_offset.resize(n + 1);
    patches.samples.resize(patches.sample_offset[n]);
    patches.heights.resize(n * patches.lr_grid.size());
    patches.bin_valid.resize(n * patches.lr_grid.size());
    surface.heights.resize(n * nsr);
    surface.bin_valid.resize(n * nsr);
    surface.patch_valid.resize(n);
    if(!surface.combined.empty())
      surface.combined.resize(n);
    if(!surface.anisotropy.empty())
      surface.anisotropy.resize(n);
    if(!surface.height_field.empty())
      surface.height_field.resize(n);
    layout = Scan_layout();
    other_index.clear();
  }

  /// Stage 4: the fine field of every patch (stage 4b, when it runs, shares its span of the progress).
  bool super_resolve_the_patches()
  {
    progress.begin_stage(0.5, merge ? 0.1 : 0.25);
    surface.patches = &patches;
    surface.centres = &index;
    surface.grid = sr_grid(s.patch_radius, s.sr_side);
    surface.sigma = proximity_scale(patches.lr_grid.bin_width);
    surface.height_field = height_fields_of_frames(patches, s.patch_radius, spacing);
    const int nsr = surface.grid.size();
    // with other scans (multi-scan), theirs too: the merge finds and registers them on their fine fields
    const std::size_t all = patches.size();
    surface.heights.assign(all * nsr, 0.f);
    surface.bin_valid.assign(all * nsr, 0);
    surface.patch_valid.assign(all, 0);
    if(merge && s.kernel.length > 0)
      surface.anisotropy.assign(all, Kernel_anisotropy());
    struct Ws
    {
      std::vector<Weighted_sample> scratch;
      Height_field_workspace hf;
      Height_field field;
    };
    std::vector<Ws> ws(threads);
    const std::vector<std::uint32_t> no_sets;
    std::vector<std::uint8_t> used_similar(all, 0);
    parallel_for(all, threads, progress, [&](std::size_t i, int t) {
      if(!patches.patch_valid[i])
        return;
      Height_field& f = ws[t].field;
      // The kernel field takes the similar patches' samples as its prior mean only when asked: the
      // leave-one-out test that admits the prior patch by patch lets in priors that are worse, and
      // without them the shapes are as accurate (the knurled torus at 0.1% noise 1% less) or more (10,000 points,
      // period 4: up to 4% on the textures, 12% on the smooth torus at 0.01% noise and 28% at 0.1%; doc/results.md,
      // session 12). The similar patches still set the fine grid (m_sr, from their weights).
      std::vector<Match> none;
      std::vector<Match>& used = (s.kernel_heights && !s.similar_prior) || i >= n ? none : matches[i];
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
    if(progress.cancelled())
      return false;
    std::vector<std::vector<Match>>().swap(matches);
    if(!merge && s.observer)
      s.observer->super_resolved_patches(surface);
    stage_done("super-resolved patches");
    return true;
  }

  /// Stage 4b: the similar patches found again on the fine fields, in every orientation, lend their
  /// samples to a new fit of two fifths of the patches.
  bool merge_similar_patches_samples()
  {
    progress.begin_stage(0.6, 0.15);
    // two fifths of the patches, spread over the surface, refitted within 5 spacings of their centres; the
    // projection combines those, as many of them as it did of all the patches
    std::vector<std::uint8_t> refit = spread_patches(points, index, surface.patch_valid, merge_patch_spacing * spacing);
    // the other scans' patches too, over each scan: their fields, merged in the first pass, are searched and
    // registered in the second as this scan's are (refitted, those of a 1,100-point scan lent 10 times as many twins
    // to a 1,000-point one; doc/results.md, session 48)
    for(std::size_t k = 1; k < layout.scans(); ++k)
    {
      const std::size_t first = layout.first[k], last = k + 1 < layout.scans() ? layout.first[k + 1] : patches.size();
      const std::vector<std::uint8_t> valid(surface.patch_valid.begin() + first, surface.patch_valid.begin() + last);
      const std::vector<std::uint8_t> spread =
          spread_patches(other_scans[k - 1].points, *layout.centres[k], valid, merge_patch_spacing * spacing);
      refit.insert(refit.end(), spread.begin(), spread.end());
    }
    Similar_samples_parameters merge_parameters;
    merge_parameters.refit = &refit;
    merge_parameters.fit_radius = merge_fit_spacings * spacing;
    if(layout.scans() > 1)
      merge_parameters.scans = &layout;
    const Similar_samples_summary summary =
        merge_similar_samples(patches, surface, s.kernel, s.robust, merge_parameters, threads, progress);
    drop_the_other_scans();
    refit.resize(n);
    if(progress.cancelled())
      return false;
    if(summary.refused)
    {
      // look-alikes, not copies: super_resolve() runs again without the merge, whose wider patches a
      // run without it does not take
      refused_merge_errors = {summary.own_error, summary.merged_error};
      stage_done("merged similar samples (refused)");
      return false;
    }
    const std::size_t combined = static_cast<std::size_t>(std::count(refit.begin(), refit.end(), std::uint8_t(1)));
    surface.combined = refit;
    surface.k = static_cast<unsigned int>(std::min<double>(
        double(n), std::lround(double(surface.k) * double(n) / double(std::max<std::size_t>(1, combined)))));
    report.number_of_patches_with_merged_samples = summary.patches_merged;
    report.mean_number_of_merged_samples = summary.mean_similar_samples;
    for(std::size_t k = 0; k < summary.merged_twins_per_scan.size() && k < report.scans.size(); ++k)
      report.scans[k].number_of_merged_similar_patches = summary.merged_twins_per_scan[k];
    if(s.observer)
      s.observer->super_resolved_patches(surface);
    stage_done("merged similar samples");
    return true;
  }

  /// Stage 5: candidates over each input point's restricted Voronoi cell, projected onto the
  /// super-resolved surface.
  bool project_candidates()
  {
    progress.begin_stage(0.75, 0.2);
    d_sr = surface.grid.bin_width;
    const double natural = area / (d_sr * d_sr); // one point per fine bin
    output_count = s.output_count > 0 ? s.output_count : static_cast<std::size_t>(std::lround(natural));
    // about three candidates per output point, as dense everywhere: a jittered grid over each input
    // point's restricted Voronoi cell
    const double candidate_spacing = std::sqrt(area / (3. * double(std::max<std::size_t>(output_count, 1))));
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
          if(!surface.project(c, p, nn, ws[t].pw, f.n))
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
    return true;
  }

  /// Stage 6: the candidates resampled to the output's size or density.
  bool resample(std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals)
  {
    progress.begin_stage(0.95, s.relaxation ? 0.03 : 0.05);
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
      kept = eliminate_samples_with_cgal(cp, output_count, area); // cannot be cancelled while it runs
      progress.report(1.);
#endif
    }
    else
    {
      report.resampling_method = "sample elimination to a count";
      kept = eliminate_samples(cp, output_count, area, 0., threads, &progress);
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
    if(s.relaxation)
    {
      // Lloyd's relaxation, each step's points projected again (the candidates' bound on the move), not
      // into the scan's gaps beyond a spacing from every input point
      progress.begin_stage(0.98, 0.02);
      std::vector<Super_resolved_surface::Workspace> pws(threads);
      const long long moves = relax_samples(
          out_points, out_normals, area, relaxation_steps, patches.lr_grid.bin_width, threads, progress,
          [&](const Vec3& q, const Vec3& facing, Vec3& p, Vec3& pn, int t) {
            return surface.project(q, p, pn, pws[t], facing);
          },
          &index, spacing);
      if(moves < 0)
        return false;
      report.resampling_method += ", then " + std::to_string(relaxation_steps) + " Lloyd steps on the surface";
    }
    report.number_of_output_points = out_points.size();
    stage_done("resampling");
    progress.report(1.);
    return true;
  }

  const std::vector<Vec3>& points;
  const std::vector<Vec3>& normals;
  Settings s; ///< the automatic values resolved as the stages choose them
  Progress& progress;
  Super_resolution_report& report;
  const std::size_t n;
  const int threads;
  CGAL::Real_timer timer;
  Point_index index;                                                  ///< of the points
  mutable std::deque<std::pair<double, Frame_medians>> frame_medians; ///< frames_over()'s, by radius
  bool merge = false;                                                 ///< whether stage 4b runs
  std::optional<std::pair<double, double>> refused_merge_errors;      ///< refused_merge()
  double spacing = 0;                                                 ///< the average spacing of the points
  double samples_per_patch = 0;                ///< gathered per patch, on average (for the memory guard)
  double area = 0;                             ///< of the surface
  Patch_parameters pp;                         ///< of the patches' frames and descriptors
  Patch_set patches;                           ///< stages 1 and 2
  std::size_t valid_patches = 0;               ///< patches whose fit succeeded
  std::vector<const Patch_set*> sources;       ///< the patch sets searched (this scan's)
  std::optional<Descriptor_index> dindex;      ///< of their descriptors
  std::vector<std::vector<Match>> matches;     ///< each patch's similar patches (stage 3, freed after stage 4)
  Super_resolved_surface surface;              ///< stage 4 (and 4b)
  double d_sr = 0;                             ///< the fine bins' width
  std::size_t output_count = 0;                ///< the output's size
  std::vector<Vec3> cp, cn;                    ///< the candidates and their normals (stage 5)
  const std::vector<Source_scan>& other_scans; ///< multi-scan: the scans lending their patches
  std::size_t other_points = 0;                ///< their points, in total
  std::vector<std::unique_ptr<Point_index>> other_index; ///< of their points, until the merge is done
  Scan_layout layout;                                    ///< where their patches are in `patches`
};

/// The points of `points` kept in `pts` (and their normals, normalised, in `nrm`): those with finite
/// coordinates and finite, non-zero normals. Returns the number dropped.
inline std::size_t keep_finite_points(const std::vector<Vec3>& points, const std::vector<Vec3>& normals,
                                      std::vector<Vec3>& pts, std::vector<Vec3>& nrm)
{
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
  return dropped;
}

/// Exact duplicates carry no information and would halve the average spacing: keeps the first of each
/// (in place, in order); returns the number removed.
inline std::size_t remove_exact_duplicates(std::vector<Vec3>& pts, std::vector<Vec3>& nrm)
{
  std::size_t duplicates = 0;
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
  return duplicates;
}

/// The run made again without the merge and its wider patches, after the merge's first pass made the
/// own samples' leave-one-out error larger in total (`refused`: merged and alone): its similar patches
/// are look-alikes (CGAL's blobby.off with the mesh texture: 0.00205 with the merge, 0.00167 without;
/// doc/results.md, session 41). Its progress continues from where the refused run stopped; the report
/// is the new run's, with the refused run's stage times and the reason. Returns whether it finished.
inline bool run_without_the_merge(const std::vector<Vec3>& pts, const std::vector<Vec3>& nrm,
                                  const std::vector<Source_scan>& other_scans, const Settings& s,
                                  const std::function<bool(double)>& callback, Progress& progress,
                                  const std::pair<double, double>& refused, Super_resolution_report& report,
                                  std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals)
{
  const double from = progress.stage_start() + progress.stage_width();
  Progress again([&](double f) { return !callback || callback(from + (1. - from) * f); });
  Settings without = s;
  without.merge_similar_samples = false;
  const Super_resolution_report first = report;
  report = Super_resolution_report();
  report.number_of_input_points = first.number_of_input_points;
  report.number_of_dropped_points = first.number_of_dropped_points;
  report.number_of_duplicate_points = first.number_of_duplicate_points;
  for(const auto& t : first.stage_seconds)
    report.stage_seconds.emplace_back("refused merge run: " + t.first, t.second);
  Pipeline pipeline(pts, nrm, without, again, report, other_scans);
  const bool done = pipeline.run(out_points, out_normals);
  report.estimated_memory_bytes = std::max(report.estimated_memory_bytes, first.estimated_memory_bytes);
  for(auto& r : report.parameter_reasons)
    if(r.first == std::string("merge_similar_samples"))
      r.second = "off: in a first run the similar patches' samples predicted the patches' own samples "
                 "worse than the own samples alone (leave-one-out, " +
                 significant(refused.second) + " against " + significant(refused.first) + "): look-alikes, not copies";
  if(again.cancelled())
    progress.cancel();
  return done;
}

/// The other scans of a multi-scan run as the pipeline takes them: each scan's points with finite
/// coordinates and normals, without duplicates; Invalid_input (with the scan's index) for a scan with fewer
/// than 10 of them, all identical or collinear.
inline std::vector<Source_scan> clean_scans(const std::vector<Source_scan>& scans)
{
  std::vector<Source_scan> clean(scans.size());
  for(std::size_t k = 0; k < scans.size(); ++k)
  {
    clean[k].scan_index = scans[k].scan_index;
    keep_finite_points(scans[k].points, scans[k].normals, clean[k].points, clean[k].normals);
    remove_exact_duplicates(clean[k].points, clean[k].normals);
    try
    {
      check_spread(clean[k].points);
    }
    catch(const Invalid_input& e)
    {
      const std::string what = e.what(), prefix = "invalid input: ";
      throw Invalid_input("the scan of index " + std::to_string(scans[k].scan_index) + ": " +
                              what.substr(what.rfind(prefix, 0) == 0 ? prefix.size() : 0),
                          scans[k].scan_index);
    }
  }
  return clean;
}

/// The pipeline on one scan: drops the points with non-finite coordinates or normals, or zero normals,
/// resolves the thread count, runs the stages (with `parameters_only`, those that choose the parameters,
/// and writes no output). Settings with 0 take their automatic values. `other_scans` (multi-scan) lend their
/// patches to the merge; the output is the super-resolution of `points`, in their coordinates.
/// Returns false when the callback cancelled the run (`report.cancelled` is then set).
inline bool super_resolve(const std::vector<Vec3>& points, const std::vector<Vec3>& normals,
                          const std::vector<Source_scan>& other_scans, Settings s,
                          const std::function<bool(double)>& callback, Super_resolution_report& report,
                          std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals, bool parameters_only = false)
{
  if(s.threads == 0)
    s.threads = available_threads();
  std::vector<Vec3> pts, nrm;
  const std::size_t dropped = keep_finite_points(points, normals, pts, nrm);
  const std::size_t duplicates = remove_exact_duplicates(pts, nrm);
  const std::vector<Source_scan> others = clean_scans(other_scans);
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
    std::optional<std::pair<double, double>> refused;
    {
      Pipeline pipeline(pts, nrm, s, progress, report, others);
      done = parameters_only ? pipeline.choose_the_parameters() : pipeline.run(out_points, out_normals);
      refused = pipeline.refused_merge();
    }
    if(refused && !progress.cancelled())
      done = run_without_the_merge(pts, nrm, others, s, callback, progress, *refused, report, out_points, out_normals);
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

/// super_resolve() on one scan.
inline bool super_resolve(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, Settings s,
                          const std::function<bool(double)>& callback, Super_resolution_report& report,
                          std::vector<Vec3>& out_points, std::vector<Vec3>& out_normals, bool parameters_only = false)
{
  return super_resolve(points, normals, std::vector<Source_scan>(), s, callback, report, out_points, out_normals,
                       parameters_only);
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL

#endif // CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PIPELINE_H
