// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A CGAL kd-tree over 3D points addressed by index, for radius and k-nearest queries.

#ifndef CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_POINT_INDEX_H
#define CGAL_POINT_SET_SUPER_RESOLUTION_INTERNAL_POINT_INDEX_H

#include <CGAL/Point_set_super_resolution/internal/Types.h>

#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>

#include <boost/iterator/counting_iterator.hpp>

#include <algorithm>
#include <cstdint>
#include <iterator>
#include <memory>
#include <vector>

/// \cond SKIP_IN_MANUAL
namespace CGAL {
namespace Point_set_super_resolution {
namespace internal {

class Point_index
{
public:
  typedef Local_kernel::Point_3 Point_3;
  struct Index_map
  {
    typedef std::uint32_t key_type;
    typedef Point_3 value_type;
    typedef const Point_3& reference;
    typedef boost::readable_property_map_tag category;
    const std::vector<Point_3>* points = nullptr;
    friend reference get(const Index_map& m, key_type i) { return (*m.points)[i]; }
  };
  typedef CGAL::Search_traits_3<Local_kernel> Base_traits;
  typedef CGAL::Search_traits_adapter<std::uint32_t, Index_map, Base_traits> Traits;
  typedef CGAL::Sliding_midpoint<Traits> Splitter;
  typedef CGAL::Kd_tree<Traits, Splitter, CGAL::Tag_true, CGAL::Tag_true> Tree;
  typedef CGAL::Fuzzy_sphere<Traits> Sphere;
  typedef CGAL::Distance_adapter<std::uint32_t, Index_map, CGAL::Euclidean_distance<Base_traits>> Distance;
  typedef CGAL::Orthogonal_k_neighbor_search<Traits, Distance, Splitter, Tree> Knn;

  Point_index() = default;
  Point_index(const Point_index&) = delete;
  Point_index& operator=(const Point_index&) = delete;

  explicit Point_index(const std::vector<Vec3>& points) { reset(points); }

  void reset(const std::vector<Vec3>& points)
  {
    m_points.clear();
    m_points.reserve(points.size());
    for(const Vec3& p : points)
      m_points.emplace_back(p.x(), p.y(), p.z());
    m_map.points = &m_points;
    m_tree.reset(new Tree(boost::counting_iterator<std::uint32_t>(0),
                          boost::counting_iterator<std::uint32_t>(static_cast<std::uint32_t>(m_points.size())),
                          Splitter(), Traits(m_map)));
    m_tree->build(); // build now: a lazily built tree is not safe to query from several threads
  }

  std::size_t size() const { return m_points.size(); }

  /// indices of the points within `radius` of `q`, sorted by increasing distance
  void radius_query(const Vec3& q, double radius, std::vector<std::uint32_t>& out) const
  {
    out.clear();
    if(m_points.empty())
      return;
    Sphere s(Point_3(q.x(), q.y(), q.z()), radius, 0., Traits(m_map));
    m_tree->search(std::back_inserter(out), s);
    std::vector<std::pair<double, std::uint32_t>> tmp;
    tmp.reserve(out.size());
    for(std::uint32_t i : out)
    {
      const Point_3& p = m_points[i];
      tmp.emplace_back(CGAL::squared_distance(p, Point_3(q.x(), q.y(), q.z())), i);
    }
    std::sort(tmp.begin(), tmp.end());
    for(std::size_t k = 0; k < tmp.size(); ++k)
      out[k] = tmp[k].second;
  }

  /// the `k` nearest points of `q` (index, squared distance), nearest first
  void knn_query(const Vec3& q, unsigned int k, std::vector<std::pair<std::uint32_t, double>>& out) const
  {
    out.clear();
    if(m_points.empty() || k == 0)
      return;
    Distance d(m_map);
    Knn search(*m_tree, Point_3(q.x(), q.y(), q.z()), k, 0., true, d);
    for(auto it = search.begin(); it != search.end(); ++it)
      out.emplace_back(it->first, it->second);
  }

private:
  std::vector<Point_3> m_points;
  Index_map m_map;
  std::unique_ptr<Tree> m_tree;
};

} // namespace internal
} // namespace Point_set_super_resolution
} // namespace CGAL
/// \endcond

#endif
