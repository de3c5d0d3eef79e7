// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Height fields on a patch grid, estimated from weighted samples in patch coordinates.
// The same estimator builds the low-resolution descriptor (paper eq. 1, and its L1 version) and the
// super-resolved patch (eq. 4 and 5): a Gaussian weight of the tangential distance to the bin centre,
// times a per-sample weight (the similarity weight of the patch it comes from), and either the weighted
// mean or the weighted median of the heights, or (the default in the pipeline) the value at the centre
// of the weighted plane fitted to them, which the slope of the detail does not bias.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_HEIGHT_FIELD_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_HEIGHT_FIELD_H

#include <CGAL/Point_set_super_resolution/internal/Geodesic_grid.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// A sample in patch coordinates with the weight of its source.
struct Weighted_sample
{
  float u, v, h, weight;
};

/// Bilinear interpolation at (u, v) of the heights `h` of `grid`, over its corners that are valid in
/// `valid`, renormalised; false if (u, v) is outside the grid or the valid corners weigh less than
/// `min_weight`.
inline bool bilinear_height(const Grid_geometry& grid, const float* h, const std::uint8_t* valid, double u, double v,
                            double min_weight, double& out)
{
  const int m = grid.side;
  const double fi = grid.index(u), fj = grid.index(v);
  if(!(fi >= 0 && fj >= 0 && fi <= m - 1 && fj <= m - 1) || m < 2)
    return false;
  const int i0 = std::min(static_cast<int>(fi), m - 2), j0 = std::min(static_cast<int>(fj), m - 2);
  const double a = fi - i0, b = fj - j0;
  double sw = 0, sh = 0;
  for(int di = 0; di < 2; ++di)
    for(int dj = 0; dj < 2; ++dj)
    {
      const int bin = (i0 + di) * m + (j0 + dj);
      if(!valid[bin])
        continue;
      const double w = (di ? a : 1. - a) * (dj ? b : 1. - b);
      sw += w;
      sh += w * h[bin];
    }
  if(sw < min_weight || !(sw > 0))
    return false;
  out = sh / sw;
  return true;
}

/// Catmull-Rom (bicubic) interpolation at (u, v) of the heights `h` of `grid` where the 4 x 4 bins
/// around (u, v) are valid in `valid`, bilinear_height() elsewhere. A fine field holds a detail of a few
/// bins per period (a period of 4 input spacings is about 10 fine bins), where bilinear interpolation
/// cuts the crests: on a sinusoid of 10 bins per period its error is 5% of the amplitude at the
/// midpoints, Catmull-Rom's 0.4%.
inline bool bicubic_height(const Grid_geometry& grid, const float* h, const std::uint8_t* valid, double u, double v,
                           double min_weight, double& out)
{
  const int m = grid.side;
  const double fi = grid.index(u), fj = grid.index(v);
  if(fi >= 1 && fj >= 1 && fi < m - 2 && fj < m - 2)
  {
    const int i0 = static_cast<int>(fi), j0 = static_cast<int>(fj);
    // the 4 x 4 bins valid: no zero byte in any of their rows, each read as one 32-bit word (the
    // projection's and the merge's most frequent test)
    bool all_valid = true;
    for(int di = -1; di <= 2 && all_valid; ++di)
    {
      std::uint32_t row;
      std::memcpy(&row, valid + (i0 + di) * m + j0 - 1, 4);
      all_valid = ((row - 0x01010101u) & ~row & 0x80808080u) == 0;
    }
    if(all_valid)
    {
      auto weights = [](double t, double* w) {
        const double t2 = t * t, t3 = t2 * t;
        w[0] = 0.5 * (-t3 + 2 * t2 - t);
        w[1] = 0.5 * (3 * t3 - 5 * t2 + 2);
        w[2] = 0.5 * (-3 * t3 + 4 * t2 + t);
        w[3] = 0.5 * (t3 - t2);
      };
      double wa[4], wb[4];
      weights(fi - i0, wa);
      weights(fj - j0, wb);
      double sum = 0;
      for(int di = 0; di < 4; ++di)
        for(int dj = 0; dj < 4; ++dj)
          sum += wa[di] * wb[dj] * h[(i0 + di - 1) * m + j0 + dj - 1];
      out = sum;
      return true;
    }
  }
  return bilinear_height(grid, h, valid, u, v, min_weight, out);
}

/// Heights on a grid; a bin with `valid[b] == 0` had no support and must not be used.
struct Height_field
{
  Grid_geometry grid;
  std::vector<float> height;
  std::vector<std::uint8_t> valid;

  int number_of_valid_bins() const
  {
    int c = 0;
    for(std::uint8_t v : valid)
      c += v;
    return c;
  }

  /// Bilinear interpolation at (u, v) over the valid corners (bilinear_height()).
  bool interpolate(double u, double v, double& h) const
  {
    return bilinear_height(grid, height.data(), valid.data(), u, v, 1e-3, h);
  }

  /// Bilinear interpolation at (u, v) and its gradient, where all four corners are valid.
  bool interpolate_with_gradient(double u, double v, double& H, double& Hu, double& Hv) const
  {
    const Grid_geometry& g = grid;
    const double fi = g.index(u), fj = g.index(v);
    const int mside = g.side;
    if(!(fi >= 0 && fj >= 0 && fi <= mside - 1 && fj <= mside - 1))
      return false;
    const int i0 = std::min(static_cast<int>(fi), mside - 2), j0 = std::min(static_cast<int>(fj), mside - 2);
    const int k00 = i0 * mside + j0, k01 = k00 + 1, k10 = k00 + mside, k11 = k10 + 1;
    if(!(valid[k00] && valid[k01] && valid[k10] && valid[k11]))
      return false;
    const double x = fi - i0, y = fj - j0;
    const double h00 = height[k00], h01 = height[k01], h10 = height[k10], h11 = height[k11];
    H = (1 - x) * (1 - y) * h00 + (1 - x) * y * h01 + x * (1 - y) * h10 + x * y * h11;
    Hu = ((1 - y) * (h10 - h00) + y * (h11 - h01)) / g.bin_width;
    Hv = ((1 - x) * (h01 - h00) + x * (h11 - h10)) / g.bin_width;
    return true;
  }
};

/// Weighted median of `values` (pairs value, weight); `values` is reordered.
inline double weighted_median(std::vector<std::pair<float, float>>& values)
{
  std::sort(values.begin(), values.end(),
            [](const std::pair<float, float>& a, const std::pair<float, float>& b) { return a.first < b.first; });
  double total = 0;
  for(const auto& v : values)
    total += v.second;
  const double half = 0.5 * total;
  double acc = 0;
  for(std::size_t i = 0; i < values.size(); ++i)
  {
    acc += values[i].second;
    if(acc > half)
      return values[i].first;
    if(acc == half && i + 1 < values.size())
      return 0.5 * (values[i].first + values[i + 1].first);
  }
  return values.empty() ? 0. : values.back().first;
}

/// A robust and efficient location of weighted values: the weighted median, refined by a few steps of
/// Huber's M-estimator with threshold 1.345 sigma, sigma from the weighted median absolute deviation.
/// It rejects outliers like the median (the paper's L1 estimate) and, on Gaussian noise, is nearly as
/// efficient as the mean. `values` is reordered.
inline double robust_location(std::vector<std::pair<float, float>>& values)
{
  const double med = weighted_median(values);
  if(values.size() < 3)
    return med;
  std::vector<std::pair<float, float>> dev(values.size());
  for(std::size_t i = 0; i < values.size(); ++i)
    dev[i] = std::make_pair(static_cast<float>(std::abs(values[i].first - med)), values[i].second);
  const double sigma = 1.4826 * weighted_median(dev);
  if(!(sigma > 0))
    return med;
  const double delta = 1.345 * sigma;
  double loc = med;
  for(int it = 0; it < 4; ++it)
  {
    double sw = 0, swx = 0;
    for(const auto& v : values)
    {
      const double r = std::abs(v.first - loc);
      const double w = v.second * (r <= delta ? 1. : delta / r);
      sw += w;
      swx += w * v.first;
    }
    if(!(sw > 0))
      break;
    loc = swx / sw;
  }
  return loc;
}

/// A sample relative to a bin centre, with its weight there.
struct Local_sample
{
  float du, dv, h, w;
};

/// Scratch buffers reused across calls by one thread.
struct Height_field_workspace
{
  std::vector<Local_sample> local;
  std::vector<double> w;
  std::vector<std::uint32_t> count, offset;
  std::vector<std::pair<float, float>> entries;
  std::vector<double> sum_w, sum_wh, nearest;
  std::vector<std::pair<float, float>> bin_values;
  Height_field prior;               ///< the similar patches' own field (synthesize_patch())
  std::vector<double> grid_heights; ///< a kernel fit's heights at the bins (Kernel_heights::grid_heights())
};

/// Calls `f(bin, du, dv, t2)` for each bin of `grid` whose centre is within `cutoff` of the sample `s`,
/// with the sample's offset (du, dv) from that centre and its square t2.
template <typename F>
void for_each_bin_within(const Grid_geometry& grid, double cutoff, const Weighted_sample& s, F&& f)
{
  const int m = grid.side;
  const double cutoff2 = cutoff * cutoff;
  const int reach = static_cast<int>(std::ceil(cutoff / grid.bin_width));
  const int ci = static_cast<int>(std::lround(grid.index(s.u))), cj = static_cast<int>(std::lround(grid.index(s.v)));
  for(int i = std::max(0, ci - reach); i <= std::min(m - 1, ci + reach); ++i)
  {
    const double du = s.u - grid.centre(i);
    if(du * du > cutoff2)
      continue;
    for(int j = std::max(0, cj - reach); j <= std::min(m - 1, cj + reach); ++j)
    {
      const double dv = s.v - grid.centre(j);
      const double t2 = du * du + dv * dv;
      if(t2 <= cutoff2)
        f(i * m + j, du, dv, t2);
    }
  }
}

/// Where local_plane_height() starts: the robust location (or the weighted mean) of the heights of the
/// samples `e[0, n)`, and whether they span the centre for a plane (enough effective samples, a spread of
/// at least `min_spread` sigma^2 in every direction, the centre within 2 of their Mahalanobis distance).
inline bool local_plane_start(const Local_sample* e, std::size_t n, double sigma, double min_spread, bool robust,
                              Height_field_workspace& ws, double& location)
{
  double s0 = 0, s00 = 0, sh = 0, mu = 0, mv = 0;
  for(std::size_t k = 0; k < n; ++k)
  {
    s0 += e[k].w;
    s00 += double(e[k].w) * e[k].w;
    sh += e[k].w * e[k].h;
    mu += e[k].w * e[k].du;
    mv += e[k].w * e[k].dv;
  }
  mu /= s0;
  mv /= s0;
  double cuu = 0, cuv = 0, cvv = 0;
  for(std::size_t k = 0; k < n; ++k)
  {
    cuu += e[k].w * (e[k].du - mu) * (e[k].du - mu);
    cuv += e[k].w * (e[k].du - mu) * (e[k].dv - mv);
    cvv += e[k].w * (e[k].dv - mv) * (e[k].dv - mv);
  }
  cuu /= s0;
  cuv /= s0;
  cvv /= s0;
  const double lmin = 0.5 * (cuu + cvv) - std::sqrt(0.25 * (cuu - cvv) * (cuu - cvv) + cuv * cuv);
  // the centre as seen from the samples: an extrapolation far outside their spread is not trusted
  const double det = cuu * cvv - cuv * cuv;
  const double mahalanobis2 = det > 0 ? (cvv * mu * mu - 2 * cuv * mu * mv + cuu * mv * mv) / det : 1e300;
  const bool planar = s0 * s0 >= 3. * s00 && lmin >= min_spread * sigma * sigma && mahalanobis2 <= 4.;
  if(robust)
  {
    ws.bin_values.resize(n);
    for(std::size_t k = 0; k < n; ++k)
      ws.bin_values[k] = std::make_pair(e[k].h, e[k].w);
    location = robust_location(ws.bin_values);
  }
  else
    location = sh / s0;
  return planar;
}

/// The height at the centre of the weighted least-squares plane `h = c + a du + b dv` of the samples `e[0, n)`
/// (offsets from the centre, weights): see estimate_local_linear(). Where the samples do not span the
/// centre (too few effective samples, a thin spread, or a centre far outside it), their robust location
/// (or mean) instead.
inline double local_plane_height(const Local_sample* e, std::size_t n, double sigma, bool robust,
                                 Height_field_workspace& ws)
{
  const double ridge = 0.02 * sigma * sigma, min_spread = 0.05;
  ws.w.resize(n);
  for(std::size_t k = 0; k < n; ++k)
    ws.w[k] = e[k].w;
  // start: the robust location (or the mean) of the heights, flat
  double c = 0, a = 0, bb = 0;
  if(!local_plane_start(e, n, sigma, min_spread, robust, ws, c))
    return c;
  const int iterations = robust ? 4 : 1;
  for(int it = 0; it < iterations; ++it)
  {
    if(robust)
    {
      // Huber weights from the current residuals, the threshold from their weighted MAD
      ws.bin_values.resize(n);
      for(std::size_t k = 0; k < n; ++k)
        ws.bin_values[k] =
            std::make_pair(static_cast<float>(std::abs(e[k].h - (c + a * e[k].du + bb * e[k].dv))), e[k].w);
      const double delta = 1.345 * 1.4826 * weighted_median(ws.bin_values);
      for(std::size_t k = 0; k < n; ++k)
      {
        const double r = std::abs(e[k].h - (c + a * e[k].du + bb * e[k].dv));
        ws.w[k] = e[k].w * (delta > 0 && r > delta ? delta / r : 1.);
      }
    }
    double s0 = 0, su = 0, sv = 0, suu = 0, suv = 0, svv = 0, sh = 0, suh = 0, svh = 0;
    for(std::size_t k = 0; k < n; ++k)
    {
      const double w = ws.w[k], du = e[k].du, dv = e[k].dv, h = e[k].h;
      s0 += w;
      su += w * du;
      sv += w * dv;
      suu += w * du * du;
      suv += w * du * dv;
      svv += w * dv * dv;
      sh += w * h;
      suh += w * du * h;
      svh += w * dv * h;
    }
    if(!(s0 > 0))
      break;
    Eigen::Matrix3d A;
    A << s0, su, sv, su, suu + ridge * s0, suv, sv, suv, svv + ridge * s0;
    const Eigen::Vector3d x = A.ldlt().solve(Eigen::Vector3d(sh, suh, svh));
    if(!x.allFinite())
      break;
    c = x[0];
    a = x[1];
    bb = x[2];
  }
  return c;
}

/// The local linear estimator of the heights of `grid` (see estimate_height_field()): at each bin, the
/// weighted least-squares plane `h = c + a du + b dv` of the samples around its centre, whose value at
/// the centre is the height. Unlike the weighted mean, it is not biased by the slope of the detail
/// times the offset of the samples' weighted centroid from the centre, which dominates on sparse,
/// irregular samples. A small ridge on the slopes makes it fall back to the weighted mean where the
/// samples do not span both directions. `robust` reweights by Huber's function (threshold 1.345 times
/// the scaled weighted median absolute residual), from the robust location of the heights.
inline void estimate_local_linear(const std::vector<Weighted_sample>& samples, const Grid_geometry& grid, double sigma,
                                  double support, bool robust, Height_field& out, Height_field_workspace& ws)
{
  const int nb = grid.size();
  const double cutoff = 3. * sigma, support2 = support * support;
  const double inv2s2 = 1. / (2. * sigma * sigma);
  ws.nearest.assign(nb, std::numeric_limits<double>::infinity());
  ws.count.assign(nb + 1, 0);
  auto for_each_bin = [&](const Weighted_sample& s, auto&& f) { for_each_bin_within(grid, cutoff, s, f); };
  for(const Weighted_sample& s : samples)
    for_each_bin(s, [&](int b, double, double, double t2) {
      ++ws.count[b];
      ws.nearest[b] = std::min(ws.nearest[b], t2);
    });
  ws.offset.assign(nb + 1, 0);
  for(int b = 0; b < nb; ++b)
    ws.offset[b + 1] = ws.offset[b] + ws.count[b];
  ws.local.resize(ws.offset[nb]);
  std::fill(ws.count.begin(), ws.count.end(), 0);
  for(const Weighted_sample& s : samples)
    for_each_bin(s, [&](int b, double du, double dv, double t2) {
      ws.local[ws.offset[b] + ws.count[b]++] = Local_sample{static_cast<float>(du), static_cast<float>(dv), s.h,
                                                            static_cast<float>(s.weight * std::exp(-t2 * inv2s2))};
    });
  for(int b = 0; b < nb; ++b)
  {
    if(ws.nearest[b] > support2 || ws.count[b] == 0)
      continue;
    out.valid[b] = 1;
    out.height[b] =
        static_cast<float>(local_plane_height(ws.local.data() + ws.offset[b], ws.count[b], sigma, robust, ws));
  }
}

/// The anisotropy a kernel field was fitted with (choose_anisotropy()): the eigenvalue ratio of its
/// gradients (Kernel_heights::dominant_direction()), and the kernel's aspect and direction (1: isotropic).
struct Kernel_anisotropy
{
  double ratio = 1, aspect = 1, gu = 1, gv = 0;
};

/// Kernel regression of heights (a Gaussian process's posterior mean) over a prior mean `p`:
/// `h(x) = p(x) + c + sum_j alpha_j k(x, x_j)`, `k(x, y) = exp(-|x - y|^2 / (2 length^2))`,
/// `alpha = (K + nugget W^-1)^-1 (h - p - c)`, W the samples' weights and c the weighted mean of
/// `h - p`. Unlike a local plane it follows a smooth detail between the samples to high order, which is
/// what there is to gain where a texture has 3 or 4 samples per period; the nugget (relative to the
/// kernel's unit variance) smooths the noise. The leave-one-out residuals come in closed form,
/// `alpha_j / (K + nugget W^-1)^-1_jj`, for the prior and without it from one factorisation.
struct Kernel_heights
{
  double length = 1, nugget = 1e-4, mean = 0;
  /// anisotropy: the kernel is `aspect` times longer across (gu, gv), the direction in which the
  /// detail varies, than along it (1: isotropic)
  double aspect = 1, gu = 1, gv = 0;
  /// waves of the detail: the kernel adds `sum_q wave_var[q] cos(phi_q(x) - phi_q(y))` (the covariance
  /// of a sum of sinusoids of random phases), `phi_q(x) = a u + b v + (c u^2 + 2 d u v + e v^2) / 2`
  /// with `(a, b, c, d, e) = wave_phase[q]`: plane waves chirped to second order, as the curvature and
  /// the patch's coordinates bend them
  std::vector<std::array<double, 5>> wave_phase;
  std::vector<double> wave_var;
  static double phase(const std::array<double, 5>& p, double x, double y)
  {
    return p[0] * x + p[1] * y + 0.5 * (p[2] * x * x + p[4] * y * y) + p[3] * x * y;
  }
  std::vector<double> u, v, h, w, prior;
  std::vector<double> wave_cs;   ///< per sample and wave, cos then sin of w_q . x_k
  std::vector<double> wave_coef; ///< per wave, sum_k alpha_k cos and sin of w_q . x_k (after solve())

  /// the kernel's squared distance, in units of the length, between two samples `(du, dv)` apart
  double scaled_distance2(double du, double dv) const
  {
    if(aspect == 1)
      return (du * du + dv * dv) / (length * length);
    const double along = du * gu + dv * gv, across = -du * gv + dv * gu;
    return (along * along + across * across / (aspect * aspect)) / (length * length);
  }
  Eigen::MatrixXd K;
  Eigen::VectorXd alpha;
  /// what `K`'s off-diagonal entries were computed for (factorise()), and the waves' part of its diagonal
  struct Built
  {
    std::vector<double> u, v, wave_diagonal;
    double length = -1, aspect = 1, gu = 1, gv = 0;
    std::vector<std::array<double, 5>> phase;
    std::vector<double> var;
  } built;

  /// the gathered samples from this index on are those within the leave-one-out radius of gather()
  std::size_t loo_first = 0;

  /// Keeps the samples of `samples[0, n)` within `extent` of the origin (in both coordinates);
  /// `prior_at(u, v)` gives the prior mean at a sample. Those of the first `tested` within `loo_radius` of
  /// the origin, the only ones whose leave-one-out residuals loo_error() will be asked for, come last,
  /// from `loo_first` on: inverse_diagonal() then inverts the trailing block of the factor only (by
  /// default every sample is one of them, in the given order). Returns their count.
  template <typename Prior>
  std::size_t gather(const std::vector<Weighted_sample>& samples, std::size_t n, double extent, Prior&& prior_at,
                     double loo_radius = std::numeric_limits<double>::infinity(),
                     std::size_t tested = std::numeric_limits<std::size_t>::max())
  {
    u.clear();
    v.clear();
    h.clear();
    w.clear();
    prior.clear();
    const double r2 = loo_radius * loo_radius;
    for(int inner = 0; inner < 2; ++inner)
    {
      if(inner)
        loo_first = u.size();
      for(std::size_t k = 0; k < n; ++k)
      {
        const double su = samples[k].u, sv = samples[k].v;
        if(std::abs(su) > extent || std::abs(sv) > extent || !(samples[k].weight > 0) ||
           (k < tested && su * su + sv * sv <= r2) != (inner == 1))
          continue;
        u.push_back(su);
        v.push_back(sv);
        h.push_back(samples[k].h);
        w.push_back(samples[k].weight);
        prior.push_back(prior_at(su, sv));
      }
    }
    return u.size();
  }

  /// The cosines and sines of the waves' phases at the gathered samples (`wave_cs`).
  void wave_cosines()
  {
    const std::size_t m = u.size(), nw = wave_phase.size();
    wave_cs.resize(2 * nw * m);
    for(std::size_t a = 0; a < m; ++a)
      for(std::size_t q = 0; q < nw; ++q)
      {
        const double ph = phase(wave_phase[q], u[a], v[a]);
        wave_cs[2 * (a * nw + q)] = std::cos(ph);
        wave_cs[2 * (a * nw + q) + 1] = std::sin(ph);
      }
  }

  /// Factorises the kernel matrix of the gathered samples; false if it fails or fewer than 3. Where only
  /// the weights or the nugget changed since the last call (a robust reweighting, another nugget), the
  /// kernel's off-diagonal entries are kept and its diagonal alone computed again: the same matrix, to
  /// the bit, without its m^2 / 2 exponentials.
  bool factorise(Eigen::LLT<Eigen::MatrixXd>& llt)
  {
    const std::size_t m = u.size();
    if(m < 3)
      return false;
    const std::size_t nw = wave_phase.size();
    const bool same = K.rows() == static_cast<Eigen::Index>(m) && built.u == u && built.v == v &&
                      built.length == length && built.aspect == aspect && built.gu == gu && built.gv == gv &&
                      built.phase == wave_phase && built.var == wave_var;
    if(same)
    {
      if(nw > 0)
        wave_cosines();
      for(std::size_t a = 0; a < m; ++a)
      {
        K(a, a) = 1. + nugget / w[a];
        if(nw > 0)
          K(a, a) += built.wave_diagonal[a];
      }
      llt.compute(K);
      return llt.info() == Eigen::Success;
    }
    K.resize(m, m);
    for(std::size_t a = 0; a < m; ++a)
    {
      K(a, a) = 1. + nugget / w[a];
      for(std::size_t b = 0; b < a; ++b)
        K(a, b) = K(b, a) = std::exp(-0.5 * scaled_distance2(u[a] - u[b], v[a] - v[b]));
    }
    built.wave_diagonal.assign(nw > 0 ? m : 0, 0.);
    if(nw > 0)
    {
      wave_cosines();
      for(std::size_t a = 0; a < m; ++a)
        for(std::size_t b = 0; b <= a; ++b)
        {
          double s = 0;
          for(std::size_t q = 0; q < nw; ++q)
          {
            const double* ca = &wave_cs[2 * (a * nw + q)];
            const double* cb = &wave_cs[2 * (b * nw + q)];
            s += wave_var[q] * (ca[0] * cb[0] + ca[1] * cb[1]);
          }
          K(a, b) += s;
          if(b != a)
            K(b, a) += s;
          else
            built.wave_diagonal[a] = s;
        }
    }
    built.u = u;
    built.v = v;
    built.length = length;
    built.aspect = aspect;
    built.gu = gu;
    built.gv = gv;
    built.phase = wave_phase;
    built.var = wave_var;
    llt.compute(K);
    return llt.info() == Eigen::Success;
  }

  /// Gives the gathered samples the weights `weights` in `llt`, a factorisation of factorise(): only
  /// their entries `nugget / w` on the kernel's diagonal move, each a rank-one update of the factor
  /// (m^2 operations instead of m^3 / 3), or, where more than an eighth of them changed, factorise()
  /// again. The factor of the same matrix, to rounding; a robust fit moves a few weights (the patches
  /// of a bumpy sphere of 4,000 points: the merge's reweighted fits 1.7 times faster, the output the
  /// same to the bit; doc/results.md, session 33). False if the factorisation fails.
  bool reweigh(Eigen::LLT<Eigen::MatrixXd>& llt, const std::vector<double>& weights)
  {
    const std::size_t m = u.size();
    std::size_t moved = 0;
    for(std::size_t k = 0; k < m; ++k)
      moved += weights[k] != w[k];
    if(moved * 8 >= m || K.rows() != static_cast<Eigen::Index>(m))
    {
      w = weights;
      return factorise(llt);
    }
    Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m));
    for(std::size_t k = 0; k < m; ++k)
      if(weights[k] != w[k])
      {
        const double d = nugget / weights[k] - nugget / w[k];
        w[k] = weights[k];
        K(k, k) += d;
        e[k] = 1;
        llt.rankUpdate(e, d);
        e[k] = 0;
        if(llt.info() != Eigen::Success)
        {
          w = weights;
          return factorise(llt);
        }
      }
    return true;
  }

  /// Solves for the weights with the prior (`use_prior`) or without; the mean follows.
  bool solve(const Eigen::LLT<Eigen::MatrixXd>& llt, bool use_prior)
  {
    const std::size_t m = u.size();
    double sw = 0, swr = 0;
    for(std::size_t k = 0; k < m; ++k)
    {
      sw += w[k];
      swr += w[k] * (h[k] - (use_prior ? prior[k] : 0.));
    }
    mean = swr / sw;
    Eigen::VectorXd y(m);
    for(std::size_t k = 0; k < m; ++k)
      y[k] = h[k] - (use_prior ? prior[k] : 0.) - mean;
    alpha = llt.solve(y);
    const std::size_t nw = wave_phase.size();
    wave_coef.assign(2 * nw, 0.);
    for(std::size_t k = 0; k < m && nw > 0; ++k)
      for(std::size_t q = 0; q < nw; ++q)
      {
        wave_coef[2 * q] += alpha[k] * wave_cs[2 * (k * nw + q)];
        wave_coef[2 * q + 1] += alpha[k] * wave_cs[2 * (k * nw + q) + 1];
      }
    return alpha.allFinite();
  }

  /// Sum of the squared leave-one-out residuals of the samples within `radius` of the origin, given the
  /// diagonal of the inverse kernel matrix; the count goes to `count`.
  double loo_error(const Eigen::VectorXd& inverse_diagonal, double radius, std::size_t& count) const
  {
    double e = 0;
    count = 0;
    for(std::size_t k = 0; k < u.size(); ++k)
      if(u[k] * u[k] + v[k] * v[k] <= radius * radius && inverse_diagonal[k] > 0)
      {
        const double r = alpha[k] / inverse_diagonal[k];
        e += r * r;
        ++count;
      }
    return e;
  }

  /// The fitted height at (x, y), without the prior (add it when it was used).
  double operator()(double x, double y) const
  {
    double s = mean;
    for(std::size_t k = 0; k < u.size(); ++k)
      s += alpha[k] * std::exp(-0.5 * scaled_distance2(x - u[k], y - v[k]));
    return s + wave_height(x, y);
  }

  /// The waves' part of operator() at (x, y).
  double wave_height(double x, double y) const
  {
    double s = 0;
    for(std::size_t q = 0; q < wave_phase.size(); ++q)
    {
      const double ph = phase(wave_phase[q], x, y);
      s += wave_var[q] * (std::cos(ph) * wave_coef[2 * q] + std::sin(ph) * wave_coef[2 * q + 1]);
    }
    return s;
  }

  /// The fitted heights at the bin centres of a grid of `side` bins a side, `width` wide, bin
  /// `a * side + b` at (centre(a), centre(b)): operator() without the waves, to rounding, but the
  /// kernel's Gaussian factorises over the grid's columns and rows. With `Q = A du^2 + 2 B du dv + C dv^2`
  /// its exponent, `exp(-B du dv)` splits into a factor of the bin, one of its column and the sample and
  /// one of its row and the sample, so the grid's heights are one product of two side x m tables of
  /// exponentials, 2 side m exponentials instead of side^2 m (the merge's fits on a bumpy sphere of
  /// 4,000 points 1.4 times faster, the output the same to the bit; doc/results.md, session 33). False,
  /// `out` untouched, where those factors could overflow (a kernel far longer across than along, over a
  /// grid many lengths wide): operator() then.
  bool grid_heights(int side, double width, std::vector<double>& out) const
  {
    const std::size_t m = u.size();
    const double il2 = 1. / (length * length);
    double A = il2, B = 0, C = il2;
    if(aspect != 1)
    {
      const double ia2 = 1. / (aspect * aspect);
      A = (gu * gu + gv * gv * ia2) * il2;
      C = (gv * gv + gu * gu * ia2) * il2;
      B = gu * gv * (1. - ia2) * il2;
    }
    const double first = -0.5 * (side - 1) * width;
    double reach = -first;
    for(std::size_t k = 0; k < m; ++k)
      reach = std::max(reach, std::max(std::abs(u[k]), std::abs(v[k])));
    if(!(std::abs(B) * reach * reach < 200.) || m != static_cast<std::size_t>(alpha.size()))
      return false;
    const Eigen::Index n = static_cast<Eigen::Index>(m);
    Eigen::MatrixXd columns(side, n), rows(side, n);
    for(int a = 0; a < side; ++a)
    {
      const double x = first + a * width;
      for(Eigen::Index k = 0; k < n; ++k)
      {
        const double du = x - u[k];
        columns(a, k) = alpha[k] * std::exp(-0.5 * A * du * du + B * du * v[k]);
        rows(a, k) = std::exp(-0.5 * C * (x - v[k]) * (x - v[k]) + B * u[k] * x);
      }
    }
    const Eigen::MatrixXd sums = columns * rows.transpose();
    out.resize(std::size_t(side) * side);
    for(int a = 0; a < side; ++a)
      for(int b = 0; b < side; ++b)
        out[std::size_t(a) * side + b] = mean + std::exp(-B * (first + a * width) * (first + b * width)) * sums(a, b);
    return true;
  }

  /// The direction in which the fitted field varies most over the samples within `radius` of the
  /// origin (the principal axis of its gradients' structure tensor), and how strongly: the ratio of the
  /// tensor's eigenvalues (small over large; 1 when there is no direction). Of an isotropic fit.
  double dominant_direction(double radius, double& du_out, double& dv_out) const
  {
    double a = 0, b = 0, c = 0;
    const double inv_l2 = 1. / (length * length);
    for(std::size_t p = 0; p < u.size(); ++p)
    {
      if(u[p] * u[p] + v[p] * v[p] > radius * radius)
        continue;
      double gx = 0, gy = 0;
      for(std::size_t k = 0; k < u.size(); ++k)
      {
        const double du = u[p] - u[k], dv = v[p] - v[k];
        const double e = alpha[k] * std::exp(-0.5 * (du * du + dv * dv) * inv_l2) * inv_l2;
        gx -= e * du;
        gy -= e * dv;
      }
      a += gx * gx;
      b += gx * gy;
      c += gy * gy;
    }
    const double tr = a + c, det = a * c - b * b;
    const double disc = std::sqrt(std::max(0., 0.25 * tr * tr - det));
    const double big = 0.5 * tr + disc, small = 0.5 * tr - disc;
    if(!(big > 0))
    {
      du_out = 1;
      dv_out = 0;
      return 1;
    }
    // eigenvector of the largest eigenvalue
    double ex = b, ey = big - a;
    if(std::abs(ex) + std::abs(ey) < 1e-300)
    {
      ex = big - c;
      ey = b;
    }
    const double len = std::sqrt(ex * ex + ey * ey);
    if(!(len > 0))
    {
      ex = 1;
      ey = 0;
    }
    else
    {
      ex /= len;
      ey /= len;
    }
    du_out = ex;
    dv_out = ey;
    return std::max(0., small) / big;
  }
};

/// The diagonal of the inverse of the factorised `m` x `m` matrix from row `first` on (0 before it).
/// (A^-1)_jj = |L^-1 e_j|^2, and L^-1 being lower triangular, its columns from `first` on are those of
/// the inverse of L's trailing block: only that block is inverted, (m - first)^3 operations instead of
/// m^3. With the samples whose leave-one-out error is not asked for placed first
/// (Kernel_heights::gather()), the block is the patch's disc within the square the kernel fit takes, a
/// fifth to a third of the samples (a bumpy sphere of 4,000 points: the fine fields 7% faster, 19% with
/// the merge's 5-spacing patches, with the same output; doc/results.md, session 22).
inline Eigen::VectorXd inverse_diagonal(const Eigen::LLT<Eigen::MatrixXd>& llt, std::size_t m, std::size_t first = 0)
{
  Eigen::VectorXd d = Eigen::VectorXd::Zero(m);
  if(first >= m)
    return d;
  const Eigen::Index r = static_cast<Eigen::Index>(m - first);
  const Eigen::MatrixXd inverse = llt.matrixLLT().bottomRightCorner(r, r).template triangularView<Eigen::Lower>().solve(
      Eigen::MatrixXd::Identity(r, r));
  d.tail(r) = inverse.colwise().squaredNorm().transpose();
  return d;
}

/// Estimates the heights of the bins of `grid` from `samples`. The tangential weight of a sample at
/// distance `t` from a bin centre is `exp(-t^2 / (2 sigma^2))` (cut at 3 sigma); a bin is valid when a
/// sample lies within `support` of its centre. `robust` selects robust_location() (the weighted median
/// refined by Huber steps) instead of the weighted mean (L2). `order` 1 fits a weighted plane at each
/// bin instead (estimate_local_linear()), 0 takes the location of the heights (the paper's eq. 1, 4, 5).
inline void estimate_height_field(const std::vector<Weighted_sample>& samples, const Grid_geometry& grid, double sigma,
                                  double support, bool robust, Height_field& out, Height_field_workspace& ws,
                                  int order = 0)
{
  const int nb = grid.size();
  out.grid = grid;
  out.height.assign(nb, 0.f);
  out.valid.assign(nb, 0);
  const double cutoff = 3. * sigma, support2 = support * support;
  const double inv2s2 = 1. / (2. * sigma * sigma);
  ws.nearest.assign(nb, std::numeric_limits<double>::infinity());
  auto for_each_bin = [&](const Weighted_sample& s, auto&& f) {
    for_each_bin_within(grid, cutoff, s, [&](int b, double, double, double t2) { f(b, t2); });
  };
  if(order > 0)
  {
    estimate_local_linear(samples, grid, sigma, support, robust, out, ws);
    return;
  }
  if(!robust)
  {
    ws.sum_w.assign(nb, 0.);
    ws.sum_wh.assign(nb, 0.);
    for(const Weighted_sample& s : samples)
      for_each_bin(s, [&](int b, double t2) {
        const double w = s.weight * std::exp(-t2 * inv2s2);
        ws.sum_w[b] += w;
        ws.sum_wh[b] += w * s.h;
        ws.nearest[b] = std::min(ws.nearest[b], t2);
      });
    for(int b = 0; b < nb; ++b)
      if(ws.nearest[b] <= support2 && ws.sum_w[b] > 0)
      {
        out.valid[b] = 1;
        out.height[b] = static_cast<float>(ws.sum_wh[b] / ws.sum_w[b]);
      }
    return;
  }
  // robust: gather (height, weight) per bin in a compressed layout, then weighted medians
  ws.count.assign(nb + 1, 0);
  for(const Weighted_sample& s : samples)
    for_each_bin(s, [&](int b, double t2) {
      ++ws.count[b];
      ws.nearest[b] = std::min(ws.nearest[b], t2);
    });
  ws.offset.assign(nb + 1, 0);
  for(int b = 0; b < nb; ++b)
    ws.offset[b + 1] = ws.offset[b] + ws.count[b];
  ws.entries.resize(ws.offset[nb]);
  std::fill(ws.count.begin(), ws.count.end(), 0);
  for(const Weighted_sample& s : samples)
    for_each_bin(s, [&](int b, double t2) {
      ws.entries[ws.offset[b] + ws.count[b]++] =
          std::make_pair(s.h, static_cast<float>(s.weight * std::exp(-t2 * inv2s2)));
    });
  for(int b = 0; b < nb; ++b)
  {
    if(ws.nearest[b] > support2 || ws.count[b] == 0)
      continue;
    ws.bin_values.assign(ws.entries.begin() + ws.offset[b], ws.entries.begin() + ws.offset[b + 1]);
    out.valid[b] = 1;
    out.height[b] = static_cast<float>(robust_location(ws.bin_values));
  }
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
