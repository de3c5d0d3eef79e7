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

/// Lloyd's relaxation after the elimination: the steps, and the nearest samples that cut a sample's
/// cell. An eliminated set is a Poisson-disk set, not an even one: on the egg-crate cube's faces its
/// coverage was 4% above that of CGAL's edge-aware upsampling, whose insertions fill the largest gaps
/// first; three steps bring every shape's coverage 3 to 5% lower (doc/results.md, session 47).
constexpr int relaxation_steps = 3;
constexpr unsigned int relaxation_neighbours = 12;
/// A sample whose neighbours leave an angle over this (radians) between consecutive directions to them
/// is on the border of the samples (a scan's border, or a part no patch covers) and stays where it is.
constexpr double relaxation_max_gap = 2.0943951023931953; // 120 degrees

struct Voronoi_cell_workspace
{
  std::vector<std::pair<double, double>> polygon, clipped;
  std::vector<double> angles;
};

/// The centroid `(cu, cv)` of the Voronoi cell of the origin of a plane among the points `offsets` of
/// that plane, restricted to the disc of radius `radius` (a 32-gon): the part of the disc nearer to the
/// origin than to any of them. False, with `(0, 0)`, where they leave an angle over `max_gap` between
/// consecutive directions to them (the origin is on the border of the points) or none is given.
inline bool voronoi_cell_centroid(const std::vector<std::pair<double, double>>& offsets, double radius, double max_gap,
                                  Voronoi_cell_workspace& ws, double& cu, double& cv)
{
  cu = cv = 0;
  ws.angles.clear();
  for(const auto& [u, v] : offsets)
    if(u != 0 || v != 0)
      ws.angles.push_back(std::atan2(v, u));
  if(ws.angles.empty())
    return false;
  std::sort(ws.angles.begin(), ws.angles.end());
  double gap = ws.angles.front() + 2. * CGAL_PI - ws.angles.back();
  for(std::size_t a = 1; a < ws.angles.size(); ++a)
    gap = std::max(gap, ws.angles[a] - ws.angles[a - 1]);
  if(gap > max_gap)
    return false;
  ws.polygon.clear();
  constexpr int sides = 32;
  for(int k = 0; k < sides; ++k)
  {
    const double a = 2. * CGAL_PI * k / sides;
    ws.polygon.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  for(const auto& [u, v] : offsets)
  {
    if(u == 0 && v == 0)
      continue;
    // the half-plane nearer to the origin than to (u, v): x u + y v <= (u^2 + v^2) / 2
    const double c = 0.5 * (u * u + v * v);
    ws.clipped.clear();
    for(std::size_t a = 0; a < ws.polygon.size(); ++a)
    {
      const auto& P = ws.polygon[a];
      const auto& Q = ws.polygon[(a + 1) % ws.polygon.size()];
      const double fp = P.first * u + P.second * v - c, fq = Q.first * u + Q.second * v - c;
      if(fp <= 0)
        ws.clipped.push_back(P);
      if((fp < 0 && fq > 0) || (fp > 0 && fq < 0))
      {
        const double t = fp / (fp - fq);
        ws.clipped.emplace_back(P.first + t * (Q.first - P.first), P.second + t * (Q.second - P.second));
      }
    }
    ws.polygon.swap(ws.clipped);
    if(ws.polygon.size() < 3)
      return false;
  }
  double area2 = 0, x = 0, y = 0;
  for(std::size_t a = 0; a < ws.polygon.size(); ++a)
  {
    const auto& P = ws.polygon[a];
    const auto& Q = ws.polygon[(a + 1) % ws.polygon.size()];
    const double cross = P.first * Q.second - Q.first * P.second;
    area2 += cross;
    x += (P.first + Q.first) * cross;
    y += (P.second + Q.second) * cross;
  }
  if(!(area2 > 0))
    return false;
  cu = x / (3. * area2);
  cv = y / (3. * area2);
  return true;
}

/// Lloyd's relaxation of samples on a surface, `steps` times: every sample moves to the centroid of its
/// Voronoi cell among its `relaxation_neighbours` nearest samples in its tangent plane (normal
/// `normals[i]`), within twice Yuksel's r_max for their count on `area` (voronoi_cell_centroid()), and
/// `project(q, facing, p, n, thread)` puts that point back on the surface (false where it cannot). All
/// samples move at once, from the previous step's positions, so the result does not depend on `threads`.
/// A sample on the border of the samples, or whose new place does not project or projects farther than
/// `max_move` from it, stays (its normal too); and with `data`, one that it would take farther than
/// `data_reach` from every point of `data` and farther than it was: the fields are least accurate in the
/// gaps of a scan, and a move into them trades accuracy for coverage (a sinusoid plane's points beyond
/// 0.75 spacings from every input point were 2.5 times less accurate, and all moves cost it 6%). Returns
/// the number of moves over all steps, or -1 if `progress` is cancelled (the samples are then those of
/// the last finished step).
template <typename Project>
long long relax_samples(std::vector<Vec3>& points, std::vector<Vec3>& normals, double area, int steps, double max_move,
                        int threads, Progress& progress, Project&& project, const Point_index* data = nullptr,
                        double data_reach = 0)
{
  const std::size_t n = points.size();
  long long moves = 0;
  if(n < 2 || steps <= 0)
    return 0;
  const double radius = 2. * poisson_radius_for_count(area, n);
  const double start = progress.stage_start(), width = progress.stage_width();
  struct Workspace
  {
    std::vector<std::pair<std::uint32_t, double>> near, data_near;
    std::vector<std::pair<double, double>> offsets;
    Voronoi_cell_workspace cell;
  };
  std::vector<Workspace> ws(static_cast<std::size_t>(std::max(threads, 1)));
  for(int step = 0; step < steps; ++step)
  {
    progress.begin_stage(start + width * step / steps, width / steps);
    const Point_index index(points);
    std::vector<Vec3> next_points(points), next_normals(normals);
    std::vector<std::uint8_t> moved(n, 0);
    parallel_for(n, std::max(threads, 1), progress, [&](std::size_t i, int t) {
      Workspace& w = ws[t];
      index.knn_query(points[i], relaxation_neighbours + 1, w.near); // the sample itself among them
      const Vec3 nrm = normals[i].normalized();
      const Vec3 t1 = nrm.unitOrthogonal(), t2 = nrm.cross(t1);
      w.offsets.clear();
      for(const auto& q : w.near)
        if(q.first != i)
        {
          const Vec3 e = points[q.first] - points[i];
          w.offsets.emplace_back(e.dot(t1), e.dot(t2));
        }
      double cu, cv;
      if(!voronoi_cell_centroid(w.offsets, radius, relaxation_max_gap, w.cell, cu, cv))
        return;
      const Vec3 q = points[i] + cu * t1 + cv * t2;
      Vec3 p, pn;
      if(!project(q, nrm, p, pn, t) || !((p - q).norm() <= max_move))
        return;
      if(data)
      {
        data->knn_query(p, 1, w.data_near);
        const double to_data = w.data_near.front().second;
        if(to_data > data_reach * data_reach)
        {
          data->knn_query(points[i], 1, w.data_near);
          if(to_data > w.data_near.front().second)
            return;
        }
      }
      next_points[i] = p;
      next_normals[i] = pn.dot(nrm) < 0 ? Vec3(-pn) : pn;
      moved[i] = 1;
    });
    if(progress.cancelled())
      return -1;
    points.swap(next_points);
    normals.swap(next_normals);
    moves += std::count(moved.begin(), moved.end(), std::uint8_t(1));
  }
  progress.begin_stage(start, width);
  return moves;
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
