// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/qsr.h"

#include <CGAL/super_resolve_point_set.h>

namespace psr {

double orientation_conflict_fraction(const Oriented_points& points)
{
  namespace PSRI = CGAL::Point_set_super_resolution::internal;
  std::vector<PSRI::Vec3> p, n;
  for(const Oriented_point& q : points)
    if(q.p.allFinite() && q.n.allFinite() && q.n.norm() > 0)
    {
      p.push_back(q.p);
      n.push_back(q.n.normalized());
    }
  if(p.size() < 8)
    return 0.;
  const PSRI::Point_index index(p);
  return PSRI::orientation_conflict_fraction(p, n, index, PSRI::available_threads());
}

Oriented_points super_resolve(const Oriented_points& input, const Qsr_options& o, Report* report)
{
  namespace PSRI = CGAL::Point_set_super_resolution::internal;
  std::vector<PSRI::Vec3> pts, nrm, out_p, out_n;
  pts.reserve(input.size());
  nrm.reserve(input.size());
  for(const Oriented_point& p : input)
  {
    pts.push_back(p.p);
    nrm.push_back(p.n);
  }
  // the same entry point as CGAL::super_resolve_point_set(), where 0 selects the automatic value
  PSRI::Settings s;
  s.patch_radius = o.patch_radius;
  s.similarity_radius = o.similarity_radius;
  s.lr_side = static_cast<int>(o.lr_bins);
  s.sr_side = static_cast<int>(o.sr_bins);
  s.max_similar = o.max_similar;
  s.output_count = o.output_size;
  s.robust = o.robust;
  s.registration = o.registration;
  s.kernel_heights = o.kernel_heights;
  s.anisotropic_kernel = o.anisotropic_kernel;
  s.wave_kernel = o.wave_kernel;
  s.base_frames = o.base_frames;
  s.similar_prior = o.similar_prior;
  s.merge_similar_samples = o.merge_similar_samples;
  s.threads = o.threads;
  s.observer = o.observer;
  Report local;
  Report& r = report ? *report : local;
  Oriented_points result;
  if(!PSRI::super_resolve(pts, nrm, s, o.callback, r, out_p, out_n))
    return result;
  result.reserve(out_p.size());
  for(std::size_t i = 0; i < out_p.size(); ++i)
    result.push_back(Oriented_point{out_p[i], out_n[i]});
  return result;
}

} // namespace psr
