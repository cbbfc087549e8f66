#include "render/scene.h"

namespace rs {

const char* renderModeName(RenderMode mode) {
  switch (mode) {
    case RenderMode::kIso: return "iso";
    case RenderMode::kSemiIsoAbove: return "semi-iso-above";
    case RenderMode::kSemiIsoBelow: return "semi-iso-below";
    case RenderMode::kMip: return "mip";
    case RenderMode::kOpaque: return "opaque";
    case RenderMode::kVolume: return "volume";
    case RenderMode::kXray: return "xray";
    case RenderMode::kAverage: return "average";
  }
  return "?";
}

std::optional<RenderMode> parseRenderMode(const std::string& name) {
  if (name == "iso") return RenderMode::kIso;
  if (name == "semi-iso-above") return RenderMode::kSemiIsoAbove;
  if (name == "semi-iso-below") return RenderMode::kSemiIsoBelow;
  if (name == "mip") return RenderMode::kMip;
  if (name == "opaque") return RenderMode::kOpaque;
  if (name == "volume") return RenderMode::kVolume;
  if (name == "xray") return RenderMode::kXray;
  if (name == "average") return RenderMode::kAverage;
  return std::nullopt;
}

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
  if (name == "auto") return AccelKind::kAuto;
  if (name == "none") return AccelKind::kNone;
  if (name == "bit") return AccelKind::kBit;
  if (name == "bitmask") return AccelKind::kBitmask;
  if (name == "minmax") return AccelKind::kMinMax;
  if (name == "minmax-opt") return AccelKind::kMinMaxOpt;
  if (name == "max-opt") return AccelKind::kMaxOpt;
  return std::nullopt;
}

}  // namespace rs
