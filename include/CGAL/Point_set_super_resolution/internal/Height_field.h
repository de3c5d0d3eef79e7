// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Height fields on a patch grid, estimated from weighted samples in patch coordinates.
// The same estimator builds the low-resolution descriptor (paper eq. 1, and its L1 version) and the
// super-resolved patch (eq. 4 and 5): a Gaussian weight of the tangential distance to the bin centre,
// times a per-sample weight (the similarity weight of the patch it comes from), and either the weighted
// mean or the weighted median of the heights.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_HEIGHT_FIELD_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_HEIGHT_FIELD_H

#include <CGAL/Point_set_super_resolution/internal/Geodesic_grid.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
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

/// Scratch buffers reused across calls by one thread.
struct Height_field_workspace
{
  std::vector<std::uint32_t> count, offset;
  std::vector<std::pair<float, float>> entries;
  std::vector<double> sum_w, sum_wh, nearest;
  std::vector<std::pair<float, float>> bin_values;
};

/// Estimates the heights of the bins of `grid` from `samples`. The tangential weight of a sample at
/// distance `t` from a bin centre is `exp(-t^2 / (2 sigma^2))` (cut at 3 sigma); a bin is valid when a
/// sample lies within `support` of its centre. `robust` selects robust_location() (the weighted median
/// refined by Huber steps) instead of the weighted mean (L2).
inline void estimate_height_field(const std::vector<Weighted_sample>& samples, const Grid_geometry& grid, double sigma,
                                  double support, bool robust, Height_field& out, Height_field_workspace& ws)
{
  const int m = grid.side, nb = grid.size();
  out.grid = grid;
  out.height.assign(nb, 0.f);
  out.valid.assign(nb, 0);
  const double cutoff = 3. * sigma;
  const double cutoff2 = cutoff * cutoff, support2 = support * support;
  const double inv2s2 = 1. / (2. * sigma * sigma);
  const int reach = static_cast<int>(std::ceil(cutoff / grid.bin_width));
  ws.nearest.assign(nb, std::numeric_limits<double>::infinity());
  auto for_each_bin = [&](const Weighted_sample& s, auto&& f) {
    const double fi = grid.index(s.u), fj = grid.index(s.v);
    const int ci = static_cast<int>(std::lround(fi)), cj = static_cast<int>(std::lround(fj));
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
          f(i * m + j, t2);
      }
    }
  };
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
