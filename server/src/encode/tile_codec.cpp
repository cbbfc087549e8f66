#include "encode/tile_codec.h"

#include <turbojpeg.h>
#include <zlib.h>
#include <zstd.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {
namespace {

// Little-endian field access (the wire format is little endian on every host).
template <typename T>
void put(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof v);
}
template <typename T>
T get(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// One turbojpeg compressor / decompressor per thread (handles are not thread safe).
struct JpegHandles {
  tjhandle compress = tjInitCompress();
  tjhandle decompress = tjInitDecompress();
  ~JpegHandles() {
    if (compress) tjDestroy(compress);
    if (decompress) tjDestroy(decompress);
  }
};
JpegHandles& jpeg() {
  thread_local JpegHandles handles;
  return handles;
}

std::vector<uint8_t> compressBytes(const std::vector<uint8_t>& raw, Compression c) {
  if (c == Compression::kNone) return raw;
  if (c == Compression::kDeflate) {
    uLongf size = compressBound(uLong(raw.size()));
    std::vector<uint8_t> out(size);
    if (compress2(out.data(), &size, raw.data(), uLong(raw.size()), 1) != Z_OK)
      throw Error("deflate failed while encoding a depth tile");
    out.resize(size);
    return out;
  }
  std::vector<uint8_t> out(ZSTD_compressBound(raw.size()));
  const size_t n = ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), 1);
  if (ZSTD_isError(n)) throw errorf("zstd failed while encoding a depth tile: ", ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

std::vector<uint8_t> decompressBytes(const uint8_t* data, size_t size, size_t expected, Compression c) {
  std::vector<uint8_t> out(expected);
  if (c == Compression::kNone) {
    if (size != expected) throw errorf("tile: depth payload has ", size, " bytes, expected ", expected);
    std::memcpy(out.data(), data, size);
  } else if (c == Compression::kDeflate) {
    uLongf n = uLongf(expected);
    if (uncompress(out.data(), &n, data, uLong(size)) != Z_OK || n != expected)
      throw Error("tile: depth payload is not a valid deflate stream of the tile's size");
  } else {
    const size_t n = ZSTD_decompress(out.data(), expected, data, size);
    if (ZSTD_isError(n) || n != expected) throw Error("tile: depth payload is not a valid zstd frame of the tile's size");
  }
  return out;
}

int depthBytesPerPixel(DepthEncoding e) {
  switch (e) {
    case DepthEncoding::kFloat32: return 4;
    case DepthEncoding::kUint16: return 2;
    case DepthEncoding::kUint24: return 3;
    default: return 0;
  }
}

std::vector<uint8_t> encodeColor(const Frame& f, int x0, int y0, int w, int h, const StreamSettings& s) {
  std::vector<uint8_t> rgba(size_t(w) * size_t(h) * 4);
  for (int y = 0; y < h; ++y)
    std::memcpy(&rgba[size_t(y) * size_t(w) * 4], &f.rgba[(size_t(y0 + y) * size_t(f.width) + size_t(x0)) * 4],
                size_t(w) * 4);
  switch (s.color) {
    case ColorEncoding::kRaw: return rgba;
    case ColorEncoding::kJpeg: {
      unsigned char* buf = nullptr;
      unsigned long size = 0;
      if (tjCompress2(jpeg().compress, rgba.data(), w, w * 4, h, TJPF_RGBA, &buf, &size, TJSAMP_420,
                      s.jpegQuality, TJFLAG_FASTDCT) != 0)
        throw errorf("JPEG encoding failed: ", tjGetErrorStr2(jpeg().compress));
      std::vector<uint8_t> out(buf, buf + size);
      tjFree(buf);
      return out;
    }
    case ColorEncoding::kPng: {
      std::vector<unsigned char> out;
      OIIO::Filesystem::IOVecOutput vec(out);
      OIIO::Filesystem::IOProxy* proxy = &vec;
      auto png = OIIO::ImageOutput::create("png");
      if (!png) throw errorf("PNG encoding unavailable: ", OIIO::geterror());
      OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
      spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
      spec.attribute("png:compressionLevel", 1);
      spec.attribute("oiio:UnassociatedAlpha", 1);  // store the premultiplied bytes as they are
      if (!png->open("tile.png", spec) || !png->write_image(OIIO::TypeDesc::UINT8, rgba.data()) || !png->close())
        throw errorf("PNG encoding failed: ", png->geterror());
      return std::vector<uint8_t>(out.begin(), out.end());
    }
    default: return {};
  }
}

std::vector<uint8_t> encodeDepth(const Frame& f, int x0, int y0, int w, int h, const StreamSettings& s, float& lo,
                                 float& hi) {
  const int bpp = depthBytesPerPixel(s.depth);
  std::vector<uint8_t> raw(size_t(w) * size_t(h) * size_t(bpp));
  lo = std::numeric_limits<float>::infinity();
  hi = -std::numeric_limits<float>::infinity();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = f.depth[size_t(y0 + y) * size_t(f.width) + size_t(x0 + x)];
      if (d < std::numeric_limits<float>::infinity()) lo = std::min(lo, d), hi = std::max(hi, d);
    }
  if (!(lo <= hi)) lo = hi = 0.0f;
  const uint32_t levels = s.depth == DepthEncoding::kUint16 ? 65534u : 16777214u;  // 2^bits - 2
  const double scale = hi > lo ? double(levels) / (double(hi) - double(lo)) : 0.0;
  size_t i = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x, ++i) {
      const float d = f.depth[size_t(y0 + y) * size_t(f.width) + size_t(x0 + x)];
      if (s.depth == DepthEncoding::kFloat32) {
        put<float>(&raw[i * 4], d);
        continue;
      }
      uint32_t q = 0;
      if (d < std::numeric_limits<float>::infinity())
        q = 1u + uint32_t(std::lround(std::clamp((double(d) - lo) * scale, 0.0, double(levels))));
      if (s.depth == DepthEncoding::kUint16) {
        put<uint16_t>(&raw[i * 2], uint16_t(q));
      } else {
        raw[i * 3] = uint8_t(q);
        raw[i * 3 + 1] = uint8_t(q >> 8);
        raw[i * 3 + 2] = uint8_t(q >> 16);
      }
    }
  return compressBytes(raw, s.depthCompression);
}

bool tileEmpty(const Frame& f, int x0, int y0, int w, int h) {
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y0 + y) * size_t(f.width) + size_t(x0 + x);
      if (f.depth[i] < std::numeric_limits<float>::infinity() || f.rgba[i * 4 + 3] != 0) return false;
    }
  return true;
}

}  // namespace

const char* colorEncodingName(ColorEncoding e) {
  switch (e) {
    case ColorEncoding::kNone: return "none";
    case ColorEncoding::kRaw: return "raw";
    case ColorEncoding::kPng: return "png";
    case ColorEncoding::kJpeg: return "jpeg";
  }
  return "?";
}
const char* depthEncodingName(DepthEncoding e) {
  switch (e) {
    case DepthEncoding::kNone: return "none";
    case DepthEncoding::kFloat32: return "f32";
    case DepthEncoding::kUint16: return "u16";
    case DepthEncoding::kUint24: return "u24";
  }
  return "?";
}
const char* compressionName(Compression c) {
  switch (c) {
    case Compression::kNone: return "none";
    case Compression::kDeflate: return "deflate";
    case Compression::kZstd: return "zstd";
  }
  return "?";
}
bool parseColorEncoding(const std::string& s, ColorEncoding& e) {
  for (ColorEncoding c : {ColorEncoding::kNone, ColorEncoding::kRaw, ColorEncoding::kPng, ColorEncoding::kJpeg})
    if (s == colorEncodingName(c)) return e = c, true;
  return false;
}
bool parseDepthEncoding(const std::string& s, DepthEncoding& e) {
  for (DepthEncoding c : {DepthEncoding::kNone, DepthEncoding::kFloat32, DepthEncoding::kUint16, DepthEncoding::kUint24})
    if (s == depthEncodingName(c)) return e = c, true;
  return false;
}
bool parseCompression(const std::string& s, Compression& e) {
  for (Compression c : {Compression::kNone, Compression::kDeflate, Compression::kZstd})
    if (s == compressionName(c)) return e = c, true;
  return false;
}

void TileHistory::reset(int width, int height, int tileSize) {
  width_ = width;
  height_ = height;
  tileSize_ = tileSize;
  const size_t tiles = size_t((width + tileSize - 1) / tileSize) * size_t((height + tileSize - 1) / tileSize);
  // 0: the hash of "empty" (see encodeFrame); 2, which no tile hashes to (hashTile's are
  // odd): unknown.
  hashes_.assign(tiles, unknown_ ? 2 : 0);
  unknown_ = false;
}

bool TileHistory::changed(size_t tile, uint64_t hash) {
  if (hashes_[tile] == hash) return false;
  hashes_[tile] = hash;
  return true;
}

uint64_t hashTile(const Frame& f, int x0, int y0, int x1, int y1) {
  uint64_t h = 0xcbf29ce484222325ull;
  const auto mix = [&h](const void* p, size_t n) {
    const uint8_t* b = static_cast<const uint8_t*>(p);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t w;
      std::memcpy(&w, b + i, 8);
      h = (h ^ w) * 0x100000001b3ull;
      h ^= h >> 29;
    }
    for (; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  };
  for (int y = y0; y < y1; ++y) {
    const size_t row = size_t(y) * size_t(f.width);
    mix(&f.rgba[(row + size_t(x0)) * 4], size_t(x1 - x0) * 4);
    mix(&f.depth[row + size_t(x0)], size_t(x1 - x0) * sizeof(float));
  }
  return h | 1;  // never 0, the "empty" marker
}

EncodedFrame encodeFrame(const Frame& frame, const StreamSettings& s, uint32_t frameId, uint32_t cameraSeq,
                         uint8_t scale, TileHistory* history) {
  const auto start = std::chrono::steady_clock::now();
  if (s.tileSize < 8 || s.tileSize > 1024) throw errorf("tile size ", s.tileSize, " is outside 8..1024");
  EncodedFrame out;
  const int ts = s.tileSize;
  const int tx = (frame.width + ts - 1) / ts, ty = (frame.height + ts - 1) / ts;
  out.tilesTotal = tx * ty;
  if (history && !history->matches(frame.width, frame.height, ts)) history->reset(frame.width, frame.height, ts);
  // Which tiles changed (sequential: the history is per client).
  std::vector<int> todo;
  std::vector<uint8_t> empty(size_t(out.tilesTotal));
  for (int t = 0; t < out.tilesTotal; ++t) {
    const int x0 = (t % tx) * ts, y0 = (t / tx) * ts;
    const int w = std::min(ts, frame.width - x0), h = std::min(ts, frame.height - y0);
    empty[size_t(t)] = tileEmpty(frame, x0, y0, w, h);
    const uint64_t hash = empty[size_t(t)] ? 0 : hashTile(frame, x0, y0, x0 + w, y0 + h);
    if (!history || history->changed(size_t(t), hash)) todo.push_back(t);
  }
  std::vector<std::vector<uint8_t>> messages(todo.size());
  tbb::parallel_for(size_t(0), todo.size(), [&](size_t k) {
    const int t = todo[k];
    const int x0 = (t % tx) * ts, y0 = (t / tx) * ts;
    const int w = std::min(ts, frame.width - x0), h = std::min(ts, frame.height - y0);
    TileHeader hd;
    std::vector<uint8_t> color, depth;
    if (empty[size_t(t)]) {
      hd.flags |= TileHeader::kEmpty;
    } else {
      hd.color = s.color;
      hd.depth = s.depth;
      hd.depthCompression = s.depth == DepthEncoding::kNone ? Compression::kNone : s.depthCompression;
      if (s.color != ColorEncoding::kNone) color = encodeColor(frame, x0, y0, w, h, s);
      if (s.depth != DepthEncoding::kNone) depth = encodeDepth(frame, x0, y0, w, h, s, hd.depthLo, hd.depthHi);
    }
    std::vector<uint8_t>& m = messages[k];
    m.resize(kTileHeaderBytes + color.size() + depth.size());
    uint8_t* p = m.data();
    put<uint32_t>(p + 0, kTileMagic);
    put<uint16_t>(p + 4, kTileVersion);
    put<uint16_t>(p + 6, uint16_t(kTileHeaderBytes));
    put<uint32_t>(p + 8, frameId);
    put<uint32_t>(p + 12, cameraSeq);
    put<uint16_t>(p + 16, uint16_t(x0));
    put<uint16_t>(p + 18, uint16_t(y0));
    put<uint16_t>(p + 20, uint16_t(w));
    put<uint16_t>(p + 22, uint16_t(h));
    p[24] = uint8_t(hd.color);
    p[25] = uint8_t(hd.depth);
    p[26] = uint8_t(hd.depthCompression);
    p[27] = scale;
    put<uint32_t>(p + 28, uint32_t(color.size()));
    put<uint32_t>(p + 32, uint32_t(depth.size()));
    put<float>(p + 36, hd.depthLo);
    put<float>(p + 40, hd.depthHi);
    put<uint32_t>(p + 44, hd.flags);
    if (!color.empty()) std::memcpy(p + kTileHeaderBytes, color.data(), color.size());
    if (!depth.empty()) std::memcpy(p + kTileHeaderBytes + color.size(), depth.data(), depth.size());
  });
  out.tilesChanged = int(todo.size());
  for (auto& m : messages) out.bytes += m.size();
  out.tiles = std::move(messages);
  out.encodeMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

DecodedTile decodeTile(const uint8_t* data, size_t size) {
  if (size < kTileHeaderBytes) throw errorf("tile: ", size, " bytes is shorter than the ", kTileHeaderBytes, "-byte header");
  if (get<uint32_t>(data) != kTileMagic) throw Error("tile: bad magic (not a Raystream tile message)");
  if (get<uint16_t>(data + 4) != kTileVersion) throw errorf("tile: version ", get<uint16_t>(data + 4), " is not ", kTileVersion);
  const uint16_t headerBytes = get<uint16_t>(data + 6);
  if (headerBytes < kTileHeaderBytes || headerBytes > size) throw errorf("tile: header size ", headerBytes, " is invalid");
  DecodedTile t;
  TileHeader& h = t.header;
  h.frameId = get<uint32_t>(data + 8);
  h.cameraSeq = get<uint32_t>(data + 12);
  h.x = get<uint16_t>(data + 16);
  h.y = get<uint16_t>(data + 18);
  h.width = get<uint16_t>(data + 20);
  h.height = get<uint16_t>(data + 22);
  if (data[24] > 3 || data[25] > 3 || data[26] > 2) throw Error("tile: unknown colour, depth or compression code");
  h.color = ColorEncoding(data[24]);
  h.depth = DepthEncoding(data[25]);
  h.depthCompression = Compression(data[26]);
  h.scale = data[27];
  h.colorBytes = get<uint32_t>(data + 28);
  h.depthBytes = get<uint32_t>(data + 32);
  h.depthLo = get<float>(data + 36);
  h.depthHi = get<float>(data + 40);
  h.flags = get<uint32_t>(data + 44);
  if (uint64_t(headerBytes) + h.colorBytes + h.depthBytes != size)
    throw errorf("tile: header says ", headerBytes, " + ", h.colorBytes, " + ", h.depthBytes, " bytes, message has ", size);
  if (h.width == 0 || h.height == 0) throw Error("tile: zero width or height");
  const size_t pixels = size_t(h.width) * size_t(h.height);
  t.rgba.assign(pixels * 4, 0);
  t.depth.assign(pixels, std::numeric_limits<float>::infinity());
  if (h.flags & TileHeader::kEmpty) return t;
  const uint8_t* color = data + headerBytes;
  const uint8_t* depth = color + h.colorBytes;
  if (h.depth != DepthEncoding::kNone) {
    const int bpp = depthBytesPerPixel(h.depth);
    const std::vector<uint8_t> raw = decompressBytes(depth, h.depthBytes, pixels * size_t(bpp), h.depthCompression);
    const double levels = h.depth == DepthEncoding::kUint16 ? 65534.0 : 16777214.0;
    for (size_t i = 0; i < pixels; ++i) {
      if (h.depth == DepthEncoding::kFloat32) {
        t.depth[i] = get<float>(&raw[i * 4]);
        continue;
      }
      const uint32_t q = h.depth == DepthEncoding::kUint16
                             ? get<uint16_t>(&raw[i * 2])
                             : uint32_t(raw[i * 3]) | uint32_t(raw[i * 3 + 1]) << 8 | uint32_t(raw[i * 3 + 2]) << 16;
      if (q != 0) t.depth[i] = float(h.depthLo + double(q - 1) / levels * (double(h.depthHi) - h.depthLo));
    }
  }
  switch (h.color) {
    case ColorEncoding::kNone: break;
    case ColorEncoding::kRaw:
      if (h.colorBytes != pixels * 4) throw errorf("tile: raw colour has ", h.colorBytes, " bytes, expected ", pixels * 4);
      std::memcpy(t.rgba.data(), color, pixels * 4);
      break;
    case ColorEncoding::kJpeg: {
      int w = 0, hh = 0, sub = 0, cs = 0;
      if (tjDecompressHeader3(jpeg().decompress, color, h.colorBytes, &w, &hh, &sub, &cs) != 0 || w != h.width ||
          hh != h.height)
        throw Error("tile: colour is not a JPEG of the tile's size");
      if (tjDecompress2(jpeg().decompress, color, h.colorBytes, t.rgba.data(), w, w * 4, hh, TJPF_RGBA, 0) != 0)
        throw errorf("tile: JPEG decoding failed: ", tjGetErrorStr2(jpeg().decompress));
      for (size_t i = 0; i < pixels; ++i)  // JPEG has no alpha: coverage from the depth
        t.rgba[i * 4 + 3] = t.depth[i] < std::numeric_limits<float>::infinity() ? 255 : 0;
      break;
    }
    case ColorEncoding::kPng: {
      OIIO::Filesystem::IOMemReader mem(const_cast<uint8_t*>(color), h.colorBytes);
      OIIO::Filesystem::IOProxy* proxy = &mem;
      OIIO::ImageSpec config;
      config.attribute("oiio:UnassociatedAlpha", 1);  // the stored (premultiplied) bytes as they are
      config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
      auto in = OIIO::ImageInput::open("tile.png", &config);
      if (!in || in->spec().width != h.width || in->spec().height != h.height || in->spec().nchannels != 4)
        throw Error("tile: colour is not an RGBA PNG of the tile's size");
      if (!in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, t.rgba.data()))
        throw errorf("tile: PNG decoding failed: ", in->geterror());
      break;
    }
  }
  return t;
}

void applyTile(const DecodedTile& t, Frame& frame) {
  const TileHeader& h = t.header;
  if (h.x + h.width > frame.width || h.y + h.height > frame.height)
    throw errorf("tile ", h.x, ",", h.y, " ", h.width, "x", h.height, " does not fit a ", frame.width, "x", frame.height,
                 " frame");
  for (int y = 0; y < h.height; ++y)
    for (int x = 0; x < h.width; ++x) {
      const size_t src = size_t(y) * h.width + size_t(x);
      const size_t dst = size_t(h.y + y) * size_t(frame.width) + size_t(h.x + x);
      std::memcpy(&frame.rgba[dst * 4], &t.rgba[src * 4], 4);
      frame.depth[dst] = t.depth[src];
    }
}

}  // namespace rs
