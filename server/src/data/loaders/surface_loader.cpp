// Triangle surfaces: STL (binary and ASCII), Wavefront OBJ and VTK polydata (.vtp; legacy
// .vtk POLYDATA through vtk_loader.cpp) through VTK's readers, each format's header, counts
// and indices checked before VTK reads it (its readers trust them), and every cell VTK
// returns checked again before it becomes a triangle; PLY by a reader of its own (readPly).
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkOBJReader.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSTLReader.h>
#include <vtkXMLPolyDataReader.h>

#include "data/loaders/vtk_loader.h"
#include "data/loaders/vtk_run.h"
#include "data/mapped_file.h"
#include "util/error.h"

namespace rs {
namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A line of a text format: no NUL or other control bytes (VTK's text readers split C strings;
// fuzz_surface found a NUL in a PLY row crashing the ply library).
bool isText(const std::string& line) {
  for (const char ch : line) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if ((c < 32 && c != '\t' && c != '\r') || c == 127) return false;
  }
  return true;
}

// Binary STL: an 80-byte header, a triangle count, 50 bytes per triangle; the file must be
// exactly that long. Anything else must be ASCII ("solid" first). Returns the triangles a
// binary file holds (0 for ASCII).
uint64_t checkStl(const std::string& path, const LoadOptions& options) {
  const uint64_t size = fileSize(path);
  std::ifstream in(path, std::ios::binary);
  char head[84] = {};
  in.read(head, 84);
  const size_t got = size_t(in.gcount());
  if (got == 84) {
    uint32_t n = 0;
    std::memcpy(&n, head + 80, 4);  // little endian, as the format says (x86 and arm)
    if (84 + 50 * uint64_t(n) == size) {
      checkBudget(path, uint64_t(n) * (3 * 24 + 12), options, "the triangles");
      if (n == 0) throw errorf("'", path, "': binary STL with no triangles");
      return n;
    }
  }
  std::string start(head, got);
  start.erase(0, start.find_first_not_of(" \t\r\n"));
  if (lower(start.substr(0, 5)) != "solid")
    throw errorf("'", path, "' is not an STL file: not binary (", size,
                 " bytes is not 84 + 50 x the triangle count in its header) and not ASCII (no 'solid')");
  // VTK reads a file as binary when over 5 % of its first 256 bytes are not text, and then
  // trusts the header's count (fuzz_surface: a 19 GB allocation). All text there: ASCII.
  char first[256];
  std::ifstream again(path, std::ios::binary);
  again.read(first, sizeof first);
  for (std::streamsize i = 0; i < again.gcount(); ++i) {
    const unsigned char c = static_cast<unsigned char>(first[i]);
    if (!(std::isprint(c) || std::isspace(c)))
      throw errorf("'", path, "' is not an STL file: binary bytes after 'solid' but not the size of a binary STL (",
                   size, " bytes is not 84 + 50 x the triangle count in its header)");
  }
  std::ifstream all(path, std::ios::binary);
  std::string text;
  for (int64_t lineNo = 1; std::getline(all, text); ++lineNo)
    if (!isText(text)) throw errorf("'", path, "': line ", lineNo, ": a control character in an ASCII STL file");
  // ASCII: three vertices of at least ~20 bytes per facet bound what the file can hold.
  checkBudget(path, size / 60 * (3 * 24 + 12), options, "the triangles");
  return 0;
}

// OBJ: vertex ('v x y z'), texture ('vt') and normal ('vn') lines, and faces, lines and
// points ('f', 'l', 'p': a = v, v/t, v//n or v/t/n, 1-based or negative = relative to those
// so far). VTK's reader trusts every index (fuzz_surface: a face naming a texture
// coordinate that does not exist crashed it): each must name one defined before it.
void checkObj(const std::string& path, const LoadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw errorf("cannot open '", path, "'");
  std::string line, tok;
  int64_t count[3] = {0, 0, 0};  // v, vt, vn
  int64_t faces = 0, lineNo = 0;
  static const char* const kKinds[3] = {"vertex", "texture coordinate", "normal"};
  while (std::getline(in, line)) {
    ++lineNo;
    if (!isText(line)) throw errorf("'", path, "': line ", lineNo, ": a control character in an OBJ file");
    std::istringstream ls(line);
    if (!(ls >> tok)) continue;
    if (tok == "v" || tok == "vt" || tok == "vn") {
      const int kind = tok == "v" ? 0 : tok == "vt" ? 1 : 2;
      double x[3];
      const int need = kind == 1 ? 1 : 3;
      for (int c = 0; c < need; ++c)
        if (!(ls >> x[c])) throw errorf("'", path, "': line ", lineNo, ": a ", kKinds[kind], " needs ", need, " numbers");
      ++count[kind];
    } else if (tok == "f" || tok == "l" || tok == "p") {
      const bool face = tok == "f";
      int n = 0;
      while (ls >> tok) {
        // Up to three indices separated by '/': vertex, texture coordinate, normal (v, v/t,
        // v//n, v/t/n; a trailing '/' crashed VTK's reader: fuzz_surface).
        if (tok.back() == '/' || std::count(tok.begin(), tok.end(), '/') > 2)
          throw errorf("'", path, "': line ", lineNo, ": bad face vertex '", tok, "'");
        size_t pos = 0;
        for (int kind = 0; kind < 3 && pos <= tok.size(); ++kind) {
          const size_t slash = std::min(tok.find('/', pos), tok.size());
          const std::string part = tok.substr(pos, slash - pos);
          pos = slash + 1;
          if (part.empty()) {
            if (kind == 0) throw errorf("'", path, "': line ", lineNo, ": bad face vertex '", tok, "'");
            continue;
          }
          char* end = nullptr;
          const long long k = std::strtoll(part.c_str(), &end, 10);
          if (*end != '\0') throw errorf("'", path, "': line ", lineNo, ": bad face vertex '", tok, "'");
          const long long idx = k > 0 ? k - 1 : count[kind] + k;
          if (k == 0 || idx < 0 || idx >= count[kind])
            throw errorf("'", path, "': line ", lineNo, ": face ", kKinds[kind], " ", k, " of ", count[kind], " so far");
        }
        if (pos <= tok.size()) throw errorf("'", path, "': line ", lineNo, ": bad face vertex '", tok, "'");
        ++n;
      }
      if (face && n < 3) throw errorf("'", path, "': line ", lineNo, ": a face needs 3 or more vertices, not ", n);
      faces += face;
    }
  }
  if (count[0] == 0 || faces == 0)
    throw errorf("'", path, "': an OBJ surface needs vertices and faces (", count[0], " vertices, ", faces, " faces)");
  checkBudget(path, uint64_t(count[0]) * 24 + uint64_t(faces) * 24, options, "the vertices and faces");
}

// PLY, read here rather than by vtkPLYReader: the ply library under it trusts counts, list
// lengths, indices, names and line ends, and fuzz_surface crashed it in eight ways (index
// past the vertices, misaligned rows, NUL bytes, repeated or unnamed elements, a last row
// without a line end, ...); each check below answered one and the next run found another.
// The format is small: a header (format, elements, properties), then every row of every
// element (ASCII or binary, either byte order). Kept: the vertex element's x, y, z and its
// other scalar properties as fields (which vtkPLYReader drops), the face element's vertex
// lists (fans). Face indices must name vertices; lists hold at most kMaxList items.
struct PlyProp {
  std::string name;
  bool list = false;
  std::string countType, type;
};
struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProp> props;
};

TriMesh readPly(const std::string& path, const LoadOptions& options) {
  constexpr int64_t kMaxList = 1000;
  const uint64_t size = fileSize(path);
  std::ifstream in(path, std::ios::binary);
  std::string line;
  const auto bad = [&](const std::string& what) { return errorf("'", path, "' is not a valid PLY file: ", what); };
  if (!std::getline(in, line) || line.substr(0, 3) != "ply") throw bad("the first line must be 'ply'");
  static const std::map<std::string, int> kTypes = {
      {"char", 1}, {"uchar", 1}, {"int8", 1}, {"uint8", 1}, {"short", 2}, {"ushort", 2}, {"int16", 2},
      {"uint16", 2}, {"int", 4}, {"uint", 4}, {"int32", 4}, {"uint32", 4}, {"float", 4}, {"float32", 4},
      {"double", 8}, {"float64", 8}};
  const auto isFloat = [](const std::string& t) { return t == "float" || t == "float32" || t == "double" || t == "float64"; };
  const auto isSigned = [](const std::string& t) { return t == "char" || t == "int8" || t == "short" || t == "int16" || t == "int" || t == "int32"; };
  std::string format;
  bool ended = false;
  std::vector<PlyElement> elements;
  for (int i = 0; i < 10000 && std::getline(in, line); ++i) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.size() > 1000) throw bad("a header line over 1000 characters");
    if (!isText(line)) throw bad("a control character in the header");
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      std::string v;
      ls >> format >> v;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        throw bad("format '" + format + "'");
      if (v != "1.0") throw bad("format version '" + v + "' (1.0 is known)");
    } else if (key == "element") {
      PlyElement e;
      long long n = -1;
      if (!(ls >> e.name >> n) || n < 0) throw bad("an element line must be 'element NAME COUNT', not '" + line + "'");
      if (ls >> key) throw bad("more than a name and a count in the line '" + line + "'");
      // The ply library finds elements and properties by name, the first of them, and not
      // always by case (two 'vertex' elements crashed it: fuzz_surface): names are unique
      // whatever their case.
      for (const PlyElement& other : elements)
        if (lower(other.name) == lower(e.name)) throw bad("a second element '" + e.name + "'");
      e.count = uint64_t(n);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) throw bad("a property before any element");
      PlyProp prop;
      std::string type;
      ls >> type;
      if (type == "list") {
        prop.list = true;
        ls >> prop.countType >> prop.type >> prop.name;
        if (!kTypes.count(prop.countType) || !kTypes.count(prop.type))
          throw bad("list types '" + prop.countType + "', '" + prop.type + "'");
        if (isFloat(prop.countType)) throw bad("a list count must be an integer type");
      } else {
        prop.type = type;
        ls >> prop.name;
        if (!kTypes.count(type)) throw bad("property type '" + type + "'");
      }
      if (prop.name.empty() || (ls >> key)) throw bad("a property line must be 'property TYPE NAME' or 'property list "
                                                      "COUNT_TYPE TYPE NAME', not '" + line + "'");
      for (const PlyProp& other : elements.back().props)
        if (lower(other.name) == lower(prop.name))
          throw bad("a second property '" + prop.name + "' of " + elements.back().name);
      elements.back().props.push_back(prop);
    } else if (key == "end_header") {
      ended = true;
      break;
    } else if (key != "comment" && key != "obj_info" && !key.empty()) {
      throw bad("unknown header keyword '" + key + "'");
    }
  }
  if (format.empty()) throw bad("no format line");
  if (!ended) throw bad("no end_header");
  // An element without properties broke the ply library's clean-up (fuzz_surface).
  for (const PlyElement& e : elements)
    if (e.props.empty()) throw bad("element '" + e.name + "' has no properties");
  uint64_t vertices = 0, faces = 0;
  bool xyz[3] = {false, false, false}, indices = false;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") {
      vertices = e.count;
      for (const PlyProp& p : e.props)
        for (int c = 0; c < 3; ++c)
          if (!p.list && p.name == std::string(1, char('x' + c))) xyz[c] = true;
    }
    if (e.name == "face") {
      faces = e.count;
      for (const PlyProp& p : e.props)
        if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          if (isFloat(p.type)) throw bad("face indices must be integers");
          indices = true;
        }
    }
  }
  if (!xyz[0] || !xyz[1] || !xyz[2] || vertices == 0) throw bad("no vertex element with x, y and z");
  if (!indices || faces == 0) throw bad("no face element with a vertex_indices list");
  // Every row takes at least a byte per property: counts beyond the file are lies.
  uint64_t minBytes = 0;
  for (const PlyElement& e : elements) minBytes += e.count * std::max<size_t>(1, e.props.size());
  if (minBytes > size)
    throw errorf("'", path, "': the PLY header claims ", vertices, " vertices and ", faces, " faces, more than its ",
                 size, " bytes hold (truncated or wrong header)");
  checkBudget(path, vertices * 24 + faces * 24, options, "the vertices and faces");
  // The body: the vertex element's x, y, z and its other scalar properties (fields), the face
  // element's vertex lists.
  TriMesh mesh;
  mesh.source = path;
  mesh.points.assign(size_t(vertices), Vec3d(0.0));
  std::vector<MeshField> fields;
  for (const PlyElement& e : elements)
    if (e.name == "vertex")
      for (const PlyProp& p : e.props) {
        MeshField f;
        if (!p.list && p.name != "x" && p.name != "y" && p.name != "z") {
          f.name = p.name;
          f.values.assign(size_t(vertices), 0.0f);
        }
        fields.push_back(std::move(f));
      }
  size_t fanned = 0;
  const bool ascii = format == "ascii";
  const bool swap = format == "binary_big_endian";  // x86 and arm are little endian
  std::string tok;
  std::istringstream row;  // ASCII: one line per element row, as the ply library reads them
  const auto readNumber = [&](const std::string& type, const char* what) -> double {
    if (ascii) {
      if (!(row >> tok)) throw bad(std::string("a row of the ") + what + " has too few values");
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0') throw bad(std::string("'") + tok + "' in the " + what + " is not a number");
      return v;
    }
    const int n = kTypes.at(type);
    unsigned char b[8];
    if (!in.read(reinterpret_cast<char*>(b), n)) throw bad(std::string("the file ends inside the ") + what);
    if (swap) std::reverse(b, b + n);
    if (type == "float" || type == "float32") { float f; std::memcpy(&f, b, 4); return f; }
    if (type == "double" || type == "float64") { double d; std::memcpy(&d, b, 8); return d; }
    uint64_t u = 0;
    std::memcpy(&u, b, size_t(n));
    if (isSigned(type) && n < 8 && (u >> (8 * n - 1)) & 1) return double(int64_t(u) - (int64_t(1) << (8 * n)));
    return double(u);
  };
  for (const PlyElement& e : elements) {
    const std::string what = e.name + " element";
    for (uint64_t r = 0; r < e.count; ++r) {
      if (ascii) {
        std::string text;
        do {
          if (!std::getline(in, text)) throw bad("the file ends inside the " + what);
        } while (text.find_first_not_of(" \t\r") == std::string::npos);  // blank lines: skipped
        // A last row without its line end made the ply library free a word twice (fuzz_surface).
        if (in.eof()) throw bad("the last row of the " + what + " has no line end");
        // The ply library splits C strings: a NUL or other control byte misaligned its words
        // and crashed it (fuzz_surface).
        if (!isText(text)) throw bad("a control character in a row of the " + what);
        row.clear();
        row.str(text);
      }
      const bool vertexRow = e.name == "vertex";
      for (size_t pi = 0; pi < e.props.size(); ++pi) {
        const PlyProp& p = e.props[pi];
        if (!p.list) {
          const double v = readNumber(p.type, what.c_str());
          if (vertexRow) {
            if (p.name == "x" || p.name == "y" || p.name == "z") mesh.points[size_t(r)][p.name[0] - 'x'] = v;
            else fields[pi].values[size_t(r)] = float(v);
          }
          continue;
        }
        const double n = readNumber(p.countType, what.c_str());
        if (!(n >= 0 && n <= double(kMaxList)) || n != std::floor(n))
          throw bad(what + " " + std::to_string(r) + ": a list of " + std::to_string(n) + " items");
        const bool faceIndices = e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
        std::vector<int32_t> corners;
        for (int64_t k = 0; k < int64_t(n); ++k) {
          const double v = readNumber(p.type, what.c_str());
          if (faceIndices && !(v >= 0 && v < double(vertices)))
            throw errorf("'", path, "': face ", r, " references vertex ", v, " of ", vertices);
          if (faceIndices) corners.push_back(int32_t(v));
        }
        if (corners.size() > 3) ++fanned;
        for (size_t k = 1; k + 1 < corners.size(); ++k)  // a fan, as for polydata
          mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
      }
      if (ascii && (row >> tok)) throw bad("a row of the " + what + " has more values than its properties");
    }
  }
  if (fanned) mesh.notes.push_back(std::to_string(fanned) + " polygons with more than 3 vertices split into fans");
  for (size_t pi = 0; pi < fields.size(); ++pi)
    if (!fields[pi].name.empty()) mesh.fields.push_back(std::move(fields[pi]));
  for (const PlyElement& e : elements)
    if (e.name != "vertex" && e.name != "face")
      mesh.notes.push_back("PLY element '" + e.name + "' ignored");
  mesh.validate();
  if (const size_t deg = mesh.degenerateCount())
    mesh.notes.push_back(std::to_string(deg) + " degenerate triangles (no area)");
  return mesh;
}

}  // namespace

TriMesh surfaceFromPolyData(vtkPolyData* pd, const std::string& path) {
  TriMesh mesh;
  mesh.source = path;
  mesh.points = pointsOf(pd ? pd->GetPoints() : nullptr, path);
  const vtkIdType np = vtkIdType(mesh.points.size());
  const auto idOf = [&](vtkIdType id, vtkIdType cell) {
    if (id < 0 || id >= np) throw errorf("'", path, "': polygon ", cell, " references point ", id, " of ", np);
    return int32_t(id);
  };
  size_t fanned = 0;
  vtkNew<vtkIdList> ids;
  vtkCellArray* polys = pd->GetPolys();
  vtkIdType cell = 0;
  for (polys->InitTraversal(); polys->GetNextCell(ids); ++cell) {
    const vtkIdType n = ids->GetNumberOfIds();
    if (n < 3) continue;
    if (n > 3) ++fanned;
    const int32_t a = idOf(ids->GetId(0), cell);
    for (vtkIdType k = 1; k + 1 < n; ++k)  // a fan: exact for the convex polygons surface files hold
      mesh.triangles.push_back({a, idOf(ids->GetId(k), cell), idOf(ids->GetId(k + 1), cell)});
  }
  vtkCellArray* strips = pd->GetStrips();
  size_t stripCount = 0;
  for (strips->InitTraversal(); strips->GetNextCell(ids); ++cell, ++stripCount) {
    const vtkIdType n = ids->GetNumberOfIds();
    for (vtkIdType k = 0; k + 2 < n; ++k) {  // every other triangle turned, to keep the orientation
      const int32_t p0 = idOf(ids->GetId(k), cell), p1 = idOf(ids->GetId(k + 1), cell),
                    p2 = idOf(ids->GetId(k + 2), cell);
      mesh.triangles.push_back(k % 2 == 0 ? std::array<int32_t, 3>{p0, p1, p2} : std::array<int32_t, 3>{p1, p0, p2});
    }
  }
  if (fanned) mesh.notes.push_back(std::to_string(fanned) + " polygons with more than 3 vertices split into fans");
  if (stripCount) mesh.notes.push_back(std::to_string(stripCount) + " triangle strips split into triangles");
  const vtkIdType others = pd->GetNumberOfVerts() + pd->GetNumberOfLines();
  if (others) mesh.notes.push_back(std::to_string(others) + " vertices and lines ignored");
  mesh.fields = pointFields(pd->GetPointData(), np, path);
  mesh.validate();
  if (const size_t deg = mesh.degenerateCount())
    mesh.notes.push_back(std::to_string(deg) + " degenerate triangles (no area)");
  return mesh;
}

DataSet loadSurfaceFile(const std::string& path, const LoadOptions& options) {
  const auto ends = [&](const char* ext) { return lower(path).ends_with(ext); };
  fileSize(path);
  vtkSmartPointer<vtkPolyData> pd;
  if (ends(".stl")) {
    checkStl(path, options);
    vtkNew<vtkSTLReader> reader;
    reader->SetFileName(path.c_str());
    reader->MergingOn();  // STL repeats each vertex per facet: shared points for smooth normals
    runVtk(path, "STL surface", [&] { reader->Update(); });
    pd = reader->GetOutput();
  } else if (ends(".obj")) {
    checkObj(path, options);
    vtkNew<vtkOBJReader> reader;
    reader->SetFileName(path.c_str());
    runVtk(path, "OBJ surface", [&] { reader->Update(); });
    pd = reader->GetOutput();
  } else if (ends(".ply")) {
    DataSet out;
    out.surface = std::make_shared<TriMesh>(readPly(path, options));
    return out;
  } else if (ends(".vtp")) {
    vtkNew<vtkXMLPolyDataReader> reader;
    reader->SetFileName(path.c_str());
    readXmlWithinBudget(*reader, path, "polydata", 24, options);
    pd = reader->GetOutput();
  } else {
    throw errorf("'", path, "': unknown surface file extension (.stl, .obj, .ply, .vtp)");
  }
  DataSet out;
  out.surface = std::make_shared<TriMesh>(surfaceFromPolyData(pd, path));
  return out;
}

}  // namespace rs
