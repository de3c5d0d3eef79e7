// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 4b (opt-in, `Settings::merge_similar_samples`): each fine field refitted on its own samples and
// those of its four most similar patches, found again on the fine fields in every orientation (the fields of
// a subset spread over the surface, spread_patches(), near their centres, merge_fit_spacings).
//
// The first search (stage 3) compares descriptors in the frames' orientations only, which the quadric's
// principal directions fix where the surface is curved and leave to chance where it is not: a bumpy
// sphere's true twins are 6.65 of its 19 among its matches (doc/results.md, session 15). Here:
// 1. each fine field is described by the magnitudes of its angular harmonics on rings around the centre,
//    which do not change under a turn or a mirror of the (u, v) plane (invariant_descriptor());
// 2. the seeds (refitted patches spread 3 low-resolution bins apart) take the `candidates` (2048) nearest
//    in that descriptor (a CGAL kd-tree), the others the patches near where the seeds' twins have their
//    centre (propagated_candidates(), PatchMatch's propagation), the patches that overlap the query's
//    excluded; each is compared exactly: the query's fine field read at the low-resolution bin
//    centres turned by k pi/8, mirrored or not, and turned half a turn, against the candidate's (the
//    variance of the difference, its mean being a height offset), which chooses the orientation;
// 3. in that orientation they are ranked again by the query's own samples compared with the candidate's
//    field (keep_best_candidates(), query_sample_difference()); the 64 best are registered at low
//    resolution (register_descriptors(): a shift within a bin and the height offset), then on the fine
//    fields (refine_on_fine_fields(): a turn and a shift, the height offset free, each patch's samples
//    against the other's field, registered_sample_difference()) and ranked by the query's samples'
//    difference left (query_sample_difference() in the registered pose);
//    the four best lend their samples, lifted into the query's coordinates, to a new kernel fit of the
//    query's fine field (the kernel as chosen by stage 4, without its waves).
// All of it twice (merge_similar_samples()): the second pass searches and registers on the fields the
// first one merged.
// The ranking and the registration's trials stop a comparison once it surely cannot win (its variance
// must exceed the best kept so far, Difference_sums::above()): the same matches, to the bit, in less time.
// Merging samples, not fields: the fields of similar patches share their errors (a bias of the fit),
// the samples do not (multi-frame super-resolution's shift-and-add, on the samples).

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SIMILAR_SAMPLES_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SIMILAR_SAMPLES_H

#include <CGAL/Point_set_super_resolution/internal/Parallel.h>
#include <CGAL/Point_set_super_resolution/internal/Patch_synthesis.h>
#include <CGAL/Point_set_super_resolution/internal/Projection.h>
#include <CGAL/Point_set_super_resolution/internal/Similarity_search.h>

#include <CGAL/Euclidean_distance.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// rings and harmonics of invariant_descriptor()
constexpr int invariant_rings = 4;
constexpr int invariant_harmonics = 7;
constexpr int invariant_descriptor_size = invariant_rings * invariant_harmonics;

/// A descriptor of the height field `height(u, v, H)` (false where it has none) over the disc of radius
/// `half_width` that a turn or a mirror of the (u, v) plane does not change: on `invariant_rings` rings
/// up to 0.95 `half_width`, 32 heights relative to the centre's, and the magnitudes of their angular
/// harmonics 0 to `invariant_harmonics` - 1 (scaled so that the squared distance of two descriptors
/// is the mean squared difference of their rings' harmonics). False without a centre height or where a
/// ring misses more than a quarter of its heights (the missing ones take the ring's mean).
template <typename Height> bool invariant_descriptor(const Height& height, double half_width, float* out)
{
  constexpr int angles = 32;
  double centre = 0;
  if(!height(0., 0., centre))
    return false;
  double ring[angles];
  bool got[angles];
  for(int r = 0; r < invariant_rings; ++r)
  {
    const double radius = 0.95 * half_width * (r + 1) / invariant_rings;
    int missing = 0;
    double sum = 0;
    for(int a = 0; a < angles; ++a)
    {
      const double t = 2. * CGAL_PI * a / angles;
      double H = 0;
      got[a] = height(radius * std::cos(t), radius * std::sin(t), H);
      if(!got[a])
      {
        ++missing;
        continue;
      }
      ring[a] = H - centre;
      sum += ring[a];
    }
    if(4 * missing > angles)
      return false;
    for(int a = 0; a < angles; ++a)
      if(!got[a])
        ring[a] = sum / (angles - missing);
    for(int h = 0; h < invariant_harmonics; ++h)
    {
      double re = 0, im = 0;
      for(int a = 0; a < angles; ++a)
      {
        const double t = 2. * CGAL_PI * a * h / angles;
        re += ring[a] * std::cos(t);
        im += ring[a] * std::sin(t);
      }
      out[r * invariant_harmonics + h] =
          static_cast<float>(std::hypot(re, im) / angles * (h == 0 ? 1. : std::sqrt(2.)));
    }
  }
  return true;
}

/// The linear map of orientation `o` in [0, 16): a turn by (o mod 8) pi / 8, mirrored (v -> -v first)
/// for o >= 8; g = {g00, g01, g10, g11} row-major. With the half turn of the comparison this covers
/// every turn by a multiple of pi / 8 and its mirror.
inline std::array<double, 4> orientation_map(int o)
{
  const double phi = CGAL_PI * (o % 8) / 8., mirror = o >= 8 ? -1. : 1.;
  const double c = std::cos(phi), s = std::sin(phi);
  return {c, -s * mirror, s, c * mirror};
}

/// A similar patch found in every orientation, and how to lift its samples onto the query: a sample
/// (u, v, h) goes to (x, y) = sign (u, v) + (du, dv) (sign -1 when `flipped`, the half turn), then to
/// (g00 x + g10 y, g01 x + g11 y), at height h + dh.
struct Oriented_match
{
  std::uint32_t patch = 0;
  bool flipped = false;
  double distance = 0; ///< RMS of the centred difference on the low-resolution grid
  int orientation = 0; ///< of orientation_map(), g's index
  std::array<double, 4> g{{1, 0, 0, 1}};
  double du = 0, dv = 0, dh = 0;

  void lift(double u, double v, double& lu, double& lv) const
  {
    const double sign = flipped ? -1. : 1.;
    const double x = sign * u + du, y = sign * v + dv;
    lu = g[0] * x + g[2] * y;
    lv = g[1] * x + g[3] * y;
  }
  /// the inverse: where the query's (u, v) falls in the similar patch
  void unlift(double u, double v, double& su, double& sv) const
  {
    const double sign = flipped ? -1. : 1.;
    const double x = g[0] * u + g[1] * v - du, y = g[2] * u + g[3] * v - dv;
    su = sign * x;
    sv = sign * y;
  }
};

/// The query field read at the bin centres of `grid` in the 16 orientations: `values[o * nb + k]` is
/// the height at g_o applied to bin k's centre (valid in `valid`).
template <typename Height>
void oriented_readings(const Height& height, const Grid_geometry& grid, std::vector<float>& values,
                       std::vector<std::uint8_t>& valid)
{
  const int nb = grid.size();
  values.assign(16 * nb, 0.f);
  valid.assign(16 * nb, 0);
  for(int o = 0; o < 16; ++o)
  {
    const std::array<double, 4> g = orientation_map(o);
    for(int a = 0; a < grid.side; ++a)
      for(int b = 0; b < grid.side; ++b)
      {
        const double u = grid.centre(a), v = grid.centre(b);
        double H = 0;
        const int k = o * nb + a * grid.side + b;
        valid[k] = height(g[0] * u + g[2] * v, g[1] * u + g[3] * v, H);
        values[k] = valid[k] ? static_cast<float>(H) : 0.f;
      }
  }
}

/// The readings of oriented_readings() bin by bin, for best_orientation(): `values[k * 16 + o]` is
/// `values[o * nb + k]` of those, as a double, and `valid[k * 16 + o]` 1 where it is valid, 0 elsewhere.
struct Bin_major_readings
{
  int nb = 0;
  std::vector<double> values, valid;
};

inline void bin_major_readings(const std::vector<float>& values, const std::vector<std::uint8_t>& valid, int nb,
                               Bin_major_readings& out)
{
  out.nb = nb;
  out.values.resize(16 * nb);
  out.valid.resize(16 * nb);
  for(int o = 0; o < 16; ++o)
    for(int k = 0; k < nb; ++k)
    {
      out.values[k * 16 + o] = values[o * nb + k];
      out.valid[k * 16 + o] = valid[o * nb + k] ? 1. : 0.;
    }
}

/// The best orientation of descriptor `b` (the candidate read at the bin centres, valid in `vb`) against
/// the query's oriented readings `q`: the variance of the difference over the bins valid in both (at
/// least half of them), minimised over the 16 orientations and the half turn. False when no orientation
/// overlaps. The 32 comparisons are summed side by side, an invalid bin adding zeros, so that the inner
/// loop has no branch and runs on vectors: the sums are those of a loop that skips the invalid bins, to
/// the bit (the merge's most frequent comparison, 2048 candidates a patch).
inline bool best_orientation(const Bin_major_readings& q, const float* b, const std::uint8_t* vb, int& orientation,
                             bool& flipped, double& variance)
{
  const int nb = q.nb;
  double sum[2][16] = {}, sum2[2][16] = {}, count[2][16] = {};
  for(int k = 0; k < nb; ++k)
  {
    const double* qv = q.values.data() + 16 * k;
    const double* qm = q.valid.data() + 16 * k;
    for(int f = 0; f < 2; ++f)
    {
      const int kb = f ? nb - 1 - k : k;
      const double bk = b[kb], mb = vb[kb] ? 1. : 0.;
      double *s = sum[f], *s2 = sum2[f], *c = count[f];
      for(int o = 0; o < 16; ++o)
      {
        const double m = qm[o] * mb;
        const double d = (qv[o] - bk) * m;
        s[o] += d;
        s2[o] += d * d;
        c[o] += m;
      }
    }
  }
  variance = std::numeric_limits<double>::infinity();
  for(int o = 0; o < 16; ++o)
    for(int f = 0; f < 2; ++f)
    {
      const int n = static_cast<int>(count[f][o]);
      if(2 * n < nb || n == 0)
        continue;
      const double mean = sum[f][o] / n, v = std::max(0., sum2[f][o] / n - mean * mean);
      if(v < variance)
      {
        variance = v;
        orientation = o;
        flipped = f == 1;
      }
    }
  return std::isfinite(variance);
}

/// best_orientation() on the readings `values` and `valid` of oriented_readings().
inline bool best_orientation(const std::vector<float>& values, const std::vector<std::uint8_t>& valid, const float* b,
                             const std::uint8_t* vb, int nb, int& orientation, bool& flipped, double& variance)
{
  Bin_major_readings q;
  bin_major_readings(values, valid, nb, q);
  return best_orientation(q, b, vb, orientation, flipped, variance);
}

/// Sums of height differences, and whether their variance must exceed a bound before they are all in.
struct Difference_sums
{
  double sum = 0, sum2 = 0;
  std::size_t count = 0;

  void add(double d)
  {
    sum += d;
    sum2 += d * d;
    ++count;
  }
  /// Whether the variance of all the differences, at most `most` of which these are, is surely above
  /// `bound`: the squared deviations of these from their mean are at most those of all from theirs. The
  /// margins, far above the sums' rounding, keep the verdict one that the finished sums would give.
  bool above(double bound, std::size_t most) const
  {
    if(!(bound < std::numeric_limits<double>::infinity()) || count < 2)
      return false;
    const double deviations = sum2 - sum * sum / double(count);
    return deviations - 1e-9 * sum2 > double(most) * bound * (1. + 1e-6);
  }
  /// the variance, infinite with fewer than `least` differences; `mean` is set where it is finite (and
  /// left as it was elsewhere)
  double variance(std::size_t least, double& mean) const
  {
    if(count < least)
      return std::numeric_limits<double>::infinity();
    mean = sum / double(count);
    return std::max(0., sum2 / double(count) - mean * mean);
  }
};

/// how many of patch `i`'s samples lie within `radius` of its centre
inline std::size_t samples_within(const Patch_set& patches, std::size_t i, double radius)
{
  const double r2 = radius * radius;
  std::size_t count = 0;
  for(std::size_t k = patches.sample_offset[i]; k < patches.sample_offset[i + 1]; ++k)
  {
    const Patch_point& s = patches.samples[k];
    count += double(s.u) * s.u + double(s.v) * s.v <= r2;
  }
  return count;
}

/// Adds to `sums` the differences between patch `query`'s own samples within `radius` of its centre and
/// the fine field of the similar patch `m.patch` where `m` unlifts them (those that fall outside it are
/// skipped). Stops, returning false, where the variance of the differences, at most `most` in all, is
/// surely above `bound` (Difference_sums::above()).
inline bool add_query_sample_differences(const Patch_set& patches, const Super_resolved_surface& surface,
                                         std::size_t query, double radius, const Oriented_match& m,
                                         Difference_sums& sums, double bound = std::numeric_limits<double>::infinity(),
                                         std::size_t most = 0)
{
  const double r2 = radius * radius;
  for(std::size_t k = patches.sample_offset[query]; k < patches.sample_offset[query + 1]; ++k)
  {
    const Patch_point& s = patches.samples[k];
    double su, sv, H;
    if(double(s.u) * s.u + double(s.v) * s.v > r2)
      continue;
    m.unlift(s.u, s.v, su, sv);
    if(!surface.interpolate(m.patch, su, sv, H))
      continue;
    sums.add(s.h - H);
    if((sums.count & 7) == 0 && sums.above(bound, most))
      return false;
  }
  return true;
}

/// The registration's cost of the similar patch lifted by `m` onto patch `query` (of `patches`, fine
/// fields in `surface`): the variance of the height differences between the similar patch's samples,
/// lifted, and the query's fine field where they land, and between the query's own samples and the similar
/// patch's fine field where they fall (the unlift), over the samples within `radius` of the query's
/// centre; `m.dh` is set to their mean (the height offset). Samples, not a second field: a fine field
/// errs most between its samples, and two fields compared bin by bin add both errors; a sample carries
/// its noise only. Infinite with fewer than 10 such samples or none of the similar patch's. Infinite
/// too, the sums left unfinished, where the cost is surely above `bound` (a registration's trial that
/// cannot win); `query_within`, samples_within() of the query, is counted here unless given.
inline double registered_sample_difference(const Patch_set& patches, const Super_resolved_surface& surface,
                                           std::size_t query, double radius, Oriented_match& m,
                                           double bound = std::numeric_limits<double>::infinity(),
                                           std::size_t query_within = std::numeric_limits<std::size_t>::max())
{
  constexpr double infinity = std::numeric_limits<double>::infinity();
  Difference_sums sums;
  const double r2 = radius * radius;
  std::size_t most = 0;
  if(bound < infinity)
  {
    // every sample of the similar patch, whether its lift lands within `radius` or not: a bound on the
    // count is all above() needs, and counting those that land took a pass of lifts per trial (the
    // registration 5 to 10% faster, the same verdicts)
    most = (query_within != std::numeric_limits<std::size_t>::max() ? query_within
                                                                    : samples_within(patches, query, radius)) +
           (patches.sample_offset[m.patch + 1] - patches.sample_offset[m.patch]);
  }
  for(std::size_t k = patches.sample_offset[m.patch]; k < patches.sample_offset[m.patch + 1]; ++k)
  {
    const Patch_point& s = patches.samples[k];
    double lu, lv, H;
    m.lift(s.u, s.v, lu, lv);
    if(lu * lu + lv * lv > r2 || !surface.interpolate(query, lu, lv, H))
      continue;
    sums.add(H - s.h);
    if((sums.count & 7) == 0 && sums.above(bound, most))
      return infinity;
  }
  const std::size_t lent = sums.count;
  if(!add_query_sample_differences(patches, surface, query, radius, m, sums, bound, most) || lent == 0)
    return infinity;
  return sums.variance(10, m.dh);
}

/// The cost of the similar patch `m.patch` in the orientation and shift of `m` measured by patch `query`'s
/// own samples alone: the variance of their differences from the similar patch's fine field where `m`
/// unlifts them, within `radius` of the query's centre (add_query_sample_differences()); `m.dh` is set to
/// their mean. Infinite with fewer than 10 such samples, or, the sums left unfinished, where it is surely
/// above `bound` (given `most`, the query's samples within `radius`, samples_within()). The ranking's
/// comparison: the query's samples are the only data that are the query's own (its field is fitted on
/// them; a similar patch's samples add that patch's sampling to the query's field's errors between its
/// samples).
inline double query_sample_difference(const Patch_set& patches, const Super_resolved_surface& surface,
                                      std::size_t query, double radius, Oriented_match& m,
                                      double bound = std::numeric_limits<double>::infinity(), std::size_t most = 0)
{
  Difference_sums sums;
  if(!add_query_sample_differences(patches, surface, query, radius, m, sums, bound, most))
    return std::numeric_limits<double>::infinity();
  return sums.variance(10, m.dh);
}

/// Refines the registration of `m`: a turn within the orientations' step (pi / 8) and a shift within
/// half a low-resolution bin `step`, by a pattern search on `difference(t, bound)`, the registration's cost
/// of the trial match `t` (which sets `t.dh`, the height offset being free), or any value above `bound`
/// where it is surely above it (the best cost so far, which a trial must beat), its steps halved from
/// `first_scale` to `last_scale` of those ranges (a search stopped at a scale goes on from the next).
/// Returns the refined difference; infinite, `m` unchanged, where it is infinite at the start.
template <typename Difference>
double pattern_search_registration(Oriented_match& m, double step, double first_scale, double last_scale,
                                   const Difference& difference)
{
  const std::array<double, 4> g0 = m.g;
  auto turned = [&](double delta) {
    // A' = A R(delta), A = [[g0, g2], [g1, g3]]
    const double c = std::cos(delta), s = std::sin(delta);
    return std::array<double, 4>{g0[0] * c + g0[2] * s, g0[1] * c + g0[3] * s, -g0[0] * s + g0[2] * c,
                                 -g0[1] * s + g0[3] * c};
  };
  double p[3] = {0., m.du, m.dv};
  auto cost = [&](const double* q, double bound) {
    Oriented_match t = m;
    t.g = turned(q[0]);
    t.du = q[1];
    t.dv = q[2];
    const double e = difference(t, bound);
    return std::make_pair(e, t.dh);
  };
  std::pair<double, double> best = cost(p, std::numeric_limits<double>::infinity());
  if(!std::isfinite(best.first))
    return best.first; // too little overlap where it starts: not ranked
  for(double scale = first_scale; scale > last_scale; scale *= 0.5)
  {
    const double steps[3] = {scale * CGAL_PI / 8., scale * step, scale * step};
    for(int pass = 0; pass < 4; ++pass)
    {
      bool improved = false;
      for(int k = 0; k < 3; ++k)
        for(double sign : {1., -1.})
        {
          double q[3] = {p[0], p[1], p[2]};
          q[k] += sign * steps[k];
          const std::pair<double, double> e = cost(q, best.first);
          if(e.first < best.first)
          {
            best = e;
            std::copy(q, q + 3, p);
            improved = true;
          }
        }
      if(!improved)
        break;
    }
  }
  m.g = turned(p[0]);
  m.du = p[1];
  m.dv = p[2];
  m.dh = best.second;
  return best.first;
}

/// The merge's registration of `m` onto patch `query`: pattern_search_registration() on
/// registered_sample_difference() within `radius`.
inline double refine_on_fine_fields(const Patch_set& patches, const Super_resolved_surface& surface, std::size_t query,
                                    double radius, double step, Oriented_match& m, double first_scale = 0.5,
                                    double last_scale = 0.003)
{
  const std::size_t query_within = samples_within(patches, query, radius); // the same for every trial
  return pattern_search_registration(m, step, first_scale, last_scale, [&](Oriented_match& t, double bound) {
    return registered_sample_difference(patches, surface, query, radius, t, bound, query_within);
  });
}

/// Keeps the `kept` best of the candidates `found` of patch `query` (their `distance` the low-resolution
/// comparison's, their orientation chosen by it): the `ranked` first by that distance are ranked again
/// by the square root of query_sample_difference() within `radius` in that orientation, unshifted,
/// their `distance` replaced by it (1e30 where it is infinite); the others are dropped. `found` ends
/// sorted, ties broken by the patch.
inline void keep_best_candidates(const Patch_set& patches, const Super_resolved_surface& surface, std::size_t query,
                                 double radius, std::size_t ranked, std::size_t kept,
                                 std::vector<Oriented_match>& found)
{
  const auto by_distance = [](const Oriented_match& x, const Oriented_match& y) {
    return x.distance < y.distance || (x.distance == y.distance && x.patch < y.patch);
  };
  const auto keep = [&](std::size_t count) {
    if(found.size() > count)
    {
      std::partial_sort(found.begin(), found.begin() + count, found.end(), by_distance);
      found.resize(count);
    }
    else
      std::sort(found.begin(), found.end(), by_distance);
  };
  if(ranked <= kept)
  {
    keep(kept);
    return;
  }
  keep(ranked); // by the low-resolution distance, so that the bound below soon tightens
  // the `kept` smallest differences so far (a max-heap): a candidate surely above the largest of them
  // cannot be kept, and its comparison stops there (query_sample_difference()'s bound)
  const std::size_t most = samples_within(patches, query, radius);
  std::vector<double> best;
  best.reserve(kept + 1);
  for(Oriented_match& m : found)
  {
    m.du = m.dv = 0;
    const double bound = best.size() == kept ? best.front() : std::numeric_limits<double>::infinity();
    const double d = query_sample_difference(patches, surface, query, radius, m, bound, most);
    m.distance = std::isfinite(d) ? std::sqrt(d) : 1e30;
    if(kept > 0 && std::isfinite(d) && (best.size() < kept || d < best.front()))
    {
      best.push_back(d);
      std::push_heap(best.begin(), best.end());
      if(best.size() > kept)
      {
        std::pop_heap(best.begin(), best.end());
        best.pop_back();
      }
    }
  }
  keep(kept);
}

/// Where the twin `m` of patch `seed` (of `frames`: `m` lifts the twin's coordinates onto the seed's) has
/// the point `p` of the surface near the seed: `p` in the seed's tangent coordinates, unlifted into the
/// twin's, back in space on the twin's tangent plane. A patch near `p` then has a twin near that point
/// (PatchMatch's propagation: the surface around a copy is a copy of the surface around the original).
inline Vec3 transported_point(const std::vector<Local_frame>& frames, std::size_t seed, const Oriented_match& m,
                              const Vec3& p)
{
  const Vec3 l = frames[seed].to_local(p);
  double su = 0, sv = 0;
  m.unlift(l.x(), l.y(), su, sv);
  return frames[m.patch].to_world(Vec3(su, sv, 0.));
}

/// Where the patches of several scans lie in one patch set: the scan `k` holds the patches [first[k],
/// first[k + 1]) (the last up to the set's end), centred at the points of `centres[k]`, in that scan's own
/// coordinates (multi-scan runs: the scans are not registered). Scan 0 is the one super-resolved.
struct Scan_layout
{
  std::vector<std::size_t> first{0};
  std::vector<const Point_index*> centres{nullptr};

  std::size_t scans() const { return first.size(); }
  /// the scan of patch `j`
  std::size_t scan_of(std::size_t j) const
  {
    return static_cast<std::size_t>(std::upper_bound(first.begin(), first.end(), j) - first.begin()) - 1;
  }
};

/// The candidates of patch `query` that the seeds near it propose (merge_pass()'s propagation): for each
/// seed within `reach` of the query's centre (`is_seed`, in `index` over the patches' centres), the
/// `neighbours` patches nearest the point where each of its twins (`twins[seed]`, best first, the first
/// `per_seed` of them) has the query's centre (transported_point()), sorted and without repeats. With
/// several scans (`layout`), the seeds are those of the query's scan and a twin proposes the patches of its
/// own scan (`index` is scan 0's).
inline void propagated_candidates(const std::vector<Local_frame>& frames, const Point_index& index,
                                  const std::vector<std::uint8_t>& is_seed,
                                  const std::vector<std::vector<Oriented_match>>& twins, std::size_t query,
                                  double reach, std::size_t per_seed, unsigned int neighbours,
                                  std::vector<std::uint32_t>& out, const Scan_layout* layout = nullptr)
{
  out.clear();
  const Vec3& centre = frames[query].origin;
  const std::size_t query_scan = layout ? layout->scan_of(query) : 0;
  const Point_index& near_query = query_scan == 0 ? index : *layout->centres[query_scan];
  const std::uint32_t query_first = query_scan == 0 ? 0 : static_cast<std::uint32_t>(layout->first[query_scan]);
  std::vector<std::uint32_t> seeds;
  near_query.radius_query(centre, reach, seeds);
  std::vector<std::pair<std::uint32_t, double>> nearest;
  for(std::uint32_t local : seeds)
  {
    const std::uint32_t seed = query_first + local;
    if(!is_seed[seed])
      continue;
    const std::size_t count = std::min(per_seed, twins[seed].size());
    for(std::size_t k = 0; k < count; ++k)
    {
      const Oriented_match& twin = twins[seed][k];
      const std::size_t scan = layout ? layout->scan_of(twin.patch) : 0;
      const Point_index& centres = scan == 0 ? index : *layout->centres[scan];
      const std::uint32_t first = scan == 0 ? 0 : static_cast<std::uint32_t>(layout->first[scan]);
      centres.knn_query(transported_point(frames, seed, twin, centre), neighbours, nearest);
      for(const auto& x : nearest)
        out.push_back(first + x.first);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

/// a patch's invariant descriptor in the kd-tree of the candidates
struct Invariant_entry
{
  const double* c;
  std::uint32_t patch;
};
struct Invariant_coordinates
{
  typedef const double* result_type;
  const double* operator()(const Invariant_entry& e) const { return e.c; }
  const double* operator()(const Invariant_entry& e, int) const { return e.c + invariant_descriptor_size; }
};
typedef CGAL::Search_traits<double, Invariant_entry, const double*, Invariant_coordinates,
                            CGAL::Dimension_tag<invariant_descriptor_size>>
    Invariant_traits;

/// The default patch radius of a run that merges similar samples: 6 spacings (not 3), but no more than
/// half the surface's median radius of curvature (`median_curvature`, of median_frames() over 9
/// spacings, the frames of a default run: over 3 a one-directional texture's ridges still show, 9.3 on
/// a sinusoid plane against 0.19 over 9) and never less than 3 spacings. A larger patch tells a true copy of the
/// query's detail from a look-alike and registers it more finely: on a bumpy sphere of 4,000 points, whose every patch
/// has 47 exact copies, the two twins merged lie a median 0.21 spacings from one at 0.01% noise and 3.8 at 0.1% (not
/// copies) with 3-spacing patches, 0.26 and 0.31 with 5-spacing ones, whose registration also leaves half the shift
/// (0.032 spacings against 0.055) and a third of the turn (doc/results.md, session 21). 6 spacings rather than 5
/// (session 25, a subset 1.5 spacings apart refitted whole): on that sphere 0.00102 against 0.00125 at 0.1% noise,
/// 0.000153 against 0.000145 at 0.01%; at 7 spacings 0.000942 at 0.1% but, fitted within 4 spacings, 0.000245 at
/// 0.01% against 0.000177 at 6 (the frames' fit over three patch radii then spans the sphere's radius). The
/// quadric frames bound it:
/// over 4 or 5 spacings of a knurled torus whose tube has a radius of 0.25 (6.4 spacings), the merge is 25 and 55% less
/// accurate than over 3 at 0.01% noise.
inline double merge_patch_radius(double spacing, double median_curvature)
{
  const double narrowest = 3. * spacing, widest = 6. * spacing;
  const double bound = median_curvature > 0 ? 0.5 / median_curvature : widest;
  return std::max(narrowest, std::min(widest, bound));
}

/// The merged fit takes the samples within this many input spacings (and a kernel length) of the patch's
/// centre, and its field is valid there only: the registration wants wide patches (merge_patch_radius()),
/// the projection reads a patch's field near its centre (proximity_scale()). On a bumpy sphere of 4,000
/// points, 6-spacing patches fitted within 5 spacings: at 0.01% noise 14% more accurate than within 4, in a fifth
/// more time (doc/results.md, session 25).
constexpr double merge_fit_spacings = 5.;

/// The spacing, in input spacings, of the patches the merge refits (spread_patches()): the projection
/// combines the refitted patches only, and more of them (Super_resolved_surface::k). 1.2 spacings take 38% of
/// the patches; on a bumpy sphere of 4,000 points at 0.1% noise they are as accurate as all of them (1.5 spacings,
/// 28%: 5% less; doc/results.md, session 25).
constexpr double merge_patch_spacing = 1.2;

/// A subset of the valid patches (`valid`, indexed like `centres`) spread over the surface: greedily in
/// index order, a patch is taken unless a taken one lies within `radius` of its centre. Every valid
/// patch is then within `radius` of a taken one, and taken ones are at least `radius` apart.
inline std::vector<std::uint8_t> spread_patches(const std::vector<Vec3>& centres, const Point_index& index,
                                                const std::vector<std::uint8_t>& valid, double radius)
{
  const std::size_t n = centres.size();
  std::vector<std::uint8_t> taken(n, 0), covered(n, 0);
  std::vector<std::uint32_t> near;
  for(std::size_t i = 0; i < n; ++i)
  {
    if(covered[i] || !valid[i])
      continue;
    taken[i] = 1;
    index.radius_query(centres[i], radius, near);
    for(std::uint32_t j : near)
      covered[j] = 1;
  }
  return taken;
}

struct Similar_samples_parameters
{
  std::size_t candidates = 2048; ///< nearest in the invariant descriptor, compared exactly
  /// best by the exact comparison, ranked again by query_sample_difference() in the orientation it
  /// chose (keep_best_candidates()): every one
  std::size_t ranked = 2048;
  /// best of those, registered on the fine fields and ranked again by the query's samples alone. On a
  /// bumpy sphere of 4,000 points at 0.1% noise, 64 against 16: 0.00257 -> 0.0022 at 2.5 spacings per
  /// period, 0.00161 -> 0.00128 at 3, in a third more time (doc/results.md, session 36).
  std::size_t kept = 64;
  /// Seeds, `seed_spacing` low-resolution bins apart among the refitted patches (spread_patches()), take
  /// their `candidates` from the kd-tree; the other patches rank what the seeds within `seed_reach` seed
  /// spacings propose (propagated_candidates(): the `neighbours` patches nearest where each of a seed's
  /// `seed_twins` best twins has the patch's centre), a few hundred instead of 2048 (0: every patch
  /// searches the kd-tree).
  double seed_spacing = 3;
  double seed_reach = 2.5;
  std::size_t seed_twins = 8;
  unsigned int neighbours = 3;
  std::size_t merged = 4; ///< similar patches whose samples are merged, the best ranked
  /// the kept ones' registration stops before this scale of the ranges (steps of a half, a quarter and an
  /// eighth of them): the ranking needs no finer, and the merged ones' is polished on from `polish_scale`
  /// down to 0.003. Against registering the 16 down to 0.003 too: every merged shape of 4,000 points at 2.5
  /// to 4 spacings per period within -1.8 and +2.4%, the merge a fifth faster (doc/results.md, session 33).
  double ranking_scale = 0.1;
  double polish_scale = 0.125; ///< the merged ones' registration, polished again from this scale
  int passes = 2;              ///< each pass after the first searches and registers on the last one's fields
  /// a similar patch's samples weigh `1 / (1 + d / (difference_scale sigma^2))` in the merged fit, `d`
  /// the registration's difference left (registered_sample_difference()), `sigma^2`
  /// the noise the kernel's nugget stands for in the query's heights (0: every one weighs 1)
  double difference_scale = 64.;
  /// the patches to refit (all the valid ones when null); every valid patch can lend its samples
  const std::vector<std::uint8_t>* refit = nullptr;
  /// the merged fit takes the samples within `fit_radius` plus a kernel length of the centre, and its field
  /// replaces the patch's there; in the last pass the patch's bins it does not reach become invalid (0:
  /// every sample, every bin the fit reaches)
  double fit_radius = 0;
  /// several scans in one patch set (null: one scan): every scan's patches (those of `refit`) are refitted and can
  /// lend their samples, each scan's seeds are spread over it, and only patches of one scan overlap
  const Scan_layout* scans = nullptr;
};

/// What the stage did, for the report.
struct Similar_samples_summary
{
  std::size_t patches_merged = 0;
  double mean_similar_samples = 0; ///< lifted samples added per merged patch
  std::size_t seeds = 0;           ///< patches that searched the kd-tree (the last pass's)
  double mean_candidates = 0;      ///< candidates compared per refitted patch (the last pass's)
  /// the sums over the refitted patches of their own samples' leave-one-out errors, in the fit of the
  /// own samples alone and in the merged fit (own_leave_one_out_error(), Leave_one_out_check)
  double own_error = 0, merged_error = 0;
  /// whether the first pass's merged fits predicted the own samples no better than the own samples
  /// alone, in total (merge_similar_samples()), and the fields were left as they were
  bool refused = false;
  /// per scan of Similar_samples_parameters::scans (one entry for one scan), the similar patches whose samples
  /// the kept merged fields took (the last pass's)
  std::vector<std::size_t> merged_twins_per_scan;
};

/// The leave-one-out error of a kernel fit of the own samples alone, `samples[0, own_count)` within
/// `extent` of the centre (in both coordinates), with the kernel `kp` and `anisotropy` (if given): the
/// sum of the squared residuals of the `count` of them within `radius` (Leave_one_out_check's, the
/// patch alone). The merge compares it with the same samples' error in the merged fit.
inline double own_leave_one_out_error(const std::vector<Weighted_sample>& samples, std::size_t own_count,
                                      const Kernel_parameters& kp, const Kernel_anisotropy* anisotropy, double radius,
                                      double extent, std::size_t& count)
{
  Kernel_heights kh;
  kh.length = kp.length;
  kh.nugget = kp.nugget;
  if(anisotropy && kp.anisotropic)
  {
    kh.aspect = anisotropy->aspect;
    kh.gu = anisotropy->gu;
    kh.gv = anisotropy->gv;
  }
  kh.gather(
      samples, own_count, extent, [](double, double) { return 0.; }, radius);
  count = 0;
  Eigen::LLT<Eigen::MatrixXd> llt;
  if(!kh.factorise(llt) || !kh.solve(llt, false))
    return std::numeric_limits<double>::infinity();
  return kh.loo_error(inverse_diagonal(llt, kh.u.size(), kh.loo_first), radius, count);
}

/// One pass of stage 4b (run()): refits the fine fields of `surface` on their own samples and those of their
/// most similar patches, found in every orientation on the fields as they are (see the file's comment),
/// by kernel regression with `kp`.
class Merge_pass
{
public:
  Merge_pass(const Patch_set& patches, Super_resolved_surface& surface, const Kernel_parameters& kp, bool robust,
             const Similar_samples_parameters& sp, bool last_pass, bool gate, int threads, Progress& progress)
      : patches(patches), surface(surface), kp(kp), robust(robust), sp(sp), threads(threads), progress(progress),
        n(patches.size()), g(surface.grid), lg(patches.lr_grid), nsr(g.size()), nb(lg.size()),
        half(0.5 * g.side * g.bin_width), overlap(2. * (half + 1.5 * lg.bin_width)),
        stage_start(progress.stage_start()), stage_width(progress.stage_width()),
        clear_unreached(last_pass && sp.fit_radius > 0), gate(gate), layout(sp.scans ? *sp.scans : Scan_layout())
  {
    layout.centres[0] = surface.centres;
  }

  Similar_samples_summary run()
  {
    if(!read_fine_fields() || !index_descriptors())
      return summary;
    merged_heights = surface.heights;
    // the last pass invalidates the bins a fit within `fit_radius` does not reach (a copy only then)
    if(clear_unreached)
      merged_valid = surface.bin_valid;
    merged.assign(n, 0);
    added.assign(n, 0);
    merged_from.assign(n, std::vector<std::uint32_t>());
    own_errors.assign(n, 0.);
    merged_errors.assign(n, 0.);
    ws.resize(threads);
    choose_seeds();
    // the seeds first (a seed costs about five others: 2048 candidates), then the others from their twins
    progress.begin_stage(stage_start + 0.05 * stage_width, 0.4 * stage_width);
    parallel_for(n, threads, progress, [&](std::size_t i, int t) {
      if(is_seed[i])
        merge_patch(i, t);
    });
    progress.begin_stage(stage_start + 0.45 * stage_width, 0.55 * stage_width);
    if(!progress.cancelled())
      parallel_for(n, threads, progress, [&](std::size_t i, int t) {
        if(refitted[i] && !is_seed[i])
          merge_patch(i, t);
      });
    if(progress.cancelled())
      return summary;
    finish();
    return summary;
  }

private:
  typedef Invariant_entry Entry;
  typedef CGAL::Orthogonal_k_neighbor_search<Invariant_traits> Knn;
  typedef Knn::Tree Tree;

  struct Workspace
  {
    std::vector<float> values;
    std::vector<std::uint8_t> valid;
    Bin_major_readings readings;
    std::vector<Oriented_match> found;
    std::vector<Weighted_sample> samples, residual;
    std::vector<std::uint32_t> near;
    Height_field field;
    Height_field_workspace hw;
    std::vector<double> difference;
    std::vector<std::size_t> order;
    std::vector<std::uint32_t> lenders; ///< the similar patches whose samples were added
  };

  /// patch i's fine field, as a function of (u, v)
  auto field(std::size_t i) const
  {
    return [this, i](double u, double v, double& H) { return surface.interpolate(i, u, v, H); };
  }

  /// 1. Each fine field read at the low-resolution centres, and its invariant descriptor.
  bool read_fine_fields()
  {
    progress.begin_stage(stage_start, 0.05 * stage_width);
    coarse.assign(n * nb, 0.f);
    coarse_valid.assign(n * nb, 0);
    inv.resize(n);
    inv_ok.assign(n, 0);
    parallel_for(n, threads, progress, [&](std::size_t i, int) {
      if(!surface.patch_valid[i])
        return;
      const auto h = field(i);
      for(int a = 0; a < lg.side; ++a)
        for(int b = 0; b < lg.side; ++b)
        {
          double H = 0;
          const std::size_t k = i * nb + a * lg.side + b;
          coarse_valid[k] = h(lg.centre(a), lg.centre(b), H);
          coarse[k] = coarse_valid[k] ? static_cast<float>(H) : 0.f;
        }
      float d[invariant_descriptor_size];
      if(!invariant_descriptor(h, half - 0.5 * g.bin_width, d))
        return;
      std::copy(d, d + invariant_descriptor_size, inv[i].begin());
      inv_ok[i] = 1;
    });
    return !progress.cancelled();
  }

  /// 2. The candidates in a kd-tree of the invariant descriptors.
  bool index_descriptors()
  {
    for(std::size_t i = 0; i < n; ++i)
      if(inv_ok[i])
        entries.push_back(Entry{inv[i].data(), static_cast<std::uint32_t>(i)});
    if(entries.size() < 2)
      return false;
    tree.emplace(entries.begin(), entries.end());
    tree->build();
    return true;
  }

  /// The refitted patches, and among them the seeds, which search the kd-tree; the others compare what
  /// the seeds' twins propose (propagated_candidates()). On a bumpy sphere of 4,000 points at 3 spacings
  /// per period and 0.1% noise 14% more accurate than every patch searching (0.00187 -> 0.0016;
  /// presumably the proposals hold copies that the descriptor's 2048 nearest miss), the other shapes
  /// within 2.3%, and the merge 1.8 times faster at 20,000 points (doc/results.md, session 32).
  void choose_seeds()
  {
    refitted.assign(n, 0);
    for(std::size_t i = 0; i < n; ++i)
      refitted[i] = inv_ok[i] && (!sp.refit || (*sp.refit)[i]);
    is_seed = refitted;
    if(sp.seed_spacing > 0)
      for(std::size_t k = 0; k < layout.scans(); ++k)
      {
        // over each scan, in its coordinates
        const std::size_t first = layout.first[k], last = k + 1 < layout.scans() ? layout.first[k + 1] : n;
        std::vector<Vec3> origins(last - first);
        for(std::size_t i = first; i < last; ++i)
          origins[i - first] = patches.frames[i].origin;
        const std::vector<std::uint8_t> refitted_here(refitted.begin() + first, refitted.begin() + last);
        const std::vector<std::uint8_t> seeds =
            spread_patches(origins, *layout.centres[k], refitted_here, sp.seed_spacing * lg.bin_width);
        std::copy(seeds.begin(), seeds.end(), is_seed.begin() + first);
      }
    seed_twins.assign(n, std::vector<Oriented_match>());
    compared.assign(n, 0);
  }

  void merge_patch(std::size_t i, int t)
  {
    Workspace& w = ws[t];
    find_candidates(i, w);
    rank_candidates(i, w, w.difference, w.order);
    fit_merged_samples(i, w, w.difference, w.order);
  }

  /// whether patches i and j share samples: of one scan (the coordinates are each scan's own), centred closer
  /// than `overlap`
  bool overlaps(std::size_t i, std::size_t j) const
  {
    return (layout.scans() == 1 || layout.scan_of(i) == layout.scan_of(j)) &&
           (patches.frames[j].origin - patches.frames[i].origin).norm() < overlap;
  }

  /// Patch i's candidates, compared in every orientation at the low resolution (into `w.found`): a seed's
  /// from the kd-tree, another's from the seeds' twins.
  void find_candidates(std::size_t i, Workspace& w)
  {
    const Vec3& origin = patches.frames[i].origin;
    oriented_readings(field(i), lg, w.values, w.valid);
    bin_major_readings(w.values, w.valid, nb, w.readings);
    w.found.clear();
    auto compare = [&](std::uint32_t j) {
      ++compared[i];
      int o = 0;
      bool flipped = false;
      double variance = 0;
      if(!best_orientation(w.readings, coarse.data() + j * nb, coarse_valid.data() + j * nb, o, flipped, variance))
        return;
      Oriented_match m;
      m.patch = j;
      m.flipped = flipped;
      m.distance = std::sqrt(variance);
      m.orientation = o;
      m.g = orientation_map(o);
      w.found.push_back(m);
    };
    if(is_seed[i])
    {
      layout.centres[layout.scan_of(i)]->radius_query(origin, overlap, w.near);
      Entry q{inv[i].data(), static_cast<std::uint32_t>(i)};
      Knn search(*tree, q, static_cast<unsigned int>(std::min(entries.size(), sp.candidates + w.near.size() + 1)));
      for(auto it = search.begin(); it != search.end() && compared[i] < sp.candidates; ++it)
      {
        const std::uint32_t j = it->first.patch;
        if(j != i && !overlaps(i, j))
          compare(j);
      }
    }
    else
    {
      propagated_candidates(patches.frames, *surface.centres, is_seed, seed_twins, i, proposing_reach(), sp.seed_twins,
                            sp.neighbours, w.near, &layout);
      for(std::uint32_t j : w.near)
        if(j != i && inv_ok[j] && !overlaps(i, j))
          compare(j);
    }
  }

  /// The candidates kept, registered on the fine fields and ranked by the difference left (`order`, by
  /// increasing `difference`); a seed keeps its best as the twins it proposes.
  void rank_candidates(std::size_t i, Workspace& w, std::vector<double>& difference, std::vector<std::size_t>& order)
  {
    keep_best_candidates(patches, surface, i, half, sp.ranked, sp.kept, w.found);
    // Every kept candidate registered on the fine fields and ranked by the difference left: the ranking
    // by the low-resolution comparison misses the copies of a detail among look-alikes (a bumpy sphere at
    // 0.1% noise: the two twins merged were look-alikes, a median 3.8 spacings from any of the 47
    // copies, doc/results.md, session 21); registered first, the four best make the merge 8% more
    // accurate there, 11% at 0.01% (session 22). Since session 27 the registration compares samples with
    // fields (registered_sample_difference()), not two fields bin by bin. The merged ones are polished
    // from a finer scale. A candidate with fewer than 10 samples over the other's field is not ranked.
    // Since session 36 the registered candidates are ranked by the query's samples alone (as they were
    // before their registration) and 64 are kept, not 16: on a bumpy sphere at 0.1% noise 0.00257 ->
    // 0.0022 at 2.5 spacings per period, where each change alone gains 3% and 1%.
    difference.assign(w.found.size(), std::numeric_limits<double>::infinity());
    for(std::size_t k = 0; k < w.found.size(); ++k)
    {
      Oriented_match& m = w.found[k];
      const int o = m.orientation;
      Match r;
      register_descriptors(w.values.data() + o * nb, w.valid.data() + o * nb, coarse.data() + m.patch * nb,
                           coarse_valid.data() + m.patch * nb, lg, m.flipped, r);
      m.du = r.du;
      m.dv = r.dv;
      m.dh = r.dh;
      // registered on both directions (refine_on_fine_fields()), ranked by the query's samples alone: the
      // twin's samples, lifted, are judged by the query's field where it errs
      if(std::isfinite(refine_on_fine_fields(patches, surface, i, half, 0.5 * lg.bin_width, m, 0.5, sp.ranking_scale)))
      {
        Oriented_match registered = m; // query_sample_difference() sets the height offset
        difference[k] = query_sample_difference(patches, surface, i, half, registered);
      }
    }
    order.resize(w.found.size());
    for(std::size_t k = 0; k < order.size(); ++k)
      order[k] = k;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return difference[x] < difference[y]; });
    if(is_seed[i] && sp.seed_spacing > 0)
      for(std::size_t k = 0; k < order.size() && seed_twins[i].size() < sp.seed_twins; ++k)
        if(std::isfinite(difference[order[k]]))
          seed_twins[i].push_back(w.found[order[k]]);
  }

  /// The noise of the query's heights `samples`, as the kernel's nugget says: nugget / (1 + nugget) of
  /// their variance over the patch's disc.
  double own_samples_noise(const std::vector<Weighted_sample>& samples) const
  {
    double s1 = 0, s2 = 0, c = 0;
    for(const Weighted_sample& x : samples)
      if(x.u * x.u + x.v * x.v <= half * half)
      {
        s1 += x.h;
        s2 += double(x.h) * x.h;
        ++c;
      }
    return c > 1 ? kp.nugget / (1. + kp.nugget) * std::max(0., s2 / c - (s1 / c) * (s1 / c)) : 0.;
  }

  /// The lifted samples of the best ranked of `w.found` (at most `sp.merged` whose registration on the
  /// fine fields succeeds) appended to `w.samples`, weighted by their difference; returns their count.
  std::size_t add_similar_samples(std::size_t i, Workspace& w, const std::vector<double>& difference,
                                  const std::vector<std::size_t>& order, double noise)
  {
    const double reach = half + kp.length;
    std::size_t used = 0;
    w.lenders.clear();
    for(std::size_t k = 0; k < order.size() && used < sp.merged; ++k)
    {
      if(!std::isfinite(difference[order[k]]))
        break; // the others are not ranked either
      Oriented_match& m = w.found[order[k]];
      const double d = refine_on_fine_fields(patches, surface, i, half, 0.5 * lg.bin_width, m, sp.polish_scale);
      if(!std::isfinite(d))
        continue;
      ++used;
      w.lenders.push_back(m.patch);
      // A similar patch is only as good as its registration: on a bumpy sphere at 0.01% noise the lifted
      // samples of the two merged are 2 (first decile) to 15 (last) times as far from the truth as the
      // query's own, and their difference after registration ranks them (doc/results.md, session 20;
      // since session 27 the samples' difference from the fields). Weighing them by it, rather than
      // keeping or refusing them, keeps the ones that fill the query's sampling gaps, still better there
      // than its own field.
      const float weight = sp.difference_scale > 0 && noise > 0
                               ? static_cast<float>(1. / (1. + d / (sp.difference_scale * noise)))
                               : 1.f;
      for(std::size_t s = patches.sample_offset[m.patch]; s < patches.sample_offset[m.patch + 1]; ++s)
      {
        double lu, lv;
        m.lift(patches.samples[s].u, patches.samples[s].v, lu, lv);
        if(std::abs(lu) > reach || std::abs(lv) > reach)
          continue;
        w.samples.push_back(Weighted_sample{static_cast<float>(lu), static_cast<float>(lv),
                                            static_cast<float>(patches.samples[s].h + m.dh), weight});
      }
    }
    return used;
  }

  /// 3. The kernel fit of the own samples and the lifted samples of the best ranked.
  void fit_merged_samples(std::size_t i, Workspace& w, const std::vector<double>& difference,
                          const std::vector<std::size_t>& order)
  {
    w.samples.clear();
    for(std::size_t k = patches.sample_offset[i]; k < patches.sample_offset[i + 1]; ++k)
      w.samples.push_back(Weighted_sample{patches.samples[k].u, patches.samples[k].v, patches.samples[k].h, 1.f});
    const std::size_t own_count = w.samples.size();
    const double noise = own_samples_noise(w.samples);
    if(add_similar_samples(i, w, difference, order, noise) == 0)
      return;
    std::size_t own_kept = own_count;
    if(sp.fit_radius > 0)
    {
      const double rho = sp.fit_radius + kp.length;
      const auto beyond = [&](const Weighted_sample& x) { return x.u * x.u + x.v * x.v > rho * rho; };
      own_kept = own_count - std::count_if(w.samples.begin(), w.samples.begin() + own_count, beyond);
      w.samples.erase(std::remove_if(w.samples.begin(), w.samples.end(), beyond), w.samples.end());
    }
    // with the anisotropy stage 4 chose for the patch's own samples: choosing it again on the merged
    // samples took four more factorisations per ridged patch for the same fields (sinusoids at 4,000
    // points: 100 -> 42 s, accuracy within 0.6%; doc/results.md, session 26)
    const Kernel_anisotropy* anisotropy = surface.anisotropy.empty() ? nullptr : &surface.anisotropy[i];
    // across a crease (decided on the patch's own samples), both fits are of what all the samples leave of
    // the crease's heights, with the shorter kernel (crease_parameters())
    Kernel_parameters patch_kp = kp;
    patch_kp.creases = false;
    Crease_mean crease;
    const bool across_crease =
        crease_parameters(kp, w.samples.begin(), w.samples.begin() + own_kept, half, crease, patch_kp);
    if(across_crease)
    {
      subtract_crease_mean(w.samples, crease, w.residual);
      w.samples.swap(w.residual);
    }
    Leave_one_out_check check;
    check.tested = own_kept;
    kernel_field(w.samples, w.samples.size(), g, patch_kp, robust, w.field, w.hw, anisotropy, nullptr, &check);
    if(w.field.valid.size() != static_cast<std::size_t>(nsr))
      return;
    if(across_crease)
      add_crease_mean(crease, w.field);
    // The similar samples must predict the patch's own samples better than the own samples do (each left
    // out in turn): a look-alike does not. On CGAL's blobby.off with the mesh texture (4,000 points, 3
    // spacings per period, 0.01% noise) the twins raise the own samples' leave-one-out error 1.5 times
    // in total and lower it in a quarter of the patches; on the generated textured shapes they lower it
    // 11 to 20 times in every patch (doc/results.md, session 41).
    std::size_t own_tested = 0;
    const double own_error = own_leave_one_out_error(w.samples, own_kept, patch_kp, anisotropy, half,
                                                     half + kp.reach * patch_kp.length, own_tested);
    const bool measured =
        own_tested == check.count && own_tested > 0 && std::isfinite(own_error) && std::isfinite(check.error);
    if(measured)
    {
      own_errors[i] = own_error;
      merged_errors[i] = check.error;
    }
    if(measured && check.error < own_error)
    {
      keep_merged_field(i, w.field, w.samples.size() - own_kept);
      merged_from[i] = w.lenders;
    }
  }

  /// The merged field `field` of patch `i` kept where the patch's own field is valid (`added` similar
  /// samples).
  void keep_merged_field(std::size_t i, const Height_field& field, std::size_t added_samples)
  {
    const std::uint8_t* own_valid = surface.bin_valid.data() + i * nsr;
    bool any = false;
    for(int b = 0; b < nsr; ++b)
      if(field.valid[b] && own_valid[b])
      {
        merged_heights[i * nsr + b] = field.height[b];
        any = true;
      }
      else if(clear_unreached)
        merged_valid[i * nsr + b] = 0;
    merged[i] = any;
    added[i] = added_samples;
  }

  /// The merged fields replace the fields, unless the pass is a `gate` that refuses them; the summary.
  void finish()
  {
    // in the patches' order, so that the sums do not depend on the thread count
    for(std::size_t i = 0; i < n; ++i)
    {
      summary.own_error += own_errors[i];
      summary.merged_error += merged_errors[i];
    }
    std::size_t refitted_count = 0, compared_count = 0;
    for(std::size_t i = 0; i < n; ++i)
      if(refitted[i])
      {
        ++refitted_count;
        compared_count += compared[i];
        summary.seeds += is_seed[i];
      }
    summary.mean_candidates = refitted_count ? double(compared_count) / double(refitted_count) : 0.;
    if(gate && !(summary.merged_error < summary.own_error))
    {
      summary.refused = true; // the fields stay as they were
      return;
    }
    surface.heights.swap(merged_heights);
    if(clear_unreached)
      surface.bin_valid.swap(merged_valid);
    double total = 0;
    const std::size_t own_last = layout.scans() > 1 ? layout.first[1] : n; // scan 0's patches
    for(std::size_t i = 0; i < own_last; ++i)
      if(merged[i])
      {
        ++summary.patches_merged;
        total += double(added[i]);
      }
    summary.mean_similar_samples = summary.patches_merged ? total / double(summary.patches_merged) : 0.;
    summary.merged_twins_per_scan.assign(layout.scans(), 0);
    for(std::size_t i = 0; i < own_last; ++i)
      if(merged[i])
        for(std::uint32_t j : merged_from[i])
          ++summary.merged_twins_per_scan[layout.scan_of(j)];
  }

  const Patch_set& patches;
  Super_resolved_surface& surface;
  const Kernel_parameters& kp;
  const bool robust;
  const Similar_samples_parameters& sp;
  const int threads;
  Progress& progress;
  const std::size_t n;
  const Grid_geometry& g;
  const Grid_geometry& lg;
  const int nsr, nb;
  const double half;
  const double overlap; ///< patches closer than this overlap the query's and share its samples
  const double stage_start, stage_width;
  const bool clear_unreached;
  const bool gate;    ///< whether the pass is refused where the merged fits predict the own samples worse (finish())
  Scan_layout layout; ///< the scans of the patch set (one when Similar_samples_parameters::scans is null)
  std::vector<std::vector<std::uint32_t>> merged_from; ///< per patch, the similar patches its kept merged field took
  Similar_samples_summary summary;
  std::vector<float> coarse; ///< the fields at the low-resolution centres
  std::vector<std::uint8_t> coarse_valid;
  std::vector<std::array<double, invariant_descriptor_size>> inv; ///< the invariant descriptors
  std::vector<std::uint8_t> inv_ok;
  std::vector<Entry> entries;
  std::optional<Tree> tree;
  std::vector<float> merged_heights;
  std::vector<std::uint8_t> merged_valid;
  std::vector<std::uint8_t> merged;
  std::vector<std::size_t> added;
  std::vector<double> own_errors, merged_errors; ///< the gate's, per patch (0 where not measured)
  std::vector<Workspace> ws;
  std::vector<std::uint8_t> refitted, is_seed;
  std::vector<std::vector<Oriented_match>> seed_twins;
  std::vector<std::size_t> compared;
  double proposing_reach() const { return sp.seed_reach * sp.seed_spacing * lg.bin_width; }
};

/// One pass of stage 4b (Merge_pass).
inline Similar_samples_summary merge_pass(const Patch_set& patches, Super_resolved_surface& surface,
                                          const Kernel_parameters& kp, bool robust,
                                          const Similar_samples_parameters& sp, bool last_pass, bool gate, int threads,
                                          Progress& progress)
{
  return Merge_pass(patches, surface, kp, robust, sp, last_pass, gate, threads, progress).run();
}

/// Stage 4b: `sp.passes` passes of merge_pass(). `kp` is the kernel stage 4 used; the merge's fits leave
/// out its waves, and reweigh their samples (`robust`) in the last pass only. The first pass's twins are
/// found and registered on the fine fields of the own samples, whose errors the registration inherits
/// (registered samples are as accurate as the field they are registered onto, doc/algorithm.md); the
/// second searches and registers again on the merged fields: on a bumpy sphere of 4,000 points 10%
/// more accurate at 0.01% noise and 14% at 0.1%, a knurled torus 16% at 0.01% (doc/results.md, session
/// 23). With four twins' samples the waves' prior and the reweighting change the merged fields by under
/// 3% and take two thirds of the time: the two passes cost about what one pass with them did.
inline Similar_samples_summary merge_similar_samples(const Patch_set& patches, Super_resolved_surface& surface,
                                                     const Kernel_parameters& kp, bool robust,
                                                     const Similar_samples_parameters& sp, int threads,
                                                     Progress& progress)
{
  Kernel_parameters lean = kp;
  lean.waves = false;
  const int passes = std::max(1, sp.passes);
  const double start = progress.stage_start(), width = progress.stage_width();
  Similar_samples_summary summary;
  for(int pass = 0; pass < passes; ++pass)
  {
    progress.begin_stage(start + width * pass / passes, width / passes);
    const bool last = pass + 1 == passes;
    summary = merge_pass(patches, surface, lean, robust && last, sp, last, pass == 0, threads, progress);
    if(progress.cancelled() || summary.refused)
      break;
  }
  return summary;
}

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
