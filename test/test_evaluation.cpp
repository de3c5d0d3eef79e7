// The evaluation library: generators, metrics, degradation and baselines, on known answers.

#include "psr/baselines.h"
#include "psr/evaluation.h"
#include "psr/qsr.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <sys/wait.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

namespace {
psr::Oriented_points noisy_sphere(std::size_t n, double R, double noise, unsigned seed)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> G(0, 1);
  psr::Oriented_points v;
  for(std::size_t i = 0; i < n; ++i)
  {
    psr::Vec3 d(G(rng), G(rng), G(rng));
    d.normalize();
    v.push_back(psr::Oriented_point{R * d + noise * psr::Vec3(G(rng), G(rng), G(rng)), d});
  }
  return v;
}
double rms_sphere_error(const psr::Oriented_points& v, double R)
{
  std::vector<double> e;
  for(const auto& p : v)
    e.push_back(p.p.norm() - R);
  return psr::rms(e);
}
} // namespace

TEST(Shapes, SamplesLieOnTheirSurfaceWithUnitOrientedNormals)
{
  for(const std::string& name : psr::shape_names())
  {
    auto shape = psr::make_shape(name, 0.1, 0.01);
    const psr::Oriented_points pts = shape->sample(2000, 1);
    ASSERT_EQ(pts.size(), 2000u) << name;
    double worst = 0;
    for(const psr::Oriented_point& p : pts)
    {
      worst = std::max(worst, shape->distance(p.p));
      ASSERT_NEAR(p.n.norm(), 1., 1e-9) << name;
    }
    EXPECT_LT(worst, 1e-6 * shape->diagonal()) << name;
    // the distance function is right off the surface too: along the normal
    const psr::Oriented_point& p = pts[17];
    EXPECT_NEAR(shape->distance(p.p + 0.002 * p.n), 0.002, 1e-4) << name;
  }
  // outward normals on closed shapes: they point away from the centroid on average
  for(const std::string& name : {"bumpy-sphere", "smooth-torus"})
  {
    auto shape = psr::make_shape(name, 0.1, 0.01);
    const psr::Oriented_points pts = shape->sample(2000, 2);
    int outward = 0;
    for(const psr::Oriented_point& p : pts)
    {
      const psr::Vec3 radial(p.p.x(), p.p.y(), name == std::string("bumpy-sphere") ? p.p.z() : 0.);
      psr::Vec3 axis = radial;
      if(name == std::string("smooth-torus"))
        axis = p.p - 0.6 * radial.normalized(); // from the tube's centre circle
      outward += p.n.dot(axis) > 0;
    }
    EXPECT_EQ(outward, 2000) << name;
  }
  // uniform by area: as many samples on each half of the plane
  auto plane = psr::make_sinusoid_plane(1., 0.1, 0.);
  int left = 0;
  for(const auto& p : plane->sample(20000, 3))
    left += p.p.x() < 0.5;
  EXPECT_NEAR(left, 10000, 400);
}

TEST(Metrics, KnownAnswers)
{
  auto shape = psr::make_shape("bumpy-sphere", 0.1, 0.);
  const psr::Oriented_points truth = shape->sample(5000, 4);
  auto dist = [&](const psr::Vec3& q) { return shape->distance(q); };
  const psr::Metrics self = psr::measure(truth, truth, dist);
  EXPECT_NEAR(self.coverage, 0., 1e-12);
  EXPECT_LT(self.accuracy, 1e-7);
  EXPECT_LT(self.mean_normal_error_deg, 1e-6);
  // every point moved out by 0.01 along its normal: accuracy 0.01 and p99 0.01
  psr::Oriented_points moved = truth;
  for(auto& p : moved)
    p.p += 0.01 * p.n;
  const psr::Metrics off = psr::measure(moved, truth, dist);
  EXPECT_NEAR(off.accuracy, 0.01, 1e-5);
  EXPECT_NEAR(off.p99, 0.01, 1e-5);
  EXPECT_NEAR(off.coverage, 0.01, 1e-5);
}

TEST(Degradation, KeepsAFractionAddsNoiseAndOrientsNormals)
{
  auto shape = psr::make_shape("knurled-torus", 0.1, 0.005);
  const psr::Oriented_points truth = shape->sample(20000, 5);
  psr::Degradation d;
  d.keep_fraction = 0.1;
  d.noise_fraction = 0.001;
  const psr::Oriented_points a = psr::degrade(truth, shape->diagonal(), d),
                             b = psr::degrade(truth, shape->diagonal(), d);
  EXPECT_NEAR(double(a.size()), 2000., 150.);
  ASSERT_EQ(a.size(), b.size());
  for(std::size_t i = 0; i < a.size(); ++i)
    ASSERT_EQ(a[i].p, b[i].p); // seeded
  std::vector<double> e;
  for(const auto& p : a)
    e.push_back(shape->distance(p.p));
  // isotropic noise sigma: the distance to the surface has RMS about sigma
  EXPECT_NEAR(psr::rms(e) / (0.001 * shape->diagonal()), 1., 0.2);
}

TEST(Baselines, ApssReproducesASphereExactly)
{
  const double R = 0.7;
  const psr::Oriented_points in = noisy_sphere(3000, R, 0., 6);
  const psr::Oriented_points cand = noisy_sphere(500, R * 1.01, 0.002, 7);
  const psr::Oriented_points out = psr::apss_project(in, cand);
  ASSERT_GE(out.size(), 495u);
  EXPECT_LT(rms_sphere_error(out, R), 1e-9);
  for(const auto& p : out)
    ASSERT_GT(p.n.dot(p.p.normalized()), 1. - 1e-9);
}

TEST(Baselines, MlsProjectionsDenoiseANoisySphere)
{
  const double R = 0.7, noise = 0.004;
  const psr::Oriented_points in = noisy_sphere(6000, R, noise, 8);
  const double input_error = rms_sphere_error(in, R);
  const psr::Oriented_points cand = psr::near_surface_candidates(in, 6000);
  const psr::Oriented_points apss = psr::apss_project(in, cand), rimls = psr::rimls_project(in, cand);
  EXPECT_GT(apss.size(), 5900u);
  EXPECT_GT(rimls.size(), 5900u);
  EXPECT_LT(rms_sphere_error(apss, R), 0.5 * input_error);
  EXPECT_LT(rms_sphere_error(rimls, R), 0.6 * input_error);
}

TEST(Baselines, EdgeAwareUpsamplingReachesTheSize)
{
  const psr::Oriented_points in = noisy_sphere(2000, 0.7, 0., 9);
  const psr::Oriented_points out = psr::edge_aware_upsample(in, 6000);
  EXPECT_GE(out.size(), 5000u);
  EXPECT_LT(rms_sphere_error(out, 0.7), 0.01);
}

TEST(PeakMemory, MeasuresATouchedAllocation)
{
  const psr::Peak_memory memory;
  if(!memory.available())
    GTEST_SKIP() << "the resident high-water mark cannot be reset here";
  {
    std::vector<char> block(200u << 20);
    for(std::size_t i = 0; i < block.size(); i += 4096)
      block[i] = static_cast<char>(i);
    EXPECT_EQ(block[4096], static_cast<char>(4096));
  }
  EXPECT_GT(memory.peak_bytes(), 195e6);
  EXPECT_LT(memory.peak_bytes(), 260e6);
}

// The memory guard's estimate (issue 4) against what a run really takes: never below it, and not so far
// above that the guard refuses runs that would fit: within 1.6 times (issue 12; the output's size is
// known before the run, one point per fine bin over the surface; with the bound of 1.3 n (m_sr / m_lr)^2
// points it took before, a default 20,000-point knurled torus was estimated at 0.29 GiB, now 0.23). The
// peak of the same run moves with the threads' timing (the allocator's arenas): without the merge 62 to 65
// MB against an estimate of 95 (1.46 to 1.53; session 45's CI, under ctest -j 2, failed a bound of 1.5).
TEST(PeakMemory, QsrEstimateBoundsItsPeak)
{
  auto shape = psr::make_shape("knurled-torus", 0.05, 0.004);
  // 8,000 points (12,000 until session 39: 275 s of the CI, past its 300 s timeout on a busy machine)
  const psr::Oriented_points input = shape->sample(8000, 3);
  // the default run (its merge's arrays, then the candidates at the natural density), and a larger output
  // without the merge (the candidates' elimination)
  for(std::size_t output : {std::size_t(0), std::size_t(48000)})
  {
    psr::Qsr_options o;
    o.output_count = output;
    o.merge_similar_samples = output == 0;
    psr::Report report;
    const psr::Peak_memory memory;
    if(!memory.available())
      GTEST_SKIP() << "the resident high-water mark cannot be reset here";
    const psr::Oriented_points out = psr::super_resolve(input, o, &report);
    const double peak = memory.peak_bytes();
    std::printf("output %zu points%s: peak %.0f MB, estimate %.0f MB\n", out.size(),
                o.merge_similar_samples ? "" : " without the merge", peak / 1e6, report.estimated_memory_bytes / 1e6);
    EXPECT_GT(report.estimated_memory_bytes, peak);
    EXPECT_LT(report.estimated_memory_bytes, 1.6 * peak);
  }
}

// The guard's first check cannot know m_sr yet: it takes the smallest grid (m_lr), and checks again
// with m_sr once the similar patches have set it. Under an address-space limit between the estimate for
// the grid the run chooses and the one for the largest grid (3 m_lr), the run is done, not refused; under
// a limit below its estimate it is refused with Insufficient_memory, and not killed.
TEST(PeakMemory, GuardUsesTheGridTheRunChooses)
{
  auto shape = psr::make_shape("knurled-torus", 0.05, 0.004);
  const psr::Oriented_points input = shape->sample(6000, 3);
  psr::Qsr_options o;
  o.threads = 1;                   // no per-thread malloc arenas in the address space
  o.merge_similar_samples = false; // the guard's two checks, in a fifth of the time
  psr::Report chosen;
  psr::super_resolve(input, o, &chosen);
  ASSERT_LT(chosen.number_of_super_resolution_bins, 3 * chosen.number_of_low_resolution_bins);
  psr::Qsr_options largest = o;
  largest.sr_side = 3 * chosen.number_of_low_resolution_bins;
  psr::Report big;
  psr::super_resolve(input, largest, &big);
  std::printf("estimates: %.0f MB with m_sr %u, %.0f MB with m_sr %u\n", chosen.estimated_memory_bytes / 1e6,
              chosen.number_of_super_resolution_bins, big.estimated_memory_bytes / 1e6,
              big.number_of_super_resolution_bins);
  ASSERT_GT(big.estimated_memory_bytes, 1.2 * chosen.estimated_memory_bytes);
  // in a child process: exit 0 when done, 3 when refused for memory, 4 for anything else
  auto run_under = [&](double extra_bytes) {
    const pid_t pid = fork();
    if(pid == 0)
    {
      std::ifstream statm("/proc/self/statm");
      double pages = 0;
      statm >> pages;
      const double used = pages * double(sysconf(_SC_PAGESIZE));
      struct rlimit rl;
      rl.rlim_cur = rl.rlim_max = static_cast<rlim_t>(used + extra_bytes);
      setrlimit(RLIMIT_AS, &rl);
      int code = 4;
      try
      {
        psr::Report r;
        psr::super_resolve(input, o, &r);
        code = 0;
      }
      catch(const CGAL::Point_set_super_resolution::Insufficient_memory&)
      {
        code = 3;
      }
      catch(...)
      {}
      _exit(code);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(run_under(0.5 * (chosen.estimated_memory_bytes + big.estimated_memory_bytes)), 0);
  EXPECT_EQ(run_under(0.3 * chosen.estimated_memory_bytes), 3);
}

namespace {
/// A cube of side 2 as an .off of six quads, outward or inward (reversed) faces.
std::string write_cube(const std::string& name, bool reversed)
{
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream out(path);
  out << "OFF\n8 6 0\n";
  for(int i = 0; i < 8; ++i)
    out << (i & 1 ? 1 : -1) << ' ' << (i & 2 ? 1 : -1) << ' ' << (i & 4 ? 1 : -1) << '\n';
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for(const auto& q : quads)
    if(reversed)
      out << "4 " << q[3] << ' ' << q[2] << ' ' << q[1] << ' ' << q[0] << '\n';
    else
      out << "4 " << q[0] << ' ' << q[1] << ' ' << q[2] << ' ' << q[3] << '\n';
  return path;
}
} // namespace

TEST(Shapes, MeshSamplesAreUniformOnTheSurfaceWithOutwardNormals)
{
  for(bool reversed : {false, true})
  {
    auto cube = psr::make_shape("mesh:" + write_cube("cube.off", reversed), 0., 0.);
    const double side = 2. / std::sqrt(3.); // scaled to a diagonal of 2
    EXPECT_NEAR(cube->diagonal(), 2., 1e-12);
    EXPECT_NEAR(cube->area(), 6 * side * side, 1e-9);
    const psr::Oriented_points pts = cube->sample(12000, 3);
    ASSERT_EQ(pts.size(), 12000u);
    int per_face[6] = {0, 0, 0, 0, 0, 0};
    for(const psr::Oriented_point& p : pts)
    {
      ASSERT_LT(cube->distance(p.p), 1e-12);
      ASSERT_NEAR(p.n.norm(), 1., 1e-12);
      // the normal is the face's axis, pointing outwards
      int axis;
      p.n.cwiseAbs().maxCoeff(&axis);
      ASSERT_NEAR(std::abs(p.n[axis]), 1., 1e-12);
      ASSERT_NEAR(p.p[axis] * p.n[axis], 0.5 * side, 1e-12) << (reversed ? "reversed faces" : "");
      ++per_face[2 * axis + (p.n[axis] > 0)];
    }
    for(int c : per_face) // uniform by area: 2000 each, binomial sigma about 41
      EXPECT_NEAR(c, 2000, 200);
    EXPECT_NEAR(cube->distance(psr::Vec3(0, 0, 0)), 0.5 * side, 1e-12);
    EXPECT_NEAR(cube->distance(psr::Vec3(2, 0, 0)), 2 - 0.5 * side, 1e-12);
  }
}

TEST(Shapes, DisplacedMeshCarriesTheTextureAndItsDistance)
{
  const std::string path = write_cube("cube_displaced.off", false);
  auto flat = psr::make_shape("mesh:" + path, 0., 0.);
  const double period = 0.2, amplitude = 0.01;
  auto bumpy = psr::make_shape("mesh:" + path, period, amplitude);
  EXPECT_DOUBLE_EQ(bumpy->texture_period, period);
  const psr::Oriented_points pts = bumpy->sample(5000, 4);
  double worst = 0, deepest = 0;
  for(const psr::Oriented_point& p : pts)
  {
    worst = std::max(worst, bumpy->distance(p.p));
    deepest = std::max(deepest, flat->distance(p.p));
    ASSERT_NEAR(p.n.norm(), 1., 1e-9);
  }
  EXPECT_LT(worst, 1e-9);              // on the displaced truth
  EXPECT_GT(deepest, 0.5 * amplitude); // the texture is there (at most 0.67 A on these faces: cos(w z) there)
  EXPECT_LT(deepest, 1.5 * amplitude); // and only the texture (sqrt 2 A at the cube's edges)
  // off the surface, along the normal, away from the cube's edges
  for(const psr::Oriented_point& p : pts)
    if(p.p.cwiseAbs().minCoeff() < 0.3)
    {
      EXPECT_NEAR(bumpy->distance(p.p + 0.002 * p.n), 0.002, 2e-4);
      break;
    }
  EXPECT_THROW(psr::make_shape("mesh:/nonexistent.off", 0., 0.), std::runtime_error);
}

// smooth-mesh:FILE carries the texture on the mesh's Loop subdivision surface: the displaced cube is a
// rounded box without creases (neighbouring samples' normals differ by the texture's slope at most, 18
// degrees here), where mesh:FILE keeps the cube's 90-degree edges; its samples are on its truth.
TEST(Shapes, SmoothMeshHasNoCrease)
{
  const std::string path = write_cube("cube_smooth.off", false);
  const double period = 0.2, amplitude = 0.01;
  auto faceted = psr::make_shape("mesh:" + path, period, amplitude);
  auto smooth = psr::make_shape("smooth-mesh:" + path, period, amplitude);
  EXPECT_EQ(smooth->name(), "smooth mesh cube_smooth.off");
  auto sharpest = [&](const psr::Shape& shape) {
    const psr::Oriented_points pts = shape.sample(4000, 5);
    double worst = 0;
    for(std::size_t i = 0; i < pts.size(); ++i)
      for(std::size_t j = i + 1; j < pts.size(); ++j)
        if((pts[i].p - pts[j].p).norm() < period / 8)
          worst = std::max(worst, std::acos(std::min(1., pts[i].n.dot(pts[j].n))) * 180 / 3.14159265358979323846);
    return worst;
  };
  EXPECT_GT(sharpest(*faceted), 60.);
  EXPECT_LT(sharpest(*smooth), 40.);
  for(const psr::Oriented_point& p : smooth->sample(500, 6))
    ASSERT_LT(smooth->distance(p.p), 1e-9);
}
