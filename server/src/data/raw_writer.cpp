#include "data/raw_writer.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "util/error.h"

namespace rs {

nlohmann::json gridSidecarKeys(const Volume& v) {
  nlohmann::json j;
  j["dims"] = {v.dims[0], v.dims[1], v.dims[2]};
  bool regular = true;
  for (int a = 0; a < 3; ++a) regular = regular && v.regular(a);
  if (regular) {
    nlohmann::json spacing = nlohmann::json::array(), origin = nlohmann::json::array();
    for (int a = 0; a < 3; ++a) {
      origin.push_back(v.planes[size_t(a)].front());
      spacing.push_back((v.planes[size_t(a)].back() - v.planes[size_t(a)].front()) / double(v.dims[size_t(a)] - 1));
    }
    j["spacing"] = spacing;
    j["origin"] = origin;
  } else {
    j["planes"] = {{"x", v.planes[0]}, {"y", v.planes[1]}, {"z", v.planes[2]}};
  }
  if (!v.unit.empty()) j["unit"] = v.unit;
  if (v.worldFromGrid) {
    const Mat4d& m = *v.worldFromGrid;
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
    j["world_from_grid"] = rows;
  }
  if (!v.space.empty()) j["space"] = v.space;
  return j;
}

uint64_t writeRawVolume(const Volume& v, const std::string& sidecar, bool trees) {
  if (!sidecar.ends_with(".json")) throw errorf("'", sidecar, "': a raw volume's sidecar must end in .json");
  const std::filesystem::path side(sidecar);
  const std::string rawName = side.stem().string() + ".raw";
  const std::filesystem::path raw = side.parent_path() / rawName;
  nlohmann::json j = gridSidecarKeys(v);
  if (trees) j["trees"] = side.stem().string() + ".trees";
  // Written beside and renamed over: a server may have the old file mapped (truncating a
  // mapped file would make its readers fault).
  const std::filesystem::path rawTmp = raw.string() + ".tmp";
  std::ofstream out(rawTmp, std::ios::binary | std::ios::trunc);
  if (!out) throw errorf("cannot write '", rawTmp.string(), "'");
  uint64_t offset = 0;
  nlohmann::json fields = nlohmann::json::array();
  for (const Field& f : v.fields) {
    fields.push_back({{"name", f.name}, {"type", scalarName(f.type)}, {"file", rawName}, {"offset", offset}, {"time_steps", f.steps.size()}});
    for (const FieldData& s : f.steps) {
      constexpr uint64_t kBlock = 64ull << 20;
      const char* p = static_cast<const char*>(s.data());
      for (uint64_t at = 0; at < s.bytes(); at += kBlock)
        out.write(p + at, std::streamsize(std::min(kBlock, s.bytes() - at)));
      offset += s.bytes();
    }
  }
  out.close();
  std::error_code ec;
  if (!out) {
    std::filesystem::remove(rawTmp, ec);
    throw errorf("cannot write '", raw.string(), "' (disk full?)");
  }
  std::filesystem::rename(rawTmp, raw, ec);
  if (ec) throw errorf("cannot write '", raw.string(), "': ", ec.message());
  j["fields"] = fields;
  std::ofstream js(sidecar, std::ios::trunc);
  js << j.dump(2) << "\n";
  js.close();
  if (!js) throw errorf("cannot write '", sidecar, "'");
  return offset;
}

}  // namespace rs
