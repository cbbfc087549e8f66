// The binary particles message (proto/protocol.md, "Particles"): one step of a point set's
// positions and, optionally, one value per particle (the colour channel), as 16-bit
// quantized or float32 numbers. Pure functions: the session sends what encode returns.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/point_set.h"

namespace rs {

struct ParticleEncoding {
  uint32_t count = 0;     // the first count particles of the set's order (a uniform subsample)
  bool float32 = false;   // else 16-bit: positions over the set's bounds, values over [lo, hi]
  bool positions = true;  // false: the values only (flags bit 3)
  double valueLo = 0.0, valueHi = 0.0;  // the range 16-bit values are quantized over
};

struct ParticleMessageInfo {
  Vec3d maxError{0.0};     // largest position error of the encoding, per axis (world units)
  double valueMaxError = 0.0;
  uint64_t bytes = 0;      // the message's size (without padding)
};

inline constexpr uint32_t kParticlesMagic = 0x54505352;  // "RSPT"
inline constexpr uint16_t kParticlesVersion = 1, kParticlesHeader = 64;
inline constexpr uint16_t kParticleAbsent = 65535;        // a 16-bit coordinate or value: none

// `padding` bytes of headroom precede the message (the socket writes its header there).
// values: one per particle of the set (channel()), or empty.
std::vector<uint8_t> encodeParticles(const PointSet& set, uint32_t setIndex, int step, const std::vector<float>& values,
                                     const ParticleEncoding& e, size_t padding, ParticleMessageInfo& info);

}  // namespace rs
