// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What a run needs in memory, and what the machine (or the process's limit) gives, so that a run that
// cannot fit is refused with a message instead of being killed.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_MEMORY_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_MEMORY_H

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#if defined(__unix__) || defined(__APPLE__)
#include <sys/resource.h>
#include <unistd.h>
#endif

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// Bytes the pipeline holds at its peak for `n` points, `samples_per_patch` measured points per patch,
/// grid sides `lr` and `sr`, `max_similar` matches per patch and `output` points (estimated_peak_bytes()).
/// The part of it held once the similar patches are found: patches, indices, matches.
inline double estimated_bytes_held_before_synthesis(std::size_t n, double samples_per_patch, int lr,
                                                    std::size_t max_similar)
{
  const double N = double(n);
  const double patches = N * (samples_per_patch * 12. /* (u, v, h) floats */ + 2 * 12. /* build buffers */ +
                              128. /* frame */ + 5. * lr * lr /* descriptor */ + 32. /* offsets, kd-tree */);
  const double index =
      2. * N * (12 * 8. + 16.) /* descriptor kd-tree entries, both orientations */ + N * 64. /* 3D kd-tree */;
  const double matches = N * double(max_similar) * 48.;
  return patches + index + matches;
}

/// With `merge` (stage 4b), the merge's own arrays count too, until the candidates replace them: a copy of
/// the fine fields, their readings at the low-resolution centres, invariant descriptors and their kd-tree,
/// the seeds' twins.
inline double estimated_peak_bytes(std::size_t n, double samples_per_patch, int lr, int sr, std::size_t max_similar,
                                   std::size_t output, bool merge = false)
{
  const double N = double(n);
  const double fine = N * 5. * sr * sr;
  const double merged = merge ? N * (5. * sr * sr /* merged heights, validity */ + 5. * lr * lr /* readings */ +
                                     232. /* invariant descriptor */ + 48. /* its kd-tree */ +
                                     128. /* the seeds' twins (a seed in about 7 patches) */ + 32. /* flags, counts */)
                              : 0.;
  // about 3 candidates per output point; in the elimination each has about 11 neighbours within twice
  // Yuksel's radius, and each elimination pushes its neighbours' new weights on the heap
  const double candidates = 3. * double(output) *
                            (2 * 24. /* point, normal */ * 2.5 /* per patch with slack, then gathered */ +
                             32. /* kd-tree */ + 2 * 11 * 8. /* neighbour lists, blocks then gathered */ +
                             16. /* offsets, weights */ + 16. * 8.5 /* heap entries, stale ones included */);
  // the merge's arrays are freed before the candidates are made
  return estimated_bytes_held_before_synthesis(n, samples_per_patch, lr, max_similar) + fine +
         std::max(merged, candidates);
}

/// Bytes this process can still allocate: the smaller of the available memory and what the address
/// space limit (ulimit -v) leaves; infinity when neither is known.
inline double available_bytes()
{
  double avail = std::numeric_limits<double>::infinity();
#if defined(__linux__)
  {
    std::ifstream in("/proc/meminfo");
    std::string key;
    double value;
    std::string unit;
    while(in >> key >> value >> unit)
      if(key == "MemAvailable:")
      {
        avail = value * 1024.;
        break;
      }
  }
#endif
#if defined(__unix__) || defined(__APPLE__)
  struct rlimit rl;
  if(getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
  {
    double used = 0;
#if defined(__linux__)
    std::ifstream statm("/proc/self/statm");
    double pages = 0;
    if(statm >> pages)
      used = pages * double(sysconf(_SC_PAGESIZE));
#endif
    const double left = double(rl.rlim_cur) - used;
    avail = std::min(avail, left > 0 ? left : 0.);
  }
#endif
  return avail;
}

inline std::string gibibytes(double bytes)
{
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f GiB", bytes / (1024. * 1024. * 1024.));
  return buf;
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
