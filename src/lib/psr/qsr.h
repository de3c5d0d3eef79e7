// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// CGAL::super_resolve_point_set() compiled once, for the tool, the benchmark and the tests: every one of
// them goes through the public function, whose named parameters are read and checked in one place.

#ifndef PSR_QSR_H
#define PSR_QSR_H

#include "psr/points.h"

#include <CGAL/Point_set_super_resolution/parameters.h>

#include <functional>
#include <optional>

namespace psr {

/// The named parameters of CGAL::super_resolve_point_set(), each absent (its automatic value) unless set.
struct Qsr_options
{
  std::optional<double> patch_radius;      ///< patch_radius
  std::optional<double> similarity_radius; ///< similarity_radius
  std::optional<unsigned int> lr_side;     ///< number_of_low_resolution_bins
  std::optional<unsigned int> sr_side;     ///< number_of_super_resolution_bins
  unsigned int max_similar = 16;           ///< maximum_number_of_similar_patches
  std::optional<std::size_t> output_count; ///< number_of_output_points (absent: the natural density)
  bool robust = true;                      ///< robust
  bool registration = true;                ///< registration
  bool merge_similar_samples = true;       ///< merge_similar_samples
  int threads = 0;                         ///< number_of_threads, 0: all cores
  std::function<bool(double)> callback;    ///< callback
  /// the ablation's switches and the --diagnose observer (the internal named parameter evaluation_switches)
  CGAL::Point_set_super_resolution::internal::Evaluation_switches evaluation;
};

typedef CGAL::Point_set_super_resolution::Super_resolution_report Report;

/// The library's measure of inconsistent orientation (see
/// CGAL::Point_set_super_resolution::maximum_orientation_conflict_fraction), over the points with finite
/// coordinates and non-zero normals.
double orientation_conflict_fraction(const Oriented_points& points);

/// Runs CGAL::super_resolve_point_set() on `input`; throws CGAL::Point_set_super_resolution::Super_resolution_error
/// on bad input or parameters.
Oriented_points super_resolve(const Oriented_points& input, const Qsr_options& options, Report* report = nullptr);

/// Multi-scan: runs CGAL::super_resolve_point_set() on `scans[0]` with the other scans lending their patches
/// (the named parameter scan_index_map, each scan's index its position in `scans`).
Oriented_points super_resolve_scans(const std::vector<Oriented_points>& scans, const Qsr_options& options,
                                    Report* report = nullptr);

/// Runs CGAL::estimate_super_resolution_parameters() on `input`: the parameters a run would choose,
/// and why (Report::parameter_reasons).
Report estimate_parameters(const Oriented_points& input, const Qsr_options& options);

/// Reads the options as CGAL::super_resolve_point_set() reads its named parameters, without running it:
/// throws CGAL::Point_set_super_resolution::Invalid_parameter where the function would.
void check_options(const Qsr_options& options);

} // namespace psr

#endif
