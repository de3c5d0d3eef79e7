// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Author(s) : The Point_set_super_resolution authors

#ifndef CGAL_SUPER_RESOLVE_POINT_SET_H
#define CGAL_SUPER_RESOLVE_POINT_SET_H

#include <CGAL/Point_set_super_resolution/parameters.h>
#include <CGAL/Point_set_super_resolution/internal/Pipeline.h>
#include <CGAL/Point_set_super_resolution/internal/Settings.h>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/tags.h>

#include <functional>
#include <type_traits>
#include <utility>
#include <vector>

namespace CGAL {

/**
   \ingroup PkgPointSetSuperResolutionAlgorithms

   Super-resolves a point set with oriented normals by exploiting its local self-similarities
   (QSR, \cgalCite{hamdi-cherif2018super}): each point's neighbourhood is described by a height field
   over its local quadric (fitted over three patch radii, so that it is the surface under the detail),
   similar neighbourhoods are found all over the point set and set the resolution of a finer height
   field, which is fitted around each point (a kernel regression of its own measurements, with the waves
   of a periodic detail), and the resulting surface is resampled into a
   denser point set with normals, from candidates spread evenly over each input point's Voronoi cell,
   eliminated to a Poisson-disk set and relaxed on the surface (three Lloyd steps, each point projected
   again).

   The input is not modified; the output points are new points on the super-resolved surface.
   Normals of the input must be oriented (consistently over the surface); they orient the output.
   Normals whose signs disagree between neighbours on more than
   `Point_set_super_resolution::maximum_orientation_conflict_fraction` of the nearest-neighbour pairs
   are refused (orient them first, e.g. with `CGAL::mst_orient_normals()`); the fraction measured is in
   the `report`.
   Points or normals with non-finite coordinates, and zero normals, are ignored (their count is in the
   `report`).

   \tparam ConcurrencyTag enables sequential versus parallel algorithm. Possible values are
   `Sequential_tag`, `Parallel_tag` and `Parallel_if_available_tag`; parallelism uses OpenMP, with the
   number of threads of `number_of_threads`. The output does not depend on the number of threads.
   \tparam PointRange is a model of `ConstRange`. The value type of its iterator is the key type of the
   named parameters `point_map` and `normal_map`.
   \tparam OutputIterator type of the output iterator, whose value type is
   `std::pair<geom_traits::Point_3, geom_traits::Vector_3>`.

   \param points input point range
   \param output iterator where the output points and their normals are written
   \param np an optional sequence of named parameters among the ones listed below. A chain that starts
   from `CGAL::Point_set_super_resolution::parameters` takes this package's parameters and \cgal's in
   any order; a chain of `CGAL::parameters` takes \cgal's alone.

   \cgalNamedParamsBegin
     \cgalParamNBegin{point_map}
       \cgalParamDescription{a property map associating points to the elements of the point set `points`}
       \cgalParamType{a model of `ReadablePropertyMap` whose value type is `geom_traits::Point_3`}
       \cgalParamDefault{`CGAL::Identity_property_map<geom_traits::Point_3>`; the point map of a `CGAL::Point_set_3`}
     \cgalParamNEnd
     \cgalParamNBegin{normal_map}
       \cgalParamDescription{a property map associating oriented normals to the elements of `points`}
       \cgalParamType{a model of `ReadablePropertyMap` whose value type is `geom_traits::Vector_3`}
       \cgalParamDefault{the normal map of a `CGAL::Point_set_3` (refused with `Invalid_input` if it has
                         none)}
       \cgalParamExtra{required for other ranges (a compile-time error without it)}
     \cgalParamNEnd
     \cgalParamNBegin{patch_radius}
       \cgalParamDescription{the radius `r` of the patches: the half-width of the descriptor grids
                             (the quadric frames are fitted within `3 r`). It sets the scale of the details
                             that are compared: about one period of the repeated texture.}
       \cgalParamType{floating scalar value}
       \cgalParamDefault{`0`, meaning 3 times the average spacing (`CGAL::compute_average_spacing()`,
                         6 neighbours); with `merge_similar_samples` (the default), 6 times, but at most
                         half the median radius of curvature of the frames and at least 3 times}
     \cgalParamNEnd
     \cgalParamNBegin{similarity_radius}
       \cgalParamDescription{the radius `r_sim` of the similarity search: patches whose RMS height
                             difference is at most `r_sim` are similar, with weight
                             `exp(-d^2 / (2 r_sim^2))`}
       \cgalParamType{floating scalar value}
       \cgalParamDefault{`0`, meaning the median, over up to 1000 patches, of the distance of a patch to
                         its 8th most similar patch}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_low_resolution_bins}
       \cgalParamDescription{the side `m_lr` of the low-resolution grid (`m_lr^2` bins)}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning the square root of the mean number of points within the patch
                         radius, in [3, 16] (paper, section 7.1)}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_super_resolution_bins}
       \cgalParamDescription{the side `m_sr` of the super-resolution grid}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning `sqrt(K) m_lr` with `K` the mean sum of similarity weights (paper,
                         section 7.1), clamped to [`m_lr`, `3 m_lr`]}
     \cgalParamNEnd
     \cgalParamNBegin{maximum_number_of_similar_patches}
       \cgalParamDescription{at most this many similar patches, the most similar, are found for each
                             patch; their similarity weights set the super-resolution grid (the fine
                             heights are fitted to the patch's own points: the similar patches' points
                             made them no more accurate, see doc/results.md); `0` keeps the fine grid
                             at `m_lr`}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`16`}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_output_points}
       \cgalParamDescription{the number of output points, reached exactly by sample elimination when the
                             candidates are enough: `CGAL::poisson_eliminate()` with CGAL 6.1 or later
                             (one thread; a cancellation waits for its end), the package's own
                             elimination otherwise or with `CGAL_PSR_NO_CGAL_POISSON_ELIMINATE` defined}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning a Poisson-disk sampling of radius `d_sr = 2 r / m_sr`, the width of
                         the super-resolution bins (before the Lloyd steps, which move each point by a
                         fraction of it)}
     \cgalParamNEnd
     \cgalParamNBegin{robust}
       \cgalParamDescription{robust fits as in the paper: L1 quadrics by IRLS where the noise is heavy
                             (the median residual of least-squares quadrics over 0.3 average spacings;
                             below it, on a detail, least squares are more accurate), descriptor heights
                             by local planes reweighted with Huber's function, fine heights (a kernel
                             regression) with samples far off the fit down-weighted, robust projection;
                             `false` uses least squares throughout}
       \cgalParamType{Boolean}
       \cgalParamDefault{`true`}
     \cgalParamNEnd
     \cgalParamNBegin{registration}
       \cgalParamDescription{register each similar patch onto the query patch (in-plane shift and height
                             offset, on the low-resolution grids) before lifting its points; not in the
                             paper}
       \cgalParamType{Boolean}
       \cgalParamDefault{`true`}
     \cgalParamNEnd
     \cgalParamNBegin{merge_similar_samples}
       \cgalParamDescription{after the fine fields, find each patch's similar patches again on them, in
                             every orientation (descriptors invariant under turns and mirrors, then an
                             exact comparison in 16 orientations, registered on the fine fields), and fit
                             its fine field again on its own samples and those of its four most similar
                             patches (registered on the fine fields before they are ranked), over wider
                             patches (see `patch_radius`); all of it twice, the second time on the
                             merged fields. More accurate where the detail repeats (textured shapes of
                             4,000 points at 2.5 to 4 input spacings per period: 0.05 to 0.63 of the best
                             of APSS, RIMLS, EAR and a local fit at 0.01% noise, 0.18 to 0.82 at 0.1%;
                             without it up to 1.05) and slower (2 to 7 times: a 20,000-point knurled
                             torus takes 153 s against 23 s on 2 cores); `false` is the fast run, whose
                             fine fields are fitted to each patch's own samples; not in the paper. It runs
                             only where the scan has a detail for it: where the kernel that leave-one-out
                             chooses over the own samples of 150 patches of 3 spacings is the smoothest
                             (4 spacings long, or a nugget of 1000: a smooth surface, a detail finer than
                             the sampling or buried in the noise), the run is the run with `false`, to the
                             bit, and `Super_resolution_report::merge_similar_samples` says so (a smooth
                             torus of 4,000 points at 0.01 to 0.5% noise: 9 to 5% more accurate than with
                             the merge). A patch keeps its merged field only where the similar patches'
                             samples predict its own samples (each left out in turn) better than its other
                             own samples do; where the first pass's merged fields do not in total (twins
                             that are look-alikes, not copies: a texture that turns with the surface), the
                             run is also the run with `false`, to the bit, with the reason in the report}
       \cgalParamType{Boolean}
       \cgalParamDefault{`true`}
     \cgalParamNEnd
     \cgalParamNBegin{number_of_threads}
       \cgalParamDescription{threads used with `Parallel_tag`}
       \cgalParamType{unsigned int}
       \cgalParamDefault{`0`, meaning OpenMP's default (all cores)}
     \cgalParamNEnd
     \cgalParamNBegin{callback}
       \cgalParamDescription{a mechanism to get feedback on the advancement of the algorithm while it's
                             running and to interrupt it if needed}
       \cgalParamType{an instance of `std::function<bool(double)>`.}
       \cgalParamDefault{unused}
       \cgalParamExtra{It is called regularly, from one thread, with the advancement (between 0. and 1.)
                       as parameter. If it returns `false`, the algorithm stops as soon as possible and
                       writes no point to `output`.}
     \cgalParamNEnd
     \cgalParamNBegin{report}
       \cgalParamDescription{where to write what the call did: parameters used, counts, stage times}
       \cgalParamType{`CGAL::Point_set_super_resolution::Super_resolution_report*`}
       \cgalParamDefault{`nullptr`}
     \cgalParamNEnd
     \cgalParamNBegin{scan_index_map}
       \cgalParamDescription{multi-scan super-resolution (paper, sections 3 and 7): the index of the scan each
                             point of `points` belongs to. The points of index `0` are the scan super-resolved;
                             those of each other index are another scan of the object, or of an object sharing
                             its geometric texture, in its own pose, density and noise, not registered with it:
                             the patches are compared by descriptors intrinsic to the surface. The output is the
                             super-resolution of scan `0` alone, in its coordinates. Every parameter (patch
                             radius, grids, similarity radius, kernel) is chosen on scan `0` alone, as a call with
                             its points only would; the other scans' patches are built with the same parameters
                             and enter the merge (`merge_similar_samples`), where the similar patches of every
                             patch are searched among all the scans' and refitted in every scan; without the merge
                             (off, not run on a scan without a detail, or refused) the other scans are not used.
                             The merge searches a fixed number of nearest candidates in its descriptor, so the
                             radius it searches within shrinks as the scans add candidates (the paper's advice of a
                             smaller similarity radius for more candidate patches). Time and memory grow with the
                             sum of the scans' sizes (the memory guard counts them); the report's `scans` gives each
                             scan's points, patches and the similar patches it lent. Points with index `0` only:
                             the call without the map, to the bit.}
       \cgalParamType{a model of `ReadablePropertyMap` whose key type is the value type of the iterator of
                      `PointRange` and whose value type is an integer type}
       \cgalParamDefault{unused: every point is of the scan super-resolved}
       \cgalParamExtra{\throws `Point_set_super_resolution::Invalid_input` if no point has the index `0`, or if
                       another scan has fewer than 10 valid points, all identical or collinear, or normals not
                       consistently oriented (`Invalid_input::scan()` is its index)}
     \cgalParamNEnd
     \cgalParamNBegin{geom_traits}
       \cgalParamDescription{an instance of a geometric traits class}
       \cgalParamType{a model of `Kernel`}
       \cgalParamDefault{a \cgal Kernel deduced from the point type, using `CGAL::Kernel_traits`}
     \cgalParamNEnd
   \cgalNamedParamsEnd

   \return the output iterator past the last point written.

   \throws CGAL::Point_set_super_resolution::Invalid_parameter if a parameter is out of range (the
   message names it).
   \throws CGAL::Point_set_super_resolution::Invalid_input if the points hold no surface to fit: fewer
   than 10 valid points, all identical or collinear, normals not consistently oriented, or no patch
   radius holding enough points.
   \throws CGAL::Point_set_super_resolution::Insufficient_memory if the run's estimated memory exceeds
   what is available (the machine's available memory, or the process's address-space limit): at the
   start if even the smallest fine grid (`m_sr = m_lr`) would not fit, else once `m_sr` is known,
   after the similar-patch search and before the fine grids and the output are allocated; and if an
   allocation fails during the run all the same (no `std::bad_alloc` escapes).
*/
template <typename ConcurrencyTag, typename PointRange, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
OutputIterator super_resolve_point_set(const PointRange& points, OutputIterator output,
                                       const NamedParameters& np = parameters::default_values())
{
  namespace PSR = Point_set_super_resolution;
  using parameters::choose_parameter;
  using parameters::get_parameter;

  typedef Point_set_processing_3_np_helper<PointRange, NamedParameters> NP_helper;
  typedef typename NP_helper::Geom_traits Kernel;
  typedef typename Kernel::Point_3 Point;
  typedef typename Kernel::Vector_3 Vector;

  std::vector<PSR::internal::Vec3> pts, nrm;
  std::vector<PSR::internal::Source_scan> other_scans;
  PSR::internal::read_scans<ConcurrencyTag>(points, np, pts, nrm, other_scans);
  const PSR::internal::Settings s = PSR::internal::read_settings<ConcurrencyTag>(np);
  PSR::Super_resolution_report* report_ptr = choose_parameter(get_parameter(np, PSR::internal_np::report),
                                                              static_cast<PSR::Super_resolution_report*>(nullptr));
  const std::function<bool(double)> callback =
      choose_parameter(get_parameter(np, internal_np::callback), std::function<bool(double)>());
  PSR::Super_resolution_report local_report;
  PSR::Super_resolution_report& report = report_ptr ? *report_ptr : local_report;
  std::vector<PSR::internal::Vec3> out_p, out_n;
  if(!PSR::internal::super_resolve(pts, nrm, other_scans, s, callback, report, out_p, out_n))
    return output;
  for(std::size_t i = 0; i < out_p.size(); ++i)
    *output++ = std::make_pair(Point(out_p[i].x(), out_p[i].y(), out_p[i].z()),
                               Vector(out_n[i].x(), out_n[i].y(), out_n[i].z()));
  return output;
}

/**
   \ingroup PkgPointSetSuperResolutionAlgorithms

   The parameters `super_resolve_point_set()` would use on `points` with the named parameters `np`:
   the stages that choose them run (frames, descriptors, the similar-patch search that sets the fine
   grid), and nothing is written. The report gives each parameter (`patch_radius`, `similarity_radius`,
   `number_of_low_resolution_bins`, `number_of_super_resolution_bins`, the kernel, the frames) and, in
   `parameter_reasons`, why it has its value. Passed back as named parameters, they give the same result
   as a call that chooses them.

   \tparam ConcurrencyTag, PointRange, NamedParameters as for `super_resolve_point_set()`, whose named
   parameters this function takes (`report` aside: the report is what it returns; a cancelled estimate
   has `cancelled` set).

   \throws the exceptions of `super_resolve_point_set()`.
*/
template <typename ConcurrencyTag, typename PointRange, typename NamedParameters = parameters::Default_named_parameters>
Point_set_super_resolution::Super_resolution_report
estimate_super_resolution_parameters(const PointRange& points, const NamedParameters& np = parameters::default_values())
{
  namespace PSR = Point_set_super_resolution;
  using parameters::choose_parameter;
  using parameters::get_parameter;
  std::vector<PSR::internal::Vec3> pts, nrm, out_p, out_n;
  std::vector<PSR::internal::Source_scan> other_scans;
  PSR::internal::read_scans<ConcurrencyTag>(points, np, pts, nrm, other_scans);
  const PSR::internal::Settings s = PSR::internal::read_settings<ConcurrencyTag>(np);
  const std::function<bool(double)> callback =
      choose_parameter(get_parameter(np, internal_np::callback), std::function<bool(double)>());
  PSR::Super_resolution_report report;
  PSR::internal::super_resolve(pts, nrm, other_scans, s, callback, report, out_p, out_n, true);
  return report;
}

} // namespace CGAL

#endif // CGAL_SUPER_RESOLVE_POINT_SET_H
