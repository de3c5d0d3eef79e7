// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// CGAL::super_resolve_point_set() compiled once, for the tool, the benchmark and the tests.

#ifndef PSR_QSR_H
#define PSR_QSR_H

#include "psr/shapes.h"

#include <CGAL/Point_set_super_resolution/parameters.h>

#include <functional>

namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {
struct Stage_observer;
}
} // namespace Point_set_super_resolution
} // namespace CGAL

namespace psr {

struct Qsr_options
{
  double patch_radius = 0;      ///< 0: default
  double similarity_radius = 0; ///< 0: default
  unsigned int lr_bins = 0;     ///< grid side, 0: default
  unsigned int sr_bins = 0;     ///< grid side, 0: default
  unsigned int max_similar = 16;
  std::size_t output_size = 0; ///< 0: natural density
  bool robust = true;
  bool registration = true;
  bool kernel_heights = true;         ///< false: local linear heights of all similar patches' samples merged (ablation)
  bool anisotropic_kernel = true;     ///< false: the kernel of the fine heights always isotropic (ablation)
  bool wave_kernel = true;            ///< false: no waves of a periodic detail in the kernel (ablation)
  bool base_frames = true;            ///< false: quadric frames over the patch radius, as in the paper (ablation)
  bool similar_prior = false;         ///< true: the similar patches' samples as the kernel's prior mean (ablation)
  bool merge_similar_samples = false; ///< the named parameter merge_similar_samples
  int threads = 0;                    ///< 0: all cores
  std::function<bool(double)> callback;
  /// sees the intermediate results (the benchmark's --diagnose); does not change the result
  CGAL::Point_set_super_resolution::internal::Stage_observer* observer = nullptr;
};

typedef CGAL::Point_set_super_resolution::Super_resolution_report Report;

/// The library's measure of inconsistent orientation (see
/// CGAL::Point_set_super_resolution::maximum_orientation_conflict_fraction), over the points with finite
/// coordinates and non-zero normals.
double orientation_conflict_fraction(const Oriented_points& points);

/// Runs QSR on `input`; throws CGAL::Point_set_super_resolution::Super_resolution_error on bad input.
Oriented_points super_resolve(const Oriented_points& input, const Qsr_options& options, Report* report = nullptr);

} // namespace psr

#endif
