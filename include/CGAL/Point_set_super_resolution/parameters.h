// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Named parameters, report and exceptions of CGAL::super_resolve_point_set().

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_PARAMETERS_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_PARAMETERS_H

#include <CGAL/Named_function_parameters.h>

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace CGAL {
namespace Point_set_super_resolution {

/// \ingroup PkgPointSetSuperResolutionRef
/// Base class of every exception thrown by `CGAL::super_resolve_point_set()`.
class Super_resolution_error : public std::runtime_error
{
public:
  explicit Super_resolution_error(const std::string& what) : std::runtime_error(what) {}
};

/// \ingroup PkgPointSetSuperResolutionRef
/// Thrown when a named parameter has an invalid value; the message names the parameter.
class Invalid_parameter : public Super_resolution_error
{
public:
  Invalid_parameter(const std::string& parameter, const std::string& why)
      : Super_resolution_error("invalid parameter '" + parameter + "': " + why), m_parameter(parameter)
  {}
  /// the name of the offending parameter, as spelled in the named parameters
  const std::string& parameter() const { return m_parameter; }

private:
  std::string m_parameter;
};

/// \ingroup PkgPointSetSuperResolutionRef
/// Thrown when the input point set carries no surface that can be fitted (too few points, all points
/// identical or collinear, missing or invalid normals). In a multi-scan call (`scan_index_map`), `scan()`
/// is the scan index of the other scan at fault, -1 when it is the scan super-resolved.
class Invalid_input : public Super_resolution_error
{
public:
  explicit Invalid_input(const std::string& why, long long scan = -1)
      : Super_resolution_error("invalid input: " + why), m_scan(scan)
  {}
  /// the scan index of the other scan the error is about, -1 for the scan super-resolved
  long long scan() const { return m_scan; }

private:
  long long m_scan;
};

/// \ingroup PkgPointSetSuperResolutionRef
/// Thrown before any large allocation when the estimated memory of the run exceeds what the machine,
/// or the process's address-space limit, makes available. Fewer output points, smaller grids or fewer
/// similar patches need less.
class Insufficient_memory : public Super_resolution_error
{
public:
  explicit Insufficient_memory(const std::string& why) : Super_resolution_error("insufficient memory: " + why) {}
};

/// \ingroup PkgPointSetSuperResolutionRef
/// What a call of `CGAL::super_resolve_point_set()` did: the parameters it used (defaults resolved),
/// the counts and the wall time of each stage. Pass a pointer to one with the named parameter `report`.
/// Inputs whose normals conflict (point to opposite sides of the surface) on more than this fraction of
/// nearest-neighbour pairs are refused as not consistently oriented: about 0.5 for unoriented normals
/// (signs at random), 0 for oriented ones.
constexpr double maximum_orientation_conflict_fraction = 0.2;

struct Super_resolution_report
{
  // parameters as used
  double average_spacing = 0;
  double patch_radius = 0;
  double similarity_radius = 0;
  unsigned int number_of_low_resolution_bins = 0;   ///< grid side m_lr
  unsigned int number_of_super_resolution_bins = 0; ///< grid side m_sr
  unsigned int maximum_number_of_similar_patches = 0;
  bool robust = true;
  /// the radius of the quadric frames' fit: three patch radii, but at most the surface's smaller median
  /// radius of curvature (a sphere's radius)
  double frame_radius = 0;
  /// the median RMS residual of least-squares quadric frames, in average spacings (noise and detail)
  double median_frame_residual = 0;
  /// whether the frames were fitted on the L1 cost (`robust` and a median residual over 0.3 spacings:
  /// heavy noise) rather than by least squares
  bool robust_frames = true;
  bool registration = true;
  /// whether the similar samples' merge ran: the named parameter `merge_similar_samples`, off on a scan
  /// without a detail for it (see its reason in `parameter_reasons`)
  bool merge_similar_samples = true;
  int number_of_threads = 1;
  /// the scans of a multi-scan call (`scan_index_map`): 1 + the number of other scans
  std::size_t number_of_scans = 1;
  // counts
  std::size_t number_of_input_points = 0;
  std::size_t number_of_dropped_points = 0;   ///< non-finite input points or normals, ignored
  std::size_t number_of_duplicate_points = 0; ///< exact duplicates of an earlier point, ignored
  /// fraction of nearest-neighbour pairs whose normals point to opposite sides (0 for consistently
  /// oriented normals; inputs above `maximum_orientation_conflict_fraction` are refused)
  double orientation_conflict_fraction = 0;
  double estimated_memory_bytes = 0;         ///< what the memory guard expected the run to need at its peak
  std::size_t number_of_patches = 0;         ///< input points whose local fit succeeded
  double mean_number_of_similar_patches = 0; ///< mean count, self excluded
  double mean_similarity_weight_sum = 0;     ///< the paper's K (self included)
  /// patches whose similar-patch search reached its budget and kept the best found so far: many when
  /// the descriptors are alike (a texture finer than the sampling, or noise above the detail)
  std::size_t number_of_approximate_searches = 0;
  /// patches whose super-resolved heights use their similar patches' samples (0 by default: the fine
  /// heights are fitted to each patch's own samples, the similar patches set the fine grid; with the
  /// internal `similar_prior` ablation, those where the similar patches' field, as prior mean, predicts
  /// the patch's own samples better than without it by leave-one-out)
  std::size_t number_of_patches_using_similar_patches = 0;
  /// patches whose fine heights were fitted again with the samples of their most similar patches,
  /// found in every orientation (the named parameter `merge_similar_samples`; 0 without it)
  std::size_t number_of_patches_with_merged_samples = 0;
  double mean_number_of_merged_samples = 0; ///< similar patches' samples added per such patch
  /// per scan (its scan index, the scan super-resolved first, then the other scans in increasing index; one
  /// entry, index 0, without `scan_index_map`): its valid points, its patches, and the similar patches whose
  /// samples the merged fine heights took (the merge's last pass; 0 everywhere when the merge did not run)
  struct Scan_summary
  {
    long long scan_index = 0;
    std::size_t number_of_points = 0;
    std::size_t number_of_patches = 0;
    std::size_t number_of_merged_similar_patches = 0;
  };
  std::vector<Scan_summary> scans;
  /// the kernel of the fine heights, chosen by leave-one-out (0: the local linear estimator)
  double kernel_length = 0;
  double kernel_nugget = 0;
  std::size_t number_of_candidates = 0;
  /// input points kept as candidates because no super-resolved patch covers any point of their cell
  /// (isolated points, with fewer than 6 others within the patch radius, are not: they are outliers)
  std::size_t number_of_input_points_kept = 0;
  std::size_t number_of_output_points = 0;
  /// how the candidates were resampled: "CGAL::poisson_eliminate" (an exact count, CGAL 6.1 or later),
  /// "sample elimination to a count" or "sample elimination to a radius" (the package's own), followed
  /// by ", then 3 Lloyd steps on the surface" (each output point moved to the centroid of its Voronoi
  /// cell among the others and projected again)
  std::string resampling_method;
  bool cancelled = false;
  /// why each parameter has its value, in the order they are chosen: the parameter's name and the
  /// reason ("given", or the rule and the figures it used)
  std::vector<std::pair<std::string, std::string>> parameter_reasons;
  // wall times in seconds, in pipeline order
  std::vector<std::pair<std::string, double>> stage_seconds;
};

namespace internal_np {
enum patch_radius_t
{
  patch_radius
};
enum similarity_radius_t
{
  similarity_radius
};
enum number_of_low_resolution_bins_t
{
  number_of_low_resolution_bins
};
enum number_of_super_resolution_bins_t
{
  number_of_super_resolution_bins
};
enum maximum_number_of_similar_patches_t
{
  maximum_number_of_similar_patches
};
enum robust_t
{
  robust
};
enum registration_t
{
  registration
};
enum number_of_threads_t
{
  number_of_threads
};
enum merge_similar_samples_t
{
  merge_similar_samples
};
enum report_t
{
  report
};
enum evaluation_switches_t
{
  evaluation_switches
};
enum scan_index_map_t
{
  scan_index_map
};
} // namespace internal_np

namespace internal {
struct Stage_observer;

/// Not documented: the evaluation's switches (the benchmark's ablation rows and the observer of its
/// `--diagnose` budget), given with the internal named parameter `evaluation_switches`. The defaults are
/// the method; the observer does not change the result.
struct Evaluation_switches
{
  bool kernel_heights = true;     ///< false: local linear heights of all similar patches' samples merged
  bool anisotropic_kernel = true; ///< false: the kernel of the fine heights always isotropic
  bool wave_kernel = true;        ///< false: no waves of a periodic detail in the kernel
  bool crease_kernel = true;      ///< false: no crease's heights nor shorter kernel across it (crease_parameters())
  bool relaxation = true;         ///< false: the eliminated candidates as they are (no relax_samples())
  bool base_frames = true;        ///< false: quadric frames over the patch radius, as in the paper
  bool similar_prior = false;     ///< true: the similar patches' samples as the kernel's prior mean
  Stage_observer* observer = nullptr;
};
} // namespace internal

/// \ingroup PkgPointSetSuperResolutionRef
/// A chain of named parameters of `CGAL::super_resolve_point_set()`. It is a
/// `CGAL::Named_function_parameters`, so every parameter of \cgal (`point_map`, `normal_map`,
/// `callback`, `number_of_output_points`, `geom_traits`...) can follow the parameters of this package:
/// \code
/// namespace PSR = CGAL::Point_set_super_resolution::parameters;
/// PSR::patch_radius(0.5).similarity_radius(0.01).point_map(pm).normal_map(nm)
/// \endcode
/// Once a chain starts from this package's `parameters::` (which holds \cgal's parameters too), its
/// parameters and \cgal's follow in any order (`PSR::parameters::patch_radius(r).point_map(pm).robust(false)`); a chain
/// of \cgal's `CGAL::parameters::` alone is accepted too, but cannot take this package's parameters. Each of them may
/// also be given as a `std::optional` of its type, empty meaning absent (the default), for a wrapper that forwards
/// settings of its own.
template <typename T, typename Tag, typename Base = CGAL::internal_np::No_property>
struct Named_parameters : CGAL::Named_function_parameters<T, Tag, Base>
{
  typedef CGAL::Named_function_parameters<T, Tag, Base> cgal_base;
  typedef Named_parameters<T, Tag, Base> self;

  Named_parameters(const T& v) : cgal_base(v) {}
  Named_parameters(const T& v, const Base& b) : cgal_base(v, b) {}

#define CGAL_PSR_add_named_parameter(X, Z)                                                                             \
  template <typename K> Named_parameters<K, internal_np::X, self> Z(const K& k) const                                  \
  {                                                                                                                    \
    return Named_parameters<K, internal_np::X, self>(k, *this);                                                        \
  }
  CGAL_PSR_add_named_parameter(patch_radius_t, patch_radius)
      CGAL_PSR_add_named_parameter(similarity_radius_t, similarity_radius)
          CGAL_PSR_add_named_parameter(number_of_low_resolution_bins_t, number_of_low_resolution_bins)
              CGAL_PSR_add_named_parameter(number_of_super_resolution_bins_t, number_of_super_resolution_bins)
                  CGAL_PSR_add_named_parameter(maximum_number_of_similar_patches_t, maximum_number_of_similar_patches)
                      CGAL_PSR_add_named_parameter(robust_t, robust)
                          CGAL_PSR_add_named_parameter(registration_t, registration)
                              CGAL_PSR_add_named_parameter(number_of_threads_t, number_of_threads)
                                  CGAL_PSR_add_named_parameter(merge_similar_samples_t, merge_similar_samples)
                                      CGAL_PSR_add_named_parameter(report_t, report)
                                          CGAL_PSR_add_named_parameter(evaluation_switches_t, evaluation_switches)
                                              CGAL_PSR_add_named_parameter(scan_index_map_t, scan_index_map)
#undef CGAL_PSR_add_named_parameter

  // CGAL's own named parameters (CGAL's list, in 5.5 and 6), returning this package's chain so that its
  // parameters can follow them in any order
#define CGAL_PSR_add_cgal_parameter(X, Y, Z)                                                                           \
  template <typename K> Named_parameters<K, CGAL::internal_np::X, self> Z(const K& k) const                            \
  {                                                                                                                    \
    return Named_parameters<K, CGAL::internal_np::X, self>(k, *this);                                                  \
  }
#define CGAL_add_named_parameter(X, Y, Z) CGAL_PSR_add_cgal_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility(X, Y, Z) CGAL_PSR_add_cgal_parameter(X, Y, Z)
#define CGAL_add_extra_named_parameter_with_compatibility(X, Y, Z) CGAL_PSR_add_cgal_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility_cref_only(X, Y, Z)                                                 \
  template <typename K>                                                                                                \
  Named_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X, self> Z(const K& k) const                    \
  {                                                                                                                    \
    return Named_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X, self>(std::cref(k), *this);         \
  }
#define CGAL_add_named_parameter_with_compatibility_ref_only(X, Y, Z)                                                  \
  template <typename K> Named_parameters<std::reference_wrapper<K>, CGAL::internal_np::X, self> Z(K& k) const          \
  {                                                                                                                    \
    return Named_parameters<std::reference_wrapper<K>, CGAL::internal_np::X, self>(std::ref(k), *this);                \
  }
#include <CGAL/STL_Extension/internal/parameters_interface.h>
#undef CGAL_add_named_parameter
#undef CGAL_add_named_parameter_with_compatibility
#undef CGAL_add_extra_named_parameter_with_compatibility
#undef CGAL_add_named_parameter_with_compatibility_cref_only
#undef CGAL_add_named_parameter_with_compatibility_ref_only
#undef CGAL_PSR_add_cgal_parameter
};

namespace parameters {

#define CGAL_PSR_add_free_parameter(X, Z)                                                                              \
  template <typename K> Named_parameters<K, internal_np::X> Z(const K& k)                                              \
  {                                                                                                                    \
    return Named_parameters<K, internal_np::X>(k);                                                                     \
  }
CGAL_PSR_add_free_parameter(patch_radius_t, patch_radius)
    CGAL_PSR_add_free_parameter(similarity_radius_t, similarity_radius)
        CGAL_PSR_add_free_parameter(number_of_low_resolution_bins_t, number_of_low_resolution_bins)
            CGAL_PSR_add_free_parameter(number_of_super_resolution_bins_t, number_of_super_resolution_bins)
                CGAL_PSR_add_free_parameter(maximum_number_of_similar_patches_t, maximum_number_of_similar_patches)
                    CGAL_PSR_add_free_parameter(robust_t, robust)
                        CGAL_PSR_add_free_parameter(registration_t, registration)
                            CGAL_PSR_add_free_parameter(number_of_threads_t, number_of_threads)
                                CGAL_PSR_add_free_parameter(merge_similar_samples_t, merge_similar_samples)
                                    CGAL_PSR_add_free_parameter(report_t, report)
                                        CGAL_PSR_add_free_parameter(evaluation_switches_t, evaluation_switches)
                                            CGAL_PSR_add_free_parameter(scan_index_map_t, scan_index_map)

// CGAL's own named parameters as the start of this package's chain
#define CGAL_PSR_add_cgal_free_parameter(X, Y, Z)                                                                      \
  template <typename K> Named_parameters<K, CGAL::internal_np::X> Z(const K& k)                                        \
  {                                                                                                                    \
    return Named_parameters<K, CGAL::internal_np::X>(k);                                                               \
  }
#define CGAL_add_named_parameter(X, Y, Z) CGAL_PSR_add_cgal_free_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility(X, Y, Z) CGAL_PSR_add_cgal_free_parameter(X, Y, Z)
#define CGAL_add_extra_named_parameter_with_compatibility(X, Y, Z) CGAL_PSR_add_cgal_free_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility_cref_only(X, Y, Z)                                                 \
  template <typename K> Named_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X> Z(const K& k)          \
  {                                                                                                                    \
    return Named_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X>(std::cref(k));                      \
  }
#define CGAL_add_named_parameter_with_compatibility_ref_only(X, Y, Z)                                                  \
  template <typename K> Named_parameters<std::reference_wrapper<K>, CGAL::internal_np::X> Z(K& k)                      \
  {                                                                                                                    \
    return Named_parameters<std::reference_wrapper<K>, CGAL::internal_np::X>(std::ref(k));                             \
  }
#include <CGAL/STL_Extension/internal/parameters_interface.h>
#undef CGAL_add_named_parameter
#undef CGAL_add_named_parameter_with_compatibility
#undef CGAL_add_extra_named_parameter_with_compatibility
#undef CGAL_add_named_parameter_with_compatibility_cref_only
#undef CGAL_add_named_parameter_with_compatibility_ref_only
#undef CGAL_PSR_add_cgal_free_parameter
#undef CGAL_PSR_add_free_parameter

    /// An empty chain to start from, so that every parameter can be appended with member syntax.
    inline Named_parameters<bool, CGAL::internal_np::all_default_t> default_values()
{
  return Named_parameters<bool, CGAL::internal_np::all_default_t>(true);
}

} // namespace parameters
} // namespace Point_set_super_resolution
} // namespace CGAL

#endif // CGAL_POINT_SET_SUPER_RESOLUTION_PARAMETERS_H
