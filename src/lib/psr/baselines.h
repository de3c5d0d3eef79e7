// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Baselines to compare QSR with, at the same output size: APSS (Guennebaud & Gross, "Algebraic point
// set surfaces", SIGGRAPH 2007), RIMLS (Oztireli, Guennebaud & Gross, "Feature preserving point set
// surfaces based on non-linear kernel regression", Eurographics 2009), and CGAL's
// edge_aware_upsample_point_set (Huang et al. 2013).

#ifndef PSR_BASELINES_H
#define PSR_BASELINES_H

#include "psr/points.h"

#include <string>

namespace psr {

struct Mls_options
{
  /// support radius h of the weights (1 - d^2 / h^2)^4, in average spacings (each method's usual
  /// filter scale: 2 for both in MeshLab, where the spacing is the local one)
  double scale_in_spacings = 2.;
  int max_projection_iterations = 15;
  double projection_accuracy = 1e-4; ///< relative to the spacing
  // RIMLS
  double sigma_r = 0.5;  ///< residual scale, in units of h
  double sigma_n = 0.75; ///< normal scale ("sharpness")
  int max_fitting_iterations = 3;
};

/// A plain local fit: each input point's degree-2 jet (its `k` neighbours) is sampled around the point
/// and candidates are projected onto the jet of their nearest input point, then resampled to `count`
/// points by sample elimination. What interpolation alone gives, without similar patches.
Oriented_points local_fit_upsample(const Oriented_points& input, std::size_t count, unsigned int k = 18);

/// Points near the surface, well spread, `count` of them: samples of each input point's jet around it,
/// resampled by sample elimination. The starting points that the MLS baselines project.
Oriented_points near_surface_candidates(const Oriented_points& input, std::size_t count);

/// APSS projection of each point of `candidates` onto the surface of `input` (iterated sphere fits).
Oriented_points apss_project(const Oriented_points& input, const Oriented_points& candidates,
                             const Mls_options& o = Mls_options());
/// RIMLS projection (robust implicit MLS, iterated).
Oriented_points rimls_project(const Oriented_points& input, const Oriented_points& candidates,
                              const Mls_options& o = Mls_options());
/// CGAL::edge_aware_upsample_point_set to `count` points (input points included), default parameters
/// but for the neighbour radius (3 average spacings, CGAL's own default rule).
Oriented_points edge_aware_upsample(const Oriented_points& input, std::size_t count);

/// Every upsampling method by name: "qsr", "apss", "rimls", "ear", "local-fit".
inline std::vector<std::string> method_names()
{
  return {"qsr", "apss", "rimls", "ear", "local-fit"};
}

/// A baseline by name ("apss", "rimls", "ear" or "local-fit") to `count` points; throws
/// std::invalid_argument for another name.
Oriented_points upsample(const std::string& method, const Oriented_points& input, std::size_t count);

} // namespace psr

#endif
