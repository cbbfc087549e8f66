#include "encode/particle_message.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace rs {

namespace {

uint16_t quantize(double x, double origin, double scale) {
  if (!std::isfinite(x)) return kParticleAbsent;
  if (!(scale > 0.0)) return 0;
  const double q = std::round((x - origin) / scale);
  return uint16_t(std::clamp(q, 0.0, double(kParticleAbsent - 1)));
}

}  // namespace

std::vector<uint8_t> encodeParticles(const PointSet& set, uint32_t setIndex, int step, const std::vector<float>& values,
                                     const ParticleEncoding& e, size_t padding, ParticleMessageInfo& info) {
  const uint32_t n = std::min(e.count == 0 ? set.count : e.count, set.count);
  const bool withValues = !values.empty();
  const size_t posBytes = !e.positions ? 0 : e.float32 ? size_t(n) * 12 : (size_t(n) * 6 + 3) / 4 * 4;
  const size_t valBytes = withValues ? size_t(n) * (e.float32 ? 4 : 2) : 0;
  const size_t bytes = kParticlesHeader + posBytes + valBytes;
  std::vector<uint8_t> msg(padding + bytes, 0);
  uint8_t* b = msg.data() + padding;
  const auto put32 = [&](size_t at, uint32_t v) { std::memcpy(b + at, &v, 4); };
  const auto putF = [&](size_t at, float v) { std::memcpy(b + at, &v, 4); };
  put32(0, kParticlesMagic);
  std::memcpy(b + 4, &kParticlesVersion, 2);
  std::memcpy(b + 6, &kParticlesHeader, 2);
  put32(8, setIndex);
  put32(12, uint32_t(step));
  put32(16, n);
  put32(20, set.count);
  put32(24, (e.float32 ? 0u : 1u) | (withValues ? 2u : 0u) | (withValues && !e.float32 ? 4u : 0u) | (e.positions ? 0u : 8u));
  putF(28, float(set.times[size_t(step)]));
  // 16-bit positions: origin + q * scale over the set's bounds (every step alike, so the page
  // blends two steps' codes with one transform); 65534 steps leave 65535 for "absent".
  const Box3d box = set.bounds();
  Vec3d origin = box.lo, scale(0.0);
  for (int a = 0; a < 3; ++a) scale[a] = (box.hi[a] - box.lo[a]) / double(kParticleAbsent - 1);
  const double vScale = (e.valueHi - e.valueLo) / double(kParticleAbsent - 1);
  if (!e.float32) {
    for (int a = 0; a < 3; ++a) putF(32 + 4 * size_t(a), float(origin[a])), putF(44 + 4 * size_t(a), float(scale[a]));
    putF(56, float(e.valueLo));
    putF(60, float(vScale));
  }
  const float* p = set.stepPositions(step);
  uint8_t* out = b + kParticlesHeader;
  info.maxError = Vec3d(0.0);
  if (!e.positions) {
    // values only
  } else if (e.float32) {
    std::memcpy(out, p, size_t(n) * 12);
  } else {
    auto* q = reinterpret_cast<uint16_t*>(out);  // 64-byte header, vector storage: aligned
    // The page decodes with float32 origin and scale: the error is measured against that.
    const Vec3d of(float(origin.x), float(origin.y), float(origin.z));
    const Vec3d sf(float(scale.x), float(scale.y), float(scale.z));
    for (size_t i = 0; i < size_t(n) * 3; ++i) {
      const int a = int(i % 3);
      const uint16_t c = std::isfinite(p[i - size_t(a)]) ? quantize(p[i], of[a], sf[a]) : kParticleAbsent;
      q[i] = c;
      if (c != kParticleAbsent) info.maxError[a] = std::max(info.maxError[a], std::abs(of[a] + c * sf[a] - double(p[i])));
    }
  }
  info.valueMaxError = 0.0;
  if (withValues) {
    uint8_t* v = out + posBytes;
    if (e.float32) {
      std::memcpy(v, values.data(), size_t(n) * 4);
    } else {
      auto* q = reinterpret_cast<uint16_t*>(v);
      const double lo = float(e.valueLo), sc = float(vScale);
      for (uint32_t i = 0; i < n; ++i) {
        q[i] = quantize(values[i], lo, sc);
        if (q[i] != kParticleAbsent) info.valueMaxError = std::max(info.valueMaxError, std::abs(lo + q[i] * sc - double(values[i])));
      }
    }
  }
  info.bytes = bytes;
  return msg;
}

}  // namespace rs
