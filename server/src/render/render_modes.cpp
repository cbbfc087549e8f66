#include "render/render_modes.h"

#include "util/error.h"

namespace rs {

const char* accelName(AccelKind accel) {
  switch (accel) {
    case AccelKind::kAuto: return "auto";
    case AccelKind::kNone: return "none";
    case AccelKind::kBit: return "bit";
    case AccelKind::kBitmask: return "bitmask";
    case AccelKind::kMinMax: return "minmax";
    case AccelKind::kMinMaxOpt: return "minmax-opt";
    case AccelKind::kMaxOpt: return "max-opt";
  }
  return "?";
}

std::optional<AccelKind> parseAccel(const std::string& name) {
  for (AccelKind a : {AccelKind::kAuto, AccelKind::kNone, AccelKind::kBit, AccelKind::kBitmask, AccelKind::kMinMax,
                      AccelKind::kMinMaxOpt, AccelKind::kMaxOpt})
    if (name == accelName(a)) return a;
  return std::nullopt;
}

const char* dataKindName(DataKind kind) {
  return kind == DataKind::kGrid ? "grid" : kind == DataKind::kTetMesh ? "tetmesh" : "surface";
}

const char* dataKindPlural(DataKind kind) {
  return kind == DataKind::kGrid ? "grids" : kind == DataKind::kTetMesh ? "tet meshes" : "surfaces";
}

std::optional<RenderMode> parseRenderMode(const std::string& name, bool allowAlias) {
  for (const RenderModeInfo& m : kRenderModeTable)
    if (name == m.name || (allowAlias && *m.alias && name == m.alias)) return m.mode;
  return std::nullopt;
}

bool modeTakes(RenderMode mode, DataKind kind) {
  const RenderModeInfo& m = renderModeInfo(mode);
  return kind == DataKind::kGrid ? m.grids : kind == DataKind::kTetMesh ? m.tets : m.surfaces;
}

namespace {
std::string joinNames(std::optional<DataKind> kind) {
  std::string out;
  for (const RenderModeInfo& m : kRenderModeTable) {
    if (kind && !modeTakes(m.mode, *kind)) continue;
    if (!out.empty()) out += ", ";
    out += m.name;
  }
  return out;
}
}  // namespace

std::string renderModeNames() { return joinNames(std::nullopt); }
std::string renderModeNames(DataKind kind) { return joinNames(kind); }

void requireModeFor(RenderMode mode, DataKind kind) {
  if (modeTakes(mode, kind)) return;
  std::string takers;
  for (DataKind k : kDataKinds)
    if (modeTakes(mode, k)) takers += std::string(takers.empty() ? "" : " and ") + dataKindPlural(k);
  throw errorf("mode '", renderModeName(mode), "' is for ", takers, "; ", dataKindPlural(kind), " take ",
               renderModeNames(kind));
}

}  // namespace rs
