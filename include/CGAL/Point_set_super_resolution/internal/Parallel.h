// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Parallel loops (OpenMP when available), progress and cancellation.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PARALLEL_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_PARALLEL_H

#ifdef _OPENMP
#include <omp.h>
#endif

#include <atomic>
#include <exception>
#include <cstddef>
#include <functional>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

inline int available_threads()
{
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

/// Progress over the stages of a run: stage `s` of weight `w_s` covers its share of [0, 1].
/// The user's callback is called from one thread only; once it returns false, `cancelled()` is true.
class Progress
{
public:
  explicit Progress(std::function<bool(double)> callback) : m_callback(std::move(callback)) {}

  void begin_stage(double start, double width)
  {
    m_start = start;
    m_width = width;
  }
  /// called by the master thread with the fraction done of the current stage
  void report(double fraction)
  {
    if(m_callback && !m_cancelled.load(std::memory_order_relaxed))
      if(!m_callback(m_start + m_width * fraction))
        m_cancelled.store(true);
  }
  double stage_start() const { return m_start; }
  double stage_width() const { return m_width; }
  bool cancelled() const { return m_cancelled.load(std::memory_order_relaxed); }
  void cancel() { m_cancelled.store(true); }

private:
  std::function<bool(double)> m_callback;
  std::atomic<bool> m_cancelled{false};
  double m_start = 0, m_width = 1;
};

/// Runs `body(i, thread)` for i in [0, n) on `threads` threads, `thread` in [0, threads). Each i is
/// processed by exactly one call, so results written at index i do not depend on the thread count.
/// Stops early when `progress` is cancelled. An exception thrown by `body` (std::bad_alloc, say) stops
/// the loop and is rethrown to the caller once every thread has stopped (an exception must not leave
/// an OpenMP region: it would terminate the program).
template <typename Body> void parallel_for(std::size_t n, int threads, Progress& progress, Body&& body)
{
  std::atomic<std::size_t> done{0};
  const std::size_t report_every = n / 200 + 1;
  std::atomic<bool> failed{false};
  std::exception_ptr error;
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
  for(long long ii = 0; ii < static_cast<long long>(n); ++ii)
  {
    if(progress.cancelled() || failed.load(std::memory_order_relaxed))
      continue;
    const std::size_t i = static_cast<std::size_t>(ii);
    try
    {
      body(i, omp_get_thread_num());
    }
    catch(...)
    {
#pragma omp critical(psr_parallel_for_error)
      if(!error)
        error = std::current_exception();
      failed.store(true);
      continue;
    }
    const std::size_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
    if(omp_get_thread_num() == 0 && d % report_every == 0)
      progress.report(double(d) / double(n));
  }
#else
  (void)threads;
  (void)failed;
  for(std::size_t i = 0; i < n && !progress.cancelled(); ++i)
  {
    body(i, 0);
    if((i + 1) % report_every == 0)
      progress.report(double(i + 1) / double(n));
  }
#endif
  if(error)
    std::rethrow_exception(error);
  if(!progress.cancelled())
    progress.report(1.);
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
