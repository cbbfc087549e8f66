#include "render/scene.h"

namespace rs {

const char* renderModeName(RenderMode mode) {
  switch (mode) {
    case RenderMode::kIso: return "iso";
    case RenderMode::kMip: return "mip";
    case RenderMode::kOpaque: return "opaque";
  }
  return "?";
}

std::optional<RenderMode> parseRenderMode(const std::string& name) {
  if (name == "iso") return RenderMode::kIso;
  if (name == "mip") return RenderMode::kMip;
  if (name == "opaque") return RenderMode::kOpaque;
  return std::nullopt;
}

const char* accelName(AccelKind accel) {
  switch (accel) {
    case AccelKind::kAuto: return "auto";
    case AccelKind::kNone: return "none";
  }
  return "?";
}

std::optional<AccelKind> parseAccel(const std::string& name) {
  if (name == "auto") return AccelKind::kAuto;
  if (name == "none") return AccelKind::kNone;
  return std::nullopt;
}

}  // namespace rs
