#include "data/loaders/vtk_loader.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <fstream>
#include <mutex>
#include <new>
#include <sstream>

#include <vtkCellArray.h>
#include <vtkCellTypes.h>
#include <vtkDataArray.h>
#include <vtkDataSetReader.h>
#include <vtkGenericDataObjectReader.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkLogger.h>
#include <vtkCell.h>
#include <vtkMatrix3x3.h>
#include <vtkMatrix4x4.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkOutputWindow.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkCellData.h>
#include <vtkPoints.h>
#include <vtkRectilinearGrid.h>
#include <vtkRectilinearGridReader.h>
#include <vtkSmartPointer.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkStructuredPoints.h>
#include <vtkStructuredPointsReader.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVersion.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLRectilinearGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <zlib.h>

#include "data/loaders/vtk_run.h"
#include "data/mapped_file.h"
#include "data/point_set.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {
namespace {

// VTK reports problems by printing through vtkOutputWindow (and its logger). This window
// records them per thread instead, so a loader can turn them into an rs::Error. Warnings
// that say a read failed ("Error reading ascii data") count as errors: VTK then returns
// arrays of the declared size with made-up values.
thread_local std::string tlsVtkErrors;

class CapturingOutputWindow : public vtkOutputWindow {
 public:
  static CapturingOutputWindow* New();
  vtkTypeMacro(CapturingOutputWindow, vtkOutputWindow);
  void DisplayText(const char* text) override { record(text); }
  void DisplayErrorText(const char* text) override { record(text); }
  void DisplayWarningText(const char* text) override { recordIfError(text); }
  void DisplayGenericWarningText(const char* text) override { recordIfError(text); }
  void DisplayDebugText(const char*) override {}

 private:
  static void recordIfError(const char* text) {
    if (text && (std::strstr(text, "rror") || std::strstr(text, "annot"))) record(text);
  }
  static void record(const char* text) {
    // VTK messages look like "ERROR: In file.cxx, line 12\nvtkFoo (0x..): message".
    std::string s = text ? text : "";
    const size_t colon = s.find("): ");
    if (colon != std::string::npos) s = s.substr(colon + 3);
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    if (tlsVtkErrors.size() < 2000) tlsVtkErrors += (tlsVtkErrors.empty() ? "" : "; ") + s;
  }
};
vtkStandardNewMacro(CapturingOutputWindow);

// VTK array -> native FieldData. Types we keep natively are copied as is; others are
// converted (signed char -> int16; wider integers and doubles -> float32) with a note.
FieldData fieldFromArray(vtkDataArray* array, int component, std::vector<std::string>& notes,
                         const std::string& name) {
  const vtkIdType n = array->GetNumberOfTuples();
  const int comps = array->GetNumberOfComponents();
  ScalarType type;
  switch (array->GetDataType()) {
    case VTK_UNSIGNED_CHAR: type = ScalarType::kUint8; break;
    case VTK_UNSIGNED_SHORT: type = ScalarType::kUint16; break;
    case VTK_SHORT: type = ScalarType::kInt16; break;
    case VTK_CHAR:
    case VTK_SIGNED_CHAR:
      type = ScalarType::kInt16;
      notes.push_back("field '" + name + "': int8 widened to int16");
      break;
    case VTK_FLOAT: type = ScalarType::kFloat32; break;
    default:
      type = ScalarType::kFloat32;
      notes.push_back("field '" + name + "': " + array->GetDataTypeAsString() +
                      " converted to float32");
  }
  FieldData out = FieldData::allocate(type, uint64_t(n));
  void* dst = out.mutableData();
  const bool native =
      comps == 1 && ((type == ScalarType::kUint8 && array->GetDataType() == VTK_UNSIGNED_CHAR) ||
                     (type == ScalarType::kUint16 && array->GetDataType() == VTK_UNSIGNED_SHORT) ||
                     (type == ScalarType::kInt16 && array->GetDataType() == VTK_SHORT) ||
                     (type == ScalarType::kFloat32 && array->GetDataType() == VTK_FLOAT));
  if (native) {
    std::memcpy(dst, array->GetVoidPointer(0), out.bytes());
  } else {
    visitScalar(type, [&](auto tag) {
      using T = decltype(tag);
      T* d = static_cast<T*>(dst);
      for (vtkIdType i = 0; i < n; ++i) d[i] = T(array->GetComponent(i, component));
    });
  }
  return out;
}

// Point-data arrays of a grid -> fields (one per component of vector arrays).
void addGridFields(Volume& vol, vtkDataSet* ds, const std::string& path) {
  vtkPointData* pd = ds->GetPointData();
  for (int a = 0; a < pd->GetNumberOfArrays(); ++a) {
    vtkDataArray* arr = pd->GetArray(a);
    if (!arr) continue;  // string or other non-numeric array
    const std::string base = arr->GetName() && *arr->GetName() ? arr->GetName()
                                                               : "field" + std::to_string(a);
    if (arr->GetNumberOfTuples() != vol.pointCount())
      throw errorf("'", path, "': point array '", base, "' has ", arr->GetNumberOfTuples(),
                   " values for ", vol.pointCount(), " points");
    const int comps = arr->GetNumberOfComponents();
    for (int c = 0; c < comps; ++c) {
      const std::string name = comps == 1 ? base : base + "[" + std::to_string(c) + "]";
      FieldData data = fieldFromArray(arr, c, vol.notes, name);
      vol.fields.push_back({name, data.type(), {data}});
    }
  }
  if (ds->GetCellData()->GetNumberOfArrays() > 0)
    vol.notes.push_back(std::to_string(ds->GetCellData()->GetNumberOfArrays()) +
                        " cell-data arrays ignored (fields are per grid point)");
  if (vol.fields.empty()) throw errorf("'", path, "' has no point-data arrays to render");
}

Volume volumeFromImage(vtkImageData* img, const std::string& path) {
  int ext[6];
  img->GetExtent(ext);
  double spacing[3], origin[3];
  img->GetSpacing(spacing);
  img->GetOrigin(origin);
  Volume vol;
  vol.source = path;
  std::array<int64_t, 3> dims{};
  Vec3d o, s;
  for (int a = 0; a < 3; ++a) {
    dims[size_t(a)] = int64_t(ext[2 * a + 1]) - ext[2 * a] + 1;
    if (dims[size_t(a)] < 2)
      throw errorf("'", path, "': the grid has ", dims[size_t(a)], " points along ", "xyz"[a], " (at least 2 needed)");
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
      throw errorf("'", path, "': spacing along ", "xyz"[a], " is ", spacing[a],
                   "; it must be positive");
    s[a] = spacing[a];
    o[a] = origin[a] + ext[2 * a] * spacing[a];
  }
  vtkMatrix3x3* dir = img->GetDirectionMatrix();
  if (dir && !dir->IsIdentity()) {
    // VTK: world = origin + direction * (index * spacing). The grid keeps index * spacing; the
    // direction and origin are its world transform.
    Mat3d d;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) d[c][r] = dir->GetElement(r, c);
    Vec3d g;
    for (int a = 0; a < 3; ++a) g[a] = ext[2 * a] * spacing[a];
    vol.setRegularGrid(dims, g, s);
    std::string note;
    vol.worldFromGrid = rigidTransform(d, Vec3d(origin[0], origin[1], origin[2]), note);
    vol.notes.push_back("direction matrix applied (world = origin + direction * grid)" + note);
  } else {
    vol.setRegularGrid(dims, o, s);
  }
  addGridFields(vol, img, path);
  return vol;
}

Volume volumeFromRectilinear(vtkRectilinearGrid* grid, const std::string& path) {
  Volume vol;
  vol.source = path;
  int dims[3];
  grid->GetDimensions(dims);
  vtkDataArray* coords[3] = {grid->GetXCoordinates(), grid->GetYCoordinates(),
                             grid->GetZCoordinates()};
  for (int a = 0; a < 3; ++a) {
    vol.dims[size_t(a)] = dims[a];
    if (dims[a] < 2)  // an inverted extent gives negative dimensions (found by fuzz_vtk)
      throw errorf("'", path, "': the grid has ", dims[a], " points along ", "xyz"[a], " (at least 2 needed)");
    if (!coords[a] || coords[a]->GetNumberOfTuples() != dims[a])
      throw errorf("'", path, "': ", "xyz"[a], " coordinates do not match the dimensions");
    vol.planes[size_t(a)].resize(size_t(dims[a]));
    for (int i = 0; i < dims[a]; ++i) vol.planes[size_t(a)][size_t(i)] = coords[a]->GetComponent(i, 0);
  }
  addGridFields(vol, grid, path);
  return vol;
}

TetMesh meshFromUnstructured(vtkUnstructuredGrid* ug, const std::string& path) {
  TetMesh mesh;
  mesh.source = path;
  mesh.points = pointsOf(ug->GetPoints(), path);
  const vtkIdType np = vtkIdType(mesh.points.size());
  size_t skippedLowDim = 0;
  std::map<int, size_t> unsupported;
  vtkNew<vtkIdList> ids;
  std::vector<vtkIdType> tetCells;  // the VTK cell of each tet
  for (vtkIdType c = 0; c < ug->GetNumberOfCells(); ++c) {
    const int type = ug->GetCellType(c);
    if (type == VTK_TETRA) {
      tetCells.push_back(c);
      ug->GetCellPoints(c, ids);
      // A tetrahedron of a corrupt file may list other than four points (found by fuzz_vtk).
      if (ids->GetNumberOfIds() != 4)
        throw errorf("'", path, "': cell ", c, " is a tetrahedron with ", ids->GetNumberOfIds(), " points");
      std::array<int32_t, 4> tet;
      for (int k = 0; k < 4; ++k) {
        const vtkIdType id = ids->GetId(k);
        if (id < 0 || id >= np)
          throw errorf("'", path, "': cell ", c, " references point ", id, " of ", np);
        tet[size_t(k)] = int32_t(id);
      }
      mesh.tets.push_back(tet);
    } else if (vtkCell* cell = ug->GetCell(c); cell && cell->GetCellDimension() < 3) {  // unknown types: null
      ++skippedLowDim;  // vertices, lines, boundary triangles that mesh generators add
    } else {
      ++unsupported[type];
    }
  }
  if (!unsupported.empty()) {
    std::string list;
    for (auto [type, count] : unsupported)
      list += (list.empty() ? "" : ", ") + std::to_string(count) + " " +
              vtkCellTypes::GetClassNameFromTypeId(type);
    throw errorf("'", path, "' has 3D cells other than tetrahedra (", list,
                 "); only tetrahedral meshes are supported");
  }
  if (skippedLowDim)
    mesh.notes.push_back(std::to_string(skippedLowDim) + " 0D/1D/2D cells ignored");
  mesh.fields = pointFields(ug->GetPointData(), np, path);
  // Regions of interest (thesis 4.7.4): an integer cell array "region" (or gmsh's
  // physical / geometrical volume tags, as meshio names them).
  vtkCellData* cd = ug->GetCellData();
  int ignored = cd->GetNumberOfArrays();
  for (const char* name : {"region", "gmsh:physical", "gmsh:geometrical"}) {
    vtkDataArray* arr = cd->GetArray(name);
    if (!arr) continue;
    if (arr->GetNumberOfComponents() != 1)
      throw errorf("'", path, "': cell array '", name, "' has ", arr->GetNumberOfComponents(),
                   " components; regions need one integer per cell");
    if (arr->GetNumberOfTuples() != ug->GetNumberOfCells())
      throw errorf("'", path, "': cell array '", name, "' has ", arr->GetNumberOfTuples(), " values for ",
                   ug->GetNumberOfCells(), " cells");
    mesh.regions.resize(mesh.tets.size());
    for (size_t t = 0; t < tetCells.size(); ++t) {
      const double v = arr->GetComponent(tetCells[t], 0);
      if (!(std::abs(v) < 2147483647.0) || v != std::floor(v))
        throw errorf("'", path, "': cell array '", name, "' holds ", formatNumber(v), " at cell ", tetCells[t],
                     "; regions must be integers");
      mesh.regions[t] = int32_t(v);
    }
    mesh.notes.push_back(std::string("regions from cell array '") + name + "'");
    --ignored;
    break;
  }
  if (ignored > 0)
    mesh.notes.push_back(std::to_string(ignored) + " cell-data arrays ignored (fields are per point)");
  mesh.validate();
  mesh.buildNeighbors();
  return mesh;
}

uint64_t extentPoints(const int ext[6]) {
  uint64_t n = 1;
  for (int a = 0; a < 3; ++a) {
    const int64_t d = int64_t(ext[2 * a + 1]) - ext[2 * a] + 1;
    if (d < 1) return 0;
    n *= uint64_t(d);
  }
  return n;
}

// Legacy .vtk header facts that decide how much VTK would allocate, read without VTK
// so that a file lying about its size is refused before VTK trusts it.
struct LegacyHeader {
  std::string dataset;  // STRUCTURED_POINTS, RECTILINEAR_GRID, UNSTRUCTURED_GRID, ...
  bool binary = false;
  uint64_t dimsPoints = 0;  // from DIMENSIONS
  uint64_t points = 0;      // from POINTS
};

LegacyHeader readLegacyHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw errorf("cannot open '", path, "'");
  LegacyHeader h;
  std::string line;
  std::getline(in, line);
  if (line.rfind("# vtk DataFile", 0) != 0)
    throw errorf("'", path, "' is not a legacy VTK file (first line must start with '# vtk DataFile')");
  std::getline(in, line);  // title
  // The format line, matched by prefix as VTK does ("ASCII&" is ASCII to VTK).
  std::getline(in, line);
  {
    std::string format;
    std::istringstream(line) >> format;
    for (auto& ch : format) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    if (format.starts_with("BINARY")) h.binary = true;
    else if (!format.starts_with("ASCII"))
      throw errorf("'", path, "': the third line of a legacy VTK file must say ASCII or BINARY, not '", line, "'");
  }
  // Keyword lines until the first data block; 64 lines is far more than a header has.
  for (int i = 0; i < 64 && std::getline(in, line); ++i) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    for (auto& ch : key) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    if (key == "DATASET") ls >> h.dataset;
    else if (key == "DIMENSIONS") {
      int64_t x = 0, y = 0, z = 0;
      ls >> x >> y >> z;
      if (x < 1 || y < 1 || z < 1) throw errorf("'", path, "': invalid DIMENSIONS line '", line, "'");
      h.dimsPoints = uint64_t(x) * uint64_t(y) * uint64_t(z);
    } else if (key == "POINTS") {
      int64_t n = -1;
      ls >> n;
      if (n < 0) throw errorf("'", path, "': invalid POINTS line '", line, "'");
      h.points = uint64_t(n);
      break;  // binary point data may follow
    } else if (key == "POINT_DATA" || key == "CELL_DATA" || key == "X_COORDINATES") {
      break;
    }
  }
  for (auto& ch : h.dataset) ch = char(std::toupper(static_cast<unsigned char>(ch)));
  return h;
}

// The cell block of an ASCII legacy unstructured grid, checked before VTK reads it: VTK
// 9.1's reader corrupts its heap (a double free) on a CELLS block whose size does not
// match its cells (found by tests/fuzz/fuzz_vtk), and builds cells from point ids without
// range checks. Walks POINTS (skipped), CELLS (every count and id: legacy "n id..." rows
// or the 5.x OFFSETS / CONNECTIVITY arrays) and CELL_TYPES (one per cell), skipping
// METADATA; point or cell attributes end the walk (VTK stops reading the mesh there), any
// other keyword before CELL_TYPES is an error. Binary files are not walked (their counts
// are checked against the file size only).
void checkLegacyCells(const std::string& path, bool polyData) {
  if (polyData) {
    // VTK's polydata reader splits lines and words its own way and read through a null
    // buffer on a vertical tab in the DATASET line, or on other than digits in the version
    // (fuzz_surface): the version line as the format has it, and text (ASCII; the title
    // line may be UTF-8) everywhere else.
    std::ifstream text(path, std::ios::binary);
    std::string first;
    std::getline(text, first);
    while (!first.empty() && (first.back() == '\r' || first.back() == ' ')) first.pop_back();
    const std::string prefix = "# vtk DataFile Version ";
    const std::string version = first.substr(std::min(first.size(), prefix.size()));
    const size_t dot = version.find('.');
    const auto digits = [](const std::string& d) {
      return !d.empty() && d.size() < 4 && d.find_first_not_of("0123456789") == std::string::npos;
    };
    if (first.rfind(prefix, 0) != 0 || dot == std::string::npos || !digits(version.substr(0, dot)) ||
        !digits(version.substr(dot + 1)))
      throw errorf("'", path, "': the first line must be '# vtk DataFile Version N.M', not '", first, "'");
    std::string title;
    std::getline(text, title);
    char buf[65536];
    uint64_t offset = first.size() + title.size() + 2;
    while (text.read(buf, sizeof buf) || text.gcount() > 0) {
      for (std::streamsize i = 0; i < text.gcount(); ++i) {
        const unsigned char c = static_cast<unsigned char>(buf[i]);
        if ((c < 32 && c != '\n' && c != '\r' && c != '\t') || c > 126)
          throw errorf("'", path, "': byte ", int(c), " at ", offset + uint64_t(i),
                       " is not text (an ASCII legacy VTK file)");
      }
      offset += uint64_t(text.gcount());
    }
  }
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);  // "# vtk DataFile Version X.Y"
  const bool v5 = line.find("Version 5") != std::string::npos;
  std::getline(in, line);  // title
  std::getline(in, line);  // ASCII (readLegacyHeader checked it)
  std::string tok;
  const auto upper = [](std::string t) {
    for (auto& ch : t) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    return t;
  };
  const auto bad = [&](const std::string& what) {
    return errorf("'", path, "': inconsistent legacy cell data: ", what);
  };
  const auto integer = [&](const char* what) {
    int64_t v;
    if (!(in >> v)) throw bad(std::string("expected an integer (") + what + ")");
    return v;
  };
  int64_t points = -1, cells = -1;
  std::set<std::string> polySections;
  while (in >> tok) {
    const std::string key = upper(tok);
    // VTK matches keywords by prefix ("CELLSX 3" is read as CELLS): refuse such words.
    for (const char* k : {"POINTS", "CELLS", "CELL_TYPES", "VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"})
      if (key.starts_with(k) && key != k) throw bad("unknown keyword '" + tok + "'");
    // Polydata: up to four cell sections of the CELLS layout, each once, after POINTS.
    const bool polySection =
        polyData && (key == "VERTICES" || key == "LINES" || key == "POLYGONS" || key == "TRIANGLE_STRIPS");
    if (polySection) {
      if (points < 0) throw bad(key + " before POINTS");
      if (!polySections.insert(key).second) throw bad("a second " + key + " section");
      cells = -1;
    } else if (polyData && (key == "CELLS" || key == "CELL_TYPES")) {
      throw bad("unknown keyword '" + tok + "' in polydata");
    }
    if (key == "DATASET") {
      in >> tok;  // the type (readLegacyHeader read it)
      continue;
    }
    if (key == "METADATA") {  // VTK 5+ array metadata: up to an empty line
      std::getline(in, line);
      while (std::getline(in, line) && line.find_first_not_of(" \t\r") != std::string::npos) {
      }
      continue;
    }
    // VTK 9.1 also reads the three sections out of order, repeated, or CELLS before any
    // POINTS, and writes through a null buffer on some of those (fuzz_vtk): the format's
    // order is POINTS, CELLS, CELL_TYPES, each once.
    if (key == "POINTS" && points >= 0) throw bad("a second POINTS section");
    if (key == "CELLS" && (points < 0 || cells >= 0))
      throw bad(points < 0 ? "CELLS before POINTS" : "a second CELLS section");
    if (key == "CELL_TYPES" && cells < 0) throw bad("CELL_TYPES before CELLS");
    if (key == "POINTS") {
      points = integer("POINTS count");
      if (points < 0) throw bad("negative POINTS count");
      in >> tok;  // type
      for (int64_t i = 0; i < 3 * points; ++i) {  // numbers only: a keyword here means too few
        char* end = nullptr;
        if (!(in >> tok) || (std::strtod(tok.c_str(), &end), *end != '\0'))
          throw bad("POINTS has fewer than 3 x " + std::to_string(points) + " coordinates");
      }
    } else if (key == "CELLS" || polySection) {
      cells = integer("CELLS count");
      const int64_t size = integer("CELLS size");
      if (cells < 0 || size < 0) throw bad("negative CELLS counts");
      const auto id = [&]() {
        const int64_t v = integer("point id");
        if (v < 0 || v >= points) throw bad("point id " + std::to_string(v) + " of " + std::to_string(points) + " points");
      };
      if (!v5) {
        int64_t used = 0;
        for (int64_t c = 0; c < cells; ++c) {
          const int64_t k = integer("cell size");
          if (k < 1 || used + 1 + k > size)
            throw bad("cell " + std::to_string(c) + " does not fit the CELLS size " + std::to_string(size));
          for (int64_t j = 0; j < k; ++j) id();
          used += 1 + k;
        }
        if (used != size)
          throw bad("the cells use " + std::to_string(used) + " values, CELLS says " + std::to_string(size));
      } else {  // "CELLS offsets connectivity": OFFSETS type <offsets>, CONNECTIVITY type <ids>
        if (!(in >> tok) || upper(tok) != "OFFSETS" || !(in >> tok)) throw bad("OFFSETS expected after CELLS");
        int64_t last = 0;
        for (int64_t i = 0; i < cells; ++i) {
          const int64_t o = integer("offset");
          if ((i == 0 && o != 0) || o < last || o > size) throw bad("offsets not increasing from 0 to the size");
          last = o;
        }
        if (cells > 0 && last != size) throw bad("the last offset is not the connectivity size");
        if (!(in >> tok) || upper(tok) != "CONNECTIVITY" || !(in >> tok)) throw bad("CONNECTIVITY expected");
        for (int64_t i = 0; i < size; ++i) id();
        cells = std::max<int64_t>(0, cells - 1);  // n + 1 offsets for n cells
      }
    } else if (key == "CELL_TYPES") {
      const int64_t n = integer("CELL_TYPES count");
      if (n != cells) throw bad("CELL_TYPES lists " + std::to_string(n) + " types for " + std::to_string(cells) + " cells");
      return;
    } else if (key.starts_with("POINT_DATA") || key.starts_with("CELL_DATA")) {
      return;  // VTK reads the attributes and stops: no cells after them
    } else if (key.starts_with("FIELD")) {
      throw bad("FIELD data before the cells is not supported");
    } else {
      throw bad("unknown keyword '" + tok + "'");
    }
  }
}

// An ASCII rectilinear grid's coordinates walked before VTK reads them: DIMENSIONS, then
// X_, Y_ and Z_COORDINATES, each with its axis' count of numbers. VTK matches keywords by
// prefix and dereferences a coordinate array it never found (a fuzz finding:
// "fieldY_COORDINATES" crashed vtkRectilinearGridReader).
void checkLegacyRectilinear(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line, tok;
  std::getline(in, line);  // "# vtk DataFile Version X.Y"
  std::getline(in, line);  // title
  const auto upper = [](std::string t) {
    for (auto& ch : t) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    return t;
  };
  const auto bad = [&](const std::string& what) {
    return errorf("'", path, "': inconsistent rectilinear grid: ", what);
  };
  while (in >> tok) {
    const std::string key = upper(tok);
    if (key == "BINARY") return;
    if (key != "DIMENSIONS") continue;
    int64_t dims[3];
    for (int64_t& d : dims)
      if (!(in >> d) || d < 1) throw bad("DIMENSIONS needs three positive integers");
    const char* names[3] = {"X_COORDINATES", "Y_COORDINATES", "Z_COORDINATES"};
    for (int a = 0; a < 3; ++a) {
      if (!(in >> tok) || upper(tok) != names[a])
        throw bad(std::string(names[a]) + " expected, found '" + tok + "'");
      int64_t n = -1;
      if (!(in >> n) || n != dims[a] || !(in >> tok))
        throw bad(std::string(names[a]) + " must list " + std::to_string(dims[a]) + " values of a type");
      for (int64_t i = 0; i < n; ++i) {
        char* end = nullptr;
        if (!(in >> tok) || (std::strtod(tok.c_str(), &end), *end != '\0'))
          throw bad(std::string(names[a]) + " has fewer than " + std::to_string(n) + " numbers");
      }
    }
    return;
  }
}

void checkLegacySizes(const std::string& path, const LegacyHeader& h, const LoadOptions& options) {
  const uint64_t bytesOnDisk = fileSize(path);
  // Binary: at least one byte per value; ASCII: at least two ("0 "). A claimed count that
  // cannot fit in the file is a lie or a truncation.
  const uint64_t minBytesPerValue = h.binary ? 1 : 2;
  if (h.dimsPoints && h.dimsPoints * minBytesPerValue > bytesOnDisk)
    throw errorf("'", path, "': DIMENSIONS claim ", h.dimsPoints, " points but the file has only ",
                 bytesOnDisk, " bytes (truncated or wrong header)");
  if (h.points && h.points * 3 * minBytesPerValue > bytesOnDisk)
    throw errorf("'", path, "': POINTS claims ", h.points, " points but the file has only ",
                 bytesOnDisk, " bytes (truncated or wrong header)");
  checkBudget(path, std::max(h.dimsPoints * 4, h.points * 24), options, "the claimed points");
}

// The header fields VTK's NIfTI reader trusts, checked first: it reads past its type
// table on an unknown datatype (found by tests/fuzz/fuzz_nifti) and takes any dims. Plain
// and gzip files alike (gzread passes uncompressed files through).
void checkNiftiHeader(const std::string& path) {
  unsigned char h[544] = {};
  int n = 0;
  if (gzFile f = gzopen(path.c_str(), "rb")) {
    n = gzread(f, h, sizeof h);
    gzclose(f);
  }
  if (n < 348) throw errorf("'", path, "': too short for a NIfTI header (", std::max(n, 0), " bytes)");
  int32_t size;
  std::memcpy(&size, h, 4);
  const bool swap = size != 348 && size != 540;
  if (swap) size = int32_t(__builtin_bswap32(uint32_t(size)));
  if (size != 348 && size != 540)
    throw errorf("'", path, "' is not a NIfTI file (sizeof_hdr is neither 348 nor 540)");
  const bool v2 = size == 540;
  if (v2 && n < 540) throw errorf("'", path, "': too short for a NIfTI-2 header (", n, " bytes)");
  const auto get = [&](size_t off, auto v) {
    std::memcpy(&v, h + off, sizeof v);
    if (swap) {
      unsigned char b[sizeof v];
      std::memcpy(b, &v, sizeof v);
      std::reverse(b, b + sizeof v);
      std::memcpy(&v, b, sizeof v);
    }
    return v;
  };
  const char* magic = reinterpret_cast<const char*>(h + (v2 ? 4 : 344));
  if (std::memcmp(magic, v2 ? "ni2" : "ni1", 4) == 0)
    throw errorf("'", path, "': a NIfTI header of a .hdr/.img pair; only single-file NIfTI (.nii) is supported");
  if (std::memcmp(magic, v2 ? "n+2" : "n+1", 4) != 0)
    throw errorf("'", path, "': no NIfTI magic \"", v2 ? "n+2" : "n+1", "\" (Analyze 7.5 files are not supported)");
  const int datatype = get(v2 ? 12 : 70, int16_t(0)), bitpix = get(v2 ? 14 : 72, int16_t(0));
  static const std::map<int, int> kBits = {{2, 8},    {4, 16},   {8, 32},   {16, 32}, {64, 64},
                                           {256, 8}, {512, 16}, {768, 32}, {1024, 64}, {1280, 64}};
  const auto type = kBits.find(datatype);
  if (type == kBits.end())
    throw errorf("'", path, "': NIfTI datatype ", datatype,
                 " is not supported (scalar integer and floating-point types only)");
  if (bitpix != type->second)
    throw errorf("'", path, "': bitpix ", bitpix, " does not match datatype ", datatype, " (", type->second, " bits)");
  int64_t dim[8];
  for (int i = 0; i < 8; ++i) dim[i] = v2 ? get(16 + 8 * i, int64_t(0)) : get(40 + 2 * i, int16_t(0));
  if (dim[0] < 1 || dim[0] > 7) throw errorf("'", path, "': NIfTI dim[0] = ", dim[0], " (must be 1..7)");
  for (int i = 1; i <= dim[0]; ++i)
    if (dim[i] < 1 || dim[i] > (int64_t(1) << 31))
      throw errorf("'", path, "': NIfTI dim[", i, "] = ", dim[i], " (must be 1..2^31)");
  const double voxOffset = v2 ? double(get(168, int64_t(0))) : double(get(108, 0.0f));
  if (!std::isfinite(voxOffset) || voxOffset < size || voxOffset > double(int64_t(1) << 40))
    throw errorf("'", path, "': NIfTI vox_offset ", voxOffset, " lies outside the file's possible range");
}

}  // namespace

std::string& vtkThreadErrors() { return tlsVtkErrors; }

void checkXmlComponents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(size_t(4) << 20, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(size_t(in.gcount()));
  const size_t appended = head.find("<AppendedData");
  if (appended != std::string::npos) head.resize(appended);
  const std::string key = "NumberOfComponents=";
  for (size_t at = head.find(key); at != std::string::npos; at = head.find(key, at + key.size())) {
    size_t v = at + key.size();
    if (v < head.size() && (head[v] == '"' || head[v] == '\'')) ++v;
    size_t end = v;
    while (end < head.size() && end - v < 12 && std::isdigit(static_cast<unsigned char>(head[end]))) ++end;
    const std::string digits = head.substr(v, end - v);
    const bool closed = end < head.size() && (head[end] == '"' || head[end] == '\'');
    if (digits.empty() || !closed || digits.size() > 5 || std::stoi(digits) < 1 || std::stoi(digits) > kMaxXmlComponents)
      throw errorf("'", path, "': NumberOfComponents=\"", head.substr(v, std::min<size_t>(24, head.size() - v)),
                   "...\" is not an integer in 1..", kMaxXmlComponents);
  }
}

void installVtkOutputWindow() {
  static std::once_flag once;
  std::call_once(once, [] {
    vtkNew<CapturingOutputWindow> window;
    vtkOutputWindow::SetInstance(window);
    vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
  });
}

std::vector<Vec3d> pointsOf(vtkPoints* pts, const std::string& path) {
  if (!pts || pts->GetNumberOfPoints() == 0) throw errorf("'", path, "' has no points");
  std::vector<Vec3d> out(size_t(pts->GetNumberOfPoints()));
  for (size_t i = 0; i < out.size(); ++i) {
    double p[3];
    pts->GetPoint(vtkIdType(i), p);
    out[i] = {p[0], p[1], p[2]};
  }
  return out;
}

std::vector<MeshField> pointFields(vtkPointData* pd, long long np, const std::string& path) {
  std::vector<MeshField> fields;
  for (int a = 0; pd && a < pd->GetNumberOfArrays(); ++a) {
    vtkDataArray* arr = pd->GetArray(a);
    if (!arr) continue;
    const std::string base = arr->GetName() && *arr->GetName() ? arr->GetName() : "field" + std::to_string(a);
    if (arr->GetNumberOfTuples() != np)
      throw errorf("'", path, "': point array '", base, "' has ", arr->GetNumberOfTuples(), " values for ", np,
                   " points");
    const int comps = arr->GetNumberOfComponents();
    for (int c = 0; c < comps; ++c) {
      MeshField f{comps == 1 ? base : base + "[" + std::to_string(c) + "]", {}};
      f.values.resize(size_t(np));
      for (vtkIdType i = 0; i < np; ++i) f.values[size_t(i)] = float(arr->GetComponent(i, c));
      fields.push_back(std::move(f));
    }
  }
  return fields;
}

void checkBudget(const std::string& path, uint64_t bytes, const LoadOptions& options, const char* what) {
  if (bytes > options.budget())
    throw BudgetError(errorf("'", path, "': ", what, " need ", formatBytes(bytes),
                 ", over the memory budget of ", formatBytes(options.budget())).what());
}

Volume loadNifti(const std::string& path, const LoadOptions& options) {
  fileSize(path);  // clear error for a missing file
  checkNiftiHeader(path);
  vtkNew<vtkNIFTIImageReader> reader;
  reader->SetFileName(path.c_str());
  runVtk(path, "NIfTI header", [&] {
    if (!reader->CanReadFile(path.c_str())) throw errorf("'", path, "' is not a NIfTI file");
    reader->UpdateInformation();
  });
  vtkNIFTIImageHeader* hdr = reader->GetNIFTIHeader();
  const int64_t nt = hdr->GetDim(0) >= 4 ? std::max<int64_t>(1, hdr->GetDim(4)) : 1;
  if (hdr->GetDim(0) >= 5 && hdr->GetDim(5) > 1)
    throw errorf("'", path, "': vector-valued NIfTI (dim[5] = ", hdr->GetDim(5),
                 ") is not supported");
  int ext[6];
  reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), ext);
  const uint64_t points = extentPoints(ext);
  const uint64_t voxelBytes = uint64_t(std::max(1, hdr->GetBitPix() / 8));
  checkBudget(path, points * voxelBytes * uint64_t(nt), options, "the voxels");
  // Refuse files whose data would be shorter than the header claims, before reading. Only
  // possible for uncompressed files; VTK itself reports short gzip streams.
  if (!path.ends_with(".gz")) {
    const uint64_t need = uint64_t(hdr->GetVoxOffset()) + points * voxelBytes * uint64_t(nt);
    if (fileSize(path) < need)
      throw errorf("'", path, "': the header describes ", need, " bytes but the file has ",
                   fileSize(path), " (truncated)");
  }
  if (nt > 1) reader->TimeAsVectorOn();
  runVtk(path, "NIfTI voxels", [&] { reader->Update(); });
  vtkImageData* img = reader->GetOutput();
  if (!img || !img->GetPointData()->GetScalars())
    throw errorf("'", path, "': no voxel data could be read");

  Volume vol = volumeFromImage(img, path);
  // One field; 4D files (time as vector components) become time steps.
  vol.fields.clear();
  vtkDataArray* scalars = img->GetPointData()->GetScalars();
  Field f{"intensity", ScalarType::kUint8, {}};
  for (int c = 0; c < scalars->GetNumberOfComponents(); ++c)
    f.steps.push_back(fieldFromArray(scalars, c, vol.notes, "intensity"));
  f.type = f.steps.front().type();
  vol.fields.push_back(std::move(f));

  switch (hdr->GetXYZTUnits() & 0x07) {
    case 1: vol.unit = "m"; break;
    case 2: vol.unit = "mm"; break;
    case 3: vol.unit = "um"; break;
    default:
      // Unknown unit: files placed in a scanner or template space (qform/sform code > 0)
      // are in millimetres by convention (MNI, Talairach, scanner coordinates).
      if (hdr->GetQFormCode() > 0 || hdr->GetSFormCode() > 0) {
        vol.unit = "mm";
        vol.notes.push_back("xyzt_units gives no spatial unit; assuming mm (the file has a qform/sform space)");
      }
      break;
  }
  // The physical frame: the sform if it has a code, else the qform (as NIfTI readers choose),
  // through VTK's matrices, which map VTK's data coordinates (index * spacing, slices already
  // reversed for qfac -1) to NIfTI's RAS coordinates.
  const auto apply = [&](const char* name, int code, vtkMatrix4x4* m) {
    if (!m) return false;
    Mat3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[j][i] = m->GetElement(i, j);
    std::string note;
    vol.worldFromGrid = rigidTransform(r, Vec3d(m->GetElement(0, 3), m->GetElement(1, 3), m->GetElement(2, 3)), note);
    vol.space = "RAS";
    std::ostringstream s;
    s << name << " (code " << code << ") applied: world = RAS millimetres" << note << "; rows:";
    for (int i = 0; i < 3; ++i)
      s << " [" << m->GetElement(i, 0) << " " << m->GetElement(i, 1) << " " << m->GetElement(i, 2) << " | "
        << m->GetElement(i, 3) << "]";
    vol.notes.push_back(s.str());
    return true;
  };
  bool placed = false;
  if (hdr->GetSFormCode() > 0) placed = apply("sform", hdr->GetSFormCode(), reader->GetSFormMatrix());
  if (!placed && hdr->GetQFormCode() > 0) placed = apply("qform", hdr->GetQFormCode(), reader->GetQFormMatrix());
  if (!placed) vol.notes.push_back("no qform / sform: world coordinates are the voxel axes times the spacing");
  if (reader->GetQFac() < 0) vol.notes.push_back("qfac = -1: slice order reversed (as VTK reads it)");
  const double slope = hdr->GetSclSlope(), inter = hdr->GetSclInter();
  if (slope != 0.0 && (slope != 1.0 || inter != 0.0))
    vol.notes.push_back("scl_slope " + formatNumber(slope) + ", scl_inter " + formatNumber(inter) +
                        " not applied (values are the stored ones)");
  vol.validate();
  return vol;
}

std::string vtkVersion() { return vtkVersion::GetVTKVersion(); }

DataSet loadVtkFile(const std::string& path, const LoadOptions& options) {
  fileSize(path);
  const auto ends = [&](const char* ext) { return path.ends_with(ext); };
  DataSet out;
  if (ends(".vti")) {
    vtkNew<vtkXMLImageDataReader> reader;
    reader->SetFileName(path.c_str());
    runVtk(path, "image data header", [&] { reader->UpdateInformation(); });
    int ext[6];
    reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), ext);
    checkBudget(path, extentPoints(ext) * 4, options, "the grid points");
    runVtk(path, "image data", [&] { reader->Update(); });
    auto vol = std::make_shared<Volume>(volumeFromImage(reader->GetOutput(), path));
    vol->validate();
    out.volume = vol;
  } else if (ends(".vtr")) {
    vtkNew<vtkXMLRectilinearGridReader> reader;
    reader->SetFileName(path.c_str());
    runVtk(path, "rectilinear grid header", [&] { reader->UpdateInformation(); });
    int ext[6];
    reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), ext);
    checkBudget(path, extentPoints(ext) * 4, options, "the grid points");
    runVtk(path, "rectilinear grid", [&] { reader->Update(); });
    auto vol = std::make_shared<Volume>(volumeFromRectilinear(reader->GetOutput(), path));
    vol->validate();
    out.volume = vol;
  } else if (ends(".vtu")) {
    vtkNew<vtkXMLUnstructuredGridReader> reader;
    reader->SetFileName(path.c_str());
    readXmlWithinBudget(*reader, path, "unstructured grid", 32, options);
    out.mesh = std::make_shared<TetMesh>(meshFromUnstructured(reader->GetOutput(), path));
  } else if (ends(".vtp")) {
    out = loadSurfaceFile(path, options);
  } else if (ends(".vtk")) {
    const LegacyHeader h = readLegacyHeader(path);
    checkLegacySizes(path, h, options);
    if (h.dataset == "STRUCTURED_POINTS") {
      vtkNew<vtkStructuredPointsReader> reader;
      reader->SetFileName(path.c_str());
      runVtk(path, "structured points", [&] { reader->Update(); });
      auto vol = std::make_shared<Volume>(volumeFromImage(reader->GetOutput(), path));
      vol->validate();
      out.volume = vol;
    } else if (h.dataset == "RECTILINEAR_GRID") {
      if (!h.binary) checkLegacyRectilinear(path);
      vtkNew<vtkRectilinearGridReader> reader;
      reader->SetFileName(path.c_str());
      runVtk(path, "rectilinear grid", [&] { reader->Update(); });
      auto vol = std::make_shared<Volume>(volumeFromRectilinear(reader->GetOutput(), path));
      vol->validate();
      out.volume = vol;
    } else if (h.dataset == "UNSTRUCTURED_GRID") {
      if (!h.binary) checkLegacyCells(path, false);
      vtkNew<vtkUnstructuredGridReader> reader;
      reader->SetFileName(path.c_str());
      runVtk(path, "unstructured grid", [&] { reader->Update(); });
      out.mesh = std::make_shared<TetMesh>(meshFromUnstructured(reader->GetOutput(), path));
    } else if (h.dataset == "POLYDATA") {
      // Binary legacy polydata is not walked before VTK reads it, and VTK's reader crashes on
      // corrupt ones (fuzz_surface): refused; .vtp (or ASCII) carries the same.
      if (h.binary)
        throw errorf("'", path, "': binary legacy POLYDATA is not supported; write it as .vtp or as ASCII");
      checkLegacyCells(path, true);
      vtkNew<vtkPolyDataReader> reader;
      reader->SetFileName(path.c_str());
      runVtk(path, "polydata", [&] { reader->Update(); });
      out.surface = std::make_shared<TriMesh>(surfaceFromPolyData(reader->GetOutput(), path));
    } else {
      throw errorf("'", path, "': legacy VTK dataset type '", h.dataset,
                   "' is not supported (STRUCTURED_POINTS, RECTILINEAR_GRID, UNSTRUCTURED_GRID, POLYDATA)");
    }
  } else {
    throw errorf("'", path, "': unknown VTK file extension (.vti, .vtr, .vtu, .vtp, .vtk)");
  }
  return out;
}

}  // namespace rs

namespace rs {

PointStep readVtkPointStep(const std::string& path, const LoadOptions& options) {
  fileSize(path);
  vtkNew<vtkXMLPolyDataReader> reader;
  reader->SetFileName(path.c_str());
  readXmlWithinBudget(*reader, path, "polydata", 16, options);
  vtkPolyData* pd = reader->GetOutput();
  vtkPoints* pts = pd ? pd->GetPoints() : nullptr;
  if (!pts || pts->GetNumberOfPoints() == 0) throw errorf("'", path, "' has no points");
  const vtkIdType n = pts->GetNumberOfPoints();
  if (uint64_t(n) > PointSet::kMaxCount) throw errorf("'", path, "': ", n, " points, more than ", PointSet::kMaxCount);
  PointStep st;
  st.xyz.resize(size_t(n) * 3);
  for (vtkIdType i = 0; i < n; ++i) {
    double p[3];
    pts->GetPoint(i, p);
    for (int c = 0; c < 3; ++c) {
      if (std::isinf(p[c])) throw errorf("'", path, "': point ", i, " is infinite");
      st.xyz[size_t(i) * 3 + size_t(c)] = float(p[c]);
    }
  }
  vtkPointData* data = pd->GetPointData();
  for (int a = 0; data && a < data->GetNumberOfArrays(); ++a) {
    vtkDataArray* arr = data->GetArray(a);
    if (!arr) continue;  // string arrays and the like
    const std::string name = arr->GetName() && *arr->GetName() ? arr->GetName() : "field" + std::to_string(a);
    if (arr->GetNumberOfTuples() != n)
      throw errorf("'", path, "': point array '", name, "' has ", arr->GetNumberOfTuples(), " values for ", n, " points");
    const int comps = arr->GetNumberOfComponents();
    std::string l = name;
    for (char& ch : l) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (comps == 1 && (l == "id" || l == "ids" || l == "particleid" || l == "particle_id" || l == "pid") && st.ids.empty()) {
      st.ids.resize(size_t(n));
      for (vtkIdType i = 0; i < n; ++i) {
        const double v = arr->GetComponent(i, 0);
        if (!(v == std::floor(v)) || std::abs(v) > 9e15)
          throw errorf("'", path, "': id array '", name, "': ", v, " at point ", i, " is not an integer");
        st.ids[size_t(i)] = int64_t(v);
      }
      continue;
    }
    if (comps != 1 && comps != 3) continue;  // tensors and 2-vectors are not attributes of particles
    PointAttribute at{name, comps, std::vector<float>(size_t(n) * size_t(comps))};
    for (vtkIdType i = 0; i < n; ++i)
      for (int c = 0; c < comps; ++c) at.values[size_t(i) * size_t(comps) + size_t(c)] = float(arr->GetComponent(i, c));
    st.attributes.push_back(std::move(at));
  }
  return st;
}

}  // namespace rs
