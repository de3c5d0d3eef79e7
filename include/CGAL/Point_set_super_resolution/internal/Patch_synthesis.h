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

#include <array>
#include <cmath>
#include <cstdint>
#include <complex>
#include <iterator>
#include <limits>
#include <utility>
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
      if(!field.interpolate_with_gradient(lu, lv, H, Hu, Hv))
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

/// The kernel of the fine heights (Kernel_heights): its length and nugget; a length of 0 selects the
/// local linear estimator instead.
struct Kernel_parameters
{
  double length = 0;
  double nugget = 1e-4;
  bool anisotropic = true; ///< per patch, a kernel longer along the detail's ridges (choose_anisotropy())
  bool waves = true;       ///< per patch, the plane waves of a periodic detail in the kernel (choose_waves())
  double spacing = 0;      ///< the input's average spacing (the band of the waves, the crease test's unit)
  bool creases = true;     ///< per patch, the crease's heights and a shorter kernel across it (crease_parameters())
  /// the own samples within `radius + reach * length` of the centre (in both coordinates) enter the
  /// field: 3 rather than 2 lengths gives the polynomial and the waves more samples beyond the grid's
  /// edge, where the field has the fewest (4,000 points at 0.1% noise: every shape 1 to 6% more accurate,
  /// the knurled torus at 10,000 points 8%; doc/results.md, session 19)
  double reach = 3.;
};

/// Factorises and solves `kh` as it is set, into `trial`; if its leave-one-out error over the samples
/// within `radius` (the same `count` of them) is under `best`, that becomes `best` and the factorisation
/// goes to `llt` (kept rather than computed again). Returns whether it did.
inline bool kernel_is_better(Kernel_heights& kh, Eigen::LLT<Eigen::MatrixXd>& llt, Eigen::LLT<Eigen::MatrixXd>& trial,
                             double radius, std::size_t count, double& best)
{
  if(!kh.factorise(trial) || !kh.solve(trial, false))
    return false;
  std::size_t c = 0;
  const double e = kh.loo_error(inverse_diagonal(trial, kh.u.size(), kh.loo_first), radius, c);
  if(c != count || !(e < best))
    return false;
  best = e;
  std::swap(llt, trial);
  return true;
}

/// Where the fitted field `kh` (isotropic, factorised in `llt`) varies in one clear direction over the
/// patch (its gradients' structure tensor has an eigenvalue ratio under 0.15: ridges, as of a
/// one-directional texture), the kernel is made 1.5 to 4 times longer along the ridges, at the aspect
/// whose leave-one-out error over the samples within `radius` is the smallest (1 included). A ridge is
/// then predicted from the samples along it, which are far more than those across it: on the
/// sinusoid-plane at 10,000 points the accuracy went from 0.000627 to 0.000501. The gate keeps
/// two-directional details isotropic (without it the bumpy sphere lost 22%). Leaves `kh` solved, without
/// its prior, with its factorisation in `llt`. Returns the eigenvalue ratio.
inline double choose_anisotropy(Kernel_heights& kh, Eigen::LLT<Eigen::MatrixXd>& llt, double radius)
{
  double gu, gv;
  const double ratio = kh.dominant_direction(radius, gu, gv);
  if(ratio > 0.15)
    return ratio;
  std::size_t count = 0;
  double best = kh.loo_error(inverse_diagonal(llt, kh.u.size(), kh.loo_first), radius, count);
  double best_aspect = 1;
  kh.gu = gu;
  kh.gv = gv;
  Eigen::LLT<Eigen::MatrixXd> trial;
  for(double a : {1.5, 2., 3., 4.})
  {
    kh.aspect = a;
    if(kernel_is_better(kh, llt, trial, radius, count, best))
      best_aspect = a;
  }
  kh.aspect = best_aspect;
  kh.solve(llt, false);
  return ratio;
}

/// A wave of the detail found in the samples of a patch.
struct Plane_wave
{
  std::array<double, 5> phase{}; ///< Kernel_heights::phase(): the wave vector, then its chirp
  double power = 0;              ///< the wave's variance (its squared amplitude over 2)
};

/// The variance a wave of the detail must exceed to be taken for one: 10 times the largest that pure
/// noise of variance `noise` gives the peak of a periodogram over `wave_vectors` wave vectors from
/// `effective_samples` samples (each wave's two amplitudes have the variance `2 noise / n` there, and
/// the largest of `M` such powers is about `2 ln M` of its mean). It was 4 times the noise, whatever
/// the number of samples: a knurled torus at 0.1% noise (4,000 points, 4 spacings per period) has waves
/// of 3.4 times the noise's variance, whose detection that floor forbade though its samples hold them
/// (accuracy 0.127% of the diagonal with it, 0.084% with this one; 10,000 points 0.097% -> 0.084%;
/// doc/results.md, session 18). Between 5 and 20 times the peak of noise, the bumpy sphere lost up to 6%
/// at 5 and the knurled torus its gain at 20.
inline double wave_noise_floor(double noise, double effective_samples, std::size_t wave_vectors)
{
  if(!(effective_samples > 1))
    return std::numeric_limits<double>::infinity();
  return 10. * 2. * noise * std::log(double(std::max<std::size_t>(wave_vectors, 2))) / effective_samples;
}

/// The model of find_plane_waves() over the samples of `kh`: a quadratic polynomial in the coordinates
/// scaled by `extent` plus waves, each with amplitudes a, b and a chirped phase (5 parameters), fitted to
/// the heights with the weights `t` (the samples' weights tapered by a Gaussian of 0.6 `extent`).
struct Plane_wave_model
{
  static constexpr std::size_t np0 = 6; // 1, u, v, u^2, uv, v^2
  const Kernel_heights& kh;
  double extent;
  std::size_t n;
  std::vector<double> t, y, sq; ///< tapered weights, heights, square roots of the weights
  double sw = 0;                ///< sum of the tapered weights
  std::vector<Plane_wave> waves;

  Plane_wave_model(const Kernel_heights& heights, double samples_extent)
      : kh(heights), extent(samples_extent), n(heights.u.size()), t(n), y(n), sq(n)
  {
    const double st = 0.6 * extent, inv2 = 1. / (2. * st * st);
    for(std::size_t j = 0; j < n; ++j)
    {
      t[j] = kh.w[j] * std::exp(-(kh.u[j] * kh.u[j] + kh.v[j] * kh.v[j]) * inv2);
      sq[j] = std::sqrt(t[j]);
      sw += t[j];
      y[j] = kh.h[j];
    }
  }

  /// the weighted residuals of the model (polynomial, then amplitudes a, b and phase of each wave) and,
  /// when J is given, their Jacobian
  void residuals(const Eigen::VectorXd& prm, Eigen::VectorXd& res, Eigen::MatrixXd* J) const
  {
    const std::size_t nw = waves.size();
    res.resize(n);
    if(J)
      J->resize(n, np0 + 7 * nw);
    for(std::size_t j = 0; j < n; ++j)
    {
      const double x = kh.u[j], z = kh.v[j], xs = x / extent, zs = z / extent;
      const double basis[6] = {1., xs, zs, xs * xs, xs * zs, zs * zs};
      double m = 0;
      for(std::size_t e = 0; e < np0; ++e)
      {
        m += prm[e] * basis[e];
        if(J)
          (*J)(j, e) = sq[j] * basis[e];
      }
      for(std::size_t k = 0; k < nw; ++k)
      {
        const std::size_t o = np0 + 7 * k;
        const double* p = &prm[o + 2];
        const double ph = p[0] * x + p[1] * z + 0.5 * (p[2] * x * x + p[4] * z * z) + p[3] * x * z;
        const double cs = std::cos(ph), sn = std::sin(ph);
        m += prm[o] * cs + prm[o + 1] * sn;
        if(J)
        {
          const double d = sq[j] * (-prm[o] * sn + prm[o + 1] * cs);
          (*J)(j, o) = sq[j] * cs;
          (*J)(j, o + 1) = sq[j] * sn;
          (*J)(j, o + 2) = d * x;
          (*J)(j, o + 3) = d * z;
          (*J)(j, o + 4) = d * 0.5 * x * x;
          (*J)(j, o + 5) = d * x * z;
          (*J)(j, o + 6) = d * 0.5 * z * z;
        }
      }
      res[j] = sq[j] * (y[j] - m);
    }
  }

  /// the linear parameters (polynomial and amplitudes) for the current phases
  void solve_linear(Eigen::VectorXd& prm) const
  {
    Eigen::VectorXd res;
    Eigen::MatrixXd J;
    residuals(prm, res, &J);
    std::vector<std::size_t> lin;
    for(std::size_t e = 0; e < np0; ++e)
      lin.push_back(e);
    for(std::size_t k = 0; k < waves.size(); ++k)
    {
      lin.push_back(np0 + 7 * k);
      lin.push_back(np0 + 7 * k + 1);
    }
    Eigen::MatrixXd A(n, lin.size());
    for(std::size_t i = 0; i < lin.size(); ++i)
      A.col(i) = J.col(lin[i]);
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(res);
    for(std::size_t i = 0; i < lin.size(); ++i)
      prm[lin[i]] += x[i];
  }

  /// Levenberg-Marquardt on all the parameters from `prm`, at most 8 steps; `res` gets the residuals of
  /// the result; returns their squared norm
  double refine(Eigen::VectorXd& prm, Eigen::VectorXd& res) const
  {
    Eigen::MatrixXd J;
    residuals(prm, res, &J);
    double cost = res.squaredNorm(), lambda = 1e-3;
    for(int it = 0; it < 8; ++it)
    {
      const Eigen::MatrixXd JtJ = J.transpose() * J;
      const Eigen::VectorXd g = J.transpose() * res;
      bool improved = false;
      for(int tries = 0; tries < 5 && !improved; ++tries)
      {
        Eigen::MatrixXd M = JtJ;
        for(Eigen::Index i = 0; i < M.rows(); ++i)
          M(i, i) += lambda * JtJ(i, i) + 1e-12 * (JtJ(i, i) + 1.);
        const Eigen::VectorXd trial = prm + M.ldlt().solve(g);
        Eigen::VectorXd r2;
        residuals(trial, r2, nullptr);
        const double c2 = r2.squaredNorm();
        if(c2 < cost)
        {
          improved = true;
          lambda = std::max(1e-7, 0.3 * lambda);
          const bool converged = cost - c2 < 1e-8 * cost;
          prm = trial;
          cost = c2;
          residuals(prm, res, &J);
          if(converged)
            it = 8;
        }
        else
          lambda *= 10.;
      }
      if(!improved)
        break;
    }
    return cost;
  }
};

/// The tapered periodogram of find_plane_waves() on a grid of the half plane of wave vectors, twice as
/// fine as a window of `extent` resolves, over the band of periods from 1.8 to 8 `spacing`s.
class Wave_periodogram
{
public:
  Wave_periodogram(double spacing, double extent)
  {
    const double pi = 3.14159265358979323846;
    const double kmin = 2. * pi / (8. * spacing), kmax = 2. * pi / (1.8 * spacing);
    m_dk = pi / (2. * extent);
    m_nk = static_cast<int>(std::ceil(kmax / m_dk));
    m_nx = 2 * m_nk + 1;
    m_F.resize(m_nx * (m_nk + 1));
    m_px.resize(m_nx);
    m_py.resize(m_nk + 1);
    // the wave vectors of the band (once for all the waves), and their count for the noise floor
    m_in_band.assign(m_nx * (m_nk + 1), 0);
    for(int b = 0; b <= m_nk; ++b)
      for(int a = 0; a < m_nx; ++a)
      {
        const double ka = (a - m_nk) * m_dk, kb = b * m_dk, k = std::sqrt(ka * ka + kb * kb);
        m_in_band[b * m_nx + a] = !(k < kmin || k > kmax || (b == 0 && a < m_nk));
        m_wave_vectors += m_in_band[b * m_nx + a];
      }
  }
  std::size_t wave_vectors() const { return m_wave_vectors; }

  /// the wave vector (ka, kb) of the band where the periodogram of the residuals `r` (weights `t`, at the
  /// samples of `kh`) peaks; false if it is zero everywhere
  bool peak(const Kernel_heights& kh, const std::vector<double>& t, const std::vector<double>& r, double& ka,
            double& kb)
  {
    const int nk = m_nk, nx = m_nx;
    const double dk = m_dk;
    std::fill(m_F.begin(), m_F.end(), std::complex<double>(0, 0));
    for(std::size_t j = 0; j < kh.u.size(); ++j)
    {
      const std::complex<double> ex(std::cos(dk * kh.u[j]), -std::sin(dk * kh.u[j]));
      const std::complex<double> ey(std::cos(dk * kh.v[j]), -std::sin(dk * kh.v[j]));
      m_px[nk] = t[j] * r[j];
      for(int i = 1; i <= nk; ++i)
      {
        m_px[nk + i] = m_px[nk + i - 1] * ex;
        m_px[nk - i] = m_px[nk - i + 1] * std::conj(ex);
      }
      m_py[0] = 1;
      for(int i = 1; i <= nk; ++i)
        m_py[i] = m_py[i - 1] * ey;
      for(int b = 0; b <= nk; ++b)
        for(int a = 0; a < nx; ++a)
          m_F[b * nx + a] += m_px[a] * m_py[b];
    }
    double best = -1;
    ka = kb = 0;
    for(int b = 0; b <= nk; ++b)
      for(int a = 0; a < nx; ++a)
        if(m_in_band[b * nx + a] && std::norm(m_F[b * nx + a]) > best)
        {
          best = std::norm(m_F[b * nx + a]);
          ka = (a - nk) * dk;
          kb = b * dk;
        }
    return best > 0;
  }

private:
  double m_dk = 0;
  int m_nk = 0, m_nx = 0;
  std::vector<std::complex<double>> m_F, m_px, m_py;
  std::vector<std::uint8_t> m_in_band;
  std::size_t m_wave_vectors = 0;
};

/// The waves of a periodic detail in the samples of `kh`, found greedily (a matching pursuit): each is
/// the peak of the tapered periodogram of what a quadratic polynomial and the waves found so far leave,
/// between 1.8 and 8 `spacing`s of period, then all of them (amplitudes, wave vectors and chirps) and the
/// polynomial are refined together by Levenberg-Marquardt on the samples' heights. A wave is kept when
/// it leaves under 0.7 of the residual before it and its variance exceeds wave_noise_floor() of the
/// samples' `noise` variance; at most `max_waves`. `extent` bounds the samples (the taper is a Gaussian
/// of 0.6 of it). `steps[q]` is the set after the `q+1`-th wave and the residual variance it leaves (the
/// sets are nested, each refined).
inline void find_plane_waves(const Kernel_heights& kh, double extent, double spacing, int max_waves, double noise,
                             std::vector<std::pair<std::vector<Plane_wave>, double>>& steps)
{
  steps.clear();
  const std::size_t n = kh.u.size();
  if(n < 12 || !(spacing > 0) || !(extent > 0))
    return;
  constexpr std::size_t np0 = Plane_wave_model::np0;
  Plane_wave_model model(kh, extent);
  if(!(model.sw > 0))
    return;
  Eigen::VectorXd prm = Eigen::VectorXd::Zero(np0);
  model.solve_linear(prm);
  Eigen::VectorXd res;
  model.residuals(prm, res, nullptr);
  double rss = res.squaredNorm();
  std::vector<double> r(n);
  for(std::size_t j = 0; j < n; ++j)
    r[j] = res[j] / model.sq[j];
  Wave_periodogram periodogram(spacing, extent);
  double sum_t2 = 0;
  for(std::size_t j = 0; j < n; ++j)
    sum_t2 += model.t[j] * model.t[j];
  const double noise_floor = wave_noise_floor(noise, model.sw * model.sw / sum_t2, periodogram.wave_vectors());
  std::vector<Plane_wave>& waves = model.waves;
  for(int q = 0; q < max_waves; ++q)
  {
    double ba = 0, bb = 0;
    if(!periodogram.peak(kh, model.t, r, ba, bb))
      break;
    Eigen::VectorXd next(np0 + 7 * (waves.size() + 1));
    next.head(prm.size()) = prm;
    next.tail(7).setZero();
    next[prm.size() + 2] = ba;
    next[prm.size() + 3] = bb;
    waves.emplace_back();
    model.solve_linear(next);
    const double cost = model.refine(next, res);
    for(std::size_t k = 0; k < waves.size(); ++k)
    {
      const std::size_t o = np0 + 7 * k;
      for(int e = 0; e < 5; ++e)
        waves[k].phase[e] = next[o + 2 + e];
      waves[k].power = 0.5 * (next[o] * next[o] + next[o + 1] * next[o + 1]);
    }
    if(!(cost < 0.7 * rss) || !(waves.back().power > noise_floor) || !next.allFinite())
      break;
    prm = next;
    rss = cost;
    for(std::size_t j = 0; j < n; ++j)
      r[j] = res[j] / model.sq[j];
    steps.emplace_back(waves, rss / model.sw);
  }
}

/// Where the detail of the patch is periodic, the kernel of `kh` gets the covariance of its waves
/// (find_plane_waves(), each with its variance over the variance the waves leave, in [0.1, 1000]): of the
/// nested sets found (none included), the one whose leave-one-out error over the samples within
/// `radius` is the smallest. A wave's variance must exceed wave_noise_floor() of the noise the kernel's
/// nugget stands for, so that noise on a smooth surface is not taken for a texture. With waves, the
/// nugget is that noise over what the waves leave. Leaves `kh` solved, without its prior, with its
/// factorisation in `llt` and the nugget of the chosen set. Returns the number of waves kept.
inline std::size_t choose_waves(Kernel_heights& kh, Eigen::LLT<Eigen::MatrixXd>& llt, double radius, double extent,
                                double spacing)
{
  double variance = 0, sw = 0, mean = 0;
  for(std::size_t j = 0; j < kh.u.size(); ++j)
  {
    sw += kh.w[j];
    mean += kh.w[j] * kh.h[j];
  }
  mean /= sw;
  for(std::size_t j = 0; j < kh.u.size(); ++j)
    variance += kh.w[j] * (kh.h[j] - mean) * (kh.h[j] - mean);
  variance /= sw;
  std::vector<std::pair<std::vector<Plane_wave>, double>> steps;
  find_plane_waves(kh, extent, spacing, 4, kh.nugget / (1. + kh.nugget) * variance, steps);
  if(steps.empty())
    return 0;
  // The nugget is the noise over the kernel's unit variance. Without waves that unit is the heights'
  // variance; with waves it is what the waves leave, `steps[q - 1].second`, and the waves' covariance is
  // in the same unit: the same noise is then a larger nugget. Kept as it was, it would tell the kernel
  // that the samples are up to a thousand times less noisy than they are, and the field would follow
  // their noise (knurled torus at 10,000 points: 0.000702 against 0.000539, doc/results.md, session 11).
  const double nugget = kh.nugget;
  const double noise = nugget / (1. + nugget) * variance;
  auto set_waves = [&](std::size_t q) {
    kh.wave_phase.clear();
    kh.wave_var.clear();
    kh.nugget = nugget;
    if(q == 0)
      return;
    kh.nugget = std::max(nugget, noise / std::max(steps[q - 1].second, 1e-300));
    for(const Plane_wave& pw : steps[q - 1].first)
    {
      kh.wave_phase.push_back(pw.phase);
      kh.wave_var.push_back(std::min(1e3, std::max(0.1, pw.power / std::max(steps[q - 1].second, 1e-300))));
    }
  };
  std::size_t count = 0;
  double best = kh.loo_error(inverse_diagonal(llt, kh.u.size(), kh.loo_first), radius, count);
  std::size_t chosen = 0;
  Eigen::LLT<Eigen::MatrixXd> trial;
  for(std::size_t q = 1; q <= steps.size(); ++q)
  {
    set_waves(q);
    if(kernel_is_better(kh, llt, trial, radius, count, best))
      chosen = q;
  }
  set_waves(chosen);
  if(chosen != steps.size())
    kh.wave_cosines(); // of the chosen set, whose factorisation llt holds
  kh.solve(llt, false);
  return chosen;
}

/// Outliers in the kernel fit `kh` (factorised in `llt`, solved): a sample whose residual is over 3
/// times the scaled median absolute residual is down-weighted in proportion (a few reweighted fits);
/// clean samples keep their weights. False if a refit fails.
inline bool reweigh_kernel_outliers(Kernel_heights& kh, Eigen::LLT<Eigen::MatrixXd>& llt)
{
  std::vector<double> r(kh.u.size()), a(kh.u.size());
  const std::vector<double> w0 = kh.w;
  std::vector<double> reweighted(w0.size());
  for(int it = 0; it < 3; ++it)
  {
    for(std::size_t k = 0; k < r.size(); ++k)
      a[k] = r[k] = std::abs(kh.nugget / kh.w[k] * kh.alpha[k]); // the fit's residual at sample k
    std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
    const double delta = 3. * 1.4826 * a[a.size() / 2];
    bool changed = false;
    for(std::size_t k = 0; k < r.size(); ++k)
    {
      reweighted[k] = r[k] > delta && delta > 0 ? w0[k] * delta / r[k] : w0[k];
      changed = changed || std::abs(reweighted[k] - kh.w[k]) > 1e-3 * w0[k];
    }
    if(!changed)
      break;
    if(!kh.reweigh(llt, reweighted) || !kh.solve(llt, false))
      return false;
  }
  return true;
}

/// Whether the kernel fit `kh` over its prior mean predicts the samples within half `radius` better
/// than without it (leave-one-out, closed form); `kh` is left solved with the prior where it is.
inline bool kernel_prior_predicts_better(Kernel_heights& kh, const Eigen::LLT<Eigen::MatrixXd>& llt, double radius)
{
  bool use_prior = false;
  const Eigen::VectorXd d = inverse_diagonal(llt, kh.u.size(), kh.loo_first);
  std::size_t c0 = 0, c1 = 0;
  const double e0 = kh.loo_error(d, 0.5 * radius, c0);
  if(kh.solve(llt, true))
  {
    const double e1 = kh.loo_error(d, 0.5 * radius, c1);
    use_prior = c1 > 0 && e1 < e0;
  }
  if(!use_prior)
    kh.solve(llt, false);
  return use_prior;
}

/// The bins of `out` (its grid set) from the solved kernel fit `kh` (plus `prior` where `use_prior`):
/// a bin is fitted within 2 bins or 1.5 input `spacing`s of a sample. Within 2 bins only, the fine
/// grid of 13 bins (0.4 spacings each) left holes in the field wherever a sampling gap was wider than
/// 0.8 spacings, and the projection then fell back on flat bilinear steps there (a sinusoid-cylinder of
/// 10,000 points at 0.01% noise: 0.000405 -> 0.000281 with bicubic_height(), coverage 6% better;
/// doc/results.md, session 13).
inline void write_kernel_field(const Kernel_heights& kh, double spacing, bool use_prior, const Height_field& prior,
                               std::vector<double>& heights, Height_field& out)
{
  const Grid_geometry& grid = out.grid;
  const double support = std::max(2. * grid.bin_width, 1.5 * spacing);
  const double support2 = support * support;
  const bool gridded = kh.grid_heights(grid.side, grid.bin_width, heights);
  for(int a = 0; a < grid.side; ++a)
    for(int b = 0; b < grid.side; ++b)
    {
      const double u = grid.centre(a), v = grid.centre(b);
      double d2 = std::numeric_limits<double>::infinity();
      for(std::size_t k = 0; k < kh.u.size(); ++k)
        d2 = std::min(d2, (kh.u[k] - u) * (kh.u[k] - u) + (kh.v[k] - v) * (kh.v[k] - v));
      if(d2 > support2)
        continue;
      double H = 0;
      if(use_prior && !prior.interpolate(u, v, H))
        continue;
      const int bin = a * grid.side + b;
      out.valid[bin] = 1;
      out.height[bin] = static_cast<float>(H + (gridded ? heights[bin] + kh.wave_height(u, v) : kh(u, v)));
    }
}

/// What kernel_field() measures of its own fit when asked: the sum of the squared leave-one-out
/// residuals (`error`) of the `count` samples among the first `tested` that lie within the patch radius.
struct Leave_one_out_check
{
  std::size_t tested = 0;
  double error = 0;
  std::size_t count = 0;
};

/// How far, in input spacings, a sample within the patch radius may lie off its patch's frame for the
/// patch to be a height field of its frame, one whose kernel's leave-one-out errors can choose the kernel.
constexpr double height_field_max_offset = 1.5;

/// Whether the samples of a patch of radius `radius`, lifted into its frame, stay within `max_offset`
/// spacings of its plane (the kernel's choice: height_field_max_offset; the projection's:
/// projection_height_field_offset): no sample of the surface turning away from the frame
/// (a thin part of the object, 2 to 3 spacings thick, seen from its side) lies within the patch radius.
template <class Iterator> // over samples with members u, v, h (Weighted_sample, Patch_point)
bool is_height_field_of_frame(Iterator first, Iterator last, double radius, double spacing,
                              double max_offset = height_field_max_offset)
{
  for(; first != last; ++first)
    if(first->u * first->u + first->v * first->v <= radius * radius && std::abs(first->h) > max_offset * spacing)
      return false;
  return true;
}
inline bool is_height_field_of_frame(const std::vector<Weighted_sample>& samples, double radius, double spacing)
{
  return is_height_field_of_frame(samples.begin(), samples.end(), radius, spacing);
}

/// A crease's test (has_crease()): an own sample more than `crease_min_offset` input spacings off the
/// patch's frame, and a kink across the patch that explains `crease_min_ratio` times the residual a smooth
/// bend leaves (crease_ratio()); or, nearer the frame, more than `crease_near_offset` spacings off it and
/// `crease_near_ratio` times. Where it holds the fine field's kernel is `crease_kernel_factor` times as
/// long. On the 8-vertex egg-crate cube (4,000 points, 3 spacings per period, 0.01% noise) every patch's field
/// was 2.4 times less accurate within a spacing of an edge than on a face, and a kernel shortened everywhere
/// to 0.8 of the one chosen took the cube from 0.59 to 0.50 of RIMLS's error but cost the bumpy sphere 28%; the
/// offset alone also takes the bends of rounded edges (a rounded box 36% worse), the kink's ratio alone some
/// texture patches of the knurled torus (doc/results.md, session 46). With one bound of 0.7 spacings and 2.5
/// a fifth of the sinusoid cylinder's 6-spacing patches (ratios 2.6 to 4.5 and more, offsets 0.71 to 0.8)
/// took the crease's heights, and it was 1.3 to 2 times less accurate at 0.01% noise; the two bounds leave
/// it as without the treatment and cost the egg-crate cube 2 to 5% (0.42 -> 0.435 of RIMLS at 3 spacings per
/// period; doc/results.md, session 49).
constexpr double crease_min_offset = 0.85;
constexpr double crease_min_ratio = 2.5;
constexpr double crease_near_offset = 0.7;
constexpr double crease_near_ratio = 7.;
constexpr double crease_kernel_factor = 0.7;

/// The heights of a patch across a crease: `b0 + b1 u' + b2 v' + b3 t^2 + b4 |t|`, with `(u', v') = (u, v) /
/// radius` and `t = c u' + s v' - offset` the signed distance to the crease's line (crease_fit()).
struct Crease_mean
{
  double radius = 1, c = 1, s = 0, offset = 0;
  std::array<double, 5> b{};
  double operator()(double u, double v) const
  {
    const double un = u / radius, vn = v / radius, t = un * c + vn * s - offset;
    return b[0] + b[1] * un + b[2] * vn + b[3] * t * t + b[4] * std::abs(t);
  }
};

/// The residual sums of squares of the heights `points` (u / radius, v / radius, h) fitted by `1, u, v, t^2`
/// (`.first`) and by `1, u, v, t^2, |t|` (`.second`, whose coefficients go to `kink`), `t = u c + v s - offset`.
inline std::pair<double, double> crease_residuals(const std::vector<std::array<double, 3>>& points, double c, double s,
                                                  double offset, Eigen::VectorXd& kink)
{
  Eigen::Matrix<double, 5, 5> a = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
  double hh = 0;
  for(const std::array<double, 3>& p : points)
  {
    const double t = p[0] * c + p[1] * s - offset;
    Eigen::Matrix<double, 5, 1> x;
    x << 1., p[0], p[1], t * t, std::abs(t);
    a.noalias() += x * x.transpose();
    b += x * p[2];
    hh += p[2] * p[2];
  }
  const auto fit = [&](int k, Eigen::VectorXd& solution) {
    const Eigen::VectorXd bk = b.head(k);
    solution = a.topLeftCorner(k, k).ldlt().solve(bk);
    return std::max(1e-300, hh - solution.dot(bk));
  };
  Eigen::VectorXd bend;
  const double r4 = fit(4, bend), r5 = fit(5, kink);
  return {r4, kink.allFinite() ? r5 : std::numeric_limits<double>::quiet_NaN()};
}

/// How much better a kink than a smooth bend explains the own samples of a patch: the largest ratio, over
/// lines across the patch (16 directions, 9 offsets from -radius/2 to radius/2), of the residual sum of
/// squares of the heights fitted by `1, u, v, t^2` to that of the fit by `1, u, v, t^2, |t|`, `t` the signed
/// distance to the line; samples (u, v, h) within `radius` of the centre. 1 for under 16 samples. A patch
/// across the edge of a box (two planes) gives several, a rounded edge, a texture or noise about 1. With
/// `mean`, where the ratio exceeds `mean_above`, the fit with `|t|` goes to `mean`, on that line refined
/// (three times, the 3 x 3 directions and offsets around the best at half the previous steps) to the least
/// residual: a kink fitted an eighth of the radius off leaves a wedge that the kernel must follow.
template <class Iterator> // over samples with members u, v, h (Weighted_sample, Patch_point)
double crease_fit(Iterator first, Iterator last, double radius, Crease_mean* mean, double mean_above = 1.)
{
  std::vector<std::array<double, 3>> points;
  for(; first != last; ++first)
    if(first->u * first->u + first->v * first->v <= radius * radius)
      points.push_back({double(first->u) / radius, double(first->v) / radius, double(first->h)});
  if(points.size() < 16)
    return 1.;
  double best = 1., best_angle = 0, best_offset = 0, best_residual = 0;
  Eigen::VectorXd kink;
  for(int d = 0; d < 16; ++d)
  {
    const double angle = d * CGAL_PI / 16.;
    for(int o = -4; o <= 4; ++o)
    {
      const auto [bend, residual] = crease_residuals(points, std::cos(angle), std::sin(angle), 0.125 * o, kink);
      if(std::isfinite(bend) && std::isfinite(residual) && bend / residual > best)
      {
        best = bend / residual;
        best_angle = angle;
        best_offset = 0.125 * o;
        best_residual = residual;
      }
    }
  }
  if(!mean || best <= std::max(1., mean_above))
    return best;
  double step_angle = CGAL_PI / 32., step_offset = 0.0625;
  for(int level = 0; level < 3; ++level, step_angle *= 0.5, step_offset *= 0.5)
  {
    const double angle0 = best_angle, offset0 = best_offset;
    for(int da = -1; da <= 1; ++da)
      for(int dof = -1; dof <= 1; ++dof)
      {
        const double angle = angle0 + da * step_angle, offset = offset0 + dof * step_offset;
        const double residual = crease_residuals(points, std::cos(angle), std::sin(angle), offset, kink).second;
        if(std::isfinite(residual) && residual < best_residual)
        {
          best_residual = residual;
          best_angle = angle;
          best_offset = offset;
        }
      }
  }
  crease_residuals(points, std::cos(best_angle), std::sin(best_angle), best_offset, kink);
  mean->radius = radius;
  mean->c = std::cos(best_angle);
  mean->s = std::sin(best_angle);
  mean->offset = best_offset;
  for(int k = 0; k < 5; ++k)
    mean->b[k] = kink[k];
  return best;
}
template <class Iterator> double crease_ratio(Iterator first, Iterator last, double radius)
{
  return crease_fit(first, last, radius, nullptr);
}

/// Whether the own samples of a patch of radius `radius` cross a crease (see crease_min_offset): one of them
/// lies more than crease_min_offset spacings off the frame and crease_ratio() exceeds crease_min_ratio, or
/// more than crease_near_offset and crease_near_ratio. The heights of the crease go to `mean` if given
/// (crease_fit()).
template <class Iterator>
bool has_crease(Iterator first, Iterator last, double radius, double spacing, Crease_mean* mean = nullptr)
{
  double offset = 0; // the largest, in spacings, of the own samples within the radius
  for(Iterator it = first; it != last; ++it)
    if(it->u * it->u + it->v * it->v <= radius * radius)
      offset = std::max(offset, std::abs(double(it->h)) / spacing);
  if(!(offset > crease_near_offset))
    return false;
  const double ratio_needed = offset > crease_min_offset ? crease_min_ratio : crease_near_ratio;
  return crease_fit(first, last, radius, mean, ratio_needed) > ratio_needed;
}

/// Where `kp.creases` and the own samples `[first, last)` of a patch cross a crease (has_crease()), the
/// heights of the crease (into `mean`) and `kp` with a kernel crease_kernel_factor times as long (into
/// `crease_kp`, which asks for no crease test again): the fine field is then the crease's heights plus the
/// kernel fit of what the samples leave of them (subtract_crease_mean(), add_crease_mean()). A kernel fit
/// alone smooths a kink over its length, and the field across a cube's edge was 2.4 times less accurate
/// than on a face; the shorter kernel alone took the egg-crate cube from 0.59 to 0.50 of RIMLS's error, the
/// crease's heights under it to 0.44 (doc/results.md, sessions 46 and 47).
template <class Iterator>
bool crease_parameters(const Kernel_parameters& kp, Iterator first, Iterator last, double radius, Crease_mean& mean,
                       Kernel_parameters& crease_kp)
{
  if(!kp.creases || !(kp.spacing > 0) || !has_crease(first, last, radius, kp.spacing, &mean))
    return false;
  crease_kp = kp;
  crease_kp.length = crease_kernel_factor * kp.length;
  crease_kp.creases = false;
  return true;
}

/// The samples' heights less the crease's (`out`, the same samples otherwise).
inline void subtract_crease_mean(const std::vector<Weighted_sample>& samples, const Crease_mean& mean,
                                 std::vector<Weighted_sample>& out)
{
  out = samples;
  for(Weighted_sample& x : out)
    x.h = static_cast<float>(x.h - mean(x.u, x.v));
}

/// The crease's heights added to the valid bins of a field fitted to what the samples leave of them.
inline void add_crease_mean(const Crease_mean& mean, Height_field& field)
{
  const Grid_geometry& g = field.grid;
  for(int a = 0; a < g.side; ++a)
    for(int b = 0; b < g.side; ++b)
      if(field.valid[a * g.side + b])
        field.height[a * g.side + b] =
            static_cast<float>(field.height[a * g.side + b] + mean(g.centre(a), g.centre(b)));
}

/// The fine field of one patch by kernel regression of its own samples `samples[0, n_own)`, over the
/// field of its similar patches' samples `samples[n_own, end)` as prior mean where that predicts its own
/// samples better (leave-one-out, closed form, over those within half the patch radius; the comparison
/// is fair because both predictions leave out the same sample and nothing else). A bin is valid within
/// two bin widths of an own sample. With `given`, the kernel has that anisotropy rather than the one
/// choose_anisotropy() finds (one factorisation instead of up to five); the anisotropy used goes to
/// `used` if given; with `check`, the final fit's leave-one-out error over the first `check->tested`
/// samples (Leave_one_out_check). Returns whether the prior was used.
inline bool kernel_field(const std::vector<Weighted_sample>& samples, std::size_t n_own, const Grid_geometry& grid,
                         const Kernel_parameters& kp, bool robust, Height_field& out, Height_field_workspace& ws,
                         const Kernel_anisotropy* given = nullptr, Kernel_anisotropy* used = nullptr,
                         Leave_one_out_check* check = nullptr)
{
  const double radius = 0.5 * grid.side * grid.bin_width;
  Crease_mean crease;
  Kernel_parameters crease_kp;
  if(crease_parameters(kp, samples.begin(), samples.begin() + n_own, radius, crease, crease_kp))
  {
    // the crease's heights, and the kernel fit of what the samples leave of them
    std::vector<Weighted_sample> residual;
    subtract_crease_mean(samples, crease, residual);
    const bool use_prior = kernel_field(residual, n_own, grid, crease_kp, robust, out, ws, given, used, check);
    if(out.valid.size() == static_cast<std::size_t>(grid.size()))
      add_crease_mean(crease, out);
    return use_prior;
  }
  const int nb = grid.size();
  out.grid = grid;
  out.height.assign(nb, 0.f);
  out.valid.assign(nb, 0);
  bool has_prior = samples.size() > n_own;
  Height_field& prior = ws.prior;
  if(has_prior)
  {
    const std::vector<Weighted_sample> similar(samples.begin() + n_own, samples.end());
    estimate_height_field(similar, grid, grid.bin_width / std::sqrt(2.), grid.bin_width, robust, prior, ws, 1);
  }
  bool prior_everywhere = true;
  Kernel_heights kh;
  kh.length = kp.length;
  kh.nugget = kp.nugget;
  // the prior at a sample: clamped to the grid's centres beyond them (the samples reach past the grid)
  const double edge = radius - 0.5 * grid.bin_width;
  const double extent = radius + kp.reach * kh.length; // of the samples taken, and of the waves' search
  const auto prior_at = [&](double u, double v) {
    double H = 0;
    if(has_prior && !prior.interpolate(std::max(-edge, std::min(edge, u)), std::max(-edge, std::min(edge, v)), H) &&
       u * u + v * v <= 0.25 * radius * radius)
      prior_everywhere = false; // where the comparison is made
    return H;
  };
  // the leave-one-out errors are of the samples within the patch radius (and half of it, for the prior)
  kh.gather(samples, n_own, extent, prior_at, radius, check ? check->tested : std::numeric_limits<std::size_t>::max());
  has_prior = has_prior && prior_everywhere;
  Eigen::LLT<Eigen::MatrixXd> llt;
  double ratio = 1;
  if(given && kp.anisotropic)
  {
    ratio = given->ratio;
    kh.aspect = given->aspect;
    kh.gu = given->gu;
    kh.gv = given->gv;
  }
  if(!kh.factorise(llt) || !kh.solve(llt, false))
    return false;
  // ridges (one direction) take the anisotropic kernel, other details their waves
  if(kp.anisotropic && !given)
    ratio = choose_anisotropy(kh, llt, radius);
  if(used)
    *used = Kernel_anisotropy{ratio, kh.aspect, kh.gu, kh.gv};
  if(kp.waves && kp.spacing > 0 && ratio > 0.15)
    choose_waves(kh, llt, radius, extent, kp.spacing);
  if(robust && !reweigh_kernel_outliers(kh, llt))
    return false;
  const bool use_prior = has_prior && kernel_prior_predicts_better(kh, llt, radius);
  if(check)
    check->error = kh.loo_error(inverse_diagonal(llt, kh.u.size(), kh.loo_first), radius, check->count);
  write_kernel_field(kh, kp.spacing, use_prior, prior, ws.grid_heights, out);
  return use_prior;
}

/// The kernel lengths, in input spacings, and the nuggets that choose_kernel() tries.
constexpr double kernel_lengths[] = {0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0};
constexpr double kernel_nuggets[] = {1e-4, 1e-3, 1e-2, 1e-1, 1., 10., 100., 1000.};

/// Whether choose_kernel() chose the smoothest kernel it can, in length or in nugget, for an input of
/// average spacing `spacing`: the own samples ask for more smoothing than any kernel that follows a
/// detail at the sampling's scale, a surface smooth over 4 spacings or a detail buried in the noise.
inline bool is_smoothest_kernel(const Kernel_parameters& kp, double spacing)
{
  return kp.length >= kernel_lengths[std::size(kernel_lengths) - 1] * spacing * (1. - 1e-9) ||
         kp.nugget >= kernel_nuggets[std::size(kernel_nuggets) - 1];
}

/// How far, in input spacings, an own sample within the patch radius may lie off its patch's frame for the
/// projection to prefer the patch (height_fields_of_frames()): twice the kernel's bound. Beyond it the
/// surface turns back within the patch (the rim of an ear, the tip of a trunk), and the field models none
/// of it; between 1.5 and 3 spacings are the rounded edges of a box, whose fields are the surface (session 45:
/// at 1.5 spacings the projection without them made a rounded cube 18% less accurate and a rod 8%).
constexpr double projection_height_field_offset = 3.;

/// Per patch of `patches` (radius `radius`), 1 where it is valid and a height field of its frame within
/// projection_height_field_offset spacings (is_height_field_of_frame() on its own samples), else 0: the
/// patches the projection prefers (Super_resolved_surface::height_field).
inline std::vector<std::uint8_t> height_fields_of_frames(const Patch_set& patches, double radius, double spacing)
{
  std::vector<std::uint8_t> out(patches.size(), 0);
  for(std::size_t i = 0; i < patches.size(); ++i)
    out[i] = patches.patch_valid[i] && is_height_field_of_frame(patches.samples.begin() + patches.sample_offset[i],
                                                                patches.samples.begin() + patches.sample_offset[i + 1],
                                                                radius, spacing, projection_height_field_offset);
  return out;
}

/// The kernel for the fine fields of `patches`: the length (0.5 to 4 times `spacing`) and nugget
/// (1e-4 to 1000) whose leave-one-out error over the own samples of up to `probes` patches, within half
/// the patch radius of their centres, is the smallest. It adapts the smoothing to the noise and the
/// reach to the detail, without a parameter. Until session 38 the grids stopped at 2 spacings and 10,
/// and an untextured torus of 4,000 points took one of those ends at every noise, the bumpy sphere at 0.5%
/// noise both: the choice was the grid's. Both now take 4 spacings, again the longest (longer kernels reach
/// farther past the patch, kernel_field()'s extent being its radius plus 3 lengths, and cost time); textured
/// shapes keep their kernels (doc/results.md, session 38).
inline Kernel_parameters choose_kernel(const Patch_set& patches, double radius, double spacing, std::size_t probes)
{
  double best = std::numeric_limits<double>::infinity();
  Kernel_parameters chosen;
  chosen.length = spacing;
  chosen.spacing = spacing;
  const std::size_t stride = std::max<std::size_t>(1, patches.size() / std::max<std::size_t>(1, probes));
  // the own samples of the probed patches, gathered once for all the (length, nugget) pairs
  std::vector<std::vector<Weighted_sample>> probed;
  for(std::size_t i = 0; i < patches.size(); i += stride)
  {
    if(!patches.patch_valid[i])
      continue;
    probed.emplace_back();
    for(std::size_t k = patches.sample_offset[i]; k < patches.sample_offset[i + 1]; ++k)
    {
      const Patch_point& p = patches.samples[k];
      probed.back().push_back(Weighted_sample{p.u, p.v, p.h, 1.f});
    }
  }
  // the height fields, in their order, choose; a scan whose every probe turns away from its frame has no
  // better ones to choose by and keeps them all
  const auto height_fields_end =
      std::stable_partition(probed.begin(), probed.end(), [&](const std::vector<Weighted_sample>& samples) {
        return is_height_field_of_frame(samples, radius, spacing);
      });
  if(height_fields_end != probed.begin())
    probed.erase(height_fields_end, probed.end());
  for(double l : kernel_lengths)
    for(double g : kernel_nuggets)
    {
      double e = 0;
      std::size_t count = 0;
      for(const std::vector<Weighted_sample>& samples : probed)
      {
        Kernel_heights kh;
        kh.length = l * spacing;
        kh.nugget = g;
        kh.gather(
            samples, samples.size(), radius + 2. * kh.length, [](double, double) { return 0.; }, 0.5 * radius);
        Eigen::LLT<Eigen::MatrixXd> llt;
        if(!kh.factorise(llt) || !kh.solve(llt, false))
          continue;
        std::size_t c = 0;
        e += kh.loo_error(inverse_diagonal(llt, kh.u.size(), kh.loo_first), 0.5 * radius, c);
        count += c;
      }
      if(count > 0 && e / double(count) < best)
      {
        best = e / double(count);
        chosen.length = l * spacing;
        chosen.nugget = g;
      }
    }
  return chosen;
}

/// Super-resolved height field of patch `i` of `query_set` from its own samples (weight 1) and those of
/// its `matches` (in `sources[match_sets[k]]`, weights w_sim). With `registration_rounds` > 0, each
/// similar patch is then registered onto the estimate (refine_registration()) and the field rebuilt.
/// With a kernel (`kernel.length > 0`), the field is kernel_field(): the patch's own samples over its
/// similar patches' where they help, whose anisotropy goes to `anisotropy` if given; else the local
/// linear heights of all the samples merged. Returns whether the similar patches' samples were used.
inline bool synthesize_patch(const std::vector<const Patch_set*>& sources, std::uint32_t query_set, std::uint32_t i,
                             std::vector<Match>& matches, const std::vector<std::uint32_t>& match_sets,
                             const Grid_geometry& grid, bool robust, int registration_rounds, double max_shift,
                             Height_field& out, std::vector<Weighted_sample>& scratch, Height_field_workspace& ws,
                             const Kernel_parameters& kernel = Kernel_parameters(),
                             Kernel_anisotropy* anisotropy = nullptr)
{
  const double sigma = grid.bin_width / std::sqrt(2.); // exp(-t^2 / d_sr^2)
  // the kernel's prior leaves out the similar patches of the same scan whose samples can be the query's
  // own: a patch that overlaps the query holds its points, which would bias the leave-one-out
  // comparison towards the prior
  const Patch_set& q = *sources[query_set];
  const double reach = 2. * (0.5 * grid.side * grid.bin_width + 1.5 * q.lr_grid.bin_width);
  std::size_t n_own = 0;
  auto gather = [&]() {
    scratch.clear();
    Match self;
    self.patch = i;
    lift_samples(q, self, scratch);
    n_own = scratch.size();
    for(std::size_t k = 0; k < matches.size(); ++k)
    {
      const std::uint32_t set = match_sets.empty() ? query_set : match_sets[k];
      if(kernel.length > 0 && set == query_set &&
         (q.frames[matches[k].patch].origin - q.frames[i].origin).norm() < reach)
        continue;
      lift_samples(*sources[set], matches[k], scratch);
    }
  };
  gather();
  if(kernel.length > 0)
    return kernel_field(scratch, n_own, grid, kernel, robust, out, ws, nullptr, anisotropy);
  estimate_height_field(scratch, grid, sigma, grid.bin_width, robust, out, ws, 1); // local linear
  if(matches.empty())
    return false;
  for(int round = 0; round < registration_rounds; ++round)
  {
    for(std::size_t k = 0; k < matches.size(); ++k)
      refine_registration(*sources[match_sets.empty() ? query_set : match_sets[k]], out, robust, max_shift, matches[k]);
    gather();
    estimate_height_field(scratch, grid, sigma, grid.bin_width, robust, out, ws, 1);
  }
  return true;
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
