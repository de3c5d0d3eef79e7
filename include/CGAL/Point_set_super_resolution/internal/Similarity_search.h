// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Stage 3: similar patches (paper section 5).
//
// d_sim is the RMS height difference over the bins valid in both descriptors (infinite when they share
// fewer than half of the bins); w_sim = exp(-d_sim^2 / (2 r_sim^2)); a patch is similar when
// d_sim <= r_sim. Each descriptor is indexed in both frame orientations (as measured, and turned half a
// turn), so that one search finds both.
//
// The descriptors are projected onto their first 12 principal axes; a CGAL kd-tree splits on the first
// 3. An orthonormal projection never lengthens a distance, so a range search of radius
// r_sim sqrt(m_lr^2) in the tree, filtered by the 12 projected coordinates, holds every similar patch;
// where it would hold too many, the tree is walked in increasing projected distance instead, until that
// distance exceeds the largest one still of interest (the k-th best exact distance found so far).
// Candidates are re-ranked with the exact masked d_sim. (Exact for descriptors whose bins are all valid;
// invalid bins are filled with 0, the quadric.)
//
// The walk has a budget of visited descriptors (`walk_budget()`). Where the descriptors are alike in
// their first projected axes (a texture finer than the sampling makes them noise), an exact walk visits
// most of the index for every query, and the stage grows as the square of the input. Past the budget
// the walk stops with the best found so far, which are among the nearest in the projection; the query
// then says it was approximate.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SIMILARITY_SEARCH_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_SIMILARITY_SEARCH_H

#include <CGAL/Point_set_super_resolution/internal/Descriptor.h>

#include <CGAL/Euclidean_distance.h>
#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Orthogonal_incremental_neighbor_search.h>
#include <CGAL/Search_traits.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

/// Masked RMS distance between descriptors `a` and `b` (of `nb` bins); `flip_b` compares `a` with `b`
/// turned half a turn. Infinite when fewer than half of the bins are valid in both.
inline double similarity_distance(const float* a, const std::uint8_t* va, const float* b, const std::uint8_t* vb,
                                  int nb, bool flip_b)
{
  double s = 0;
  int common = 0;
  for(int k = 0; k < nb; ++k)
  {
    const int kb = flip_b ? nb - 1 - k : k;
    if(va[k] && vb[kb])
    {
      const double d = double(a[k]) - double(b[kb]);
      s += d * d;
      ++common;
    }
  }
  if(2 * common < nb || common == 0)
    return std::numeric_limits<double>::infinity();
  return std::sqrt(s / common);
}

inline double similarity_weight(double distance, double similarity_radius)
{
  return std::exp(-distance * distance / (2. * similarity_radius * similarity_radius));
}

/// A similar patch of a query patch, and how to lift its samples onto the query: a sample (u, v, h)
/// of `patch`, turned half a turn first when `flipped`, then rotated by `angle` in the (u, v) plane,
/// goes to (u' + du, v' + dv, h + dh).
struct Match
{
  std::uint32_t patch = 0;
  bool flipped = false;
  float distance = 0;
  float weight = 1;
  float angle = 0;
  float du = 0, dv = 0, dh = 0;
  /// height correction a u + b v + c u^2 + d u v + e v^2 at the lifted (u, v): the difference of the
  /// two patches' quadrics, which absorb different parts of the detail
  float quadric[5] = {0, 0, 0, 0, 0};

  float height_correction(float u, float v) const
  {
    return dh + quadric[0] * u + quadric[1] * v + quadric[2] * u * u + quadric[3] * u * v + quadric[4] * v * v;
  }

  /// where a sample (u, v) of the similar patch lands in the query's coordinates
  void lift(float u, float v, float& lu, float& lv) const
  {
    const float sign = flipped ? -1.f : 1.f;
    const float c = std::cos(angle), s = std::sin(angle);
    lu = sign * (c * u - s * v) + du;
    lv = sign * (s * u + c * v) + dv;
  }
};

/// The masked squared difference `sum (b(U - t) + c - a(U))^2` of register_descriptors() over the
/// low-resolution grid, with bilinear interpolation of `b` (read through `flip_b`), and its Gauss-Newton
/// system.
struct Descriptor_registration_cost
{
  const float *a, *b;
  const std::uint8_t *va, *vb;
  int side, nb;
  bool flip_b;

  double at(int i, int j, bool& ok) const
  {
    int k = i * side + j;
    if(flip_b)
      k = nb - 1 - k;
    ok = vb[k] != 0;
    return b[k];
  }
  /// the cost at the shift (tu, tv) in bin units and offset c, over the `used` bins where both are
  /// valid; adds the normal equations to JtJ and Jtr if given
  double operator()(double tu, double tv, double c, Eigen::Matrix3d* JtJ, Eigen::Vector3d* Jtr, int& used) const
  {
    double cost = 0;
    used = 0;
    for(int i = 0; i < side; ++i)
      for(int j = 0; j < side; ++j)
      {
        if(!va[i * side + j])
          continue;
        const double fi = i - tu, fj = j - tv; // b evaluated at U - t
        if(fi < 0 || fj < 0 || fi > side - 1 || fj > side - 1)
          continue;
        const int i0 = std::min(static_cast<int>(fi), side - 2), j0 = std::min(static_cast<int>(fj), side - 2);
        const double x = fi - i0, y = fj - j0;
        bool o00, o01, o10, o11;
        const double h00 = at(i0, j0, o00), h01 = at(i0, j0 + 1, o01), h10 = at(i0 + 1, j0, o10),
                     h11 = at(i0 + 1, j0 + 1, o11);
        if(!(o00 && o01 && o10 && o11))
          continue;
        const double hb = (1 - x) * (1 - y) * h00 + (1 - x) * y * h01 + x * (1 - y) * h10 + x * y * h11;
        const double gi = (1 - y) * (h10 - h00) + y * (h11 - h01); // d b / d fi
        const double gj = (1 - x) * (h01 - h00) + x * (h11 - h10);
        const double r = hb + c - a[i * side + j];
        cost += r * r;
        ++used;
        if(JtJ)
        {
          const Eigen::Vector3d J(-gi, -gj, 1.); // d fi / d tu = -1
          *JtJ += J * J.transpose();
          *Jtr += J * r;
        }
      }
    return cost;
  }
  /// the mean of a - b over the bins where both are valid: the best pure offset
  double mean_offset() const
  {
    double s = 0;
    int n = 0;
    for(int k = 0; k < nb; ++k)
    {
      const int kb = flip_b ? nb - 1 - k : k;
      if(va[k] && vb[kb])
      {
        s += double(a[k]) - double(b[kb]);
        ++n;
      }
    }
    return n ? s / n : 0;
  }
};

/// Registers descriptor `b` (of a similar patch, already in the query's orientation through `flip_b`)
/// onto `a`: the shift (du, dv) and height offset dh minimising the masked squared difference
/// `sum (b(U - t) + dh - a(U))^2` over the low-resolution grid, by damped Gauss-Newton with bilinear
/// interpolation of `b`; |t| stays within one bin. Keeps the identity shift if it does not help.
inline void register_descriptors(const float* a, const std::uint8_t* va, const float* b, const std::uint8_t* vb,
                                 const Grid_geometry& grid, bool flip_b, Match& m)
{
  const int nb = grid.size();
  const Descriptor_registration_cost evaluate{a, b, va, vb, grid.side, nb, flip_b};
  int used0;
  // start from the best pure offset
  const double c0 = evaluate.mean_offset();
  const double cost_offset = evaluate(0, 0, c0, nullptr, nullptr, used0);
  if(used0 < nb / 2)
    return;
  double tu = 0, tv = 0, c = c0, cost = cost_offset, lambda = 1e-3;
  for(int it = 0; it < 10; ++it)
  {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    int used;
    evaluate(tu, tv, c, &JtJ, &Jtr, used);
    Eigen::Matrix3d A = JtJ;
    A.diagonal() *= (1. + lambda);
    // a regulariser relative to the system itself: heights are in the data's units, whatever they are
    A.diagonal().array() += 1e-12 * JtJ.diagonal().maxCoeff() + 1e-300;
    const Eigen::Vector3d step = A.ldlt().solve(-Jtr);
    if(!step.allFinite())
      break;
    const double ntu = std::max(-1., std::min(1., tu + step[0]));
    const double ntv = std::max(-1., std::min(1., tv + step[1]));
    const double nc = c + step[2];
    int nused;
    const double ncost = evaluate(ntu, ntv, nc, nullptr, nullptr, nused);
    // compare mean costs: a shift may move bins out of the overlap
    if(nused >= nb / 2 && ncost / nused < cost / std::max(used, 1))
    {
      tu = ntu;
      tv = ntv;
      c = nc;
      cost = ncost;
      lambda *= 0.3;
      if(step.head<2>().norm() < 1e-3)
        break;
    }
    else
      lambda *= 10.;
  }
  m.du = static_cast<float>(tu * grid.bin_width);
  m.dv = static_cast<float>(tv * grid.bin_width);
  m.dh = static_cast<float>(c);
}

/// The descriptor search structure over one or several patch sets (several scans).
class Descriptor_index
{
public:
  /// descriptors are projected onto their first `reduced_dimension` principal axes; the kd-tree splits
  /// on the first `tree_dimension` of them only (a kd-tree of 30,000 points in 12 dimensions splits each
  /// axis about once and visits most of its cells), and the others filter what it finds
  static constexpr int reduced_dimension = 12;
  static constexpr int tree_dimension = 3;
  struct Entry
  {
    std::array<double, reduced_dimension> c;
    std::uint32_t set, patch;
    bool flipped; ///< the descriptor turned half a turn (both orientations are indexed)
  };
  struct Coordinates
  {
    typedef const double* result_type;
    const double* operator()(const Entry& e) const { return e.c.data(); }
    const double* operator()(const Entry& e, int) const { return e.c.data() + tree_dimension; }
  };
  typedef CGAL::Search_traits<double, Entry, const double*, Coordinates, CGAL::Dimension_tag<tree_dimension>> Traits;
  typedef CGAL::Kd_tree<Traits> Tree;
  typedef CGAL::Orthogonal_incremental_neighbor_search<Traits> Incremental_search;
  typedef CGAL::Fuzzy_sphere<Traits> Sphere;
  struct Too_many_candidates
  {};
  /// squared distance between the projections of two descriptors, or more than `bound` (stops early)
  static double projected_squared_distance(const Entry& a, const Entry& b, double bound)
  {
    double d = 0;
    for(int k = 0; k < reduced_dimension && d <= bound; ++k)
    {
      const double t = a.c[k] - b.c[k];
      d += t * t;
    }
    return d;
  }
  /// output iterator of a range search: keeps the entries within `bound` of `query` in all the projected
  /// coordinates, and gives up past `limit` of them
  struct Collector
  {
    std::vector<const Entry*>* out;
    std::size_t limit;
    const Entry* query;
    double bound; // squared
    Collector& operator*() { return *this; }
    Collector& operator++() { return *this; }
    Collector operator++(int) { return *this; }
    Collector& operator=(const Entry& e)
    {
      if(projected_squared_distance(e, *query, bound) > bound)
        return *this;
      out->push_back(&e);
      if(out->size() > limit)
        throw Too_many_candidates();
      return *this;
    }
  };

  /// Indexes the valid patches of `sets` (all with the same grid).
  explicit Descriptor_index(const std::vector<const Patch_set*>& sets) : m_sets(sets)
  {
    const int nb = sets.front()->lr_grid.size();
    m_nb = nb;
    compute_basis();
    std::vector<Entry> entries;
    for(std::uint32_t s = 0; s < sets.size(); ++s)
      for(std::uint32_t i = 0; i < sets[s]->size(); ++i)
        if(sets[s]->patch_valid[i])
          for(int o = 0; o < 2; ++o)
          {
            Entry e;
            project(sets[s]->descriptor(i), sets[s]->descriptor_valid(i), o == 1, e.c);
            e.set = s;
            e.patch = i;
            e.flipped = o == 1;
            entries.push_back(e);
          }
    m_tree.reset(new Tree(entries.begin(), entries.end()));
    m_tree->build();
  }

  /// the number of descriptors indexed (each in two orientations)
  std::size_t size() const { return m_tree->size() / 2; }

  /// How many descriptors a search that asks for `k` of them within a finite radius (or the k nearest)
  /// walks at most: beyond it the result is approximate. With a finite radius it is also the count past
  /// which a range search gives up for the walk.
  static std::size_t walk_budget(std::size_t k, bool finite_radius)
  {
    const std::size_t limit = 512 * k + 2048;
    return finite_radius ? limit : 8 * limit;
  }

  /// The similar patches of patch `i` of set `query_set` with d_sim <= `radius`, at most `k` of them,
  /// best first, the query itself excluded. Pass `radius` = infinity for the k nearest. Returns false
  /// when the search reached its budget (`walk_budget()`) and the result is approximate.
  bool query(std::uint32_t query_set, std::uint32_t i, double radius, std::size_t k, std::vector<Match>& out,
             std::vector<std::uint32_t>* out_sets = nullptr) const
  {
    const Patch_set& qs = *m_sets[query_set];
    return query_descriptor(qs.descriptor(i), qs.descriptor_valid(i), radius, k, query_set, i, out, out_sets);
  }

  /// The same for any descriptor `a` (with validity `va`) on the same grid, excluding patch
  /// `exclude_patch` of set `exclude_set` (pass an out-of-range set to exclude nothing).
  bool query_descriptor(const float* a, const std::uint8_t* va, double radius, std::size_t k, std::uint32_t exclude_set,
                        std::uint32_t exclude_patch, std::vector<Match>& out,
                        std::vector<std::uint32_t>* out_sets = nullptr) const
  {
    out.clear();
    if(out_sets)
      out_sets->clear();
    if(k == 0 || size() == 0)
      return true;
    Candidates best{*this, a, va, exclude_set, exclude_patch, k, {}};
    // one search finds both orientations of the similar patches
    Entry q;
    project(a, va, false, q.c);
    bool exact = true;
    if(!std::isfinite(radius) || !range_search(q, radius, best))
      exact = incremental_search(q, radius, best);
    // a patch found in both orientations keeps the better one
    for(const Candidate& c : best.list)
    {
      bool seen = false;
      for(std::size_t t = 0; t < out.size(); ++t)
        if(out[t].patch == c.patch && (!out_sets || (*out_sets)[t] == c.set))
          seen = true;
      if(seen)
        continue;
      Match m;
      m.patch = c.patch;
      m.flipped = c.flipped;
      m.distance = static_cast<float>(c.d);
      out.push_back(m);
      if(out_sets)
        out_sets->push_back(c.set);
    }
    return exact;
  }

private:
  struct Candidate
  {
    double d;
    std::uint32_t set, patch;
    bool flipped;
  };
  /// the best `k` similar patches of descriptor `a` found so far, sorted, the excluded patch left out
  struct Candidates
  {
    const Descriptor_index& index;
    const float* a;
    const std::uint8_t* va;
    std::uint32_t exclude_set, exclude_patch;
    std::size_t k;
    std::vector<Candidate> list;

    void consider(const Entry& e, double worst)
    {
      if(e.set == exclude_set && e.patch == exclude_patch)
        return;
      const Patch_set& ps = *index.m_sets[e.set];
      const double d =
          similarity_distance(a, va, ps.descriptor(e.patch), ps.descriptor_valid(e.patch), index.m_nb, e.flipped);
      if(!(d <= worst))
        return;
      Candidate c{d, e.set, e.patch, e.flipped};
      auto pos = std::upper_bound(list.begin(), list.end(), c, [](const Candidate& x, const Candidate& y) {
        return x.d < y.d || (x.d == y.d && (x.set < y.set || (x.set == y.set && x.patch < y.patch)));
      });
      list.insert(pos, c);
      if(list.size() > k)
        list.pop_back();
    }
  };

  /// Range search: every descriptor within `radius` (all bins valid) is within radius sqrt(nb) in the
  /// projection. Gives up past a bound (returns false) for the incremental walk.
  bool range_search(const Entry& q, double radius, Candidates& best) const
  {
    std::vector<const Entry*> found;
    const std::size_t limit = walk_budget(best.k, true);
    try
    {
      const double R = radius * std::sqrt(double(m_nb)) * (1. + 1e-9);
      Sphere sphere(q, R);
      m_tree->search(Collector{&found, limit, &q, R * R}, sphere);
      for(const Entry* e : found)
        best.consider(*e, radius);
      return true;
    }
    catch(const Too_many_candidates&)
    {}
    return false;
  }

  /// The incremental walk from the nearest in the projection, within its budget (`walk_budget()`);
  /// false if the budget ended it (the result is then approximate).
  bool incremental_search(const Entry& q, double radius, Candidates& best) const
  {
    Incremental_search search(*m_tree, q);
    const std::size_t budget = walk_budget(best.k, std::isfinite(radius));
    std::size_t visited = 0;
    for(auto it = search.begin(); it != search.end(); ++it)
    {
      if(++visited > budget)
        return false;
      const double lower = std::sqrt(std::max(0., it->second) / m_nb);
      const double worst = best.list.size() < best.k ? radius : std::min(radius, best.list.back().d);
      if(lower > worst)
        break;
      // the other projected coordinates give a tighter lower bound
      const double bound = std::isfinite(worst) ? worst * worst * m_nb * (1. + 1e-9) : worst;
      if(projected_squared_distance(it->first, q, bound) > bound)
        continue;
      best.consider(it->first, worst);
    }
    return true;
  }

private:
  void fill(const float* h, const std::uint8_t* v, bool flipped, Eigen::VectorXd& x) const
  {
    x.resize(m_nb);
    for(int k = 0; k < m_nb; ++k)
    {
      const int kk = flipped ? m_nb - 1 - k : k;
      x[k] = v[kk] ? double(h[kk]) : 0.;
    }
  }
  void project(const float* h, const std::uint8_t* v, bool flipped, std::array<double, reduced_dimension>& c) const
  {
    Eigen::VectorXd x;
    fill(h, v, flipped, x);
    x -= m_mean;
    for(int d = 0; d < reduced_dimension; ++d)
      c[d] = d < m_basis.cols() ? m_basis.col(d).dot(x) : 0.;
  }
  void compute_basis()
  {
    m_mean = Eigen::VectorXd::Zero(m_nb);
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(m_nb, m_nb);
    std::size_t count = 0;
    // at most about 20000 descriptors, evenly strided, in both orientations (the queries use both)
    std::size_t total = 0;
    for(const Patch_set* s : m_sets)
      total += s->size();
    const std::size_t stride = std::max<std::size_t>(1, total / 20000);
    std::size_t g = 0;
    Eigen::VectorXd x;
    std::vector<Eigen::VectorXd> xs;
    for(const Patch_set* s : m_sets)
      for(std::size_t i = 0; i < s->size(); ++i, ++g)
        if(g % stride == 0 && s->patch_valid[i])
          for(int o = 0; o < 2; ++o)
          {
            fill(s->descriptor(i), s->descriptor_valid(i), o == 1, x);
            xs.push_back(x);
            m_mean += x;
            ++count;
          }
    if(count == 0)
    {
      m_basis = Eigen::MatrixXd::Identity(m_nb, std::min(m_nb, reduced_dimension));
      return;
    }
    m_mean /= double(count);
    for(const Eigen::VectorXd& y : xs)
    {
      const Eigen::VectorXd c = y - m_mean;
      cov.noalias() += c * c.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
    const int dims = std::min(m_nb, reduced_dimension);
    m_basis.resize(m_nb, dims);
    for(int d = 0; d < dims; ++d)
      m_basis.col(d) = es.eigenvectors().col(m_nb - 1 - d); // largest variance first
  }

  std::vector<const Patch_set*> m_sets;
  int m_nb = 0;
  Eigen::VectorXd m_mean;
  Eigen::MatrixXd m_basis;
  std::unique_ptr<Tree> m_tree;
};

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
