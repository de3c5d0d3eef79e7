// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 1: the quadric frame of a patch (paper section 4).

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_LOCAL_FRAME_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_LOCAL_FRAME_H

#include <CGAL/Point_set_super_resolution/internal/Types.h>

#include <CGAL/Monge_via_jet_fitting.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

enum class Fit_status
{
  stable,
  too_few_points,
  degenerate
};

/// The intrinsic frame of a patch: origin on the fitted quadric, principal directions `t1`, `t2`
/// (right-handed with `n`), normal `n` oriented like the input, curvatures `k1 >= k2`. In this frame
/// the quadric is `z = Q(x, y) = k1 x^2 / 2 + k2 y^2 / 2`.
struct Local_frame
{
  Vec3 origin = Vec3::Zero();
  Vec3 t1 = Vec3::UnitX(), t2 = Vec3::UnitY(), n = Vec3::UnitZ();
  double k1 = 0, k2 = 0;
  Fit_status status = Fit_status::degenerate;

  bool is_valid() const { return status == Fit_status::stable; }
  Vec3 to_local(const Vec3& p) const
  {
    const Vec3 d = p - origin;
    return Vec3(d.dot(t1), d.dot(t2), d.dot(n));
  }
  Vec3 to_world(const Vec3& l) const { return origin + l.x() * t1 + l.y() * t2 + l.z() * n; }
  double quadric(double x, double y) const { return 0.5 * (k1 * x * x + k2 * y * y); }
  /// unit normal of the quadric at parameter (x, y), in local coordinates
  Vec3 local_quadric_normal(double x, double y) const { return Vec3(-k1 * x, -k2 * y, 1.).normalized(); }
};

/// Weighted least squares fit of `z = a x^2 + b xy + c y^2 + d x + e y + f` to local points, solved in
/// coordinates divided by `scale` (the patch radius) so that the conditioning does not depend on the
/// data's units; the coefficients returned are in the original units.
inline bool fit_quadric_coefficients(const std::vector<Vec3>& local, const std::vector<double>& w, double scale,
                                     Eigen::Matrix<double, 6, 1>& coef)
{
  const double is = 1. / scale;
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  for(std::size_t i = 0; i < local.size(); ++i)
  {
    const double x = local[i].x() * is, y = local[i].y() * is;
    Eigen::Matrix<double, 6, 1> row;
    row << x * x, x * y, y * y, x, y, 1.;
    A.noalias() += w[i] * row * row.transpose();
    rhs.noalias() += w[i] * (local[i].z() * is) * row;
  }
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
  if(ldlt.info() != Eigen::Success)
    return false;
  coef = ldlt.solve(rhs);
  // Z = A X^2 + ... with X = x / s, Z = z / s: z = (A / s) x^2 + ... + D x + E y + s F
  coef.head<3>() *= is;
  coef[5] *= scale;
  return coef.allFinite();
}

/// Re-derives the frame from a quadric fitted in `frame`'s coordinates: the new origin is the quadric
/// point above the old origin, the new normal is the quadric's normal there, and the principal
/// directions and curvatures come from the first and second fundamental forms.
inline Local_frame frame_from_quadric(const Local_frame& frame, const Eigen::Matrix<double, 6, 1>& c)
{
  const double a = c[0], b = c[1], cc = c[2], d = c[3], e = c[4], f = c[5];
  Local_frame out = frame;
  // parametrisation X(x, y) = (x, y, Q(x, y)) at (0, 0)
  const Vec3 Xu(1, 0, d), Xv(0, 1, e);
  const Vec3 nl = Xu.cross(Xv).normalized();
  Eigen::Matrix2d I, II;
  I << Xu.dot(Xu), Xu.dot(Xv), Xu.dot(Xv), Xv.dot(Xv);
  II << 2 * a * nl.z(), b * nl.z(), b * nl.z(), 2 * cc * nl.z();
  // shape operator S = I^-1 II, symmetric in the metric of I: solve the generalised problem
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> es(II, I);
  if(es.info() != Eigen::Success)
    return out;
  // eigenvalues ascending: k2 then k1
  const double k2 = es.eigenvalues()[0], k1 = es.eigenvalues()[1];
  // the direction of k1; t2 follows from the normal, right-handed and orthogonal
  const Eigen::Vector2d e1 = es.eigenvectors().col(1);
  const Vec3 t1l = (e1.x() * Xu + e1.y() * Xv).normalized();
  out.origin = frame.to_world(Vec3(0, 0, f));
  out.n = (nl.x() * frame.t1 + nl.y() * frame.t2 + nl.z() * frame.n).normalized();
  out.t1 = (t1l.x() * frame.t1 + t1l.y() * frame.t2 + t1l.z() * frame.n).normalized();
  out.t2 = out.n.cross(out.t1).normalized();
  out.k1 = k1;
  out.k2 = k2;
  return out;
}

/// The height of `q` above the quadric `coef` (fit_quadric_coefficients()'s order), in the quadric's frame.
inline double quadric_residual(const Eigen::Matrix<double, 6, 1>& coef, const Vec3& q)
{
  const double x = q.x(), y = q.y();
  return q.z() - (coef[0] * x * x + coef[1] * x * y + coef[2] * y * y + coef[3] * x + coef[4] * y + coef[5]);
}

/// The frame of CGAL's Monge jet fit (degree 2) of `neighbors`, centred on `neighbors[0]`, in
/// coordinates scaled by `1 / radius`, oriented by `normal`, with `k1 >= k2` and a right-handed frame;
/// its status says whether it could be fitted.
inline Local_frame monge_frame(const std::vector<Vec3>& neighbors, const Vec3& normal, double radius)
{
  Local_frame frame;
  // Centre and scale the points: Monge fitting is done in a frame at the first point anyway, but
  // working in units of the radius keeps the conditioning independent of the data's scale.
  const Vec3 c = neighbors[0];
  const double s = radius > 0 ? 1. / radius : 1.;
  std::vector<Local_kernel::Point_3> pts;
  pts.reserve(neighbors.size());
  for(const Vec3& p : neighbors)
  {
    const Vec3 q = (p - c) * s;
    pts.emplace_back(q.x(), q.y(), q.z());
  }
  typedef CGAL::Monge_via_jet_fitting<Local_kernel> Monge_fit;
  Monge_fit fit;
  typename Monge_fit::Monge_form form = fit(pts.begin(), pts.end(), 2, 2);
  // a spread that is flat in two directions (collinear points) leaves the jet undetermined
  const double l0 = fit.pca_basis(0).first, l1 = fit.pca_basis(1).first;
  if(!(l0 > 0) || !(l1 > 1e-10 * l0) || !std::isfinite(fit.condition_number()) || fit.condition_number() > 1e12)
  {
    frame.status = Fit_status::degenerate;
    return frame;
  }
  form.comply_wrt_given_normal(Local_kernel::Vector_3(normal.x(), normal.y(), normal.z()));
  auto to_vec = [](const Local_kernel::Vector_3& v) { return Vec3(v.x(), v.y(), v.z()); };
  const Local_kernel::Point_3 o = form.origin();
  frame.origin = c + Vec3(o.x(), o.y(), o.z()) / s;
  frame.t1 = to_vec(form.maximal_principal_direction()).normalized();
  frame.n = to_vec(form.normal_direction()).normalized();
  frame.t2 = frame.n.cross(frame.t1).normalized();
  frame.k1 = form.principal_curvatures(0) * s;
  frame.k2 = form.principal_curvatures(1) * s;
  if(frame.k1 < frame.k2)
  { // keep k1 >= k2 with a right-handed frame
    std::swap(frame.k1, frame.k2);
    frame.t1 = frame.t2;
    frame.t2 = frame.n.cross(frame.t1);
  }
  if(!frame.origin.allFinite() || !frame.n.allFinite() || !std::isfinite(frame.k1) || !std::isfinite(frame.k2))
  {
    frame.status = Fit_status::degenerate;
    return frame;
  }
  frame.status = Fit_status::stable;
  return frame;
}

/// The quadric refitted in `frame` (L1 by IRLS when `robust`, 6 iterations; plain least squares
/// otherwise), the frame re-derived from it and oriented like `normal`, twice re-centred. A refit that
/// fails keeps the frame before it. `residual_rms`, when given, receives the RMS residual of the last
/// quadric fitted.
inline Local_frame refit_frame_on_quadric(Local_frame frame, const std::vector<Vec3>& neighbors, const Vec3& normal,
                                          double radius, bool robust, double* residual_rms)
{
  const int outer = 2, inner = robust ? 6 : 1;
  const double eps = 1e-5 * radius;
  std::vector<Vec3> local(neighbors.size());
  std::vector<double> w(neighbors.size(), 1.);
  for(int pass = 0; pass < outer; ++pass)
  {
    for(std::size_t i = 0; i < neighbors.size(); ++i)
      local[i] = frame.to_local(neighbors[i]);
    Eigen::Matrix<double, 6, 1> coef;
    bool ok = true;
    for(int it = 0; it < inner && ok; ++it)
    {
      ok = fit_quadric_coefficients(local, w, radius, coef);
      if(!ok)
        break;
      if(robust)
        for(std::size_t i = 0; i < local.size(); ++i)
          w[i] = 1. / std::max(std::abs(quadric_residual(coef, local[i])), eps);
    }
    if(!ok)
      break; // keep the Monge frame
    if(residual_rms)
    {
      double ss = 0;
      for(const Vec3& q : local)
      {
        const double r = quadric_residual(coef, q);
        ss += r * r;
      }
      *residual_rms = std::sqrt(ss / double(local.size()));
    }
    Local_frame refit = frame_from_quadric(frame, coef);
    if(!refit.origin.allFinite() || !refit.n.allFinite() || !std::isfinite(refit.k1))
      break;
    if(refit.n.dot(normal) < 0)
    { // orientation as the input: flip normal, swap and negate the curvatures
      refit.n = -refit.n;
      const double k1 = -refit.k2, k2 = -refit.k1;
      const Vec3 t1 = refit.t2;
      refit.k1 = k1;
      refit.k2 = k2;
      refit.t1 = t1;
      refit.t2 = refit.n.cross(refit.t1);
    }
    frame = refit;
  }
  return frame;
}

/// Fits the quadric frame of a patch. `neighbors[0]` must be the patch's own point (the Monge fit is
/// centred on the first point of its range); `normal` orients the result.
/// When `robust` is set, the quadric is refitted by iteratively reweighted least squares on the L1
/// cost (weights `1 / max(|residual|, eps)`, `eps = 1e-5 radius`), and the frame re-derived from it.
/// `residual_rms`, when given, receives the RMS distance (along the fitted quadric's frame normal) of
/// the points to the last quadric fitted (0 when the fit fails).
inline Local_frame fit_local_frame(const std::vector<Vec3>& neighbors, const Vec3& normal, double radius, bool robust,
                                   double* residual_rms = nullptr)
{
  if(residual_rms)
    *residual_rms = 0;
  if(neighbors.size() < 6)
  {
    Local_frame frame;
    frame.status = Fit_status::too_few_points;
    return frame;
  }
  const Local_frame frame = monge_frame(neighbors, normal, radius);
  if(frame.status != Fit_status::stable)
    return frame;
  return refit_frame_on_quadric(frame, neighbors, normal, radius, robust, residual_rms);
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
