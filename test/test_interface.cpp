// The public function: named parameters, errors, cancellation, determinism.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>
#include <CGAL/super_resolve_point_set.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <tuple>

namespace {
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef std::pair<K::Point_3, K::Vector_3> PN;
namespace PSR = CGAL::Point_set_super_resolution;
const double pi = 3.14159265358979323846;

std::vector<PN> bumpy_sphere(std::size_t n, unsigned seed, double amplitude = 0.01, double noise = 0.)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> G(0, 1);
  std::vector<PN> v;
  for(std::size_t i = 0; i < n; ++i)
  {
    K::Vector_3 d(G(rng), G(rng), G(rng));
    d = d / std::sqrt(d.squared_length());
    double r = 1. + amplitude * std::cos(20 * d.x()) * std::cos(20 * d.y()) * std::cos(20 * d.z());
    if(noise > 0)
      r += noise * G(rng);
    v.emplace_back(CGAL::ORIGIN + r * d, d);
  }
  return v;
}

template <typename NP> std::vector<PN> run(const std::vector<PN>& in, const NP& np)
{
  std::vector<PN> out;
  CGAL::super_resolve_point_set<CGAL::Parallel_tag>(in, std::back_inserter(out), np);
  return out;
}

auto maps()
{
  return PSR::parameters::default_values();
}

#define EXPECT_INVALID_PARAMETER(expr, name)                                                                           \
  try                                                                                                                  \
  {                                                                                                                    \
    expr;                                                                                                              \
    ADD_FAILURE() << "no exception for " << name;                                                                      \
  }                                                                                                                    \
  catch(const PSR::Invalid_parameter& e)                                                                               \
  {                                                                                                                    \
    EXPECT_EQ(e.parameter(), name);                                                                                    \
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();                                        \
  }

#define EXPECT_INVALID_INPUT(expr)                                                                                     \
  try                                                                                                                  \
  {                                                                                                                    \
    expr;                                                                                                              \
    ADD_FAILURE() << "no exception";                                                                                   \
  }                                                                                                                    \
  catch(const PSR::Invalid_input& e)                                                                                   \
  {                                                                                                                    \
    EXPECT_NE(std::string(e.what()).find("invalid input"), std::string::npos);                                         \
  }

const CGAL::First_of_pair_property_map<PN> pm;
const CGAL::Second_of_pair_property_map<PN> nm;
} // namespace

TEST(Interface, InvalidParametersNameThemselves)
{
  const auto in = bumpy_sphere(2000, 1);
  EXPECT_INVALID_PARAMETER(run(in, PSR::parameters::patch_radius(-1.).point_map(pm).normal_map(nm)), "patch_radius");
  EXPECT_INVALID_PARAMETER(run(in, PSR::parameters::patch_radius(0.).point_map(pm).normal_map(nm)), "patch_radius");
  EXPECT_INVALID_PARAMETER(
      run(in,
          PSR::parameters::similarity_radius(std::numeric_limits<double>::quiet_NaN()).point_map(pm).normal_map(nm)),
      "similarity_radius");
  EXPECT_INVALID_PARAMETER(run(in, PSR::parameters::number_of_low_resolution_bins(0).point_map(pm).normal_map(nm)),
                           "number_of_low_resolution_bins");
  EXPECT_INVALID_PARAMETER(run(in, PSR::parameters::number_of_super_resolution_bins(1).point_map(pm).normal_map(nm)),
                           "number_of_super_resolution_bins");
  EXPECT_INVALID_PARAMETER(
      run(in,
          PSR::parameters::number_of_low_resolution_bins(8).number_of_super_resolution_bins(4).point_map(pm).normal_map(
              nm)),
      "number_of_super_resolution_bins");
  EXPECT_INVALID_PARAMETER(run(in, maps().point_map(pm).normal_map(nm).number_of_output_points(-5)),
                           "number_of_output_points");
}

TEST(Interface, InputsWithoutASurfaceAreRefused)
{
  const auto np = PSR::parameters::default_values().point_map(pm).normal_map(nm);
  EXPECT_INVALID_INPUT(run(std::vector<PN>(), np));
  EXPECT_INVALID_INPUT(run(std::vector<PN>(1, PN(K::Point_3(0, 0, 0), K::Vector_3(0, 0, 1))), np));
  EXPECT_INVALID_INPUT(run(bumpy_sphere(5, 2), np));
  EXPECT_INVALID_INPUT(run(std::vector<PN>(100, PN(K::Point_3(1, 2, 3), K::Vector_3(0, 0, 1))), np));
  std::vector<PN> line;
  for(int i = 0; i < 200; ++i)
    line.emplace_back(K::Point_3(0.01 * i, 0.02 * i, 0), K::Vector_3(0, 0, 1));
  EXPECT_INVALID_INPUT(run(line, np));
  // zero or non-finite normals are dropped: all of them leaves nothing
  std::vector<PN> zero = bumpy_sphere(500, 3);
  for(PN& p : zero)
    p.second = K::Vector_3(0, 0, 0);
  EXPECT_INVALID_INPUT(run(zero, np));
  // a patch radius far below the spacing leaves no patch
  EXPECT_INVALID_INPUT(run(bumpy_sphere(2000, 4), PSR::parameters::patch_radius(1e-6).point_map(pm).normal_map(nm)));
}

// The reason given is the input's: distinct points at extreme scales are not "identical", a patch larger
// than the object is said to be so, and a tiny radius is printed with its digits (not "0.000000").
TEST(Interface, RefusalsSayTheReasonWithItsFigures)
{
  const auto np = PSR::parameters::default_values().point_map(pm).normal_map(nm);
  const auto message = [](auto&& f) {
    try
    {
      f();
    }
    catch(const PSR::Invalid_input& e)
    {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  const std::vector<PN> sphere = bumpy_sphere(300, 5);
  for(double scale : {1e305, 1e-310, 1e40, 1e-50})
  {
    std::vector<PN> scaled;
    for(const PN& p : sphere)
      scaled.emplace_back(CGAL::ORIGIN + scale * (p.first - CGAL::ORIGIN), p.second);
    const std::string m = message([&] { run(scaled, np); });
    EXPECT_NE(m.find("the points span"), std::string::npos) << scale << ": " << m;
    EXPECT_NE(m.find("rescale"), std::string::npos) << scale << ": " << m;
  }
  const std::string large =
      message([&] { run(sphere, PSR::parameters::patch_radius(50.).point_map(pm).normal_map(nm)); });
  EXPECT_NE(large.find("larger than the point set"), std::string::npos) << large;
  const std::string tiny =
      message([&] { run(sphere, PSR::parameters::patch_radius(1e-9).point_map(pm).normal_map(nm)); });
  EXPECT_NE(tiny.find("(1e-09)"), std::string::npos) << tiny;
}

TEST(Interface, ReportAndOrientedOutput)
{
  const auto in = bumpy_sphere(1000, 5);
  PSR::Super_resolution_report report;
  std::vector<PN> bad = in;
  bad[7].first = K::Point_3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  bad[9].second = K::Vector_3(0, 0, 0);
  const auto out =
      run(bad, PSR::parameters::report(&report).point_map(pm).normal_map(nm).number_of_output_points(3000));
  EXPECT_EQ(out.size(), 3000u);
  EXPECT_EQ(report.number_of_dropped_points, 2u);
  EXPECT_EQ(report.number_of_output_points, 3000u);
  EXPECT_GT(report.patch_radius, 0);
  EXPECT_GE(report.number_of_super_resolution_bins, report.number_of_low_resolution_bins);
  EXPECT_FALSE(report.cancelled);
  // a clean detail: least-squares frames (its residual is under 0.3 spacings)
  EXPECT_GT(report.median_frame_residual, 0.);
  EXPECT_LT(report.median_frame_residual, 0.3);
  EXPECT_TRUE(report.robust);
  EXPECT_FALSE(report.robust_frames);
  // the frames' fit: three patch radii, but no wider than the sphere's radius, 1 (frame_fit_radius())
  EXPECT_GT(report.frame_radius, report.patch_radius);
  EXPECT_LT(report.frame_radius, 3 * report.patch_radius);
  EXPECT_LT(report.frame_radius, 1.);
  for(const PN& p : out)
  {
    const K::Vector_3 radial = p.first - CGAL::ORIGIN;
    ASSERT_GT(p.second * radial, 0.5 * std::sqrt(radial.squared_length())) << "normal not oriented outwards";
    ASSERT_NEAR(std::sqrt(radial.squared_length()), 1., 0.05);
  }
}

// Heavy noise (0.8 spacings along the normals): L1 frames, unless `robust` is off.
TEST(Interface, FramesAreL1UnderHeavyNoiseOnly)
{
  const std::size_t n = 1500;
  std::vector<PN> in = bumpy_sphere(n, 6);
  std::mt19937 rng(7);
  std::normal_distribution<double> G(0, 1);
  const double spacing = std::sqrt(4 * 3.14159265358979323846 / double(n));
  for(PN& p : in)
    p.first = p.first + (0.8 * spacing * G(rng)) * p.second;
  for(bool robust : {true, false})
  {
    PSR::Super_resolution_report report;
    run(in, PSR::parameters::report(&report)
                .robust(robust)
                .merge_similar_samples(false)
                .point_map(pm)
                .normal_map(nm)
                .number_of_output_points(n));
    EXPECT_GT(report.median_frame_residual, 0.5);
    EXPECT_EQ(report.robust_frames, robust);
  }
}

TEST(Interface, CancellationWritesNothing)
{
  const auto in = bumpy_sphere(1500, 6);
  PSR::Super_resolution_report report;
  int calls = 0;
  const auto out = run(in, PSR::parameters::report(&report).point_map(pm).normal_map(nm).callback(
                               std::function<bool(double)>([&](double f) {
                                 ++calls;
                                 return f < 0.3;
                               })));
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(report.cancelled);
  EXPECT_GT(calls, 0);
}

TEST(Interface, CancellationDuringResamplingStopsAtOnce)
{
  const auto in = bumpy_sphere(1500, 6);
  PSR::Super_resolution_report report;
  int calls_after_cancel = 0;
  bool cancelled = false;
  // the resampling's cancellation, after the fine fields of the run without the merge (a fifth of the time)
  const auto out =
      run(in, PSR::parameters::report(&report).merge_similar_samples(false).point_map(pm).normal_map(nm).callback(
                  std::function<bool(double)>([&](double f) {
                    if(cancelled)
                      ++calls_after_cancel;
                    cancelled = cancelled || f > 0.96; // within the resampling stage
                    return !cancelled;
                  })));
  EXPECT_TRUE(cancelled);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(report.cancelled);
  EXPECT_EQ(calls_after_cancel, 0);
}

TEST(Interface, UnorientedNormalsAreRefused)
{
  std::vector<PN> in = bumpy_sphere(1500, 11);
  PSR::Super_resolution_report report;
  // the orientation is measured before any fit: the runs without the merge, in a fifth of the time
  const auto np =
      PSR::parameters::merge_similar_samples(false).point_map(pm).normal_map(nm).number_of_output_points(1500);
  run(in, np.report(&report));
  EXPECT_LT(report.orientation_conflict_fraction, 0.001);
  // a few flipped normals are tolerated
  std::mt19937 rng(12);
  std::vector<PN> few = in;
  for(std::size_t i = 0; i < few.size(); i += 50)
    few[i].second = -few[i].second;
  run(few, np.report(&report));
  EXPECT_GT(report.orientation_conflict_fraction, 0.01);
  EXPECT_LT(report.orientation_conflict_fraction, PSR::maximum_orientation_conflict_fraction);
  // random signs are not
  for(PN& p : in)
    if(rng() % 2)
      p.second = -p.second;
  try
  {
    run(in, PSR::parameters::default_values().point_map(pm).normal_map(nm));
    ADD_FAILURE() << "unoriented normals accepted";
  }
  catch(const PSR::Invalid_input& e)
  {
    EXPECT_NE(std::string(e.what()).find("not consistently oriented"), std::string::npos) << e.what();
  }
}

TEST(Interface, ProgressIsMonotoneAndReachesOne)
{
  const auto in = bumpy_sphere(1000, 7);
  std::vector<double> seen;
  run(in, PSR::parameters::default_values().point_map(pm).normal_map(nm).callback(
              std::function<bool(double)>([&](double f) {
                seen.push_back(f);
                return true;
              })));
  ASSERT_FALSE(seen.empty());
  for(std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_GE(seen[i], seen[i - 1] - 1e-12);
  EXPECT_DOUBLE_EQ(seen.back(), 1.);
}

TEST(Interface, IdenticalForOneAndTwoThreadsAndSequential)
{
  const auto in = bumpy_sphere(1000, 8);
  const auto a = run(in, PSR::parameters::number_of_threads(1).point_map(pm).normal_map(nm));
  const auto b = run(in, PSR::parameters::number_of_threads(2).point_map(pm).normal_map(nm));
  const auto c = run(in, PSR::parameters::number_of_threads(2).point_map(pm).normal_map(nm));
  std::vector<PN> d;
  CGAL::super_resolve_point_set<CGAL::Sequential_tag>(in, std::back_inserter(d),
                                                      PSR::parameters::default_values().point_map(pm).normal_map(nm));
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), d.size());
  for(std::size_t i = 0; i < a.size(); ++i)
  {
    ASSERT_EQ(a[i].first, b[i].first) << i;
    ASSERT_EQ(a[i].second, b[i].second) << i;
    ASSERT_EQ(b[i].first, c[i].first) << i;
    ASSERT_EQ(a[i].first, d[i].first) << i;
  }
}

// The one door's conveniences: CGAL's and this package's named parameters in any order once the chain
// starts from this package's parameters::, an empty std::optional as an absent parameter, and a
// CGAL::Point_set_3's own point and normal maps by default; a Point_set_3 without normals is refused.
TEST(Interface, ParametersInAnyOrderAndPointSet3Maps)
{
  const auto in = bumpy_sphere(1500, 3);
  PSR::Super_resolution_report r0, r1, r2;
  const auto a = run(in, PSR::parameters::patch_radius(0.3)
                             .merge_similar_samples(false)
                             .number_of_output_points(2000)
                             .report(&r0)
                             .point_map(pm)
                             .normal_map(nm));
  const auto b = run(in, PSR::parameters::default_values()
                             .point_map(pm)
                             .number_of_output_points(2000)
                             .normal_map(nm)
                             .report(&r1)
                             .patch_radius(0.3)
                             .merge_similar_samples(false));
  ASSERT_EQ(a.size(), 2000u);
  EXPECT_EQ(r0.patch_radius, 0.3);
  EXPECT_EQ(r1.patch_radius, 0.3);
  ASSERT_EQ(a, b);
  // an empty optional is an absent parameter (the default radius), a full one a given one
  const auto c = run(in, PSR::parameters::patch_radius(std::optional<double>())
                             .merge_similar_samples(false)
                             .number_of_output_points(2000)
                             .report(&r2)
                             .point_map(pm)
                             .normal_map(nm));
  EXPECT_FALSE(c.empty());
  EXPECT_NE(r2.patch_radius, 0.3);
  EXPECT_GT(r2.patch_radius, 0);
  EXPECT_EQ(run(in, PSR::parameters::patch_radius(std::optional<double>(0.3))
                        .merge_similar_samples(false)
                        .number_of_output_points(2000)
                        .point_map(pm)
                        .normal_map(nm)),
            a);
  EXPECT_INVALID_PARAMETER(
      run(in, PSR::parameters::patch_radius(std::optional<double>(0.)).point_map(pm).normal_map(nm)), "patch_radius");

  CGAL::Point_set_3<K::Point_3> ps;
  ps.add_normal_map();
  for(const PN& p : in)
    ps.insert(p.first, p.second);
  std::vector<PN> d;
  CGAL::super_resolve_point_set<CGAL::Parallel_tag>(
      ps, std::back_inserter(d),
      PSR::parameters::patch_radius(0.3).merge_similar_samples(false).number_of_output_points(2000));
  EXPECT_EQ(d, a);
  CGAL::Point_set_3<K::Point_3> bare;
  for(const PN& p : in)
    bare.insert(p.first);
  try
  {
    std::vector<PN> e;
    CGAL::super_resolve_point_set<CGAL::Parallel_tag>(bare, std::back_inserter(e));
    ADD_FAILURE() << "no exception";
  }
  catch(const PSR::Invalid_input& e)
  {
    EXPECT_NE(std::string(e.what()).find("no normal map"), std::string::npos) << e.what();
  }
}

// estimate_super_resolution_parameters(): the parameters a run chooses, each with its reason; given back,
// they give the same output as the run that chose them, and are then reported as given
TEST(Interface, EstimatedParametersGivenBackGiveTheSameOutput)
{
  const auto in = bumpy_sphere(1500, 4);
  const auto np = PSR::parameters::number_of_output_points(2000).point_map(pm).normal_map(nm);
  const PSR::Super_resolution_report e = CGAL::estimate_super_resolution_parameters<CGAL::Parallel_tag>(in, np);
  std::map<std::string, std::string> why(e.parameter_reasons.begin(), e.parameter_reasons.end());
  for(const char* p : {"patch_radius", "number_of_low_resolution_bins", "similarity_radius",
                       "number_of_super_resolution_bins", "robust", "kernel"})
    EXPECT_TRUE(why.count(p) && !why[p].empty() && why[p] != "given") << p;
  EXPECT_NE(why["patch_radius"].find("for the merge, 6 average spacings"), std::string::npos) << why["patch_radius"];
  EXPECT_GT(e.patch_radius, 0);
  EXPECT_GT(e.similarity_radius, 0);
  EXPECT_GE(e.number_of_super_resolution_bins, e.number_of_low_resolution_bins);
  EXPECT_GT(e.kernel_length, 0);
  EXPECT_TRUE(e.stage_seconds.size() >= 4 && e.stage_seconds.back().first == "similar patches");
  PSR::Super_resolution_report r;
  const auto chosen = run(in, np);
  const auto given = run(in, PSR::parameters::patch_radius(e.patch_radius)
                                 .similarity_radius(e.similarity_radius)
                                 .number_of_low_resolution_bins(e.number_of_low_resolution_bins)
                                 .number_of_super_resolution_bins(e.number_of_super_resolution_bins)
                                 .report(&r)
                                 .number_of_output_points(2000)
                                 .point_map(pm)
                                 .normal_map(nm));
  ASSERT_EQ(chosen.size(), 2000u);
  EXPECT_EQ(chosen, given);
  std::map<std::string, std::string> why_given(r.parameter_reasons.begin(), r.parameter_reasons.end());
  for(const char* p :
      {"patch_radius", "number_of_low_resolution_bins", "similarity_radius", "number_of_super_resolution_bins"})
    EXPECT_EQ(why_given[p], "given") << p;
}

// merge_similar_samples (the default): reported, deterministic for any thread count, monotone progress
// to 1; off, none is merged
TEST(Interface, MergedSimilarSamplesAreReportedAndDeterministic)
{
  const auto in = bumpy_sphere(1000, 8);
  PSR::Super_resolution_report without, with;
  run(in, PSR::parameters::merge_similar_samples(false).report(&without).point_map(pm).normal_map(nm));
  EXPECT_EQ(without.number_of_patches_with_merged_samples, 0u);
  std::vector<double> seen;
  const auto a = run(in, PSR::parameters::report(&with).number_of_threads(2).point_map(pm).normal_map(nm).callback(
                             std::function<bool(double)>([&](double f) {
                               seen.push_back(f);
                               return true;
                             })));
  // two fifths of the patches are refitted (merge_patch_spacing)
  EXPECT_GT(with.number_of_patches_with_merged_samples, with.number_of_patches / 8);
  EXPECT_GT(with.mean_number_of_merged_samples, 10.);
  ASSERT_FALSE(seen.empty());
  for(std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_GE(seen[i], seen[i - 1] - 1e-12);
  EXPECT_DOUBLE_EQ(seen.back(), 1.);
  const auto b = run(in, PSR::parameters::number_of_threads(1).point_map(pm).normal_map(nm));
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  for(std::size_t i = 0; i < a.size(); ++i)
    ASSERT_EQ(a[i].first, b[i].first) << i;
}

/// A point of a multi-scan call: a position, its normal, its scan's index.
typedef std::tuple<K::Point_3, K::Vector_3, int> Scanned;

/// `target` (scan 0) and `others` (scans 1, 2...), moved by `motion` (each other scan by its own rotation about
/// an axis and a translation) in one range for the named parameter scan_index_map
std::vector<Scanned> scans(const std::vector<PN>& target, const std::vector<std::vector<PN>>& others, double motion)
{
  std::vector<Scanned> all;
  for(const PN& q : target)
    all.emplace_back(q.first, q.second, 0);
  for(std::size_t k = 0; k < others.size(); ++k)
  {
    const double a = motion * (1. + double(k)), c = std::cos(a), s = std::sin(a);
    const K::Aff_transformation_3 t(c, -s, 0, 3. * motion, s, c, 0, -7. * motion, 0, 0, 1, 100. * motion);
    for(const PN& q : others[k])
      all.emplace_back(t(q.first), t(q.second), int(k) + 1);
  }
  return all;
}

template <typename NP> std::vector<PN> run_scans(const std::vector<Scanned>& in, const NP& np)
{
  std::vector<PN> out;
  CGAL::super_resolve_point_set<CGAL::Parallel_tag>(in, std::back_inserter(out),
                                                    np.point_map(CGAL::Nth_of_tuple_property_map<0, Scanned>())
                                                        .normal_map(CGAL::Nth_of_tuple_property_map<1, Scanned>())
                                                        .scan_index_map(CGAL::Nth_of_tuple_property_map<2, Scanned>()));
  return out;
}

// Multi-scan (scan_index_map): the other scans lend their patches to the merge, the output is the super-resolution
// of scan 0 alone; every point with index 0 is the single-scan call, byte for byte; the report counts each scan's
// points, patches and similar patches merged.
TEST(Interface, OtherScansLendTheirPatchesAndOneScanIsTheSingleScanCall)
{
  const auto target = bumpy_sphere(1000, 8);
  PSR::Super_resolution_report single, alone, together;
  const auto a = run(target, PSR::parameters::report(&single).point_map(pm).normal_map(nm));
  const auto b = run_scans(scans(target, {}, 0.), PSR::parameters::report(&alone));
  ASSERT_EQ(a.size(), b.size());
  for(std::size_t i = 0; i < a.size(); ++i)
    ASSERT_EQ(a[i].first, b[i].first) << i;
  ASSERT_EQ(alone.scans.size(), 1u);
  EXPECT_EQ(alone.number_of_scans, 1u);
  const auto c = run_scans(scans(target, {bumpy_sphere(1100, 9), bumpy_sphere(1200, 10)}, 0.7),
                           PSR::parameters::report(&together).number_of_output_points(a.size()));
  EXPECT_EQ(c.size(), a.size());
  EXPECT_EQ(together.number_of_scans, 3u);
  ASSERT_EQ(together.scans.size(), 3u);
  EXPECT_EQ(together.scans[0].scan_index, 0);
  EXPECT_EQ(together.scans[2].scan_index, 2);
  EXPECT_EQ(together.scans[1].number_of_points, 1100u);
  EXPECT_GT(together.scans[2].number_of_patches, 1000u);
  // the other scans lend twins (measured: a sparser scan of 800 points lent 10), and the output is on scan 0's
  // sphere
  EXPECT_GT(together.scans[1].number_of_merged_similar_patches, 50u);
  EXPECT_GT(together.scans[2].number_of_merged_similar_patches, 50u);
  EXPECT_EQ(together.patch_radius, single.patch_radius);
  EXPECT_EQ(together.number_of_super_resolution_bins, single.number_of_super_resolution_bins);
  for(const PN& q : c)
    ASSERT_LT(std::abs(std::sqrt(CGAL::to_double((q.first - CGAL::ORIGIN).squared_length())) - 1.), 0.05);
}

// A bad other scan is refused with its scan index; so is a call without a scan 0.
TEST(Interface, BadOtherScansAreRefusedWithTheirIndex)
{
  const auto target = bumpy_sphere(1000, 8);
  auto few = bumpy_sphere(5, 3);
  auto unoriented = bumpy_sphere(1000, 4);
  for(std::size_t i = 0; i < unoriented.size(); i += 2)
    unoriented[i].second = -unoriented[i].second;
  for(const auto& bad : {std::vector<std::vector<PN>>{bumpy_sphere(900, 5), few},
                         std::vector<std::vector<PN>>{bumpy_sphere(900, 5), unoriented}})
    try
    {
      run_scans(scans(target, bad, 0.3), PSR::parameters::default_values());
      ADD_FAILURE() << "no exception";
    }
    catch(const PSR::Invalid_input& e)
    {
      EXPECT_EQ(e.scan(), 2) << e.what();
      EXPECT_NE(std::string(e.what()).find("scan of index 2"), std::string::npos) << e.what();
    }
  std::vector<Scanned> none = scans(target, {}, 0.);
  for(Scanned& q : none)
    std::get<2>(q) = 3;
  try
  {
    run_scans(none, PSR::parameters::default_values());
    ADD_FAILURE() << "no exception";
  }
  catch(const PSR::Invalid_input& e)
  {
    EXPECT_EQ(e.scan(), -1);
    EXPECT_NE(std::string(e.what()).find("scan index 0"), std::string::npos) << e.what();
  }
}

// The merge runs where the scan has a detail for it: on a smooth sphere with noise of 0.1% of its radius,
// whose own samples choose the smoothest kernel, the default run is the run without it, byte for byte,
// and says why; the bumps keep it. (Without noise, the sphere's own samples choose 2.8 spacings and a
// nugget of 1e-4, and the merge runs.)
TEST(Interface, MergeIsOffWhereTheScanHasNoDetail)
{
  const auto in = bumpy_sphere(1000, 10, 0., 0.001);
  PSR::Super_resolution_report r, off;
  const auto a = run(in, PSR::parameters::report(&r).point_map(pm).normal_map(nm));
  const auto b = run(in, PSR::parameters::merge_similar_samples(false).report(&off).point_map(pm).normal_map(nm));
  EXPECT_FALSE(r.merge_similar_samples);
  EXPECT_FALSE(off.merge_similar_samples);
  EXPECT_EQ(r.number_of_patches_with_merged_samples, 0u);
  std::map<std::string, std::string> why(r.parameter_reasons.begin(), r.parameter_reasons.end());
  EXPECT_EQ(why["merge_similar_samples"].rfind("off: ", 0), 0u) << why["merge_similar_samples"];
  EXPECT_NE(why["merge_similar_samples"].find("the smoothest"), std::string::npos) << why["merge_similar_samples"];
  EXPECT_EQ(why["patch_radius"].rfind("3 average spacings", 0), 0u) << why["patch_radius"];
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_TRUE(CGAL::estimate_super_resolution_parameters<CGAL::Parallel_tag>(
                  bumpy_sphere(1000, 10), PSR::parameters::point_map(pm).normal_map(nm))
                  .merge_similar_samples);
}

// The merge is refused where the similar patches are look-alikes, not copies: on an ellipsoid the bumps
// of bumpy_sphere()'s texture (a function of the position) differ from patch to patch with the surface's
// orientation and curvature, as they do on CGAL's blobby.off (doc/results.md, session 41). The merge's
// first pass makes the own samples' leave-one-out error larger, and the run is the one without the merge,
// byte for byte, with the reason in the report and the progress still monotone.
TEST(Interface, MergeIsRefusedWhereTheSimilarPatchesAreLookAlikes)
{
  // a blob (a sphere whose radius varies over it) with bumpy_sphere()'s texture of its position (the
  // texture's amplitude 0.4 spacings; at 0.3 the merge is kept)
  const double A = 0.04, B = 0.45; // own samples' leave-one-out error 1.19 times larger with the merge
  auto surface = [&](double theta, double phi) {
    const K::Vector_3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const double base = 1. + B * d.x() * d.y() + 0.8 * B * std::cos(3 * d.z()) + 0.5 * B * d.x() * d.z();
    const K::Vector_3 p = base * d;
    const double r = base + A * std::cos(20 * p.x()) * std::cos(20 * p.y()) * std::cos(20 * p.z());
    return r * d;
  };
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> U(-1., 1.), P(0., 2 * pi);
  std::vector<PN> in;
  for(int i = 0; i < 1500; ++i)
  {
    const double theta = std::acos(U(rng)), phi = P(rng), h = 1e-6;
    const K::Vector_3 x = surface(theta, phi);
    const K::Vector_3 du = surface(theta + h, phi) - surface(theta - h, phi);
    const K::Vector_3 dv = surface(theta, phi + h) - surface(theta, phi - h);
    K::Vector_3 normal = CGAL::cross_product(du, dv);
    if(normal * x < 0)
      normal = -normal;
    in.emplace_back(CGAL::ORIGIN + x, normal / std::sqrt(normal.squared_length()));
  }
  PSR::Super_resolution_report r, off;
  std::vector<double> seen;
  const auto a = run(
      in, PSR::parameters::report(&r).point_map(pm).normal_map(nm).callback(std::function<bool(double)>([&](double f) {
        seen.push_back(f);
        return true;
      })));
  const auto b = run(in, PSR::parameters::merge_similar_samples(false).report(&off).point_map(pm).normal_map(nm));
  std::map<std::string, std::string> why(r.parameter_reasons.begin(), r.parameter_reasons.end());
  std::printf("%s\n", why["merge_similar_samples"].c_str());
  EXPECT_FALSE(r.merge_similar_samples);
  EXPECT_EQ(r.number_of_patches_with_merged_samples, 0u);
  EXPECT_NE(why["merge_similar_samples"].find("look-alikes"), std::string::npos) << why["merge_similar_samples"];
  EXPECT_EQ(why["patch_radius"].rfind("3 average spacings", 0), 0u) << why["patch_radius"];
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  ASSERT_FALSE(seen.empty());
  for(std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_GE(seen[i], seen[i - 1] - 1e-12);
  EXPECT_DOUBLE_EQ(seen.back(), 1.);
}

TEST(Interface, InputIsNotModified)
{
  const auto in = bumpy_sphere(1000, 9);
  auto copy = in;
  run(copy, PSR::parameters::default_values().point_map(pm).normal_map(nm));
  ASSERT_EQ(copy.size(), in.size());
  for(std::size_t i = 0; i < in.size(); ++i)
    ASSERT_EQ(copy[i].first, in[i].first);
}

namespace {
std::vector<PN> transformed(const std::vector<PN>& in, double scale, double offset)
{
  std::vector<PN> v;
  for(const PN& p : in)
    v.emplace_back(K::Point_3(scale * p.first.x() + offset, scale * p.first.y() + offset, scale * p.first.z() + offset),
                   p.second);
  return v;
}
/// RMS of |distance to the centre / radius - 1| of points mapped back to the unit sphere
double sphere_error(const std::vector<PN>& v, double scale, double offset)
{
  double s = 0;
  for(const PN& p : v)
  {
    const double x = (p.first.x() - offset) / scale, y = (p.first.y() - offset) / scale,
                 z = (p.first.z() - offset) / scale;
    s += std::pow(std::sqrt(x * x + y * y + z * z) - 1., 2);
  }
  return std::sqrt(s / double(v.size()));
}
} // namespace

TEST(Robustness, SameResultFarFromTheOriginAndAtAnyScale)
{
  const auto base = bumpy_sphere(2000, 10);
  PSR::Super_resolution_report r0;
  const auto ref = run(base, PSR::parameters::report(&r0).point_map(pm).normal_map(nm));
  const double e0 = sphere_error(ref, 1., 0.);
  for(const auto& so : std::vector<std::pair<double, double>>{{1., 1e7}, {1e-6, 0.}, {1e6, 0.}, {1e-6, 1.}})
  {
    PSR::Super_resolution_report r;
    const auto out =
        run(transformed(base, so.first, so.second), PSR::parameters::report(&r).point_map(pm).normal_map(nm));
    ASSERT_FALSE(out.empty());
    EXPECT_NEAR(double(out.size()), double(ref.size()), 0.02 * double(ref.size())) << so.first << " " << so.second;
    EXPECT_NEAR(r.patch_radius / so.first, r0.patch_radius, 1e-3 * r0.patch_radius);
    EXPECT_EQ(r.number_of_low_resolution_bins, r0.number_of_low_resolution_bins);
    EXPECT_LT(sphere_error(out, so.first, so.second), 1.1 * e0 + 1e-6) << so.first << " " << so.second;
  }
}

TEST(Robustness, FlatPlaneIsProcessed)
{
  const auto np = PSR::parameters::default_values().point_map(pm).normal_map(nm);
  // a perfectly flat plane: every quadric is flat, every patch similar to every other
  std::vector<PN> plane;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  for(int i = 0; i < 1500; ++i)
    plane.emplace_back(K::Point_3(U(rng), U(rng), 0), K::Vector_3(0, 0, 1));
  const auto out = run(plane, np);
  ASSERT_GT(out.size(), plane.size());
  for(const PN& p : out)
  {
    ASSERT_NEAR(p.first.z(), 0., 1e-9);
    ASSERT_GT(p.second.z(), 0.999999);
  }
}

// Three tests, not one, so that ctest runs them side by side (the sanitizer run's longest, 370 s as one).
TEST(Robustness, DuplicatedPointsAreProcessed)
{
  const auto np = PSR::parameters::default_values().point_map(pm).normal_map(nm);
  // every point twice
  auto twice = bumpy_sphere(1000, 12);
  const auto copy = twice;
  twice.insert(twice.end(), copy.begin(), copy.end());
  const auto d = run(twice, np);
  ASSERT_FALSE(d.empty());
  EXPECT_LT(sphere_error(d, 1., 0.), 0.01);
}

TEST(Robustness, FarOutliersAreProcessed)
{
  const auto np = PSR::parameters::default_values().point_map(pm).normal_map(nm);
  std::mt19937 rng(11);
  // 5% far outliers, no preprocessing: a valid output, mostly on the surface
  auto noisy = bumpy_sphere(1000, 13);
  std::normal_distribution<double> G(0, 1);
  for(int i = 0; i < 50; ++i)
  {
    K::Vector_3 v(G(rng), G(rng), G(rng));
    noisy.emplace_back(CGAL::ORIGIN + 3. * v, K::Vector_3(0, 0, 1));
  }
  const auto o = run(noisy, np);
  ASSERT_FALSE(o.empty());
  std::size_t near = 0;
  for(const PN& p : o)
    near += std::abs(std::sqrt((p.first - CGAL::ORIGIN).squared_length()) - 1.) < 0.02;
  EXPECT_GT(double(near), 0.95 * double(o.size()));
}
