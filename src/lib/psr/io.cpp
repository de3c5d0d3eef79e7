// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/io.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_off_points.h>
#include <CGAL/IO/read_ply_points.h>
#include <CGAL/IO/write_ply_points.h>
#include <CGAL/property_map.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace psr {

namespace {
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;

/// CGAL's readers report errors on std::cerr; the tool reports them itself, in one line
struct Silence_cerr
{
  std::ostringstream sink;
  std::streambuf* old;
  Silence_cerr() : old(std::cerr.rdbuf(sink.rdbuf())) {}
  ~Silence_cerr() { std::cerr.rdbuf(old); }
};
typedef std::pair<K::Point_3, K::Vector_3> PN;

bool has_ply_normals(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::string line;
  bool nx = false;
  int lines = 0;
  while(std::getline(in, line) && lines++ < 1000)
  {
    std::istringstream ls(line);
    std::string w, type, name;
    ls >> w;
    if(w == "end_header")
      break;
    if(w == "property" && (ls >> type >> name) && name == "nx")
      nx = true;
  }
  return nx;
}

Read_result read_xyz(const std::string& path)
{
  std::ifstream in(path);
  if(!in)
    throw File_error("cannot open '" + path + "'");
  Read_result r;
  std::string line;
  std::size_t with_normals = 0;
  while(std::getline(in, line))
  {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if(first == std::string::npos || line[first] == '#')
      continue;
    // strtod, unlike operator>>, reads "nan" and "inf": such points reach the library, which drops them
    double v[6];
    int c = 0;
    const char* cur = line.c_str();
    bool extra = false;
    while(true)
    {
      char* end = nullptr;
      const double x = std::strtod(cur, &end);
      if(end == cur)
        break;
      if(c == 6)
      {
        extra = true;
        break;
      }
      v[c++] = x;
      cur = end;
    }
    const bool trailing = !extra && std::string(cur).find_first_not_of(" \t\r") != std::string::npos;
    if((c != 3 && c != 6) || extra || trailing)
    {
      ++r.skipped_lines;
      continue;
    }
    Oriented_point p{Vec3(v[0], v[1], v[2]), c == 6 ? Vec3(v[3], v[4], v[5]) : Vec3::Zero()};
    if(c == 6)
      ++with_normals;
    r.points.push_back(p);
  }
  if(in.bad())
    throw File_error("error while reading '" + path + "'");
  r.has_normals = with_normals > 0 && with_normals == r.points.size();
  return r;
}
} // namespace

std::string extension(const std::string& path)
{
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if(dot == std::string::npos || (slash != std::string::npos && dot < slash))
    return "";
  std::string e = path.substr(dot);
  for(char& ch : e)
    ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

Read_result read_point_set(const std::string& path)
{
  struct stat st;
  if(::stat(path.c_str(), &st) != 0)
    throw File_error("cannot read '" + path + "': " + std::strerror(errno));
  if(S_ISDIR(st.st_mode))
    throw File_error("cannot read '" + path + "': it is a directory");
  const std::string ext = extension(path);
  if(ext == ".xyz" || ext == ".pwn" || ext == ".txt")
    return read_xyz(path);
  Read_result r;
  std::vector<PN> v;
  bool ok = false;
  std::ifstream in(path, std::ios::binary);
  if(!in)
    throw File_error("cannot open '" + path + "'");
  Silence_cerr silence;
  if(ext == ".ply")
  {
    r.has_normals = has_ply_normals(path);
    if(r.has_normals)
      ok = CGAL::IO::read_PLY(in, std::back_inserter(v),
                              CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
                                  .normal_map(CGAL::Second_of_pair_property_map<PN>()));
    else
    {
      std::vector<K::Point_3> p;
      ok = CGAL::IO::read_PLY(in, std::back_inserter(p));
      for(const K::Point_3& q : p)
        v.emplace_back(q, CGAL::NULL_VECTOR);
    }
  }
  else if(ext == ".off")
  {
    std::vector<K::Point_3> p;
    ok = CGAL::IO::read_OFF(in, std::back_inserter(p));
    for(const K::Point_3& q : p)
      v.emplace_back(q, CGAL::NULL_VECTOR);
  }
  else
    throw File_error("cannot read '" + path + "': unknown format '" + ext + "' (expected .xyz, .ply or .off)");
  if(!ok)
    throw File_error("cannot read '" + path + "': not a valid " + ext.substr(1) + " point set");
  std::size_t nonzero = 0;
  for(const PN& p : v)
  {
    const Vec3 n(p.second.x(), p.second.y(), p.second.z());
    nonzero += n.squaredNorm() > 0;
    r.points.push_back(Oriented_point{Vec3(p.first.x(), p.first.y(), p.first.z()), n});
  }
  r.has_normals = r.has_normals && nonzero > 0;
  return r;
}

std::string temporary_path(const std::string& path)
{
  // in the same folder, so that the rename is atomic
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  return dir + "." + base + ".tmp" + std::to_string(::getpid());
}

void write_point_set(const std::string& path, const Oriented_points& points)
{
  const std::string ext = extension(path);
  if(ext != ".xyz" && ext != ".ply")
    throw File_error("cannot write '" + path + "': unknown format '" + ext + "' (expected .xyz or .ply)");
  const std::string tmp = temporary_path(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if(!out)
      throw File_error("cannot write '" + path + "': " + std::strerror(errno));
    bool ok = true;
    if(ext == ".xyz")
    {
      out << std::setprecision(17); // round-trip exact, also far from the origin
      for(const Oriented_point& p : points)
        out << p.p.x() << ' ' << p.p.y() << ' ' << p.p.z() << ' ' << p.n.x() << ' ' << p.n.y() << ' ' << p.n.z()
            << '\n';
    }
    else
    {
      std::vector<PN> v;
      v.reserve(points.size());
      for(const Oriented_point& p : points)
        v.emplace_back(K::Point_3(p.p.x(), p.p.y(), p.p.z()), K::Vector_3(p.n.x(), p.n.y(), p.n.z()));
      CGAL::IO::set_binary_mode(out);
      ok = CGAL::IO::write_PLY(out, v,
                               CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
                                   .normal_map(CGAL::Second_of_pair_property_map<PN>())
                                   .stream_precision(17));
    }
    out.flush();
    if(!ok || !out)
    {
      out.close();
      std::remove(tmp.c_str());
      throw File_error("cannot write '" + path + "': write failed (disk full?)");
    }
  }
  if(std::rename(tmp.c_str(), path.c_str()) != 0)
  {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw File_error("cannot write '" + path + "': " + why);
  }
}

} // namespace psr
