// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 4: super-resolved patches (paper section 6.1).
//
// The samples of a patch and of its similar patches, each in its own patch coordinates (u, v, h), are
// lifted onto the query patch: a similar patch's (u, v) are turned half a turn when it matched in the
// other frame orientation, shifted by its registration, and its heights offset, which is "deforming the
// quadrics of all the patches onto the query's". The heights of the fine grid are the weighted medians
// (eq. 5) or means (eq. 4) with weights w_sim * exp(-t^2 / d_sr^2).

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PATCH_SYNTHESIS_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PATCH_SYNTHESIS_H

#include <CGAL/Point_set_super_resolution/internal/Similarity_search.h>

#include <cmath>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// The super-resolved grid geometry for patch radius `radius` and side `sr_side`.
inline Grid_geometry sr_grid(double radius, int sr_side)
{
  Grid_geometry g;
  g.side = sr_side;
  g.bin_width = 2. * radius / sr_side;
  return g;
}

/// Appends the samples of patch `m.patch` of `source`, lifted onto the query's coordinates, to `out`.
inline void lift_samples(const Patch_set& source, const Match& m, std::vector<Weighted_sample>& out)
{
  const std::size_t b = source.sample_offset[m.patch], e = source.sample_offset[m.patch + 1];
  for(std::size_t k = b; k < e; ++k)
  {
    const Patch_point& p = source.samples[k];
    float u, v;
    m.lift(p.u, p.v, u, v);
    out.push_back(Weighted_sample{u, v, p.h + m.height_correction(u, v), m.weight});
  }
}

/// Refines the registration of a similar patch against the current super-resolved estimate `field` of
/// the query: the rotation, shift and height offset minimising `sum w (h + dh - H(lift(u, v)))^2` over
/// the match's samples, by damped Gauss-Newton with bilinear interpolation of `field`, weights 1/|r|
/// (IRLS for L1) when `robust`. The shift moves at most `max_shift` and the angle at most 0.35 rad
/// from where they start.
inline void refine_registration(const Patch_set& source, const Height_field& field, bool robust, double max_shift,
                                Match& m)
{
  const std::size_t b = source.sample_offset[m.patch], e = source.sample_offset[m.patch + 1];
  const double sign = m.flipped ? -1. : 1.;
  const Grid_geometry& g = field.grid;
  const double du0 = m.du, dv0 = m.dv, a0 = m.angle, max_angle = 0.35;
  double du = m.du, dv = m.dv, dh = m.dh, angle = m.angle;
  const double eps = 1e-3 * g.bin_width;
  // height and gradient of the field at (u, v)
  auto sample = [&](double u, double v, double& H, double& Hu, double& Hv) {
    const double fi = g.index(u), fj = g.index(v);
    const int mside = g.side;
    if(!(fi >= 0 && fj >= 0 && fi <= mside - 1 && fj <= mside - 1))
      return false;
    const int i0 = std::min(static_cast<int>(fi), mside - 2), j0 = std::min(static_cast<int>(fj), mside - 2);
    const int k00 = i0 * mside + j0, k01 = k00 + 1, k10 = k00 + mside, k11 = k10 + 1;
    if(!(field.valid[k00] && field.valid[k01] && field.valid[k10] && field.valid[k11]))
      return false;
    const double x = fi - i0, y = fj - j0;
    const double h00 = field.height[k00], h01 = field.height[k01], h10 = field.height[k10], h11 = field.height[k11];
    H = (1 - x) * (1 - y) * h00 + (1 - x) * y * h01 + x * (1 - y) * h10 + x * y * h11;
    Hu = ((1 - y) * (h10 - h00) + y * (h11 - h01)) / g.bin_width;
    Hv = ((1 - x) * (h01 - h00) + x * (h11 - h10)) / g.bin_width;
    return true;
  };
  double q[5] = {m.quadric[0], m.quadric[1], m.quadric[2], m.quadric[3], m.quadric[4]};
  const double scale = 1. / (0.5 * g.side * g.bin_width); // (u, v) in units of the patch radius
  for(int it = 0; it < 8; ++it)
  {
    typedef Eigen::Matrix<double, 9, 9> M9;
    typedef Eigen::Matrix<double, 9, 1> V9;
    M9 A = M9::Zero();
    V9 rhs = V9::Zero();
    int used = 0;
    const double c = std::cos(angle), s = std::sin(angle);
    for(std::size_t k = b; k < e; ++k)
    {
      const Patch_point& p = source.samples[k];
      // lifted position and its derivative with respect to the angle
      const double ru = sign * (c * p.u - s * p.v), rv = sign * (s * p.u + c * p.v);
      const double lu = ru + du, lv = rv + dv;
      double H, Hu, Hv;
      if(!sample(lu, lv, H, Hu, Hv))
        continue;
      const double x = lu * scale, y = lv * scale;
      const double corr = dh + q[0] * lu + q[1] * lv + q[2] * lu * lu + q[3] * lu * lv + q[4] * lv * lv;
      // d corr / d (du, dv) along with the field's gradient
      const double cu = q[0] + 2 * q[2] * lu + q[3] * lv, cv = q[1] + q[3] * lu + 2 * q[4] * lv;
      const double r = p.h + corr - H;
      const double w = robust ? 1. / std::max(std::abs(r), eps) : 1.;
      const double gu = cu - Hu, gv = cv - Hv;
      V9 J;
      J << gu * (-rv) + gv * ru, gu, gv, 1., x, y, x * x, x * y, y * y;
      A += w * J * J.transpose();
      rhs += w * J * r;
      ++used;
    }
    if(used < 18)
      return;
    A.diagonal() *= 1.01;
    A.diagonal().array() += 1e-12 * A.diagonal().maxCoeff() + 1e-300;
    const V9 step = A.ldlt().solve(-rhs);
    if(!step.allFinite())
      return;
    angle = std::max(a0 - max_angle, std::min(a0 + max_angle, angle + step[0]));
    du += step[1];
    dv += step[2];
    dh += step[3];
    q[0] += step[4] * scale;
    q[1] += step[5] * scale;
    q[2] += step[6] * scale * scale;
    q[3] += step[7] * scale * scale;
    q[4] += step[8] * scale * scale;
    const double su = du - du0, sv = dv - dv0, sn = std::sqrt(su * su + sv * sv);
    if(sn > max_shift)
    {
      du = du0 + su * max_shift / sn;
      dv = dv0 + sv * max_shift / sn;
    }
    if(std::abs(step[1]) + std::abs(step[2]) < 1e-4 * g.bin_width && std::abs(step[0]) < 1e-4)
      break;
  }
  for(int k = 0; k < 5; ++k)
    m.quadric[k] = static_cast<float>(q[k]);
  m.angle = static_cast<float>(angle);
  m.du = static_cast<float>(du);
  m.dv = static_cast<float>(dv);
  m.dh = static_cast<float>(dh);
}

/// Super-resolved height field of patch `i` of `query_set` from its own samples (weight 1) and those of
/// its `matches` (in `sources[match_sets[k]]`, weights w_sim). With `registration_rounds` > 0, each
/// similar patch is then registered onto the estimate (refine_registration()) and the field rebuilt.
inline void synthesize_patch(const std::vector<const Patch_set*>& sources, std::uint32_t query_set, std::uint32_t i,
                             std::vector<Match>& matches, const std::vector<std::uint32_t>& match_sets,
                             const Grid_geometry& grid, bool robust, int registration_rounds, double max_shift,
                             Height_field& out, std::vector<Weighted_sample>& scratch, Height_field_workspace& ws)
{
  const double sigma = grid.bin_width / std::sqrt(2.); // exp(-t^2 / d_sr^2)
  auto build = [&]() {
    scratch.clear();
    Match self;
    self.patch = i;
    lift_samples(*sources[query_set], self, scratch);
    for(std::size_t k = 0; k < matches.size(); ++k)
      lift_samples(*sources[match_sets.empty() ? query_set : match_sets[k]], matches[k], scratch);
    estimate_height_field(scratch, grid, sigma, grid.bin_width, robust, out, ws, 1); // local linear
  };
  build();
  if(matches.empty())
    return;
  for(int round = 0; round < registration_rounds; ++round)
  {
    for(std::size_t k = 0; k < matches.size(); ++k)
      refine_registration(*sources[match_sets.empty() ? query_set : match_sets[k]], out, robust, max_shift, matches[k]);
    build();
  }
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
