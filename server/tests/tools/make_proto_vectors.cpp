// Writes the test vectors of proto/vectors that the C++, Python and TypeScript tests share:
//   tiles/        synthetic frames (deterministic) encoded in every combination the protocol
//                 names, with the decoded pixels the encoder promises (exact for lossless);
//   depth_bound/  client depth bound messages (RSDB) with the depth they decode to;
//   camera/       cameras.json: cameras from modelview / projection with the server's rays,
//                 projections and depth conversions (what a client's camera math must match);
//   particles/    particles messages (RSPT) of a small point set in every encoding, with the
//                 positions and values they decode to;
//   slices/       slice messages (RSSL) of a ramp, with and without values, with the colours
//                 and values they decode to.
//
//   make_proto_vectors VECTORS_DIR
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "encode/depth_bound.h"
#include "data/source.h"
#include "encode/particle_message.h"
#include "encode/slice_message.h"
#include "encode/tile_codec.h"
#include "math/camera.h"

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

nlohmann::json vec(const Vec3d& v) { return {v.x, v.y, v.z}; }

nlohmann::json matrix(const Mat4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) a.push_back(m[c][r]);
  return a;
}

void writeDepthBounds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  DepthBound b;
  b.seq = 9;
  b.width = 20;
  b.height = 12;
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x)
      b.depth.push_back((x * 3 + y) % 5 == 0 ? std::numeric_limits<float>::infinity()
                                             : float(1.5 + 0.05 * x + 0.125 * y));
  struct Case {
    const char* name;
    BoundEncoding enc;
    BoundCompression comp;
    bool clear;
  };
  const Case cases[] = {{"u16_deflate", BoundEncoding::kUint16, BoundCompression::kDeflate, false},
                        {"f32_none", BoundEncoding::kFloat32, BoundCompression::kNone, false},
                        {"u16_none", BoundEncoding::kUint16, BoundCompression::kNone, false},
                        {"clear", BoundEncoding::kUint16, BoundCompression::kNone, true}};
  nlohmann::json index = nlohmann::json::array();
  for (const Case& c : cases) {
    DepthBound src = b;
    if (c.clear) src = DepthBound{9, 0, 0, {}};
    const std::vector<uint8_t> m = encodeDepthBound(src, c.enc, c.comp);
    DepthBound d;
    DepthBoundError err;
    if (!decodeDepthBound(m.data(), m.size(), 1 << 24, d, err)) {
      std::fprintf(stderr, "%s: %s\n", c.name, err.message.c_str());
      std::exit(1);
    }
    writeBytes(dir / (std::string(c.name) + ".bin"), m.data(), m.size());
    writeBytes(dir / (std::string(c.name) + ".depth"), d.depth.data(), d.depth.size() * sizeof(float));
    index.push_back({{"name", c.name},
                     {"file", std::string(c.name) + ".bin"},
                     {"depth", std::string(c.name) + ".depth"},
                     {"seq", d.seq},
                     {"width", d.width},
                     {"height", d.height},
                     {"encoding", c.enc == BoundEncoding::kFloat32 ? "f32" : "u16"},
                     {"compression", c.comp == BoundCompression::kDeflate ? "deflate" : "none"}});
  }
  std::ofstream(dir / "index.json") << index.dump(2) << "\n";
}

void writeCameras(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  struct Case {
    std::string name;
    Camera camera;
  };
  // glFrustum with an off-centre window (l != -r, b != -t), as a tiled display uses.
  Mat4d frustum(0.0);
  const double l = -0.3, r = 0.5, bo = -0.2, t = 0.25, n = 0.8, f = 40;
  frustum[0][0] = 2 * n / (r - l);
  frustum[1][1] = 2 * n / (t - bo);
  frustum[2][0] = (r + l) / (r - l);
  frustum[2][1] = (t + bo) / (t - bo);
  frustum[2][2] = -(f + n) / (f - n);
  frustum[2][3] = -1;
  frustum[3][2] = -2 * f * n / (f - n);
  const Mat4d tilted = glm::lookAt(Vec3d(-2, 4, 3), Vec3d(0.2, 0.1, -0.3), Vec3d(0.2, 0, 1));
  const std::vector<Case> cases = {
      {"perspective", Camera::lookAt(Vec3d(3, 2, 1.5), Vec3d(0), Vec3d(0, 0, 1), 40, 0.5, 20, 320, 240)},
      {"off_axis", Camera::fromMatrices(tilted, frustum, 200, 100)},
      {"parallel", Camera::lookAtParallel(Vec3d(0, -5, 2), Vec3d(0), Vec3d(0, 0, 1), 1.5, 0.1, 12, 128, 128)},
  };
  nlohmann::json out = nlohmann::json::array();
  for (const Case& c : cases) {
    const Camera& cam = c.camera;
    nlohmann::json rays = nlohmann::json::array(), projections = nlohmann::json::array(),
                   depths = nlohmann::json::array();
    const double px[][2] = {{0, 0}, {cam.width() - 1.0, 0}, {cam.width() * 0.5, cam.height() * 0.5},
                            {17.25, cam.height() - 1.0}, {cam.width() * 0.8, cam.height() * 0.3}};
    for (const auto& p : px)
      for (double s : {0.0, 0.37, 1.0}) {
        const double depth = cam.zNear() + s * (cam.zFar() - cam.zNear());
        const Ray3d ray = cam.ray(p[0], p[1]);
        rays.push_back({{"pixel", {p[0], p[1]}}, {"depth", depth}, {"world", vec(ray.origin + depth * ray.dir)}});
      }
    for (const Vec3d& w : {Vec3d(0), Vec3d(0.5, -0.25, 0.75), Vec3d(-1, 1, 0.2), Vec3d(0.9, 0.9, -0.9)})
      projections.push_back({{"world", vec(w)}, {"window", vec(cam.project(w))}, {"linear", cam.linearDepth(w)}});
    for (double s : {0.0, 0.001, 0.1, 0.5, 0.9, 1.0}) {
      const double linear = cam.zNear() + s * (cam.zFar() - cam.zNear());
      depths.push_back({{"linear", linear}, {"window", cam.windowDepthFromLinear(linear)}});
    }
    out.push_back({{"name", c.name},
                   {"projection_kind", cam.projection() == Projection::kPerspective ? "perspective" : "parallel"},
                   {"modelview", matrix(cam.eyeFromWorld())},
                   {"projection", matrix(cam.clipFromEye())},
                   {"viewport", {cam.width(), cam.height()}},
                   {"near", cam.zNear()},
                   {"far", cam.zFar()},
                   {"view_direction", vec(cam.viewDirection())},
                   {"rays", rays},
                   {"projections", projections},
                   {"depths", depths}});
  }
  std::ofstream(dir / "cameras.json") << out.dump(1) << "\n";
}

}  // namespace

// A point set of 8 particles in 2 steps (particle 5 absent from step 1, particle 2's value
// not finite in step 0), messages in each encoding, and what they decode to: world positions
// as origin + q * scale in double of the float32 header values (null where absent), values
// likewise (null where none).
void writeParticles(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  std::vector<PointStep> steps(2);
  for (int s = 0; s < 2; ++s) {
    steps[size_t(s)].time = 0.25 * s;
    steps[size_t(s)].attributes.push_back({"speed", 1, {}});
    for (int i = 0; i < 8; ++i) {
      if (s == 1 && i == 5) continue;
      steps[size_t(s)].ids.push_back(i);
      for (int c = 0; c < 3; ++c) steps[size_t(s)].xyz.push_back(float(-1.0 + 0.3 * i + 0.7 * c + 0.05 * s * (c + 1)));
      steps[size_t(s)].attributes[0].values.push_back(s == 0 && i == 2 ? std::numeric_limits<float>::quiet_NaN() : float(2.0 + i + 0.5 * s));
    }
  }
  const PointSet set = assemblePointSet("vectors", std::move(steps), {});
  struct Case {
    const char* name;
    int step;
    bool float32, values, positions;
    uint32_t count;
  };
  const Case cases[] = {
      {"uint16_values", 1, false, true, true, 0},
      {"float32_values", 0, true, true, true, 0},
      {"uint16_values_only", 0, false, true, false, 0},
      {"uint16_first3", 1, false, false, true, 3},
  };
  nlohmann::json index = nlohmann::json::array();
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  for (const Case& c : cases) {
    ParticleEncoding e;
    e.count = c.count;
    e.float32 = c.float32;
    e.positions = c.positions;
    e.valueLo = set.attributes[0].lo;
    e.valueHi = set.attributes[0].hi;
    ParticleMessageInfo info;
    const std::vector<float> values = c.values ? set.channel("speed", c.step) : std::vector<float>{};
    const std::vector<uint8_t> msg = encodeParticles(set, 4, c.step, values, e, 0, info);
    const std::string file = std::string(c.name) + ".bin";
    std::ofstream(dir / file, std::ios::binary).write(reinterpret_cast<const char*>(msg.data()), std::streamsize(msg.size()));
    // Decoded as a client decodes it.
    float origin[3], scale[3], lo, vs;
    std::memcpy(origin, msg.data() + 32, 12);
    std::memcpy(scale, msg.data() + 44, 12);
    std::memcpy(&lo, msg.data() + 56, 4);
    std::memcpy(&vs, msg.data() + 60, 4);
    const uint32_t n = c.count ? c.count : set.count;
    nlohmann::json pos = nlohmann::json::array(), val = nlohmann::json::array();
    const size_t posBytes = !c.positions ? 0 : c.float32 ? size_t(n) * 12 : (size_t(n) * 6 + 3) / 4 * 4;
    for (uint32_t i = 0; i < n && c.positions; ++i) {
      nlohmann::json p = nlohmann::json::array();
      for (int a = 0; a < 3; ++a) {
        if (c.float32) {
          float f;
          std::memcpy(&f, msg.data() + 64 + 12 * i + 4 * size_t(a), 4);
          p.push_back(num(f));
        } else {
          uint16_t q, qx;
          std::memcpy(&q, msg.data() + 64 + 6 * i + 2 * size_t(a), 2);
          std::memcpy(&qx, msg.data() + 64 + 6 * i, 2);
          p.push_back(qx == kParticleAbsent ? nlohmann::json(nullptr) : nlohmann::json(double(origin[a]) + q * double(scale[a])));
        }
      }
      pos.push_back(p);
    }
    for (uint32_t i = 0; i < n && c.values; ++i) {
      if (c.float32) {
        float f;
        std::memcpy(&f, msg.data() + 64 + posBytes + 4 * i, 4);
        val.push_back(num(f));
      } else {
        uint16_t q;
        std::memcpy(&q, msg.data() + 64 + posBytes + 2 * i, 2);
        val.push_back(q == kParticleAbsent ? nlohmann::json(nullptr) : nlohmann::json(double(lo) + q * double(vs)));
      }
    }
    index.push_back({{"name", c.name}, {"file", file}, {"set", 4}, {"step", c.step}, {"count", n}, {"total", set.count},
                     {"time", set.times[size_t(c.step)]}, {"encoding", c.float32 ? "float32" : "uint16"},
                     {"has_positions", c.positions}, {"positions", c.positions ? pos : nlohmann::json(nullptr)},
                     {"values", c.values ? val : nlohmann::json(nullptr)},
                     {"max_error", {info.maxError.x, info.maxError.y, info.maxError.z}}, {"value_max_error", info.valueMaxError}});
  }
  std::ofstream(dir / "index.json") << index.dump(2) << "\n";
}

// A 5 x 4 x 3 ramp along x ((x + 1) / 2 on [-1, 1]^3, grayscale over its range) cut by an axial
// plane (with values, the box on the plane widened to square pixels: columns outside the grid
// have no value) and by an oblique one in a given rectangle (colours only).
void writeSlices(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const DataSet d = openData("gen:ramp:5x4x3");
  ObjectDesc o;
  o.colormap = "grayscale";
  const SliceSampler sampler(d.volume, o);
  SlicePlane axial;
  axial.axis = 2;
  axial.normal = Vec3d(0, 0, 1);
  axial.point = Vec3d(0, 0, 0.25);
  SlicePlane oblique;
  oblique.point = Vec3d(0.1, 0.0, 0.0);
  oblique.normal = glm::normalize(Vec3d(1, 1, 0));
  struct Case {
    const char* name;
    SliceView view;
    bool values;
  };
  const Case cases[] = {
      {"axial_values", makeSliceView(axial, sampler.box(), 6, 4), true},
      {"oblique_colors", makeSliceView(oblique, sampler.box(), 4, 3, std::array<double, 4>{-0.5, -0.5, 0.5, 0.5}, Vec3d(0, 0, 1)), false},
  };
  nlohmann::json index = nlohmann::json::array();
  for (const Case& c : cases) {
    const SliceImage img = renderSliceImage(sampler, c.view);
    const std::vector<uint8_t> msg = encodeSlice(img, 2, c.values, 0);
    const std::string file = std::string(c.name) + ".bin";
    std::ofstream(dir / file, std::ios::binary).write(reinterpret_cast<const char*>(msg.data()), std::streamsize(msg.size()));
    nlohmann::json values = nlohmann::json::array();
    for (float v : img.values) values.push_back(std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v));
    index.push_back({{"name", c.name}, {"file", file}, {"width", c.view.width}, {"height", c.view.height},
                     {"object", 2}, {"has_values", c.values}, {"rgba", img.rgba},
                     {"values", c.values ? values : nlohmann::json(nullptr)}});
  }
  std::ofstream(dir / "index.json") << index.dump(1) << "\n";
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_proto_vectors VECTORS_DIR\n");
    return 2;
  }
  const std::filesystem::path root(argv[1]);
  writeDepthBounds(root / "depth_bound");
  writeCameras(root / "camera");
  writeParticles(root / "particles");
  writeSlices(root / "slices");
  const std::filesystem::path dir = root / "tiles";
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
