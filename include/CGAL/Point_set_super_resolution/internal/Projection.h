// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 5: the super-resolved surface and the projection onto it (paper section 6.2).
//
// proj(q) combines the projections of q onto the super-resolved patches of the input points nearest
// to q, with weights w_prox = exp(-|p - q|^2 / (2 sigma^2)) (sigma from proximity_scale()), robustly:
// the minimiser of sum w_prox |proj(q, P_p) - q~| by iteratively reweighted least squares. Candidates
// are a jittered grid over each input point's restricted Voronoi cell, so they are as dense everywhere,
// and their number (and memory) is linear in the output.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PROJECTION_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PROJECTION_H

#include <CGAL/Point_set_super_resolution/internal/Descriptor.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// The scale `sigma` of the projection's proximity weights, from the width of a low-resolution bin:
/// one and a half bins. The paper's "comparable to d_sr" and our half bin (until session 24) let the
/// nearest patch decide alone; the fine fields of neighbouring patches err independently (each its own
/// samples' fit, its own twins), and at three times the width, with the 16 nearest patches instead of 8,
/// their average is 23% more accurate on a bumpy sphere and 35% on a knurled torus at 0.01% noise, 8%
/// and 11% at 0.1%, 7% on the untextured torus, the detail kept (4,000 points; wider than that, or 24
/// patches, changed under 2%; doc/results.md, session 24). Fields accurate near their centres only lose
/// (the ablation without similar patches, whose fine grid is coarser: 12 to 77% at 0.01% noise).
inline double proximity_scale(double lr_bin_width)
{
  return 1.5 * lr_bin_width;
}

/// Super-resolved patches of one scan: patch i has frame `patches->frames[i]` and fine heights
/// `heights[i * grid.size() ...]`.
struct Super_resolved_surface
{
  const Patch_set* patches = nullptr;
  const Point_index* centres = nullptr; ///< index of the scan's points (patch centres)
  Grid_geometry grid;
  std::vector<float> heights;
  std::vector<std::uint8_t> bin_valid;
  std::vector<std::uint8_t> patch_valid;
  /// the patches the projection combines, of the valid ones (every valid one when empty): the merge
  /// (stage 4b) refits a subset, and only those are combined
  std::vector<std::uint8_t> combined;
  /// per patch, the anisotropy of the kernel its field was fitted with (stage 4; empty without a kernel):
  /// the merge (stage 4b) fits with it again
  std::vector<Kernel_anisotropy> anisotropy;
  /// per patch, whether it is a height field of its frame (is_height_field_of_frame(): no own sample within
  /// the patch radius far off its plane); the projection combines those where they cover the point (all
  /// patches when empty)
  std::vector<std::uint8_t> height_field;
  double sigma = 0;    ///< scale of the proximity weights (proximity_scale())
  unsigned int k = 16; ///< nearest input points whose patches are combined per projection (8 until session 24)

  /// Projection of the world point q onto patch i; false if q is not over its valid bins.
  bool project_on_patch(std::size_t i, const Vec3& q, Vec3& p, Vec3* normal) const
  {
    const Local_frame& f = patches->frames[i];
    double u, v, h;
    if(!to_patch_coordinates(f, q, u, v, h))
      return false;
    double H;
    if(!interpolate(i, u, v, H))
      return false;
    p = from_patch_coordinates(f, u, v, H);
    if(normal)
    {
      const double d = 0.5 * grid.bin_width;
      double Hu, Hv;
      const Vec3 pu = interpolate(i, u + d, v, Hu) ? from_patch_coordinates(f, u + d, v, Hu) : p;
      const Vec3 pv = interpolate(i, u, v + d, Hv) ? from_patch_coordinates(f, u, v + d, Hv) : p;
      const Vec3 mu = interpolate(i, u - d, v, Hu) ? from_patch_coordinates(f, u - d, v, Hu) : p;
      const Vec3 mv = interpolate(i, u, v - d, Hv) ? from_patch_coordinates(f, u, v - d, Hv) : p;
      Vec3 nn = (pu - mu).cross(pv - mv);
      if(!(nn.squaredNorm() > 0) || !nn.allFinite())
        nn = f.n;
      nn.normalize();
      if(nn.dot(f.n) < 0)
        nn = -nn;
      *normal = nn;
    }
    return p.allFinite();
  }

  /// the fine height of patch i at (u, v): bicubic where its 16 bins around are valid, else bilinear
  /// where its valid bins weigh at least a quarter
  bool interpolate(std::size_t i, double u, double v, double& H) const
  {
    return bicubic_height(grid, heights.data() + i * grid.size(), bin_valid.data() + i * grid.size(), u, v, 0.25, H);
  }

  struct Workspace
  {
    std::vector<std::pair<std::uint32_t, double>> near;
    std::vector<Vec3> proj, nrm;
    std::vector<double> w0, w;
  };

  /// The projections of q onto the patches of `ws.near` that project() combines (into `ws.proj`, their
  /// normals into `ws.nrm` with `normals`, their centres' squared distances to q into `ws.w0`): the valid,
  /// combined ones facing the way of `facing`, and with `height_fields_only` those that are height fields.
  void project_on_patches(const Vec3& q, const Vec3& facing, bool normals, bool height_fields_only, Workspace& ws) const
  {
    ws.proj.clear();
    ws.nrm.clear();
    ws.w0.clear();
    for(const auto& nd : ws.near)
    {
      if(!patch_valid[nd.first] || (!combined.empty() && !combined[nd.first]) ||
         patches->frames[nd.first].n.dot(facing) < 0 || (height_fields_only && !height_field[nd.first]))
        continue;
      Vec3 p, n;
      if(!project_on_patch(nd.first, q, p, normals ? &n : nullptr))
        continue;
      ws.proj.push_back(p);
      ws.nrm.push_back(n);
      ws.w0.push_back((patches->frames[nd.first].origin - q).squaredNorm());
    }
  }

  /// Projects q onto the super-resolved surface; false where no patch covers q, or none covers the point
  /// that the first of the two passes moves it to (a mean of fields that do not overlap). The patches combined are
  /// those of the `k` nearest centres whose frames face the way of `facing` (normals at less than 90
  /// degrees; the pipeline gives the normal of the cell the candidate comes from), so that the two sides of
  /// a part a few spacings thick are not averaged: the far side's centres can be nearer than the own side's.
  /// Of those, the height fields of their frames (`height_field`) where one covers q: a patch on a part
  /// that turns back within its radius (the rim of a thin part) has a field that models none of it, and
  /// CGAL's elephant, whose ears, trunk and tail are 1 to 3 spacings thick, was 4 to 6% less accurate with
  /// them averaged in (doc/results.md, session 45).
  bool project(const Vec3& q0, Vec3& out, Vec3& normal, Workspace& ws, const Vec3& facing) const
  {
    centres->knn_query(q0, k, ws.near);
    Vec3 q = q0;
    const double inv2s2 = 1. / (2. * sigma * sigma);
    const double eps = 1e-6 * sigma;
    bool height_fields_only = !height_field.empty();
    for(int outer = 0; outer < 2; ++outer)
    {
      const bool last = outer == 1;
      project_on_patches(q, facing, last, height_fields_only, ws);
      if(ws.proj.empty() && height_fields_only && !last)
      {
        height_fields_only = false; // no height field covers q: every patch facing its way, for both passes
        project_on_patches(q, facing, last, false, ws);
      }
      if(ws.proj.empty())
        return false; // none covers q, or none covers where the first pass moved it (between fields)
      // Gaussian proximity weights relative to the nearest patch (weight 1), so that none underflows
      // far from every patch
      const double d2min = *std::min_element(ws.w0.begin(), ws.w0.end());
      for(double& w : ws.w0)
        w = std::exp(-(w - d2min) * inv2s2) + 1e-12;
      // IRLS for the robust combination: Huber weights, L1 beyond `huber`, so that a patch that
      // disagrees is rejected and agreeing patches average
      ws.w = ws.w0;
      const double huber = 0.25 * grid.bin_width;
      Vec3 m = Vec3::Zero();
      for(int it = 0; it < 6; ++it)
      {
        Vec3 s = Vec3::Zero();
        double sw = 0;
        for(std::size_t t = 0; t < ws.proj.size(); ++t)
        {
          s += ws.w[t] * ws.proj[t];
          sw += ws.w[t];
        }
        m = s / sw;
        for(std::size_t t = 0; t < ws.proj.size(); ++t)
          ws.w[t] = ws.w0[t] * std::min(1., huber / std::max((ws.proj[t] - m).norm(), eps));
      }
      q = m;
      if(last)
      {
        Vec3 n = Vec3::Zero();
        for(std::size_t t = 0; t < ws.proj.size(); ++t)
          n += ws.w[t] * ws.nrm[t];
        double sw = 0;
        for(double w : ws.w)
          sw += w;
        if(!(n.norm() > 1e-6 * sw))
          n = patches->frames[ws.near.front().first].n;
        normal = n.normalized();
      }
    }
    out = q;
    return out.allFinite() && normal.allFinite();
  }
};

/// A deterministic number in [0, 1) from three integers (splitmix64 of their mix).
inline double hash_unit(std::uint64_t a, std::uint64_t b, std::uint64_t c)
{
  std::uint64_t z =
      a * 0x9E3779B97F4A7C15ull + b * 0xBF58476D1CE4E5B9ull + c * 0x94D049BB133111EBull + 0x2545F4914F6CDD1Dull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return double(z >> 11) * (1. / 9007199254740992.);
}

/// The neighbours of a cell's point that cell_candidates() takes: the nearest `cell_neighbours` cut its
/// cell and say where the sampling surrounds it, all `hull_neighbours` bound the data (the knn query
/// asks for the point itself and `hull_neighbours` more).
constexpr std::size_t cell_neighbours = 12;
constexpr std::size_t hull_neighbours = 24;

/// The largest angles, seen from `(cu, cv)` in the tangent plane of `f` (coordinates relative to
/// `site`), between consecutive directions to the points of `neighbours` other than `i` and to `site`
/// itself: `.first` over the first `near` entries of `neighbours` only, `.second` over all of them. Under
/// half a turn when the points surround `(cu, cv)`, over it when it is outside their hull. The angles
/// are computed and sorted once for both.
inline std::pair<double, double> largest_angular_gaps(std::size_t i, const Vec3& site, const Local_frame& f,
                                                      const std::vector<Vec3>& sites,
                                                      const std::vector<std::pair<std::uint32_t, double>>& neighbours,
                                                      std::size_t near, double cu, double cv,
                                                      std::vector<std::pair<double, bool>>& angles)
{
  angles.clear();
  for(std::size_t q = 0; q < neighbours.size(); ++q)
    if(neighbours[q].first != i)
    {
      const Vec3 e = sites[neighbours[q].first] - site;
      angles.emplace_back(std::atan2(e.dot(f.t2) - cv, e.dot(f.t1) - cu), q < near);
    }
  angles.emplace_back(std::atan2(-cv, -cu), true); // the site itself
  std::sort(angles.begin(), angles.end());
  auto gap = [&](bool near_only) {
    double first = 0, last = 0, largest = 0;
    bool any = false;
    for(const auto& [angle, is_near] : angles)
      if(is_near || !near_only)
      {
        if(any)
          largest = std::max(largest, angle - last);
        else
          first = angle;
        last = angle;
        any = true;
      }
    return std::max(largest, first + 2 * CGAL_PI - last);
  };
  return {gap(true), gap(false)};
}

/// The candidate points of the cell of input point `i`: the points of a jittered grid of spacing
/// `spacing` over its frame `f`, lifted onto its super-resolved heights where they are valid (onto the
/// frame's surface if it has none), that are closer to `sites[i]` than to any of its `neighbours` (pairs
/// index, squared distance, from the nearest, `i` among them: its restricted Voronoi cell, or a superset
/// of it when a natural neighbour is not among them), within the farthest neighbour's distance and
/// `max_radius`, and inside the data (below). Every part of the surface is in one cell, so the candidates
/// are as dense everywhere, whatever the input's density.
inline void cell_candidates(const Super_resolved_surface& s, std::size_t i, const Local_frame& f,
                            const std::vector<Vec3>& sites,
                            const std::vector<std::pair<std::uint32_t, double>>& neighbours, double spacing,
                            double max_radius, std::vector<Vec3>& out)
{
  const bool field = s.patch_valid[i] != 0;
  double r2 = 0;
  for(const auto& nb : neighbours)
    r2 = std::max(r2, nb.second);
  const double radius = std::min(max_radius, std::sqrt(r2));
  const int reach = static_cast<int>(std::ceil(radius / spacing));
  const Vec3& site = sites[i];
  double nearest2 = std::numeric_limits<double>::infinity();
  for(const auto& nb : neighbours)
    if(nb.first != i)
      nearest2 = std::min(nearest2, nb.second);
  const double border2 = 0.25 * nearest2;
  std::vector<std::pair<double, bool>> angles;
  for(int a = -reach; a <= reach; ++a)
    for(int b = -reach; b <= reach; ++b)
    {
      const std::uint64_t ka = static_cast<std::uint64_t>(a + reach), kb = static_cast<std::uint64_t>(b + reach);
      const double u = (a + hash_unit(i, ka, kb) - 0.5) * spacing;
      const double v = (b + hash_unit(i, kb + 0x10000, ka) - 0.5) * spacing;
      if(u * u + v * v > radius * radius)
        continue;
      double H = 0; // without a fine field, on the tangent plane: the projection moves it onto the
                    // patches that cover it
      if(field && !s.interpolate(i, u, v, H))
        continue; // the cell's point has a field, which does not reach there
      const Vec3 c = from_patch_coordinates(f, u, v, H);
      const double d2 = (c - site).squaredNorm();
      bool inside = c.allFinite();
      for(const auto& nb : neighbours)
        if(nb.first != i && (c - sites[nb.first]).squaredNorm() < d2)
        {
          inside = false;
          break;
        }
      if(!inside)
        continue;
      const Vec3 dc = c - site;
      const double cu = dc.dot(f.t1), cv = dc.dot(f.t2);
      const auto [near_gap, hull_gap] =
          largest_angular_gaps(i, site, f, sites, neighbours, 1 + cell_neighbours, cu, cv, angles);
      // into a gap of the sampling: beyond half the nearest neighbour's distance, only where the
      // nearest neighbours surround the candidate (no angular gap much over half a turn; a little more
      // than half a turn because the cells of a sampling's obtuse triangles reach past their
      // neighbours' hull)
      if(d2 > border2 && near_gap >= 1.15 * CGAL_PI)
        continue;
      // at the scan's border: only inside the hull of all the neighbours, so that the output does not
      // spill past the data. The rule above lets it reach half the nearest neighbour's distance past
      // the border sites, and there the surface is not: on a sinusoid-plane of 4,000 points at 0.01%
      // noise, the 1.4% of the output that lay past the border made 70% of its error (accuracy
      // 0.000403 -> 0.000145; doc/results.md, session 19). With the 24 neighbours rather than the 12,
      // a gap in the sampling is surrounded, and the cells cover it as before.
      if(hull_gap >= CGAL_PI)
        continue;
      out.push_back(c);
    }
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
