// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// super_resolution_benchmark: the evaluation protocol of doc/evaluation.md, printed as markdown tables.
//
//   super_resolution_benchmark [--quick] [--table1] [--table2] [--shapes] [--ablation] [--diagnose]
//                              [--shape NAME] [--mesh FILE] [--points N] [--seed S] [--threads T] [--period P]
//                              [--noise PERCENT] [--by-distance] [--unmerged-row] [--methods LIST]
//                              [--no-merge] [--multi-scan] [--partial FACING]
//
// NAME is a generator of psr::shape_names(), mesh:FILE (any triangle mesh, see psr::make_mesh_shape) or
// smooth-mesh:FILE (the texture on the mesh's Loop subdivision surface rather than on its facets);
// --mesh adds FILE to the table of every shape; with --shape, the --shapes table has that shape only.
// --noise is the noise of the --shapes and --ablation tables, in percent of the diagonal (0.01).
// --by-distance adds to each table the output's share and RMS error by distance to the nearest input
// point (where the error is: between the samples, or on them).
// --unmerged-row adds to the --shapes table QSR without the merge (merge_similar_samples(false)).
// --methods replaces the methods of the --shapes and --ablation tables by LIST, comma-separated (for example
// "QSR,QSR (no merge)"): a shorter run when only those rows are compared; "EAR+APSS" (APSS projecting
// EAR's output) is a row only --methods asks for.
// --no-merge sets merge_similar_samples(false) in every QSR run (the fast run; the --diagnose budget of
// the fine fields without the merge).
// --multi-scan: the target and 1, 3 and 7 other partial scans of --shape (psr::make_multi_scan(): each seen from its
// own direction, in its own pose, subsampling and noise; --points over the whole surface), the target super-resolved
// with them to 4 times its size; accuracy, and coverage of the part the target sees. Not in the default run.
// --partial FACING: the --shapes table's input is one partial scan of each shape, the target of --multi-scan
// (its points whose normal, averaged under the texture, faces the viewer by a cosine over FACING; 0.3 there;
// --points over the whole surface), against the part it sees: a scan with a border.
// Without a table option it prints all of them but --multi-scan.

#include "psr/baselines.h"
#include "psr/evaluation.h"
#include "psr/qsr.h"

#include <CGAL/super_resolve_point_set.h>
#include <boost/math/tools/minima.hpp>

#include <algorithm>
#include <cmath>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <string>
#include <vector>

namespace {

struct Config
{
  bool quick = false;
  std::size_t points = 30000; ///< input points (the truth has 10 times more)
  std::uint64_t seed = 1;
  int threads = 0;
  double period_in_spacings = 4; ///< texture period, in input spacings
  double noise = 0.0001;         ///< of the diagonal, in the --shapes and --ablation tables
  std::string shape = "bumpy-sphere";
  bool shape_given = false;         ///< --shape given: the --shapes table has that shape only
  bool by_distance = false;         ///< the error by distance to the nearest input point, in the tables
  bool unmerged_row = false;        ///< the --shapes table also runs QSR without the merge
  std::vector<std::string> meshes;  ///< added to the table of every shape
  std::vector<std::string> methods; ///< the --shapes and --ablation tables' methods, if given
  psr::Qsr_options qsr;             ///< base options of every QSR run (grid sides, radii)
  /// --partial: the --shapes table's input is one partial scan (make_multi_scan()'s target, the points
  /// whose normal faces the viewer by more than this cosine); -2: the whole shape
  double partial_facing = -2;
};

struct Case
{
  std::unique_ptr<psr::Shape> shape;
  psr::Oriented_points truth, input;
  double diagonal = 0, spacing = 0;
};

/// A shape whose texture period is `period_in_spacings` input spacings and whose amplitude is a third
/// of a spacing, sampled and degraded by the protocol.
Case make_case(const std::string& name, std::size_t input_points, double period_in_spacings, double noise,
               std::uint64_t seed, double partial_facing = -2)
{
  Case c;
  // the spacing of input_points on the shape's area
  auto probe = psr::make_shape(name, 0.1, 0.);
  const double spacing = std::sqrt(probe->area() / double(input_points));
  c.shape = psr::make_shape(name, period_in_spacings * spacing, name == "smooth-torus" ? 0. : spacing / 3.);
  c.spacing = spacing;
  c.diagonal = c.shape->diagonal();
  c.truth = c.shape->sample(10 * input_points, seed);
  if(partial_facing > -2)
  {
    // one partial scan of the shape: the points of the truth that face its viewer, degraded alike; the
    // coverage against the part it sees
    psr::Multi_scan_options mo;
    mo.scans = 1;
    mo.noise_fraction = noise;
    mo.facing = partial_facing;
    mo.seed = seed + 4;
    mo.smoothing_radius = 2. * period_in_spacings * spacing;
    psr::Multi_scan data = psr::make_multi_scan(c.truth, c.diagonal, mo);
    c.input = std::move(data.scans[0]);
    c.truth = std::move(data.target_truth);
    return c;
  }
  psr::Degradation d;
  d.keep_fraction = 0.1;
  d.noise_fraction = noise;
  d.seed = seed + 1;
  c.input = psr::degrade(c.truth, c.diagonal, d);
  return c;
}

struct Row
{
  std::string method;
  psr::Metrics m;
  double seconds = 0;
  double peak_mb = -1;     ///< measured peak resident memory of the run, above what was there before
  double estimate_mb = -1; ///< QSR's own estimate of its peak (its memory guard)
  /// (share of the output points, RMS distance to the surface) by distance to the nearest input point
  std::vector<std::pair<double, double>> by_distance;
};

const double distance_bin = 0.15; ///< in input spacings
const int distance_bins = 6;      ///< the last one is open

/// Where the error is: the output points by their distance to the nearest input point, in bins of
/// `distance_bin` input spacings, with their share of the output and their RMS distance to the surface.
std::vector<std::pair<double, double>> error_by_distance_to_input(const psr::Oriented_points& out, const Case& c)
{
  namespace PSRI = CGAL::Point_set_super_resolution::internal;
  std::vector<psr::Vec3> in;
  for(const psr::Oriented_point& p : c.input)
    in.push_back(p.p);
  const PSRI::Point_index index(in);
  std::vector<double> se(distance_bins, 0.);
  std::vector<std::size_t> count(distance_bins, 0);
  std::vector<std::pair<std::uint32_t, double>> nn;
  for(const psr::Oriented_point& o : out)
  {
    index.knn_query(o.p, 1, nn);
    const double d = std::sqrt(nn[0].second) / c.spacing;
    const int b = std::min(distance_bins - 1, static_cast<int>(d / distance_bin));
    const double e = c.shape->distance(o.p);
    se[b] += e * e;
    ++count[b];
  }
  std::vector<std::pair<double, double>> bins;
  for(int b = 0; b < distance_bins; ++b)
    bins.emplace_back(out.empty() ? 0. : double(count[b]) / double(out.size()),
                      count[b] ? std::sqrt(se[b] / double(count[b])) : 0.);
  return bins;
}

double seconds_since(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// The QSR rows of the tables, in the --ablation table's order: a name and what it changes in the
/// options (nothing for QSR itself).
typedef std::pair<std::string, std::function<void(psr::Qsr_options&)>> Qsr_variant;
const std::vector<Qsr_variant>& qsr_variants()
{
  static const std::vector<Qsr_variant> variants{
      {"QSR", [](psr::Qsr_options&) {}},
      {"QSR (patch alone)", [](psr::Qsr_options& o) { o.max_similar = 0; }},
      {"QSR (local linear merge)", [](psr::Qsr_options& o) { o.evaluation.kernel_heights = false; }},
      {"QSR (no registration)", [](psr::Qsr_options& o) { o.registration = false; }},
      {"QSR (least squares)", [](psr::Qsr_options& o) { o.robust = false; }},
      {"QSR (isotropic kernel)", [](psr::Qsr_options& o) { o.evaluation.anisotropic_kernel = false; }},
      {"QSR (no waves)", [](psr::Qsr_options& o) { o.evaluation.wave_kernel = false; }},
      {"QSR (no creases)", [](psr::Qsr_options& o) { o.evaluation.crease_kernel = false; }},
      {"QSR (no relaxation)", [](psr::Qsr_options& o) { o.evaluation.relaxation = false; }},
      {"QSR (paper's frames)", [](psr::Qsr_options& o) { o.evaluation.base_frames = false; }},
      {"QSR (similar patches' prior)", [](psr::Qsr_options& o) { o.evaluation.similar_prior = true; }},
      {"QSR (no merge)", [](psr::Qsr_options& o) { o.merge_similar_samples = false; }}};
  return variants;
}

/// the classical methods of the tables
const std::vector<std::string> classical_methods{"APSS", "RIMLS", "EAR", "local fit"};
/// methods that --methods can ask for besides them: APSS projecting EAR's output (the points placed as EAR
/// places them, as near the surface as APSS brings them: the "EAR followed by APSS")
const std::vector<std::string> other_methods{"EAR+APSS"};

Row run_method(const std::string& method, const Case& c, std::size_t output_count, const Config& cfg,
               psr::Report* report = nullptr)
{
  Row r;
  r.method = method;
  psr::Oriented_points out;
  psr::Report local_report;
  if(!report)
    report = &local_report;
  const psr::Peak_memory memory;
  const auto t0 = std::chrono::steady_clock::now();
  if(method == "input")
    out = c.input;
  else if(method == "local fit")
    out = psr::upsample("local-fit", c.input, output_count);
  else if(method == "EAR+APSS")
    out = psr::apss_project(c.input, psr::upsample("ear", c.input, output_count));
  else if(method == "APSS" || method == "RIMLS" || method == "EAR")
  {
    std::string name = method;
    for(char& ch : name)
      ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    out = psr::upsample(name, c.input, output_count);
  }
  else
  {
    psr::Qsr_options o = cfg.qsr;
    o.threads = cfg.threads;
    o.output_count = output_count;
    const auto v = std::find_if(qsr_variants().begin(), qsr_variants().end(),
                                [&](const Qsr_variant& x) { return x.first == method; });
    if(v == qsr_variants().end())
      throw std::invalid_argument("unknown method '" + method + "'");
    v->second(o);
    out = psr::super_resolve(c.input, o, report);
    r.estimate_mb = report->estimated_memory_bytes / 1e6;
  }
  r.seconds = method == "input" ? 0 : seconds_since(t0);
  if(method != "input" && memory.available())
    r.peak_mb = memory.peak_bytes() / 1e6;
  r.m = psr::measure(out, c.truth, [&](const psr::Vec3& q) { return c.shape->distance(q); });
  if(cfg.by_distance && method != "input")
    r.by_distance = error_by_distance_to_input(out, c);
  return r;
}

void print_rows(const std::vector<Row>& rows, double diagonal)
{
  std::printf(
      "| method | coverage | coverage / diag | accuracy | accuracy / diag | p99 | normal error (deg) | points | "
      "seconds | peak MB (estimate) |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for(const Row& r : rows)
  {
    char memory[64] = "";
    if(r.peak_mb >= 0)
      std::snprintf(memory, sizeof memory, r.estimate_mb >= 0 ? "%.0f (%.0f)" : "%.0f", r.peak_mb, r.estimate_mb);
    std::printf("| %s | %.3g | %.3g%% | %.3g | %.3g%% | %.3g | %.1f | %zu | %.2f | %s |\n", r.method.c_str(),
                r.m.coverage, 100 * r.m.coverage / diagonal, r.m.accuracy, 100 * r.m.accuracy / diagonal, r.m.p99,
                r.m.mean_normal_error_deg, r.m.size, r.seconds, memory);
  }
  if(std::any_of(rows.begin(), rows.end(), [](const Row& r) { return !r.by_distance.empty(); }))
  {
    std::printf("\nBy distance to the nearest input point (input spacings): share of the output, RMS accuracy\n\n"
                "| method |");
    for(int b = 0; b < distance_bins; ++b)
      std::printf(b + 1 < distance_bins ? " %.2f-%.2f |" : " %.2f- |", b * distance_bin, (b + 1) * distance_bin);
    std::printf("\n|---|");
    for(int b = 0; b < distance_bins; ++b)
      std::printf("---|");
    std::printf("\n");
    for(const Row& r : rows)
      if(!r.by_distance.empty())
      {
        std::printf("| %s |", r.method.c_str());
        for(const auto& bin : r.by_distance)
          std::printf(" %.1f%% %.3g |", 100 * bin.first, bin.second);
        std::printf("\n");
      }
  }
  std::fflush(stdout);
}

std::vector<Row> compare(const Case& c, const std::vector<std::string>& methods, const Config& cfg,
                         std::size_t output_count)
{
  std::vector<Row> rows;
  rows.push_back(run_method("input", c, 0, cfg));
  for(const std::string& m : methods)
    rows.push_back(run_method(m, c, output_count, cfg));
  return rows;
}

void table1(const Config& cfg)
{
  std::printf("\n## Table 1: %s, %zu input points (10%% of the truth), texture period %.1f input spacings, "
              "output 4x\n",
              cfg.shape.c_str(), cfg.points, cfg.period_in_spacings);
  for(double noise : {0.0001, 0.001, 0.005})
  {
    Case c = make_case(cfg.shape, cfg.points, cfg.period_in_spacings, noise, cfg.seed);
    std::printf("\n### noise %.2f%% of the diagonal (diagonal %.3g, input spacing %.3g)\n\n", 100 * noise, c.diagonal,
                c.spacing);
    print_rows(compare(c, {"QSR", "APSS", "RIMLS", "EAR", "local fit"}, cfg, 4 * c.input.size()), c.diagonal);
  }
}

/// Table 2: similar patches found across a sinusoid on a plane and the same sinusoid on a cylinder,
/// with the quadric+height descriptor and the plane+height one (the same over the tangent plane).
void table2(const Config& cfg)
{
  namespace PSRI = CGAL::Point_set_super_resolution::internal;
  const std::size_t n = cfg.quick ? 3000 : 12000;
  const double period = 0.2, amplitude = 0.02;
  auto plane = psr::make_sinusoid_plane(1.4, period, amplitude);
  auto cylinder = psr::make_sinusoid_cylinder(0.4, 1.6, period, amplitude);
  struct Scan
  {
    std::vector<psr::Vec3> p, n;
    std::unique_ptr<PSRI::Point_index> index;
  };
  auto scan = [&](const psr::Shape& shape, std::uint64_t seed) {
    Scan s;
    for(const psr::Oriented_point& q : shape.sample(n, seed))
    {
      s.p.push_back(q.p);
      s.n.push_back(q.n);
    }
    s.index.reset(new PSRI::Point_index(s.p));
    return s;
  };
  const Scan a = scan(*plane, cfg.seed), b = scan(*cylinder, cfg.seed + 1);
  std::printf(
      "\n## Table 2: similar patches across a sinusoid on a plane and on a cylinder\n\n"
      "%zu points each, period %.2f, amplitude %.3f, patch width 1.5 periods; similarity radius in units "
      "of the amplitude; mean (standard deviation) number of similar patches of a patch of one shape in "
      "the other shape, both directions\n\n| similarity radius | plane+height | quadric+height |\n|---|---|---|\n",
      n, period, amplitude);
  std::vector<std::vector<std::pair<double, double>>> results(2);
  const std::vector<double> radii{0.3, 0.4, 0.5, 0.6, 0.8, 1.};
  for(int quadric = 0; quadric < 2; ++quadric)
  {
    PSRI::Patch_parameters pp;
    pp.radius = 0.75 * period;
    pp.lr_side = 8;
    pp.robust = true;
    pp.quadric = quadric == 1;
    PSRI::Progress progress(nullptr);
    PSRI::Patch_set pa, pb;
    PSRI::build_patch_set(a.p, a.n, *a.index, pp, cfg.threads > 0 ? cfg.threads : PSRI::available_threads(), progress,
                          pa);
    PSRI::build_patch_set(b.p, b.n, *b.index, pp, cfg.threads > 0 ? cfg.threads : PSRI::available_threads(), progress,
                          pb);
    const std::vector<const PSRI::Patch_set*> sa{&pa}, sb{&pb};
    const PSRI::Descriptor_index ia(sa), ib(sb);
    for(double r : radii)
    {
      std::vector<double> counts;
      std::vector<PSRI::Match> m;
      for(int dir = 0; dir < 2; ++dir)
      {
        const PSRI::Patch_set& q = dir == 0 ? pa : pb;
        const PSRI::Descriptor_index& other = dir == 0 ? ib : ia;
        for(std::size_t i = 0; i < q.size(); i += 7)
          if(q.patch_valid[i])
          {
            other.query_descriptor(q.descriptor(i), q.descriptor_valid(i), r * amplitude, 1u << 20, 99, 0, m);
            counts.push_back(double(m.size()));
          }
      }
      double mean = 0, var = 0;
      for(double c : counts)
        mean += c;
      mean /= double(counts.size());
      for(double c : counts)
        var += (c - mean) * (c - mean);
      results[quadric].emplace_back(mean, std::sqrt(var / double(counts.size())));
    }
  }
  for(std::size_t k = 0; k < radii.size(); ++k)
    std::printf("| %.2f | %.1f (%.1f) | %.1f (%.1f) |\n", radii[k], results[0][k].first, results[0][k].second,
                results[1][k].first, results[1][k].second);
  std::fflush(stdout);
}

void ablation(const Config& cfg)
{
  std::printf("\n## Ablation: %s, %zu input points, period %.1f spacings, noise %g%%, output 4x\n\n", cfg.shape.c_str(),
              cfg.points, cfg.period_in_spacings, 100 * cfg.noise);
  Case c = make_case(cfg.shape, cfg.points, cfg.period_in_spacings, cfg.noise, cfg.seed);
  std::vector<std::string> methods;
  for(const Qsr_variant& v : qsr_variants())
    methods.push_back(v.first);
  methods.push_back("local fit");
  if(!cfg.methods.empty())
    methods = cfg.methods;
  print_rows(compare(c, methods, cfg, 4 * c.input.size()), c.diagonal);
}

void shapes_table(const Config& cfg)
{
  std::printf("\n## Every shape: %zu input points, period %.1f spacings, noise %g%%, output 4x\n", cfg.points,
              cfg.period_in_spacings, 100 * cfg.noise);
  std::vector<std::string> names = psr::shape_names();
  if(cfg.shape_given)
    names = {cfg.shape};
  for(const std::string& m : cfg.meshes)
    names.push_back("mesh:" + m);
  for(const std::string& name : names)
  {
    Case c = make_case(name, cfg.points, cfg.period_in_spacings, cfg.noise, cfg.seed, cfg.partial_facing);
    std::printf("\n### %s (diagonal %.3g)", name.c_str(), c.diagonal);
    if(cfg.partial_facing > -2)
      std::printf(", one partial scan of %zu points (facing over %.2f)", c.input.size(), cfg.partial_facing);
    std::printf("\n\n");
    std::vector<std::string> methods{"QSR", "QSR (patch alone)", "APSS", "RIMLS", "EAR", "local fit"};
    if(cfg.unmerged_row)
      methods.insert(methods.begin() + 1, "QSR (no merge)");
    if(!cfg.methods.empty())
      methods = cfg.methods;
    print_rows(compare(c, methods, cfg, 4 * c.input.size()), c.diagonal);
  }
}

/// The error budget of one QSR run against the generator's truth: the RMS distance to the true surface
/// of what each stage produces, on a subset of the patches.
class Diagnosis : public CGAL::Point_set_super_resolution::internal::Stage_observer
{
public:
  typedef CGAL::Point_set_super_resolution::internal::Settings Settings;
  typedef CGAL::Point_set_super_resolution::internal::Patch_set Patch_set;
  typedef CGAL::Point_set_super_resolution::internal::Point_index Point_index;
  typedef CGAL::Point_set_super_resolution::internal::Match Match;
  typedef CGAL::Point_set_super_resolution::internal::Super_resolved_surface Surface;

  Diagnosis(const psr::Shape& shape, std::size_t patches_to_probe) : m_shape(shape), m_probe(patches_to_probe) {}

  /// (name, RMS distance to the surface, count, median, 90th percentile) in the order measured
  std::vector<std::tuple<std::string, double, std::size_t, double, double>> lines;

  void similar_patches(const Settings& s, const Patch_set& patches, const Point_index&,
                       const std::vector<std::vector<Match>>& matches) override
  {
    namespace PSRI = CGAL::Point_set_super_resolution::internal;
    m_radius = s.patch_radius;
    m_stride = std::max<std::size_t>(1, patches.size() / m_probe);
    std::vector<double> own, lifted_identity, lifted_registered, alone;
    std::vector<PSRI::Weighted_sample> scratch;
    PSRI::Height_field_workspace ws;
    PSRI::Height_field field;
    const std::vector<const Patch_set*> sets{&patches};
    const PSRI::Grid_geometry grid = PSRI::sr_grid(s.patch_radius, s.sr_side);
    // the distances to the surface of match m's samples lifted onto the patch of frame f
    auto lift_in = [&](const PSRI::Local_frame& f, const Match& m, std::vector<double>& out) {
      for(std::size_t k = patches.sample_offset[m.patch]; k < patches.sample_offset[m.patch + 1]; ++k)
      {
        const PSRI::Patch_point& p = patches.samples[k];
        float u, v;
        m.lift(p.u, p.v, u, v);
        if(std::abs(u) > s.patch_radius || std::abs(v) > s.patch_radius)
          continue;
        out.push_back(m_shape.distance(PSRI::from_patch_coordinates(f, u, v, p.h + m.height_correction(u, v))));
      }
    };
    // the distances to the surface of patch i's fine field from `ms`, at its central bins
    auto fine_field_errors = [&](std::size_t i, std::vector<Match> ms, std::vector<double>& out) {
      PSRI::synthesize_patch(sets, 0, static_cast<std::uint32_t>(i), ms, {}, grid, s.robust, 0, 0, field, scratch, ws,
                             s.kernel);
      field_errors(patches.frames[i], field.grid, field.height.data(), field.valid.data(), out);
    };
    for(std::size_t i = 0; i < patches.size(); i += m_stride)
    {
      if(!patches.patch_valid[i])
        continue;
      const PSRI::Local_frame& f = patches.frames[i];
      auto lift = [&](const Match& m, std::vector<double>& out) { lift_in(f, m, out); };
      Match self;
      self.patch = static_cast<std::uint32_t>(i);
      lift(self, own);
      for(const Match& m : matches[i])
      {
        Match identity;
        identity.patch = m.patch;
        identity.flipped = m.flipped;
        lift(identity, lifted_identity);
        lift(m, lifted_registered);
      }
      fine_field_errors(i, {}, alone);
    }
    add("own samples, through patch coordinates", own);
    add("similar patches' samples lifted, frames only", lifted_identity);
    add("similar patches' samples lifted, registered", lifted_registered);
    add("fine field, patch alone (central bins)", alone);
    {
      // oracle: each similar patch registered onto the truth
      std::vector<double> lifted, fine, floor, alone_same;
      const PSRI::Grid_geometry tg = PSRI::sr_grid(s.patch_radius, s.sr_side);
      PSRI::Height_field truth;
      for(std::size_t i = 0; i < patches.size(); i += m_stride)
      {
        if(!patches.patch_valid[i] || matches[i].empty())
          continue;
        const PSRI::Local_frame& f = patches.frames[i];
        truth_field(f, s.patch_radius, tg, truth);
        field_errors(f, truth.grid, truth.height.data(), truth.valid.data(), floor);
        std::vector<Match> ms = matches[i];
        for(Match& m : ms)
        {
          for(int r = 0; r < 3; ++r)
            PSRI::refine_registration(patches, truth, false, patches.lr_grid.bin_width, m);
          lift_in(f, m, lifted);
        }
        fine_field_errors(i, ms, fine);
        fine_field_errors(i, {}, alone_same);
      }
      add("the truth as a fine field (the floor of the next two)", floor);
      add("lifted [registered onto the truth]", lifted);
      add("fine field [registered onto the truth]", fine);
      // the patches with similar patches are not all the patches (those without are harder: the
      // scan's border), so the patch alone on the same patches is the reference of the line above
      add("fine field, patch alone, on the same patches", alone_same);
    }
  }

  void super_resolved_patches(const Surface& surface) override
  {
    std::vector<double> e;
    for(std::size_t i = 0; i < surface.patch_valid.size(); i += m_stride)
      if(surface.patch_valid[i])
        field_errors(surface.patches->frames[i], surface.grid, surface.heights.data() + i * surface.grid.size(),
                     surface.bin_valid.data() + i * surface.grid.size(), e);
    add("fine field, with similar patches (central bins)", e);
  }

  void candidates(const std::vector<psr::Vec3>& points) override
  {
    std::vector<double> e;
    for(std::size_t i = 0; i < points.size(); i += std::max<std::size_t>(1, points.size() / 20000))
      e.push_back(m_shape.distance(points[i]));
    add("candidates, projected", e);
  }

  /// the RMS of distances says how large the errors are, the median and the 90th percentile whether a
  /// few large ones make it (the projection's robust mean of 8 patches rejects those)
  void add(const std::string& name, std::vector<double> e)
  {
    const double r = psr::rms(e);
    auto quantile = [&](double q) {
      if(e.empty())
        return 0.;
      auto k = e.begin() + static_cast<std::ptrdiff_t>(q * double(e.size() - 1));
      std::nth_element(e.begin(), k, e.end());
      return *k;
    };
    const double median = quantile(0.5), p90 = quantile(0.9);
    lines.emplace_back(name, r, e.size(), median, p90);
  }

private:
  /// distances to the surface of the valid bins within half the patch radius of the centre
  void field_errors(const CGAL::Point_set_super_resolution::internal::Local_frame& f,
                    const CGAL::Point_set_super_resolution::internal::Grid_geometry& g, const float* h,
                    const std::uint8_t* valid, std::vector<double>& out) const
  {
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const double u = g.centre(a), v = g.centre(b);
        if(!valid[a * g.side + b] || std::abs(u) > 0.5 * m_radius || std::abs(v) > 0.5 * m_radius)
          continue;
        out.push_back(m_shape.distance(
            CGAL::Point_set_super_resolution::internal::from_patch_coordinates(f, u, v, h[a * g.side + b])));
      }
  }

  /// the truth as a height field over patch i's grid `g`: at each bin, the height along the quadric's
  /// normal where the true surface is (Brent's minimisation of the distance to the surface along the
  /// normal, within a third of the radius); a bin whose best height is not on the surface is invalid
  void truth_field(const CGAL::Point_set_super_resolution::internal::Local_frame& f, double radius,
                   const CGAL::Point_set_super_resolution::internal::Grid_geometry& g,
                   CGAL::Point_set_super_resolution::internal::Height_field& out) const
  {
    namespace PSRI = CGAL::Point_set_super_resolution::internal;
    out.grid = g;
    out.height.assign(g.size(), 0.f);
    out.valid.assign(g.size(), 0);
    for(int a = 0; a < g.side; ++a)
      for(int b = 0; b < g.side; ++b)
      {
        const double u = g.centre(a), v = g.centre(b);
        auto d = [&](double h) { return m_shape.distance(PSRI::from_patch_coordinates(f, u, v, h)); };
        const double h =
            boost::math::tools::brent_find_minima(d, -radius / 3, radius / 3, std::numeric_limits<double>::digits / 2)
                .first;
        if(d(h) < 1e-3 * g.bin_width)
        {
          out.height[a * g.side + b] = static_cast<float>(h);
          out.valid[a * g.side + b] = 1;
        }
      }
  }

  const psr::Shape& m_shape;
  std::size_t m_probe;
  std::size_t m_stride = 1;
  double m_radius = 0;
};

void multi_scan_table(const Config& cfg)
{
  auto probe = psr::make_shape(cfg.shape, 0.1, 0.);
  const double spacing = std::sqrt(probe->area() / double(cfg.points));
  auto shape =
      psr::make_shape(cfg.shape, cfg.period_in_spacings * spacing, cfg.shape == "smooth-torus" ? 0. : spacing / 3.);
  const psr::Oriented_points truth = shape->sample(10 * cfg.points, cfg.seed);
  psr::Multi_scan_options mo;
  mo.scans = 8;
  mo.noise_fraction = cfg.noise;
  mo.seed = cfg.seed + 4;
  mo.smoothing_radius = 2. * cfg.period_in_spacings * spacing;
  const psr::Multi_scan data = psr::make_multi_scan(truth, shape->diagonal(), mo);
  std::printf("\n## Multi-scan: %s, %zu points over the surface, period %.1f spacings, noise %.3g%%; the target "
              "(%zu points) and other partial scans in their own poses, output %zu\n\n",
              cfg.shape.c_str(), cfg.points, cfg.period_in_spacings, 100 * cfg.noise, data.scans[0].size(),
              4 * data.scans[0].size());
  std::printf("| scans | accuracy | accuracy / diag | coverage | points | similar patches merged per merged patch | "
              "merged from each scan | seconds | peak MB (estimate) |\n|---|---|---|---|---|---|---|---|---|\n");
  for(std::size_t count : {std::size_t(1), std::size_t(2), std::size_t(4), std::size_t(8)})
  {
    const std::vector<psr::Oriented_points> scans(data.scans.begin(), data.scans.begin() + count);
    psr::Qsr_options o = cfg.qsr;
    o.threads = cfg.threads;
    o.output_count = 4 * data.scans[0].size();
    psr::Report report;
    const psr::Peak_memory memory;
    const auto t0 = std::chrono::steady_clock::now();
    const psr::Oriented_points out = psr::super_resolve_scans(scans, o, &report);
    const double seconds = seconds_since(t0);
    const double peak = memory.available() ? memory.peak_bytes() / 1e6 : -1;
    const psr::Metrics m = psr::measure(out, data.target_truth, [&](const psr::Vec3& q) { return shape->distance(q); });
    std::size_t twins = 0;
    std::string each;
    for(const auto& scan : report.scans)
    {
      twins += scan.number_of_merged_similar_patches;
      each += (each.empty() ? "" : " ") + std::to_string(scan.number_of_merged_similar_patches);
    }
    std::printf("| %zu | %.3g | %.3g%% | %.3g | %zu | %.2f | %s | %.1f | %.0f (%.0f) |\n", count, m.accuracy,
                100 * m.accuracy / shape->diagonal(), m.coverage, m.size,
                report.number_of_patches_with_merged_samples
                    ? double(twins) / double(report.number_of_patches_with_merged_samples)
                    : 0.,
                each.c_str(), seconds, peak, report.estimated_memory_bytes / 1e6);
    std::fflush(stdout);
  }
}

void diagnose(const Config& cfg)
{
  for(double noise : {0.0001, 0.001})
  {
    if(cfg.quick && noise > 0.0001)
      break;
    Case c = make_case(cfg.shape, cfg.points, cfg.period_in_spacings, noise, cfg.seed);
    std::printf("\n## Error budget: %s, %zu input points, period %.1f spacings, noise %.2f%%, output 4x\n\n"
                "RMS distance to the true surface of what each stage produces (input spacing %.3g)\n\n"
                "| stage | RMS | / spacing | median | 90%% | samples |\n|---|---|---|---|---|---|\n",
                cfg.shape.c_str(), cfg.points, cfg.period_in_spacings, 100 * noise, c.spacing);
    Diagnosis d(*c.shape, 1500);
    psr::Qsr_options o = cfg.qsr;
    o.threads = cfg.threads;
    o.output_count = 4 * c.input.size();
    o.evaluation.observer = &d;
    std::vector<double> in;
    for(const psr::Oriented_point& p : c.input)
      in.push_back(c.shape->distance(p.p));
    d.add("input points", in);
    psr::Report report;
    const psr::Oriented_points out = psr::super_resolve(c.input, o, &report);
    std::vector<double> e;
    for(const psr::Oriented_point& p : out)
      e.push_back(c.shape->distance(p.p));
    d.add("output", e);
    for(const auto& l : d.lines)
      std::printf("| %s | %.3g | %.3f | %.3g | %.3g | %zu |\n", std::get<0>(l).c_str(), std::get<1>(l),
                  std::get<1>(l) / c.spacing, std::get<3>(l), std::get<4>(l), std::get<2>(l));
    std::printf("\nm_lr %d, m_sr %d, r %.3g, r_sim %.3g, mean similar patches %.1f, patches using them %zu of %zu\n",
                report.number_of_low_resolution_bins, report.number_of_super_resolution_bins, report.patch_radius,
                report.similarity_radius, report.mean_number_of_similar_patches,
                report.number_of_patches_using_similar_patches, report.number_of_patches);
    std::fflush(stdout);
  }
}

} // namespace

int main(int argc, char** argv)
{
  Config cfg;
  bool t1 = false, t2 = false, ts = false, ta = false, td = false, tm = false;
  for(int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if(i + 1 >= argc)
      {
        std::cerr << "super_resolution_benchmark: option " << a << " expects a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if(a == "--quick")
      cfg.quick = true;
    else if(a == "--by-distance")
      cfg.by_distance = true;
    else if(a == "--unmerged-row")
      cfg.unmerged_row = true;
    else if(a == "--no-merge")
      cfg.qsr.merge_similar_samples = false;
    else if(a == "--methods")
    {
      std::stringstream list(value());
      for(std::string m; std::getline(list, m, ',');)
        if(!m.empty())
          cfg.methods.push_back(m);
    }
    else if(a == "--table1")
      t1 = true;
    else if(a == "--table2")
      t2 = true;
    else if(a == "--shapes")
      ts = true;
    else if(a == "--ablation")
      ta = true;
    else if(a == "--diagnose")
      td = true;
    else if(a == "--multi-scan")
      tm = true;
    else if(a == "--shape")
    {
      cfg.shape = value();
      cfg.shape_given = true;
    }
    else if(a == "--mesh")
      cfg.meshes.push_back(value());
    else if(a == "--points")
      cfg.points = std::stoul(value());
    else if(a == "--seed")
      cfg.seed = std::stoull(value());
    else if(a == "--threads")
      cfg.threads = std::stoi(value());
    else if(a == "--sr-bins")
      cfg.qsr.sr_side = std::stoul(value());
    else if(a == "--lr-bins")
      cfg.qsr.lr_side = std::stoul(value());
    else if(a == "--max-similar")
      cfg.qsr.max_similar = std::stoul(value());
    else if(a == "--patch-radius")
      cfg.qsr.patch_radius = std::stod(value());
    else if(a == "--similarity-radius")
      cfg.qsr.similarity_radius = std::stod(value());
    else if(a == "--period")
      cfg.period_in_spacings = std::stod(value());
    else if(a == "--noise")
      cfg.noise = std::stod(value()) / 100.;
    else if(a == "--partial")
      cfg.partial_facing = std::stod(value());
    else
    {
      std::cerr << "super_resolution_benchmark: unknown option '" << a << "'\n";
      return 2;
    }
  }
  std::vector<std::string> known = classical_methods;
  known.insert(known.end(), other_methods.begin(), other_methods.end());
  for(const Qsr_variant& v : qsr_variants())
    known.push_back(v.first);
  for(const std::string& m : cfg.methods)
    if(std::find(known.begin(), known.end(), m) == known.end())
    {
      std::cerr << "super_resolution_benchmark: unknown method '" << m << "' in --methods\n";
      return 2;
    }
  if(cfg.quick)
    cfg.points = std::min<std::size_t>(cfg.points, 4000);
  if(!t1 && !t2 && !ts && !ta && !td && !tm)
    t1 = t2 = ts = ta = true;
  try
  {
    if(td)
      diagnose(cfg);
    if(ta)
      ablation(cfg);
    if(t1)
      table1(cfg);
    if(t2)
      table2(cfg);
    if(ts)
      shapes_table(cfg);
    if(tm)
      multi_scan_table(cfg);
  }
  catch(const std::exception& e)
  {
    std::cerr << "super_resolution_benchmark: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
