// Writes the tile test vectors of proto/vectors/tiles: synthetic frames (deterministic),
// encoded in every combination the protocol names, with the decoded pixels the encoder
// promises (exact for lossless encodings). The C++, Python and TypeScript tests decode
// them and compare.
//
//   make_proto_vectors OUTDIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "encode/tile_codec.h"

using namespace rs;

namespace {

Frame syntheticFrame(int w, int h) {
  Frame f;
  f.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      const bool hit = (x - w / 2) * (x - w / 2) + (y - h / 3) * (y - h / 3) < (w * w) / 5 || x < 3;
      if (!hit) continue;
      const uint8_t a = uint8_t(x % 7 == 0 ? 128 : 255);  // some half-covered pixels
      const double s = a / 255.0;
      f.rgba[i * 4 + 0] = uint8_t(std::lround((40 + 3 * x) % 256 * s));
      f.rgba[i * 4 + 1] = uint8_t(std::lround((20 + 5 * y) % 256 * s));
      f.rgba[i * 4 + 2] = uint8_t(std::lround(((x * y) % 256) * s));
      f.rgba[i * 4 + 3] = a;
      f.depth[i] = float(2.0 + 0.01 * x + 0.02 * y + 0.001 * ((x * 7 + y * 3) % 11));
    }
  return f;
}

void writeBytes(const std::filesystem::path& p, const void* data, size_t n) {
  std::ofstream out(p, std::ios::binary);
  out.write(static_cast<const char*>(data), std::streamsize(n));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_proto_vectors OUTDIR\n");
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  struct Case {
    const char* name;
    ColorEncoding color;
    DepthEncoding depth;
    Compression comp;
    int w, h;
    bool empty;
  };
  const Case cases[] = {
      {"raw_f32_none", ColorEncoding::kRaw, DepthEncoding::kFloat32, Compression::kNone, 24, 16, false},
      {"png_u16_deflate", ColorEncoding::kPng, DepthEncoding::kUint16, Compression::kDeflate, 24, 16, false},
      {"jpeg_u24_zstd", ColorEncoding::kJpeg, DepthEncoding::kUint24, Compression::kZstd, 24, 16, false},
      {"raw_u16_zstd_edge", ColorEncoding::kRaw, DepthEncoding::kUint16, Compression::kZstd, 20, 12, false},
      {"jpeg_u16_deflate", ColorEncoding::kJpeg, DepthEncoding::kUint16, Compression::kDeflate, 24, 16, false},
      {"empty", ColorEncoding::kJpeg, DepthEncoding::kUint16, Compression::kDeflate, 24, 16, true},
  };
  nlohmann::json index = nlohmann::json::array();
  for (const Case& c : cases) {
    Frame f = syntheticFrame(c.w, c.h);
    if (c.empty) f.resize(c.w, c.h);
    StreamSettings s;
    s.tileSize = 64;
    s.color = c.color;
    s.depth = c.depth;
    s.depthCompression = c.comp;
    s.jpegQuality = 90;
    const EncodedFrame e = encodeFrame(f, s, 42, 7, 1, nullptr);
    if (e.tiles.size() != 1) {
      std::fprintf(stderr, "%s: expected one tile\n", c.name);
      return 1;
    }
    const std::vector<uint8_t>& tile = e.tiles[0];
    writeBytes(dir / (std::string(c.name) + ".bin"), tile.data(), tile.size());
    // What decoding must give: the decoder's own output (lossless encodings equal the
    // source frame; JPEG within the tolerance stated in the index).
    const DecodedTile d = decodeTile(tile.data(), tile.size());
    writeBytes(dir / (std::string(c.name) + ".rgba"), d.rgba.data(), d.rgba.size());
    writeBytes(dir / (std::string(c.name) + ".depth"), d.depth.data(), d.depth.size() * sizeof(float));
    const bool lossyColor = c.color == ColorEncoding::kJpeg && !c.empty;
    index.push_back({{"name", c.name},
                     {"file", std::string(c.name) + ".bin"},
                     {"rgba", std::string(c.name) + ".rgba"},
                     {"depth", std::string(c.name) + ".depth"},
                     {"frame", 42},
                     {"seq", 7},
                     {"x", 0},
                     {"y", 0},
                     {"width", c.w},
                     {"height", c.h},
                     {"color", colorEncodingName(c.empty ? ColorEncoding::kNone : c.color)},
                     {"depth_encoding", depthEncodingName(c.empty ? DepthEncoding::kNone : c.depth)},
                     {"compression", compressionName(c.empty ? Compression::kNone : c.comp)},
                     {"empty", c.empty},
                     {"rgba_tolerance", lossyColor ? 3 : 0},
                     {"depth_tolerance", c.depth == DepthEncoding::kFloat32 || c.empty ? 0.0 : 1e-6}});
  }
  std::ofstream(dir / "index.json") << index.dump(2) << "\n";
  return 0;
}
