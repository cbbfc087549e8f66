#include "net/data_access.h"

#include <algorithm>
#include <filesystem>
#include <optional>

#include "data/generators/generators.h"
#include "render/scene_json.h"

namespace fs = std::filesystem;

namespace rs {
namespace {

bool hasDataExtension(const std::string& name) {
  for (const char* ext : {".nii", ".nii.gz", ".vti", ".vtr", ".vtu", ".vtk", ".json"})
    if (name.ends_with(ext)) return true;
  return false;
}

bool matches(const std::string& pattern, const std::string& name) {
  if (pattern == "*") return true;
  if (pattern.size() >= 2 && pattern.ends_with("*"))
    return name.rfind(pattern.substr(0, pattern.size() - 1), 0) == 0;
  return pattern == name;
}

}  // namespace

DataAccess::DataAccess(const ServerConfig& config)
    : scenesDir_(config.scenesDir), allowGenerators_(config.allowGenerators) {
  std::error_code ec;
  const fs::path root = fs::canonical(config.dataRoot, ec);
  if (ec || !fs::is_directory(root)) throw errorf("data root '", config.dataRoot, "' is not a readable folder");
  root_ = root.string();
}

bool DataAccess::allowed(const std::string& name, const TokenGrant* grant) const {
  if (!grant) return true;
  for (const std::string& p : grant->datasets)
    if (matches(p, name)) return true;
  return false;
}

namespace {
void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  if (from.empty()) return;
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
}
}  // namespace

std::string DataAccess::hidePaths(std::string message) const {
  const auto hide = [&](const std::string& dir, const std::string& inside, const std::string& name) {
    if (dir.empty() || dir == "/") return;
    replaceAll(message, dir + "/", inside);
    replaceAll(message, dir, name);
  };
  // The longer folder first: the scenes folder may lie inside the data root or around it.
  if (scenesDir_.size() > root_.size()) hide(scenesDir_, "<scenes>/", "<scenes>");
  hide(root_, "", "<data root>");
  hide(scenesDir_, "<scenes>/", "<scenes>");
  return message;
}

std::string DataAccess::relativeName(const std::string& absolute) const {
  return fs::path(absolute).lexically_relative(root_).string();
}

std::string DataAccess::resolve(const std::string& source, const TokenGrant* grant, const std::string& field) const {
  if (source.empty()) throw ProtocolError("invalid_field", field + ": the data source is empty", field);
  if (source.size() > 1024) throw ProtocolError("invalid_field", field + ": the data source name is too long", field);
  // A NUL would cut the name short in the C calls below (found by the bad-input catalogue).
  for (const char c : source)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      throw ProtocolError("invalid_path", field + ": the data source name contains a control character", field);
  if (isGeneratorSpec(source)) {
    if (!allowGenerators_) throw ProtocolError("forbidden", field + ": generators are disabled on this server", field);
    if (!allowed(source, grant) && !allowed("gen:*", grant))
      throw ProtocolError("forbidden", field + ": this token may not open '" + source + "'", field);
    return source;
  }
  const fs::path p(source);
  if (p.is_absolute())
    throw ProtocolError("invalid_path", field + ": '" + source + "' is absolute; give a path relative to the data root",
                        field);
  for (const auto& part : p)
    if (part == "..") throw ProtocolError("invalid_path", field + ": '" + source + "' contains '..'", field);
  std::error_code ec;
  const fs::path full = fs::weakly_canonical(fs::path(root_) / p, ec);
  const std::string resolved = full.string();
  if (ec || resolved.rfind(root_ + "/", 0) != 0)
    throw ProtocolError("invalid_path", field + ": '" + source + "' leads outside the data root", field);
  if (!fs::is_regular_file(full, ec))
    throw ProtocolError("not_found", field + ": '" + source + "' does not exist in the data root", field);
  if (!allowed(relativeName(resolved), grant))
    throw ProtocolError("forbidden", field + ": this token may not open '" + source + "'", field);
  return resolved;
}

std::vector<std::string> DataAccess::datasets(const TokenGrant* grant) const {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root_, fs::directory_options::none, ec), end; it != end && !ec;
       it.increment(ec)) {
    if (it.depth() > 4) {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file(ec)) continue;
    const std::string rel = relativeName(it->path().string());
    if (hasDataExtension(rel) && allowed(rel, grant)) out.push_back(rel);
    if (out.size() >= 1000) break;
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> DataAccess::scenes(const TokenGrant* grant) const {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(scenesDir_, ec), end; it != end && !ec; it.increment(ec)) {
    if (it->path().extension() != ".json") continue;
    const std::string name = it->path().stem().string();
    try {
      scene(name, grant);  // only scenes whose data the token may open
      out.push_back(name);
    } catch (const Error&) {
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

SceneDesc DataAccess::scene(const std::string& name, const TokenGrant* grant) const {
  if (name.empty() || name.find('/') != std::string::npos || name.find("..") != std::string::npos)
    throw ProtocolError("invalid_field", "scene: '" + name + "' is not a scene name", "scene");
  const fs::path file = fs::path(scenesDir_) / (name + ".json");
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw ProtocolError("not_found", "scene: no scene named '" + name + "'", "scene");
  SceneDesc s;
  try {
    s = parseScene(readJsonFile(file.string(), "scene file"), "");
  } catch (const Error& e) {
    throw ProtocolError("internal", std::string("scene '") + name + "' is broken: " + e.what());
  }
  // A grant of "scene:NAME" covers the scene's data; otherwise each source must be granted.
  const bool sceneGranted = grant && allowed("scene:" + name, grant);
  // Relative sources that are not in the data root may lie beside the scene file, inside the
  // scenes folder (operator configuration, trusted like the data root: the generated casting
  // demo, configs/scenes/casting/); confined to that folder, and covered by the scene's grant.
  std::error_code scenesEc;
  const fs::path scenesRoot = fs::canonical(scenesDir_, scenesEc);
  const auto besideScene = [&](const std::string& data) -> std::optional<std::string> {
    if (scenesEc || isGeneratorSpec(data) || fs::path(data).is_absolute()) return std::nullopt;
    for (const auto& part : fs::path(data))
      if (part == "..") return std::nullopt;
    if (fs::exists(fs::path(root_) / data, ec)) return std::nullopt;  // the data root's comes first
    const fs::path full = fs::weakly_canonical(scenesRoot / data, ec);
    if (ec || full.string().rfind(scenesRoot.string() + "/", 0) != 0 || !fs::is_regular_file(full, ec))
      return std::nullopt;
    return full.string();
  };
  const auto confine = [&](std::string& data, const std::string& field) {
    if (auto beside = besideScene(data)) {
      if (grant && !sceneGranted)
        throw ProtocolError("forbidden", field + ": '" + data + "' lies beside the scene; this token needs scene:" + name,
                            field);
      data = *beside;
      return;
    }
    if (fs::path(data).is_absolute()) {
      const std::string canon = fs::weakly_canonical(data, ec).string();
      if (canon.rfind(root_ + "/", 0) != 0) throw ProtocolError("forbidden", field + ": outside the data root");
      data = relativeName(canon);
    }
    data = resolve(data, sceneGranted ? nullptr : grant, field);
  };
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const std::string where = "scene '" + name + "' objects[" + std::to_string(i) + "].";
    confine(s.objects[i].data, where + "data");
    if (!s.objects[i].labelData.empty()) confine(s.objects[i].labelData, where + "label_data");
    if (!s.objects[i].surface.colorData.empty()) confine(s.objects[i].surface.colorData, where + "color_data");
  }
  for (size_t i = 0; i < s.particles.size(); ++i)
    confine(s.particles[i].data, "scene '" + name + "' particles[" + std::to_string(i) + "].data");
  return s;
}

void DataAccess::resolveScene(SceneDesc& s, const TokenGrant* grant) const {
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const std::string where = "scene.objects[" + std::to_string(i) + "].";
    s.objects[i].data = resolve(s.objects[i].data, grant, where + "data");
    if (!s.objects[i].labelData.empty())
      s.objects[i].labelData = resolve(s.objects[i].labelData, grant, where + "label_data");
    if (!s.objects[i].surface.colorData.empty())
      s.objects[i].surface.colorData = resolve(s.objects[i].surface.colorData, grant, where + "color_data");
  }
  for (size_t i = 0; i < s.particles.size(); ++i)
    s.particles[i].data = resolve(s.particles[i].data, grant, "scene.particles[" + std::to_string(i) + "].data");
}

}  // namespace rs
