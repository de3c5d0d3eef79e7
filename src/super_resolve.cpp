// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// super_resolve: the command-line tool.

#include "psr/baselines.h"
#include "psr/cli.h"
#include "psr/io.h"
#include "psr/qsr.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

namespace {

std::atomic<bool> interrupted{false};
extern "C" void on_signal(int)
{
  interrupted.store(true);
}

} // namespace

int main(int argc, char** argv)
{
  psr::Tool_options t;
  try
  {
    t = psr::parse_arguments(std::vector<std::string>(argv + 1, argv + argc));
  }
  catch(const psr::Usage_error& e)
  {
    std::cerr << "super_resolve: " << e.what() << " (see --help)\n";
    return 2;
  }
  if(t.version)
  {
    std::cout << psr::tool_version << "\n";
    return 0;
  }
  if(t.help)
  {
    std::cout << psr::tool_usage;
    return 0;
  }
  const std::string &input = t.input, &output = t.output, &method = t.method;
  const bool quiet = t.quiet;
  psr::Qsr_options& o = t.qsr;

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // past the file-size limit a write fails (EFBIG) and the temporary file is removed, instead of the
  // process being killed with its temporary file left behind
  std::signal(SIGXFSZ, SIG_IGN);
  const bool tty = !quiet && ::isatty(2);
  try
  {
    const auto t0 = std::chrono::steady_clock::now();
    if(!t.explain)
      psr::check_writable(output); // before the work, not after it
    // each file read and prepared alone (its own normals, pose and density: multi-scan needs no registration)
    const auto read_scan = [&](const std::string& name, const char* role) {
      psr::Read_result r = psr::read_point_set(name);
      if(r.points.empty())
        throw psr::File_error(psr::no_point_message(r, name));
      if(!quiet)
        std::cout << "read " << r.points.size() << " points from " << name
                  << (r.has_normals ? " (with normals)" : " (no normals)") << role << "\n";
      for(const std::string& message : psr::prepare_points(r, t.remove_outliers, name))
        if(!quiet)
          std::cout << message << "\n";
      return r;
    };
    psr::Read_result in = read_scan(input, "");
    std::vector<psr::Oriented_points> scans; // multi-scan: the other scans
    for(const std::string& name : t.other_inputs)
      scans.push_back(read_scan(name, ", another scan").points);
    if(t.explain)
    {
      const psr::Report r = psr::estimate_parameters(in.points, o);
      for(const auto& why : r.parameter_reasons)
        std::cout << why.first << ": " << why.second << "\n";
      std::cout << "chosen: patch_radius " << r.patch_radius << ", similarity_radius " << r.similarity_radius
                << ", bins " << r.number_of_low_resolution_bins << " -> " << r.number_of_super_resolution_bins
                << ", kernel length " << r.kernel_length << "\n";
      return 0;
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
      const std::size_t count = o.output_count.value_or(4 * in.points.size());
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
    psr::Oriented_points out;
    if(scans.empty())
      out = psr::super_resolve(in.points, o, &report);
    else
    {
      scans.insert(scans.begin(), in.points);
      try
      {
        out = psr::super_resolve_scans(scans, o, &report);
      }
      catch(const CGAL::Point_set_super_resolution::Invalid_input& e)
      {
        // an other scan's fault names its file
        if(e.scan() > 0 && static_cast<std::size_t>(e.scan()) <= t.other_inputs.size())
          throw psr::File_error(t.other_inputs[static_cast<std::size_t>(e.scan()) - 1] + ": " + e.what());
        throw;
      }
    }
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
    if(!quiet && !o.output_count && out.size() < in.points.size())
      std::cout << "warning: the output holds fewer points (" << out.size() << ") than the input (" << in.points.size()
                << ") at these parameters; --output-size sets the count\n";
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if(!quiet)
    {
      std::cout << "parameters: patch_radius " << report.patch_radius << " (average spacing " << report.average_spacing
                << "), similarity_radius " << report.similarity_radius << ", bins "
                << report.number_of_low_resolution_bins << "x" << report.number_of_low_resolution_bins << " -> "
                << report.number_of_super_resolution_bins << "x" << report.number_of_super_resolution_bins
                << ", at most " << report.maximum_number_of_similar_patches << " similar patches"
                << (report.robust ? (report.robust_frames ? ", robust (L1 frames" : ", robust (least-squares frames")
                                  : ", least squares (frames")
                << ": median quadric residual " << report.median_frame_residual << " spacings, fitted within "
                << report.frame_radius << ")" << (report.registration ? ", registered" : "") << ", "
                << report.number_of_threads << " threads\n";
      if(report.number_of_patches_with_merged_samples)
        std::cout << "merged similar samples: " << report.number_of_patches_with_merged_samples
                  << " patches refitted with " << report.mean_number_of_merged_samples
                  << " samples of their similar patches each\n";
      if(!scans.empty())
      {
        std::cout << "similar patches merged, by scan:";
        for(const auto& scan : report.scans)
          std::cout << " " << (scan.scan_index == 0 ? input : t.other_inputs[scan.scan_index - 1]) << " "
                    << scan.number_of_merged_similar_patches << " (of " << scan.number_of_patches << " patches);";
        std::cout << "\n";
        if(!report.merge_similar_samples)
          std::cout << "warning: the merge did not run (see --explain), so the other scans were not used\n";
        else
          for(const auto& scan : report.scans)
            if(scan.scan_index > 0 && scan.number_of_merged_similar_patches == 0)
              std::cout << "warning: " << t.other_inputs[scan.scan_index - 1]
                        << " lent no similar patch (is it of the same texture, at a similar density?)\n";
      }
      if(report.number_of_duplicate_points)
        std::cout << "warning: ignored " << report.number_of_duplicate_points << " duplicated points\n";
      if(report.number_of_approximate_searches * 10 > report.number_of_patches)
        std::cout << "warning: the similar-patch search stopped at its budget for "
                  << report.number_of_approximate_searches << " of " << report.number_of_patches
                  << " patches, which keep the best found (their descriptors are much alike: is the texture finer "
                     "than the sampling?)\n";
      if(report.number_of_input_points_kept)
        std::cout << "warning: no super-resolved patch covers the cells of " << report.number_of_input_points_kept
                  << " input points, which are kept as they are\n";
      if(report.number_of_dropped_points)
        std::cout << "warning: ignored " << report.number_of_dropped_points
                  << " points with non-finite coordinates or zero normals\n";
      std::cout << "patches: " << report.number_of_patches
                << ", similar patches per patch: " << report.mean_number_of_similar_patches
                << " (weight sum K = " << report.mean_similarity_weight_sum << ", fine grid "
                << report.number_of_super_resolution_bins << " bins a side from them)"
                << ", kernel length " << report.kernel_length << " nugget " << report.kernel_nugget
                << ", candidates: " << report.number_of_candidates << ", resampled by " << report.resampling_method
                << "\n";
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
