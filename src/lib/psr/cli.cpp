// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/cli.h"

#include "psr/baselines.h"
#include "psr/preprocess.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace psr {

const char* const tool_usage =
    "usage: super_resolve INPUT [MORE ...] -o OUTPUT [options]\n"
    "  INPUT   .xyz (3 or 6 columns), .ply or .off; normals are estimated when missing, and oriented\n"
    "          when their signs are not consistent\n"
    "  MORE    other scans of the object, or of objects sharing its texture, each in its own pose,\n"
    "          density and format (no registration): their similar patches enhance INPUT, the one\n"
    "          super-resolved (multi-scan, through the merge; qsr only)\n"
    "  OUTPUT  .xyz (x y z nx ny nz) or .ply (binary, with normals)\n"
    "options:\n"
    "  --patch-radius R       patch radius (default: 6 average spacings, at most half the radius of\n"
    "                         curvature; 3 with --no-merge or where the merge does not run)\n"
    "  --similarity-radius S  similarity radius (default: from the data)\n"
    "  --lr-bins M            low-resolution grid side (default: from the patch radius)\n"
    "  --sr-bins M            super-resolution grid side (default: from the similarity weights)\n"
    "  --max-similar K        similar patches per patch (default 16; 0: local fit only)\n"
    "  --method M             qsr (default), or a baseline to compare with: apss, rimls, ear, local-fit\n"
    "                         (baselines make --output-size points, default 4 times the input)\n"
    "  --output-size N        exact number of output points (default: natural density)\n"
    "  --threads T            threads (default and 0: all cores)\n"
    "  --remove-outliers      remove up to 5% outliers first (CGAL::remove_outliers)\n"
    "  --no-robust            least squares instead of L1 fits\n"
    "  --no-registration      lift similar patches without registering them\n"
    "  --no-merge             do not refit the fine fields with their most similar patches' samples:\n"
    "                         2 to 7 times faster, less accurate where the detail repeats (the merge\n"
    "                         is what recovers it best); --merge-similar: the default, which runs\n"
    "                         it only where the scan shows a detail for it (see --explain)\n"
    "  --explain              print the parameters a run would choose and why, then stop (no -o)\n"
    "  --quiet                print nothing but errors\n"
    "  --version              the version\n"
    "  -h, --help             this help\n"
    "Options take their value as the next argument or after '=' (--output-size=10000).\n";

#ifndef PSR_VERSION
#define PSR_VERSION "unknown"
#endif
const char* const tool_version = "super_resolve (Point_set_super_resolution) " PSR_VERSION;

namespace {

double parse_double(const std::string& opt, const std::string& v)
{
  std::istringstream s(v);
  double x;
  if(!(s >> x) || !s.eof() || !std::isfinite(x))
    throw Usage_error("option " + opt + " expects a finite number, got '" + v + "'");
  return x;
}

/// A radius given on the command line: positive (leaving the option out selects the default)
double parse_radius(const std::string& opt, const std::string& v)
{
  const double x = parse_double(opt, v);
  if(!(x > 0))
    throw Usage_error("option " + opt + " expects a positive length, got '" + v +
                      "' (leave the option out for the default)");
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

namespace {
/// The options of a command line checked together: an input, an output of a known extension that is
/// not the input (unless only explaining).
void check_arguments(const Tool_options& t)
{
  if(t.input.empty())
    throw Usage_error("no input file");
  if(t.explain && t.method != "qsr")
    throw Usage_error("--explain explains the parameters of the qsr method only");
  if(!t.other_inputs.empty() && t.method != "qsr")
    throw Usage_error("other scans (" + t.other_inputs.front() + ") are for the qsr method only");
  if(t.output.empty() && t.explain)
    return;
  if(t.output.empty())
    throw Usage_error("no output file (-o OUTPUT)");
  {
    // refuse to overwrite the input: the same path, or another name of the same file
    struct stat a, b;
    std::vector<std::string> inputs = t.other_inputs;
    inputs.insert(inputs.begin(), t.input);
    for(const std::string& in : inputs)
      if(in == t.output || (::stat(in.c_str(), &a) == 0 && ::stat(t.output.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
                            a.st_ino == b.st_ino))
        throw Usage_error("the output '" + t.output + "' is the input file" + (in == t.input ? "" : " " + in));
  }
  const std::string ext = extension(t.output);
  if(ext != ".xyz" && ext != ".ply")
    throw Usage_error("output '" + t.output + "' must end in .xyz or .ply");
}
} // namespace

Tool_options parse_arguments(const std::vector<std::string>& args)
{
  Tool_options t;
  Qsr_options& o = t.qsr;
  for(std::size_t i = 0; i < args.size(); ++i)
  {
    // --option=value is --option value
    std::string a = args[i];
    std::string attached;
    bool has_attached = false;
    const std::size_t eq = a.find('=');
    if(a.compare(0, 2, "--") == 0 && eq != std::string::npos)
    {
      attached = a.substr(eq + 1);
      a.erase(eq);
      has_attached = true;
    }
    bool value_taken = false;
    auto value = [&]() -> std::string {
      value_taken = true;
      if(has_attached)
        return attached;
      if(i + 1 >= args.size())
        throw Usage_error("option " + a + " expects a value");
      return args[++i];
    };
    if(a == "-h" || a == "--help")
    {
      t.help = true;
      return t;
    }
    else if(a == "--version")
    {
      t.version = true;
      return t;
    }
    else if(a == "-o" || a == "--output")
      t.output = value();
    else if(a == "--patch-radius")
      o.patch_radius = parse_radius(a, value());
    else if(a == "--similarity-radius")
      o.similarity_radius = parse_radius(a, value());
    else if(a == "--lr-bins")
      o.lr_side = static_cast<unsigned int>(parse_int(a, value(), 2, 64));
    else if(a == "--sr-bins")
      o.sr_side = static_cast<unsigned int>(parse_int(a, value(), 2, 256));
    else if(a == "--max-similar")
      o.max_similar = static_cast<unsigned int>(parse_int(a, value(), 0, 4096));
    else if(a == "--output-size")
      o.output_count = static_cast<std::size_t>(parse_int(a, value(), 1, 2000000000LL));
    else if(a == "--threads")
      o.threads = static_cast<int>(parse_int(a, value(), 0, 1024));
    else if(a == "--method")
    {
      t.method = value();
      const auto names = method_names();
      if(std::find(names.begin(), names.end(), t.method) == names.end())
        throw Usage_error("unknown method '" + t.method + "' (qsr, apss, rimls, ear or local-fit)");
    }
    else if(a == "--remove-outliers")
      t.remove_outliers = true;
    else if(a == "--no-robust")
      o.robust = false;
    else if(a == "--no-registration")
      o.registration = false;
    else if(a == "--merge-similar")
      o.merge_similar_samples = true;
    else if(a == "--no-merge")
      o.merge_similar_samples = false;
    else if(a == "--quiet")
      t.quiet = true;
    else if(a == "--explain")
      t.explain = true;
    else if(!a.empty() && a[0] == '-')
      throw Usage_error("unknown option '" + a + "'");
    else if(t.input.empty())
      t.input = a;
    else
      t.other_inputs.push_back(a);
    if(has_attached && !value_taken)
      throw Usage_error("option " + a + " takes no value");
  }
  check_arguments(t);
  return t;
}

namespace {
/// a length with its significant digits (a scan may be in metres or in micrometres)
std::string format_number(double x)
{
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", x);
  return buffer;
}
/// Normals estimated (unless `has_normals`) and oriented on each separate part of the scan on its own:
/// the orientation propagates from a part's highest point along its neighbours and cannot cross to
/// another part (a second object's normals came out half flipped); a part of fewer than 20 points is a
/// stray, dropped. What was done goes to `messages` (`conflicts`: the file's normals' conflict fraction).
void orient_by_parts(Oriented_points& pts, bool has_normals, double conflicts, const std::string& name,
                     std::vector<std::string>& messages)
{
  const unsigned int k = 18;
  const std::size_t smallest_part = 20;
  double link = 0;
  const std::vector<std::vector<std::uint32_t>> parts = separate_parts(pts, k, 4., link);
  std::size_t strays = 0, stray_groups = 0, kept_parts = 0;
  for(const std::vector<std::uint32_t>& part : parts)
    if(part.size() < smallest_part)
    {
      strays += part.size();
      ++stray_groups;
    }
    else
      ++kept_parts;
  if(kept_parts == 0)
    throw File_error("'" + name + "' has no group of " + std::to_string(smallest_part) +
                     " points with neighbours closer than " + format_number(link) + " to estimate normals on");
  std::size_t unoriented = 0;
  auto estimate_and_orient = [&](Oriented_points& part) {
    if(!has_normals)
      estimate_normals(part, k);
    unoriented += orient_normals_mst(part, k);
  };
  Oriented_points all;
  for(const std::vector<std::uint32_t>& part : parts)
  {
    if(part.size() < smallest_part)
      continue;
    Oriented_points p;
    p.reserve(part.size());
    for(std::uint32_t i : part)
      p.push_back(pts[i]);
    estimate_and_orient(p);
    all.insert(all.end(), p.begin(), p.end());
  }
  pts.swap(all);
  std::string what = has_normals
                         ? "warning: the normals are not consistently oriented (" +
                               std::to_string(std::lround(100 * conflicts)) +
                               "% of neighbouring normals point to opposite sides); oriented them by MST"
                         : std::string("estimated normals by jet fitting (18 neighbours) and oriented them by MST");
  if(kept_parts > 1)
    what += ", on each of the " + std::to_string(kept_parts) + " separate parts of the scan on its own";
  if(unoriented)
    what += " (" + std::to_string(unoriented) + " could not be oriented)";
  messages.push_back(what);
  if(strays)
    messages.push_back("warning: dropped " + std::to_string(strays) + " isolated point" + (strays > 1 ? "s" : "") +
                       " (" + std::to_string(stray_groups) + " group" + (stray_groups > 1 ? "s" : "") +
                       " of fewer than " + std::to_string(smallest_part) + " points, no neighbour within " +
                       format_number(link) + ")");
}
} // namespace

std::vector<std::string> prepare_points(Read_result& in, bool remove_outliers, const std::string& name)
{
  std::vector<std::string> messages;
  Oriented_points& pts = in.points;
  if(pts.empty())
    throw File_error(no_point_message(in, name));
  if(in.skipped_lines)
    messages.push_back("warning: skipped " + std::to_string(in.skipped_lines) + " unreadable lines (the first, " +
                       in.first_skipped + ")");
  messages.insert(messages.end(), in.warnings.begin(), in.warnings.end());
  {
    // CGAL's normal estimation and orientation need finite coordinates
    const std::size_t before = pts.size();
    pts.erase(std::remove_if(pts.begin(), pts.end(), [](const Oriented_point& q) { return !q.p.allFinite(); }),
              pts.end());
    if(pts.size() < before)
      messages.push_back("warning: ignored " + std::to_string(before - pts.size()) +
                         " points with non-finite coordinates");
    if(pts.empty())
      throw File_error("'" + name + "' holds no point with finite coordinates");
  }
  // outliers first: a stray point spoils the normals of its neighbours and, at the top of the scan, the
  // orientation of all of them (the orientation starts from the highest point)
  if(remove_outliers)
  {
    const std::size_t removed = psr::remove_outliers(pts);
    messages.push_back("removed " + std::to_string(removed) + " outliers (CGAL::remove_outliers, 24 neighbours)");
  }
  double conflicts = 0;
  if(in.has_normals)
  {
    conflicts = orientation_conflict_fraction(pts);
    if(conflicts <= CGAL::Point_set_super_resolution::maximum_orientation_conflict_fraction)
      return messages; // the file's normals are used as they are
    // the file's normals have random signs (a scanner's or PCA's): keep their directions, orient them
    const std::size_t before = pts.size();
    pts.erase(std::remove_if(pts.begin(), pts.end(),
                             [](const Oriented_point& q) { return !q.n.allFinite() || !(q.n.norm() > 0); }),
              pts.end());
    if(pts.size() < 20)
      throw File_error("'" + name + "' has too few points with normals (" + std::to_string(pts.size()) +
                       ") to orient them");
    if(pts.size() < before)
      messages.push_back("warning: dropped " + std::to_string(before - pts.size()) + " points with zero normals");
  }
  else if(pts.size() < 20)
    throw File_error("'" + name + "' has too few points (" + std::to_string(pts.size()) + ") to estimate normals");

  orient_by_parts(pts, in.has_normals, conflicts, name, messages);
  return messages;
}

} // namespace psr
