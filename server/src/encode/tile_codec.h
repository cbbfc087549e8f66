// Frames as tiles on the wire: the binary tile message of proto/protocol.md.
//
// A tile message is a 48-byte little-endian header, then the colour payload, then the
// depth payload:
//   0  u32 magic "RSTL"          4  u16 version (1)      6  u16 header bytes (48)
//   8  u32 frame id             12  u32 camera sequence number
//  16  u16 x   18 u16 y   20 u16 width   22 u16 height   (pixels of the frame as sent)
//  24  u8  colour encoding: 0 none, 1 raw RGBA8, 2 PNG (RGBA8), 3 JPEG (RGB)
//  25  u8  depth encoding:  0 none, 1 float32, 2 uint16, 3 uint24
//  26  u8  depth compression: 0 none, 1 deflate (zlib stream), 2 zstd
//  27  u8  scale: the frame was rendered at 1/scale of the viewport in each direction
//  28  u32 colour bytes         32  u32 depth bytes
//  36  f32 depth lo             40  f32 depth hi        (quantization range)
//  44  u32 flags: bit 0 empty (nothing hit: no payloads, the tile is cleared)
// Colour is premultiplied RGBA, rows from the top. JPEG carries no alpha: alpha is 255
// where the depth is finite and 0 elsewhere. Depth is linear depth (proto/README.md):
// float32 as is (+inf = no hit); quantized q: 0 = no hit, otherwise
//   depth = lo + (q - 1) / (2^bits - 2) * (hi - lo)
// with [lo, hi] the finite depth range of the tile.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/frame.h"

namespace rs {

enum class ColorEncoding : uint8_t { kNone = 0, kRaw = 1, kPng = 2, kJpeg = 3 };
enum class DepthEncoding : uint8_t { kNone = 0, kFloat32 = 1, kUint16 = 2, kUint24 = 3 };
enum class Compression : uint8_t { kNone = 0, kDeflate = 1, kZstd = 2 };

struct StreamSettings {
  int tileSize = 64;
  ColorEncoding color = ColorEncoding::kJpeg;
  int jpegQuality = 85;
  DepthEncoding depth = DepthEncoding::kUint16;
  Compression depthCompression = Compression::kDeflate;
};

// Why settings cannot be streamed, or null: JPEG has no alpha, a tile's coverage comes from
// its depth, so JPEG colour needs a depth encoding (with depth none nothing would show).
inline const char* streamSettingsProblem(const StreamSettings& s) {
  if (s.color == ColorEncoding::kJpeg && s.depth == DepthEncoding::kNone)
    return "'none' with JPEG colour leaves no coverage (JPEG has no alpha; it comes from the depth): "
           "choose u16, u24 or f32 depth, or png or raw colour";
  return nullptr;
}

const char* colorEncodingName(ColorEncoding e);
const char* depthEncodingName(DepthEncoding e);
const char* compressionName(Compression c);
bool parseColorEncoding(const std::string& s, ColorEncoding& e);
bool parseDepthEncoding(const std::string& s, DepthEncoding& e);
bool parseCompression(const std::string& s, Compression& c);

inline constexpr uint32_t kTileMagic = 0x4C545352;  // "RSTL" little endian
inline constexpr uint16_t kTileVersion = 1;
inline constexpr size_t kTileHeaderBytes = 48;

struct TileHeader {
  uint32_t frameId = 0, cameraSeq = 0;
  uint16_t x = 0, y = 0, width = 0, height = 0;
  ColorEncoding color = ColorEncoding::kNone;
  DepthEncoding depth = DepthEncoding::kNone;
  Compression depthCompression = Compression::kNone;
  uint8_t scale = 1;
  uint32_t colorBytes = 0, depthBytes = 0;
  float depthLo = 0.0f, depthHi = 0.0f;
  uint32_t flags = 0;
  static constexpr uint32_t kEmpty = 1;
};

// Remembers what a client last received per tile, so unchanged tiles are not sent again.
// Starts as "all empty". Not thread safe (one per session, used by one worker at a time).
class TileHistory {
 public:
  void reset(int width, int height, int tileSize);
  // Forgets everything: the next frame sends every non-empty tile (the client's picture
  // starts empty), or with everyTile every tile, the empty ones too (request_frame all:
  // the client's picture is unknown).
  void clear(bool everyTile = false) {
    width_ = height_ = tileSize_ = -1;
    hashes_.clear();
    unknown_ = everyTile;
  }
  // True when the tile changed since the last call for it (and records the new hash).
  bool changed(size_t tile, uint64_t hash);
  bool matches(int width, int height, int tileSize) const {
    return width == width_ && height == height_ && tileSize == tileSize_;
  }

 private:
  int width_ = -1, height_ = -1, tileSize_ = -1;
  bool unknown_ = false;  // the next reset marks every tile unknown instead of empty
  std::vector<uint64_t> hashes_;
};

struct EncodedFrame {
  std::vector<std::vector<uint8_t>> tiles;  // complete tile messages
  int tilesTotal = 0, tilesChanged = 0;
  uint64_t bytes = 0;
  double encodeMs = 0.0;
};

// Encodes the tiles of frame that changed since history (all when history is null).
// frameId / cameraSeq / scale go into every header.
EncodedFrame encodeFrame(const Frame& frame, const StreamSettings& settings, uint32_t frameId,
                         uint32_t cameraSeq, uint8_t scale, TileHistory* history);

// Decoded tile, for tests, the benchmarks and C++ clients: premultiplied RGBA8 and linear
// depth (+inf where nothing was hit), as the encoder saw them (up to the encoding's loss).
struct DecodedTile {
  TileHeader header;
  std::vector<uint8_t> rgba;
  std::vector<float> depth;
};
// Throws rs::Error naming what is wrong (bad magic, lengths, payloads).
DecodedTile decodeTile(const uint8_t* data, size_t size);
// Writes a decoded tile into a frame of the tile's frame size.
void applyTile(const DecodedTile& tile, Frame& frame);

// 64-bit hash (FNV-1a over 8-byte words) of a tile's pixels, for change detection.
uint64_t hashTile(const Frame& frame, int x0, int y0, int x1, int y1);

}  // namespace rs
