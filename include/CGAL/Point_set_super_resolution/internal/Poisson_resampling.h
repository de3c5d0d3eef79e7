// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 6: Poisson-disk resampling by weighted sample elimination (Yuksel, "Sample Elimination for
// Generating Poisson Disk Sample Sets", Computer Graphics Forum 2015).
//
// Two modes: an exact output count (the weights of the paper with weight limiting), or a Poisson-disk
// radius (eliminate until no two samples are closer than the radius).
//
// CGAL 6.1 provides the exact-count mode as `CGAL::poisson_eliminate()`. With CGAL 6.1 or later (and
// unless CGAL_PSR_NO_CGAL_POISSON_ELIMINATE is defined) the pipeline uses it for that mode, through
// `eliminate_samples_with_cgal()`. Debian 12's CGAL 5.5 has not got it, so `eliminate_samples()` is
// written here; it is also used for the radius mode, which CGAL's function has not got. CGAL's function
// runs on one thread and cannot be cancelled while it runs; ours builds its neighbour lists in parallel
// and polls the callback.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_POISSON_RESAMPLING_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_POISSON_RESAMPLING_H

#include <CGAL/Point_set_super_resolution/internal/Parallel.h>
#include <CGAL/Point_set_super_resolution/internal/Point_index.h>

#include <CGAL/config.h>

#if CGAL_VERSION_NR >= CGAL_VERSION_NUMBER(6, 1, 0) && !defined(CGAL_PSR_NO_CGAL_POISSON_ELIMINATE)
#define CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE 1
#include <CGAL/poisson_eliminate.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <queue>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// Yuksel's r_max for `count` samples on a surface of area `area`.
inline double poisson_radius_for_count(double area, std::size_t count)
{
  return std::sqrt(area / (2. * std::sqrt(3.) * double(std::max<std::size_t>(count, 1))));
}

/// The elimination of `points` to `target_count` (> 0) samples by successive eliminations
/// `eliminate(points, count)` (indices kept, increasing; empty when cancelled) to a quarter of the
/// samples at most, with their own r_max: one elimination far below the number of samples would have
/// every sample in every neighbourhood of radius 2 r_max (memory quadratic in the samples, time cubic;
/// 18 s and 70 MB from 2,000 candidates to one). The last step is from at most 4 times the target, as
/// a super-resolution to 4 times the input is. Returns the indices (increasing) kept, empty when cancelled.
template <typename Eliminate>
std::vector<std::uint32_t> eliminate_in_stages(const std::vector<Vec3>& points, std::size_t target_count,
                                               Eliminate&& eliminate)
{
  std::vector<std::uint32_t> kept(points.size());
  for(std::size_t i = 0; i < kept.size(); ++i)
    kept[i] = static_cast<std::uint32_t>(i);
  std::vector<Vec3> current = points;
  while(current.size() > target_count)
  {
    const std::size_t count =
        current.size() > 4 * target_count ? std::max((current.size() + 3) / 4, 4 * target_count) : target_count;
    const std::vector<std::uint32_t> step = eliminate(current, count);
    if(step.empty())
      return step; // cancelled
    std::vector<Vec3> next;
    std::vector<std::uint32_t> next_kept;
    next.reserve(step.size());
    next_kept.reserve(step.size());
    for(std::uint32_t k : step)
    {
      next.push_back(current[k]);
      next_kept.push_back(kept[k]);
    }
    current.swap(next);
    kept.swap(next_kept);
  }
  return kept;
}

/// The pairs of samples that weigh on each other in the sample elimination: for each sample (CSR:
/// `offset[i]` to `offset[i + 1]`) its neighbours closer than `d_max` and the pair's weight
/// `(1 - max(d, r_min) / d_max)^alpha`.
struct Elimination_graph
{
  std::vector<std::size_t> offset;
  std::vector<std::uint32_t> nbr;
  std::vector<float> wgt;
};

/// Builds the elimination graph by blocks of points on `threads` threads (the result does not depend on
/// it), reporting to `prog`; false if cancelled.
inline bool build_elimination_graph(const std::vector<Vec3>& points, double d_max, double r_min, double alpha,
                                    int threads, Progress& prog, Elimination_graph& graph)
{
  const std::size_t n = points.size();
  Point_index index(points);
  const std::size_t block = 2048, blocks = (n + block - 1) / block;
  std::vector<std::vector<std::uint32_t>> block_nbr(blocks);
  std::vector<std::vector<float>> block_wgt(blocks);
  std::vector<std::vector<std::uint32_t>> block_count(blocks);
  std::vector<std::vector<std::uint32_t>> tmp(static_cast<std::size_t>(std::max(threads, 1)));
  parallel_for(blocks, std::max(threads, 1), prog, [&](std::size_t b, int t) {
    const std::size_t end = std::min(n, (b + 1) * block);
    for(std::size_t i = b * block; i < end; ++i)
    {
      index.radius_query(points[i], d_max, tmp[t]);
      std::uint32_t count = 0;
      for(std::uint32_t j : tmp[t])
      {
        if(j == i)
          continue;
        const double d = std::max((points[j] - points[i]).norm(), r_min);
        if(d >= d_max)
          continue;
        block_nbr[b].push_back(j);
        block_wgt[b].push_back(static_cast<float>(std::pow(1. - d / d_max, alpha)));
        ++count;
      }
      block_count[b].push_back(count);
    }
  });
  if(prog.cancelled())
    return false;
  graph.offset.assign(n + 1, 0);
  std::size_t total = 0;
  for(const auto& v : block_nbr)
    total += v.size();
  graph.nbr.reserve(total);
  graph.wgt.reserve(total);
  std::size_t i = 0;
  for(std::size_t b = 0; b < blocks; ++b)
  {
    graph.nbr.insert(graph.nbr.end(), block_nbr[b].begin(), block_nbr[b].end());
    graph.wgt.insert(graph.wgt.end(), block_wgt[b].begin(), block_wgt[b].end());
    for(std::uint32_t c : block_count[b])
    {
      graph.offset[i + 1] = graph.offset[i] + c;
      ++i;
    }
    std::vector<std::uint32_t>().swap(block_nbr[b]);
    std::vector<float>().swap(block_wgt[b]);
  }
  return true;
}

/// Yuksel's greedy elimination on `graph`: the sample of largest weight (the lower index on ties) goes
/// first, until `target_count` remain (`by_count`) or no two live samples weigh on each other. Returns the
/// indices kept, increasing; empty if `progress` is cancelled.
inline std::vector<std::uint32_t> eliminate_greedily(const Elimination_graph& graph, bool by_count,
                                                     std::size_t target_count, Progress* progress)
{
  const std::vector<std::size_t>& offset = graph.offset;
  const std::vector<std::uint32_t>& nbr = graph.nbr;
  const std::vector<float>& wgt = graph.wgt;
  const std::size_t n = offset.size() - 1;
  std::vector<std::uint32_t> kept;
  std::vector<std::uint8_t> alive(n, 1);
  auto weight = [&](std::size_t i) {
    double w = 0;
    for(std::size_t k = offset[i]; k < offset[i + 1]; ++k)
      if(alive[nbr[k]])
        w += wgt[k];
    return w;
  };
  std::vector<double> current(n);
  typedef std::pair<double, std::uint32_t> Item; // max weight first, then lower index
  auto cmp = [](const Item& a, const Item& b) {
    return a.first < b.first || (a.first == b.first && a.second > b.second);
  };
  std::priority_queue<Item, std::vector<Item>, decltype(cmp)> heap(cmp);
  for(std::size_t i = 0; i < n; ++i)
  {
    current[i] = weight(i);
    heap.push(Item(current[i], static_cast<std::uint32_t>(i)));
  }
  std::size_t remaining = n;
  for(std::size_t iteration = 1; !heap.empty(); ++iteration)
  {
    if(by_count && remaining <= target_count)
      break;
    if(progress && iteration % 8192 == 0)
    {
      progress->report(std::min(1., double(n - remaining) / double(n - (by_count ? target_count : 0) + 1)));
      if(progress->cancelled())
        return kept;
    }
    const Item top = heap.top();
    heap.pop();
    const std::uint32_t i = top.second;
    if(!alive[i] || top.first != current[i])
      continue; // stale entry
    // recompute exactly: the incremental updates accumulate rounding
    const double w = weight(i);
    if(w != current[i])
    {
      current[i] = w;
      heap.push(Item(w, i));
      continue;
    }
    if(!by_count && w <= 0)
      break; // no two live samples closer than min_distance
    alive[i] = 0;
    --remaining;
    for(std::size_t k = offset[i]; k < offset[i + 1]; ++k)
    {
      const std::uint32_t j = nbr[k];
      if(!alive[j])
        continue;
      current[j] = weight(j);
      heap.push(Item(current[j], j));
    }
  }
  for(std::size_t i = 0; i < n; ++i)
    if(alive[i])
      kept.push_back(static_cast<std::uint32_t>(i));
  return kept;
}

/// Returns the indices (increasing) of the samples of `points` that are kept.
/// If `target_count` > 0, exactly min(target_count, points.size()) samples are kept, with Yuksel's
/// r_max computed from `area`; otherwise samples are eliminated until no two kept samples are closer
/// than `min_distance`. The neighbour lists are built on `threads` threads (the result does not depend
/// on it). When `progress` is given and cancelled, returns an empty vector within a few milliseconds.
inline std::vector<std::uint32_t> eliminate_samples(const std::vector<Vec3>& points, std::size_t target_count,
                                                    double area, double min_distance, int threads = 1,
                                                    Progress* progress = nullptr)
{
  const std::size_t n = points.size();
  std::vector<std::uint32_t> kept;
  if(n == 0)
    return kept;
  const bool by_count = target_count > 0;
  if(by_count && target_count >= n)
  {
    kept.resize(n);
    for(std::size_t i = 0; i < n; ++i)
      kept[i] = static_cast<std::uint32_t>(i);
    return kept;
  }
  if(by_count && n > 4 * target_count)
  {
    // stage k reports over [1 - 2^-k, 1 - 2^-(k+1)] of the caller's stage
    const double start = progress ? progress->stage_start() : 0., width = progress ? progress->stage_width() : 1.;
    double done = 0;
    kept = eliminate_in_stages(points, target_count, [&](const std::vector<Vec3>& pts, std::size_t count) {
      if(progress)
        progress->begin_stage(start + width * done, width * 0.5 * (1. - done));
      done += 0.5 * (1. - done);
      return eliminate_samples(pts, count, area, 0., threads, progress);
    });
    if(progress)
      progress->begin_stage(start, width);
    return kept;
  }
  const double r_max = by_count ? poisson_radius_for_count(area, target_count) : 0.5 * min_distance;
  const double d_max = 2. * r_max;
  const double alpha = 8.;
  double r_min = 0;
  if(by_count)
  {
    const double beta = 0.65, gamma = 1.5;
    r_min = r_max * (1. - std::pow(double(target_count) / double(n), gamma)) * beta;
  }
  Progress no_progress(nullptr);
  Progress& prog = progress ? *progress : no_progress;
  // the first half of the caller's stage for the neighbour lists, the second for the elimination
  const double stage_start = prog.stage_start(), half = 0.5 * prog.stage_width();
  prog.begin_stage(stage_start, half);
  Elimination_graph graph;
  if(!build_elimination_graph(points, d_max, r_min, alpha, threads, prog, graph))
    return kept;
  prog.begin_stage(stage_start + half, half);
  return eliminate_greedily(graph, by_count, target_count, progress);
}

/// True when the exact-count mode of the pipeline is CGAL's `poisson_eliminate()`.
constexpr bool uses_cgal_poisson_eliminate()
{
#ifdef CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE
  return true;
#else
  return false;
#endif
}

#ifdef CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE
/// The exact-count mode by CGAL's `poisson_eliminate()` (CGAL 6.1 or later), with the same r_max
/// as `eliminate_samples()` (from `area`, not from the bounding box as CGAL's default would):
/// returns the indices (increasing) of the min(target_count, points.size()) samples kept.
inline std::vector<std::uint32_t> eliminate_samples_with_cgal(const std::vector<Vec3>& points, std::size_t target_count,
                                                              double area)
{
  typedef Local_kernel::Point_3 Point_3;
  const std::size_t n = points.size();
  std::vector<std::uint32_t> kept;
  if(target_count >= n)
  {
    kept.resize(n);
    for(std::size_t i = 0; i < n; ++i)
      kept[i] = static_cast<std::uint32_t>(i);
    return kept;
  }
  if(target_count == 0)
    return kept;
  if(n > 4 * target_count)
    return eliminate_in_stages(points, target_count, [&](const std::vector<Vec3>& p, std::size_t count) {
      return eliminate_samples_with_cgal(p, count, area);
    });
  std::vector<Point_3> pts;
  pts.reserve(n);
  for(const Vec3& p : points)
    pts.emplace_back(p.x(), p.y(), p.z());
  std::vector<Point_3> out;
  out.reserve(target_count);
  // CGAL's maximum_radius is the neighbourhood radius, 2 r_max in Yuksel's notation
  CGAL::poisson_eliminate(
      pts, target_count, std::back_inserter(out),
      CGAL::parameters::dimension(2).maximum_radius(2. * poisson_radius_for_count(area, target_count)));
  // CGAL returns the points, not their indices: find them again in lexicographic order (a point that
  // occurs several times is given each of its indices once)
  std::vector<std::uint32_t> order(n);
  for(std::size_t i = 0; i < n; ++i)
    order[i] = static_cast<std::uint32_t>(i);
  auto less = [&](std::uint32_t a, std::uint32_t b) { return pts[a] < pts[b] || (pts[a] == pts[b] && a < b); };
  std::sort(order.begin(), order.end(), less);
  std::vector<std::uint8_t> taken(n, 0);
  kept.reserve(out.size());
  for(const Point_3& q : out)
  {
    auto it =
        std::lower_bound(order.begin(), order.end(), q, [&](std::uint32_t a, const Point_3& b) { return pts[a] < b; });
    while(it != order.end() && pts[*it] == q && taken[*it])
      ++it;
    if(it == order.end() || !(pts[*it] == q))
      continue; // cannot happen: CGAL outputs input points
    taken[*it] = 1;
    kept.push_back(*it);
  }
  std::sort(kept.begin(), kept.end());
  return kept;
}
#endif

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
