// Stage tests on analytic surfaces whose answer is known.

#include <CGAL/Point_set_super_resolution/internal/Descriptor.h>
#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>
#include <CGAL/Point_set_super_resolution/internal/Poisson_resampling.h>
#include <CGAL/Point_set_super_resolution/internal/Projection.h>
#include <CGAL/Point_set_super_resolution/internal/Similar_samples.h>
#include <CGAL/Point_set_super_resolution/internal/Similarity_search.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/property_map.h>
#include <CGAL/super_resolve_point_set.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <new>
#include <random>

using namespace CGAL::Point_set_super_resolution::internal;

namespace {

const double pi = 3.14159265358979323846;

struct Cloud
{
  std::vector<Vec3> p, n;
};

/// uniform random samples of a height field z = f(x, y) over [-L, L]^2 with exact normals
Cloud height_field(double L, std::size_t count, const std::function<double(double, double)>& f, unsigned seed,
                   double noise = 0)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-L, L);
  std::normal_distribution<double> G(0, 1);
  Cloud c;
  const double h = 1e-6;
  for(std::size_t i = 0; i < count; ++i)
  {
    const double x = U(rng), y = U(rng);
    const double fx = (f(x + h, y) - f(x - h, y)) / (2 * h), fy = (f(x, y + h) - f(x, y - h)) / (2 * h);
    c.p.emplace_back(x, y, f(x, y) + noise * G(rng));
    c.n.push_back(Vec3(-fx, -fy, 1).normalized());
  }
  return c;
}

Cloud sphere(double R, std::size_t count, unsigned seed)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> G(0, 1);
  Cloud c;
  for(std::size_t i = 0; i < count; ++i)
  {
    Vec3 d(G(rng), G(rng), G(rng));
    d.normalize();
    c.p.push_back(R * d);
    c.n.push_back(d);
  }
  return c;
}

/// the index of the point nearest to q
std::size_t nearest(const Cloud& c, const Vec3& q)
{
  std::size_t best = 0;
  for(std::size_t i = 1; i < c.p.size(); ++i)
    if((c.p[i] - q).squaredNorm() < (c.p[best] - q).squaredNorm())
      best = i;
  return best;
}

/// the neighbours of point i within r, point i first
std::vector<Vec3> neighbourhood(const Cloud& c, std::size_t i, double r)
{
  std::vector<Vec3> out{c.p[i]};
  for(std::size_t j = 0; j < c.p.size(); ++j)
    if(j != i && (c.p[j] - c.p[i]).norm() <= r)
      out.push_back(c.p[j]);
  return out;
}

/// height of the surface z = f(x, y) above the quadric of `frame` at patch coordinates (u, v), measured
/// along the quadric's normal (the analytic residue), by bisection on the ray
double analytic_residue(const Local_frame& frame, double u, double v, const std::function<double(double, double)>& f)
{
  Vec3 nq;
  const Vec3 b = from_patch_coordinates(frame, u, v, 0., &nq);
  auto F = [&](double s) {
    const Vec3 q = b + s * nq;
    return q.z() - f(q.x(), q.y());
  };
  double lo = -1, hi = 1; // F increases along the normal (the normal points to +z)
  for(int it = 0; it < 100; ++it)
  {
    const double mid = 0.5 * (lo + hi);
    (F(mid) > 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

} // namespace

// ---------------------------------------------------------------------------------------------------
// Stage 1: frames

// The pass that sets the parameters: CGAL's average spacing on clean data, the orientation check, the
// same on any number of threads.
TEST(NeighbourhoodStatistics, CgalAverageSpacingAndOrientationConflicts)
{
  Cloud c = sphere(1., 5000, 31);
  const Point_index index(c.p);
  Progress none(nullptr);
  const Neighbourhood_statistics one = neighbourhood_statistics(c.p, c.n, index, 1, none);
  const Neighbourhood_statistics two = neighbourhood_statistics(c.p, c.n, index, 2, none);
  std::vector<Local_kernel::Point_3> pts;
  for(const Vec3& p : c.p)
    pts.emplace_back(p.x(), p.y(), p.z());
  const double cgal = CGAL::compute_average_spacing<CGAL::Sequential_tag>(pts, 6);
  EXPECT_NEAR(one.average_spacing, cgal, 1e-9 * cgal);
  EXPECT_EQ(one.average_spacing, two.average_spacing);
  EXPECT_EQ(one.orientation_conflict_fraction, 0.);
  // random signs: about half the pairs conflict; an outlier far away does not move the spacing
  std::mt19937 rng(32);
  for(Vec3& n : c.n)
    if(rng() % 2)
      n = -n;
  c.p.push_back(Vec3(100., 0., 0.));
  c.n.push_back(Vec3(1., 0., 0.));
  const Point_index index2(c.p);
  const Neighbourhood_statistics random = neighbourhood_statistics(c.p, c.n, index2, 2, none);
  EXPECT_NEAR(random.orientation_conflict_fraction, 0.5, 0.05);
  EXPECT_NEAR(random.average_spacing, cgal, 1e-3 * cgal);
  EXPECT_EQ(random.orientation_conflict_fraction, orientation_conflict_fraction(c.p, c.n, index2));
}

TEST(LocalFrame, SphereCurvaturesAndNormal)
{
  const double R = 2.;
  const Cloud c = sphere(R, 20000, 1);
  for(const Vec3& q : std::vector<Vec3>{Vec3(0, 0, R), Vec3(R, 0, 0), Vec3(Vec3(1, 1, 1).normalized() * R)})
  {
    const std::size_t i = nearest(c, q);
    const Local_frame f = fit_local_frame(neighbourhood(c, i, 0.3), c.n[i], 0.3, true);
    ASSERT_TRUE(f.is_valid());
    // outward normal: the sphere bends away from it, k1 = k2 = -1/R
    EXPECT_NEAR(f.k1, -1. / R, 0.03);
    EXPECT_NEAR(f.k2, -1. / R, 0.03);
    EXPECT_GT(f.n.dot(c.p[i].normalized()), 0.999);
    EXPECT_NEAR(f.origin.norm(), R, 1e-4);
    EXPECT_NEAR(f.t1.cross(f.t2).dot(f.n), 1., 1e-9); // right-handed
  }
}

TEST(LocalFrame, ParaboloidPrincipalFrame)
{
  // z = 0.8 x^2 - 0.3 y^2 : k1 = 1.6 along x, k2 = -0.6 along y at the origin
  auto f = [](double x, double y) { return 0.8 * x * x - 0.3 * y * y; };
  Cloud c = height_field(0.5, 6000, f, 2);
  c.p.insert(c.p.begin(), Vec3(0, 0, 0));
  c.n.insert(c.n.begin(), Vec3(0, 0, 1));
  for(bool robust : {false, true})
  {
    const Local_frame fr = fit_local_frame(neighbourhood(c, 0, 0.15), c.n[0], 0.15, robust);
    ASSERT_TRUE(fr.is_valid());
    EXPECT_NEAR(fr.k1, 1.6, 0.02);
    EXPECT_NEAR(fr.k2, -0.6, 0.02);
    EXPECT_GT(std::abs(fr.t1.x()), 0.999);
    EXPECT_GT(fr.n.z(), 0.9999);
    EXPECT_LT(fr.origin.norm(), 1e-6);
  }
  // flipped input normal: the frame follows it, curvatures change sign and stay sorted
  const Local_frame fl = fit_local_frame(neighbourhood(c, 0, 0.15), -c.n[0], 0.15, true);
  EXPECT_LT(fl.n.z(), -0.9999);
  EXPECT_NEAR(fl.k1, 0.6, 0.02);
  EXPECT_NEAR(fl.k2, -1.6, 0.02);
  EXPECT_NEAR(fl.t1.cross(fl.t2).dot(fl.n), 1., 1e-9);
}

TEST(LocalFrame, RobustFitRejectsOutliers)
{
  auto f = [](double x, double y) { return 0.5 * x * x + 0.5 * y * y; };
  Cloud c = height_field(0.2, 3000, f, 3);
  c.p.insert(c.p.begin(), Vec3(0, 0, 0));
  c.n.insert(c.n.begin(), Vec3(0, 0, 1));
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(0, 1);
  for(std::size_t i = 1; i < c.p.size(); ++i)
    if(U(rng) < 0.15)
      c.p[i].z() += 0.02 + 0.05 * U(rng); // one-sided outliers
  const auto nb = neighbourhood(c, 0, 0.15);
  const Local_frame l2 = fit_local_frame(nb, c.n[0], 0.15, false);
  const Local_frame l1 = fit_local_frame(nb, c.n[0], 0.15, true);
  ASSERT_TRUE(l1.is_valid() && l2.is_valid());
  EXPECT_LT(std::abs(l1.origin.z()), 0.3 * std::abs(l2.origin.z()));
  EXPECT_LT(std::abs(l1.k1 - 1.) + std::abs(l1.k2 - 1.), std::abs(l2.k1 - 1.) + std::abs(l2.k2 - 1.));
}

// The scan-wide choice between L1 and least-squares frames: the median residual of least-squares
// quadrics is the noise where there is noise (an RMS of n - 6 residuals of n points: about 0.9 sigma),
// near 0 on a smooth surface, and under the threshold on a detail of a third of a spacing, where least
// squares are the more accurate.
TEST(LocalFrame, MedianResidualMeasuresTheNoiseAndChoosesL1OnlyUnderHeavyNoise)
{
  const double spacing = 0.01, radius = 3 * spacing, sigma = 0.8 * spacing;
  auto flat = [](double, double) { return 0.; };
  const Cloud noisy = height_field(0.5, 10000, flat, 5, sigma);
  const double r_noisy = median_frame_residual(noisy.p, noisy.n, Point_index(noisy.p), radius);
  EXPECT_GT(r_noisy, 0.75 * sigma);
  EXPECT_LT(r_noisy, 1.05 * sigma);
  EXPECT_TRUE(frames_need_l1(r_noisy, spacing));
  const double amplitude = spacing / 3, period = 4 * spacing;
  auto detail = [&](double x, double y) {
    return amplitude * std::sin(2 * pi * x / period) * std::sin(2 * pi * y / period);
  };
  const Cloud textured = height_field(0.5, 10000, detail, 6);
  const double r_detail = median_frame_residual(textured.p, textured.n, Point_index(textured.p), radius);
  EXPECT_GT(r_detail, 0.1 * amplitude);
  EXPECT_LT(r_detail, amplitude);
  EXPECT_FALSE(frames_need_l1(r_detail, spacing));
  const Cloud ball = sphere(1., 20000, 7); // spacing about 0.025
  const double r_ball = median_frame_residual(ball.p, ball.n, Point_index(ball.p), 0.075);
  EXPECT_LT(r_ball, 1e-3 * 0.025);
  // no probe can be fitted: 0
  const std::vector<Vec3> two{Vec3(0, 0, 0), Vec3(1, 0, 0)}, up{Vec3(0, 0, 1), Vec3(0, 0, 1)};
  EXPECT_EQ(median_frame_residual(two, up, Point_index(two), 0.5), 0.);
}

// The curvature under the detail, for the merge's patch radius (merge_patch_radius()): the frames over
// nine spacings average a texture out, so that its median is the surface's own.
TEST(LocalFrame, MedianCurvatureIsTheSurfacesUnderTheDetail)
{
  const Cloud ball = sphere(0.6, 8000, 7); // spacing about 0.024
  const Frame_medians round = median_frames(ball.p, ball.n, Point_index(ball.p), 9 * 0.024);
  EXPECT_GT(round.curvature, 0.9 / 0.6);
  EXPECT_LT(round.curvature, 1.1 / 0.6);
  const double spacing = 0.01, amplitude = spacing / 3, period = 4 * spacing;
  auto detail = [&](double x, double y) {
    return amplitude * std::sin(2 * pi * x / period) * std::sin(2 * pi * y / period);
  };
  const Cloud textured = height_field(0.5, 10000, detail, 6);
  const Frame_medians flat = median_frames(textured.p, textured.n, Point_index(textured.p), 9 * spacing);
  // the texture's own curvature, about 82: the frames keep under 5% of it
  const double texture_curvature = amplitude * std::pow(2 * pi / period, 2);
  EXPECT_LT(flat.curvature, 0.05 * texture_curvature);
  // one-directional ridges: over 3 spacings their curvature still shows (9 on a sinusoid plane of 4,000
  // points against 0.19 over 9)
  auto ridges = [&](double x, double) { return amplitude * std::sin(2 * pi * x / period); };
  const Cloud ridged = height_field(0.5, 10000, ridges, 6);
  EXPECT_LT(median_frames(ridged.p, ridged.n, Point_index(ridged.p), 9 * spacing).curvature, 0.05 * texture_curvature);
  EXPECT_NEAR(flat.residual, median_frame_residual(textured.p, textured.n, Point_index(textured.p), 9 * spacing),
              1e-15);
}

// The frames' fit spans three patch radii but no more than the smaller radius of curvature: a sphere's
// radius bounds it, a cylinder (curved one way) and a plane do not.
TEST(LocalFrame, FitSpansAtMostTheSmallerRadiusOfCurvature)
{
  const double patch_radius = 0.2, wide = 3 * patch_radius; // the merge's 6 spacings on 3,000 points
  const Cloud ball = sphere(0.6, 3000, 8);
  const double round = median_frames(ball.p, ball.n, Point_index(ball.p), wide).smaller_curvature;
  EXPECT_GT(round, 0.9 / 0.6);
  EXPECT_LT(round, 1.5 / 0.6); // over a ball as wide as the sphere the quadric bends more than it
  const double bounded = frame_fit_radius(patch_radius, round);
  EXPECT_LT(bounded, 0.55); // not the 0.6 of three patch radii
  EXPECT_NEAR(bounded, 1. / round, 1e-12);
  // a cylinder of radius 0.4, no more densely sampled
  Cloud tube;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(0, 1);
  for(int i = 0; i < 3000; ++i)
  {
    const double a = 2 * pi * U(rng), z = 1.6 * U(rng);
    tube.n.emplace_back(std::cos(a), std::sin(a), 0.);
    tube.p.push_back(Vec3(0.4 * tube.n.back().x(), 0.4 * tube.n.back().y(), z));
  }
  const Frame_medians straight = median_frames(tube.p, tube.n, Point_index(tube.p), wide);
  EXPECT_GT(straight.curvature, 0.9 / 0.4);
  EXPECT_LT(straight.smaller_curvature, 0.1 / 0.4);
  EXPECT_EQ(frame_fit_radius(patch_radius, straight.smaller_curvature), wide);
  // no curvature, or none measured: three patch radii
  EXPECT_EQ(frame_fit_radius(patch_radius, 0.), wide);
}

/// A cylinder of radius `a` along z over [0, length], its radius rippled by A sin(2 pi z / period), with
/// radial normals and Gaussian noise of `noise` along them.
Cloud rippled_tube(double a, double length, std::size_t count, double A, double period, double noise, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  std::normal_distribution<double> G(0, 1);
  Cloud c;
  for(std::size_t i = 0; i < count; ++i)
  {
    const double t = 2 * pi * U(rng), z = length * U(rng);
    const Vec3 radial(std::cos(t), std::sin(t), 0.);
    const double r = a + (period > 0 ? A * std::sin(2 * pi * z / period) : 0.) + noise * G(rng);
    c.p.push_back(r * radial + Vec3(0, 0, z));
    c.n.push_back(radial);
  }
  return c;
}

// The frames' fit is halved where the quadrics over it do not model the surface (modelled_fit_radius()):
// a textured tube of 3.5 spacings' radius, which frames over 9 spacings wrap around, gets 4.5; a tube of
// 20 spacings keeps 9; noise added to both changes neither decision.
TEST(LocalFrame, FitIsHalvedWhereTheQuadricDoesNotModelTheSurface)
{
  const double spacing = 0.01, wide = 9 * spacing, A = spacing / 3, period = 3 * spacing;
  for(double noise : {0., 0.5 * spacing})
  {
    const Cloud thin = rippled_tube(3.5 * spacing, 1., 2200, A, period, noise, 11);
    const Cloud thick = rippled_tube(20 * spacing, 0.5, 6300, A, period, noise, 12);
    const Point_index thin_index(thin.p), thick_index(thick.p);
    const double thin_wide = median_frames(thin.p, thin.n, thin_index, wide).residual;
    const double thin_narrow = median_frames(thin.p, thin.n, thin_index, 0.5 * wide).residual;
    const double thick_wide = median_frames(thick.p, thick.n, thick_index, wide).residual;
    const double thick_narrow = median_frames(thick.p, thick.n, thick_index, 0.5 * wide).residual;
    EXPECT_EQ(modelled_fit_radius(wide, thin_wide, thin_narrow, spacing), 0.5 * wide)
        << "noise " << noise << ": residuals " << thin_wide << " over 9 spacings, " << thin_narrow << " over 4.5";
    EXPECT_EQ(modelled_fit_radius(wide, thick_wide, thick_narrow, spacing), wide)
        << "noise " << noise << ": residuals " << thick_wide << " over 9 spacings, " << thick_narrow << " over 4.5";
  }
  // the rule itself: more than a spacing of residual beyond the narrow fit's, noise adding to both
  EXPECT_EQ(modelled_fit_radius(wide, 1.2 * spacing, 0.5 * spacing, spacing), 0.5 * wide);
  EXPECT_EQ(modelled_fit_radius(wide, 0.4 * spacing, 0.2 * spacing, spacing), wide);
  EXPECT_EQ(modelled_fit_radius(wide, std::hypot(0.4, 3.) * spacing, std::hypot(0.2, 3.) * spacing, spacing), wide);
  EXPECT_EQ(modelled_fit_radius(wide, 0.2 * spacing, 0.4 * spacing, spacing), wide);
}

// The curvature that bounds the merge's patches (surface_curvature()): over 9 spacings a strand of 3.5
// spacings' radius looks flatter than it is, over 4 it does not, and the merge's patches stay at 3 spacings
// on it; on a sphere both scales agree.
TEST(LocalFrame, SurfaceCurvatureSeesAThinStrand)
{
  const double spacing = 0.01, a = 3.5 * spacing;
  const Cloud thin = rippled_tube(a, 1., 2200, spacing / 3, 3 * spacing, 0., 13);
  const Point_index index(thin.p);
  EXPECT_LT(median_frames(thin.p, thin.n, index, 9 * spacing).curvature, 0.7 / a); // the wide fit's failure
  const double k = surface_curvature(median_frames(thin.p, thin.n, index, 9 * spacing),
                                     median_frames(thin.p, thin.n, index, 4 * spacing));
  EXPECT_GT(k, 0.7 / a);
  EXPECT_LT(k, 1.3 / a);
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, k), 3 * spacing);
  const Cloud ball = sphere(0.6, 8000, 7); // spacing about 0.024
  const Point_index ball_index(ball.p);
  const double round = surface_curvature(median_frames(ball.p, ball.n, ball_index, 9 * 0.024),
                                         median_frames(ball.p, ball.n, ball_index, 4 * 0.024));
  EXPECT_GT(round, 0.9 / 0.6);
  EXPECT_LT(round, 1.2 / 0.6);
}

TEST(LocalFrame, RefusesTooFewOrCollinearPoints)
{
  std::vector<Vec3> few{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  EXPECT_EQ(fit_local_frame(few, Vec3(0, 0, 1), 1, true).status, Fit_status::too_few_points);
  std::vector<Vec3> line;
  for(int i = 0; i < 20; ++i)
    line.emplace_back(0.01 * i, 0, 0);
  EXPECT_FALSE(fit_local_frame(line, Vec3(0, 0, 1), 1, true).is_valid());
}

// ---------------------------------------------------------------------------------------------------
// Geodesic grid

TEST(GeodesicGrid, ParabolaArcLengthAndInverse)
{
  for(double k : {0., 1e-9, 0.5, -2., 10.})
    for(double x : {-1.3, -0.2, 0., 0.4, 2.})
    {
      // numerical integral of sqrt(1 + k^2 t^2)
      double s = 0;
      const int N = 20000;
      for(int i = 0; i < N; ++i)
      {
        const double t = x * (i + 0.5) / N;
        s += std::sqrt(1 + k * k * t * t) * x / N;
      }
      EXPECT_NEAR(parabola_arc_length(k, x), s, 1e-7 * (1 + std::abs(s)));
      EXPECT_NEAR(parabola_parameter(k, parabola_arc_length(k, x)), x, 1e-10);
    }
}

TEST(GeodesicGrid, PatchCoordinatesRoundTrip)
{
  Local_frame f;
  f.origin = Vec3(1, 2, 3);
  f.t1 = Vec3(0, 1, 0);
  f.t2 = Vec3(0, 0, 1);
  f.n = Vec3(1, 0, 0);
  f.k1 = 2;
  f.k2 = -1;
  f.status = Fit_status::stable;
  for(double u : {-0.3, 0., 0.2})
    for(double v : {-0.25, 0.1})
      for(double h : {-0.05, 0., 0.03})
      {
        const Vec3 p = from_patch_coordinates(f, u, v, h);
        double uu, vv, hh;
        ASSERT_TRUE(to_patch_coordinates(f, p, uu, vv, hh));
        EXPECT_NEAR(uu, u, 1e-9);
        EXPECT_NEAR(vv, v, 1e-9);
        EXPECT_NEAR(hh, h, 1e-9);
      }
}

// ---------------------------------------------------------------------------------------------------
// Height fields

TEST(HeightField, WeightedMedianAndMean)
{
  std::vector<std::pair<float, float>> v{{3, 1}, {1, 1}, {100, 1}, {2, 1}, {-50, 0.1f}};
  EXPECT_FLOAT_EQ(weighted_median(v), 2.f);
  // a constant height field with one outlier: the median ignores it, the mean does not
  std::vector<Weighted_sample> s;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> U(-1, 1);
  for(int i = 0; i < 400; ++i)
    s.push_back(Weighted_sample{U(rng), U(rng), 0.25f, 1.f});
  s.push_back(Weighted_sample{0.f, 0.f, 10.f, 1.f});
  Grid_geometry g;
  g.side = 4;
  g.bin_width = 0.5;
  Height_field med, mean;
  Height_field_workspace ws;
  estimate_height_field(s, g, 0.25, 0.5, true, med, ws);
  estimate_height_field(s, g, 0.25, 0.5, false, mean, ws);
  for(int b = 0; b < g.size(); ++b)
  {
    ASSERT_TRUE(med.valid[b]);
    EXPECT_FLOAT_EQ(med.height[b], 0.25f);
  }
  EXPECT_GT(std::abs(mean.height[1 * 4 + 1] - 0.25f), 0.05f);
}

// The local linear estimator is exact on a plane whatever the spread of the samples, where the
// weighted mean is biased by the slope times the offset of the samples' centroid; on sparse samples
// of a sine (about one sample per bin, as in a patch) it is more accurate than the mean, robust or not.
// The fine fields are read between their bins (candidates, projection): on a sinusoid of 10 bins per
// period, the crests that bilinear interpolation cuts are kept by bicubic_height(), which falls back to
// bilinear_height() where one of its 16 bins is missing or at the grid's rim.
TEST(HeightField, BicubicInterpolationKeepsTheCrestsOfAFineSinusoid)
{
  Grid_geometry g;
  g.side = 13;
  g.bin_width = 0.1;
  const double amplitude = 0.1, period = 1.0;
  auto f = [&](double u, double v) { return amplitude * std::sin(2 * pi * u / period + 0.3) + 0.02 * v; };
  std::vector<float> h(g.size());
  std::vector<std::uint8_t> valid(g.size(), 1);
  for(int a = 0; a < g.side; ++a)
    for(int b = 0; b < g.side; ++b)
      h[a * g.side + b] = static_cast<float>(f(g.centre(a), g.centre(b)));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(g.centre(1), g.centre(g.side - 2));
  double e_lin = 0, e_cub = 0;
  for(int k = 0; k < 2000; ++k)
  {
    const double u = U(rng), v = U(rng);
    double hl, hc;
    ASSERT_TRUE(bilinear_height(g, h.data(), valid.data(), u, v, 0.25, hl));
    ASSERT_TRUE(bicubic_height(g, h.data(), valid.data(), u, v, 0.25, hc));
    e_lin += std::pow(hl - f(u, v), 2);
    e_cub += std::pow(hc - f(u, v), 2);
  }
  e_lin = std::sqrt(e_lin / 2000);
  e_cub = std::sqrt(e_cub / 2000);
  std::printf("sinusoid of 10 bins per period: bilinear %.5f, bicubic %.5f (amplitude %.2f)\n", e_lin, e_cub,
              amplitude);
  EXPECT_GT(e_lin, 0.015 * amplitude);
  EXPECT_LT(e_cub, 0.15 * e_lin);
  EXPECT_LT(e_cub, 0.005 * amplitude);
  // exact at the bins
  double at_bin;
  ASSERT_TRUE(bicubic_height(g, h.data(), valid.data(), g.centre(4), g.centre(7), 0.25, at_bin));
  EXPECT_NEAR(at_bin, h[4 * g.side + 7], 1e-7);
  // a missing bin among the 16, and the rim: bilinear
  valid[6 * g.side + 6] = 0;
  double hl, hc;
  const double u = g.centre(5) + 0.03, v = g.centre(7) + 0.06; // its 16 bins, 4..7 x 6..9, hold (6, 6)
  ASSERT_TRUE(bilinear_height(g, h.data(), valid.data(), u, v, 0.25, hl));
  ASSERT_TRUE(bicubic_height(g, h.data(), valid.data(), u, v, 0.25, hc));
  EXPECT_EQ(hl, hc);
  const double rim = g.centre(0) + 0.04;
  ASSERT_TRUE(bilinear_height(g, h.data(), valid.data(), rim, v, 0.25, hl));
  ASSERT_TRUE(bicubic_height(g, h.data(), valid.data(), rim, v, 0.25, hc));
  EXPECT_EQ(hl, hc);
  double out;
  EXPECT_FALSE(bicubic_height(g, h.data(), valid.data(), g.centre(0) - 0.2, v, 0.25, out));
}

// bicubic_height() takes Catmull-Rom only where all 16 bins around the point are valid: one invalid bin
// anywhere among them (each row's four validity bytes are tested as one word) gives bilinear_height().
TEST(HeightField, BicubicFallsBackToBilinearWhereOneOfItsSixteenBinsIsInvalid)
{
  Grid_geometry g;
  g.side = 9;
  g.bin_width = 0.1;
  std::vector<float> h(g.size());
  for(int k = 0; k < g.size(); ++k)
    h[k] = static_cast<float>(std::sin(0.7 * k) + 0.1 * k);
  const double u = g.centre(4) + 0.03, v = g.centre(3) + 0.07; // cell (4, 3): bins 3..6 and 2..5
  std::vector<std::uint8_t> valid(g.size(), 1);
  double all = 0, lin = 0, out = 0;
  ASSERT_TRUE(bicubic_height(g, h.data(), valid.data(), u, v, 0.25, all));
  ASSERT_TRUE(bilinear_height(g, h.data(), valid.data(), u, v, 0.25, lin));
  EXPECT_GT(std::abs(all - lin), 1e-3);
  for(int a = 3; a <= 6; ++a)
    for(int b = 2; b <= 5; ++b)
    {
      std::vector<std::uint8_t> one = valid;
      one[a * g.side + b] = 0;
      double expected = 0;
      const bool has = bilinear_height(g, h.data(), one.data(), u, v, 0.25, expected);
      ASSERT_EQ(bicubic_height(g, h.data(), one.data(), u, v, 0.25, out), has) << a << " " << b;
      if(has)
        EXPECT_EQ(out, expected) << a << " " << b;
    }
  // a bin just outside the 16 changes nothing, and a validity byte other than 1 still counts as valid
  std::vector<std::uint8_t> outside = valid;
  outside[2 * g.side + 3] = outside[4 * g.side + 6] = 0;
  outside[4 * g.side + 4] = 255;
  ASSERT_TRUE(bicubic_height(g, h.data(), outside.data(), u, v, 0.25, out));
  EXPECT_EQ(out, all);
}

// A kernel refactorised after a change of its weights or nugget keeps its off-diagonal entries
// (factorise()): the factor is the one a fresh fit computes, to the bit; a change of length is not a
// reweighting and is computed again.
TEST(PatchSynthesis, KernelRefactorisedForNewWeightsIsTheFreshOne)
{
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<Weighted_sample> samples;
  for(int k = 0; k < 60; ++k)
    samples.push_back(Weighted_sample{float(U(rng)), float(U(rng)), float(0.1 * U(rng)), 1.f});
  const auto fresh = [&](double length, double nugget, const std::vector<double>& w, bool wave) {
    Kernel_heights kh;
    kh.length = length;
    kh.nugget = nugget;
    kh.gather(samples, samples.size(), 2., [](double, double) { return 0.; });
    kh.w = w;
    if(wave)
    {
      kh.wave_phase.push_back({{5., 2., 0.1, 0., -0.2}});
      kh.wave_var.push_back(0.7);
    }
    Eigen::LLT<Eigen::MatrixXd> llt;
    EXPECT_TRUE(kh.factorise(llt));
    return Eigen::MatrixXd(llt.matrixL());
  };
  for(bool wave : {false, true})
  {
    Kernel_heights kh;
    kh.length = 0.3;
    kh.nugget = 0.01;
    kh.gather(samples, samples.size(), 2., [](double, double) { return 0.; });
    if(wave)
    {
      kh.wave_phase.push_back({{5., 2., 0.1, 0., -0.2}});
      kh.wave_var.push_back(0.7);
    }
    Eigen::LLT<Eigen::MatrixXd> llt;
    ASSERT_TRUE(kh.factorise(llt));
    EXPECT_TRUE(Eigen::MatrixXd(llt.matrixL()) == fresh(0.3, 0.01, kh.w, wave));
    for(std::size_t k = 0; k < kh.w.size(); k += 3)
      kh.w[k] = 0.25 + 0.01 * double(k);
    kh.nugget = 0.05;
    ASSERT_TRUE(kh.factorise(llt));
    EXPECT_TRUE(Eigen::MatrixXd(llt.matrixL()) == fresh(0.3, 0.05, kh.w, wave)) << wave;
    kh.length = 0.2;
    ASSERT_TRUE(kh.factorise(llt));
    EXPECT_TRUE(Eigen::MatrixXd(llt.matrixL()) == fresh(0.2, 0.05, kh.w, wave)) << wave;
  }
}

// A robust fit's new weights as rank-one updates of the factor (Kernel_heights::reweigh()): the weights
// the fit then solves with are those of a fresh factorisation with the same weights, to rounding, whether
// a few weights move (updates, some down, some back up) or many (a new factorisation).
TEST(PatchSynthesis, ReweighedKernelSolvesAsTheFreshOne)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<Weighted_sample> samples;
  for(int k = 0; k < 120; ++k)
    samples.push_back(Weighted_sample{float(U(rng)), float(U(rng)), float(0.1 * U(rng)), 1.f});
  const auto gathered = [&](Kernel_heights& kh) {
    kh.length = 0.3;
    kh.nugget = 0.01;
    kh.gather(samples, samples.size(), 2., [](double, double) { return 0.; });
  };
  const auto fresh_alpha = [&](const std::vector<double>& w) {
    Kernel_heights kh;
    gathered(kh);
    kh.w = w;
    Eigen::LLT<Eigen::MatrixXd> llt;
    EXPECT_TRUE(kh.factorise(llt));
    EXPECT_TRUE(kh.solve(llt, false));
    return kh.alpha;
  };
  for(std::size_t stride : {40, 3})
  {
    Kernel_heights kh;
    gathered(kh);
    Eigen::LLT<Eigen::MatrixXd> llt;
    ASSERT_TRUE(kh.factorise(llt));
    std::vector<double> w = kh.w;
    for(std::size_t k = 0; k < w.size(); k += stride)
      w[k] = 0.05 + 0.002 * double(k);
    ASSERT_TRUE(kh.reweigh(llt, w));
    ASSERT_TRUE(kh.solve(llt, false));
    Eigen::VectorXd expected = fresh_alpha(w);
    EXPECT_LT((kh.alpha - expected).norm(), 1e-9 * expected.norm()) << stride;
    EXPECT_EQ(kh.w, w);
    // one back up, one further down
    w[0] = 1.;
    w[stride] = 0.01;
    ASSERT_TRUE(kh.reweigh(llt, w));
    ASSERT_TRUE(kh.solve(llt, false));
    expected = fresh_alpha(w);
    EXPECT_LT((kh.alpha - expected).norm(), 1e-9 * expected.norm()) << stride;
  }
}

// The heights of a kernel fit at the bins of a grid, from the factorised Gaussian
// (Kernel_heights::grid_heights()), are operator()'s, isotropic or not; where the factors would overflow
// it declines and operator() is used.
TEST(PatchSynthesis, GridHeightsAreThePointwiseHeights)
{
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(-1.2, 1.2);
  std::vector<Weighted_sample> samples;
  for(int k = 0; k < 150; ++k)
  {
    const double u = U(rng), v = U(rng);
    samples.push_back(Weighted_sample{float(u), float(v), float(0.1 * std::sin(7 * u + 3 * v)), 1.f});
  }
  const int side = 17;
  const double width = 2. / side;
  // a fit of the samples with that kernel (nugget 0.01)
  const auto fitted = [&](Kernel_heights& kh, double length, double aspect, double gu, double gv) {
    kh.length = length;
    kh.nugget = 0.01;
    kh.aspect = aspect;
    kh.gu = gu;
    kh.gv = gv;
    kh.gather(samples, samples.size(), 2., [](double, double) { return 0.; });
    Eigen::LLT<Eigen::MatrixXd> llt;
    return kh.factorise(llt) && kh.solve(llt, false);
  };
  for(double aspect : {1., 3., 0.4})
  {
    Kernel_heights kh;
    ASSERT_TRUE(fitted(kh, 0.15, aspect, std::cos(0.5), std::sin(0.5)));
    std::vector<double> heights;
    ASSERT_TRUE(kh.grid_heights(side, width, heights)) << aspect;
    ASSERT_EQ(heights.size(), std::size_t(side * side));
    double largest = 0, worst = 0;
    for(int a = 0; a < side; ++a)
      for(int b = 0; b < side; ++b)
      {
        const double x = (a - 0.5 * (side - 1)) * width, y = (b - 0.5 * (side - 1)) * width;
        largest = std::max(largest, std::abs(kh(x, y)));
        worst = std::max(worst, std::abs(heights[a * side + b] - kh(x, y)));
      }
    EXPECT_GT(largest, 0.05) << aspect;
    EXPECT_LT(worst, 1e-12) << aspect;
  }
  // a kernel ten times longer across than along, two hundredths long, over a grid a hundred lengths wide
  Kernel_heights kh;
  ASSERT_TRUE(fitted(kh, 0.02, 10, std::sqrt(0.5), std::sqrt(0.5)));
  std::vector<double> heights(3, 7.);
  EXPECT_FALSE(kh.grid_heights(side, width, heights));
  EXPECT_EQ(heights, std::vector<double>(3, 7.));
}

TEST(HeightField, LocalLinearIsExactOnAPlaneAndBeatsTheMeanOnASparseSine)
{
  Grid_geometry g;
  g.side = 8;
  g.bin_width = 0.25;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(-1.2f, 1.2f);
  std::vector<Weighted_sample> plane, sine;
  const double lambda = 1.;
  for(int i = 0; i < 300; ++i)
  {
    const float u = U(rng), v = U(rng);
    plane.push_back(Weighted_sample{u, v, static_cast<float>(0.3 * u - 0.2 * v + 0.05), 1.f});
    if(i < 180) // about two samples per bin
      sine.push_back(Weighted_sample{u, v, static_cast<float>(0.1 * std::sin(2 * pi * u / lambda)), 1.f});
  }
  Height_field_workspace ws;
  for(bool robust : {false, true})
  {
    Height_field mean, linear;
    estimate_height_field(plane, g, 0.5 * g.bin_width, g.bin_width, robust, mean, ws, 0);
    estimate_height_field(plane, g, 0.5 * g.bin_width, g.bin_width, robust, linear, ws, 1);
    double e_mean = 0, e_linear = 0;
    int n = 0;
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const int k = a * g.side + b;
        ASSERT_EQ(mean.valid[k], linear.valid[k]);
        if(!linear.valid[k])
          continue;
        const double t = 0.3 * g.centre(a) - 0.2 * g.centre(b) + 0.05;
        e_mean += std::pow(mean.height[k] - t, 2);
        e_linear += std::pow(linear.height[k] - t, 2);
        ++n;
      }
    EXPECT_EQ(n, g.size());
    EXPECT_LT(std::sqrt(e_linear / n), 0.1 * std::sqrt(e_mean / n)) << "robust " << robust;
    EXPECT_LT(std::sqrt(e_linear / n), 1e-3) << "robust " << robust;

    estimate_height_field(sine, g, 0.5 * g.bin_width, g.bin_width, robust, mean, ws, 0);
    estimate_height_field(sine, g, 0.5 * g.bin_width, g.bin_width, robust, linear, ws, 1);
    double s_mean = 0, s_linear = 0;
    n = 0;
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const int k = a * g.side + b;
        if(!linear.valid[k])
          continue;
        const double t = 0.1 * std::sin(2 * pi * g.centre(a) / lambda);
        s_mean += std::pow(mean.height[k] - t, 2);
        s_linear += std::pow(linear.height[k] - t, 2);
        ++n;
      }
    EXPECT_LT(std::sqrt(s_linear / n), 0.85 * std::sqrt(s_mean / n)) << "robust " << robust;
  }
  // samples on one line: the slopes across it are not determined, the ridge keeps the heights finite
  std::vector<Weighted_sample> line;
  for(int i = 0; i < 30; ++i)
    line.push_back(Weighted_sample{-1.f + i / 15.f, 0.1f, 0.2f, 1.f});
  Height_field f;
  estimate_height_field(line, g, 0.5 * g.bin_width, g.bin_width, true, f, ws, 1);
  int valid = 0;
  for(int k = 0; k < g.size(); ++k)
    if(f.valid[k])
    {
      ++valid;
      EXPECT_NEAR(f.height[k], 0.2f, 1e-4);
    }
  EXPECT_GT(valid, 0);
}

// ---------------------------------------------------------------------------------------------------
// Stage 2: descriptor of a sinusoid over a cylinder

TEST(Descriptor, SinusoidOverCylinderMatchesAnalyticResidue)
{
  // the cylinder x^2 + z^2 = R^2 (axis y), radius modulated by A sin(2 pi y / lambda), seen as a height
  // field over the xy plane near its top
  const double R = 1., A = 0.01, lambda = 0.4;
  auto f = [=](double x, double y) {
    const double rho = R + A * std::sin(2 * pi * y / lambda);
    return std::sqrt(std::max(0., rho * rho - x * x)) - R;
  };
  const Cloud c = height_field(0.35, 40000, f, 5);
  Point_index index(c.p);
  Patch_parameters pp;
  pp.radius = 0.15;
  pp.lr_side = 8;
  pp.robust = true;
  Patch_builder builder{c.p, c.n, index, pp};
  Patch_builder::Workspace ws;
  double err2 = 0, amp2 = 0;
  int count = 0;
  for(const Vec3& q : std::vector<Vec3>{Vec3(0, 0, 0), Vec3(0.05, 0.03, 0), Vec3(-0.04, 0.11, 0)})
  {
    const std::size_t i = nearest(c, q);
    Local_frame frame;
    std::vector<Patch_point> samples;
    Height_field field;
    ASSERT_TRUE(builder.build(i, frame, samples, field, ws));
    const Grid_geometry g = pp.lr_grid();
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        ASSERT_TRUE(field.valid[a * g.side + b]);
        const double truth = analytic_residue(frame, g.centre(a), g.centre(b), f);
        err2 += std::pow(field.height[a * g.side + b] - truth, 2);
        amp2 += truth * truth;
        ++count;
      }
  }
  const double rms_err = std::sqrt(err2 / count), rms_res = std::sqrt(amp2 / count);
  EXPECT_GT(rms_res, 0.2 * A); // the residue is the texture, not zero
  EXPECT_LT(rms_err, 0.12 * rms_res) << "rms error " << rms_err << " of residue " << rms_res;
}

// A thin plate: the sinusoid z = A sin(2 pi x / lambda) on top, a flat face 1.5 spacings below it with
// normals facing down. A patch of the top face takes its own face's points only, frame and samples: with the
// other face's points as samples (until session 40), their heights of -1.5 spacings were half its samples.
// Where its own face covers under half of its bins, a patch keeps them, as before, rather than be refused.
TEST(Descriptor, SamplesAreThoseOfThePatchsFace)
{
  const double A = 0.004, lambda = 0.08, spacing = 0.01, below = 1.5 * spacing;
  Cloud c = height_field(
      0.3, 3600, [=](double x, double) { return A * std::sin(2 * pi * x / lambda); }, 7);
  const Cloud bottom = height_field(
      0.3, 3600, [=](double, double) { return -below; }, 8);
  for(std::size_t k = 0; k < bottom.p.size(); ++k)
  {
    c.p.push_back(bottom.p[k]);
    c.n.push_back(-bottom.n[k]);
  }
  Point_index index(c.p);
  Patch_parameters pp;
  pp.radius = 3 * spacing;
  pp.lr_side = 6;
  pp.robust = false;
  Patch_builder builder{c.p, c.n, index, pp};
  Patch_builder::Workspace ws;
  for(const Vec3& q : std::vector<Vec3>{Vec3(0, 0, 0.), Vec3(0.1, -0.05, 0.), Vec3(-0.12, 0.1, -below)})
  {
    const std::size_t i = nearest(c, q);
    Local_frame frame;
    std::vector<Patch_point> samples;
    Height_field field;
    ASSERT_TRUE(builder.build(i, frame, samples, field, ws));
    ASSERT_GT(samples.size(), 20u);
    for(const Patch_point& sp : samples)
      ASSERT_LT(std::abs(sp.h), 0.5 * below) << "a sample of the other face, patch at " << q.transpose();
    for(std::size_t b = 0; b < field.height.size(); ++b)
      if(field.valid[b])
        EXPECT_LT(std::abs(field.height[b]), 1.5 * A);
  }
  // the top face sampled 12 times more sparsely: its own points cover under half of a patch's bins, and the
  // patch keeps the other face's rather than be refused
  Cloud sparse = height_field(
      0.3, 300, [=](double x, double) { return A * std::sin(2 * pi * x / lambda); }, 9);
  for(std::size_t k = 0; k < bottom.p.size(); ++k)
  {
    sparse.p.push_back(bottom.p[k]);
    sparse.n.push_back(-bottom.n[k]);
  }
  Point_index sparse_index(sparse.p);
  Patch_builder coarse{sparse.p, sparse.n, sparse_index, pp};
  std::size_t valid = 0, with_other_face = 0;
  for(std::size_t i = 0; i < 300; ++i)
  {
    if(sparse.p[i].cwiseAbs().maxCoeff() > 0.2)
      continue;
    Local_frame frame;
    std::vector<Patch_point> samples;
    Height_field field;
    if(!coarse.build(i, frame, samples, field, ws))
      continue;
    ++valid;
    with_other_face +=
        std::any_of(samples.begin(), samples.end(), [&](const Patch_point& sp) { return sp.h < -0.5 * below; });
  }
  EXPECT_GT(with_other_face, 0u) << valid << " valid patches";
}

TEST(Descriptor, TheFrameIsTheSurfaceUnderTheDetail)
{
  // a sinusoid of 4 spacings per period over the plane z = 0.1 x, patch radius 0.75 periods (the
  // pipeline's 3 spacings): the frame fitted over three patch radii is the plane, the one fitted over the
  // patch radius (the paper's) takes the crest's curvature A (2 pi / lambda)^2
  const double lambda = 0.08, A = 0.008, slope = 0.1;
  auto f = [=](double x, double) { return slope * x + A * std::sin(2 * pi * x / lambda); };
  const Cloud c = height_field(0.5, 10000, f, 3); // spacing 0.01
  Point_index index(c.p);
  const double crest = A * std::pow(2 * pi / lambda, 2);
  const Vec3 base_normal = Vec3(-slope, 0, 1).normalized();
  for(const bool paper : {false, true})
  {
    Patch_parameters pp;
    pp.radius = 0.75 * lambda;
    pp.lr_side = 5;
    pp.robust_frames = false;
    if(paper)
      pp.frame_radius = pp.radius;
    Patch_builder builder{c.p, c.n, index, pp};
    Patch_builder::Workspace ws;
    double k_max = 0, tilt_max = 0, height_err = 0;
    for(const double x : {0.25 * lambda, 0.75 * lambda, 0.4 * lambda, 1.1 * lambda})
    {
      const std::size_t i = nearest(c, Vec3(x, 0.05, f(x, 0.05)));
      Local_frame frame;
      std::vector<Patch_point> samples;
      Height_field field;
      ASSERT_TRUE(builder.build(i, frame, samples, field, ws));
      k_max = std::max({k_max, std::abs(frame.k1), std::abs(frame.k2)});
      tilt_max = std::max(tilt_max, std::acos(std::min(1., frame.n.dot(base_normal))));
      // the samples' heights are the detail itself: their heights over the plane z = slope x
      for(const Patch_point& p : samples)
      {
        const Vec3 w = from_patch_coordinates(frame, p.u, p.v, p.h);
        height_err = std::max(height_err, std::abs(p.h - (w.z() - slope * w.x()) / std::sqrt(1 + slope * slope)));
      }
    }
    std::printf("frames %s: largest |k| %.3g (crest %.3g), largest tilt %.3g rad, largest height error %.3g (A %.3g)\n",
                paper ? "over the patch radius" : "over three patch radii", k_max, crest, tilt_max, height_err, A);
    if(paper)
    { // the control: the paper's frame bends with the detail (measured: 0.18 crest, 5 A)
      EXPECT_GT(k_max, 0.1 * crest);
      EXPECT_GT(height_err, A);
    }
    else
    { // measured: 0.004 crest, 0.0035 rad, 0.1 A
      EXPECT_LT(k_max, 0.02 * crest);
      EXPECT_LT(tilt_max, 0.01);
      EXPECT_LT(height_err, 0.15 * A);
    }
  }
}

// ---------------------------------------------------------------------------------------------------
// Stage 3: similar patches on a periodic surface

namespace {
struct Sinusoid_scan
{
  double L, A, lambda;
  std::function<double(double, double)> f; ///< the height field z = f(x, y)
  Cloud c;
  Patch_set patches;
  std::unique_ptr<Point_index> index;
  Patch_parameters pp;
};

/// A scan of the height field `f` (of detail period `lambda` and amplitude `A`) over [-1, 1]^2, and its
/// patches of radius 0.75 lambda (patch width 1.5 periods, as in the paper's Table 2).
std::unique_ptr<Sinusoid_scan> height_field_scan(const std::function<double(double, double)>& f, std::size_t count,
                                                 double lambda, double A, int lr_side, double noise, unsigned seed)
{
  auto s = std::make_unique<Sinusoid_scan>();
  s->L = 1.;
  s->A = A;
  s->lambda = lambda;
  s->f = f;
  s->c = height_field(s->L, count, s->f, seed, noise);
  s->index.reset(new Point_index(s->c.p));
  s->pp.radius = 0.75 * lambda;
  s->pp.lr_side = lr_side;
  s->pp.robust = true;
  Progress progress(nullptr);
  build_patch_set(s->c.p, s->c.n, *s->index, s->pp, 2, progress, s->patches);
  return s;
}

std::unique_ptr<Sinusoid_scan> sinusoid_scan(std::size_t count, double lambda, double A, int lr_side, double noise,
                                             unsigned seed)
{
  return height_field_scan([=](double x, double) { return A * std::sin(2 * pi * x / lambda); }, count, lambda, A,
                           lr_side, noise, seed);
}

/// The same over a lattice of round bumps of period `lambda` (harmonics up to the 4th in each
/// direction), whose frames' principal directions are left to chance: similar patches differ by turns.
std::unique_ptr<Sinusoid_scan> bump_scan(std::size_t count, double lambda, double A, int lr_side, double noise,
                                         unsigned seed)
{
  return height_field_scan(
      [=](double x, double y) {
        return A * std::pow(0.5 + 0.5 * std::cos(2 * pi * x / lambda), 4) *
               std::pow(0.5 + 0.5 * std::cos(2 * pi * y / lambda), 4);
      },
      count, lambda, A, lr_side, noise, seed);
}
} // namespace

TEST(SimilaritySearch, SimilarPatchesLieWholePeriodsApart)
{
  const auto s = sinusoid_scan(12000, 0.25, 0.02, 6, 0., 7);
  const std::vector<const Patch_set*> sets{&s->patches};
  Descriptor_index index(sets);
  std::vector<Match> m;
  int queries = 0, far = 0, total = 0;
  double worst_phase = 0;
  for(std::size_t i = 0; i < s->c.p.size(); i += 97)
  {
    const Vec3& p = s->c.p[i];
    if(std::abs(p.x()) > 0.5 || std::abs(p.y()) > 0.5 || !s->patches.patch_valid[i])
      continue;
    index.query(0, static_cast<std::uint32_t>(i), std::numeric_limits<double>::infinity(), 10, m);
    ++queries;
    for(const Match& mm : m)
    {
      // a sine matches itself shifted by whole periods, or mirrored about a crest (x1 + x0 = lambda / 2
      // modulo lambda) when the frames' axes point opposite ways: the frame orientation decides which
      const double dx = s->c.p[mm.patch].x() - p.x();
      double shifted = dx / s->lambda, mirrored = (s->c.p[mm.patch].x() + p.x()) / s->lambda - 0.5;
      shifted -= std::round(shifted);
      mirrored -= std::round(mirrored);
      const double phase = std::min(std::abs(shifted), std::abs(mirrored));
      worst_phase = std::max(worst_phase, std::abs(phase));
      far += std::abs(dx) > 0.5 * s->lambda;
      ++total;
    }
  }
  ASSERT_GT(queries, 20);
  EXPECT_LT(worst_phase, 0.1) << "a similar patch is off by " << worst_phase << " period";
  EXPECT_GT(far, total / 2) << "most similar patches should come from other periods";
}

// Descriptors that are pure noise (a texture finer than the sampling) are alike in every projected
// axis: an exact search would visit most of the index for each query. It stops at its budget, says so,
// and still returns true neighbours, best first.
TEST(SimilaritySearch, NoiseDescriptorsStopAtTheBudgetWithNearMatches)
{
  const int n = 30000, side = 5, nb = side * side;
  Patch_set ps;
  ps.lr_grid.side = side;
  ps.lr_grid.bin_width = 0.01;
  ps.frames.resize(n);
  ps.patch_valid.assign(n, 1);
  ps.bin_valid.assign(std::size_t(n) * nb, 1);
  ps.heights.resize(std::size_t(n) * nb);
  std::mt19937 rng(21);
  std::normal_distribution<float> noise(0.f, 0.001f);
  for(float& h : ps.heights)
    h = noise(rng);
  const std::vector<const Patch_set*> sets{&ps};
  Descriptor_index index(sets);
  const std::size_t k = 16;
  int approximate = 0, queries = 0;
  double recall = 0;
  std::vector<Match> m;
  for(int i = 0; i < n; i += 1501)
  {
    // the radius of the 16th nearest, found exhaustively
    std::vector<double> d;
    for(int j = 0; j < n; ++j)
      if(j != i)
        d.push_back(std::min(similarity_distance(ps.descriptor(i), ps.descriptor_valid(i), ps.descriptor(j),
                                                 ps.descriptor_valid(j), nb, false),
                             similarity_distance(ps.descriptor(i), ps.descriptor_valid(i), ps.descriptor(j),
                                                 ps.descriptor_valid(j), nb, true)));
    std::sort(d.begin(), d.end());
    const double radius = d[k - 1] * (1. + 1e-6);
    const bool exact = index.query(0, static_cast<std::uint32_t>(i), radius, k, m);
    ++queries;
    ASSERT_FALSE(m.empty());
    for(std::size_t t = 0; t < m.size(); ++t)
    {
      EXPECT_LE(m[t].distance, radius * (1. + 1e-5));
      if(t > 0)
        EXPECT_GE(m[t].distance, m[t - 1].distance);
    }
    // every match is within the 16th exact distance, so the count is the recall of the true 16
    if(exact)
      EXPECT_EQ(m.size(), k);
    else
    {
      ++approximate;
      recall += double(m.size()) / double(k);
    }
  }
  ASSERT_GT(approximate, 0);
  recall /= approximate;
  std::printf("noise descriptors: %d of %d searches approximate, their recall %.2f\n", approximate, queries, recall);
  EXPECT_GE(approximate, queries / 3) << "noise should exhaust the budget";
  EXPECT_GT(recall, 0.4);
}

TEST(SimilaritySearch, RangeQueryAgreesWithExhaustiveSearch)
{
  const auto s = sinusoid_scan(4000, 0.3, 0.02, 5, 0.001, 8);
  const std::vector<const Patch_set*> sets{&s->patches};
  Descriptor_index index(sets);
  const int nb = s->patches.lr_grid.size();
  std::vector<Match> m;
  for(std::size_t i = 0; i < s->c.p.size(); i += 211)
  {
    if(!s->patches.patch_valid[i])
      continue;
    const double radius = 0.004;
    EXPECT_TRUE(index.query(0, static_cast<std::uint32_t>(i), radius, 1000, m)) << "within its budget: exact";
    // exhaustive: every patch (either orientation) within the radius, all bins valid in both
    std::size_t expected = 0;
    for(std::size_t j = 0; j < s->c.p.size(); ++j)
    {
      if(j == i || !s->patches.patch_valid[j])
        continue;
      const auto* a = s->patches.descriptor(i);
      const auto* b = s->patches.descriptor(j);
      const double d0 =
          similarity_distance(a, s->patches.descriptor_valid(i), b, s->patches.descriptor_valid(j), nb, false);
      const double d1 =
          similarity_distance(a, s->patches.descriptor_valid(i), b, s->patches.descriptor_valid(j), nb, true);
      const bool all_valid = s->patches.patch_valid[j] &&
                             std::count(s->patches.descriptor_valid(j), s->patches.descriptor_valid(j) + nb, 1) == nb &&
                             std::count(s->patches.descriptor_valid(i), s->patches.descriptor_valid(i) + nb, 1) == nb;
      if(all_valid && std::min(d0, d1) <= radius)
        ++expected;
    }
    EXPECT_GE(m.size(), expected) << "patch " << i;
    for(const Match& mm : m)
      EXPECT_LE(mm.distance, radius);
  }
}

// ---------------------------------------------------------------------------------------------------
// Stage 4: super-resolved heights on a sinusoid

namespace {
/// RMS error against the analytic residue of the fine heights of patches near the centre
struct Sr_errors
{
  double alone = 0, similar = 0, low_resolution = 0, residue = 0;
};

Sr_errors sr_errors(const Sinusoid_scan& s, int sr_side, std::size_t max_similar,
                    const Kernel_parameters& kp = Kernel_parameters())
{
  const std::vector<const Patch_set*> sets{&s.patches};
  Descriptor_index index(sets);
  auto f = [&](double x, double) { return s.A * std::sin(2 * pi * x / s.lambda); };
  const Grid_geometry g = sr_grid(s.pp.radius, sr_side);
  const Grid_geometry glr = s.patches.lr_grid;
  std::vector<Weighted_sample> scratch;
  Height_field_workspace ws;
  double e_alone = 0, e_sim = 0, e_lr = 0, res = 0;
  int n = 0;
  // the similarity radius of the default rule: the median distance to the 8th most similar patch
  std::vector<double> kth;
  std::vector<Match> m;
  for(std::size_t i = 0; i < s.c.p.size(); i += 53)
    if(s.patches.patch_valid[i])
    {
      index.query(0, static_cast<std::uint32_t>(i), std::numeric_limits<double>::infinity(), 8, m);
      if(m.size() == 8)
        kth.push_back(m.back().distance);
    }
  std::nth_element(kth.begin(), kth.begin() + kth.size() / 2, kth.end());
  const double r_sim = kth[kth.size() / 2];
  for(std::size_t i = 0; i < s.c.p.size(); i += 37)
  {
    const Vec3& p = s.c.p[i];
    if(std::abs(p.x()) > 0.5 || std::abs(p.y()) > 0.5 || !s.patches.patch_valid[i])
      continue;
    index.query(0, static_cast<std::uint32_t>(i), r_sim, max_similar, m);
    for(Match& mm : m)
    {
      mm.weight = static_cast<float>(similarity_weight(mm.distance, r_sim));
      register_descriptors(s.patches.descriptor(i), s.patches.descriptor_valid(i), s.patches.descriptor(mm.patch),
                           s.patches.descriptor_valid(mm.patch), glr, mm.flipped, mm);
    }
    std::vector<Match> none;
    Height_field alone, similar;
    synthesize_patch(sets, 0, static_cast<std::uint32_t>(i), none, {}, g, true, 0, 0, alone, scratch, ws, kp);
    synthesize_patch(sets, 0, static_cast<std::uint32_t>(i), m, {}, g, true, kp.length > 0 ? 0 : 2, glr.bin_width,
                     similar, scratch, ws, kp);
    Height_field lr;
    lr.grid = glr;
    lr.height.assign(s.patches.descriptor(i), s.patches.descriptor(i) + glr.size());
    lr.valid.assign(s.patches.descriptor_valid(i), s.patches.descriptor_valid(i) + glr.size());
    const Local_frame& frame = s.patches.frames[i];
    // bins inside the central half of the patch, valid in all three
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const double u = g.centre(a), v = g.centre(b);
        if(std::abs(u) > 0.5 * s.pp.radius || std::abs(v) > 0.5 * s.pp.radius)
          continue;
        const int k = a * g.side + b;
        double hl;
        if(!alone.valid[k] || !similar.valid[k] || !lr.interpolate(u, v, hl))
          continue;
        const double t = analytic_residue(frame, u, v, f);
        e_alone += std::pow(alone.height[k] - t, 2);
        e_sim += std::pow(similar.height[k] - t, 2);
        e_lr += std::pow(hl - t, 2);
        res += t * t;
        ++n;
      }
  }
  Sr_errors e;
  e.alone = std::sqrt(e_alone / n);
  e.similar = std::sqrt(e_sim / n);
  e.low_resolution = std::sqrt(e_lr / n);
  e.residue = std::sqrt(res / n);
  return e;
}
} // namespace

TEST(PatchSynthesis, SuperResolvedHeightsBeatTheLowResolutionOnes)
{
  const auto s = sinusoid_scan(6000, 0.25, 0.02, 6, 0., 11);
  const Sr_errors e = sr_errors(*s, 12, 16);
  std::printf("residue %.5f  low-res %.5f  alone %.5f  similar %.5f\n", e.residue, e.low_resolution, e.alone,
              e.similar);
  EXPECT_LT(e.similar, 0.8 * e.low_resolution);
  EXPECT_LT(e.similar, 0.5 * e.residue); // the detail is there, not flattened
}

// ---------------------------------------------------------------------------------------------------
// Stage 4b: the similar patches' samples merged into the fine fields

// The merge's patch radius: 6 spacings where the surface is flat enough, half its radius of curvature
// where that is less, never under the 3 spacings of the default run.
TEST(SimilarSamples, MergePatchRadiusIsSixSpacingsWhereTheCurvatureAllows)
{
  const double spacing = 0.034;
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, 0.), 6 * spacing);       // a plane
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, 1. / 0.6), 6 * spacing); // a sphere of radius 0.6
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, 1. / 0.32), 0.16);       // between
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, 1. / 0.2), 3 * spacing); // a tube of radius 0.2
  EXPECT_DOUBLE_EQ(merge_patch_radius(spacing, 1. / 0.01), 3 * spacing);
}

// The patches the merge refits (spread_patches()): every valid patch within the radius of a taken one,
// taken ones at least the radius apart, invalid ones never taken; on a jittered grid of unit spacing, at
// 1.5 spacings, about a quarter of the patches.
TEST(SimilarSamples, SpreadPatchesCoverTheSurfaceAtTheirSpacing)
{
  std::vector<Vec3> centres;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for(int a = 0; a < 40; ++a)
    for(int b = 0; b < 40; ++b)
      centres.push_back(Vec3(a + jitter(rng), b + jitter(rng), 0.1 * jitter(rng)));
  const Point_index index(centres);
  std::vector<std::uint8_t> valid(centres.size(), 1);
  for(std::size_t i = 0; i < centres.size(); i += 7)
    valid[i] = 0;
  const double radius = 1.5;
  const std::vector<std::uint8_t> taken = spread_patches(centres, index, valid, radius);
  std::size_t count = 0;
  for(std::size_t i = 0; i < centres.size(); ++i)
  {
    count += taken[i];
    if(!valid[i])
    {
      EXPECT_FALSE(taken[i]) << i;
      continue;
    }
    double nearest = std::numeric_limits<double>::infinity();
    for(std::size_t j = 0; j < centres.size(); ++j)
      if(taken[j])
      {
        const double d = (centres[j] - centres[i]).norm();
        if(taken[i] && j != i)
          EXPECT_GE(d, radius) << i << " " << j;
        nearest = std::min(nearest, d);
      }
    EXPECT_LE(nearest, radius) << i;
  }
  EXPECT_GT(count, centres.size() / 6);
  EXPECT_LT(count, centres.size() / 3);
}

// invariant_descriptor() does not see a turn or a mirror of the field, and sees a different field
TEST(SimilarSamples, InvariantDescriptorIgnoresTurnsAndMirrors)
{
  auto f = [](double u, double v) { return 0.1 * std::sin(7. * u + 3. * v) + 0.3 * u * v - 0.2 * u * u * u; };
  auto descriptor = [&](const std::function<double(double, double)>& h) {
    std::array<float, invariant_descriptor_size> d;
    EXPECT_TRUE(invariant_descriptor(
        [&](double u, double v, double& H) {
          H = h(u, v);
          return true;
        },
        1., d.data()));
    return d;
  };
  auto distance = [](const std::array<float, invariant_descriptor_size>& a,
                     const std::array<float, invariant_descriptor_size>& b) {
    double e = 0;
    for(int k = 0; k < invariant_descriptor_size; ++k)
      e += std::pow(double(a[k]) - double(b[k]), 2);
    return std::sqrt(e);
  };
  const auto d0 = descriptor(f);
  double norm = 0;
  for(float x : d0)
    norm += double(x) * x;
  norm = std::sqrt(norm);
  ASSERT_GT(norm, 0.05);
  for(double angle : {0.3, 1.1, 2.5})
  {
    const double c = std::cos(angle), s = std::sin(angle);
    const auto turned = descriptor([&](double u, double v) { return f(c * u - s * v, s * u + c * v); });
    const auto mirrored = descriptor([&](double u, double v) { return f(c * u - s * v, -(s * u + c * v)); });
    EXPECT_LT(distance(d0, turned), 0.01 * norm) << angle;
    EXPECT_LT(distance(d0, mirrored), 0.01 * norm) << angle;
  }
  const auto other = descriptor([&](double u, double v) { return f(u, v) + 0.05 * std::cos(5. * v); });
  EXPECT_GT(distance(d0, other), 0.1 * norm);
  // a field with a hole in a ring has no descriptor
  std::array<float, invariant_descriptor_size> d;
  EXPECT_FALSE(invariant_descriptor(
      [&](double u, double v, double& H) {
        H = f(u, v);
        return u < 0.5;
      },
      1., d.data()));
}

// best_orientation() finds the turn, the mirror and the half turn of a field, and the match lifts the
// similar patch's points where the query has the same height
TEST(SimilarSamples, BestOrientationRecoversTheTurnAndTheMirror)
{
  Grid_geometry lg;
  lg.side = 6;
  lg.bin_width = 0.3;
  const int nb = lg.size();
  auto f = [](double u, double v) { return 0.1 * std::sin(4. * u + 1.5 * v) + 0.2 * u * v * v + 0.05 * u; };
  std::vector<float> b(nb);
  std::vector<std::uint8_t> vb(nb, 1);
  for(int a = 0; a < lg.side; ++a)
    for(int c = 0; c < lg.side; ++c)
      b[a * lg.side + c] = static_cast<float>(f(lg.centre(a), lg.centre(c)));
  for(int o : {0, 3, 5, 9, 14})
    for(bool half_turn : {false, true})
    {
      // the query is the similar field seen through g_o (and the half turn), 0.7 higher
      const std::array<double, 4> g = orientation_map(o);
      auto query = [&](double u, double v, double& H) {
        // g is orthonormal: its inverse is its transpose
        double x = g[0] * u + g[1] * v, y = g[2] * u + g[3] * v;
        if(half_turn)
        {
          x = -x;
          y = -y;
        }
        H = f(x, y) + 0.7;
        return true;
      };
      std::vector<float> values;
      std::vector<std::uint8_t> valid;
      oriented_readings(query, lg, values, valid);
      int found = -1;
      bool flipped = false;
      double variance = -1;
      ASSERT_TRUE(best_orientation(values, valid, b.data(), vb.data(), nb, found, flipped, variance));
      EXPECT_EQ(found, o);
      EXPECT_EQ(flipped, half_turn);
      EXPECT_LT(variance, 1e-12);
      Oriented_match m;
      m.flipped = flipped;
      m.g = orientation_map(found);
      m.dh = 0.7;
      for(double u : {-0.4, 0.1, 0.5})
        for(double v : {-0.3, 0.2})
        {
          double lu, lv, su, sv, H;
          m.lift(u, v, lu, lv);
          query(lu, lv, H);
          EXPECT_NEAR(H, f(u, v) + m.dh, 1e-12);
          m.du = 0.01;
          m.dv = -0.02;
          m.lift(u, v, lu, lv);
          m.unlift(lu, lv, su, sv);
          EXPECT_NEAR(su, u, 1e-12);
          EXPECT_NEAR(sv, v, 1e-12);
          m.du = m.dv = 0;
        }
    }
}

namespace {
/// Two patches' samples of the field `f` (the query's, patch 0) and of a copy of it seen through `truth`
/// and 0.2 lower (patch 1), `count` each, uniform over the square of half-width 1.1, with Gaussian noise
/// `noise`; with `look_alike`, a third patch: the same waves at another phase, seen the same way.
template <typename F>
Patch_set registration_patches(const F& f, const Oriented_match& truth, std::size_t count, double noise,
                               bool look_alike, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> at(-1.1, 1.1);
  std::normal_distribution<double> gauss(0., noise);
  Patch_set ps;
  ps.sample_offset.push_back(0);
  for(int patch = 0; patch < (look_alike ? 3 : 2); ++patch)
  {
    for(std::size_t k = 0; k < count; ++k)
    {
      const double u = at(rng), v = at(rng);
      double lu = u, lv = v;
      if(patch > 0)
        truth.lift(u, v, lu, lv);
      const double h = f(lu, lv, patch == 2 ? 1. : 0.) - (patch > 0 ? 0.2 : 0.) + gauss(rng);
      ps.samples.push_back(Patch_point{float(u), float(v), float(h)});
    }
    ps.sample_offset.push_back(ps.samples.size());
  }
  ps.patch_valid.assign(ps.sample_offset.size() - 1, 1);
  return ps;
}

/// The fine fields of those patches on a 21-bin grid of half-width 1: the exact field `f` seen through
/// each patch's coordinates, or (`fitted`) the kernel field of its samples
template <typename F>
Super_resolved_surface registration_fields(const Patch_set& ps, const F& f, const Oriented_match& truth, bool fitted,
                                           double length)
{
  Super_resolved_surface surface;
  surface.grid = sr_grid(1.0, 21);
  const Grid_geometry& g = surface.grid;
  const int nsr = g.size();
  const std::size_t n = ps.sample_offset.size() - 1;
  surface.heights.assign(n * nsr, 0.f);
  surface.bin_valid.assign(n * nsr, 1);
  surface.patch_valid.assign(n, 1);
  for(std::size_t i = 0; i < n; ++i)
  {
    if(fitted)
    {
      std::vector<Weighted_sample> own;
      for(std::size_t k = ps.sample_offset[i]; k < ps.sample_offset[i + 1]; ++k)
        own.push_back(Weighted_sample{ps.samples[k].u, ps.samples[k].v, ps.samples[k].h, 1.f});
      Kernel_parameters kp;
      kp.length = length;
      kp.nugget = 1e-3;
      kp.anisotropic = kp.waves = false;
      Height_field field;
      Height_field_workspace ws;
      kernel_field(own, own.size(), g, kp, false, field, ws);
      std::copy(field.height.begin(), field.height.end(), surface.heights.begin() + i * nsr);
      std::copy(field.valid.begin(), field.valid.end(), surface.bin_valid.begin() + i * nsr);
      continue;
    }
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const double u = g.centre(a), v = g.centre(b);
        double lu = u, lv = v;
        if(i > 0)
          truth.lift(u, v, lu, lv);
        surface.heights[i * nsr + a * g.side + b] =
            static_cast<float>(f(lu, lv, i == 2 ? 1. : 0.) - (i > 0 ? 0.2 : 0.));
      }
  }
  return surface;
}

/// What the merge's registration compared until session 27 (with pattern_search_registration()): the
/// query's fine field against the similar patch's, bin by bin over the disc of radius `radius` (every
/// bin), the height offset free.
double field_difference(const Super_resolved_surface& surface, double radius, Oriented_match& m)
{
  const Grid_geometry& g = surface.grid;
  double sum = 0, sum2 = 0;
  std::size_t count = 0;
  for(int a = 0; a < g.side; ++a)
    for(int b = 0; b < g.side; ++b)
    {
      const double u = g.centre(a), v = g.centre(b);
      double su, sv, H;
      m.unlift(u, v, su, sv);
      if(u * u + v * v > radius * radius || !surface.interpolate(m.patch, su, sv, H))
        continue;
      const double d = surface.heights[a * g.side + b] - H;
      sum += d;
      sum2 += d * d;
      ++count;
    }
  if(count < 10)
    return std::numeric_limits<double>::infinity();
  m.dh = sum / double(count);
  return std::max(0., sum2 / double(count) - m.dh * m.dh);
}

double bumps(double u, double v, double phase)
{
  return 0.1 * std::sin(5 * u + 2 * v + phase) * std::cos(3 * v - u) + 0.03 * u * v;
}

Oriented_match registration_truth()
{
  Oriented_match truth;
  const double t = 0.1;
  truth.g = {std::cos(t), -std::sin(t), std::sin(t), std::cos(t)};
  truth.du = 0.04;
  truth.dv = -0.03;
  return truth;
}
} // namespace

// The merge ranks its candidates by their difference from the query after registration
// (refine_on_fine_fields(): the similar patch's samples against the query's fine field, the query's
// samples against the similar patch's): a copy of the query, turned by 0.1 radians, shifted and lowered,
// is registered from the identity (the turn and the shift recovered, the difference down to the bicubic
// reading's error between the bins: 1.2e-7) and ranked before a look-alike (the same waves at another
// phase, which a shift nearly absorbs: 5.9e-6) whose best registration leaves a difference 20 times larger
// at least.
TEST(SimilarSamples, RegistrationRanksACopyBeforeALookAlike)
{
  const Oriented_match truth = registration_truth();
  const Patch_set ps = registration_patches(bumps, truth, 400, 0., true, 5);
  const Super_resolved_surface surface = registration_fields(ps, bumps, truth, false, 0.);
  double variance = 0;
  for(const Patch_point& s : ps.samples)
    variance += double(s.h) * s.h / double(ps.samples.size());
  Oriented_match copy, look;
  copy.patch = 1;
  look.patch = 2;
  const double d_copy = refine_on_fine_fields(ps, surface, 0, 0.9, 0.1, copy);
  const double d_look = refine_on_fine_fields(ps, surface, 0, 0.9, 0.1, look);
  std::printf("copy: difference %.3g; look-alike %.3g; variance %.3g; turn %.4f, shift (%.4f, %.4f), offset %.4f\n",
              d_copy, d_look, variance, std::atan2(copy.g[2], copy.g[0]), copy.du, copy.dv, copy.dh);
  EXPECT_LT(d_copy, 1e-5 * variance);
  EXPECT_GT(d_look, 20. * d_copy);
  EXPECT_NEAR(std::atan2(copy.g[2], copy.g[0]), 0.1, 0.003);
  EXPECT_NEAR(copy.du, truth.du, 0.003);
  EXPECT_NEAR(copy.dv, truth.dv, 0.003);
  EXPECT_NEAR(copy.dh, 0.2, 0.002);
}

// Registration onto estimates, not the truth: when the fine fields are the kernel fits of sparse, noisy
// samples (about 3 per period of the detail, as a bumpy sphere at 3 spacings per period), they err most
// between the samples, and two fields compared bin by bin add both errors. Comparing each patch's samples
// with the other's field registers a copy more finely: the turn's and the shift's errors over 20 copies
// are under 0.75 of those of the field-to-field registration the merge used before. Measured in the
// pipeline (bumpy sphere, 4,000 points, 4x, merged): 0.000938 -> 0.00073 at 3 spacings per period and
// 0.01% noise, 0.00278 -> 0.00253 at 0.1% (doc/results.md, session 27).
TEST(SimilarSamples, RegistrationOfSamplesOnFieldsBeatsFieldsOnFields)
{
  const Oriented_match truth = registration_truth();
  double e_samples = 0, e_fields = 0;
  for(unsigned seed = 0; seed < 20; ++seed)
  {
    const Patch_set ps = registration_patches(bumps, truth, 50, 0.01, false, 100 + seed);
    const Super_resolved_surface surface = registration_fields(ps, bumps, truth, true, 0.17);
    Oriented_match by_samples, by_fields;
    by_samples.patch = by_fields.patch = 1;
    refine_on_fine_fields(ps, surface, 0, 0.9, 0.1, by_samples);
    pattern_search_registration(by_fields, 0.1, 0.5, 0.003,
                                [&](Oriented_match& t, double) { return field_difference(surface, 0.9, t); });
    auto error = [&](const Oriented_match& m) {
      // the displacement of a point at distance 0.5 from the centre, worst of the turn and the shift
      const double turn = std::atan2(m.g[2], m.g[0]) - 0.1;
      return std::pow(0.5 * turn, 2) + std::pow(m.du - truth.du, 2) + std::pow(m.dv - truth.dv, 2);
    };
    e_samples += error(by_samples);
    e_fields += error(by_fields);
  }
  e_samples = std::sqrt(e_samples / 20);
  e_fields = std::sqrt(e_fields / 20);
  std::printf("registration error (RMS over 20 copies): samples on fields %.4f, fields on fields %.4f\n", e_samples,
              e_fields);
  EXPECT_LT(e_samples, 0.75 * e_fields);
}

// Registered onto estimates, not the truth: the query's and the copy's fine fields are kernel fits of their
// own sparse, noisy samples (50 each, noise a tenth of the detail's amplitude), and the copy starts where
// the low-resolution comparison leaves it (the identity, 0.1 radian and 0.05 off). The registration
// (refine_on_fine_fields()) brings the copy's lifted samples nearer the query's true surface: the squared
// height error they carry beyond their noise (the exact registration's error) falls by more than half
// (measured 0.0195 unregistered, 0.0143 registered, 0.0104 exact: 0.35 of the excess). Not to the noise:
// the turn is recovered to 0.05 radian and the shift to 0.03 only, the estimated fields' errors between
// their samples being of the size of what a finer registration would correct (doc/algorithm.md).
TEST(SimilarSamples, RegistrationOntoEstimatedFieldsReducesTheLiftedHeightError)
{
  const Oriented_match truth = registration_truth();
  const double noise = 0.01;
  double e_start = 0, e_registered = 0, e_exact = 0;
  std::size_t count = 0;
  for(unsigned seed = 0; seed < 20; ++seed)
  {
    const Patch_set ps = registration_patches(bumps, truth, 50, noise, false, 200 + seed);
    const Super_resolved_surface surface = registration_fields(ps, bumps, truth, true, 0.17);
    // the height error of the copy's samples lifted by `m`, against the query's true surface
    auto lifted_error = [&](const Oriented_match& m, double& sum) {
      std::size_t c = 0;
      for(std::size_t k = ps.sample_offset[1]; k < ps.sample_offset[2]; ++k)
      {
        double lu, lv;
        m.lift(ps.samples[k].u, ps.samples[k].v, lu, lv);
        if(lu * lu + lv * lv > 0.81)
          continue;
        sum += std::pow(ps.samples[k].h + m.dh - bumps(lu, lv, 0.), 2);
        ++c;
      }
      return c;
    };
    Oriented_match start, exact = truth;
    start.patch = exact.patch = 1;
    registered_sample_difference(ps, surface, 0, 0.9, start); // the height offset at the start
    exact.dh = 0.2;
    Oriented_match registered = start;
    ASSERT_TRUE(std::isfinite(refine_on_fine_fields(ps, surface, 0, 0.9, 0.1, registered)));
    count += lifted_error(start, e_start);
    lifted_error(registered, e_registered);
    lifted_error(exact, e_exact);
  }
  e_start = std::sqrt(e_start / double(count));
  e_registered = std::sqrt(e_registered / double(count));
  e_exact = std::sqrt(e_exact / double(count));
  std::printf("lifted samples' height error (RMS, 20 copies): unregistered %.5f, registered onto the estimated "
              "fields %.5f, exact registration %.5f\n",
              e_start, e_registered, e_exact);
  const double excess_start = e_start * e_start - e_exact * e_exact,
               excess_registered = e_registered * e_registered - e_exact * e_exact;
  EXPECT_GT(excess_start, e_exact * e_exact); // the start is off by more than the noise
  EXPECT_LT(excess_registered, 0.5 * excess_start);
}

// Before the 16 are kept, the candidates that the low-resolution comparison finds are ranked again by
// the query's own samples against their fields in the orientation it chose (keep_best_candidates(),
// query_sample_difference()): on 7x7 readings of sparse, noisy fields (50 samples, about 3 per period of
// the detail) the comparison ranks a look-alike (the same waves at another phase) before a copy turned by
// 0.1 radian in 4 of 20 cases, the query's samples never, and no worse than both patches' samples
// against each other's fields (registered_sample_difference(), the registration's cost). Measured in the
// pipeline (bumpy sphere, 4,000 points, 3 spacings per period, 0.1% noise, 4x, merged): ranked by the
// low-resolution comparison 0.00253, by both patches' samples (1024 candidates) 0.00208, by the query's
// samples (2048) 0.00187 (doc/results.md, sessions 28 and 29).
TEST(SimilarSamples, CandidatesRankedAgainBySamplesKeepTheCopies)
{
  const Oriented_match truth = registration_truth();
  int low_first = 0, ranked_first = 0, both_first = 0;
  for(unsigned seed = 0; seed < 20; ++seed)
  {
    Patch_set ps = registration_patches(bumps, truth, 50, 0.01, true, 200 + seed);
    ps.lr_grid.side = 7;
    ps.lr_grid.bin_width = 2. / 7.;
    const Super_resolved_surface surface = registration_fields(ps, bumps, truth, true, 0.17);
    const Grid_geometry& lg = ps.lr_grid;
    const int nb = lg.size();
    // each field read at the low-resolution centres: orientation 0 of its oriented readings
    std::vector<float> values, coarse;
    std::vector<std::uint8_t> valid, coarse_valid;
    for(int j = 2; j >= 0; --j)
    {
      oriented_readings([&](double u, double v, double& H) { return surface.interpolate(j, u, v, H); }, lg, values,
                        valid);
      coarse.insert(coarse.begin(), values.begin(), values.begin() + nb);
      coarse_valid.insert(coarse_valid.begin(), valid.begin(), valid.begin() + nb);
    }
    std::vector<Oriented_match> found;
    for(std::uint32_t j = 1; j < 3; ++j)
    {
      Oriented_match m;
      m.patch = j;
      double variance = 0;
      if(best_orientation(values, valid, coarse.data() + j * nb, coarse_valid.data() + j * nb, nb, m.orientation,
                          m.flipped, variance))
        m.distance = std::sqrt(variance);
      else
        m.distance = 1e30;
      m.g = orientation_map(m.orientation);
      found.push_back(m);
    }
    std::vector<Oriented_match> low = found, ranked = found;
    keep_best_candidates(ps, surface, 0, 0.9, 0, 1, low);
    keep_best_candidates(ps, surface, 0, 0.9, 2, 1, ranked);
    ASSERT_EQ(low.size(), 1u);
    ASSERT_EQ(ranked.size(), 1u);
    low_first += low[0].patch == 1;
    ranked_first += ranked[0].patch == 1;
    // both patches' samples, in the same orientations, unshifted
    double both[2];
    for(int j = 0; j < 2; ++j)
    {
      Oriented_match m = found[j];
      m.du = m.dv = 0;
      both[j] = registered_sample_difference(ps, surface, 0, 0.9, m);
    }
    both_first += both[0] < both[1];
  }
  std::printf("the copy ranked first in 20 cases: by the low-resolution comparison %d, by the query's samples %d, "
              "by both patches' samples %d\n",
              low_first, ranked_first, both_first);
  EXPECT_LE(low_first, 17);
  EXPECT_GE(ranked_first, 19);
  EXPECT_GE(ranked_first, both_first);
}

// The ranking's comparison reads the query's samples only: a candidate's own samples do not change it,
// the query's do; the variance, not the mean (a height offset is free); fewer than 10 samples in the
// radius is no comparison.
TEST(SimilarSamples, QuerySampleDifferenceReadsTheQuerySamplesAgainstTheCandidateField)
{
  const Oriented_match truth = registration_truth();
  Patch_set ps = registration_patches(bumps, truth, 50, 0.01, true, 7);
  const Super_resolved_surface surface = registration_fields(ps, bumps, truth, true, 0.17);
  Oriented_match m = truth;
  m.patch = 1;
  const double d = query_sample_difference(ps, surface, 0, 0.9, m);
  ASSERT_TRUE(std::isfinite(d));
  // the copy's field at the true registration: the query's samples differ by their noise (0.01) and the
  // copy's field's error between its own samples (0.0255 in all), not by the detail (amplitude 0.1)
  EXPECT_LT(std::sqrt(d), 0.03);
  // a height offset on every query sample changes the mean only
  Patch_set raised = ps;
  for(std::size_t k = raised.sample_offset[0]; k < raised.sample_offset[1]; ++k)
    raised.samples[k].h += 0.25f;
  Oriented_match r = truth;
  r.patch = 1;
  const double dr = query_sample_difference(raised, surface, 0, 0.9, r);
  EXPECT_NEAR(dr, d, 1e-6);
  EXPECT_NEAR(r.dh, m.dh + 0.25, 1e-5);
  // the candidate's samples are not read
  Patch_set moved = ps;
  for(std::size_t k = moved.sample_offset[1]; k < moved.sample_offset[2]; ++k)
    moved.samples[k].h += 1.f;
  Oriented_match c = truth;
  c.patch = 1;
  EXPECT_EQ(query_sample_difference(moved, surface, 0, 0.9, c), d);
  // the look-alike (patch 2) at the copy's registration: 3.4 times the variance
  Oriented_match w = truth;
  w.patch = 2;
  EXPECT_GT(query_sample_difference(ps, surface, 0, 0.9, w), 2. * d);
  // a radius holding fewer than 10 of the query's samples
  Oriented_match t = truth;
  t.patch = 1;
  EXPECT_FALSE(std::isfinite(query_sample_difference(ps, surface, 0, 0.05, t)));
}

// The comparisons that stop early (a registration's trial, a candidate's ranking) stop only where the
// finished sums would exceed the bound: Difference_sums::above() never fires on differences whose
// variance is within it, and fires early on ones far above it.
TEST(SimilarSamples, DifferenceSumsStopOnlyWhereTheVarianceSurelyExceedsTheBound)
{
  std::mt19937 rng(9);
  std::normal_distribution<double> G(0, 1);
  int early = 0;
  for(int trial = 0; trial < 400; ++trial)
  {
    const std::size_t n = 20 + rng() % 200;
    const double offset = 0.5 * G(rng), scale = std::exp(G(rng) - 4.);
    std::vector<double> d(n);
    for(double& x : d)
      x = offset + scale * G(rng);
    Difference_sums all;
    for(double x : d)
      all.add(x);
    double mean = 0;
    const double variance = all.variance(1, mean);
    const double bound = variance * std::exp(1.5 * G(rng));
    Difference_sums part;
    std::size_t stopped = n;
    for(std::size_t k = 0; k < n && stopped == n; ++k)
    {
      part.add(d[k]);
      if(part.above(bound, n))
        stopped = k;
    }
    if(stopped < n)
    {
      EXPECT_GT(variance, bound) << trial;
      early += stopped < n / 2;
    }
    EXPECT_FALSE(part.above(std::numeric_limits<double>::infinity(), n));
  }
  EXPECT_GT(early, 40);
}

// The bounded comparisons give the unbounded ones' results: registered_sample_difference() below its
// bound is the same value and offset, above it infinite or above it; the registration's pattern search
// with bounds ends where the one without them does, to the bit; best_orientation()'s branch-free sums are
// those of a loop over the bins valid in both.
TEST(SimilarSamples, BoundedComparisonsGiveTheUnboundedResults)
{
  const Oriented_match truth = registration_truth();
  const Patch_set ps = registration_patches(bumps, truth, 50, 0.01, true, 7);
  const Super_resolved_surface surface = registration_fields(ps, bumps, truth, true, 0.17);
  for(std::uint32_t j : {1u, 2u})
  {
    Oriented_match m = truth;
    m.patch = j;
    Oriented_match a = m;
    const double d = registered_sample_difference(ps, surface, 0, 0.9, a);
    ASSERT_TRUE(std::isfinite(d));
    for(double f : {0.3, 0.9, 0.999, 1.001, 1.5, 4.})
    {
      Oriented_match b = m;
      const double e = registered_sample_difference(ps, surface, 0, 0.9, b, f * d);
      if(f > 1)
      {
        EXPECT_EQ(e, d);
        EXPECT_EQ(b.dh, a.dh);
      }
      else
        EXPECT_TRUE(e == d || e > f * d) << f;
      Oriented_match q = m, r = m;
      const double x = query_sample_difference(ps, surface, 0, 0.9, q);
      const double y = query_sample_difference(ps, surface, 0, 0.9, r, f * x, samples_within(ps, 0, 0.9));
      EXPECT_TRUE(y == x || (f < 1 && y > f * x)) << f;
    }
    Oriented_match bounded = m, unbounded = m;
    bounded.du = unbounded.du = truth.du + 0.05;
    const double db = refine_on_fine_fields(ps, surface, 0, 0.9, 0.1, bounded);
    const double du = pattern_search_registration(unbounded, 0.1, 0.5, 0.003, [&](Oriented_match& t, double) {
      return registered_sample_difference(ps, surface, 0, 0.9, t);
    });
    EXPECT_EQ(db, du);
    EXPECT_EQ(bounded.g, unbounded.g);
    EXPECT_EQ(bounded.du, unbounded.du);
    EXPECT_EQ(bounded.dv, unbounded.dv);
    EXPECT_EQ(bounded.dh, unbounded.dh);
  }
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> U(-1, 1);
  const int nb = 49;
  for(int trial = 0; trial < 50; ++trial)
  {
    std::vector<float> values(16 * nb), b(nb);
    std::vector<std::uint8_t> valid(16 * nb), vb(nb);
    for(int k = 0; k < 16 * nb; ++k)
    {
      values[k] = U(rng);
      valid[k] = rng() % 5 != 0;
    }
    for(int k = 0; k < nb; ++k)
    {
      b[k] = U(rng);
      vb[k] = rng() % 4 != 0;
    }
    double best = std::numeric_limits<double>::infinity();
    int best_o = -1;
    bool best_f = false;
    for(int o = 0; o < 16; ++o)
      for(int f = 0; f < 2; ++f)
      {
        double sum = 0, sum2 = 0;
        int count = 0;
        for(int k = 0; k < nb; ++k)
        {
          const int kb = f ? nb - 1 - k : k;
          if(valid[o * nb + k] && vb[kb])
          {
            const double x = double(values[o * nb + k]) - double(b[kb]);
            sum += x;
            sum2 += x * x;
            ++count;
          }
        }
        if(2 * count < nb || count == 0)
          continue;
        const double mean = sum / count, v = std::max(0., sum2 / count - mean * mean);
        if(v < best)
        {
          best = v;
          best_o = o;
          best_f = f == 1;
        }
      }
    int o = -1;
    bool flipped = false;
    double variance = 0;
    ASSERT_EQ(best_orientation(values, valid, b.data(), vb.data(), nb, o, flipped, variance), std::isfinite(best));
    if(std::isfinite(best))
    {
      EXPECT_EQ(variance, best);
      EXPECT_EQ(o, best_o);
      EXPECT_EQ(flipped, best_f);
    }
  }
}

namespace {
/// The fine fields of the sinusoid scan's patches, each the kernel field of its own samples (stage 4
/// without similar patches), and their RMS error against the analytic residue in the central half of
/// the patches near the scan's centre.
struct Own_fields
{
  Super_resolved_surface surface;
  Kernel_parameters kp;
};

/// Patch i's fine field from its own samples alone (kernel `kp`), written into `surface`; false if no
/// bin is valid.
bool fit_own_field(const Sinusoid_scan& s, std::size_t i, const Kernel_parameters& kp, Super_resolved_surface& surface)
{
  std::vector<Weighted_sample> own;
  for(std::size_t k = s.patches.sample_offset[i]; k < s.patches.sample_offset[i + 1]; ++k)
    own.push_back(Weighted_sample{s.patches.samples[k].u, s.patches.samples[k].v, s.patches.samples[k].h, 1.f});
  Height_field f;
  Height_field_workspace ws;
  kernel_field(own, own.size(), surface.grid, kp, true, f, ws);
  if(f.number_of_valid_bins() == 0)
    return false;
  const int nsr = surface.grid.size();
  std::copy(f.height.begin(), f.height.end(), surface.heights.begin() + i * nsr);
  std::copy(f.valid.begin(), f.valid.end(), surface.bin_valid.begin() + i * nsr);
  return true;
}

/// the patches fine_field_error() measures where they have a field (is_measured())
bool is_measured_patch(const Sinusoid_scan& s, std::size_t i)
{
  const Vec3& p = s.c.p[i];
  return i % 19 == 0 && std::abs(p.x()) <= 0.5 && std::abs(p.y()) <= 0.5;
}

/// Every patch's fine field from its own samples, with the kernel choose_kernel() chooses, or `given`;
/// with `measured_only`, only those that fine_field_error() measures.
std::unique_ptr<Own_fields> own_fields(const Sinusoid_scan& s, int sr_side, const Kernel_parameters* given = nullptr,
                                       bool measured_only = false)
{
  auto o = std::make_unique<Own_fields>();
  const double spacing = std::sqrt(4. * s.L * s.L / double(s.c.p.size()));
  o->kp = given ? *given : choose_kernel(s.patches, s.pp.radius, spacing, 150);
  Super_resolved_surface& surface = o->surface;
  surface.patches = &s.patches;
  surface.centres = s.index.get();
  surface.grid = sr_grid(s.pp.radius, sr_side);
  surface.sigma = proximity_scale(s.patches.lr_grid.bin_width);
  const std::size_t n = s.patches.size();
  const int nsr = surface.grid.size();
  surface.heights.assign(n * nsr, 0.f);
  surface.bin_valid.assign(n * nsr, 0);
  surface.patch_valid.assign(n, 0);
  for(std::size_t i = 0; i < n; ++i)
    if(s.patches.patch_valid[i] && (!measured_only || is_measured_patch(s, i)))
      surface.patch_valid[i] = fit_own_field(s, i, o->kp, surface);
  return o;
}

/// the patches fine_field_error() measures
bool is_measured(const Sinusoid_scan& s, const Super_resolved_surface& surface, std::size_t i)
{
  return is_measured_patch(s, i) && surface.patch_valid[i];
}

double fine_field_error(const Sinusoid_scan& s, const Super_resolved_surface& surface)
{
  const std::function<double(double, double)>& f = s.f;
  const Grid_geometry& g = surface.grid;
  double e = 0;
  std::size_t n = 0;
  for(std::size_t i = 0; i < s.c.p.size(); ++i)
  {
    if(!is_measured(s, surface, i))
      continue;
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const double u = g.centre(a), v = g.centre(b);
        const int k = a * g.side + b;
        if(std::abs(u) > 0.5 * s.pp.radius || std::abs(v) > 0.5 * s.pp.radius || !surface.bin_valid[i * g.size() + k])
          continue;
        e += std::pow(surface.heights[i * g.size() + k] - analytic_residue(s.patches.frames[i], u, v, f), 2);
        ++n;
      }
  }
  EXPECT_GT(n, 1000u);
  return std::sqrt(e / double(n));
}
} // namespace

// The kernel's length and nugget are chosen by leave-one-out over grids that reach past what a surface
// without detail took when they stopped at 2 spacings: on a gentle wave (a period of 5 patch radii,
// nothing but the shape over the quadric frames; noise 0.05% and 0.2% of the side) the chosen kernel is
// longer than the old grid's end (2 spacings, nugget 10) and its fine fields are more accurate than
// those of the most accurate kernel of the old grids, chosen by the truth (measured 4 spacings: 0.000155
// against 0.000218, 0.00052 against 0.00076). On a 4,000-point untextured torus the old end was chosen
// at every noise (doc/results.md, session 38). Fails if the grids are cut back to it.
TEST(PatchSynthesis, ChosenKernelIsLongerThanTheOldGridsEndOnAnUntexturedNoisySurface)
{
  for(double noise : {0.0005, 0.002}) // 0.05% and 0.2% of the side
  {
    const auto s =
        height_field_scan([](double x, double y) { return 0.05 * std::sin(2 * pi * x) * std::cos(2 * pi * y / 1.5); },
                          2500, 0.25, 0.01, 5, noise, 11);
    const auto chosen = own_fields(*s, 13, nullptr, true);
    const double spacing = std::sqrt(4. * s->L * s->L / double(s->c.p.size()));
    // the most accurate kernel of the old grids, by the truth
    double e_old = std::numeric_limits<double>::infinity();
    for(double length : {0.5, 0.7, 1.0, 1.4, 2.0})
      for(double nugget : {1e-4, 1e-3, 1e-2, 1e-1, 1., 10.})
      {
        Kernel_parameters kp = chosen->kp;
        kp.length = length * spacing;
        kp.nugget = nugget;
        e_old = std::min(e_old, fine_field_error(*s, own_fields(*s, 13, &kp, true)->surface));
      }
    const double e_chosen = fine_field_error(*s, chosen->surface);
    std::printf(
        "noise %g: kernel chosen: length %.2f spacings, nugget %g; field error %.6f, the old grids' best %.6f\n", noise,
        chosen->kp.length / spacing, chosen->kp.nugget, e_chosen, e_old);
    EXPECT_GT(chosen->kp.length, 2.1 * spacing);
    EXPECT_LT(e_chosen, 0.85 * e_old);
  }
}

// The kernel is chosen by the probed patches that are height fields of their frame (is_height_field_of_frame():
// no sample within the patch radius more than 1.5 spacings off the frame), so that those which are not
// (CGAL's elephant.off: legs, trunk and tail 2 to 3 spacings thick, the surface turning away within the
// patch) do not choose it for the others. A sinusoid with a row of narrow spikes, 4 spacings high, beyond
// the measured square: the kernel chosen on it gives the measured patches' fine fields the accuracy of the
// kernel chosen without the spikes. With every probe, as until session 44, the choice was the spikes':
// 1.4 spacings and a nugget of 0.01 instead of 2.8 and 0.001, a field error of 0.000528 against 0.000334.
TEST(PatchSynthesis, PatchesThatAreNoHeightFieldDoNotChooseTheKernel)
{
  const double lambda = 0.25, A = 0.02, spacing = 0.04; // 2,500 points over [-1, 1]^2
  const auto sinusoid = [=](double x, double) { return A * std::sin(2 * pi * x / lambda); };
  const auto spiked = [=](double x, double y) {
    double z = sinusoid(x, y);
    for(double cy = -0.9; cy < 1.; cy += 0.45)
      z += 4 * spacing * std::exp(-(std::pow(x - 0.85, 2) + std::pow(y - cy, 2)) / (2 * spacing * spacing));
    return z;
  };
  const auto plain = height_field_scan(sinusoid, 2500, lambda, A, 5, 0.001, 11);
  const auto spikes = height_field_scan(spiked, 2500, lambda, A, 5, 0.001, 11);
  const Kernel_parameters without_spikes = choose_kernel(plain->patches, plain->pp.radius, spacing, 150);
  const auto chosen = own_fields(*spikes, 13, nullptr, true);
  const double e_chosen = fine_field_error(*spikes, chosen->surface);
  const double e_without = fine_field_error(*spikes, own_fields(*spikes, 13, &without_spikes, true)->surface);
  std::printf("kernel chosen with the spikes: %.2f spacings, nugget %g (without: %.2f, %g); field error %.6f "
              "against %.6f\n",
              chosen->kp.length / spacing, chosen->kp.nugget, without_spikes.length / spacing, without_spikes.nugget,
              e_chosen, e_without);
  EXPECT_LT(e_chosen, 1.05 * e_without);
  // the criterion itself: a sample beyond the radius or within 1.5 spacings does not count
  const double r = 0.2;
  EXPECT_TRUE(is_height_field_of_frame({{0.f, 0.f, 0.f, 1.f}, {0.1f, 0.1f, 0.05f, 1.f}}, r, spacing));
  EXPECT_TRUE(is_height_field_of_frame({{0.f, 0.f, 0.f, 1.f}, {0.2f, 0.05f, -0.1f, 1.f}}, r, spacing));
  EXPECT_FALSE(is_height_field_of_frame({{0.f, 0.f, 0.f, 1.f}, {0.1f, 0.1f, -0.065f, 1.f}}, r, spacing));
  EXPECT_TRUE(is_height_field_of_frame({}, r, spacing));
}

// A crease (two planes meeting at a right angle, seen from their bisector, under the egg-crate texture a
// third of a spacing high) is told from a rounded edge of the same turn, from the texture alone and from a
// tilted plane: crease_ratio() is the kink's gain over a smooth bend, has_crease() adds the offset off the frame.
namespace {
std::vector<Weighted_sample> patch_samples(const std::function<double(double, double)>& h, double radius, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.35, 0.35);
  std::normal_distribution<double> noise(0., 0.01);
  std::vector<Weighted_sample> out;
  const int m = int(std::ceil(radius));
  for(int a = -m; a <= m; ++a)
    for(int b = -m; b <= m; ++b)
    {
      const double u = a + jitter(rng), v = b + jitter(rng);
      if(u * u + v * v <= radius * radius)
        out.push_back(Weighted_sample{float(u), float(v), float(h(u, v) + noise(rng)), 1.f});
    }
  return out;
}
} // namespace

TEST(PatchSynthesis, CreaseRatioTellsACreaseFromARoundedEdgeAndATexture)
{
  const double radius = 4.45, spacing = 1.; // the egg-crate cube's patch radius, in spacings
  const auto texture = [](double u, double v) { return std::cos(2 * pi * u / 3.) * std::cos(2 * pi * v / 3.) / 3.; };
  const double c = std::cos(0.5), s = std::sin(0.5);
  const auto across = [=](double u, double v) { return u * c + v * s - 0.8; }; // a line off the centre
  struct Surface
  {
    const char* name;
    std::function<double(double, double)> h;
    double low, high; // the bounds asserted on crease_ratio()
    bool crease;      // has_crease()
  };
  const std::vector<Surface> surfaces = {
      // measured 3.2 to 3.6 and 2.4 to 2.7 over the three samplings
      {"crease", [&](double u, double v) { return -std::abs(across(u, v)); }, 2.8, 1e9, true},
      {"textured crease", [&](double u, double v) { return -std::abs(across(u, v)) + texture(u, v); }, 2.1, 1e9, false},
      // measured 1.2 to 1.4, 1.1 to 1.2, 1.05 to 1.15, 1.05 to 1.2
      {"edge rounded over 2 spacings",
       [&](double u, double v) { return 2. - std::hypot(across(u, v), 2.) + texture(u, v); }, 1., 1.7, false},
      {"edge rounded over 3 spacings",
       [&](double u, double v) { return 3. - std::hypot(across(u, v), 3.) + texture(u, v); }, 1., 1.5, false},
      {"texture", texture, 1., 1.5, false},
      {"tilted plane", [&](double u, double v) { return 0.3 * u - 0.2 * v; }, 1., 1.5, false},
  };
  for(const Surface& f : surfaces)
    for(unsigned seed = 1; seed <= 3; ++seed)
    {
      const std::vector<Weighted_sample> samples = patch_samples(f.h, radius, seed);
      const double ratio = crease_ratio(samples.begin(), samples.end(), radius);
      std::printf("%s (sampling %u): crease ratio %.2f\n", f.name, seed, ratio);
      EXPECT_GE(ratio, f.low) << f.name << ", sampling " << seed;
      EXPECT_LE(ratio, f.high) << f.name << ", sampling " << seed;
      if(f.crease || f.high < crease_min_ratio)
        EXPECT_EQ(has_crease(samples.begin(), samples.end(), radius, spacing), f.crease) << f.name;
    }
  // the offset: a crease whose sides stay within crease_min_offset of the frame is none
  const auto shallow = [&](double u, double v) { return -0.1 * std::abs(across(u, v)); };
  const std::vector<Weighted_sample> samples = patch_samples(shallow, radius, 1);
  EXPECT_GT(crease_ratio(samples.begin(), samples.end(), radius), crease_min_ratio);
  EXPECT_FALSE(has_crease(samples.begin(), samples.end(), radius, spacing));
  EXPECT_EQ(crease_ratio(samples.begin(), samples.begin() + 10, radius), 1.); // too few samples
}

// crease_fit()'s heights of a crease: a kink on one of its lines (3 pi / 16, offset an eighth of the radius)
// with a slope and a bend is fitted exactly (no noise); a kink between its lines, under noise, within the
// noise's order; the line is the kink's.
TEST(PatchSynthesis, CreaseFitFindsTheLineAndTheHeightsOfAKink)
{
  const double radius = 4.25;
  const double angle = 3 * pi / 16, c = std::cos(angle), s = std::sin(angle);
  const auto t = [=](double u, double v) { return (u * c + v * s) / radius - 0.125; };
  const auto exact = [&](double u, double v) {
    return 0.2 + 0.1 * u / radius - 0.05 * v / radius + 0.4 * t(u, v) * t(u, v) - 1.5 * std::abs(t(u, v));
  };
  std::vector<Weighted_sample> samples = patch_samples(exact, radius, 4);
  for(Weighted_sample& x : samples) // without the helper's noise
    x.h = float(exact(x.u, x.v));
  Crease_mean mean;
  EXPECT_GT(crease_fit(samples.begin(), samples.end(), radius, &mean), 100.);
  EXPECT_NEAR(mean.c, c, 1e-12);
  EXPECT_NEAR(mean.s, s, 1e-12);
  EXPECT_NEAR(mean.offset, 0.125, 1e-12);
  for(const Weighted_sample& x : samples)
    ASSERT_NEAR(mean(x.u, x.v), exact(x.u, x.v), 1e-5);
  // off the lines (0.5 radians, 0.8 spacings from the centre), with the helper's noise of 0.01
  const auto between = [&](double u, double v) { return -std::abs(u * std::cos(0.5) + v * std::sin(0.5) - 0.8); };
  samples = patch_samples(between, radius, 5);
  EXPECT_GT(crease_fit(samples.begin(), samples.end(), radius, &mean), crease_min_ratio);
  EXPECT_NEAR(std::atan2(mean.s, mean.c), 0.5, pi / 32 + 1e-9);
  double e = 0;
  for(const Weighted_sample& x : samples)
    e += std::pow(mean(x.u, x.v) - between(x.u, x.v), 2);
  e = std::sqrt(e / samples.size());
  std::printf("a crease between the lines: its heights fitted within %.3f spacings\n", e);
  EXPECT_LT(e, 0.04);
  // a tilted plane has none
  samples = patch_samples([](double u, double v) { return 0.3 * u - 0.2 * v; }, radius, 6);
  EXPECT_FALSE(has_crease(samples.begin(), samples.end(), radius, 1., &mean));
}

// Across a crease the fine field is the crease's heights plus the kernel fit, shorter, of what the samples
// leave of them (crease_parameters()): it follows the crease far more closely than the kernel the whole scan
// chose; elsewhere the field is the same to the bit.
TEST(PatchSynthesis, TheCreaseHeightsAndAShorterKernelFitACreaseAndChangeNothingElsewhere)
{
  const double radius = 4.25, spacing = 1.;
  Grid_geometry g;
  g.side = 17;
  g.bin_width = 0.5 * spacing; // 4x
  const double c = std::cos(0.5), s = std::sin(0.5);
  const auto crease = [=](double u, double v) { return -std::abs(u * c + v * s - 0.8); };
  const auto rounded = [=](double u, double v) { return 3. - std::hypot(u * c + v * s - 0.8, 3.); };
  Kernel_parameters kp;
  kp.length = spacing;
  kp.nugget = 0.01;
  kp.spacing = spacing;
  const auto field_error = [&](const std::function<double(double, double)>& h, bool creases, unsigned seed,
                               Height_field& field) {
    Kernel_parameters k = kp;
    k.creases = creases;
    const std::vector<Weighted_sample> samples = patch_samples(h, radius + 3., seed);
    Height_field_workspace ws;
    kernel_field(samples, samples.size(), g, k, false, field, ws);
    double e = 0;
    int count = 0;
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
        if(field.valid[a * g.side + b] && std::hypot(g.centre(a), g.centre(b)) <= radius)
        {
          e += std::pow(field.height[a * g.side + b] - h(g.centre(a), g.centre(b)), 2);
          ++count;
        }
    EXPECT_GT(count, 200);
    return std::sqrt(e / std::max(count, 1));
  };
  for(unsigned seed = 1; seed <= 3; ++seed)
  {
    Height_field shorter, chosen;
    const double e_shorter = field_error(crease, true, seed, shorter);
    const double e_chosen = field_error(crease, false, seed, chosen);
    std::printf("crease, sampling %u: field error %.4f with the crease's heights and the shorter kernel, %.4f "
                "without\n",
                seed, e_shorter, e_chosen);
    EXPECT_LT(e_shorter, 0.5 * e_chosen);
    Height_field rounded_creases, rounded_plain;
    field_error(rounded, true, seed, rounded_creases);
    field_error(rounded, false, seed, rounded_plain);
    EXPECT_EQ(rounded_creases.height, rounded_plain.height);
  }
}

// The goal the notes set: on a sinusoid sampled at 5 to 10 points per period, the super-resolved
// heights with similar patches beat the same patch alone at the same grid. The patch's own kernel field
// refitted with the samples of its most similar patches, found in every orientation and
// registered, is more accurate than the kernel field of its own samples (stage 4b).
namespace {
struct Merge_errors
{
  double alone = 0, merged = 0;
};

/// `refusal`: whether the merge may be refused (merge_similar_samples()), where the patches alone leave
/// their similar patches nothing to add
Merge_errors merge_errors(const Sinusoid_scan& s, bool refusal = false)
{
  auto o = own_fields(s, 13);
  Merge_errors e;
  e.alone = fine_field_error(s, o->surface);
  // the measured patches are refitted, every patch lends its samples
  std::vector<std::uint8_t> refit(s.patches.size(), 0);
  std::size_t measured = 0;
  for(std::size_t i = 0; i < refit.size(); ++i)
    if(is_measured(s, o->surface, i))
    {
      refit[i] = 1;
      ++measured;
    }
  Similar_samples_parameters sp;
  sp.refit = &refit;
  Progress progress(nullptr);
  const Similar_samples_summary summary = merge_similar_samples(s.patches, o->surface, o->kp, true, sp, 2, progress);
  e.merged = fine_field_error(s, o->surface);
  std::printf("kernel length %.4f; alone %.6f, merged %.6f; %zu of %zu patches merged, %.1f samples added each\n",
              o->kp.length, e.alone, e.merged, summary.patches_merged, measured, summary.mean_similar_samples);
  if(refusal && summary.refused)
  {
    EXPECT_EQ(summary.patches_merged, 0u);
    EXPECT_EQ(e.merged, e.alone);
    return e;
  }
  EXPECT_FALSE(summary.refused);
  EXPECT_GT(summary.patches_merged, 0.9 * measured);
  EXPECT_GT(summary.mean_similar_samples, 20.);
  return e;
}
} // namespace

// The goal the notes set: on a surface sampled at 5 to 10 points per period, the super-resolved heights
// with similar patches beat the same patch alone at the same grid. A lattice of bumps sampled at 6
// points per period: the kernel field of the patch's own samples refitted with the samples of its
// most similar patches, found in every orientation and registered, is more accurate (stage 4b).
TEST(SimilarSamples, MergedSamplesBeatThePatchAloneOnSparseBumps)
{
  const auto s = bump_scan(2500, 0.25, 0.04, 5, 0., 11);
  const Merge_errors e = merge_errors(*s);
  EXPECT_LT(e.merged, 0.8 * e.alone);
}

// The test the notes had disabled since session 7 (PatchSynthesis.DISABLED_SimilarPatchesBeatThePatchAlone-
// OnASparseSinusoid: the similar patches' fields averaged in were worse than the patch alone), on merged
// samples: a sinusoid sampled at 6 points per period under a noise of a fifth of its amplitude, where
// the patch alone is not exact (without noise its kernel field is, and the merge is refused:
// MergedSamplesKeepAnExactSinusoid). Merged over alone (doc/results.md, session 49): 0.73 at this noise,
// 0.83 at a tenth of the amplitude, 0.90 at a twentieth, and 1.15 at a fortieth, where 33 of the 45
// patches still take their twins (their leave-one-out says the twins help).
TEST(SimilarSamples, MergedSamplesBeatThePatchAloneOnASparseNoisySinusoid)
{
  const auto s = sinusoid_scan(2500, 0.25, 0.02, 5, 0.004, 11);
  const Merge_errors e = merge_errors(*s);
  EXPECT_LT(e.merged, 0.8 * e.alone);
}

// The merge's gate on a detail with no copy: a lattice of bumps that turns with x (a radian across the
// scan), as the mesh texture turns with its surface (doc/results.md, session 41): twins are look-alikes,
// turned by a few degrees. The first pass's merged fits predict the own samples worse in total (2.1
// times the patches alone's leave-one-out error): the merge is refused and the fields are those of the
// patches alone. With the patch-by-patch refusal only, 10 to 29 of 45 patches were merged, 4 to 16%
// less accurate.
TEST(SimilarSamples, LookAlikesAreRefusedAndTheMergeDoesNotHurt)
{
  const double lambda = 0.25, A = 0.04;
  const auto s = height_field_scan(
      [=](double x, double y) {
        const double t = 1.0 * x, c = std::cos(t), sn = std::sin(t);
        const double xr = c * x + sn * y, yr = -sn * x + c * y;
        return A * std::pow(0.5 + 0.5 * std::cos(2 * pi * xr / lambda), 4) *
               std::pow(0.5 + 0.5 * std::cos(2 * pi * yr / lambda), 4);
      },
      2500, lambda, A, 5, 0., 11);
  auto o = own_fields(*s, 13);
  const double alone = fine_field_error(*s, o->surface);
  std::vector<std::uint8_t> refit(s->patches.size(), 0);
  std::size_t measured = 0;
  for(std::size_t i = 0; i < refit.size(); ++i)
    if(is_measured(*s, o->surface, i))
    {
      refit[i] = 1;
      ++measured;
    }
  Similar_samples_parameters sp;
  sp.refit = &refit;
  Progress progress(nullptr);
  const Similar_samples_summary summary = merge_similar_samples(s->patches, o->surface, o->kp, true, sp, 2, progress);
  const double merged = fine_field_error(*s, o->surface);
  std::printf("alone %.6f, merged %.6f; %zu of %zu patches merged; own samples' leave-one-out error %.4g alone, "
              "%.4g merged\n",
              alone, merged, summary.patches_merged, measured, summary.own_error, summary.merged_error);
  EXPECT_TRUE(summary.refused);
  EXPECT_GT(summary.merged_error, summary.own_error);
  EXPECT_LT(merged, 1.02 * alone);
}

// A similar patch is only as good as its samples and their registration: when the lenders carry noise of
// their own (none to half the detail's amplitude, patch by patch), the merged fit that weighs each by its
// fine field's difference from the query's is more accurate than the one that takes them all alike.
TEST(SimilarSamples, SimilarPatchesWeighByTheirFieldsDifference)
{
  auto s = bump_scan(2500, 0.25, 0.04, 5, 0., 11);
  auto o = own_fields(*s, 13); // the kernel chosen on the clean scan
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> level(0., 0.5 * s->A);
  std::normal_distribution<double> gauss(0., 1.);
  Super_resolved_surface& surface = o->surface;
  std::vector<std::uint8_t> refit(s->patches.size(), 0);
  for(std::size_t i = 0; i < s->patches.size(); ++i)
  {
    if(is_measured(*s, surface, i))
    {
      refit[i] = 1; // the measured patches stay as they are, and are refitted
      continue;
    }
    if(!surface.patch_valid[i])
      continue;
    const double sigma = level(rng);
    for(std::size_t k = s->patches.sample_offset[i]; k < s->patches.sample_offset[i + 1]; ++k)
      s->patches.samples[k].h += static_cast<float>(sigma * gauss(rng));
    fit_own_field(*s, i, o->kp, surface);
  }
  const double alone = fine_field_error(*s, surface);
  auto merged_error = [&](double scale) {
    Super_resolved_surface copy = surface;
    Similar_samples_parameters sp;
    sp.refit = &refit;
    sp.difference_scale = scale;
    Progress progress(nullptr);
    merge_similar_samples(s->patches, copy, o->kp, true, sp, 2, progress);
    return fine_field_error(*s, copy);
  };
  const double alike = merged_error(0.), weighed = merged_error(Similar_samples_parameters().difference_scale);
  std::printf("alone %.6f, merged alike %.6f, weighed %.6f\n", alone, alike, weighed);
  // 0.000497 against 0.000521 since the registration compares samples with fields (session 27; 0.9 of
  // it before, when the registration compared two fields and was coarser)
  EXPECT_LT(weighed, 0.97 * alike);
}

// The twins of the first pass are found and registered on the fields of the own samples, whose errors
// the registration inherits; a second pass, run on the merged fields, finds and registers them better
// (merge_similar_samples() runs two: here one pass over every patch, then one more over the measured
// ones, on the first's fields). Since session 29 the candidates are ranked by the query's samples and
// the first pass is the better for it (0.00196 -> 0.00184), the second gains 4% (7% before: 0.00183 ->
// 0.00176 after both); ranking the second pass by both patches' samples made it 0.001776.
TEST(SimilarSamples, MergedAgainOnTheMergedFieldsIsMoreAccurate)
{
  const auto s = bump_scan(2500, 0.25, 0.04, 5, 0.002, 11);
  auto o = own_fields(*s, 13);
  const double alone = fine_field_error(*s, o->surface);
  Similar_samples_parameters sp;
  sp.passes = 1;
  Progress progress(nullptr);
  merge_similar_samples(s->patches, o->surface, o->kp, true, sp, 2, progress);
  const double one = fine_field_error(*s, o->surface);
  std::vector<std::uint8_t> refit(s->patches.size(), 0);
  for(std::size_t i = 0; i < refit.size(); ++i)
    refit[i] = is_measured(*s, o->surface, i);
  sp.refit = &refit;
  merge_similar_samples(s->patches, o->surface, o->kp, true, sp, 2, progress);
  const double two = fine_field_error(*s, o->surface);
  std::printf("alone %.6f, one pass %.6f, two %.6f\n", alone, one, two);
  EXPECT_LT(one, alone);
  EXPECT_LT(two, 0.97 * one);
}

// A seed's twin carries the surface around it: transported_point() takes a point near the seed to where the
// twin has it, through the seed's tangent coordinates, the match's unlift and the twin's frame, whatever
// the turn, the mirror, the half turn and the shift (the point lifted back from the twin lands where it
// started).
TEST(SimilarSamples, TransportedPointIsWhereTheTwinHasIt)
{
  std::vector<Local_frame> frames(2);
  frames[0].origin = Vec3(0.3, -0.2, 0.1);
  frames[0].t1 = Vec3(1, 1, 0).normalized();
  frames[0].t2 = Vec3(-1, 1, 0).normalized();
  frames[0].n = Vec3::UnitZ();
  frames[1].origin = Vec3(10, 4, -2);
  frames[1].t1 = Vec3::UnitY();
  frames[1].t2 = Vec3::UnitZ();
  frames[1].n = Vec3::UnitX();
  double worst = 0;
  for(int o = 0; o < 16; ++o)
    for(bool flipped : {false, true})
    {
      Oriented_match m;
      m.patch = 1;
      m.orientation = o;
      m.g = orientation_map(o);
      m.flipped = flipped;
      m.du = 0.05 * (o % 3) - 0.04;
      m.dv = 0.03 * (o % 5) - 0.05;
      for(double a : {-0.3, 0., 0.2})
        for(double b : {-0.1, 0.25})
        {
          // (a, b) in the twin, lifted onto the seed, then back in space near the seed
          double lu = 0, lv = 0;
          m.lift(a, b, lu, lv);
          const Vec3 near_seed = frames[0].origin + lu * frames[0].t1 + lv * frames[0].t2 + 0.01 * frames[0].n;
          const Vec3 expected = frames[1].origin + a * frames[1].t1 + b * frames[1].t2;
          worst = std::max(worst, (transported_point(frames, 0, m, near_seed) - expected).norm());
        }
    }
  EXPECT_LT(worst, 1e-12);
}

// Multi-scan: two scans in one patch set, their coordinates overlapping (they are not registered). A query of scan
// 1 takes the seeds of scan 1 near it, in scan 1's index; a seed's twin in scan 0 proposes the patches of scan 0
// nearest where it has the query, and a twin in scan 1 those of scan 1 (their indices offset by the scan's first).
TEST(SimilarSamples, PropagationAcrossScansProposesThePatchesOfTheTwinsScan)
{
  // scan 0: a 5 x 5 lattice of patches on z = 0; scan 1: the same lattice on z = 0, at the same coordinates
  std::vector<Vec3> lattice;
  for(int i = 0; i < 5; ++i)
    for(int j = 0; j < 5; ++j)
      lattice.emplace_back(0.1 * i, 0.1 * j, 0.);
  std::vector<Local_frame> frames;
  for(int k = 0; k < 2; ++k)
    for(const Vec3& p : lattice)
    {
      Local_frame f;
      f.origin = p;
      f.t1 = Vec3::UnitX();
      f.t2 = Vec3::UnitY();
      f.n = Vec3::UnitZ();
      frames.push_back(f);
    }
  const Point_index index0(lattice), index1(lattice);
  Scan_layout layout;
  layout.first = {0, 25};
  layout.centres = {&index0, &index1};
  EXPECT_EQ(layout.scan_of(24), 0u);
  EXPECT_EQ(layout.scan_of(25), 1u);
  EXPECT_EQ(layout.scan_of(49), 1u);
  // the seed: patch 6 of scan 1 (the lattice's (1, 1)); its twin: patch 18 of scan 0 ((3, 3)), a pure shift
  std::vector<std::uint8_t> is_seed(50, 0);
  is_seed[25 + 6] = 1;
  is_seed[6] = 1; // a seed of scan 0 at the same coordinates, which a query of scan 1 must not see
  std::vector<std::vector<Oriented_match>> twins(50);
  Oriented_match m;
  m.patch = 18;
  twins[25 + 6].push_back(m);
  Oriented_match decoy;
  decoy.patch = 0;
  twins[6].push_back(decoy);
  std::vector<std::uint32_t> out;
  // the query: patch 7 of scan 1 ((1, 2)), 0.1 from the seed along v: the twin has it at (3, 4), patch 19 of scan 0
  propagated_candidates(frames, index0, is_seed, twins, 25 + 7, 0.15, 4, 1, out, &layout);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], 19u);
  // the twin in scan 1 instead (patch 25 + 18): the proposal is scan 1's patch at (3, 4)
  twins[25 + 6][0].patch = 25 + 18;
  propagated_candidates(frames, index0, is_seed, twins, 25 + 7, 0.15, 4, 1, out, &layout);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], 25u + 19u);
  // without the layout (one scan), scan 0's query 7 takes scan 0's seed 6, whose twin is patch 0
  propagated_candidates(frames, index0, is_seed, twins, 7, 0.15, 4, 1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], 1u); // (0, 1): where patch 0 has the query, 0.1 along v
}

// The merge's propagation (PatchMatch's idea): only the seeds, refitted patches 3 low-resolution bins
// apart, search the kd-tree of 2048 candidates; the others rank the patches near where the seeds' twins
// have them. On the bump lattice the merged fields are as accurate as when every patch searches (here a
// little more: the proposals are the copies around a twin), from under a third of the comparisons.
TEST(SimilarSamples, TwinsPropagatedFromSeedsAreAsGoodAsEverySearch)
{
  const auto s = bump_scan(2500, 0.25, 0.04, 5, 0.002, 11);
  // the patches around the measured ones refitted, every patch lends its samples
  std::vector<std::uint8_t> refit(s->patches.size(), 0);
  for(std::size_t i = 0; i < refit.size(); ++i)
    refit[i] = std::abs(s->c.p[i].x()) <= 0.35 && std::abs(s->c.p[i].y()) <= 0.35;
  const auto o = own_fields(*s, 13);
  auto merged = [&](double seed_spacing, Similar_samples_summary& summary) {
    Super_resolved_surface surface = o->surface;
    Similar_samples_parameters sp;
    sp.passes = 1;
    sp.refit = &refit;
    sp.seed_spacing = seed_spacing;
    Progress progress(nullptr);
    summary = merge_similar_samples(s->patches, surface, o->kp, true, sp, 2, progress);
    return fine_field_error(*s, surface);
  };
  Similar_samples_summary every, seeded;
  const double e_every = merged(0., every);
  const double e_seeded = merged(Similar_samples_parameters().seed_spacing, seeded);
  std::printf("every patch searches: error %.6f, %zu seeds, %.0f candidates each; seeds: error %.6f, %zu seeds, "
              "%.0f candidates each\n",
              e_every, every.seeds, every.mean_candidates, e_seeded, seeded.seeds, seeded.mean_candidates);
  EXPECT_LT(e_seeded, 1.03 * e_every);
  EXPECT_LT(3. * seeded.mean_candidates, every.mean_candidates);
  EXPECT_LT(10 * seeded.seeds, every.seeds);
  EXPECT_GT(seeded.patches_merged, 0.95 * every.patches_merged);
}

// Where the patch alone is already exact (a sinusoid, which the kernel's waves represent), the merge
// keeps it within a small fraction of the detail's amplitude. Since session 41 it is refused there: its
// similar samples do not predict the own samples better than they do alone (the fields without the
// waves' prior), and the fields are left as they were.
TEST(SimilarSamples, MergedSamplesKeepAnExactSinusoid)
{
  const auto s = sinusoid_scan(2500, 0.25, 0.02, 5, 0., 11);
  const Merge_errors e = merge_errors(*s, true);
  EXPECT_LT(e.merged, 0.02 * s->A);
}

// The kernel regression of the fine heights (the pipeline's default) against the local plane, on a
// sinusoid sampled at about 6 points per period, and the similar patches as its prior mean: used only
// where they predict the patch's own samples better, so that they never make it worse.
TEST(PatchSynthesis, KernelHeightsBeatTheLocalPlaneAndSimilarPatchesNeverHurt)
{
  const auto s = sinusoid_scan(2500, 0.25, 0.02, 5, 0., 11);
  const double spacing = std::sqrt(4. / 2500.);
  const Kernel_parameters kp = choose_kernel(s->patches, s->pp.radius, spacing, 150);
  EXPECT_GE(kp.length, 0.5 * spacing);
  EXPECT_LE(kp.length, 4. * spacing); // the grid's range (2.8 spacings chosen since session 38, 2 before)
  const Sr_errors linear = sr_errors(*s, 10, 16);
  const Sr_errors kernel = sr_errors(*s, 10, 16, kp);
  std::printf("kernel length %.4f nugget %.0e; residue %.5f; alone: local plane %.5f kernel %.5f; with similar "
              "patches: local plane %.5f kernel %.5f\n",
              kp.length, kp.nugget, kernel.residue, linear.alone, kernel.alone, linear.similar, kernel.similar);
  EXPECT_LT(kernel.alone, 0.7 * linear.alone);
  EXPECT_LT(kernel.similar, linear.similar);
}

// A sampling gap is not a hole in the fine field: kernel_field() fits every bin within 1.5 spacings of a
// sample (a gap 2.2 spacings wide, wider than 2 fine bins), where it keeps most of the detail, and none
// farther from the data.
TEST(PatchSynthesis, KernelFieldFillsASamplingGapAndStopsAtTheDataBorder)
{
  const double spacing = 1.;
  Grid_geometry g;
  g.side = 13;
  g.bin_width = 0.4 * spacing; // the pipeline's fine grid at 4x: 13 bins over 5.2 spacings
  auto f = [&](double u, double v) { return 0.2 * std::sin(2 * pi * u / (4 * spacing)) + 0.05 * v; };
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::vector<Weighted_sample> samples;
  for(int a = -4; a <= 4; ++a)
    for(int b = -4; b <= 4; ++b)
    {
      const double u = (a + jitter(rng)) * spacing, v = (b + jitter(rng)) * spacing;
      // a gap around (0.8, 0.4), and no data beyond u = 1.5 on the side v < -1.5
      if(std::hypot(u - 0.8, v - 0.4) < 1.1 * spacing || (u > 1.5 && v < -1.5))
        continue;
      samples.push_back(Weighted_sample{float(u), float(v), float(f(u, v)), 1.f});
    }
  Kernel_parameters kp;
  kp.length = spacing;
  kp.nugget = 1e-4;
  kp.anisotropic = false;
  kp.waves = false;
  kp.spacing = spacing;
  Height_field field;
  Height_field_workspace ws;
  kernel_field(samples, samples.size(), g, kp, false, field, ws);
  double gap_error = 0, gap_height = 0;
  int gap_bins = 0;
  for(int a = 0; a < g.side; ++a)
    for(int b = 0; b < g.side; ++b)
    {
      const double u = g.centre(a), v = g.centre(b);
      double nearest = std::numeric_limits<double>::infinity();
      for(const Weighted_sample& p : samples)
        nearest = std::min(nearest, std::hypot(p.u - u, p.v - v));
      const bool valid = field.valid[a * g.side + b] != 0;
      if(nearest <= 1.5 * spacing)
        EXPECT_TRUE(valid) << "bin " << a << " " << b << " at " << nearest << " of a sample";
      else
        EXPECT_FALSE(valid) << "bin " << a << " " << b << " at " << nearest << " of a sample";
      if(valid && nearest > 2 * g.bin_width && std::hypot(u - 0.8, v - 0.4) < 1.1 * spacing)
      {
        gap_error += std::pow(field.height[a * g.side + b] - f(u, v), 2);
        gap_height += std::pow(f(u, v), 2);
        ++gap_bins;
      }
    }
  ASSERT_GT(gap_bins, 4);
  gap_error = std::sqrt(gap_error / gap_bins);
  gap_height = std::sqrt(gap_height / gap_bins);
  std::printf("%d bins of the gap farther than 2 bins from a sample: error %.4f, heights %.4f\n", gap_bins, gap_error,
              gap_height);
  EXPECT_LT(gap_error, 0.4 * gap_height); // measured 0.31
}

// The goal: similar patches that do not make a patch more accurate are not used (kernel_field()'s
// leave-one-out choice of their field as its prior). Disabled while it failed (0.00103 with them against
// 0.00079 alone, the comparison at the patch's own samples taking priors that were worse between them);
// enabled in session 38, when it was found passing: with the kernel chosen (2.8 spacings) the field is
// 0.000025 with the similar patches' prior and without, with the old grid's choice (2 spacings) 0.000008
// both. It fails if the prior is taken where it does not predict the own samples better.
TEST(PatchSynthesis, SimilarPatchesNeverMakeTheKernelFieldWorse)
{
  const auto s = sinusoid_scan(2500, 0.25, 0.02, 5, 0., 11);
  const double spacing = std::sqrt(4. / 2500.);
  const Kernel_parameters kp = choose_kernel(s->patches, s->pp.radius, spacing, 150);
  const Sr_errors e = sr_errors(*s, 10, 16, kp);
  std::printf("kernel length %.2f spacings, nugget %g: with similar patches %.6f, alone %.6f\n", kp.length / spacing,
              kp.nugget, e.similar, e.alone);
  EXPECT_LT(e.similar, 1.02 * e.alone);
}

/// RMS difference between the valid bins of `h` and `f` at their centres; at least one bin in
/// `min_share` must be valid.
static double field_rms(const Height_field& h, const std::function<double(double, double)>& f, int min_share)
{
  const Grid_geometry& g = h.grid;
  double e = 0;
  int n = 0;
  for(int a = 0; a < g.side; ++a)
    for(int b = 0; b < g.side; ++b)
      if(h.valid[a * g.side + b])
      {
        e += std::pow(h.height[a * g.side + b] - f(g.centre(a), g.centre(b)), 2);
        ++n;
      }
  EXPECT_GT(n, g.size() / min_share);
  return n ? std::sqrt(e / n) : std::numeric_limits<double>::infinity();
}

// The prior mean of kernel_field(): an exact prior is taken, a wrong one (half a period off) is refused
// and the field is the patch's own.
TEST(PatchSynthesis, KernelFieldTakesAnExactPriorAndRefusesAWrongOne)
{
  Grid_geometry g;
  g.side = 60;
  g.bin_width = 0.05; // radius 1.5
  const double lambda = 1.;
  auto f = [&](double u, double v) { return 0.1 * std::sin(2 * pi * u / lambda) * std::cos(pi * v / lambda); };
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(-2.f, 2.f);
  std::vector<Weighted_sample> own, exact, wrong;
  for(int i = 0; i < 256; ++i) // about 4 samples per period
  {
    const float u = U(rng), v = U(rng);
    own.push_back(Weighted_sample{u, v, static_cast<float>(f(u, v)), 1.f});
  }
  for(int i = 0; i < 20000; ++i)
  {
    const float u = U(rng), v = U(rng);
    exact.push_back(Weighted_sample{u, v, static_cast<float>(f(u, v)), 0.5f});
    wrong.push_back(Weighted_sample{u, v, static_cast<float>(f(u + 0.5 * lambda, v)), 0.5f});
  }
  Kernel_parameters kp;
  kp.length = 0.25;
  kp.nugget = 1e-3;
  Height_field_workspace ws;
  auto rms = [&](const Height_field& h) { return field_rms(h, f, 4); };
  Height_field alone, with_exact, with_wrong;
  EXPECT_FALSE(kernel_field(own, own.size(), g, kp, false, alone, ws));
  std::vector<Weighted_sample> a = own, b = own;
  a.insert(a.end(), exact.begin(), exact.end());
  b.insert(b.end(), wrong.begin(), wrong.end());
  EXPECT_TRUE(kernel_field(a, own.size(), g, kp, false, with_exact, ws));
  EXPECT_FALSE(kernel_field(b, own.size(), g, kp, false, with_wrong, ws));
  std::printf("alone %.5f, exact prior %.5f, wrong prior %.5f\n", rms(alone), rms(with_exact), rms(with_wrong));
  // the exact prior's field is the local plane of its samples, whose bias on this sine (about 3% of the
  // amplitude) is above the kernel's own error here (1.6%): the detail is kept either way
  EXPECT_LT(rms(with_exact), 0.04 * 0.1);
  EXPECT_DOUBLE_EQ(rms(with_wrong), rms(alone));
}

// The merge's gate (Merge_pass::fit_merged_samples()): similar samples are kept where they predict the
// patch's own samples, each left out in turn, better than the other own samples do. Copies of the detail
// (the same sine elsewhere) do, and make the field more accurate; look-alikes (the sine a fiftieth of a
// period off, its amplitude 5% larger) do not, and would make it less accurate. The patch alone's
// error is that of kernel_field()'s own check on the same fit.
TEST(SimilarSamples, LeaveOneOutTellsACopyFromALookAlike)
{
  Grid_geometry g;
  g.side = 40;
  g.bin_width = 0.05; // radius 1
  const double lambda = 1.;
  auto f = [&](double u, double v) { return 0.1 * std::sin(2 * pi * u / lambda) * std::cos(pi * v / lambda); };
  auto look_alike = [&](double u, double v) { return 1.05 * f(u + 0.02 * lambda, v); };
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> U(-1.8f, 1.8f);
  std::normal_distribution<float> noise(0.f, 0.002f);
  std::vector<Weighted_sample> own, copies, look_alikes;
  for(int i = 0; i < 160; ++i) // about 3 samples per period
  {
    const float u = U(rng), v = U(rng);
    own.push_back(Weighted_sample{u, v, static_cast<float>(f(u, v)) + noise(rng), 1.f});
  }
  for(int i = 0; i < 640; ++i) // four twins' worth
  {
    const float u = U(rng), v = U(rng);
    copies.push_back(Weighted_sample{u, v, static_cast<float>(f(u, v)) + noise(rng), 1.f});
    look_alikes.push_back(Weighted_sample{u, v, static_cast<float>(look_alike(u, v)) + noise(rng), 1.f});
  }
  Kernel_parameters kp;
  kp.length = 0.3;
  kp.nugget = 1e-2;
  kp.anisotropic = false;
  kp.waves = false;
  const double radius = 0.5 * g.side * g.bin_width, extent = radius + kp.reach * kp.length;
  std::size_t own_count = 0;
  const double own_error = own_leave_one_out_error(own, own.size(), kp, nullptr, radius, extent, own_count);
  ASSERT_GT(own_count, 40u);
  Height_field_workspace ws;
  auto rms = [&](const Height_field& h) { return field_rms(h, f, 4); };
  auto merged_fit = [&](const std::vector<Weighted_sample>& similar, Height_field& field, Leave_one_out_check& check) {
    std::vector<Weighted_sample> all = own;
    all.insert(all.end(), similar.begin(), similar.end());
    check.tested = own.size();
    kernel_field(all, all.size(), g, kp, false, field, ws, nullptr, nullptr, &check);
  };
  Height_field alone, with_copies, with_look_alikes;
  Leave_one_out_check alone_check, copies_check, look_alikes_check;
  alone_check.tested = own.size();
  kernel_field(own, own.size(), g, kp, false, alone, ws, nullptr, nullptr, &alone_check);
  EXPECT_EQ(alone_check.count, own_count);
  EXPECT_NEAR(alone_check.error, own_error, 1e-9 * own_error);
  merged_fit(copies, with_copies, copies_check);
  merged_fit(look_alikes, with_look_alikes, look_alikes_check);
  std::printf("own samples' leave-one-out error: alone %.3g, with copies %.3g, with look-alikes %.3g; field RMS "
              "%.3g, %.3g, %.3g\n",
              own_error, copies_check.error, look_alikes_check.error, rms(alone), rms(with_copies),
              rms(with_look_alikes));
  ASSERT_EQ(copies_check.count, own_count);
  ASSERT_EQ(look_alikes_check.count, own_count);
  EXPECT_LT(copies_check.error, 0.5 * own_error);
  EXPECT_GT(look_alikes_check.error, own_error);
  // and what the gate reads is what the field's accuracy does
  EXPECT_LT(rms(with_copies), rms(alone));
  EXPECT_GT(rms(with_look_alikes), rms(alone));
}

// choose_anisotropy(): on a one-directional detail sampled at about 3 samples per period the kernel is
// made longer along the ridges, found from the isotropic fit's gradients, and the field is far more
// accurate; a detail that varies in both directions keeps the isotropic kernel, bit for bit.
TEST(PatchSynthesis, AnisotropicKernelFollowsTheRidgesOfAOneDirectionalDetail)
{
  Grid_geometry g;
  g.side = 40;
  g.bin_width = 0.075; // radius 1.5
  const double lambda = 1., theta = 0.6;
  auto ridges = [&](double u, double v) {
    return 0.1 * std::sin(2 * pi * (u * std::cos(theta) + v * std::sin(theta)) / lambda);
  };
  auto crate = [&](double u, double v) { return 0.1 * std::cos(2 * pi * u / lambda) * std::cos(2 * pi * v / lambda); };
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.7f, 1.7f);
  std::vector<std::pair<float, float>> at;
  for(int i = 0; i < 110; ++i) // a spacing of about 0.32: 3 samples per period
    at.emplace_back(U(rng), U(rng));
  auto samples = [&](const std::function<double(double, double)>& f) {
    std::vector<Weighted_sample> out;
    for(const auto& p : at)
      out.push_back(Weighted_sample{p.first, p.second, static_cast<float>(f(p.first, p.second)), 1.f});
    return out;
  };
  auto rms = [&](const Height_field& h, const std::function<double(double, double)>& f) { return field_rms(h, f, 2); };
  Kernel_parameters iso;
  iso.length = 0.3;
  iso.nugget = 1e-4;
  iso.anisotropic = false;
  Kernel_parameters aniso = iso;
  aniso.anisotropic = true;
  Height_field_workspace ws;

  // the direction, from the isotropic fit
  const std::vector<Weighted_sample> r = samples(ridges);
  Kernel_heights kh;
  kh.length = iso.length;
  kh.nugget = iso.nugget;
  kh.gather(r, r.size(), 10., [](double, double) { return 0.; });
  Eigen::LLT<Eigen::MatrixXd> llt;
  ASSERT_TRUE(kh.factorise(llt) && kh.solve(llt, false));
  double gu, gv;
  const double ratio = kh.dominant_direction(1.5, gu, gv);
  std::printf("ridges: eigenvalue ratio %.3f, direction %.1f degrees (truth %.1f)\n", ratio,
              std::atan2(gv, gu) * 180 / pi, theta * 180 / pi);
  EXPECT_LT(ratio, 0.15);
  EXPECT_GT(std::abs(gu * std::cos(theta) + gv * std::sin(theta)), std::cos(5 * pi / 180));

  Height_field a_iso, a_aniso;
  kernel_field(r, r.size(), g, iso, false, a_iso, ws);
  Kernel_anisotropy chosen;
  kernel_field(r, r.size(), g, aniso, false, a_aniso, ws, nullptr, &chosen);
  std::printf("ridges: isotropic %.5f, anisotropic %.5f (amplitude 0.1), aspect %.1f\n", rms(a_iso, ridges),
              rms(a_aniso, ridges), chosen.aspect);
  EXPECT_LT(rms(a_aniso, ridges), 0.7 * rms(a_iso, ridges));
  // the anisotropy used is reported, and a fit given it (the merge's, stage 4b) is the same field
  // without the search; given the isotropic kernel, the isotropic field
  EXPECT_GT(chosen.aspect, 1.);
  EXPECT_NEAR(chosen.ratio, ratio, 1e-9);
  EXPECT_NEAR(chosen.gu, gu, 1e-9);
  EXPECT_NEAR(chosen.gv, gv, 1e-9);
  Height_field a_given, a_given_iso;
  kernel_field(r, r.size(), g, aniso, false, a_given, ws, &chosen);
  EXPECT_EQ(a_given.height, a_aniso.height);
  const Kernel_anisotropy isotropic;
  kernel_field(r, r.size(), g, aniso, false, a_given_iso, ws, &isotropic);
  EXPECT_EQ(a_given_iso.height, a_iso.height);

  // two directions: the gate keeps the isotropic kernel
  const std::vector<Weighted_sample> c = samples(crate);
  Kernel_heights kc;
  kc.length = iso.length;
  kc.nugget = iso.nugget;
  kc.gather(c, c.size(), 10., [](double, double) { return 0.; });
  ASSERT_TRUE(kc.factorise(llt) && kc.solve(llt, false));
  const double crate_ratio = kc.dominant_direction(1.5, gu, gv);
  std::printf("egg-crate: eigenvalue ratio %.3f\n", crate_ratio);
  EXPECT_GT(crate_ratio, 0.15);
  Height_field c_iso, c_aniso;
  kernel_field(c, c.size(), g, iso, false, c_iso, ws);
  kernel_field(c, c.size(), g, aniso, false, c_aniso, ws);
  EXPECT_EQ(c_iso.height, c_aniso.height);
}

// The leave-one-out residuals come from the diagonal of the kernel matrix's inverse; gather() puts the
// samples within the leave-one-out radius last, and inverse_diagonal() inverts only the factor's
// trailing block for them: their diagonal is that of the whole inverse, and the other samples' is not
// computed (0), so loo_error() over that radius is the same as with every sample's.
TEST(PatchSynthesis, LeaveOneOutDiagonalOfTheInnerSamplesIsTheWholeInverses)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(-1.f, 1.f);
  std::vector<Weighted_sample> s;
  for(int i = 0; i < 300; ++i)
  {
    const float u = U(rng), v = U(rng);
    s.push_back(Weighted_sample{u, v, static_cast<float>(0.1 * std::sin(7 * u) * std::cos(5 * v)), 1.f});
  }
  const double radius = 0.6;
  Kernel_heights kh;
  kh.length = 0.15;
  kh.nugget = 1e-3;
  const std::size_t m = kh.gather(
      s, s.size(), 0.9, [](double, double) { return 0.; }, radius);
  ASSERT_EQ(m, kh.u.size());
  ASSERT_GT(kh.loo_first, m / 4);
  ASSERT_LT(kh.loo_first, 3 * m / 4);
  for(std::size_t k = 0; k < m; ++k)
    EXPECT_EQ(kh.u[k] * kh.u[k] + kh.v[k] * kh.v[k] <= radius * radius, k >= kh.loo_first) << k;
  Eigen::LLT<Eigen::MatrixXd> llt;
  ASSERT_TRUE(kh.factorise(llt) && kh.solve(llt, false));
  const Eigen::VectorXd whole = kh.K.inverse().diagonal();
  const Eigen::VectorXd inner = inverse_diagonal(llt, m, kh.loo_first);
  for(std::size_t k = 0; k < m; ++k)
  {
    if(k < kh.loo_first)
      EXPECT_EQ(inner[k], 0.) << k;
    else
      EXPECT_NEAR(inner[k], whole[k], 1e-9 * whole[k]) << k;
  }
  std::size_t c_inner = 0, c_whole = 0;
  const double e_inner = kh.loo_error(inner, radius, c_inner), e_whole = kh.loo_error(whole, radius, c_whole);
  EXPECT_EQ(c_inner, m - kh.loo_first);
  EXPECT_EQ(c_inner, c_whole);
  EXPECT_NEAR(e_inner, e_whole, 1e-9 * e_whole);
  // by default every sample is an inner one, in the given order
  Kernel_heights all;
  all.gather(s, s.size(), 0.9, [](double, double) { return 0.; });
  EXPECT_EQ(all.loo_first, 0u);
  EXPECT_EQ(all.u.size(), m);
}

// The waves of a two-directional periodic detail (find_plane_waves(), choose_waves()): found with their
// wave vectors, they fill the holes of an irregular sampling that a Gaussian kernel bridges with
// bumps; on noise over a smooth surface none is taken, and the field is the one without them.
TEST(PatchSynthesis, WavesOfATwoDirectionalDetailAreFoundAndFillTheHoles)
{
  Grid_geometry g;
  g.side = 40;
  g.bin_width = 0.075; // radius 1.5
  const double lambda = 1.2, k = 2 * pi / lambda;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(-1.7f, 1.7f);
  std::normal_distribution<double> noise(0., 0.001);
  std::vector<std::pair<float, float>> at;
  for(int i = 0; i < 110; ++i) // a spacing of about 0.32: 3.7 samples per period
    at.emplace_back(U(rng), U(rng));
  auto samples = [&](const std::function<double(double, double)>& f) {
    std::vector<Weighted_sample> out;
    for(const auto& p : at)
      out.push_back(Weighted_sample{p.first, p.second, static_cast<float>(f(p.first, p.second) + noise(rng)), 1.f});
    return out;
  };
  auto rms = [&](const Height_field& h, const std::function<double(double, double)>& f) { return field_rms(h, f, 3); };
  // an egg-crate: the waves (k, k) and (k, -k), turned by 0.4 radians
  const double c = std::cos(0.4), s = std::sin(0.4);
  auto crate = [&](double u, double v) { return 0.1 * std::sin(k * (c * u + s * v)) * std::sin(k * (-s * u + c * v)); };
  const std::vector<Weighted_sample> e = samples(crate);
  Kernel_heights kh;
  kh.length = 0.3;
  kh.nugget = 1e-3;
  kh.gather(e, e.size(), 1.7, [](double, double) { return 0.; });
  std::vector<std::pair<std::vector<Plane_wave>, double>> steps;
  find_plane_waves(kh, 1.7, 0.32, 4, 0., steps);
  ASSERT_GE(steps.size(), 2u);
  for(int q = 0; q < 2; ++q)
  {
    const Plane_wave& w = steps[1].first[q];
    // (k, k) and (k, -k) turned, up to sign
    const double a = w.phase[0] * c + w.phase[1] * s, b = -w.phase[0] * s + w.phase[1] * c;
    std::printf("wave %d: (%.3f, %.3f) in the texture's axes, |a| and |b| should be %.3f; variance %.5f\n", q, a, b, k,
                w.power);
    EXPECT_NEAR(std::abs(a), k, 0.03 * k);
    EXPECT_NEAR(std::abs(b), k, 0.03 * k);
    EXPECT_NEAR(w.power, 0.5 * 0.05 * 0.05, 0.2 * 0.5 * 0.05 * 0.05); // amplitude 0.05 each
  }

  // the fine field, with and without the waves, on the same detail chirped as a curved patch bends it
  auto chirped = [&](double u, double v) {
    return 0.1 * std::sin(k * (1 + 0.04 * v) * (c * u + s * v)) * std::sin(k * (-s * u + c * v));
  };
  const std::vector<Weighted_sample> ch = samples(chirped);
  Kernel_parameters plain;
  plain.length = 0.3;
  plain.nugget = 1e-3;
  plain.spacing = 0.32;
  plain.waves = false;
  Kernel_parameters waves = plain;
  waves.waves = true;
  Height_field_workspace ws;
  Height_field f_plain, f_waves;
  kernel_field(ch, ch.size(), g, plain, false, f_plain, ws);
  kernel_field(ch, ch.size(), g, waves, false, f_waves, ws);
  std::printf("chirped egg-crate: without waves %.5f, with %.5f (amplitude 0.1)\n", rms(f_plain, chirped),
              rms(f_waves, chirped));
  EXPECT_LT(rms(f_waves, chirped), 0.4 * rms(f_plain, chirped));

  // noise on the egg-crate (a tenth of its amplitude), the nugget that choose_kernel() would choose
  // without waves (the noise over the heights' variance): with the waves, the nugget is the noise over
  // what the waves leave, so the field averages the noise instead of following it
  {
    std::normal_distribution<double> sigma(0., 0.01);
    std::vector<Weighted_sample> noisy = samples(crate);
    for(Weighted_sample& w : noisy)
      w.h += static_cast<float>(sigma(rng));
    Kernel_parameters kp = waves;
    kp.nugget = 0.01 * 0.01 / (0.1 * 0.1 / 4);
    Height_field f_noisy;
    kernel_field(noisy, noisy.size(), g, kp, false, f_noisy, ws);
    Kernel_heights kn;
    kn.length = kp.length;
    kn.nugget = kp.nugget;
    kn.gather(noisy, noisy.size(), 1.5 + 2. * kp.length, [](double, double) { return 0.; });
    Eigen::LLT<Eigen::MatrixXd> llt;
    ASSERT_TRUE(kn.factorise(llt) && kn.solve(llt, false));
    ASSERT_GE(choose_waves(kn, llt, 1.5, 1.5 + 2. * kp.length, 0.32), 2u);
    std::printf("noisy egg-crate: nugget %.3g -> %.3g with the waves, field error %.5f for a noise of 0.01\n",
                kp.nugget, kn.nugget, rms(f_noisy, crate));
    EXPECT_GT(kn.nugget, 3. * kp.nugget);
    EXPECT_LT(rms(f_noisy, crate), 0.7 * 0.01); // 0.0059; with the nugget kept as it was, 0.009
  }

  // noise over a smooth bump: no wave passes the noise floor of the nugget, the field is unchanged
  plain.nugget = waves.nugget = 1.;
  auto bump = [&](double u, double v) { return 0.02 * std::exp(-(u * u + v * v)); };
  std::normal_distribution<double> strong(0., 0.01);
  std::vector<Weighted_sample> nb = samples(bump);
  for(Weighted_sample& w : nb)
    w.h += static_cast<float>(strong(rng));
  Height_field n_plain, n_waves;
  kernel_field(nb, nb.size(), g, plain, false, n_plain, ws);
  kernel_field(nb, nb.size(), g, waves, false, n_waves, ws);
  EXPECT_EQ(n_plain.height, n_waves.height);
}

// The waves' noise floor (wave_noise_floor()) is what noise alone gives the periodogram's peak, not a
// multiple of the noise: the waves of an egg-crate with 2.5 times the noise's variance each (a knurled
// torus's at 0.1% noise and 4,000 points) are found in the samples of one patch and make its field more
// accurate, on ten samplings; noise of the same variance over a plane gives no wave on twenty.
TEST(PatchSynthesis, WavesAFewTimesTheNoiseAreFoundAndNoiseAloneGivesNone)
{
  Grid_geometry g;
  g.side = 40;
  g.bin_width = 0.075; // radius 1.5
  const double k = 2 * pi / 1.2, c = std::cos(0.4), s = std::sin(0.4);
  auto crate = [&](double u, double v) { return 0.1 * std::sin(k * (c * u + s * v)) * std::sin(k * (-s * u + c * v)); };
  const double power = 0.5 * 0.05 * 0.05, sigma = std::sqrt(power / 2.5);
  auto samples = [&](unsigned seed, bool texture) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(-1.7f, 1.7f);
    std::normal_distribution<double> noise(0., sigma);
    std::vector<Weighted_sample> out;
    for(int i = 0; i < 110; ++i) // a spacing of about 0.32: 3.7 samples per period
    {
      const float u = U(rng), v = U(rng);
      out.push_back(Weighted_sample{u, v, static_cast<float>((texture ? crate(u, v) : 0.) + noise(rng)), 1.f});
    }
    return out;
  };
  // the nugget choose_kernel() would choose without waves: the noise over the heights' variance
  Kernel_parameters plain;
  plain.length = 0.3;
  plain.spacing = 0.32;
  plain.waves = false;
  plain.nugget = sigma * sigma / (2 * power); // the egg-crate's variance is 2 power
  Kernel_parameters waves = plain;
  waves.waves = true;
  auto waves_found = [&](const std::vector<Weighted_sample>& e, double nugget) {
    Kernel_heights kh;
    kh.length = plain.length;
    kh.nugget = nugget;
    kh.gather(e, e.size(), 1.5 + 2. * plain.length, [](double, double) { return 0.; });
    Eigen::LLT<Eigen::MatrixXd> llt;
    EXPECT_TRUE(kh.factorise(llt) && kh.solve(llt, false));
    return choose_waves(kh, llt, 1.5, 1.5 + 2. * plain.length, plain.spacing);
  };
  Height_field_workspace ws;
  int found = 0;
  double e_plain = 0, e_waves = 0;
  for(unsigned seed = 1; seed <= 10; ++seed)
  {
    const std::vector<Weighted_sample> e = samples(seed, true);
    Height_field f_plain, f_waves;
    kernel_field(e, e.size(), g, plain, false, f_plain, ws);
    kernel_field(e, e.size(), g, waves, false, f_waves, ws);
    e_plain += std::pow(field_rms(f_plain, crate, 3), 2);
    e_waves += std::pow(field_rms(f_waves, crate, 3), 2);
    found += waves_found(e, plain.nugget) >= 2;
  }
  std::printf("egg-crate, waves of 2.5 times the noise's variance: two waves found on %d of 10 samplings, "
              "field error %.5f without them, %.5f with (noise %.4f)\n",
              found, std::sqrt(e_plain / 10), std::sqrt(e_waves / 10), sigma);
  EXPECT_GE(found, 8);
  EXPECT_LT(e_waves, 0.6 * 0.6 * e_plain);

  int spurious = 0;
  for(unsigned seed = 101; seed <= 120; ++seed)
    spurious += waves_found(samples(seed, false), 100.) > 0;
  std::printf("noise alone: a wave found on %d of 20 samplings\n", spurious);
  EXPECT_EQ(spurious, 0);
}

// The own samples that enter kernel_field(): those within 3 kernel lengths of the grid's edge rather than
// 2. With the short kernel that choose_kernel() takes at 0.1% noise (half a spacing), the samples between
// 2 and 3 lengths beyond the edge are in the patch (its samples reach 3 descriptor sigmas, 1.8 spacings
// past the edge at the default radius and 5 bins) and pin the field where its bins have samples on one
// side only.
TEST(PatchSynthesis, SamplesThreeKernelLengthsPastTheGridEdgeMakeTheFieldMoreAccurate)
{
  const double spacing = 1., radius = 3. * spacing; // the default patch radius
  const Grid_geometry g = sr_grid(radius, 13);
  const double k = 2 * pi / (4. * spacing), c = std::cos(0.3), s = std::sin(0.3);
  auto f = [&](double u, double v) { return 0.3 * std::sin(k * (c * u + s * v)) * std::sin(k * (-s * u + c * v)); };
  const float extent = static_cast<float>(radius + 1.8 * spacing);
  Kernel_parameters kp3;
  kp3.length = 0.5 * spacing;
  kp3.spacing = spacing;
  kp3.nugget = 0.1;
  Kernel_parameters kp2 = kp3;
  kp2.reach = 2.;
  EXPECT_EQ(kp3.reach, 3.); // the default
  Height_field_workspace ws;
  // squared errors over the field and over its edge bins, and the counts of the latter
  std::array<double, 2> e2{}, e3{}, edge2{}, edge3{};
  auto add = [&](const Height_field& h, std::array<double, 2>& all, std::array<double, 2>& edge) {
    all[0] += std::pow(field_rms(h, f, 2), 2);
    all[1] += 1;
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
        if(h.valid[a * g.side + b] && (a == 0 || b == 0 || a == g.side - 1 || b == g.side - 1))
        {
          edge[0] += std::pow(h.height[a * g.side + b] - f(g.centre(a), g.centre(b)), 2);
          edge[1] += 1;
        }
  };
  for(unsigned seed = 1; seed <= 20; ++seed)
  {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(-extent, extent);
    std::normal_distribution<double> noise(0., 0.03);
    std::vector<Weighted_sample> own;
    for(int i = 0; i < 92; ++i) // one sample per squared spacing
    {
      const float u = U(rng), v = U(rng);
      own.push_back(Weighted_sample{u, v, static_cast<float>(f(u, v) + noise(rng)), 1.f});
    }
    Height_field h2, h3;
    kernel_field(own, own.size(), g, kp2, false, h2, ws);
    kernel_field(own, own.size(), g, kp3, false, h3, ws);
    add(h2, e2, edge2);
    add(h3, e3, edge3);
  }
  auto rms = [](const std::array<double, 2>& e) { return std::sqrt(e[0] / e[1]); };
  std::printf("field error over 20 samplings, reach 2: %.5f, reach 3: %.5f; on the edge bins %.5f, %.5f\n", rms(e2),
              rms(e3), rms(edge2), rms(edge3));
  EXPECT_LT(rms(e3), 0.9 * rms(e2));        // measured 0.79
  EXPECT_LT(rms(edge3), 0.85 * rms(edge2)); // 0.73
}

TEST(PatchSynthesis, RegistrationOntoAnAccurateReferenceAlignsLiftedSamples)
{
  // registered onto the true residue, the samples of similar patches land where the query's surface is
  const auto s = sinusoid_scan(2500, 0.25, 0.02, 5, 0., 11);
  const std::vector<const Patch_set*> sets{&s->patches};
  Descriptor_index index(sets);
  auto f = [&](double x, double) { return s->A * std::sin(2 * pi * x / s->lambda); };
  const Grid_geometry g = sr_grid(s->pp.radius, 10);
  double before = 0, after = 0;
  int n = 0;
  std::vector<Match> m;
  for(std::size_t i = 0; i < s->c.p.size(); i += 37)
  {
    const Vec3& p = s->c.p[i];
    if(std::abs(p.x()) > 0.5 || std::abs(p.y()) > 0.5 || !s->patches.patch_valid[i])
      continue;
    const Local_frame& f0 = s->patches.frames[i];
    Height_field truth;
    truth.grid = g;
    truth.height.resize(g.size());
    truth.valid.assign(g.size(), 1);
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
        truth.height[a * g.side + b] = static_cast<float>(analytic_residue(f0, g.centre(a), g.centre(b), f));
    index.query(0, static_cast<std::uint32_t>(i), 0.0075, 16, m);
    for(Match mm : m)
    {
      auto lift_error = [&](const Match& x) {
        double e = 0;
        for(std::size_t k = s->patches.sample_offset[x.patch]; k < s->patches.sample_offset[x.patch + 1]; ++k)
        {
          const Patch_point& q = s->patches.samples[k];
          float u, v;
          x.lift(q.u, q.v, u, v);
          if(std::abs(u) > s->pp.radius || std::abs(v) > s->pp.radius)
            continue;
          e += std::pow(q.h + x.height_correction(u, v) - analytic_residue(f0, u, v, f), 2);
          ++n;
        }
        return e;
      };
      before += lift_error(mm);
      n = 0;
      for(int round = 0; round < 3; ++round)
        refine_registration(s->patches, truth, true, s->patches.lr_grid.bin_width, mm);
      after += lift_error(mm);
    }
  }
  EXPECT_LT(after, 0.25 * before) << "RMS ratio " << std::sqrt(after / before);
}

// ---------------------------------------------------------------------------------------------------
// Stage 5: projection

// The candidates come from each input point's restricted Voronoi cell: as dense where the input is
// sparse as where it is dense, and not past the scan's border.
TEST(Projection, CellCandidatesAreEvenOverAnIrregularScanAndStopAtItsBorder)
{
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(0., 1.);
  std::vector<Vec3> sites, normals;
  for(int i = 0; i < 4000; ++i) // x < 0: four times denser than x > 0
  {
    const double x = U(rng) < 0.8 ? -U(rng) : U(rng);
    sites.emplace_back(x, U(rng) * 2 - 1, 0.);
    normals.emplace_back(0., 0., 1.);
  }
  Point_index index(sites);
  Super_resolved_surface surface; // no fine field: the cells lie in the tangent planes
  surface.patch_valid.assign(sites.size(), 0);
  const double spacing = 0.01;
  std::vector<Vec3> c;
  std::vector<std::pair<std::uint32_t, double>> nn;
  for(std::size_t i = 0; i < sites.size(); ++i)
  {
    index.knn_query(sites[i], 1 + hull_neighbours, nn); // as the pipeline asks
    Local_frame f;
    f.origin = sites[i];
    cell_candidates(surface, i, f, sites, nn, spacing, std::sqrt(nn[8].second), c);
  }
  int dense = 0, sparse = 0;
  for(const Vec3& p : c)
    if(std::abs(p.x()) < 0.9 && std::abs(p.y()) < 0.9)
      (p.x() < 0 ? dense : sparse) += 1;
  const double expected = 0.9 * 1.8 / (spacing * spacing);
  EXPECT_NEAR(dense, expected, 0.05 * expected);
  EXPECT_NEAR(sparse, expected, 0.05 * expected);
  // nothing past the border (every candidate is inside its neighbours' hull, so inside the sites'
  // hull); the sites' hull is under a spacing from the border, and the candidates fill it
  int outside = 0, strip = 0;
  for(const Vec3& p : c)
  {
    const double over = std::max(std::abs(p.x()), std::abs(p.y())) - 1.;
    outside += over > 0;
    strip += over > -0.1 && over <= 0 && p.x() > 0; // along the sparse half's border, 2 of its spacings wide
  }
  const double strip_expected = (0.1 * 4 - 2 * 0.1 * 0.1) / (spacing * spacing);
  std::printf("%zu candidates, %d past the border, %d in the sparse side's border strip (%.0f if it were "
              "filled)\n",
              c.size(), outside, strip, strip_expected);
  EXPECT_EQ(outside, 0);
  EXPECT_GT(strip, 0.7 * strip_expected); // measured 0.79: the sites' hull leaves the rest
}

namespace {
/// A sphere of radius `R` (6,000 points), its patches and their fine fields from their own points, each
/// field with an error of its own when `error` > 0 (an offset and a bin-by-bin part, both of that sigma);
/// with `shell` > 0, a second sphere of 6,000 points `shell` deeper, facing inwards.
struct Sphere_surface
{
  Cloud c;
  std::unique_ptr<Point_index> index;
  Patch_set patches;
  Super_resolved_surface s;
};
std::unique_ptr<Sphere_surface> sphere_surface(double R, double error, double shell = 0)
{
  auto o = std::make_unique<Sphere_surface>();
  o->c = sphere(R, 6000, 12);
  if(shell > 0) // a second sheet inside, `shell` deeper, facing inwards: a hollow ball's inner wall
  {
    const Cloud inner = sphere(R - shell, 6000, 13);
    for(std::size_t i = 0; i < inner.p.size(); ++i)
    {
      o->c.p.push_back(inner.p[i]);
      o->c.n.push_back(-inner.n[i]);
    }
  }
  o->index = std::make_unique<Point_index>(o->c.p);
  Patch_parameters pp;
  pp.radius = 0.12;
  pp.lr_side = 5;
  Progress progress(nullptr);
  build_patch_set(o->c.p, o->c.n, *o->index, pp, 1, progress, o->patches);
  Super_resolved_surface& s = o->s;
  s.patches = &o->patches;
  s.centres = o->index.get();
  s.grid = sr_grid(pp.radius, 6); // a grid that the patch's own points support
  s.sigma = proximity_scale(o->patches.lr_grid.bin_width);
  const std::size_t n = o->c.p.size();
  s.heights.assign(n * s.grid.size(), 0.f);
  s.bin_valid.assign(n * s.grid.size(), 0);
  s.patch_valid = o->patches.patch_valid;
  std::vector<Weighted_sample> scratch;
  Height_field_workspace ws;
  const std::vector<const Patch_set*> sets{&o->patches};
  std::mt19937 noise(5);
  std::normal_distribution<double> E(0, 1);
  for(std::size_t i = 0; i < n; ++i)
  {
    if(!o->patches.patch_valid[i])
      continue;
    Height_field f;
    std::vector<Match> none;
    synthesize_patch(sets, 0, static_cast<std::uint32_t>(i), none, {}, s.grid, true, 0, 0, f, scratch, ws);
    const double offset = error * E(noise);
    for(int b = 0; b < s.grid.size(); ++b)
      s.heights[i * s.grid.size() + b] = static_cast<float>(f.height[b] + offset + error * E(noise));
    std::copy(f.valid.begin(), f.valid.end(), s.bin_valid.begin() + i * s.grid.size());
  }
  return o;
}

/// What the projection of 500 points near a sphere of radius `R` centred on the origin does: each at a
/// random direction d, (R + 0.01 N(0, 1)) d, projected by `s` facing d.
struct Sphere_projection_errors
{
  int projected = 0;
  double worst = 0;        ///< the largest distance to the sphere
  double rms = 0;          ///< over the projected points
  double worst_normal = 0; ///< the largest 1 - cos of the normal's angle to the sphere's
};
Sphere_projection_errors project_near_sphere(const Super_resolved_surface& s, double R)
{
  std::mt19937 rng(13);
  std::normal_distribution<double> G(0, 1);
  Super_resolved_surface::Workspace pw;
  Sphere_projection_errors e;
  double sum = 0;
  for(int k = 0; k < 500; ++k)
  {
    Vec3 d(G(rng), G(rng), G(rng));
    d.normalize();
    Vec3 p, n;
    if(!s.project((R + 0.01 * G(rng)) * d, p, n, pw, d))
      continue;
    ++e.projected;
    e.worst = std::max(e.worst, std::abs(p.norm() - R));
    e.worst_normal = std::max(e.worst_normal, 1. - n.dot(p.normalized()));
    sum += (p.norm() - R) * (p.norm() - R);
  }
  e.rms = std::sqrt(sum / std::max(e.projected, 1));
  return e;
}
} // namespace

TEST(Projection, ProjectsOntoASphere)
{
  const double R = 1.;
  const auto sphere_fields = sphere_surface(R, 0);
  const Sphere_projection_errors e = project_near_sphere(sphere_fields->s, R);
  EXPECT_GT(e.projected, 490);
  EXPECT_LT(e.worst, 2e-3 * R);
  EXPECT_LT(e.worst_normal, 0.01);
}

// A hollow ball whose wall is 1.7 spacings thick (0.08 of a radius of 1, 6,000 points on each side): the
// projection of points near the outer side, facing out (the normal of the cell they come from), combines
// the outer side's patches only, also where a hole in its sampling brings the inner side's centres nearer.
// Before session 44 the inner side's patches among the 16 nearest were averaged in (down-weighted by the
// Huber weights alone), and CGAL's elephant, whose legs and trunk are 2 to 3 spacings thick, lost 16% of
// its accuracy.
TEST(Projection, TheFarSideOfAThinWallIsNotAveragedIn)
{
  const double R = 1., wall = 0.08;
  const auto shell_fields = sphere_surface(R, 0, wall);
  const Sphere_projection_errors e = project_near_sphere(shell_fields->s, R);
  std::printf("outer side of a wall 0.08 thick: RMS %g, worst %g\n", e.rms, e.worst);
  EXPECT_GT(e.projected, 490);
  EXPECT_LT(e.worst, 2e-3 * R);
  EXPECT_LT(e.worst_normal, 0.01); // every normal within 8 degrees of the outer side's
}

// Two planar patches through the origin, one facing z and one tilted by 1 radian, whose fields do not overlap:
// the first's valid bins are at u in [0.075, 0.125], the second's at u in [-0.125, -0.075] of its own frame.
// A point that both cover (over the first's bins and the second's) is moved by the first pass to the mean of
// its two projections, between the two fields, where neither covers it: the projection says so (false)
// instead of returning true without writing its point and normal (until session 45: 37% of such points
// came back "projected" with whatever the caller's variables held).
TEST(Projection, APointMovedBetweenFieldsIsNotProjected)
{
  Patch_set ps;
  std::vector<Vec3> centres;
  for(int k = 0; k < 2; ++k)
  {
    const double tilt = k == 0 ? 0. : 1.;
    Local_frame f;
    f.status = Fit_status::stable;
    f.n = Vec3(std::sin(tilt), 0, std::cos(tilt));
    f.t1 = Vec3(std::cos(tilt), 0, -std::sin(tilt));
    f.t2 = Vec3::UnitY();
    ps.frames.push_back(f);
    ps.patch_valid.push_back(1);
    centres.push_back(f.origin);
  }
  const Point_index index(centres);
  Super_resolved_surface s;
  s.patches = &ps;
  s.centres = &index;
  s.grid.side = 6;
  s.grid.bin_width = 0.05;
  s.sigma = 0.1;
  const int m = s.grid.side;
  s.heights.assign(2 * s.grid.size(), 0.f);
  s.bin_valid.assign(2 * s.grid.size(), 0);
  s.patch_valid = ps.patch_valid;
  for(int b = 0; b < m; ++b)
    for(int a : {0, 1})
    {
      s.bin_valid[(m - 1 - a) * m + b] = 1;       // the first patch: the two last rows in u
      s.bin_valid[s.grid.size() + a * m + b] = 1; // the second: the two first
    }
  Super_resolved_surface::Workspace ws;
  auto project = [&](const Vec3& q, Vec3& p, Vec3& n) {
    p = n = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    return s.project(q, p, n, ws, Vec3::UnitZ());
  };
  Vec3 p, n;
  // over the first field only: onto its plane
  ASSERT_TRUE(project(Vec3(0.1, 0.01, 0.02), p, n));
  EXPECT_NEAR(p.z(), 0., 1e-12);
  EXPECT_NEAR(n.z(), 1., 1e-9);
  // over both fields (projections (0.1, 0, 0) and about (-0.05, 0, 0.08)): their mean is over neither
  EXPECT_FALSE(project(Vec3(0.1, 0., 0.18), p, n));
  // and wherever the projection says true, it wrote its point and normal
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-0.15, 0.2);
  int projected = 0, refused = 0;
  for(int i = 0; i < 5000; ++i)
  {
    const Vec3 q(0.1 + 0.3 * U(rng), 0.1 * U(rng), 0.18 + 0.3 * U(rng));
    if(!project(q, p, n))
    {
      ++refused;
      continue;
    }
    ++projected;
    ASSERT_TRUE(p.allFinite() && n.allFinite()) << "q = " << q.transpose();
  }
  std::printf("projected %d, refused %d of 5000\n", projected, refused);
  EXPECT_GT(projected, 1000);
  EXPECT_GT(refused, 1000);
}

// Three patches facing z, each with a flat field over its whole grid: A (its plane at z = 0.02) and C at x = 1
// (z = 0.01) are no height fields of their frames (an own sample 0.2 off the plane within the patch radius,
// as on the rim of a thin part), B beside A (z = 0) is one. Near A and B the projection combines B alone;
// near C, which no height field covers, C. With every patch (before session 45) A pulls the points off B's
// plane.
TEST(Projection, PatchesThatAreNoHeightFieldAreLeftOutWhereOthersCover)
{
  const double radius = 0.15, spacing = 0.05;
  Patch_set ps;
  std::vector<Vec3> centres;
  const Vec3 origins[] = {Vec3(0, 0, 0.02), Vec3(0.01, 0, 0), Vec3(1, 0, 0.01)};
  ps.sample_offset.push_back(0);
  for(int k = 0; k < 3; ++k)
  {
    Local_frame f;
    f.status = Fit_status::stable;
    f.origin = origins[k];
    ps.frames.push_back(f);
    ps.patch_valid.push_back(1);
    centres.push_back(f.origin);
    ps.samples.push_back(Patch_point{0.f, 0.f, 0.f});
    ps.samples.push_back(Patch_point{0.05f, 0.02f, k == 1 ? 0.01f : 0.2f});
    ps.sample_offset.push_back(ps.samples.size());
  }
  const Point_index index(centres);
  Super_resolved_surface s;
  s.patches = &ps;
  s.centres = &index;
  s.grid.side = 6;
  s.grid.bin_width = 2 * radius / s.grid.side;
  s.sigma = 0.1;
  s.heights.assign(3 * s.grid.size(), 0.f);
  s.bin_valid.assign(3 * s.grid.size(), 1);
  s.patch_valid = ps.patch_valid;
  s.height_field = height_fields_of_frames(ps, radius, spacing);
  ASSERT_EQ(s.height_field, (std::vector<std::uint8_t>{0, 1, 0}));
  Super_resolved_surface::Workspace ws;
  Vec3 p, n;
  for(const Vec3& q : {Vec3(0, 0, 0.03), Vec3(0.05, -0.03, -0.02), Vec3(-0.05, 0.04, 0.01)})
  {
    ASSERT_TRUE(s.project(q, p, n, ws, Vec3::UnitZ()));
    EXPECT_NEAR(p.z(), 0., 1e-9) << "q = " << q.transpose(); // B's plane, not between A's and B's
  }
  ASSERT_TRUE(s.project(Vec3(1.02, 0.01, 0.05), p, n, ws, Vec3::UnitZ()));
  EXPECT_NEAR(p.z(), 0.01, 1e-9); // C's plane: no height field covers it
  s.height_field.clear();         // every patch, as before session 45: A pulls the points near it off B's plane
  ASSERT_TRUE(s.project(Vec3(0, 0, 0.03), p, n, ws, Vec3::UnitZ()));
  EXPECT_GT(p.z(), 0.005);
}

TEST(Projection, WideProximityWeightsAverageThePatchesIndependentErrors)
{
  // Each patch's fine field of a sphere carries an error of its own (an offset and a bin-by-bin part,
  // as a fit of its own noisy samples does): the projection with proximity_scale() and 16 patches
  // averages them, the half bin and 8 patches of before left the nearest patch to decide alone.
  const double R = 1.;
  const auto sphere_fields = sphere_surface(R, 0.002 * R);
  Super_resolved_surface& s = sphere_fields->s;
  const Patch_set& patches = sphere_fields->patches;
  auto rms = [&](double sigma, unsigned int k) {
    s.sigma = sigma;
    s.k = k;
    const Sphere_projection_errors e = project_near_sphere(s, R);
    EXPECT_GT(e.projected, 490);
    return e.rms;
  };
  const double before = rms(0.5 * patches.lr_grid.bin_width, 8);
  const double now = rms(proximity_scale(patches.lr_grid.bin_width), 16);
  std::printf("projection error, half a bin and 8 patches: %g; proximity_scale() and 16: %g\n", before, now);
  EXPECT_LT(now, 0.7 * before);
}

// ---------------------------------------------------------------------------------------------------
// Stage 6: resampling

namespace {
/// `n` points uniform in the unit square z = 0
std::vector<Vec3> random_unit_square(int n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  std::vector<Vec3> pts;
  for(int i = 0; i < n; ++i)
    pts.emplace_back(U(rng), U(rng), 0);
  return pts;
}
/// the smallest distance between two of the points `kept` of `pts` (1 if fewer than two)
double minimum_distance(const std::vector<Vec3>& pts, const std::vector<std::uint32_t>& kept)
{
  double d = 1;
  for(std::size_t a = 0; a < kept.size(); ++a)
    for(std::size_t b = a + 1; b < kept.size(); ++b)
      d = std::min(d, (pts[kept[a]] - pts[kept[b]]).norm());
  return d;
}
} // namespace

TEST(PoissonResampling, ExactCountAndMinimumDistance)
{
  const std::vector<Vec3> pts = random_unit_square(20000, 14);
  const auto kept = eliminate_samples(pts, 5000, 1., 0.);
  EXPECT_EQ(kept.size(), 5000u);
  // sample elimination spreads the kept points: the minimum distance beats a random subset's by far
  EXPECT_GT(minimum_distance(pts, kept), 0.4 * poisson_radius_for_count(1., 5000) * 2);

  const double r = 0.02;
  const auto disk = eliminate_samples(pts, 0, 1., r);
  for(std::size_t a = 0; a < disk.size(); ++a)
    for(std::size_t b = a + 1; b < disk.size(); ++b)
      ASSERT_GE((pts[disk[a]] - pts[disk[b]]).norm(), r);
  // and it is dense: elimination leaves about 0.5 / r^2 (maximal dart throwing gives about 0.7 / r^2)
  EXPECT_GT(disk.size(), 0.45 / (r * r));
  // deterministic, whatever the number of threads
  EXPECT_EQ(disk, eliminate_samples(pts, 0, 1., r));
  EXPECT_EQ(disk, eliminate_samples(pts, 0, 1., r, 2));
  EXPECT_EQ(kept, eliminate_samples(pts, 5000, 1., 0., 2));
}

// With CGAL 6.1 or later the exact-count mode is CGAL's poisson_eliminate(): same count, indices found
// back (duplicated points included), and as even a spread as ours. scripts/cgal6.sh runs this test.
TEST(PoissonResampling, CgalPoissonEliminateMatchesOursWhenCgalHasIt)
{
#ifndef CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE
  EXPECT_FALSE(uses_cgal_poisson_eliminate());
  GTEST_SKIP() << "CGAL " << CGAL_VERSION_STR << " has no poisson_eliminate() (CGAL 6.1+): scripts/cgal6.sh tests it";
#else
  EXPECT_TRUE(uses_cgal_poisson_eliminate());
  std::vector<Vec3> pts = random_unit_square(20000, 14);
  for(int i = 0; i < 200; ++i) // exact duplicates: each index may be kept once
    pts.push_back(pts[i]);
  const auto ours = eliminate_samples(pts, 5000, 1., 0.);
  const auto cgal = eliminate_samples_with_cgal(pts, 5000, 1.);
  ASSERT_EQ(cgal.size(), 5000u);
  for(std::size_t k = 1; k < cgal.size(); ++k)
    ASSERT_LT(cgal[k - 1], cgal[k]);
  ASSERT_LT(cgal.back(), pts.size());
  auto spread = [&](const std::vector<std::uint32_t>& kept, double& dmin, double& dmean) {
    dmin = 1;
    dmean = 0;
    for(std::size_t a = 0; a < kept.size(); ++a)
    {
      double nearest = 1;
      for(std::size_t b = 0; b < kept.size(); ++b)
        if(b != a)
          nearest = std::min(nearest, (pts[kept[a]] - pts[kept[b]]).norm());
      dmin = std::min(dmin, nearest);
      dmean += nearest / double(kept.size());
    }
  };
  double ours_min, ours_mean, cgal_min, cgal_mean;
  spread(ours, ours_min, ours_mean);
  spread(cgal, cgal_min, cgal_mean);
  std::printf("nearest-neighbour distance, min / mean: ours %.5f / %.5f, CGAL %.5f / %.5f\n", ours_min, ours_mean,
              cgal_min, cgal_mean);
  EXPECT_GT(cgal_min, 0.4 * poisson_radius_for_count(1., 5000) * 2);
  EXPECT_NEAR(cgal_mean, ours_mean, 0.1 * ours_mean);
  EXPECT_EQ(eliminate_samples_with_cgal(pts, pts.size() + 1, 1.).size(), pts.size());
#endif
}

TEST(PoissonResampling, CancellationStopsBothPhases)
{
  const std::vector<Vec3> pts = random_unit_square(100000, 15);
  for(double stop_at : {0.1, 0.7}) // in the neighbour lists, then in the elimination
  {
    std::vector<double> seen;
    Progress progress([&](double f) {
      seen.push_back(f);
      return f < stop_at;
    });
    progress.begin_stage(0., 1.);
    EXPECT_TRUE(eliminate_samples(pts, 10000, 1., 0., 2, &progress).empty());
    EXPECT_TRUE(progress.cancelled());
    ASSERT_FALSE(seen.empty());
    EXPECT_GE(seen.back(), stop_at);
    EXPECT_LT(seen.back(), stop_at + 0.1) << "stopped long after the cancellation";
    for(std::size_t i = 1; i < seen.size(); ++i)
      EXPECT_GE(seen[i], seen[i - 1]);
  }
}

// Elimination far below the number of candidates goes by quarters: in one step every candidate would be
// in every neighbourhood of radius 2 r_max (100,000 candidates to 10: 10^10 pairs, which does not fit).
TEST(PoissonResampling, FarBelowTheCandidatesGoesByQuarters)
{
  const std::vector<Vec3> pts = random_unit_square(100000, 16);
  std::vector<double> seen;
  Progress progress([&](double f) {
    seen.push_back(f);
    return true;
  });
  progress.begin_stage(0.5, 0.5);
  const auto kept = eliminate_samples(pts, 10, 1., 0., 2, &progress);
  ASSERT_EQ(kept.size(), 10u);
  for(std::size_t k = 1; k < kept.size(); ++k)
    ASSERT_LT(kept[k - 1], kept[k]);
  ASSERT_LT(kept.back(), pts.size());
  // spread like a Poisson-disk set of 10 (10 random points have a minimum distance about 0.05)
  EXPECT_GT(minimum_distance(pts, kept), 0.4 * poisson_radius_for_count(1., 10) * 2);
  // the caller's stage, once, in order
  ASSERT_FALSE(seen.empty());
  EXPECT_GE(seen.front(), 0.5);
  EXPECT_LE(seen.back(), 1.);
  for(std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_EQ(progress.stage_start(), 0.5);
  EXPECT_EQ(kept, eliminate_samples(pts, 10, 1., 0., 1));
  EXPECT_EQ(eliminate_samples(pts, 1, 1., 0., 2).size(), 1u);
#ifdef CGAL_PSR_HAS_CGAL_POISSON_ELIMINATE
  const auto cgal = eliminate_samples_with_cgal(pts, 10, 1.);
  ASSERT_EQ(cgal.size(), 10u);
  EXPECT_GT(minimum_distance(pts, cgal), 0.4 * poisson_radius_for_count(1., 10) * 2);
#endif
}

// The centroid of a Voronoi cell against a brute-force integration over a fine grid: a site of a square
// lattice is its own centroid, a point moved off its site (the other sites where they were) is pulled
// back towards it, and a cell wider than the disc is the disc's.
TEST(PoissonResampling, VoronoiCellCentroidOfALatticeSiteIsTheSiteAndPullsAMovedPointBack)
{
  const double a = 0.1;
  Voronoi_cell_workspace ws;
  for(const std::pair<double, double> d : {std::pair<double, double>(0, 0), {0.02, -0.01}, {-0.03, 0.025}})
  {
    std::vector<std::pair<double, double>> offsets;
    for(int i = -1; i <= 1; ++i)
      for(int j = -1; j <= 1; ++j)
        if(i != 0 || j != 0)
          offsets.emplace_back(i * a - d.first, j * a - d.second);
    double cu = 1, cv = 1;
    ASSERT_TRUE(voronoi_cell_centroid(offsets, 2 * a, relaxation_max_gap, ws, cu, cv));
    // the grid's cells nearer to the origin than to every neighbour
    const int m = 1000;
    double su = 0, sv = 0, count = 0;
    for(int i = 0; i < m; ++i)
      for(int j = 0; j < m; ++j)
      {
        const double u = -a + 2 * a * (i + 0.5) / m, v = -a + 2 * a * (j + 0.5) / m;
        bool nearest = true;
        for(const auto& [ou, ov] : offsets)
          nearest = nearest && u * u + v * v <= (u - ou) * (u - ou) + (v - ov) * (v - ov);
        if(nearest)
        {
          su += u;
          sv += v;
          ++count;
        }
      }
    EXPECT_NEAR(cu, su / count, 2e-4 * a);
    EXPECT_NEAR(cv, sv / count, 2e-4 * a);
    if(d.first == 0 && d.second == 0)
    {
      EXPECT_NEAR(cu, 0., 1e-15);
      EXPECT_NEAR(cv, 0., 1e-15);
    }
    else
    {
      EXPECT_LT(cu * d.first + cv * d.second, 0.);                                       // back towards the site
      EXPECT_LT(std::hypot(d.first + cu, d.second + cv), std::hypot(d.first, d.second)); // and nearer to it
    }
  }
  // a point with a single neighbour, or neighbours on one side only, is on the border: it stays
  double cu = 1, cv = 1;
  EXPECT_FALSE(voronoi_cell_centroid({{a, 0}}, 2 * a, relaxation_max_gap, ws, cu, cv));
  EXPECT_EQ(cu, 0.);
  EXPECT_EQ(cv, 0.);
  EXPECT_FALSE(
      voronoi_cell_centroid({{a, 0}, {a, a}, {0, a}, {-a, a}, {a, -a}}, 2 * a, relaxation_max_gap, ws, cu, cv));
  EXPECT_FALSE(voronoi_cell_centroid({}, 2 * a, relaxation_max_gap, ws, cu, cv));
  // far neighbours: the disc bounds the cell (the 32-gon's centroid is its centre)
  EXPECT_TRUE(voronoi_cell_centroid({{10, 0}, {-10, 0}, {0, 10}, {0, -10}}, a, relaxation_max_gap, ws, cu, cv));
  EXPECT_NEAR(cu, 0., 1e-15);
  EXPECT_NEAR(cv, 0., 1e-15);
}

namespace {
/// RMS distance from `truth` to the nearest of `points`: the coverage of the evaluation.
double coverage_of(const std::vector<Vec3>& points, const std::vector<Vec3>& truth)
{
  const Point_index index(points);
  std::vector<std::pair<std::uint32_t, double>> nn;
  double s = 0;
  for(const Vec3& t : truth)
  {
    index.knn_query(t, 1, nn);
    s += nn.front().second;
  }
  return std::sqrt(s / double(truth.size()));
}
std::vector<Vec3> random_unit_sphere(int n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0, 1);
  std::vector<Vec3> pts;
  for(int i = 0; i < n; ++i)
    pts.push_back(Vec3(N(rng), N(rng), N(rng)).normalized());
  return pts;
}
} // namespace

// Lloyd's relaxation of an eliminated sample on the unit sphere (projection: q / |q|): the samples stay on
// the sphere with their normals, cover it more evenly than the elimination left them, the same whatever
// the threads; where the projection refuses (a cap no patch covers) the samples stay; cancelled, it says so.
TEST(PoissonResampling, LloydStepsSpreadASphereSampleEvenlyAndKeepItOnTheSphere)
{
  const std::vector<Vec3> candidates = random_unit_sphere(12000, 31);
  const double area = 4 * CGAL_PI;
  const std::vector<std::uint32_t> kept = eliminate_samples(candidates, 4000, area, 0.);
  std::vector<Vec3> points;
  for(std::uint32_t k : kept)
    points.push_back(candidates[k]);
  const std::vector<Vec3> truth = random_unit_sphere(100000, 32);
  const double before = coverage_of(points, truth);
  auto project = [](const Vec3& q, const Vec3&, Vec3& p, Vec3& n, int) {
    if(q.z() > 0.9)
      return false; // a cap that no patch covers
    p = q.normalized();
    n = p;
    return true;
  };
  std::vector<Vec3> p1 = points, n1 = points, p2 = points, n2 = points;
  Progress progress(nullptr);
  const long long moves = relax_samples(p1, n1, area, relaxation_steps, 0.1, 1, progress, project);
  EXPECT_EQ(relax_samples(p2, n2, area, relaxation_steps, 0.1, 2, progress, project), moves);
  EXPECT_EQ(p1, p2);
  EXPECT_EQ(n1, n2);
  const double after = coverage_of(p1, truth);
  std::printf("coverage of 4,000 eliminated samples: %.5f, after %d Lloyd steps %.5f (%lld moves)\n", before,
              relaxation_steps, after, moves);
  EXPECT_LT(after, 0.96 * before);
  std::size_t cap = 0;
  for(std::size_t i = 0; i < p1.size(); ++i)
  {
    ASSERT_NEAR(p1[i].norm(), 1., 1e-12);
    ASSERT_EQ(n1[i], p1[i]);
    if(points[i].z() > 0.97) // every target in the cap z > 0.9: they do not move
    {
      ++cap;
      EXPECT_EQ(p1[i], points[i]);
    }
  }
  EXPECT_GT(cap, 20u);
  // nearly every sample moves at every step (the cap's 5% of the sphere excepted)
  EXPECT_GT(moves, static_cast<long long>(0.9 * relaxation_steps * points.size()));
  // with data (here every fourth sample), no move takes a sample farther than `data_reach` from them and
  // farther than it was
  std::vector<Vec3> data;
  for(std::size_t i = 0; i < points.size(); i += 4)
    data.push_back(points[i]);
  const Point_index data_index(data);
  const double reach = 0.5 * poisson_radius_for_count(area, points.size());
  std::vector<Vec3> p4 = points, n4 = points;
  const long long data_moves =
      relax_samples(p4, n4, area, relaxation_steps, 0.1, 2, progress, project, &data_index, reach);
  EXPECT_GT(data_moves, moves / 4);
  EXPECT_LT(data_moves, moves);
  std::vector<std::pair<std::uint32_t, double>> nb, na;
  for(std::size_t i = 0; i < points.size(); ++i)
  {
    data_index.knn_query(points[i], 1, nb);
    data_index.knn_query(p4[i], 1, na);
    ASSERT_LE(std::sqrt(na.front().second), std::max(std::sqrt(nb.front().second), reach) + 1e-15);
  }
  // no step without a projection that accepts; cancelled: -1 and the samples of the last finished step
  std::vector<Vec3> p3 = points, n3 = points;
  EXPECT_EQ(relax_samples(p3, n3, area, relaxation_steps, 0.1, 2, progress,
                          [](const Vec3&, const Vec3&, Vec3&, Vec3&, int) { return false; }),
            0);
  EXPECT_EQ(p3, points);
  Progress cancelled([](double) { return false; });
  EXPECT_EQ(relax_samples(p3, n3, area, relaxation_steps, 0.1, 2, cancelled, project), -1);
  EXPECT_EQ(p3, points);
}

// An exception in a parallel loop's body (an allocation that fails) reaches the caller; leaving an
// OpenMP region by an exception would terminate the program (exit 134).
TEST(Parallel, AnExceptionInTheBodyReachesTheCaller)
{
  for(int threads : {1, 2})
  {
    Progress progress(nullptr);
    std::atomic<int> calls{0};
    EXPECT_THROW(parallel_for(100000, threads, progress,
                              [&](std::size_t i, int) {
                                ++calls;
                                if(i == 777)
                                  throw std::bad_alloc();
                              }),
                 std::bad_alloc);
    EXPECT_LT(calls.load(), 100000) << "the loop went on after the failure";
    EXPECT_FALSE(progress.cancelled());
  }
}

// An allocation that fails during the run (past the memory guard's estimate) is the documented
// Insufficient_memory refusal, with nothing written to the output.
TEST(Pipeline, AFailedAllocationIsInsufficientMemory)
{
  struct Failing_allocation : Stage_observer
  {
    void similar_patches(const Settings&, const Patch_set&, const Point_index&,
                         const std::vector<std::vector<Match>>&) override
    {
      throw std::bad_alloc();
    }
  } fail;
  // through the public function, the observer given as the evaluation's switch
  typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
  const Cloud c = sphere(1., 2000, 21);
  std::vector<std::pair<K::Point_3, K::Vector_3>> in, out{{K::Point_3(1, 2, 3), K::Vector_3(0, 0, 1)}};
  for(std::size_t i = 0; i < c.p.size(); ++i)
    in.emplace_back(K::Point_3(c.p[i].x(), c.p[i].y(), c.p[i].z()), K::Vector_3(c.n[i].x(), c.n[i].y(), c.n[i].z()));
  Evaluation_switches switches;
  switches.observer = &fail;
  try
  {
    CGAL::super_resolve_point_set<CGAL::Parallel_tag>(
        in, std::back_inserter(out),
        CGAL::Point_set_super_resolution::parameters::number_of_threads(2)
            .evaluation_switches(switches)
            .point_map(CGAL::First_of_pair_property_map<std::pair<K::Point_3, K::Vector_3>>())
            .normal_map(CGAL::Second_of_pair_property_map<std::pair<K::Point_3, K::Vector_3>>()));
    ADD_FAILURE() << "no exception";
  }
  catch(const CGAL::Point_set_super_resolution::Insufficient_memory& e)
  {
    EXPECT_NE(std::string(e.what()).find("an allocation failed"), std::string::npos) << e.what();
  }
  EXPECT_EQ(out.size(), 1u); // nothing written
}
