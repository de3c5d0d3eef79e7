// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The evaluation protocol of doc/evaluation.md: degradation, metrics, and a plain local-fit upsampler
// (the "input's own interpolation") to compare against.

#ifndef PSR_EVALUATION_H
#define PSR_EVALUATION_H

#include "psr/shapes.h"

#include <cstdint>
#include <functional>

namespace psr {

struct Degradation
{
  double keep_fraction = 0.1; ///< fraction of the ground truth kept
  double noise_fraction = 0;  ///< Gaussian noise sigma, as a fraction of the diagonal
  unsigned int normal_neighbors = 18;
  std::uint64_t seed = 1;
};

/// Keeps a random fraction of `truth`, adds noise, re-estimates normals by jet fitting and orients
/// them like the truth's (the protocol of doc/evaluation.md).
Oriented_points degrade(const Oriented_points& truth, double diagonal, const Degradation& d);

/// Normals by jet fitting on `k` neighbours (CGAL::jet_estimate_normals), in place.
void estimate_normals(Oriented_points& points, unsigned int k);
/// Orients normals with a minimum spanning tree (CGAL::mst_orient_normals); returns the number of points
/// that could not be oriented.
std::size_t orient_normals_mst(Oriented_points& points, unsigned int k);

/// The separate parts of `points`: the connected components of the graph that joins each point to
/// those of its `k` nearest neighbours closer than `reach` times the median distance of the points to
/// their k-th nearest neighbour (returned in `link`). Each part lists its points in increasing order; the
/// parts come in the order of their first point.
std::vector<std::vector<std::uint32_t>> separate_parts(const Oriented_points& points, unsigned int k, double reach,
                                                       double& link);

/// Removes outliers with CGAL::remove_outliers (the paper's preprocessing): at most 5% of the points,
/// only those whose distance to their `k` nearest neighbours (the root of its mean square) exceeds twice
/// its mean over the points (CGAL::compute_average_spacing() with the same `k`). Keeps
/// the order of the others; returns the number removed.
std::size_t remove_outliers(Oriented_points& points, unsigned int k = 24);

struct Metrics
{
  double coverage = 0;              ///< RMSE from each ground-truth point to its nearest output point
  double accuracy = 0;              ///< RMSE from each output point to the true surface
  double p99 = 0;                   ///< 99th percentile of the output-to-surface distance
  double mean_normal_error_deg = 0; ///< mean angle between output normals and the truth's nearest normal
  std::size_t size = 0;
};

/// Metrics of `output` against `truth` (dense samples) and the exact distance to the surface.
Metrics measure(const Oriented_points& output, const Oriented_points& truth,
                const std::function<double(const Vec3&)>& distance_to_surface);

/// A plain local fit: each input point's degree-2 jet (its `k` neighbours) is sampled around the point
/// and candidates are projected onto the jet of their nearest input point, then resampled to `count`
/// points by sample elimination. What interpolation alone gives, without similar patches.
Oriented_points local_fit_upsample(const Oriented_points& input, std::size_t count, unsigned int k = 18);

/// The peak memory of a piece of work: construct it before, read peak_bytes() after. On Linux it resets
/// the kernel's high-water mark of the resident set (/proc/self/clear_refs) after returning freed memory
/// to the system (malloc_trim), and gives the high-water mark's rise above the resident size at the
/// start. Elsewhere, or where the mark cannot be reset, available() is false and peak_bytes() 0.
class Peak_memory
{
public:
  Peak_memory();
  bool available() const { return m_available; }
  double peak_bytes() const;

private:
  bool m_available = false;
  double m_start = 0;
};

/// Root mean square of values.
double rms(const std::vector<double>& v);

} // namespace psr

#endif
