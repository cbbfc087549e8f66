// raystream info FILE: what a data set holds.
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data/loaders/hdf5_volume.h"
#include "data/point_set.h"

#include "cli/commands.h"
#include "data/bricked_volume.h"
#include "data/source.h"
#include "util/args.h"
#include "util/format.h"

namespace rs {
namespace {

std::string spacingText(const Volume& v) {
  std::ostringstream s;
  bool allRegular = true;
  for (int a = 0; a < 3; ++a) allRegular = allRegular && v.regular(a);
  const std::string unit = v.unit.empty() ? "" : " " + v.unit;
  if (!allRegular) {
    s << "non-uniform (rectilinear):";
    for (int a = 0; a < 3; ++a) {
      double lo = kInf, hi = 0;
      for (size_t i = 1; i < v.planes[a].size(); ++i) {
        const double d = v.planes[a][i] - v.planes[a][i - 1];
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      s << " " << "xyz"[a] << " " << formatNumber(lo) << ".." << formatNumber(hi);
    }
    return s.str() + unit;
  }
  double sp[3];
  for (int a = 0; a < 3; ++a) sp[a] = (v.planes[a].back() - v.planes[a].front()) / double(v.dims[a] - 1);
  const bool iso = std::abs(sp[0] - sp[1]) <= 1e-9 * sp[0] && std::abs(sp[0] - sp[2]) <= 1e-9 * sp[0];
  if (iso) return formatNumber(sp[0]) + unit;
  return formatNumber(sp[0]) + " x " + formatNumber(sp[1]) + " x " + formatNumber(sp[2]) + unit;
}

void printVolume(const Volume& v) {
  const Box3d b = v.bounds();
  std::printf("source:   %s\n", v.source.c_str());
  std::printf("kind:     grid\n");
  std::printf("dims:     %lld x %lld x %lld points (%lld cells)\n", (long long)v.dims[0],
              (long long)v.dims[1], (long long)v.dims[2], (long long)v.cellCount());
  std::printf("spacing:  %s\n", spacingText(v).c_str());
  std::printf("bounds:   [%s, %s] x [%s, %s] x [%s, %s]%s\n", formatNumber(b.lo.x).c_str(),
              formatNumber(b.hi.x).c_str(), formatNumber(b.lo.y).c_str(), formatNumber(b.hi.y).c_str(),
              formatNumber(b.lo.z).c_str(), formatNumber(b.hi.z).c_str(),
              v.unit.empty() ? "" : (" " + v.unit).c_str());
  if (v.worldFromGrid) {
    const Box3d w = v.worldBounds();
    std::printf("world:    [%s, %s] x [%s, %s] x [%s, %s]%s%s\n", formatNumber(w.lo.x).c_str(),
                formatNumber(w.hi.x).c_str(), formatNumber(w.lo.y).c_str(), formatNumber(w.hi.y).c_str(),
                formatNumber(w.lo.z).c_str(), formatNumber(w.hi.z).c_str(), v.unit.empty() ? "" : (" " + v.unit).c_str(),
                v.space.empty() ? " (the grid placed by its transform)" : (" (" + v.space + ": x right, y anterior, z superior)").c_str());
  }
  std::printf("fields:\n");
  for (const Field& f : v.fields) {
    const ValueRange& r = f.steps.front().range();
    std::printf("  %-16s %-8s range %s .. %s", f.name.c_str(), scalarName(f.type),
                formatNumber(r.min).c_str(), formatNumber(r.max).c_str());
    if (r.nonFinite) std::printf(", %llu non-finite", (unsigned long long)r.nonFinite);
    std::printf(", %zu time step%s\n", f.steps.size(), f.steps.size() == 1 ? "" : "s");
  }
  const MemoryReport m = v.memory();
  std::printf("memory:   %s (%s owned, %s memory-mapped)\n", formatBytes(m.total()).c_str(),
              formatBytes(m.ownedBytes).c_str(), formatBytes(m.mappedBytes).c_str());
  for (const std::string& n : v.notes) std::printf("note:     %s\n", n.c_str());
}

void printMesh(const TetMesh& m) {
  const Box3d b = m.bounds();
  size_t boundary = 0, degenerate = 0, inverted = 0;
  for (const auto& nb : m.neighbors)
    for (int32_t x : nb) boundary += x < 0;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    const double vol = m.signedVolume(t);
    degenerate += vol == 0.0;
    inverted += vol < 0.0;
  }
  std::printf("source:   %s\n", m.source.c_str());
  std::printf("kind:     tetrahedral mesh\n");
  std::printf("tets:     %zu (%zu boundary faces, %zu degenerate, %zu inverted)\n", m.tets.size(), boundary,
              degenerate, inverted);
  std::printf("points:   %zu\n", m.points.size());
  std::printf("bounds:   [%s, %s] x [%s, %s] x [%s, %s]\n", formatNumber(b.lo.x).c_str(),
              formatNumber(b.hi.x).c_str(), formatNumber(b.lo.y).c_str(), formatNumber(b.hi.y).c_str(),
              formatNumber(b.lo.z).c_str(), formatNumber(b.hi.z).c_str());
  std::printf("fields:\n");
  for (const MeshField& f : m.fields) {
    const ValueRange r = f.range();
    std::printf("  %-16s float32  range %s .. %s\n", f.name.c_str(), formatNumber(r.min).c_str(),
                formatNumber(r.max).c_str());
  }
  const MemoryReport mem = m.memory();
  std::printf("memory:   %s\n", formatBytes(mem.total()).c_str());
  for (const std::string& n : m.notes) std::printf("note:     %s\n", n.c_str());
}

void printSurface(const TriMesh& m) {
  const Box3d b = m.bounds();
  std::printf("source:    %s\n", m.source.c_str());
  std::printf("kind:      triangle surface\n");
  std::printf("triangles: %zu (%zu degenerate)\n", m.triangles.size(), m.degenerateCount());
  std::printf("points:    %zu\n", m.points.size());
  std::printf("bounds:    [%s, %s] x [%s, %s] x [%s, %s]\n", formatNumber(b.lo.x).c_str(),
              formatNumber(b.hi.x).c_str(), formatNumber(b.lo.y).c_str(), formatNumber(b.hi.y).c_str(),
              formatNumber(b.lo.z).c_str(), formatNumber(b.hi.z).c_str());
  std::printf("fields:%s\n", m.fields.empty() ? "    (none)" : "");
  for (const MeshField& f : m.fields) {
    const ValueRange r = f.range();
    std::printf("  %-16s float32  range %s .. %s\n", f.name.c_str(), formatNumber(r.min).c_str(),
                formatNumber(r.max).c_str());
  }
  std::printf("memory:    %s\n", formatBytes(m.memory().total()).c_str());
  for (const std::string& n : m.notes) std::printf("note:      %s\n", n.c_str());
}

nlohmann::json volumeJson(const Volume& v) {
  nlohmann::json j;
  j["source"] = v.source;
  j["kind"] = "grid";
  j["dims"] = {v.dims[0], v.dims[1], v.dims[2]};
  j["unit"] = v.unit;
  j["regular"] = {v.regular(0), v.regular(1), v.regular(2)};
  nlohmann::json spacing = nlohmann::json::array();
  for (int a = 0; a < 3; ++a) spacing.push_back((v.planes[a].back() - v.planes[a].front()) / double(v.dims[a] - 1));
  j["spacing"] = spacing;
  const Box3d b = v.bounds();
  j["bounds"] = {{b.lo.x, b.lo.y, b.lo.z}, {b.hi.x, b.hi.y, b.hi.z}};
  if (v.worldFromGrid) {
    const Mat4d& m = *v.worldFromGrid;
    for (int r = 0; r < 4; ++r) j["world_from_grid"].push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
    const Box3d w = v.worldBounds();
    j["world_bounds"] = {{w.lo.x, w.lo.y, w.lo.z}, {w.hi.x, w.hi.y, w.hi.z}};
  }
  if (!v.space.empty()) j["space"] = v.space;
  for (const Field& f : v.fields) {
    const ValueRange& r = f.steps.front().range();
    j["fields"].push_back({{"name", f.name}, {"type", scalarName(f.type)}, {"min", r.min}, {"max", r.max},
                           {"non_finite", r.nonFinite}, {"time_steps", f.steps.size()}});
  }
  const MemoryReport m = v.memory();
  j["memory"] = {{"owned_bytes", m.ownedBytes}, {"mapped_bytes", m.mappedBytes}};
  j["notes"] = v.notes;
  return j;
}

// What tet meshes and surfaces report alike: points, bounds, per-point fields, memory, notes.
template <typename Mesh>
void meshTail(nlohmann::json& j, const Mesh& m) {
  j["points"] = m.points.size();
  const Box3d b = m.bounds();
  j["bounds"] = {{b.lo.x, b.lo.y, b.lo.z}, {b.hi.x, b.hi.y, b.hi.z}};
  j["fields"] = nlohmann::json::array();
  for (const MeshField& f : m.fields) {
    const ValueRange r = f.range();
    j["fields"].push_back({{"name", f.name}, {"type", "float32"}, {"min", r.min}, {"max", r.max}});
  }
  j["memory"] = {{"owned_bytes", m.memory().ownedBytes}, {"mapped_bytes", 0}};
  j["notes"] = m.notes;
}

nlohmann::json meshJson(const TetMesh& m) {
  nlohmann::json j;
  j["source"] = m.source;
  j["kind"] = "tetmesh";
  j["tets"] = m.tets.size();
  meshTail(j, m);
  return j;
}

nlohmann::json surfaceJson(const TriMesh& m) {
  nlohmann::json j;
  j["source"] = m.source;
  j["kind"] = "surface";
  j["triangles"] = m.triangles.size();
  j["degenerate_triangles"] = m.degenerateCount();
  meshTail(j, m);
  return j;
}

nlohmann::json pointsJson(const PointSet& p) {
  nlohmann::json j;
  j["source"] = p.source;
  j["kind"] = "points";
  j["count"] = p.count;
  j["steps"] = p.steps;
  j["times"] = p.times;
  j["matched_by_id"] = p.matchedById;
  const Box3d b = p.bounds();
  j["bounds"] = {{b.lo.x, b.lo.y, b.lo.z}, {b.hi.x, b.hi.y, b.hi.z}};
  j["attributes"] = nlohmann::json::array();
  for (const PointAttribute& a : p.attributes)
    j["attributes"].push_back({{"name", a.name}, {"components", a.components}, {"min", a.lo}, {"max", a.hi}});
  j["memory"] = {{"owned_bytes", p.memory().ownedBytes}, {"mapped_bytes", 0}};
  j["notes"] = p.notes;
  return j;
}

void printPoints(const PointSet& p) {
  const Box3d b = p.bounds();
  std::printf("source:     %s\n", p.source.c_str());
  std::printf("kind:       point set\n");
  std::printf("particles:  %u per step%s\n", p.count, p.matchedById ? " (matched across steps by id)" : "");
  std::printf("steps:      %d", p.steps);
  if (p.steps > 1) std::printf(" (times %s .. %s)", formatNumber(p.times.front()).c_str(), formatNumber(p.times.back()).c_str());
  std::printf("\nbounds:     [%s, %s] x [%s, %s] x [%s, %s]\n", formatNumber(b.lo.x).c_str(), formatNumber(b.hi.x).c_str(),
              formatNumber(b.lo.y).c_str(), formatNumber(b.hi.y).c_str(), formatNumber(b.lo.z).c_str(), formatNumber(b.hi.z).c_str());
  std::printf("attributes:%s\n", p.attributes.empty() ? " (none)" : "");
  for (const PointAttribute& a : p.attributes)
    std::printf("  %-16s %-7s range %s .. %s\n", a.name.c_str(), a.components == 3 ? "vector" : "scalar",
                formatNumber(a.lo).c_str(), formatNumber(a.hi).c_str());
  std::printf("memory:     %s\n", formatBytes(p.memory().total()).c_str());
  for (const std::string& n : p.notes) std::printf("note:       %s\n", n.c_str());
}

bool isPointFile(const std::string& path) {
  std::string l = path;
  for (char& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const char* e : {".csv", ".txt", ".vtp.series"})
    if (l.ends_with(e)) return true;
  // HDF5 holds either: point sets have an H5MD /particles group or a positions dataset.
  if (l.ends_with(".h5") || l.ends_with(".hdf5")) return hdf5IsPointFile(path);
  return false;
}

}  // namespace

// Out-of-core volumes: level 0 and the levels' bricks.
nlohmann::json brickedJson(const BrickedVolume& b) {
  nlohmann::json levels = nlohmann::json::array();
  for (int k = 0; k < b.levels(); ++k)
    levels.push_back({{"level", k}, {"dims", b.level(k).dims}, {"bricks", b.level(k).bricks}});
  const BrickCacheStats s = b.stats();
  return {{"dims", b.grid().dims},     {"type", scalarName(b.type())}, {"field", b.fieldName()},
          {"range", {b.range().min, b.range().max}}, {"brick", b.brickSize()}, {"levels", levels},
          {"disk_bytes", b.bytesOnDisk()}, {"cache_budget", s.budget}};
}

void printBricked(const BrickedVolume& b) {
  const auto& d = b.grid().dims;
  std::printf("source:   %s\nkind:     grid, out of core (bricked)\n", b.source().c_str());
  std::printf("dims:     %lld x %lld x %lld points (level 0)\n", (long long)d[0], (long long)d[1], (long long)d[2]);
  std::printf("field:    %s %s, range %s .. %s\n", b.fieldName().c_str(), scalarName(b.type()),
              formatNumber(b.range().min).c_str(), formatNumber(b.range().max).c_str());
  for (int k = 0; k < b.levels(); ++k) {
    const auto& l = b.level(k);
    std::printf("level %d:  %lld x %lld x %lld points in %lld bricks of %d^3 cells\n", k, (long long)l.dims[0],
                (long long)l.dims[1], (long long)l.dims[2], (long long)l.brickCount(), b.brickSize());
  }
  std::printf("disk:     %s; cache budget %s\n", formatBytes(b.bytesOnDisk()).c_str(), formatBytes(b.stats().budget).c_str());
}

int runInfo(int argc, char** argv) {
  ArgParser args("raystream info", "raystream info FILE [--json]",
                 "Prints the grid dimensions, spacing, scalar type, value range, fields, time\n"
                 "steps and memory of a data set (the tets and points of a mesh, the triangles, points\n"
                 "and fields of a surface; the particles, steps and attributes of a point set: .csv,\n"
                 ".h5 with particles, .vtp.series, or any .vtp with --points).");
  args.positional("FILE", std::string("data file or generator spec: ") + kSupportedSources);
  args.flag("json", "print one JSON object instead of text");
  args.flag("points", "read the file as a point set (data/point_set.h), e.g. a .vtp of points");
  args.option("max-bytes", "N", "memory budget for the data set (default: 3/4 of RAM)");
  if (!args.parse(argc, argv)) return 0;
  LoadOptions options;
  if (args.has("max-bytes")) options.maxBytes = uint64_t(args.getInt("max-bytes", 0, 1, INT32_MAX)) ;
  if (args.has("points") || isPointFile(args.get("FILE"))) {
    const auto p = openPointSet(args.get("FILE"), {}, options);
    if (args.has("json")) std::printf("%s\n", pointsJson(*p).dump(2).c_str());
    else printPoints(*p);
    return 0;
  }
  const DataSet d = openData(args.get("FILE"), options);
  if (args.has("json")) {
    nlohmann::json j = d.volume ? volumeJson(*d.volume) : d.mesh ? meshJson(*d.mesh) : surfaceJson(*d.surface);
    if (d.bricked) j["bricked"] = brickedJson(*d.bricked);
    std::printf("%s\n", j.dump(2).c_str());
  } else if (d.bricked) {
    printBricked(*d.bricked);
    std::printf("top level (what slices, picks and histograms use):\n");
    printVolume(*d.volume);
  } else if (d.surface) {
    printSurface(*d.surface);
  } else if (d.volume) {
    printVolume(*d.volume);
  } else {
    printMesh(*d.mesh);
  }
  return 0;
}

}  // namespace rs
