// Super-resolves a point set with oriented normals read from an .xyz file (x y z nx ny nz).
//
//   super_resolve_example input.xyz output.xyz

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_points.h>
#include <CGAL/IO/write_points.h>
#include <CGAL/property_map.h>
#include <CGAL/super_resolve_point_set.h>

#include <iostream>
#include <utility>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel Kernel;
typedef Kernel::Point_3 Point;
typedef Kernel::Vector_3 Vector;
typedef std::pair<Point, Vector> Point_with_normal;

int main(int argc, char** argv)
{
  if(argc != 3)
  {
    std::cerr << "usage: " << argv[0] << " input.xyz output.xyz\n";
    return 1;
  }
  std::vector<Point_with_normal> points;
  if(!CGAL::IO::read_points(argv[1], std::back_inserter(points),
                            CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                                .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>())))
  {
    std::cerr << "cannot read " << argv[1] << "\n";
    return 1;
  }

  // Every parameter has a default derived from the data; the package's parameters come first in the
  // chain, CGAL's (maps, callback, output size) after them.
  namespace PSR = CGAL::Point_set_super_resolution;
  PSR::Super_resolution_report report;
  std::vector<Point_with_normal> output;
  try
  {
    CGAL::super_resolve_point_set<CGAL::Parallel_tag>(
        points, std::back_inserter(output),
        PSR::parameters::report(&report)
            .point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
            .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>()));
  }
  catch(const PSR::Super_resolution_error& e)
  {
    std::cerr << e.what() << "\n";
    return 1;
  }
  std::cout << points.size() << " points -> " << output.size() << " points (patch radius " << report.patch_radius
            << ", " << report.number_of_low_resolution_bins << "^2 -> " << report.number_of_super_resolution_bins
            << "^2 bins)\n";
  if(!CGAL::IO::write_points(argv[2], output,
                             CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                                 .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>())
                                 .stream_precision(17)))
  {
    std::cerr << "cannot write " << argv[2] << "\n";
    return 1;
  }
  return 0;
}
