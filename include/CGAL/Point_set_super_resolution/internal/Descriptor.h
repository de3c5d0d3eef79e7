// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 2: patches and their low-resolution height-field descriptors (paper section 4).

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_DESCRIPTOR_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_DESCRIPTOR_H

#include <CGAL/Point_set_super_resolution/internal/Height_field.h>
#include <CGAL/Point_set_super_resolution/internal/Parallel.h>
#include <CGAL/Point_set_super_resolution/internal/Point_index.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// How patches are built from a scan.
struct Patch_parameters
{
  double radius = 0; ///< patch radius r: half-width of the grids
  /// radius of the quadric fit (0: fit_radius_factor times `radius`)
  double frame_radius = 0;
  int lr_side = 0;    ///< m_lr
  bool robust = true; ///< descriptor heights robust (Huber-reweighted local planes) instead of least squares
  /// quadric frames by L1 (IRLS) instead of least squares: see frames_need_l1()
  bool robust_frames = true;
  /// heights over the quadric (the paper's descriptor); false: over the tangent plane (the
  /// "plane+height" descriptor the paper compares with)
  bool quadric = true;
  /// the heights' estimator: 1 local linear (the default), 0 the weighted mean or median of the paper
  int estimator_order = 1;

  /// The quadric frame is the surface under the detail, not the detail: fitted over three patch radii
  /// (about two periods of a detail that the patch radius spans), so that it does not bend with the
  /// detail's own crests and troughs, whose heights over it then form the height field. Fitted over
  /// the patch radius, as in the paper, the quadric takes a crest's curvature (over 0.75 periods of a
  /// sinusoid, a radius of curvature near one spacing) and the heights measured along its normals
  /// distort the detail: measured at 10,000 points, 0.01% noise, four spacings per period, the
  /// accuracy is 26 to 41% better on the sinusoids and the knurled torus (doc/results.md, session 11).
  static constexpr double fit_radius_factor = 3.;
  double fit_radius() const { return frame_radius > 0 ? frame_radius : fit_radius_factor * radius; }
  double lr_bin_width() const { return 2. * radius / lr_side; }
  /// tangential scale of the descriptor's Gaussian weights: the paper's neighbourhood "comparable with
  /// the size of the bin", taken as half a bin so that a texture of a few bins is not averaged away
  double lr_sigma() const { return 0.5 * lr_bin_width(); }
  /// a bin with no sample within this tangential distance is invalid
  double lr_support() const { return lr_bin_width(); }
  /// points gathered for a patch: far enough to support the corner bins of the grid
  double gather_radius() const { return std::sqrt(2.) * radius + 3. * lr_sigma(); }
  /// samples kept in patch coordinates: the grid square grown by the kernel's reach
  double sample_extent() const { return radius + 3. * lr_sigma(); }
  Grid_geometry lr_grid() const
  {
    Grid_geometry g;
    g.side = lr_side;
    g.bin_width = lr_bin_width();
    return g;
  }
};

/// The patches of one scan, stored flat: patch `i` is centred at point `i` of the scan.
struct Patch_set
{
  int scan_id = 0;
  Grid_geometry lr_grid;
  std::vector<Local_frame> frames;
  std::vector<std::uint8_t> patch_valid;
  std::vector<std::size_t> sample_offset; ///< samples of patch i: [sample_offset[i], sample_offset[i+1])
  std::vector<Patch_point> samples;       ///< the measured points of each patch, in its coordinates
  std::vector<float> heights;             ///< descriptors, lr_grid.size() per patch
  std::vector<std::uint8_t> bin_valid;

  std::size_t size() const { return frames.size(); }
  const float* descriptor(std::size_t i) const { return heights.data() + i * lr_grid.size(); }
  const std::uint8_t* descriptor_valid(std::size_t i) const { return bin_valid.data() + i * lr_grid.size(); }
};

/// The points of the quadric fit of the patch at point `i`: `i` itself first (the Monge fit is centred
/// on it), then those of `neighbors` within `radius` of it; with `normals`, only those whose normal is
/// on the same side as `i`'s (not the other face of a thin part).
inline void gather_fit_points(const std::vector<Vec3>& points, std::size_t i,
                              const std::vector<std::uint32_t>& neighbors, double radius, std::vector<Vec3>& out,
                              const std::vector<Vec3>* normals = nullptr)
{
  out.assign(1, points[i]);
  for(std::uint32_t j : neighbors)
    if(j != i && (points[j] - points[i]).squaredNorm() <= radius * radius &&
       (normals == nullptr || (*normals)[j].dot((*normals)[i]) > 0))
      out.push_back(points[j]);
}

/// One patch's computation, from the scan and its index: frame, samples, descriptor.
/// Returns false when the patch is unusable (fit failed or fewer than half of its bins valid).
struct Patch_builder
{
  const std::vector<Vec3>& points;
  const std::vector<Vec3>& normals;
  const Point_index& index;
  Patch_parameters parameters;

  // per-thread scratch
  struct Workspace
  {
    std::vector<std::uint32_t> neighbors;
    std::vector<Vec3> fit_points;
    std::vector<Weighted_sample> weighted;
    Height_field field;
    Height_field_workspace hf;
  };

  bool build(std::size_t i, Local_frame& frame, std::vector<Patch_point>& samples, Height_field& field,
             Workspace& ws) const
  {
    samples.clear();
    const double fit_radius = parameters.fit_radius();
    index.radius_query(points[i], std::max(parameters.gather_radius(), fit_radius), ws.neighbors);
    gather_fit_points(points, i, ws.neighbors, fit_radius, ws.fit_points, &normals);
    frame = fit_local_frame(ws.fit_points, normals[i], fit_radius, parameters.robust_frames);
    if(!frame.is_valid())
      return false;
    if(!parameters.quadric)
      frame.k1 = frame.k2 = 0;
    // A point whose normal faces away from the patch's is on another sheet (the other side of a thin part,
    // a strand of a knot passing by), as in the frame's fit: its height is garbage that the descriptor and
    // the fine field would fit. A textured knot of 4,000 points (0.01% noise, 3 spacings per period, without
    // the merge) was 4 times less accurate than APSS with them (0.0113 against 0.00273). Where the patch is
    // wider than the object (a coarse scan of a small sphere) dropping them leaves under half of its bins:
    // they are then kept, as they were before (doc/results.md, session 40).
    std::size_t dropped = gather_samples(i, frame, samples, ws, true);
    const Grid_geometry grid = parameters.lr_grid();
    estimate_height_field(ws.weighted, grid, parameters.lr_sigma(), parameters.lr_support(), parameters.robust, field,
                          ws.hf, parameters.estimator_order);
    if(dropped > 0 && 2 * field.number_of_valid_bins() < grid.size())
    {
      gather_samples(i, frame, samples, ws, false);
      estimate_height_field(ws.weighted, grid, parameters.lr_sigma(), parameters.lr_support(), parameters.robust, field,
                            ws.hf, parameters.estimator_order);
    }
    return 2 * field.number_of_valid_bins() >= grid.size();
  }

  /// The samples of the patch at point `i` in `frame`'s coordinates, into `samples` and `ws.weighted`;
  /// with `same_side`, only the points whose normal is on the side of `i`'s. Returns how many points of the
  /// patch were left out for their side.
  std::size_t gather_samples(std::size_t i, const Local_frame& frame, std::vector<Patch_point>& samples, Workspace& ws,
                             bool same_side) const
  {
    samples.clear();
    ws.weighted.clear();
    const double extent = parameters.sample_extent();
    const double gather2 = parameters.gather_radius() * parameters.gather_radius();
    std::size_t dropped = 0;
    for(std::uint32_t j : ws.neighbors)
    {
      if((points[j] - points[i]).squaredNorm() > gather2)
        continue; // the samples are those of the patch, as before the larger fit
      double u, v, h;
      if(!to_patch_coordinates(frame, points[j], u, v, h))
        continue;
      if(std::abs(u) > extent || std::abs(v) > extent)
        continue;
      if(same_side && normals[j].dot(normals[i]) <= 0)
      {
        ++dropped;
        continue;
      }
      samples.push_back(Patch_point{float(u), float(v), float(h)});
      ws.weighted.push_back(Weighted_sample{float(u), float(v), float(h), 1.f});
    }
    return dropped;
  }
};

/// The medians, over about `probes` patches spread over the scan, of what their least-squares quadric
/// frames (fit_local_frame() on the points within `radius`) say: `residual`, the RMS residual, the
/// scale of what a quadric does not explain, noise and detail together; `curvature`, the largest
/// absolute principal curvature, the surface's under the detail where `radius` spans a few of its
/// periods (over 9 spacings at 4,000 points: 1.79 on a bumpy sphere of radius 0.6, 2.67 on a textured
/// cylinder of radius 0.4, 0.19 on a sinusoid plane, 5.28 on a torus whose tube has a radius of 0.25, over
/// which the quadric bends); `smaller_curvature`, the smaller absolute principal curvature (a sphere's
/// 1 / radius, a cylinder's 0: frame_fit_radius()). All 0 when no probe could be fitted.
struct Frame_medians
{
  double residual = 0, curvature = 0, smaller_curvature = 0;
};
inline Frame_medians median_frames(const std::vector<Vec3>& points, const std::vector<Vec3>& normals,
                                   const Point_index& index, double radius, std::size_t probes = 200)
{
  const std::size_t n = points.size(), stride = std::max<std::size_t>(1, n / std::max<std::size_t>(probes, 1));
  std::vector<std::uint32_t> nb;
  std::vector<Vec3> fit_points;
  std::vector<double> residuals, curvatures, smaller_curvatures;
  for(std::size_t i = 0; i < n; i += stride)
  {
    index.radius_query(points[i], radius, nb);
    gather_fit_points(points, i, nb, radius, fit_points);
    double rms = 0;
    const Local_frame f = fit_local_frame(fit_points, normals[i], radius, false, &rms);
    if(f.is_valid() && std::isfinite(rms))
    {
      residuals.push_back(rms);
      curvatures.push_back(std::max(std::abs(f.k1), std::abs(f.k2)));
      smaller_curvatures.push_back(std::min(std::abs(f.k1), std::abs(f.k2)));
    }
  }
  Frame_medians m;
  if(residuals.empty())
    return m;
  const std::size_t h = residuals.size() / 2;
  std::nth_element(residuals.begin(), residuals.begin() + h, residuals.end());
  std::nth_element(curvatures.begin(), curvatures.begin() + h, curvatures.end());
  m.residual = residuals[h];
  m.curvature = curvatures[h];
  std::nth_element(smaller_curvatures.begin(), smaller_curvatures.begin() + h, smaller_curvatures.end());
  m.smaller_curvature = smaller_curvatures[h];
  return m;
}

/// The radius of the quadric frames' fit: three patch radii (Patch_parameters::fit_radius_factor), but no
/// more than the surface's smaller radius of curvature, 1 / `smaller_curvature` (the median of the frames
/// fitted over three patch radii, median_frames(); 0: no bound). Over a ball wider than a sphere's radius
/// the quadric no longer models the surface under the detail, while a cylinder (curved one way) or a torus
/// (curved mostly one way) is modelled over 1.2 times its tube's radius. The merge's 6-spacing patches hit the bound on
/// a bumpy sphere of radius 0.6 sampled by 3,000 points (a fit over 0.61 capped at 0.45): at 2.5 spacings per period
/// and 0.1% noise 0.00238 instead of 0.00431, where the run without the merge gives 0.00314; the bound over the larger
/// curvature instead costs the knurled torus 3 to 27% (doc/results.md, session 37).
inline double frame_fit_radius(double patch_radius, double smaller_curvature)
{
  const double wide = Patch_parameters::fit_radius_factor * patch_radius;
  return smaller_curvature > 0 ? std::min(wide, 1. / smaller_curvature) : wide;
}

/// The surface's curvature for the merge's patch radius (merge_patch_radius()): the median of the larger
/// curvature of the frames fitted over three patch radii (`wide`, where a texture averages out:
/// median_frames()), or over 4 spacings (`narrow`) where that is larger. A strand or a limb narrower than `wide` looks
/// flatter to it than it is (CGAL's textured knot of 4,000 points, a tube of about 3.5 spacings: a radius of
/// curvature of 12.5 spacings over 9, 3 over 4), and the merge's 6-spacing patches wrapped around it: 0.0073
/// instead of 0.0029 (doc/results.md, session 40).
inline double surface_curvature(const Frame_medians& wide, const Frame_medians& narrow)
{
  return std::max(wide.curvature, narrow.curvature);
}

/// The radius of the frames' fit: `wide` (frame_fit_radius()), or half of it where least-squares quadrics over
/// `wide` leave more than a spacing of residual beyond what those over half of it leave (`wide_residual` and
/// `narrow_residual`, the medians of median_frames()): the surface is then narrower than the fit (a strand of
/// a knot, an elephant's leg, a thin sheet at the sampling's scale) and the wide quadric models none of it.
/// The excess is noise-free, as the noise adds to both residuals. Over 9 spacings against 4.5, on 4,000
/// points at 0.01% noise: CGAL's textured knot 2.4 spacings against 0.2, its elephant 1.9 against 0.5, where
/// the frames over 4.5 spacings make it 0.0030 -> 0.0024 (APSS 0.0026) and 0.0048 -> 0.0035 (APSS 0.0024);
/// under 0.35 on the benchmark's generated shapes (a knurled torus whose tube is 6.5 spacings wide: 0.36
/// against 0.19), whose outputs this leaves unchanged (doc/results.md, session 40).
inline double modelled_fit_radius(double wide, double wide_residual, double narrow_residual, double spacing)
{
  const double excess2 = wide_residual * wide_residual - narrow_residual * narrow_residual;
  return excess2 > spacing * spacing ? 0.5 * wide : wide;
}

inline double median_frame_residual(const std::vector<Vec3>& points, const std::vector<Vec3>& normals,
                                    const Point_index& index, double radius, std::size_t probes = 200)
{
  return median_frames(points, normals, index, radius, probes).residual;
}

/// Whether the quadric frames are fitted on the L1 cost rather than by least squares, from the median
/// residual of least-squares frames (median_frame_residual()). L1 pays under heavy noise (at 0.5% of the
/// diagonal, 0.5 to 0.7 spacings, the sinusoids' accuracy is 4 to 8% better with it) and costs on a
/// detail, whose residuals are two-sided and bounded, so that the L1 fit wanders between them (at 0.01%
/// noise least squares are 7 to 12% more accurate on the textured shapes). The residual is 0.1 to 0.15
/// spacings on the textures of a third of a spacing, 0.1 to 0.2 at 0.1% noise and 0.42 to 0.55 at 0.5%:
/// L1 above 0.3 spacings, least squares below. A patch-by-patch choice is worse than either
/// (neighbouring frames then disagree), so the choice is made once for the scan.
inline bool frames_need_l1(double median_residual, double spacing)
{
  return median_residual > 0.3 * spacing;
}

/// Stores the samples of each patch, `samples[i]` for patch i, flat in `out` (its `sample_offset` and
/// `samples`).
inline void store_samples(const std::vector<std::vector<Patch_point>>& samples, Patch_set& out)
{
  const std::size_t n = samples.size();
  out.sample_offset.assign(n + 1, 0);
  for(std::size_t i = 0; i < n; ++i)
    out.sample_offset[i + 1] = out.sample_offset[i] + samples[i].size();
  out.samples.resize(out.sample_offset[n]);
  for(std::size_t i = 0; i < n; ++i)
    std::copy(samples[i].begin(), samples[i].end(), out.samples.begin() + out.sample_offset[i]);
}

/// Builds the patches of every point of a scan in parallel. Deterministic whatever the thread count.
inline void build_patch_set(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, const Point_index& index,
                            const Patch_parameters& parameters, int threads, Progress& progress, Patch_set& out)
{
  const std::size_t n = points.size();
  const Grid_geometry grid = parameters.lr_grid();
  const int nb = grid.size();
  out.lr_grid = grid;
  out.frames.assign(n, Local_frame());
  out.patch_valid.assign(n, 0);
  out.heights.assign(n * nb, 0.f);
  out.bin_valid.assign(n * nb, 0);
  std::vector<std::vector<Patch_point>> samples(n);
  Patch_builder builder{points, normals, index, parameters};
  std::vector<Patch_builder::Workspace> ws(threads);
  parallel_for(n, threads, progress, [&](std::size_t i, int t) {
    Height_field& field = ws[t].field;
    if(!builder.build(i, out.frames[i], samples[i], field, ws[t]))
    {
      samples[i].clear();
      samples[i].shrink_to_fit();
      return;
    }
    out.patch_valid[i] = 1;
    std::copy(field.height.begin(), field.height.end(), out.heights.begin() + i * nb);
    std::copy(field.valid.begin(), field.valid.end(), out.bin_valid.begin() + i * nb);
  });
  store_samples(samples, out);
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
