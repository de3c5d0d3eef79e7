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
