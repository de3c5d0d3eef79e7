// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What the tool does to a scan before super-resolving it: normals estimated and oriented, separate parts
// found, outliers removed (CGAL's point-set processing).

#ifndef PSR_PREPROCESS_H
#define PSR_PREPROCESS_H

#include "psr/points.h"

#include <cstdint>
#include <vector>

namespace psr {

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

} // namespace psr

#endif
