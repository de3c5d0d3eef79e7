// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The evaluation protocol of doc/evaluation.md: degradation, metrics and the peak memory of a run.

#ifndef PSR_EVALUATION_H
#define PSR_EVALUATION_H

#include "psr/preprocess.h"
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

/// Several partial scans of one surface (multi-scan super-resolution, issue 11).
struct Multi_scan_options
{
  std::size_t scans = 4;      ///< the target and the others
  double keep_fraction = 0.1; ///< of the truth's points a viewer sees, for the target (the others 0.75 to 1.25 of it)
  double noise_fraction = 0;  ///< the target's (the others 0.75 to 1.25 of it)
  /// a viewer sees the truth's points whose normal is within acos(facing) of the direction towards it
  double facing = 0.3;
  /// the facing is judged on the truth's normals averaged within this radius (the surface under its texture,
  /// whose slopes a scanner facing the surface sees; 0: the truth's own normals)
  double smoothing_radius = 0;
  std::uint64_t seed = 1;
};

struct Multi_scan
{
  /// scans[0] is the target, in the truth's coordinates; each other scan is seen from another direction
  /// (golden-angle spiral), with its own subsampling and noise, moved by a random rigid motion
  std::vector<Oriented_points> scans;
  /// the truth's points the target's viewer sees: the truth of the metrics' coverage
  Oriented_points target_truth;
};

/// The scans of `truth` (dense samples of a shape of diagonal `diagonal`) as `o` says; each one degraded
/// (degrade(): its normals estimated and oriented like the truth's) before its motion.
Multi_scan make_multi_scan(const Oriented_points& truth, double diagonal, const Multi_scan_options& o);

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
