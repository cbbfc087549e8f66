#include "encode/depth_bound.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace rs {
namespace {

template <typename T>
T read(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // little-endian host (x86-64), as the wire
  return v;
}

template <typename T>
void write(std::vector<uint8_t>& out, size_t at, T v) {
  std::memcpy(out.data() + at, &v, sizeof v);
}

bool fail(DepthBoundError& err, const char* field, std::string message) {
  err.field = field;
  err.message = std::string(field) + ": " + std::move(message);
  return false;
}

constexpr float kInfF = std::numeric_limits<float>::infinity();

}  // namespace

bool decodeDepthBound(const uint8_t* data, size_t size, size_t maxPixels, DepthBound& out, DepthBoundError& err) {
  if (size < kDepthBoundHeaderBytes)
    return fail(err, "magic", "a depth bound message has a 32-byte header; got " + std::to_string(size) + " bytes");
  if (read<uint32_t>(data) != kDepthBoundMagic)
    return fail(err, "magic", "binary client messages must start with \"RSDB\" (a depth bound)");
  if (read<uint16_t>(data + 4) != 1) return fail(err, "version", "depth bound version must be 1");
  if (read<uint16_t>(data + 6) != kDepthBoundHeaderBytes) return fail(err, "header_bytes", "must be 32");
  out.seq = read<uint32_t>(data + 8);
  out.width = read<uint16_t>(data + 12);
  out.height = read<uint16_t>(data + 14);
  const uint8_t encoding = data[16], compression = data[17];
  const float lo = read<float>(data + 20), hi = read<float>(data + 24);
  const uint32_t payload = read<uint32_t>(data + 28);
  if (payload != size - kDepthBoundHeaderBytes)
    return fail(err, "payload_bytes", std::to_string(payload) + " does not match the " +
                                          std::to_string(size - kDepthBoundHeaderBytes) + " bytes after the header");
  if ((out.width == 0) != (out.height == 0)) return fail(err, "width", "width and height must both be 0 (clear) or both > 0");
  if (out.width == 0) {
    out.depth.clear();
    return true;
  }
  if (size_t(out.width) * size_t(out.height) > maxPixels)
    return fail(err, "width", std::to_string(out.width) + "x" + std::to_string(out.height) + " exceeds the server's viewport limit");
  if (encoding != uint8_t(BoundEncoding::kFloat32) && encoding != uint8_t(BoundEncoding::kUint16))
    return fail(err, "encoding", "must be 1 (float32) or 2 (uint16), not " + std::to_string(encoding));
  if (compression > uint8_t(BoundCompression::kDeflate))
    return fail(err, "compression", "must be 0 (none) or 1 (deflate), not " + std::to_string(compression));
  if (encoding == uint8_t(BoundEncoding::kUint16) && !(std::isfinite(lo) && std::isfinite(hi) && lo <= hi))
    return fail(err, "lo", "lo and hi must be finite with lo <= hi");
  const size_t pixels = size_t(out.width) * size_t(out.height);
  const size_t raw = pixels * (encoding == uint8_t(BoundEncoding::kFloat32) ? 4 : 2);
  std::vector<uint8_t> bytes(raw);
  const uint8_t* src = data + kDepthBoundHeaderBytes;
  if (compression == uint8_t(BoundCompression::kNone)) {
    if (payload != raw) return fail(err, "payload_bytes", "expected " + std::to_string(raw) + " bytes of depth");
    std::memcpy(bytes.data(), src, raw);
  } else {
    uLongf n = uLongf(raw);
    if (uncompress(bytes.data(), &n, src, uLong(payload)) != Z_OK || n != raw)
      return fail(err, "compression", "payload is not a zlib stream of " + std::to_string(raw) + " bytes");
  }
  out.depth.resize(pixels);
  if (encoding == uint8_t(BoundEncoding::kFloat32)) {
    for (size_t i = 0; i < pixels; ++i) {
      const float d = read<float>(bytes.data() + 4 * i);
      if (std::isnan(d) || d < 0) return fail(err, "payload", "depth must be >= 0 or +infinity");
      out.depth[i] = d;
    }
  } else {
    const float step = (hi - lo) / 65534.0f;
    for (size_t i = 0; i < pixels; ++i) {
      const uint16_t q = read<uint16_t>(bytes.data() + 2 * i);
      out.depth[i] = q == 0 ? kInfF : lo + float(q - 1) * step;
    }
  }
  return true;
}

std::vector<uint8_t> encodeDepthBound(const DepthBound& bound, BoundEncoding encoding, BoundCompression compression) {
  const size_t pixels = size_t(bound.width) * size_t(bound.height);
  float lo = kInfF, hi = -kInfF;
  for (float d : bound.depth)
    if (d < kInfF) lo = std::min(lo, d), hi = std::max(hi, d);
  if (!(lo <= hi)) lo = hi = 0;
  std::vector<uint8_t> raw;
  if (encoding == BoundEncoding::kFloat32) {
    raw.resize(pixels * 4);
    std::memcpy(raw.data(), bound.depth.data(), raw.size());
  } else {
    raw.resize(pixels * 2);
    for (size_t i = 0; i < pixels; ++i) {
      const float d = bound.depth[i];
      // Rounded down, so the decoded bound is never behind the client's geometry.
      const uint16_t q = d < kInfF ? uint16_t(1 + (hi > lo ? std::floor((d - lo) / (hi - lo) * 65534.0f) : 0)) : 0;
      std::memcpy(raw.data() + 2 * i, &q, 2);
    }
  }
  std::vector<uint8_t> payload = raw;
  if (compression == BoundCompression::kDeflate) {
    uLongf n = compressBound(uLong(raw.size()));
    payload.resize(n);
    compress2(payload.data(), &n, raw.data(), uLong(raw.size()), 1);
    payload.resize(n);
  }
  std::vector<uint8_t> out(kDepthBoundHeaderBytes + payload.size(), 0);
  write<uint32_t>(out, 0, kDepthBoundMagic);
  write<uint16_t>(out, 4, 1);
  write<uint16_t>(out, 6, uint16_t(kDepthBoundHeaderBytes));
  write<uint32_t>(out, 8, bound.seq);
  write<uint16_t>(out, 12, uint16_t(bound.width));
  write<uint16_t>(out, 14, uint16_t(bound.height));
  out[16] = uint8_t(encoding);
  out[17] = uint8_t(compression);
  write<float>(out, 20, lo);
  write<float>(out, 24, hi);
  write<uint32_t>(out, 28, uint32_t(payload.size()));
  if (!payload.empty())  // an empty bound (clear) has no payload: memcpy wants non-null pointers
    std::memcpy(out.data() + kDepthBoundHeaderBytes, payload.data(), payload.size());
  return out;
}

}  // namespace rs
