#include "data/loaders/zarr_loader.h"

#include <blosc.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include "util/error.h"
#include "util/format.h"
#include "util/json_reader.h"

namespace rs {

namespace fs = std::filesystem;
using nlohmann::json;

uint64_t ZarrArrayMeta::chunkElements() const {
  uint64_t n = 1;
  for (uint64_t c : chunks) n *= c;
  return n;
}

namespace {

constexpr uint64_t kMaxChunkBytes = 1ull << 31;  // one decoded chunk
constexpr uint64_t kMaxChunks = 1ull << 26;
constexpr size_t kMaxRank = 5;
constexpr uintmax_t kMaxMetadataBytes = 1 << 20;

json parseJsonText(const std::string& text, const std::string& where) {
  checkJsonNesting(text);
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) throw errorf(where, ": not valid JSON");
  return j;
}

std::string readSmallFile(const fs::path& p, const std::string& what) {
  std::error_code ec;
  const uintmax_t size = fs::file_size(p, ec);
  if (ec) throw errorf("cannot read ", what, " '", p.string(), "': ", ec.message());
  if (size > kMaxMetadataBytes) throw errorf(what, " '", p.string(), "' is ", formatBytes(size), ", too large for metadata");
  std::ifstream in(p, std::ios::binary);
  std::string s(size_t(size), '\0');
  if (!in.read(s.data(), std::streamsize(size))) throw errorf("cannot read ", what, " '", p.string(), "'");
  return s;
}

double fillValue(const json& v, const std::string& where) {
  if (v.is_null()) return 0.0;
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s == "NaN") return std::numeric_limits<double>::quiet_NaN();
    if (s == "Infinity") return std::numeric_limits<double>::infinity();
    if (s == "-Infinity") return -std::numeric_limits<double>::infinity();
  }
  throw errorf(where, ": fill_value ", v.dump(), " is not a number, null, \"NaN\" or \"Infinity\"");
}

}  // namespace

ZarrArrayMeta parseZarrArray(const std::string& text, const std::string& where) {
  const json j = parseJsonText(text, where);
  if (!j.is_object()) throw errorf(where, ": expected a JSON object");
  ZarrArrayMeta m;
  if (!j.contains("zarr_format") || j["zarr_format"] != 2)
    throw errorf(where, ": zarr_format is ", j.contains("zarr_format") ? j["zarr_format"].dump() : "missing",
                 "; only Zarr v2 arrays are read");
  const auto dimsOf = [&](const char* key, std::vector<uint64_t>& out) {
    if (!j.contains(key) || !j[key].is_array()) throw errorf(where, ": '", key, "' must be a list of integers");
    for (const json& d : j[key]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0) throw errorf(where, ": '", key, "' has ", d.dump(), "; expected integers >= 0");
      out.push_back(d.get<uint64_t>());
    }
  };
  dimsOf("shape", m.shape);
  dimsOf("chunks", m.chunks);
  if (m.shape.empty() || m.shape.size() > kMaxRank)
    throw errorf(where, ": rank ", m.shape.size(), "; volumes have 3 to ", kMaxRank, " dimensions");
  if (m.chunks.size() != m.shape.size())
    throw errorf(where, ": 'chunks' has ", m.chunks.size(), " entries for ", m.shape.size(), " dimensions");
  uint64_t chunkElems = 1;
  for (uint64_t c : m.chunks) {
    if (c == 0) throw errorf(where, ": a chunk dimension is 0");
    if (c > kMaxChunkBytes || chunkElems > kMaxChunkBytes / c) throw errorf(where, ": chunks ", j["chunks"].dump(), " are too large");
    chunkElems *= c;
  }
  if (!j.contains("dtype") || !j["dtype"].is_string()) throw errorf(where, ": 'dtype' must be a string such as \"<u2\"");
  const auto t = parseNumpyType(j["dtype"].get<std::string>());
  if (!t) throw errorf(where, ": dtype ", j["dtype"].dump(), " is not read (integers, bool, float32 and float64 are)");
  m.dtype = *t;
  if (chunkElems > kMaxChunkBytes / elementSize(m.dtype.type)) throw errorf(where, ": one chunk is over ", formatBytes(kMaxChunkBytes));
  if (j.contains("order")) {
    if (j["order"] == "F") m.fortranOrder = true;
    else if (j["order"] != "C") throw errorf(where, ": order ", j["order"].dump(), "; expected \"C\" or \"F\"");
  }
  if (j.contains("dimension_separator")) {
    if (j["dimension_separator"] == "/") m.separator = '/';
    else if (j["dimension_separator"] != ".") throw errorf(where, ": dimension_separator ", j["dimension_separator"].dump(), "; expected \".\" or \"/\"");
  }
  if (j.contains("filters") && !j["filters"].is_null() && !(j["filters"].is_array() && j["filters"].empty())) {
    std::string ids;
    if (j["filters"].is_array())
      for (const json& f : j["filters"]) ids += (ids.empty() ? "" : ", ") + (f.is_object() && f.contains("id") ? f["id"].dump() : f.dump());
    throw errorf(where, ": filters (", ids, ") are not supported; write the array without filters");
  }
  m.fill = fillValue(j.value("fill_value", json()), where);
  const json c = j.value("compressor", json());
  if (!c.is_null()) {
    if (!c.is_object() || !c.contains("id") || !c["id"].is_string()) throw errorf(where, ": 'compressor' must be null or an object with an 'id'");
    const std::string id = c["id"].get<std::string>();
    if (id == "blosc") m.codec = ZarrArrayMeta::Codec::kBlosc;
    else if (id == "zstd") m.codec = ZarrArrayMeta::Codec::kZstd;
    else if (id == "zlib") m.codec = ZarrArrayMeta::Codec::kZlib;
    else if (id == "gzip") m.codec = ZarrArrayMeta::Codec::kGzip;
    else throw errorf(where, ": compressor '", id, "' is not supported (blosc, zstd, zlib, gzip or none are)");
  }
  return m;
}

void decodeZarrChunk(const ZarrArrayMeta& meta, const uint8_t* data, size_t size, uint8_t* out, const std::string& where) {
  const size_t want = size_t(meta.chunkBytes());
  switch (meta.codec) {
    case ZarrArrayMeta::Codec::kNone:
      if (size != want) throw errorf(where, ": ", size, " bytes, expected ", want, " (uncompressed chunk)");
      std::memcpy(out, data, want);
      return;
    case ZarrArrayMeta::Codec::kBlosc: {
      size_t nbytes = 0;
      if (size < BLOSC_MIN_HEADER_LENGTH || blosc_cbuffer_validate(data, size, &nbytes) < 0)
        throw errorf(where, ": not a valid blosc chunk");
      if (nbytes != want) throw errorf(where, ": the blosc chunk holds ", nbytes, " bytes, expected ", want);
      const int n = blosc_decompress_ctx(data, out, want, 1);
      if (n < 0 || size_t(n) != want) throw errorf(where, ": blosc could not decompress it (", n, ")");
      return;
    }
    case ZarrArrayMeta::Codec::kZstd: {
      const unsigned long long content = ZSTD_getFrameContentSize(data, size);
      if (content == ZSTD_CONTENTSIZE_ERROR) throw errorf(where, ": not a zstd frame");
      if (content != ZSTD_CONTENTSIZE_UNKNOWN && content != want)
        throw errorf(where, ": the zstd frame holds ", content, " bytes, expected ", want);
      const size_t n = ZSTD_decompress(out, want, data, size);
      if (ZSTD_isError(n)) throw errorf(where, ": zstd: ", ZSTD_getErrorName(n));
      if (n != want) throw errorf(where, ": zstd gave ", n, " bytes, expected ", want);
      return;
    }
    case ZarrArrayMeta::Codec::kZlib:
    case ZarrArrayMeta::Codec::kGzip: {
      z_stream z{};
      if (inflateInit2(&z, 15 + 32) != Z_OK) throw errorf(where, ": zlib could not start");  // zlib or gzip header
      z.next_in = const_cast<Bytef*>(data);
      z.avail_in = uInt(std::min<size_t>(size, std::numeric_limits<uInt>::max()));
      z.next_out = out;
      z.avail_out = uInt(want);
      const int r = inflate(&z, Z_FINISH);
      const size_t got = want - z.avail_out;
      inflateEnd(&z);
      if (r != Z_STREAM_END) throw errorf(where, ": ", r == Z_BUF_ERROR || r == Z_OK ? "the stream holds more or less than the chunk" : "corrupt deflate stream");
      if (got != want) throw errorf(where, ": ", got, " bytes decompressed, expected ", want);
      return;
    }
  }
}

bool isZarrFolder(const std::string& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return false;
  return fs::exists(fs::path(path) / ".zarray", ec) || fs::exists(fs::path(path) / ".zgroup", ec) ||
         fs::exists(fs::path(path) / ".zattrs", ec);
}

namespace {

enum class Role { kX, kY, kZ, kTime, kChannel };

struct LevelInfo {
  fs::path array;                  // the array's folder
  ZarrArrayMeta meta;              // its .zarray
  std::vector<Role> roles;         // per array dimension
  std::vector<double> scale, translation;  // per array dimension
  std::vector<std::string> channelNames;
  std::string unit;
  std::vector<std::string> notes;
};

std::string unitName(const std::string& u) {
  if (u == "micrometer" || u == "micron" || u == "um") return "um";
  if (u == "millimeter" || u == "mm") return "mm";
  if (u == "nanometer" || u == "nm") return "nm";
  if (u == "meter" || u == "m") return "m";
  if (u == "centimeter" || u == "cm") return "cm";
  if (u == "angstrom") return "A";
  return u;
}

std::vector<Role> rolesByRank(size_t rank, const std::string& where) {
  switch (rank) {
    case 3: return {Role::kZ, Role::kY, Role::kX};
    case 4: return {Role::kTime, Role::kZ, Role::kY, Role::kX};
    case 5: return {Role::kTime, Role::kChannel, Role::kZ, Role::kY, Role::kX};
    default: throw errorf(where, ": rank ", rank, "; a volume needs 3 spatial dimensions (rank 3, 4 = t z y x, or 5 = t c z y x)");
  }
}

// Axis roles from names (OME-Zarr axes or xarray's _ARRAY_DIMENSIONS), types where given.
std::vector<Role> rolesFromAxes(const json& axes, size_t rank, const std::string& where, std::string* unit) {
  if (!axes.is_array() || axes.size() != rank)
    throw errorf(where, ": ", axes.is_array() ? std::to_string(axes.size()) : std::string("no"), " axes for an array of rank ", rank);
  std::vector<Role> roles(rank, Role::kX);
  std::vector<size_t> space;
  std::string spaceNames;
  int times = 0, chans = 0;
  for (size_t d = 0; d < rank; ++d) {
    const json& a = axes[d];
    std::string name, type;
    if (a.is_string()) {
      name = a.get<std::string>();
    } else if (a.is_object()) {
      name = a.value("name", "");
      type = a.value("type", "");
    } else {
      throw errorf(where, ": axis ", d, " is ", a.dump(), "; expected a name or {name, type}");
    }
    std::string l = name;
    for (char& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (type == "time" || (type.empty() && (l == "t" || l == "time"))) {
      roles[d] = Role::kTime;
      ++times;
    } else if (type == "channel" || (type.empty() && (l == "c" || l == "channel" || l == "ch"))) {
      roles[d] = Role::kChannel;
      ++chans;
    } else {
      if (!type.empty() && type != "space") throw errorf(where, ": axis '", name, "' of type '", type, "' is not read");
      space.push_back(d);
      spaceNames += l.size() == 1 ? l : "?";
      if (unit && unit->empty() && a.is_object() && a.contains("unit") && a["unit"].is_string())
        *unit = unitName(a["unit"].get<std::string>());
    }
  }
  if (space.size() != 3) throw errorf(where, ": ", space.size(), " spatial axes; a volume needs 3");
  if (times > 1 || chans > 1) throw errorf(where, ": more than one time or channel axis");
  // x, y and z by name; otherwise in the order z, y, x (as OME-Zarr writes them).
  std::string sorted = spaceNames;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < 3; ++i) {
    const char n = sorted == "xyz" ? spaceNames[i] : "zyx"[i];
    roles[space[i]] = n == 'x' ? Role::kX : n == 'y' ? Role::kY : Role::kZ;
  }
  return roles;
}

// A multiscale's scale / translation (for `rank` dimensions) from a coordinateTransformations list.
void readTransforms(const json& list, size_t rank, std::vector<double>& scale, std::vector<double>& translation,
                    const std::string& where) {
  if (list.is_null()) return;
  if (!list.is_array()) throw errorf(where, ": coordinateTransformations must be a list");
  for (const json& t : list) {
    if (!t.is_object()) throw errorf(where, ": a coordinate transformation is ", t.dump());
    const std::string type = t.value("type", "");
    if (type == "identity") continue;
    if (type != "scale" && type != "translation")
      throw errorf(where, ": coordinate transformation '", type, "' is not supported (scale, translation are)");
    const json& v = t.contains(type) ? t[type] : json();
    if (!v.is_array() || v.size() != rank) throw errorf(where, ": the ", type, " must list ", rank, " numbers");
    for (size_t d = 0; d < rank; ++d) {
      if (!v[d].is_number() || !std::isfinite(v[d].get<double>())) throw errorf(where, ": the ", type, " has ", v[d].dump());
      if (type == "scale") {
        if (!(v[d].get<double>() > 0)) throw errorf(where, ": scale ", v[d].dump(), " must be positive");
        scale[d] *= v[d].get<double>();
        translation[d] *= v[d].get<double>();
      } else {
        translation[d] += v[d].get<double>();
      }
    }
  }
}

json readAttrs(const fs::path& dir, const std::string& where) {
  std::error_code ec;
  if (!fs::exists(dir / ".zattrs", ec)) return json::object();
  return parseJsonText(readSmallFile(dir / ".zattrs", ".zattrs"), where + "/.zattrs");
}

// The level to open and what the group's metadata says of it.
LevelInfo describe(const fs::path& path, const std::string& where) {
  std::error_code ec;
  LevelInfo info;
  json multiscale, group;
  std::string datasetPath;
  if (fs::exists(path / "zarr.json", ec) && !fs::exists(path / ".zarray", ec) && !fs::exists(path / ".zgroup", ec))
    throw errorf(where, ": a Zarr v3 store (zarr.json); only Zarr v2 (.zarray, .zgroup) is read");
  if (fs::exists(path / ".zarray", ec)) {
    info.array = path;
    // A level of an OME-Zarr group: the parent's multiscales list it by its folder name.
    const fs::path parent = path.parent_path();
    if (!parent.empty() && fs::exists(parent / ".zattrs", ec)) {
      const json attrs = readAttrs(parent, parent.string());
      if (attrs.contains("multiscales") && attrs["multiscales"].is_array() && !attrs["multiscales"].empty() &&
          attrs["multiscales"][0].is_object()) {
        const json& ms = attrs["multiscales"][0];
        for (const json& d : ms.value("datasets", json::array()))
          if (d.is_object() && d.value("path", "") == path.filename().string()) {
            multiscale = ms;
            group = attrs;
            datasetPath = path.filename().string();
          }
      }
    }
  } else {
    group = readAttrs(path, where);
    if (!group.contains("multiscales") || !group["multiscales"].is_array() || group["multiscales"].empty() ||
        !group["multiscales"][0].is_object())
      throw errorf(where, ": a Zarr group without OME-Zarr multiscales metadata; open one of its arrays (a folder with .zarray)");
    multiscale = group["multiscales"][0];
    const json& ds = multiscale.value("datasets", json());
    if (!ds.is_array() || ds.empty() || !ds[0].is_object() || !ds[0].contains("path") || !ds[0]["path"].is_string())
      throw errorf(where, ": multiscales[0].datasets must list the levels with their paths");
    datasetPath = ds[0]["path"].get<std::string>();
    if (datasetPath.empty() || datasetPath.find("..") != std::string::npos || datasetPath.front() == '/')
      throw errorf(where, ": level path '", datasetPath, "' must be a folder inside the group");
    info.array = path / datasetPath;
    std::string levels;
    for (size_t i = 0; i < ds.size() && i < 32; ++i)
      if (ds[i].is_object() && ds[i].contains("path") && ds[i]["path"].is_string())
        levels += (levels.empty() ? "" : ", ") + ds[i]["path"].get<std::string>();
    info.notes.push_back("OME-Zarr multiscale of " + std::to_string(ds.size()) + " levels (" + levels + "): level '" +
                         datasetPath + "' opened (name another level's folder to open it)");
    if (!fs::exists(info.array / ".zarray", ec)) throw errorf(where, ": level '", datasetPath, "' has no .zarray");
  }
  info.notes.insert(info.notes.begin(), std::string("Zarr v2") + (multiscale.is_null() ? " array" : " (OME-Zarr " +
                    (multiscale.contains("version") ? multiscale["version"].dump() : std::string("?")) + ")"));
  // Roles, transforms, channel names.
  info.meta = parseZarrArray(readSmallFile(info.array / ".zarray", ".zarray"), info.array.string() + "/.zarray");
  const ZarrArrayMeta& meta = info.meta;
  const size_t rank = meta.shape.size();
  info.scale.assign(rank, 1.0);
  info.translation.assign(rank, 0.0);
  if (!multiscale.is_null() && multiscale.contains("axes")) {
    info.roles = rolesFromAxes(multiscale["axes"], rank, where, &info.unit);
  } else {
    const json attrs = readAttrs(info.array, info.array.string());
    if (attrs.contains("_ARRAY_DIMENSIONS")) info.roles = rolesFromAxes(attrs["_ARRAY_DIMENSIONS"], rank, where, nullptr);
    else info.roles = rolesByRank(rank, where);
  }
  if (!multiscale.is_null()) {
    for (const json& d : multiscale.value("datasets", json::array()))
      if (d.is_object() && d.value("path", "") == datasetPath)
        readTransforms(d.value("coordinateTransformations", json()), rank, info.scale, info.translation, where);
    readTransforms(multiscale.value("coordinateTransformations", json()), rank, info.scale, info.translation, where);
  }
  if (group.contains("omero") && group["omero"].is_object() && group["omero"].contains("channels") &&
      group["omero"]["channels"].is_array())
    for (const json& c : group["omero"]["channels"])
      info.channelNames.push_back(c.is_object() && c.contains("label") && c["label"].is_string() ? c["label"].get<std::string>() : "");
  return info;
}

}  // namespace

Volume loadZarr(const std::string& spec, const LoadOptions& options) {
  std::string trimmed = spec;
  while (trimmed.size() > 1 && trimmed.back() == '/') trimmed.pop_back();
  const fs::path path(trimmed);
  const std::string where = "'" + spec + "'";
  LevelInfo info = describe(path, where);
  const ZarrArrayMeta& meta = info.meta;
  const size_t rank = meta.shape.size();

  int dimOf[5] = {-1, -1, -1, -1, -1};  // by Role
  for (size_t d = 0; d < rank; ++d) dimOf[int(info.roles[d])] = int(d);
  Volume vol;
  vol.source = spec;
  vol.unit = info.unit;
  vol.notes = info.notes;
  std::array<int64_t, 3> dims{};
  Vec3d origin, spacing;
  for (int a = 0; a < 3; ++a) {
    const int d = dimOf[a];
    if (meta.shape[size_t(d)] < 2 || meta.shape[size_t(d)] > (1ull << 31))
      throw errorf(where, ": ", meta.shape[size_t(d)], " points along ", "xyz"[a], " (2 to 2^31 needed)");
    dims[size_t(a)] = int64_t(meta.shape[size_t(d)]);
    spacing[a] = info.scale[size_t(d)];
    origin[a] = info.translation[size_t(d)];
  }
  const uint64_t steps = dimOf[int(Role::kTime)] >= 0 ? meta.shape[size_t(dimOf[int(Role::kTime)])] : 1;
  const uint64_t channels = dimOf[int(Role::kChannel)] >= 0 ? meta.shape[size_t(dimOf[int(Role::kChannel)])] : 1;
  if (steps == 0 || channels == 0) throw errorf(where, ": the array is empty");
  if (steps > 100000 || channels > 256) throw errorf(where, ": ", steps, " time steps and ", channels, " channels are too many");
  vol.setRegularGrid(dims, origin, spacing);
  const ScalarType stored = storedType(meta.dtype.type);
  const uint64_t points = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]);
  const uint64_t total = points * steps * channels * scalarSize(stored);
  if (points > (1ull << 40) || total > options.budget())
    throw BudgetError(where + ": the volume needs " + formatBytes(total) + ", over the memory budget of " + formatBytes(options.budget()));

  // Fields (channels) and their steps, allocated before reading.
  for (uint64_t c = 0; c < channels; ++c) {
    std::string name = channels == 1 ? "value" : "c" + std::to_string(c);
    if (c < info.channelNames.size() && !info.channelNames[c].empty()) name = info.channelNames[c];
    for (const Field& f : vol.fields)
      if (f.name == name) name += "#" + std::to_string(c);
    Field f{name, stored, {}};
    for (uint64_t t = 0; t < steps; ++t) f.steps.push_back(FieldData::allocate(stored, points));
    vol.fields.push_back(std::move(f));
    const std::string note = conversionNote(name, meta.dtype.type);
    if (!note.empty() && c == 0) vol.notes.push_back(note);
  }
  if (meta.fill != 0.0)
    for (Field& f : vol.fields)
      for (FieldData& s : f.steps) fillElements(s, meta.fill);

  // Chunks, decoded in parallel.
  std::vector<uint64_t> grid(rank);
  uint64_t chunkCount = 1;
  for (size_t d = 0; d < rank; ++d) {
    grid[d] = (meta.shape[d] + meta.chunks[d] - 1) / meta.chunks[d];
    if (grid[d] && chunkCount > kMaxChunks / grid[d]) throw errorf(where, ": more than ", kMaxChunks, " chunks");
    chunkCount *= grid[d];
  }
  std::vector<uint64_t> srcStride(rank);
  for (size_t d = 0; d < rank; ++d) {
    uint64_t s = 1;
    if (meta.fortranOrder) for (size_t e = 0; e < d; ++e) s *= meta.chunks[e];
    else for (size_t e = d + 1; e < rank; ++e) s *= meta.chunks[e];
    srcStride[d] = s;
  }
  const uint64_t gridStride[3] = {1, uint64_t(dims[0]), uint64_t(dims[0]) * uint64_t(dims[1])};
  // Per array dimension: its stride in a field step (0 for time and channel).
  std::vector<uint64_t> dstStride(rank, 0);
  for (int a = 0; a < 3; ++a) dstStride[size_t(dimOf[a])] = gridStride[a];
  const int inner = meta.fortranOrder ? 0 : int(rank) - 1;            // stride-1 dimension of a chunk
  const bool run = info.roles[size_t(inner)] <= Role::kZ;           // runs along a spatial axis
  const size_t esize = elementSize(meta.dtype.type), ssize = scalarSize(stored);
  const bool swap = meta.dtype.bigEndian != !kLittleEndianHost;
  const int tDim = dimOf[int(Role::kTime)], cDim = dimOf[int(Role::kChannel)];
  std::atomic<uint64_t> missing{0};

  tbb::parallel_for(tbb::blocked_range<uint64_t>(0, chunkCount, 1), [&](const tbb::blocked_range<uint64_t>& r) {
    std::vector<uint8_t> raw(size_t(meta.chunkBytes()));
    std::vector<uint8_t> file;
    std::vector<uint64_t> ci(rank), ext(rank), li(rank);
    for (uint64_t chunk = r.begin(); chunk != r.end(); ++chunk) {
      uint64_t rest = chunk;
      std::string key;
      for (size_t d = rank; d-- > 0;) {
        ci[d] = rest % grid[d];
        rest /= grid[d];
      }
      for (size_t d = 0; d < rank; ++d) {
        key += (d ? std::string(1, meta.separator) : "") + std::to_string(ci[d]);
        ext[d] = std::min(meta.chunks[d], meta.shape[d] - ci[d] * meta.chunks[d]);
      }
      const fs::path chunkPath = info.array / key;
      std::ifstream in(chunkPath, std::ios::binary | std::ios::ate);
      if (!in) {
        missing.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const std::streamoff size = in.tellg();
      const uint64_t limit = meta.chunkBytes() + meta.chunkBytes() / 16 + 4096;
      const std::string chunkWhere = where + ": chunk '" + key + "'";
      if (size < 0 || uint64_t(size) > limit)
        throw errorf(chunkWhere, " is ", size, " bytes, more than its ", meta.chunkBytes(), " bytes could compress to");
      file.resize(size_t(size));
      in.seekg(0);
      if (size > 0 && !in.read(reinterpret_cast<char*>(file.data()), size)) throw errorf(chunkWhere, ": cannot read it");
      decodeZarrChunk(meta, file.data(), file.size(), raw.data(), chunkWhere);
      // Copy the chunk's part inside the array into the fields.
      std::fill(li.begin(), li.end(), 0);
      const uint64_t runLen = run ? ext[size_t(inner)] : 1;
      while (true) {
        uint64_t src = 0, dst = 0;
        for (size_t d = 0; d < rank; ++d) {
          src += li[d] * srcStride[d];
          dst += (ci[d] * meta.chunks[d] + li[d]) * dstStride[d];
        }
        const uint64_t t = tDim >= 0 ? ci[size_t(tDim)] * meta.chunks[size_t(tDim)] + li[size_t(tDim)] : 0;
        const uint64_t c = cDim >= 0 ? ci[size_t(cDim)] * meta.chunks[size_t(cDim)] + li[size_t(cDim)] : 0;
        uint8_t* base = static_cast<uint8_t*>(vol.fields[c].steps[t].mutableData());
        const uint8_t* s = raw.data() + src * esize;
        const uint64_t step = run ? dstStride[size_t(inner)] : 1;
        if (step == 1) {
          convertElements(s, meta.dtype.type, swap, runLen, stored, base + dst * ssize);
        } else {
          for (uint64_t i = 0; i < runLen; ++i)
            convertElements(s + i * srcStride[size_t(inner)] * esize, meta.dtype.type, swap, 1, stored, base + (dst + i * step) * ssize);
        }
        // Next index (the run dimension excluded).
        size_t d = rank;
        while (d-- > 0) {
          if (run && int(d) == inner) continue;
          if (++li[d] < ext[d]) break;
          li[d] = 0;
        }
        if (d == size_t(-1)) break;
      }
    }
  });
  for (Field& f : vol.fields) f.type = stored;
  if (missing > 0)
    vol.notes.push_back(std::to_string(missing.load()) + " of " + std::to_string(chunkCount) + " chunks absent: fill value " +
                        formatNumber(meta.fill));
  const char* codec[] = {"uncompressed", "blosc", "zstd", "zlib", "gzip"};
  vol.notes.push_back(std::string("chunks ") + codec[int(meta.codec)] + ", " + elementName(meta.dtype.type) +
                      (meta.dtype.bigEndian ? " big-endian" : "") + (meta.fortranOrder ? ", F order" : ""));
  vol.validate();
  return vol;
}

std::string zarrCodecVersions() {
  return std::string("blosc ") + BLOSC_VERSION_STRING + ", zstd " + ZSTD_versionString() + ", zlib " + zlibVersion();
}

}  // namespace rs
