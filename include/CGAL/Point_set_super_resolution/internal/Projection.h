// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 5: the super-resolved surface and the projection onto it (paper section 6.2).
//
// proj(q) combines the projections of q onto the super-resolved patches of the input points nearest
// to q, with weights w_prox = exp(-|p - q|^2 / (2 sigma^2)), robustly: the minimiser of
// sum w_prox |proj(q, P_p) - q~| by iteratively reweighted least squares. Candidates are the lifted
// valid bins of each patch near its own centre, so their number (and memory) is linear in the output.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PROJECTION_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PROJECTION_H

#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>

#include <algorithm>
#include <cmath>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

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
  double sigma = 0;   ///< scale of the proximity weights
  unsigned int k = 8; ///< patches combined per projection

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

  /// the fine height of patch i at (u, v), where its valid bins weigh at least a quarter
  bool interpolate(std::size_t i, double u, double v, double& H) const
  {
    return bilinear_height(grid, heights.data() + i * grid.size(), bin_valid.data() + i * grid.size(), u, v, 0.25, H);
  }

  struct Workspace
  {
    std::vector<std::pair<std::uint32_t, double>> near;
    std::vector<Vec3> proj, nrm;
    std::vector<double> w0, w;
  };

  /// Projects q onto the super-resolved surface; false where no patch covers q.
  bool project(const Vec3& q0, Vec3& out, Vec3& normal, Workspace& ws) const
  {
    centres->knn_query(q0, k, ws.near);
    Vec3 q = q0;
    const double inv2s2 = 1. / (2. * sigma * sigma);
    const double eps = 1e-6 * sigma;
    bool ok = false;
    for(int outer = 0; outer < 2; ++outer)
    {
      const bool last = outer == 1;
      ws.proj.clear();
      ws.nrm.clear();
      ws.w0.clear();
      for(const auto& nd : ws.near)
      {
        if(!patch_valid[nd.first])
          continue;
        Vec3 p, n;
        if(!project_on_patch(nd.first, q, p, last ? &n : nullptr))
          continue;
        const Vec3 c = patches->frames[nd.first].origin;
        ws.proj.push_back(p);
        ws.nrm.push_back(n);
        ws.w0.push_back((c - q).squaredNorm());
      }
      if(ws.proj.empty())
        return ok;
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
      ok = true;
    }
    out = q;
    return out.allFinite() && normal.allFinite();
  }
};

/// The candidate points of patch i: its valid fine bins within `emit_radius` of its centre (in patch
/// coordinates), lifted onto the patch's super-resolved surface.
inline void patch_candidates(const Super_resolved_surface& s, std::size_t i, double emit_radius, std::vector<Vec3>& out)
{
  const Local_frame& f = s.patches->frames[i];
  const int m = s.grid.side;
  const float* hh = s.heights.data() + i * s.grid.size();
  const std::uint8_t* vv = s.bin_valid.data() + i * s.grid.size();
  for(int a = 0; a < m; ++a)
    for(int b = 0; b < m; ++b)
    {
      const double u = s.grid.centre(a), v = s.grid.centre(b);
      if(u * u + v * v > emit_radius * emit_radius || !vv[a * m + b])
        continue;
      out.push_back(from_patch_coordinates(f, u, v, hh[a * m + b]));
    }
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
