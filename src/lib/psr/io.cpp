// Copyright (c) 2026 The Point_set_super_resolution authors.
// SPDX-License-Identifier: GPL-3.0-or-later

#include "psr/io.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_points.h> // the OFF, PLY and XYZ point readers, in CGAL 5.5 and 6
#include <CGAL/IO/write_ply_points.h>
#include <CGAL/property_map.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <fstream>
#include <functional>
#include <iomanip>
#include <sstream>
#include <vector>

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

/// Whether any point's normal is non-zero (or not finite: the library drops those, the file had them).
bool any_normal(const Oriented_points& points)
{
  for(const Oriented_point& p : points)
    if(p.n.squaredNorm() > 0 || !p.n.allFinite())
      return true;
  return false;
}

/// The count of the whitespace-separated tokens of `line`, -1 when one is not a number.
long long ascii_numbers(const std::string& line)
{
  std::istringstream ls(line);
  std::string token;
  long long c = 0;
  while(ls >> token)
  {
    char* end = nullptr;
    std::strtod(token.c_str(), &end);
    if(end == token.c_str() || *end != '\0')
      return -1;
    ++c;
  }
  return c;
}

namespace {

/// A PLY header as vertex_only_ply() reads it.
struct Ply_header
{
  struct Element
  {
    std::string name;
    double count = 0, bytes = 0, properties = 0; // bytes: of one item in binary (the least, with lists)
    bool lists = false;
    std::vector<std::string> lines; // its header lines
  };
  std::vector<Element> elements;
  std::string format_line;
  bool binary = false, normals = false;
  int coordinates = 0;         ///< bits 1, 2, 4: x, y, z seen in the vertex element
  std::size_t vertex = 0;      ///< the vertex element's index
  std::size_t line_number = 1; ///< of the last line read
};

/// The size in bytes of a PLY scalar type (0 if unknown).
int ply_type_size(const std::string& t)
{
  static const std::vector<std::pair<std::string, int>> types{
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  for(const auto& x : types)
    if(x.first == t)
      return x.second;
  return 0;
}

/// One 'property' line of a PLY header (after its keyword, in `ls`) added to the last element.
void read_ply_property(std::istringstream& ls, const std::string& line, Ply_header& h,
                       const std::function<File_error(const std::string&)>& bad)
{
  if(h.elements.empty())
    throw bad("PLY property before any element");
  Ply_header::Element& e = h.elements.back();
  const bool vertex = e.name == "vertex";
  e.properties += 1;
  std::string type, name;
  ls >> type;
  if(type == "list")
  {
    std::string count_type, item_type;
    ls >> count_type >> item_type >> name;
    if(ply_type_size(count_type) == 0 || ply_type_size(item_type) == 0 || name.empty())
      throw bad("malformed PLY property line '" + line + "'");
    if(vertex)
      throw bad("PLY list property in the vertex element is not supported");
    e.bytes += ply_type_size(count_type);
    e.lists = true;
    e.lines.push_back("property list " + count_type + " " + item_type + " " + name);
    return;
  }
  ls >> name;
  if(ply_type_size(type) == 0 || name.empty())
    throw bad("malformed PLY property line '" + line + "'");
  if(vertex && (name == "x" || name == "y" || name == "z" || name == "nx" || name == "ny" || name == "nz"))
  {
    // CGAL's reader reads these as float or double only
    if(type != "float" && type != "float32" && type != "double" && type != "float64")
      throw bad("PLY vertex property '" + name + "' of type " + type + " (expected float or double)");
    h.coordinates |= name == "x" ? 1 : name == "y" ? 2 : name == "z" ? 4 : 0;
    h.normals = h.normals || name == "nx";
  }
  e.bytes += ply_type_size(type);
  e.lines.push_back("property " + type + " " + name);
}

/// The header of a PLY file after its 'ply' line, up to 'end_header', checked.
Ply_header read_ply_header(std::istream& in, const std::function<File_error(const std::string&)>& bad)
{
  Ply_header h;
  bool end = false;
  std::string line;
  for(int lines = 0; std::getline(in, line); ++lines)
  {
    ++h.line_number;
    if(lines > 10000)
      throw bad("PLY header too long");
    if(!line.empty() && line.back() == '\r')
      line.pop_back();
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if(w == "end_header")
    {
      end = true;
      break;
    }
    if(w.empty() || w == "comment" || w == "obj_info")
      continue;
    if(w == "format")
    {
      std::string f, version;
      ls >> f >> version;
      if(f != "ascii" && f != "binary_little_endian" && f != "binary_big_endian")
        throw bad("unknown PLY format '" + f + "'");
      if(version != "1.0")
        throw bad("unknown PLY version '" + version + "'");
      h.binary = f != "ascii";
      h.format_line = "format " + f + " 1.0";
    }
    else if(w == "element")
    {
      std::string name, count;
      ls >> name >> count;
      if(name.empty() || count.empty() || count.find_first_not_of("0123456789") != std::string::npos ||
         count.size() > 12)
        throw bad("malformed PLY element line '" + line + "'");
      for(const Ply_header::Element& e : h.elements)
        if(e.name == name)
          throw bad("two PLY elements named '" + name + "'");
      h.elements.emplace_back();
      h.elements.back().name = name;
      h.elements.back().count = std::stod(count);
      h.elements.back().lines.push_back("element " + name + " " + count);
    }
    else if(w == "property")
      read_ply_property(ls, line, h, bad);
    else
      throw bad("unknown PLY header line '" + line + "'");
  }
  if(h.format_line.empty() || !end)
    throw bad("incomplete PLY header");
  h.vertex = h.elements.size();
  for(std::size_t k = 0; k < h.elements.size(); ++k)
    if(h.elements[k].name == "vertex")
      h.vertex = k;
  if(h.vertex == h.elements.size())
    throw bad("no vertex element in the PLY header");
  if(h.coordinates != 7)
    throw bad("the PLY vertex element has not got the properties x, y and z");
  return h;
}

/// The lines of an ascii PLY element `k` read (and appended to `out` if it is the vertex element, each
/// checked to hold one number per property).
void copy_ascii_ply_element(std::istream& in, Ply_header& h, std::size_t k, std::string& out,
                            const std::function<File_error(const std::string&)>& bad)
{
  const Ply_header::Element& e = h.elements[k];
  const auto count = static_cast<std::size_t>(e.count);
  std::string line;
  std::size_t items = 0;
  while(items < count && std::getline(in, line))
  {
    ++h.line_number;
    if(line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    ++items;
    if(k == h.vertex)
    {
      // each vertex line holds exactly one number per property: a line with one more or one fewer
      // would shift every later vertex in CGAL's reader
      const long long numbers = ascii_numbers(line);
      if(numbers < 0)
        throw bad("line " + std::to_string(h.line_number) + " holds a vertex value that is not a number");
      if(numbers != static_cast<long long>(e.properties))
        throw bad("line " + std::to_string(h.line_number) + " holds " + std::to_string(numbers) +
                  " numbers where the header's vertex element has " +
                  std::to_string(static_cast<long long>(e.properties)) + " properties");
      out += line + "\n";
    }
  }
  if(items < count)
    throw bad("truncated PLY file (" + std::to_string(items) + " of " + std::to_string(count) + " " + e.name +
              " lines)");
}

/// After a last vertex element, the file ends: more data means the header announces too few vertices.
void check_nothing_after_ply_vertices(std::istream& in, Ply_header& h, std::streamoff file_size,
                                      const std::function<File_error(const std::string&)>& bad)
{
  if(h.vertex + 1 != h.elements.size())
    return;
  const auto count = static_cast<std::size_t>(h.elements[h.vertex].count);
  if(h.binary)
  {
    const std::streamoff at = in.tellg();
    if(at >= 0 && file_size > at && double(file_size - at) >= h.elements[h.vertex].bytes)
      throw bad("the file holds " + std::to_string(static_cast<long long>(file_size - at)) + " bytes after the " +
                std::to_string(count) + " vertices its header announces");
    return;
  }
  std::string line;
  while(std::getline(in, line))
  {
    ++h.line_number;
    if(line.find_first_not_of(" \t\r") != std::string::npos)
      throw bad("line " + std::to_string(h.line_number) + " holds data after the " + std::to_string(count) +
                " vertices the header announces");
  }
}

} // namespace

/// The vertex element of a PLY file, checked and copied alone (header and data) for CGAL's reader.
/// CGAL 5.5's reader has undefined behaviour on some malformed headers (a property before any element,
/// integer coordinates), and parses every element: a face list announcing 2^32 entries makes it
/// allocate gigabytes. Here the header is checked, the elements before the vertices are skipped, those
/// after them are never read, and a file too short for what its header announces is refused.
/// Sets `normals` when the vertices have nx; throws File_error.
std::string vertex_only_ply(std::istream& in, const std::string& path, bool& normals)
{
  const std::function<File_error(const std::string&)> bad = [&](const std::string& why) {
    return File_error("cannot read '" + path + "': " + why);
  };
  in.seekg(0, std::ios::end);
  const std::streamoff file_size = in.tellg();
  in.seekg(0);
  std::string line;
  normals = false;
  if(!std::getline(in, line) || (line != "ply" && line != "ply\r"))
    throw bad("not a PLY file (no 'ply' line)");
  Ply_header h = read_ply_header(in, bad);
  normals = h.normals;
  const std::size_t vertex = h.vertex;
  // each item takes its bytes in binary, and at least two characters per property in ascii
  const double left = double(file_size - in.tellg());
  double least = 0;
  for(std::size_t k = 0; k <= vertex; ++k)
  {
    const Ply_header::Element& e = h.elements[k];
    if(e.count > 0 && e.properties == 0)
      throw bad("a PLY element of " + std::to_string(static_cast<long long>(e.count)) + " items has no property");
    least += e.count * (h.binary ? e.bytes : 2. * e.properties);
  }
  if(file_size >= 0 && least > left)
    throw bad("truncated PLY file (its header announces " + std::to_string(static_cast<long long>(least)) +
              " bytes or more of data before the end of the vertices, " + std::to_string(static_cast<long long>(left)) +
              " follow)");
  std::string out = "ply\n" + h.format_line + "\n";
  for(const std::string& l : h.elements[vertex].lines)
    out += l + "\n";
  out += "end_header\n";
  // skip the elements before the vertices, copy the vertices
  for(std::size_t k = 0; k <= vertex; ++k)
  {
    const Ply_header::Element& e = h.elements[k];
    if(!h.binary)
    {
      copy_ascii_ply_element(in, h, k, out, bad);
      continue;
    }
    if(e.lists)
      throw bad("a PLY element with lists before the vertex element is not supported in binary files");
    const std::size_t bytes = static_cast<std::size_t>(e.count) * static_cast<std::size_t>(e.bytes);
    if(k < vertex)
      in.seekg(static_cast<std::streamoff>(bytes), std::ios::cur);
    else
    {
      const std::size_t at = out.size();
      out.resize(at + bytes);
      in.read(&out[at], static_cast<std::streamsize>(bytes));
    }
    if(!in)
      throw bad("truncated PLY file");
  }
  check_nothing_after_ply_vertices(in, h, file_size, bad);
  return out;
}

/// The vertices of an OFF file: the keyword [ST][C][N]OFF (texture coordinates and colours ignored,
/// normals read), the counts on the keyword's line or after it, comments from '#' to the end of a line.
/// Each vertex is one line whose first numbers are its coordinates (and normal). 4OFF, nOFF and binary
/// OFF are refused, as is a file with fewer vertex lines than its header announces.
Read_result read_off(std::istream& in, const std::string& path)
{
  auto bad = [&](const std::string& why) { return File_error("cannot read '" + path + "': " + why); };
  Read_result r;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.clear();
  in.seekg(0);
  std::string line;
  std::size_t line_number = 0;
  // the next line with data, its comment cut; false at the end of the file
  auto next_line = [&](std::string& out) {
    while(std::getline(in, out))
    {
      ++line_number;
      const std::size_t hash = out.find('#');
      if(hash != std::string::npos)
        out.erase(hash);
      if(out.find_first_not_of(" \t\r") != std::string::npos)
        return true;
    }
    return false;
  };
  if(!next_line(line))
    throw bad("empty OFF file");
  std::istringstream header(line);
  std::string keyword;
  header >> keyword;
  if(keyword.size() < 3 || keyword.compare(keyword.size() - 3, 3, "OFF") != 0)
    throw bad("not an OFF file (no OFF keyword on line " + std::to_string(line_number) + ")");
  std::string prefix = keyword.substr(0, keyword.size() - 3);
  bool normals = false;
  if(prefix.compare(0, 2, "ST") == 0)
    prefix.erase(0, 2);
  if(!prefix.empty() && prefix[0] == 'C')
    prefix.erase(0, 1);
  if(!prefix.empty() && prefix[0] == 'N')
  {
    normals = true;
    prefix.erase(0, 1);
  }
  if(!prefix.empty())
    throw bad("OFF variant '" + keyword + "' is not supported (expected OFF, COFF, NOFF, CNOFF or STOFF)");
  std::vector<std::string> counts;
  for(std::string t; header >> t;)
    counts.push_back(t);
  if(!counts.empty() && counts[0] == "BINARY")
    throw bad("binary OFF is not supported");
  if(counts.empty())
  {
    if(!next_line(line))
      throw bad("no vertex count in the OFF header");
    std::istringstream ls(line);
    for(std::string t; ls >> t;)
      counts.push_back(t);
  }
  if(counts.empty() || counts.size() > 3 || counts[0].find_first_not_of("0123456789") != std::string::npos ||
     counts[0].size() > 12)
    throw bad("malformed OFF counts on line " + std::to_string(line_number) + " (expected: vertices faces edges)");
  const long long announced = std::stoll(counts[0]);
  // each vertex line holds at least 6 characters ("0 0 0\n")
  if(size >= 0 && double(announced) * 6. > double(size))
    throw bad("truncated OFF file (its header announces " + std::to_string(announced) + " vertices, " +
              std::to_string(static_cast<long long>(size)) + " bytes hold fewer)");
  const int wanted = normals ? 6 : 3;
  r.points.reserve(static_cast<std::size_t>(announced));
  for(long long k = 0; k < announced; ++k)
  {
    if(!next_line(line))
      throw bad("truncated OFF file (" + std::to_string(k) + " of " + std::to_string(announced) + " vertices)");
    const char* cur = line.c_str();
    double v[6];
    int c = 0;
    for(; c < wanted; ++c)
    {
      char* end = nullptr;
      v[c] = std::strtod(cur, &end);
      if(end == cur)
        break;
      cur = end;
    }
    if(c < wanted)
      throw bad("line " + std::to_string(line_number) + " holds " + std::to_string(c) + " numbers where a vertex of '" +
                keyword + "' has " + std::to_string(wanted));
    r.points.push_back(Oriented_point{Vec3(v[0], v[1], v[2]), normals ? Vec3(v[3], v[4], v[5]) : Vec3::Zero()});
  }
  if(in.bad())
    throw File_error("error while reading '" + path + "'");
  r.has_normals = normals && any_normal(r.points);
  return r;
}

Read_result read_xyz(std::istream& in, const std::string& path)
{
  Read_result r;
  std::string line;
  std::size_t with_normals = 0, line_number = 0;
  std::vector<std::uint8_t> columns; // of each point's line
  while(std::getline(in, line))
  {
    ++line_number;
    if(line_number == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0)
      line.erase(0, 3); // a UTF-8 byte-order mark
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
      if(r.skipped_lines++ == 0)
        r.first_skipped = "line " + std::to_string(line_number) + ": " +
                          (trailing ? std::string("text that is not a number")
                                    : (extra ? std::string("more than 6 numbers")
                                             : std::to_string(c) + (c == 1 ? " number" : " numbers")) +
                                          " (expected 3 or 6)");
      continue;
    }
    Oriented_point p{Vec3(v[0], v[1], v[2]), c == 6 ? Vec3(v[3], v[4], v[5]) : Vec3::Zero()};
    if(c == 6)
      ++with_normals;
    r.points.push_back(p);
    columns.push_back(static_cast<std::uint8_t>(c));
  }
  if(in.bad())
    throw File_error("error while reading '" + path + "'");
  // a file mixing 3 and 6 columns: every point is read, and the normals of the 6-column lines are
  // estimated again with the others'
  const std::size_t without = r.points.size() - with_normals;
  if(with_normals > 0 && without > 0)
  {
    r.warnings.push_back("warning: " + std::to_string(without) + " lines have 3 columns and " +
                         std::to_string(with_normals) +
                         " have 6: every point is read, and the normals are estimated for all of them");
    for(Oriented_point& p : r.points)
      p.n = Vec3::Zero();
    with_normals = 0;
  }
  // columns 4 to 6 holding colours (integers from 0 to 255, not all 0 or 1) are not normals
  if(with_normals > 0)
  {
    bool colours = true, above_one = false;
    for(const Oriented_point& p : r.points)
      for(int k = 0; k < 3 && colours; ++k)
      {
        const double x = p.n[k];
        colours = x >= 0 && x <= 255 && x == std::floor(x);
        above_one = above_one || x > 1;
      }
    if(colours && above_one)
    {
      r.warnings.push_back("warning: columns 4 to 6 hold integers from 0 to 255 (colours, not normals): they are "
                           "ignored and the normals estimated");
      for(Oriented_point& p : r.points)
        p.n = Vec3::Zero();
      with_normals = 0;
    }
  }
  r.has_normals = with_normals > 0 && with_normals == r.points.size() && any_normal(r.points);
  return r;
}
} // namespace

std::string no_point_message(const Read_result& r, const std::string& name)
{
  if(r.skipped_lines == 0)
    return "'" + name + "' holds no point";
  return "'" + name + "' holds no point: " +
         (r.skipped_lines == 1 ? std::string("its data line is unreadable")
                               : "its " + std::to_string(r.skipped_lines) + " data lines are unreadable") +
         " (the first, " + r.first_skipped + ")";
}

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
  if(ext != ".xyz" && ext != ".pwn" && ext != ".txt" && ext != ".ply" && ext != ".off")
    throw File_error("cannot read '" + path + "': unknown format '" + ext + "' (expected .xyz, .ply or .off)");
  std::ifstream in(path, std::ios::binary);
  if(!in)
    throw File_error("cannot open '" + path + "'");
  return read_point_set(in, ext, path);
}

Read_result read_point_set(std::istream& in, const std::string& ext, const std::string& path)
{
  if(ext == ".xyz" || ext == ".pwn" || ext == ".txt")
    return read_xyz(in, path);
  if(ext == ".off")
  {
    try
    {
      return read_off(in, path);
    }
    catch(const std::bad_alloc&)
    {
      throw File_error("cannot read '" + path + "': it announces more data than memory holds");
    }
  }
  Read_result r;
  std::vector<PN> v;
  bool ok = false;
  Silence_cerr silence;
  try
  {
    if(ext == ".ply")
    {
      std::istringstream vertices(vertex_only_ply(in, path, r.has_normals), std::ios::binary);
      if(r.has_normals)
        ok = CGAL::IO::read_PLY(vertices, std::back_inserter(v),
                                CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
                                    .normal_map(CGAL::Second_of_pair_property_map<PN>()));
      else
      {
        std::vector<K::Point_3> p;
        ok = CGAL::IO::read_PLY(vertices, std::back_inserter(p));
        for(const K::Point_3& q : p)
          v.emplace_back(q, CGAL::NULL_VECTOR);
      }
    }
    else
      throw File_error("cannot read '" + path + "': unknown format '" + ext + "' (expected .xyz, .ply or .off)");
  }
  catch(const File_error&)
  {
    throw;
  }
  catch(const std::bad_alloc&)
  {
    throw File_error("cannot read '" + path + "': it announces more data than memory holds");
  }
  catch(const std::exception& e)
  {
    // CGAL's readers throw on some malformed files (e.g. a negative list size)
    throw File_error("cannot read '" + path + "': not a valid " + ext.substr(1) + " point set (" + e.what() + ")");
  }
  if(!ok)
    throw File_error("cannot read '" + path + "': not a valid " + ext.substr(1) + " point set");
  for(const PN& p : v)
    r.points.push_back(
        Oriented_point{Vec3(p.first.x(), p.first.y(), p.first.z()), Vec3(p.second.x(), p.second.y(), p.second.z())});
  r.has_normals = r.has_normals && any_normal(r.points);
  return r;
}

std::string temporary_path(const std::string& path)
{
  // in the same folder, so that the rename is atomic
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  // a file name has at most 255 bytes: a long one is cut (the process id keeps it unique)
  return dir + "." + base.substr(0, 200) + ".tmp" + std::to_string(::getpid());
}

void check_writable(const std::string& path)
{
  const std::string ext = extension(path);
  if(ext != ".xyz" && ext != ".ply")
    throw File_error("cannot write '" + path + "': unknown format '" + ext + "' (expected .xyz or .ply)");
  struct stat st;
  if(::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    throw File_error("cannot write '" + path + "': it is a directory");
  const std::string tmp = temporary_path(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if(!out)
      throw File_error("cannot write '" + path + "': " + std::strerror(errno));
  }
  std::remove(tmp.c_str());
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
    errno = 0;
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
      const int why = errno;
      out.close();
      std::remove(tmp.c_str());
      throw File_error("cannot write '" + path + "': write failed (" +
                       (why ? std::string(std::strerror(why)) : std::string("disk full?")) + ")");
    }
  }
  // a replaced file keeps its permissions
  struct stat existing;
  if(::stat(path.c_str(), &existing) == 0 && S_ISREG(existing.st_mode))
    ::chmod(tmp.c_str(), existing.st_mode & 07777);
  if(std::rename(tmp.c_str(), path.c_str()) != 0)
  {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw File_error("cannot write '" + path + "': " + why);
  }
}

} // namespace psr
