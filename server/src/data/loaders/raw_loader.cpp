#include "data/loaders/raw_loader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "data/bricked_volume.h"
#include "data/mapped_file.h"
#include "util/error.h"
#include "util/json_reader.h"

namespace rs {
namespace {

using nlohmann::json;

struct FieldSpec {
  std::string name = "value";
  std::string file;
  ScalarType type = ScalarType::kUint8;
  uint64_t offset = 0;
  bool bigEndian = false;
  int timeSteps = 1;
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw errorf("raw volume sidecar '", path, "': ", what);
}

void checkKeys(const std::string& path, const json& j, const std::set<std::string>& allowed,
               const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
      fail(path, where + "unknown key '" + it.key() + "' (allowed: " + list + ")");
    }
  }
}

Vec3d readVec3(const std::string& path, const json& j, const char* key, Vec3d fallback) {
  if (!j.contains(key)) return fallback;
  const json& v = j[key];
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number())
    fail(path, std::string("'") + key + "' must be an array of 3 numbers");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

FieldSpec readFieldSpec(const std::string& path, const json& j, const FieldSpec& defaults) {
  FieldSpec f = defaults;
  if (j.contains("name")) {
    if (!j["name"].is_string() || j["name"].get<std::string>().empty())
      fail(path, "'name' must be a non-empty string");
    f.name = j["name"].get<std::string>();
  }
  if (j.contains("field")) {
    if (!j["field"].is_string() || j["field"].get<std::string>().empty())
      fail(path, "'field' must be a non-empty string");
    f.name = j["field"].get<std::string>();
  }
  if (j.contains("file")) {
    if (!j["file"].is_string()) fail(path, "'file' must be a string");
    f.file = j["file"].get<std::string>();
  }
  if (j.contains("type")) {
    const auto t = j["type"].is_string() ? parseScalarType(j["type"].get<std::string>())
                                         : std::nullopt;
    if (!t) fail(path, "'type' " + j["type"].dump() + " is not one of " + kScalarTypeNames);
    f.type = *t;
  } else if (!j.contains("fields")) {
    fail(path, std::string("'type' is required (one of ") + kScalarTypeNames + ")");
  }
  if (j.contains("offset")) {
    if (!j["offset"].is_number_unsigned()) fail(path, "'offset' must be a non-negative integer");
    f.offset = j["offset"].get<uint64_t>();
  }
  if (j.contains("endian")) {
    const std::string e = j["endian"].is_string() ? j["endian"].get<std::string>() : "";
    if (e != "little" && e != "big") fail(path, "'endian' must be \"little\" or \"big\"");
    f.bigEndian = e == "big";
  }
  if (j.contains("time_steps")) {
    if (!j["time_steps"].is_number_integer() || j["time_steps"].get<int64_t>() < 1 ||
        j["time_steps"].get<int64_t>() > 100000)
      fail(path, "'time_steps' must be an integer in 1..100000");
    f.timeSteps = j["time_steps"].get<int>();
  }
  return f;
}

}  // namespace

Volume loadRawVolume(const std::string& sidecarPath, const LoadOptions& options,
                     std::shared_ptr<const BrickedVolume>* bricked) {
  const std::string& path = sidecarPath;
  std::ifstream in(path);
  if (!in) throw errorf("cannot open raw volume sidecar '", path, "'");
  json j;
  try {
    j = parseJsonStream(in);
  } catch (const Error& e) {
    fail(path, std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object()) fail(path, "the top level must be a JSON object");
  checkKeys(path, j,
            {"file", "dims", "type", "spacing", "origin", "unit", "planes", "offset", "endian",
             "time_steps", "field", "fields", "world_from_grid", "space", "trees", "bricks"},
            "");

  // Grid.
  if (!j.contains("dims") || !j["dims"].is_array() || j["dims"].size() != 3)
    fail(path, "'dims' must be an array of 3 integers (grid points per axis)");
  std::array<int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) {
    const json& d = j["dims"][size_t(a)];
    if (!d.is_number_integer() || d.get<int64_t>() < 2 || d.get<int64_t>() > (1 << 20))
      fail(path, "'dims' entries must be integers in 2..1048576, got " + d.dump());
    dims[size_t(a)] = d.get<int64_t>();
  }
  const Vec3d spacing = readVec3(path, j, "spacing", Vec3d(1.0));
  const Vec3d origin = readVec3(path, j, "origin", Vec3d(0.0));
  for (int a = 0; a < 3; ++a)
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
      fail(path, "'spacing' entries must be positive and finite");

  Volume vol;
  vol.source = path;
  vol.setRegularGrid(dims, origin, spacing);
  if (j.contains("unit")) {
    if (!j["unit"].is_string()) fail(path, "'unit' must be a string");
    vol.unit = j["unit"].get<std::string>();
  }
  if (j.contains("planes")) {
    const json& p = j["planes"];
    if (!p.is_object()) fail(path, "'planes' must be an object with keys x, y, z");
    checkKeys(path, p, {"x", "y", "z"}, "planes: ");
    for (int a = 0; a < 3; ++a) {
      const std::string key(1, "xyz"[a]);
      if (!p.contains(key)) continue;
      const json& c = p[key];
      if (!c.is_array() || int64_t(c.size()) != dims[size_t(a)])
        fail(path, "'planes." + key + "' must be an array of " + std::to_string(dims[size_t(a)]) +
                       " numbers (one per grid point)");
      for (size_t i = 0; i < c.size(); ++i) {
        if (!c[i].is_number()) fail(path, "'planes." + key + "' must hold numbers");
        vol.planes[size_t(a)][i] = c[i].get<double>();
      }
    }
  }

  if (j.contains("world_from_grid")) {
    // 4 rows of 4 numbers, the last 0 0 0 1: a rigid transform (the nearest one is used).
    const json& m = j["world_from_grid"];
    const auto bad = [&] { fail(path, "'world_from_grid' must be 4 rows of 4 finite numbers, the last row 0 0 0 1"); };
    if (!m.is_array() || m.size() != 4) bad();
    Mat3d r;
    Vec3d t;
    for (int i = 0; i < 4; ++i) {
      if (!m[size_t(i)].is_array() || m[size_t(i)].size() != 4) bad();
      for (int k = 0; k < 4; ++k) {
        const json& v = m[size_t(i)][size_t(k)];
        if (!v.is_number() || !std::isfinite(v.get<double>())) bad();
        const double x = v.get<double>();
        if (i == 3) {
          if (x != (k == 3 ? 1.0 : 0.0)) bad();
        } else if (k == 3) {
          t[i] = x;
        } else {
          r[k][i] = x;
        }
      }
    }
    std::string note;
    vol.worldFromGrid = rigidTransform(r, t, note);
    if (!note.empty()) vol.notes.push_back("world_from_grid" + note);
  }
  if (j.contains("trees")) {
    if (!j["trees"].is_string() || j["trees"].get<std::string>().empty()) fail(path, "'trees' must be a folder name");
    // Written to while serving (trees built later are stored): only a folder beside the sidecar
    // or below it, never elsewhere.
    const std::filesystem::path t(j["trees"].get<std::string>());
    bool up = false;
    for (const auto& part : t) up = up || part == "..";
    if (t.is_absolute() || up) fail(path, "'trees' must be a folder beside the sidecar or below it, got " + j["trees"].dump());
    vol.treeDir = (std::filesystem::path(path).parent_path() / t).string();
  }
  if (j.contains("space")) {
    if (!j["space"].is_string() || (j["space"] != "RAS" && j["space"] != "")) fail(path, "'space' must be \"RAS\" or \"\"");
    vol.space = j["space"].get<std::string>();
  }

  if (j.contains("bricks")) {
    // Out of core (data/bricked_volume.h): the grid from here, the data from the bricks.
    if (j.contains("file") || j.contains("fields") || j.contains("trees"))
      fail(path, "a bricked volume ('bricks') has no 'file', 'fields' or 'trees'");
    if (!bricked) fail(path, "is a bricked (out-of-core) volume; this command reads only volumes that fit in memory");
    const uint64_t cache = options.brickCacheBytes ? options.brickCacheBytes : options.budget() / 2;
    auto b = BrickedVolume::open(path, j["bricks"].dump(), vol, cache, options.budget());
    *bricked = b;
    return *b->proxy();
  }

  // Fields.
  const std::string defaultFile =
      path.size() > 5 && path.ends_with(".json") ? path.substr(0, path.size() - 5) : path + ".raw";
  FieldSpec defaults;
  std::vector<FieldSpec> specs;
  if (j.contains("fields")) {
    if (j.contains("type") || j.contains("field"))
      fail(path, "use either 'fields' or the single-field keys 'type'/'field', not both");
    if (!j["fields"].is_array() || j["fields"].empty())
      fail(path, "'fields' must be a non-empty array");
    for (const json& f : j["fields"]) {
      if (!f.is_object()) fail(path, "each entry of 'fields' must be an object");
      checkKeys(path, f, {"name", "type", "file", "offset", "endian", "time_steps"}, "fields: ");
      if (!f.contains("type")) fail(path, "each entry of 'fields' needs a 'type'");
      specs.push_back(readFieldSpec(path, f, defaults));
    }
  } else {
    specs.push_back(readFieldSpec(path, j, defaults));
  }

  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const uint64_t points = uint64_t(vol.pointCount());
  uint64_t totalBytes = 0;
  for (FieldSpec& f : specs) {
    if (f.file.empty()) f.file = defaultFile;
    else if (std::filesystem::path(f.file).is_relative()) f.file = (dir / f.file).string();
    totalBytes += points * scalarSize(f.type) * uint64_t(f.timeSteps);
  }
  if (totalBytes > options.budget())
    throw BudgetError("raw volume sidecar '" + path + "': the volume needs " + std::to_string(totalBytes) +
                      " bytes, over the memory budget of " + std::to_string(options.budget()) + " bytes");

  for (const FieldSpec& f : specs) {
    const auto mapped = MappedFile::open(f.file);
    const uint64_t stepBytes = points * scalarSize(f.type);
    const uint64_t need = f.offset + stepBytes * uint64_t(f.timeSteps);
    if (mapped->size() < need)
      fail(path, "data file '" + f.file + "' has " + std::to_string(mapped->size()) +
                     " bytes; dims, type, offset and time steps need " + std::to_string(need) +
                     " (file truncated, or the sidecar is wrong)");
    Field field{f.name, f.type, {}};
    const bool aligned = f.offset % scalarSize(f.type) == 0;
    for (int s = 0; s < f.timeSteps; ++s) {
      const uint8_t* src = mapped->data() + f.offset + stepBytes * uint64_t(s);
      if (!f.bigEndian && aligned) {
        // The normal case: no copy; the mapping stays alive as long as the field does.
        field.steps.emplace_back(f.type, points, src, mapped, true);
        continue;
      }
      FieldData copy = FieldData::allocate(f.type, points);
      uint8_t* dst = static_cast<uint8_t*>(copy.mutableData());
      std::memcpy(dst, src, stepBytes);
      if (f.bigEndian && scalarSize(f.type) > 1) {
        const size_t w = scalarSize(f.type);
        for (uint64_t i = 0; i < stepBytes; i += w) std::reverse(dst + i, dst + i + w);
      }
      field.steps.push_back(std::move(copy));
    }
    if (f.bigEndian) vol.notes.push_back("field '" + f.name + "': big-endian data copied and swapped");
    else if (!aligned)
      vol.notes.push_back("field '" + f.name + "': offset not aligned to the type; copied");
    vol.fields.push_back(std::move(field));
  }
  vol.validate();
  return vol;
}

}  // namespace rs
