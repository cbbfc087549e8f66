// The client's depth bound ("RSDB" binary client message, proto/protocol.md): per-pixel
// linear depth of the client's opaque local geometry, the far bound of the server's rays
// in semi-transparent modes (thesis 2.5.3, implicit merge across the network).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace rs {

inline constexpr uint32_t kDepthBoundMagic = 0x42445352;  // "RSDB" in file order
inline constexpr size_t kDepthBoundHeaderBytes = 32;

enum class BoundEncoding : uint8_t { kFloat32 = 1, kUint16 = 2 };
enum class BoundCompression : uint8_t { kNone = 0, kDeflate = 1 };

struct DepthBound {
  uint32_t seq = 0;
  int width = 0, height = 0;  // 0 x 0: clears the bound
  std::vector<float> depth;   // width x height, rows from the top, +inf: no bound
};

// A decode error: the header field that is wrong and why (an expected failure, a value).
struct DepthBoundError {
  std::string field, message;
};

// Parses and validates a message; maxPixels bounds width x height (the server's viewport
// limit). Returns false and fills err on any malformed input.
bool decodeDepthBound(const uint8_t* data, size_t size, size_t maxPixels, DepthBound& out, DepthBoundError& err);

// The message for a bound (tests, vectors): u16 quantized between the finite extremes, or
// float32; optionally deflated.
std::vector<uint8_t> encodeDepthBound(const DepthBound& bound, BoundEncoding encoding, BoundCompression compression);

}  // namespace rs
