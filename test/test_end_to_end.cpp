// End to end against ground truth: the protocol of doc/evaluation.md on generated shapes.

#include "psr/baselines.h"
#include "psr/cli.h"
#include "psr/evaluation.h"
#include "psr/io.h"
#include "psr/qsr.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

namespace {

struct Outcome
{
  psr::Metrics input, qsr, local_fit;
  psr::Metrics best_classical; ///< the most accurate of APSS, RIMLS, EAR and the local fit (when asked)
  std::string best_classical_name;
  psr::Metrics ear; ///< CGAL's edge-aware upsampling (when asked)
};

/// The run without stage 4b (merge_similar_samples(false), the tool's --no-merge): the tests of the
/// stages before it compare their variants on it, in a fifth of the time.
psr::Qsr_options without_merge(psr::Qsr_options o = {})
{
  o.merge_similar_samples = false;
  return o;
}

/// A textured shape whose period is `period` input spacings, 10% kept, noise `noise` of the diagonal.
Outcome evaluate(const std::string& name, std::size_t input_points, double period, psr::Qsr_options options = {},
                 double noise = 0.0001, bool classical = false)
{
  auto probe = psr::make_shape(name, 0.1, 0.);
  const double spacing = std::sqrt(probe->area() / double(input_points));
  auto shape = psr::make_shape(name, period * spacing, name == "smooth-torus" ? 0. : spacing / 3.);
  const psr::Oriented_points truth = shape->sample(10 * input_points, 21);
  psr::Degradation d;
  d.keep_fraction = 0.1;
  d.noise_fraction = noise;
  d.seed = 22;
  const psr::Oriented_points input = psr::degrade(truth, shape->diagonal(), d);
  options.output_count = 4 * input.size();
  const psr::Oriented_points out = psr::super_resolve(input, options);
  const psr::Oriented_points lf = psr::local_fit_upsample(input, out.size());
  auto dist = [&](const psr::Vec3& q) { return shape->distance(q); };
  Outcome o;
  o.input = psr::measure(input, truth, dist);
  o.qsr = psr::measure(out, truth, dist);
  o.local_fit = psr::measure(lf, truth, dist);
  o.best_classical = o.local_fit;
  o.best_classical_name = "local fit";
  if(classical)
    for(const char* method : {"apss", "rimls", "ear"})
    {
      const psr::Metrics m = psr::measure(psr::upsample(method, input, out.size()), truth, dist);
      std::printf("%s: accuracy %.3g coverage %.3g\n", method, m.accuracy, m.coverage);
      if(std::string(method) == "ear")
        o.ear = m;
      if(m.accuracy < o.best_classical.accuracy)
      {
        o.best_classical = m;
        o.best_classical_name = method;
      }
    }
  std::printf("%s period %.0f: coverage input %.3g qsr %.3g local-fit %.3g | accuracy input %.3g qsr %.3g "
              "local-fit %.3g | sizes %zu %zu %zu\n",
              name.c_str(), period, o.input.coverage, o.qsr.coverage, o.local_fit.coverage, o.input.accuracy,
              o.qsr.accuracy, o.local_fit.accuracy, o.input.size, o.qsr.size, o.local_fit.size);
  return o;
}

} // namespace

class TexturedTorus : public ::testing::TestWithParam<double>
{};

TEST_P(TexturedTorus, BeatsInterpolationAndCoversBetterThanTheInput)
{
  const Outcome o = evaluate("knurled-torus", 6000, GetParam());
  EXPECT_EQ(o.qsr.size, 4 * o.input.size);
  EXPECT_EQ(o.local_fit.size, o.qsr.size);
  EXPECT_LT(o.qsr.coverage, 0.6 * o.input.coverage);
  EXPECT_LT(o.qsr.coverage, 0.8 * o.local_fit.coverage);
  // measured (QSR / local fit), with the merge (the default since session 35): 0.00241 / 0.00422 at 2
  // spacings per period, 0.000389 / 0.00452 at 3, 0.00022 / 0.00374 at 4 (more accurate than the input
  // points, 0.00025), 0.000183 / 0.00271 at 5, 0.000157 / 0.00183 at 6; without it 0.00311, 0.00107,
  // 0.000741, 0.000571 and 0.000449 (frames over three patch radii, session 11; with the paper's frames,
  // session 10: 0.00467, 0.00176, 0.00117, 0.000711 and 0.000418, 11% less accurate than the local fit
  // at 2)
  const double period = GetParam();
  const double ratio = period >= 3 ? 0.2 : 0.75;
  EXPECT_LT(o.qsr.accuracy, ratio * o.local_fit.accuracy);
}

// From 2 spacings per period (the sampling limit, where QSR was less accurate than the local fit until
// session 11's frames, doc/results.md) to 6.
INSTANTIATE_TEST_SUITE_P(PeriodInSpacings, TexturedTorus, ::testing::Values(2., 3., 4., 5., 6.));

// Issue 9's goal at default parameters: on a texture of 2.5 to 4 input spacings per period the output is
// at most half as far from the surface as the best of APSS, RIMLS, EAR and the local fit at 0.01% noise,
// and at most 0.7 of it at 0.1%, covering the surface better than EAR. Measured on this sphere of 3,000
// points: 0.07, 0.12 and 0.24 at periods 4, 3 and 2.5 and 0.01% noise, 0.37 and 0.61 at periods 3 and 2.5
// and 0.1% (session 37, the frames' fit at most the sphere's radius, frame_fit_radius(); session 36: 0.08,
// 0.14, 0.18, 0.39 and 1.21, the merge's wide patches' frames fitted over more than the sphere's radius);
// the first four bounds fail without the merge (on 4,000 points 0.28, 0.35, 0.55 and 0.91,
// doc/results.md, session 33), the last without the bound on the frames' fit.
struct Goal
{
  double period, noise, bound;
};
class DefaultRun : public ::testing::TestWithParam<Goal>
{};

TEST_P(DefaultRun, BeatsEveryClassicalMethodWhereTheDetailRepeats)
{
  const Goal goal = GetParam();
  const Outcome o = evaluate("bumpy-sphere", 3000, goal.period, {}, goal.noise, true);
  const double ratio = o.qsr.accuracy / o.best_classical.accuracy;
  std::printf("period %.1f, noise %g%%: accuracy %.3g against %.3g (%s): %.2f; coverage %.3g\n", goal.period,
              100 * goal.noise, o.qsr.accuracy, o.best_classical.accuracy, o.best_classical_name.c_str(), ratio,
              o.qsr.coverage);
  EXPECT_LT(ratio, goal.bound);
  EXPECT_LT(o.qsr.coverage, o.ear.coverage);
}

INSTANTIATE_TEST_SUITE_P(BumpySphere, DefaultRun,
                         ::testing::Values(Goal{4., 0.0001, 0.2}, Goal{3., 0.0001, 0.3}, Goal{2.5, 0.0001, 0.45},
                                           Goal{3., 0.001, 0.7}, Goal{2.5, 0.001, 0.7}),
                         [](const ::testing::TestParamInfo<Goal>& info) {
                           // Period2_5Noise0_01: the period in spacings, the noise in percent of the diagonal
                           auto text = [](double x) {
                             std::string t = std::to_string(x);
                             t.erase(t.find_last_not_of('0') + 1);
                             if(t.back() == '.')
                               t.pop_back();
                             for(char& c : t)
                               if(c == '.')
                                 c = '_';
                             return t;
                           };
                           return "Period" + text(info.param.period) + "Noise" + text(100 * info.param.noise);
                         });

TEST(EndToEnd, SimilarPatchesImproveOnThePatchAlone)
{
  psr::Qsr_options alone;
  alone.max_similar = 0;
  const Outcome with = evaluate("knurled-torus", 6000, 4., without_merge());
  const Outcome without = evaluate("knurled-torus", 6000, 4., alone);
  EXPECT_LT(with.qsr.accuracy, without.qsr.accuracy);
}

// The comparison above (stage 3's similar patches, without the merge) gives the patch alone its own
// default grid (m_sr = m_lr, since it has no similarity weights). At the same fine grid that run and the
// patch alone are equal (knurled
// torus at 10,000 points: 0.00164 with them, 0.00163 alone): the similar patches the descriptors find
// are not aligned with the query's detail, and the kernel heights do not use them. With stage 4b (the
// `merge_similar_samples` parameter, the default since session 35: the similar patches found again on the
// fine fields in every orientation, registered on them, and their samples merged into the kernel fit) the similar
// patches beat the patch alone on equal terms (4,000 points, 0.01% noise: 0.000443 against 0.000717 at session 22's
// merge of four twins registered before they are ranked; at 6,000 points the test took over its 300 s in CI).
TEST(EndToEnd, MergedSimilarSamplesImproveOnThePatchAloneAtTheSameGrid)
{
  const Outcome m = evaluate("knurled-torus", 4000, 4.);
  psr::Qsr_options alone;
  alone.max_similar = 0;
  alone.sr_side = 13; // the grid the default run chooses on this shape
  const Outcome a = evaluate("knurled-torus", 4000, 4., alone);
  std::printf("knurled torus, 4,000 points: merged %.6f / %.6f, patch alone at 13 bins %.6f / %.6f (accuracy / "
              "coverage)\n",
              m.qsr.accuracy, m.qsr.coverage, a.qsr.accuracy, a.qsr.coverage);
  EXPECT_LT(m.qsr.accuracy, 0.85 * a.qsr.accuracy);
  EXPECT_LT(m.qsr.coverage, 1.03 * a.qsr.coverage); // covers as well: the refit changes the heights only
}

// With the merge the patches are wider (merge_patch_radius(): 5 spacings on a sphere of radius 0.6):
// the two twins merged are then true copies of the query's detail, registered finely (doc/results.md,
// session 21). On a bumpy sphere of 4,000 points at 0.01% noise the merge is then 0.28 of the error
// without it (0.000204 against 0.000735), against 0.69 over the 3 spacings of the run without it.
TEST(EndToEnd, MergedSimilarSamplesOnWiderPatchesRecoverTheDetail)
{
  const Outcome m = evaluate("bumpy-sphere", 3000, 4.);
  const Outcome d = evaluate("bumpy-sphere", 3000, 4., without_merge());
  EXPECT_LT(m.qsr.accuracy, 0.45 * d.qsr.accuracy);
  EXPECT_LT(m.qsr.accuracy, 1.5 * m.input.accuracy); // near the input's own noise (1.3 times; 3 over 3 spacings)
  EXPECT_LT(m.qsr.coverage, 1.03 * d.qsr.coverage);
}

// The frames and the shapes of the kernel. The quadric frames fitted over three patch radii (the surface
// under the detail) are measured to be 26 to 41% more accurate than the paper's over one (sinusoid-plane
// and knurled torus, 10,000 points, 4 spacings per period: 0.000334 against 0.000453, 0.000538 against
// 0.000916 with the paper's frames and the waves' nugget of before). With them, the anisotropic kernel
// (choose_anisotropy()) on a one-directional texture gains nothing at 0.01% noise since the fine fields
// are read bicubically (it gained 3 to 4% before, 20% with the paper's frames) and 20 to 25% at 0.1%
// (10,000 points: 0.00121 against 0.00152); it costs 10% on the two-directional knurled torus at 10,000
// points and 0.01% (0.000326 against 0.000293; 29% at 5,000), nothing at 0.1%: its gate is an open
// problem (doc/results.md, session 13). The waves (choose_waves()) are worth a factor two there. All of
// it on the fine fields of the patches' own samples (without the merge, whose fits leave the waves out).
TEST(EndToEnd, KernelShapesWinWhereTheDetailRepeatsAndCostNothingElsewhere)
{
  psr::Qsr_options iso = without_merge();
  iso.evaluation.anisotropic_kernel = false;
  psr::Qsr_options no_waves = without_merge();
  no_waves.evaluation.wave_kernel = false;
  psr::Qsr_options paper = without_merge();
  paper.evaluation.base_frames = false;
  const Outcome ridges = evaluate("sinusoid-plane", 5000, 4., without_merge());
  const Outcome ridges_iso = evaluate("sinusoid-plane", 5000, 4., iso);
  const Outcome ridges_paper = evaluate("sinusoid-plane", 5000, 4., paper);
  EXPECT_LT(ridges.qsr.accuracy, 1.02 * ridges_iso.qsr.accuracy);
  EXPECT_LT(ridges.qsr.coverage, 1.02 * ridges_iso.qsr.coverage);
  const Outcome noisy_ridges = evaluate("sinusoid-plane", 5000, 4., without_merge(), 0.001);
  const Outcome noisy_ridges_iso = evaluate("sinusoid-plane", 5000, 4., iso, 0.001);
  EXPECT_LT(noisy_ridges.qsr.accuracy, 0.9 * noisy_ridges_iso.qsr.accuracy);
  EXPECT_LT(ridges.qsr.accuracy, 0.85 * ridges_paper.qsr.accuracy);
  EXPECT_LT(ridges.qsr.coverage, 1.01 * ridges_paper.qsr.coverage);
  const Outcome crate = evaluate("knurled-torus", 5000, 4., without_merge());
  const Outcome crate_no_waves = evaluate("knurled-torus", 5000, 4., no_waves);
  const Outcome crate_iso = evaluate("knurled-torus", 5000, 4., iso);
  const Outcome crate_paper = evaluate("knurled-torus", 5000, 4., paper);
  EXPECT_LT(crate.qsr.accuracy, 0.6 * crate_no_waves.qsr.accuracy);
  EXPECT_LT(crate.qsr.coverage, 1.02 * crate_no_waves.qsr.coverage);
  EXPECT_LT(crate.qsr.accuracy, 1.35 * crate_iso.qsr.accuracy);
  EXPECT_LT(crate.qsr.accuracy, 0.8 * crate_paper.qsr.accuracy);
  EXPECT_LT(crate.qsr.coverage, 1.01 * crate_paper.qsr.coverage);
}

// No texture: super-resolution must not hallucinate detail, and an untextured shape is never less
// accurate than APSS (issue 9): the default run against the classical methods, at 0.01% and 0.1% noise,
// and no less accurate than the run without the merge (it is that run: the merge is off).
TEST(EndToEnd, SmoothShapeIsNotDegraded)
{
  for(double noise : {0.0001, 0.001})
  {
    const Outcome o = evaluate("smooth-torus", 4000, 4., {}, noise, true);
    EXPECT_LT(o.qsr.coverage, o.input.coverage) << "noise " << noise;
    EXPECT_LT(o.qsr.accuracy, o.best_classical.accuracy) << "noise " << noise << ": " << o.best_classical_name;
    EXPECT_LT(o.qsr.coverage, 1.05 * o.ear.coverage) << "noise " << noise;
    EXPECT_LT(o.qsr.p99, 3 * o.local_fit.p99) << "noise " << noise;
    // a similar patch that does not make a patch more accurate is not used: the scan has no detail
    // (its own samples choose the smoothest kernel), and the default run is the run without the merge
    EXPECT_EQ(o.qsr.accuracy, evaluate("smooth-torus", 4000, 4., without_merge(), noise).qsr.accuracy)
        << "noise " << noise;
  }
  // nor take its noise for waves (stage 4's fine fields, the ones the merge starts from)
  psr::Qsr_options no_waves = without_merge();
  no_waves.evaluation.wave_kernel = false;
  EXPECT_LT(evaluate("smooth-torus", 4000, 4., without_merge()).qsr.accuracy,
            1.03 * evaluate("smooth-torus", 4000, 4., no_waves).qsr.accuracy);
}

// Issue 9's goal on the textured mesh: the 8-vertex cube under the egg-crate texture (4,000 points, 3 spacings
// per period, 0.01% noise), whose 90-degree edges were where its error was (65% of it within 1.5 spacings of an
// edge, every field 2.4 times less accurate there; doc/results.md, session 46). Across a crease the fine
// fields are the crease's heights plus a shorter kernel's fit of the rest (crease_parameters()); without
// it the cube was 0.59 of RIMLS, with the shorter kernel alone 0.50 (session 46), with both 0.44 (session 47).
TEST(EndToEnd, TexturedCubeIsHalfAsFarFromTheSurfaceAsTheBestClassicalMethod)
{
  const std::string path = testing::TempDir() + "psr_egg_crate_cube.off";
  {
    std::ofstream off(path);
    off << "OFF\n8 6 0\n";
    for(int z : {-1, 1})
      for(int y : {-1, 1})
        for(int x : {-1, 1})
          off << x << ' ' << y << ' ' << z << '\n';
    off << "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  }
  const Outcome o = evaluate("mesh:" + path, 4000, 3., {}, 0.0001, true);
  psr::Qsr_options no_creases;
  no_creases.evaluation.crease_kernel = false;
  const Outcome without = evaluate("mesh:" + path, 4000, 3., no_creases);
  std::remove(path.c_str());
  const double ratio = o.qsr.accuracy / o.best_classical.accuracy;
  std::printf("egg-crate cube: accuracy %.3g against %.3g (%s): %.2f; without the creases' fields %.3g (%.2f); "
              "coverage %.3g (EAR %.3g)\n",
              o.qsr.accuracy, o.best_classical.accuracy, o.best_classical_name.c_str(), ratio, without.qsr.accuracy,
              without.qsr.accuracy / o.best_classical.accuracy, o.qsr.coverage, o.ear.coverage);
  // measured 0.00114 against RIMLS's 0.00259 (0.44), without 0.00166: bounds 0.5 (issue 9's goal) and 0.8
  EXPECT_LT(ratio, 0.5);
  EXPECT_LT(o.qsr.accuracy, 0.8 * without.qsr.accuracy);
  EXPECT_LT(o.qsr.coverage, o.ear.coverage);
}

// The crease treatment costs nothing where there is no crease: on the sinusoid cylinder (4,000 points, 4
// spacings per period, 0.01% noise) the crease test with one bound (0.7 spacings off the frame, a kink's ratio of
// 2.5) took a fifth of the merge's 6-spacing patches, which a kink explains 2.6 to 4.5 times better (and more)
// than a smooth bend, and the cylinder was twice less accurate than without the treatment in this sampling
// (0.000237 against 0.00012; 1.5 times in the benchmark's); with the two bounds (crease_min_offset,
// crease_near_offset) 0.000121, with a near ratio of 5 rather than 7 0.000126 (doc/results.md, session 49).
TEST(EndToEnd, TheRidgesOfATexturedCylinderAreNoCreases)
{
  const Outcome o = evaluate("sinusoid-cylinder", 4000, 4., {}, 0.0001);
  psr::Qsr_options no_creases;
  no_creases.evaluation.crease_kernel = false;
  const Outcome without = evaluate("sinusoid-cylinder", 4000, 4., no_creases, 0.0001);
  std::printf("sinusoid cylinder: accuracy %.4g, without the creases' fields %.4g\n", o.qsr.accuracy,
              without.qsr.accuracy);
  EXPECT_LT(o.qsr.accuracy, 1.03 * without.qsr.accuracy);
}

// Stage 6's Lloyd steps (relax_samples()): the eliminated candidates are a Poisson-disk set, not an even
// one, and on the egg-crate cube's faces they covered the surface 5% worse than EAR; moved to the centroids
// of their Voronoi cells and projected again they cover it better at the same accuracy (doc/results.md,
// session 47).
TEST(EndToEnd, LloydStepsCoverTheSurfaceMoreEvenlyAtTheSameAccuracy)
{
  psr::Qsr_options no_relaxation = without_merge();
  no_relaxation.evaluation.relaxation = false;
  const Outcome with = evaluate("knurled-torus", 4000, 3., without_merge());
  const Outcome without = evaluate("knurled-torus", 4000, 3., no_relaxation);
  std::printf("knurled torus without the merge, with / without the Lloyd steps: coverage %.4g / %.4g, accuracy "
              "%.4g / %.4g\n",
              with.qsr.coverage, without.qsr.coverage, with.qsr.accuracy, without.qsr.accuracy);
  EXPECT_EQ(with.qsr.size, without.qsr.size);
  EXPECT_LT(with.qsr.coverage, 0.97 * without.qsr.coverage);
  EXPECT_LT(with.qsr.accuracy, 1.02 * without.qsr.accuracy);
}

// A similar patch that does not make a patch more accurate must not be used. The similar patches'
// samples as the kernel's prior mean, admitted patch by patch by leave-one-out, made the untextured torus
// 12% less accurate at 0.01% noise and 28% at 0.1% (10,000 points, doc/results.md, session 12), and
// the textures no more accurate: they are off by default, and this fails if they come back. Measured
// here (without / with the prior): smooth torus 0.000856 / 0.00101 at 0.1% noise, 0.00015 / 0.000146 at
// 0.01% (the one case where the prior helped, by 3%), knurled torus 0.000781 / 0.000784.
TEST(EndToEnd, SimilarPatchesThatDoNotHelpAreNotUsed)
{
  psr::Qsr_options prior = without_merge();
  prior.evaluation.similar_prior = true;
  for(double noise : {0.0001, 0.001})
  {
    const Outcome o = evaluate("smooth-torus", 4000, 4., without_merge(), noise);
    const Outcome p = evaluate("smooth-torus", 4000, 4., prior, noise);
    // at 0.1% noise 0.904 of the prior's error since the projection averages 16 patches (under 0.9 with
    // 8, which left the prior's errors less averaged; doc/results.md, session 24)
    EXPECT_LT(o.qsr.accuracy, (noise > 0.0005 ? 0.95 : 1.05) * p.qsr.accuracy) << "noise " << noise;
    EXPECT_LT(o.qsr.coverage, 1.01 * p.qsr.coverage) << "noise " << noise;
  }
  const Outcome t = evaluate("knurled-torus", 5000, 4., without_merge());
  const Outcome tp = evaluate("knurled-torus", 5000, 4., prior);
  EXPECT_LT(t.qsr.accuracy, 1.02 * tp.qsr.accuracy);
}

/// Multi-scan (issue 11): `scans` partial scans of a textured shape (psr::make_multi_scan(): each seen from its own
/// direction, 10% (the others 7.5 to 12.5%) of a truth of 10 `input_points` points over the whole surface, its own
/// noise and pose), the target super-resolved alone and with the others (`sources` added as further scans, each other
/// scan moved again by a turn of `motion` radians), to the same output size.
struct Scans_outcome
{
  psr::Metrics alone, together;
  psr::Report report;
};

Scans_outcome evaluate_scans(const std::string& name, std::size_t input_points, double period, std::size_t scans,
                             double noise, const std::vector<psr::Oriented_points>& sources = {}, double motion = 0,
                             bool alone = true)
{
  auto probe = psr::make_shape(name, 0.1, 0.);
  const double spacing = std::sqrt(probe->area() / double(input_points));
  auto shape = psr::make_shape(name, period * spacing, spacing / 3.);
  const psr::Oriented_points truth = shape->sample(10 * input_points, 21);
  psr::Multi_scan_options mo;
  mo.scans = scans;
  mo.noise_fraction = noise;
  mo.seed = 5;
  mo.smoothing_radius = 2. * period * spacing;
  psr::Multi_scan data = psr::make_multi_scan(truth, shape->diagonal(), mo);
  data.scans.insert(data.scans.end(), sources.begin(), sources.end());
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(motion, psr::Vec3(1., 2., 3.).normalized()).toRotationMatrix();
  for(std::size_t k = 1; k < data.scans.size(); ++k)
    for(psr::Oriented_point& q : data.scans[k])
    {
      q.p = turn * q.p + psr::Vec3(motion, -2. * motion, 0.);
      q.n = turn * q.n;
    }
  psr::Qsr_options options;
  options.output_count = 4 * data.scans[0].size();
  auto dist = [&](const psr::Vec3& q) { return shape->distance(q); };
  Scans_outcome o;
  if(alone)
    o.alone = psr::measure(psr::super_resolve(data.scans[0], options), data.target_truth, dist);
  o.together = psr::measure(psr::super_resolve_scans(data.scans, options, &o.report), data.target_truth, dist);
  std::printf("%s period %.1f, %zu scans (%zu points in the target): accuracy %.4g alone, %.4g with the others; "
              "coverage %.4g, %.4g; similar patches merged per scan:",
              name.c_str(), period, data.scans.size(), data.scans[0].size(), o.alone.accuracy, o.together.accuracy,
              o.alone.coverage, o.together.coverage);
  for(const auto& scan : o.report.scans)
    std::printf(" %zu", scan.number_of_merged_similar_patches);
  std::printf("\n");
  return o;
}

// Multi-scan (issue 11, the paper's sections 3 and 7): three other partial scans of a bumpy sphere, each in its own
// pose, density and noise, lend their patches to the target's merge. Measured (2,140 points in the target, 4x, 0.01%
// noise): 0.00114 -> 0.000789 at 2.5 spacings per period (0.69), 0.000431 -> 0.000356 at 3 (0.82), 0.000186 ->
// 0.000176 at 4 (0.95: the target alone is already near its noise), coverage the same (doc/results.md, session 48).
// The other scans' poses do not matter (the descriptors are intrinsic): moved again, the accuracy is the same to
// rounding (their descriptors' floating-point roundings change a few choices).
TEST(MultiScan, OtherScansMakeTheTargetMoreAccurateWhateverTheirPoses)
{
  const Scans_outcome o = evaluate_scans("bumpy-sphere", 6000, 3., 4, 0.0001);
  EXPECT_LT(o.together.accuracy, 0.9 * o.alone.accuracy);
  EXPECT_LT(o.together.coverage, 1.01 * o.alone.coverage);
  ASSERT_EQ(o.report.scans.size(), 4u);
  for(const auto& scan : o.report.scans)
    EXPECT_GT(scan.number_of_merged_similar_patches, 100u) << "scan " << scan.scan_index;
  const Scans_outcome moved = evaluate_scans("bumpy-sphere", 6000, 3., 4, 0.0001, {}, 2.1, false);
  EXPECT_NEAR(moved.together.accuracy, o.together.accuracy, 0.01 * o.together.accuracy);
  EXPECT_NEAR(moved.together.coverage, o.together.coverage, 0.01 * o.together.coverage);
}

// A scan of an unrelated untextured shape (a smooth torus) added as a source changes nothing measurable: its patches
// are not similar to the target's, and a twin is kept only where it predicts the target's own samples.
TEST(MultiScan, AnUnrelatedUntexturedScanChangesNothing)
{
  auto torus = psr::make_shape("smooth-torus", 0., 0.);
  psr::Degradation d;
  d.keep_fraction = 0.1;
  d.noise_fraction = 0.0001;
  d.seed = 3;
  const psr::Oriented_points unrelated = psr::degrade(torus->sample(30000, 4), torus->diagonal(), d);
  const Scans_outcome o = evaluate_scans("bumpy-sphere", 6000, 3., 1, 0.0001, {unrelated});
  EXPECT_NEAR(o.together.accuracy, o.alone.accuracy, 0.02 * o.alone.accuracy);
  EXPECT_NEAR(o.together.coverage, o.alone.coverage, 0.01 * o.alone.coverage);
  ASSERT_EQ(o.report.scans.size(), 2u);
}

TEST(EndToEnd, FilesRoundTrip)
{
  auto shape = psr::make_shape("bumpy-sphere", 0.1, 0.01);
  const psr::Oriented_points pts = shape->sample(500, 3);
  for(const std::string ext : {".xyz", ".ply"})
  {
    const std::string path = ::testing::TempDir() + "/roundtrip" + ext;
    psr::write_point_set(path, pts);
    const psr::Read_result r = psr::read_point_set(path);
    ASSERT_TRUE(r.has_normals);
    ASSERT_EQ(r.points.size(), pts.size());
    for(std::size_t i = 0; i < pts.size(); ++i)
    {
      ASSERT_LT((r.points[i].p - pts[i].p).norm(), 1e-6);
      ASSERT_LT((r.points[i].n - pts[i].n).norm(), 1e-6);
    }
    std::remove(path.c_str());
  }
  EXPECT_THROW(psr::read_point_set("/nonexistent/file.xyz"), psr::File_error);
  EXPECT_THROW(psr::read_point_set(::testing::TempDir()), psr::File_error);
  EXPECT_THROW(psr::write_point_set("/nonexistent-dir/out.xyz", pts), psr::File_error);
}

TEST(Fuzz, ReadersNeverCrashOnMangledFiles)
{
  // a bounded, seeded corpus: valid files, truncated, bytes flipped, garbage; every read either succeeds
  // or throws File_error
  auto shape = psr::make_shape("bumpy-sphere", 0.1, 0.01);
  const psr::Oriented_points pts = shape->sample(300, 4);
  const std::string dir = ::testing::TempDir();
  std::mt19937 rng(5);
  std::vector<std::string> seeds;
  for(const std::string ext : {".xyz", ".ply"})
  {
    const std::string path = dir + "/seed" + ext;
    psr::write_point_set(path, pts);
    std::ifstream in(path, std::ios::binary);
    seeds.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  seeds.push_back("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  int reads = 0, errors = 0;
  for(int k = 0; k < 300; ++k)
  {
    const std::size_t which = k % seeds.size();
    std::string data = seeds[which];
    switch(k % 5)
    {
    case 0:
      data.resize(rng() % (data.size() + 1));
      break;
    case 1:
      for(int f = 0; f < 20; ++f)
        data[rng() % data.size()] = static_cast<char>(rng());
      break;
    case 2:
      data.insert(rng() % data.size(), "garbage 1 2 nan inf -\n\x01\xff");
      break;
    case 3:
      data = std::string(rng() % 2000, '\0');
      for(char& c : data)
        c = static_cast<char>(rng());
      break;
    default:
      break;
    }
    const std::string ext = which == 0 ? ".xyz" : which == 1 ? ".ply" : ".off";
    const std::string path = dir + "/fuzz" + std::to_string(k) + ext;
    {
      std::ofstream out(path, std::ios::binary);
      out << data;
    }
    try
    {
      const psr::Read_result r = psr::read_point_set(path);
      ++reads;
      for(const auto& p : r.points)
        (void)p.p.sum();
    }
    catch(const psr::File_error&)
    {
      ++errors;
    }
    std::remove(path.c_str());
  }
  EXPECT_EQ(reads + errors, 300);
  EXPECT_GT(errors, 0);
  EXPECT_GT(reads, 0);
}

namespace {
const std::string corpus = PSR_SOURCE_DIR "/test/fuzz/corpus/";
}

TEST(Fuzz, CorpusFilesAreReadOrRefusedAsDocumented)
{
  struct Expected
  {
    const char* file;
    long long points; // -1: refused with File_error
    bool normals;
    std::size_t skipped;
  };
  const std::vector<Expected> cases{{"xyz/sphere.xyz", 60, true, 0},
                                    {"xyz/sphere_no_normals.xyz", 60, false, 0},
                                    {"xyz/empty.xyz", 0, false, 0},
                                    {"xyz/one_point.xyz", 1, true, 0},
                                    {"xyz/few_points.xyz", 5, true, 0},
                                    {"xyz/identical.xyz", 30, true, 0},
                                    {"xyz/collinear.xyz", 40, true, 0},
                                    {"xyz/plane.xyz", 64, true, 0},
                                    {"xyz/duplicates.xyz", 60, true, 0},
                                    {"xyz/nan_inf.xyz", 50, true, 0},
                                    {"xyz/zero_normals.xyz", 50, true, 0},
                                    {"xyz/all_zero_normals.xyz", 40, false, 0},
                                    {"xyz/unoriented.xyz", 60, true, 0},
                                    {"xyz/offset_1e7.xyz", 60, true, 0},
                                    {"xyz/scaled_1e-6.xyz", 60, true, 0},
                                    {"xyz/scaled_1e6.xyz", 60, true, 0},
                                    {"xyz/outliers.xyz", 63, true, 0},
                                    // two 3-column lines among the 6-column ones: every point, no normals
                                    {"xyz/garbage.xyz", 43, false, 3},
                                    {"xyz/colours.xyz", 60, false, 0}, // columns 4 to 6 are colours
                                    {"xyz/mixed_columns.xyz", 60, false, 0},
                                    {"xyz/bom.xyz", 60, true, 0},
                                    {"ply/ascii.ply", 40, true, 0},
                                    {"ply/no_normals.ply", 40, false, 0},
                                    {"ply/extra_properties.ply", 40, true, 0},
                                    {"ply/binary.ply", 30, true, 0},
                                    {"ply/truncated.ply", -1, false, 0},
                                    {"ply/binary_truncated.ply", -1, false, 0},
                                    {"ply/huge_count.ply", -1, false, 0},
                                    {"ply/bad_header.ply", -1, false, 0},
                                    {"ply/extra_token.ply", -1, false, 0},   // one vertex line too long
                                    {"ply/more_vertices.ply", -1, false, 0}, // more than the header says
                                    {"ply/binary_more_vertices.ply", -1, false, 0},
                                    {"off/points.off", 30, false, 0},
                                    {"off/mesh.off", 4, false, 0},
                                    {"off/truncated.off", -1, false, 0},
                                    {"off/huge_count.off", -1, false, 0},
                                    {"off/coff.off", 60, false, 0},
                                    {"off/noff.off", 60, true, 0},
                                    {"off/one_line.off", 60, false, 0},
                                    {"off/4off.off", -1, false, 0}};
  for(const Expected& e : cases)
  {
    SCOPED_TRACE(e.file);
    if(e.points < 0)
    {
      EXPECT_THROW(psr::read_point_set(corpus + e.file), psr::File_error);
      continue;
    }
    const psr::Read_result r = psr::read_point_set(corpus + e.file);
    EXPECT_EQ(static_cast<long long>(r.points.size()), e.points);
    EXPECT_EQ(r.has_normals, e.normals);
    EXPECT_EQ(r.skipped_lines, e.skipped);
  }
  // what the reader did in place of the file's columns is said
  for(const char* f : {"xyz/garbage.xyz", "xyz/colours.xyz", "xyz/mixed_columns.xyz"})
    EXPECT_EQ(psr::read_point_set(corpus + f).warnings.size(), 1u) << f;
  EXPECT_TRUE(psr::read_point_set(corpus + "xyz/sphere.xyz").warnings.empty());
  // the points of a NOFF file are those of its .xyz, with their normals
  const psr::Read_result noff = psr::read_point_set(corpus + "off/noff.off");
  const psr::Read_result xyz = psr::read_point_set(corpus + "xyz/sphere.xyz");
  ASSERT_EQ(noff.points.size(), xyz.points.size());
  for(std::size_t i = 0; i < xyz.points.size(); ++i)
  {
    EXPECT_EQ(noff.points[i].p, xyz.points[i].p);
    EXPECT_EQ(noff.points[i].n, xyz.points[i].n);
  }
  // refusals name the line
  std::string refusal;
  try
  {
    psr::read_point_set(corpus + "ply/extra_token.ply");
  }
  catch(const psr::File_error& e)
  {
    refusal = e.what();
  }
  EXPECT_NE(refusal.find("line 21 holds 7 numbers"), std::string::npos) << refusal;
}

// The tool's path on each .xyz of the corpus: refused with a documented error, or points on the unit
// sphere (scaled and offset as the file is) with unit normals pointing outwards.
TEST(Fuzz, CorpusPointSetsAreSuperResolvedOrRefused)
{
  struct Expected
  {
    const char* file;
    bool refused;
    double scale, offset;
  };
  const std::vector<Expected> cases{{"sphere.xyz", false, 1, 0},
                                    {"sphere_no_normals.xyz", false, 1, 0},
                                    {"empty.xyz", true, 1, 0},
                                    {"one_point.xyz", true, 1, 0},
                                    {"few_points.xyz", true, 1, 0},
                                    {"identical.xyz", true, 1, 0},
                                    {"collinear.xyz", true, 1, 0},
                                    {"duplicates.xyz", false, 1, 0},
                                    {"nan_inf.xyz", false, 1, 0},
                                    {"zero_normals.xyz", false, 1, 0},
                                    {"all_zero_normals.xyz", false, 1, 0},
                                    {"unoriented.xyz", false, 1, 0},
                                    {"offset_1e7.xyz", false, 1, 1e7},
                                    {"scaled_1e-6.xyz", false, 1e-6, 0},
                                    {"scaled_1e6.xyz", false, 1e6, 0},
                                    {"outliers.xyz", false, 1, 0},
                                    {"garbage.xyz", false, 1, 0}};
  for(const Expected& e : cases)
  {
    SCOPED_TRACE(e.file);
    bool refused = false;
    psr::Oriented_points out;
    try
    {
      psr::Read_result r = psr::read_point_set(corpus + "xyz/" + e.file);
      psr::prepare_points(r, false, e.file);
      psr::Qsr_options o;
      o.output_count = 200;
      out = psr::super_resolve(r.points, o);
    }
    catch(const psr::File_error&)
    {
      refused = true;
    }
    catch(const CGAL::Point_set_super_resolution::Super_resolution_error&)
    {
      refused = true;
    }
    EXPECT_EQ(refused, e.refused);
    if(refused)
      continue;
    ASSERT_FALSE(out.empty());
    std::size_t off_sphere = 0, inwards = 0;
    for(const psr::Oriented_point& p : out)
    {
      ASSERT_TRUE(p.p.allFinite());
      ASSERT_NEAR(p.n.norm(), 1., 1e-9);
      const psr::Vec3 c = (p.p - psr::Vec3::Constant(e.offset)) / e.scale;
      off_sphere += std::abs(c.norm() - 1.) > 0.15;
      inwards += p.n.dot(c) < 0;
    }
    // 60 points on a sphere are a coarse scan: most of the output is near it, and oriented outwards
    // (the few outliers of outliers.xyz may carry some output with them)
    EXPECT_LT(off_sphere, out.size() / 10) << e.file;
    EXPECT_LT(inwards, out.size() / 10) << e.file;
  }
}
