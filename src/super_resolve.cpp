// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// super_resolve: the command-line tool.

#include "psr/baselines.h"
#include "psr/evaluation.h"
#include "psr/io.h"
#include "psr/qsr.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

namespace {

const char* usage =
    "usage: super_resolve INPUT -o OUTPUT [options]\n"
    "  INPUT   .xyz (3 or 6 columns), .ply or .off; normals are estimated when missing\n"
    "  OUTPUT  .xyz (x y z nx ny nz) or .ply (binary, with normals)\n"
    "options:\n"
    "  --patch-radius R       patch radius (default: 3 average spacings)\n"
    "  --similarity-radius S  similarity radius (default: from the data)\n"
    "  --lr-bins M            low-resolution grid side (default: from the patch radius)\n"
    "  --sr-bins M            super-resolution grid side (default: from the similarity weights)\n"
    "  --max-similar K        similar patches per patch (default 16; 0: local fit only)\n"
    "  --method M             qsr (default), or a baseline to compare with: apss, rimls, ear, local-fit\n"
    "                         (baselines make --output-size points, default 4 times the input)\n"
    "  --output-size N        exact number of output points (default: natural density)\n"
    "  --threads T            threads (default: all cores)\n"
    "  --remove-outliers      remove up to 5% outliers first (CGAL::remove_outliers)\n"
    "  --no-robust            least squares instead of L1 fits\n"
    "  --no-registration      lift similar patches without registering them\n"
    "  --quiet                print nothing but errors\n"
    "  -h, --help             this help\n";

std::atomic<bool> interrupted{false};
extern "C" void on_signal(int)
{
  interrupted.store(true);
}

struct Usage_error : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

double parse_double(const std::string& opt, const std::string& v)
{
  std::istringstream s(v);
  double x;
  if(!(s >> x) || !s.eof())
    throw Usage_error("option " + opt + " expects a number, got '" + v + "'");
  return x;
}

long long parse_int(const std::string& opt, const std::string& v, long long lo, long long hi)
{
  std::istringstream s(v);
  long long x;
  if(!(s >> x) || !s.eof() || x < lo || x > hi)
    throw Usage_error("option " + opt + " expects an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "], got '" + v + "'");
  return x;
}

} // namespace

int main(int argc, char** argv)
{
  std::string input, output;
  psr::Qsr_options o;
  bool quiet = false;
  std::string method = "qsr";
  bool outliers = false;
  try
  {
    for(int i = 1; i < argc; ++i)
    {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if(i + 1 >= argc)
          throw Usage_error("option " + a + " expects a value");
        return argv[++i];
      };
      if(a == "-h" || a == "--help")
      {
        std::cout << usage;
        return 0;
      }
      else if(a == "-o" || a == "--output")
        output = value();
      else if(a == "--patch-radius")
        o.patch_radius = parse_double(a, value());
      else if(a == "--similarity-radius")
        o.similarity_radius = parse_double(a, value());
      else if(a == "--lr-bins")
        o.lr_bins = static_cast<unsigned int>(parse_int(a, value(), 2, 64));
      else if(a == "--sr-bins")
        o.sr_bins = static_cast<unsigned int>(parse_int(a, value(), 2, 256));
      else if(a == "--max-similar")
        o.max_similar = static_cast<unsigned int>(parse_int(a, value(), 0, 4096));
      else if(a == "--output-size")
        o.output_size = static_cast<std::size_t>(parse_int(a, value(), 1, 2000000000LL));
      else if(a == "--threads")
        o.threads = static_cast<int>(parse_int(a, value(), 1, 1024));
      else if(a == "--method")
      {
        method = value();
        const auto names = psr::method_names();
        if(std::find(names.begin(), names.end(), method) == names.end())
          throw Usage_error("unknown method '" + method + "' (qsr, apss, rimls, ear or local-fit)");
      }
      else if(a == "--remove-outliers")
        outliers = true;
      else if(a == "--no-robust")
        o.robust = false;
      else if(a == "--no-registration")
        o.registration = false;
      else if(a == "--quiet")
        quiet = true;
      else if(!a.empty() && a[0] == '-')
        throw Usage_error("unknown option '" + a + "'");
      else if(input.empty())
        input = a;
      else
        throw Usage_error("unexpected argument '" + a + "'");
    }
    if(input.empty())
      throw Usage_error("no input file");
    if(output.empty())
      throw Usage_error("no output file (-o OUTPUT)");
    if(o.patch_radius < 0 || o.similarity_radius < 0)
      throw Usage_error("radii must be positive");
    {
      // refuse to overwrite the input: the same path, or another name of the same file
      struct stat a, b;
      if(input == output || (::stat(input.c_str(), &a) == 0 && ::stat(output.c_str(), &b) == 0 &&
                             a.st_dev == b.st_dev && a.st_ino == b.st_ino))
        throw Usage_error("the output '" + output + "' is the input file");
    }
    const std::string ext = psr::extension(output);
    if(ext != ".xyz" && ext != ".ply")
      throw Usage_error("output '" + output + "' must end in .xyz or .ply");
  }
  catch(const Usage_error& e)
  {
    std::cerr << "super_resolve: " << e.what() << " (see --help)\n";
    return 2;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const bool tty = !quiet && ::isatty(2);
  try
  {
    const auto t0 = std::chrono::steady_clock::now();
    psr::Read_result in = psr::read_point_set(input);
    if(in.points.empty())
      throw psr::File_error("'" + input + "' holds no point");
    if(!quiet)
    {
      std::cout << "read " << in.points.size() << " points from " << input
                << (in.has_normals ? " (with normals)" : " (no normals)") << "\n";
      if(in.skipped_lines)
        std::cout << "warning: skipped " << in.skipped_lines << " unreadable lines\n";
    }
    if(!in.has_normals)
    {
      if(in.points.size() < 20)
        throw psr::File_error("'" + input + "' has too few points (" + std::to_string(in.points.size()) +
                              ") to estimate normals");
      psr::estimate_normals(in.points, 18);
      const std::size_t unoriented = psr::orient_normals_mst(in.points, 18);
      if(!quiet)
        std::cout << "estimated normals by jet fitting (18 neighbours) and oriented them by MST"
                  << (unoriented ? " (" + std::to_string(unoriented) + " could not be oriented)" : std::string())
                  << "\n";
    }
    else if(psr::orientation_conflict_fraction(in.points) >
            CGAL::Point_set_super_resolution::maximum_orientation_conflict_fraction)
    {
      // the file's normals have random signs (a scanner's or PCA's): keep their directions, orient them
      const double before = psr::orientation_conflict_fraction(in.points);
      const std::size_t before_count = in.points.size();
      in.points.erase(std::remove_if(in.points.begin(), in.points.end(),
                                     [](const psr::Oriented_point& q) {
                                       return !q.p.allFinite() || !q.n.allFinite() || !(q.n.norm() > 0);
                                     }),
                      in.points.end());
      const std::size_t unoriented = psr::orient_normals_mst(in.points, 18);
      if(!quiet)
        std::cout << "warning: the normals are not consistently oriented (" << std::lround(100 * before)
                  << "% of neighbouring normals point to opposite sides); oriented them by MST (18 neighbours)"
                  << (unoriented ? ", " + std::to_string(unoriented) + " could not be oriented" : std::string())
                  << (before_count > in.points.size()
                          ? ", " + std::to_string(before_count - in.points.size()) + " non-finite points dropped"
                          : std::string())
                  << "\n";
    }
    if(outliers)
    {
      const std::size_t removed = psr::remove_outliers(in.points);
      if(!quiet)
        std::cout << "removed " << removed << " outliers (CGAL::remove_outliers, 24 neighbours)\n";
    }
    int last_percent = -1;
    o.callback = [&](double f) {
      if(tty)
      {
        const int pc = static_cast<int>(f * 100);
        if(pc != last_percent)
        {
          last_percent = pc;
          std::fprintf(stderr, "\r%3d%%", pc);
          std::fflush(stderr);
        }
      }
      return !interrupted.load();
    };
    if(method != "qsr")
    {
      const std::size_t count = o.output_size ? o.output_size : 4 * in.points.size();
      const auto t1 = std::chrono::steady_clock::now();
      const psr::Oriented_points out = psr::upsample(method, in.points, count);
      if(interrupted.load())
      {
        std::cerr << "super_resolve: interrupted, no output written\n";
        return 130;
      }
      if(out.empty())
        throw psr::File_error("the " + method + " upsampling produced no point");
      psr::write_point_set(output, out);
      if(!quiet)
        std::cout << method << ": wrote " << out.size() << " points to " << output << " in "
                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() << " s\n";
      return 0;
    }
    psr::Report report;
    psr::Oriented_points out = psr::super_resolve(in.points, o, &report);
    if(tty)
      std::fprintf(stderr, "\r    \r");
    if(report.cancelled || interrupted.load())
    {
      std::cerr << "super_resolve: interrupted, no output written\n";
      return 130;
    }
    if(out.empty())
      throw psr::File_error("the super-resolution produced no point");
    psr::write_point_set(output, out);
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if(!quiet)
    {
      std::cout << "parameters: patch_radius " << report.patch_radius << " (average spacing " << report.average_spacing
                << "), similarity_radius " << report.similarity_radius << ", bins "
                << report.number_of_low_resolution_bins << "x" << report.number_of_low_resolution_bins << " -> "
                << report.number_of_super_resolution_bins << "x" << report.number_of_super_resolution_bins
                << ", at most " << report.maximum_number_of_similar_patches << " similar patches"
                << (report.robust ? ", robust" : ", least squares") << (report.registration ? ", registered" : "")
                << ", " << report.number_of_threads << " threads\n";
      if(report.number_of_duplicate_points)
        std::cout << "warning: ignored " << report.number_of_duplicate_points << " duplicated points\n";
      if(report.number_of_dropped_points)
        std::cout << "warning: ignored " << report.number_of_dropped_points
                  << " points with non-finite coordinates or zero normals\n";
      std::cout << "patches: " << report.number_of_patches
                << ", similar patches per patch: " << report.mean_number_of_similar_patches
                << " (weight sum K = " << report.mean_similarity_weight_sum
                << "), candidates: " << report.number_of_candidates << "\n";
      std::cout << "stages:";
      for(const auto& st : report.stage_seconds)
        std::cout << " " << st.first << " " << st.second << " s;";
      std::cout << "\n";
      std::cout << "wrote " << out.size() << " points to " << output << " (" << in.points.size() << " -> " << out.size()
                << ", x" << double(out.size()) / double(in.points.size()) << ") in " << total << " s\n";
    }
    return 0;
  }
  catch(const std::bad_alloc&)
  {
    if(tty)
      std::fprintf(stderr, "\r    \r");
    std::cerr << "super_resolve: out of memory (try fewer output points or smaller grids)\n";
    return 1;
  }
  catch(const std::exception& e)
  {
    if(tty)
      std::fprintf(stderr, "\r    \r");
    std::cerr << "super_resolve: " << e.what() << "\n";
    return 1;
  }
}
