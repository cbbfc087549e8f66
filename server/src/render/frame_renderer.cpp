#include "render/frame_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {
namespace {

// Per-worker scratch: one fragment buffer per object for the current tile, and the corner
// rays of screen interpolation (four lattices of at most (tile / 4)^2 rays each).
struct Scratch {
  std::vector<float> depth, rgba, value, limit, bound;
  std::vector<float> cornerDepth, cornerRgba, cornerValue, cornerLimit;
  void ensure(size_t objects, size_t pixels) {
    limit.resize(pixels);
    bound.resize(pixels);
    depth.resize(objects * pixels);
    rgba.resize(objects * pixels * 4);
    value.resize(objects * pixels);
  }
  void ensureCorners(size_t pixels) {
    cornerDepth.resize(pixels);
    cornerRgba.resize(pixels * 4);
    cornerValue.resize(pixels);
    cornerLimit.resize(pixels);
  }
};

uint8_t toByte(float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

// --- Thresholded screen interpolation (thesis 5.7.4.2) ---

constexpr int kBlock = 4;  // block side in pixels; corners 3 pixels apart
// A depth jump: the corners' linear depths differ by more than kMaxDepthSlope pixel
// footprints per pixel between them. A plane seen at angle a from its normal changes depth
// by tan(a) footprints per pixel, so surfaces up to atan(4) = 76 degrees interpolate and
// occluding edges, steeper walls and silhouettes are ray cast.
constexpr float kMaxDepthSlope = 4.0f;

void clearFragments(TileFragments& f, const PixelRect& r) {
  for (int y = r.y0; y < r.y1; ++y) {
    const size_t i = f.index(r.x0, y), w = size_t(r.width());
    std::fill_n(f.depth + i, w, std::numeric_limits<float>::infinity());
    std::fill_n(f.rgba + i * 4, w * 4, 0.0f);
    std::fill_n(f.value + i, w, std::numeric_limits<float>::quiet_NaN());
  }
}

// Lateral size of a pixel at linear depth t (rays are affine in the pixel, thesis 2.5.1).
float footprint(const RayGen& gen, float t) {
  return std::max(glm::length(gen.dOriginDx + t * gen.dDirDx), glm::length(gen.dOriginDy + t * gen.dDirDy));
}

// True when depths d[0..n) (all finite or all +inf) are one smooth surface over `pixels`.
bool noDepthJump(const RayGen& gen, const float* d, int n, float pixels) {
  float lo = d[0], hi = d[0];
  for (int i = 1; i < n; ++i) lo = std::min(lo, d[i]), hi = std::max(hi, d[i]);
  if (lo == std::numeric_limits<float>::infinity()) return true;        // all without a bound
  if (hi == std::numeric_limits<float>::infinity()) return false;       // bound on some only
  return hi - lo <= kMaxDepthSlope * pixels * footprint(gen, lo);
}

// Renders one object's pixels of r (inside tile) into f with screen interpolation at
// `threshold` (8-bit units). Blocks are 4 x 4 pixels from the tile's corner; pixels of r
// outside whole blocks are ray cast. Blocks that fail the test are cast whole (16 rays in
// two full 4 x 2 packets cost less than the 12 missing rays in three partial ones), so
// they equal the full render. Returns the pixels filled by interpolation.
uint64_t renderInterpolated(const ObjectRenderer& object, const RayGen& gen, const PixelRect& tile,
                            const PixelRect& r, TileFragments& f, int threshold, Scratch& s) {
  const int bx0 = (r.x0 - tile.x0 + kBlock - 1) / kBlock, bx1 = (r.x1 - tile.x0) / kBlock;
  const int by0 = (r.y0 - tile.y0 + kBlock - 1) / kBlock, by1 = (r.y1 - tile.y0) / kBlock;
  if (bx1 <= bx0 || by1 <= by0) {
    object.renderTile(gen, r, f);
    return 0;
  }
  const PixelRect blocks{tile.x0 + kBlock * bx0, tile.y0 + kBlock * by0, tile.x0 + kBlock * bx1,
                         tile.y0 + kBlock * by1};
  for (const PixelRect& m : {PixelRect{r.x0, r.y0, r.x1, blocks.y0}, PixelRect{r.x0, blocks.y1, r.x1, r.y1},
                             PixelRect{r.x0, blocks.y0, blocks.x0, blocks.y1},
                             PixelRect{blocks.x1, blocks.y0, r.x1, blocks.y1}})
    if (!m.empty()) object.renderTile(gen, m, f);

  // The corners: four lattices of rays 4 pixels apart (top-left, top-right, bottom-left,
  // bottom-right corners of the blocks), each traced in packets like a small image.
  const int nx = bx1 - bx0, ny = by1 - by0;
  const size_t lattice = size_t(nx) * size_t(ny);
  s.ensureCorners(lattice);
  for (int c = 0; c < 4; ++c) {
    const int cx = (c & 1) * (kBlock - 1), cy = (c >> 1) * (kBlock - 1);
    const RayGen g = gen.lattice(blocks.x0 + cx, blocks.y0 + cy, kBlock);
    TileFragments cf;
    cf.stride = nx;
    cf.depth = s.cornerDepth.data();
    cf.rgba = s.cornerRgba.data();
    cf.value = s.cornerValue.data();
    clearFragments(cf, PixelRect{0, 0, nx, ny});
    if (f.tFarLimit) {
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          s.cornerLimit[size_t(j) * size_t(nx) + size_t(i)] =
              f.tFarLimit[f.index(blocks.x0 + kBlock * i + cx, blocks.y0 + kBlock * j + cy)];
      cf.tFarLimit = s.cornerLimit.data();
    }
    object.renderTile(g, PixelRect{0, 0, nx, ny}, cf);
    f.rays += cf.rays;
    f.lostRays += cf.lostRays;
    f.concaveExits += cf.concaveExits;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const size_t from = size_t(j) * size_t(nx) + size_t(i);
        const size_t to = f.index(blocks.x0 + kBlock * i + cx, blocks.y0 + kBlock * j + cy);
        f.depth[to] = cf.depth[from];
        f.value[to] = cf.value[from];
        std::copy_n(cf.rgba + from * 4, 4, f.rgba + to * 4);
      }
  }

  // Per block: interpolate, or mark for casting; runs of cast blocks in a row go to the
  // kernel as one rect.
  const float limit = float(threshold) / 255.0f;
  uint64_t interpolated = 0;
  for (int j = 0; j < ny; ++j) {
    const int y = blocks.y0 + kBlock * j;
    int runStart = -1;
    for (int i = 0; i <= nx; ++i) {
      bool smooth = false;
      if (i < nx) {
        const int x = blocks.x0 + kBlock * i;
        const size_t corner[4] = {f.index(x, y), f.index(x + 3, y), f.index(x, y + 3), f.index(x + 3, y + 3)};
        float depth[4];
        int alpha = 0, finite = 0;
        for (int k = 0; k < 4; ++k) {
          depth[k] = f.depth[corner[k]];
          alpha += f.rgba[corner[k] * 4 + 3] > 0.0f;
          finite += depth[k] < std::numeric_limits<float>::infinity();
        }
        smooth = (alpha == 0 || alpha == 4) && (finite == 0 || finite == 4);
        for (int ch = 0; ch < 4 && smooth; ++ch) {
          float lo = f.rgba[corner[0] * 4 + size_t(ch)], hi = lo;
          for (int k = 1; k < 4; ++k) {
            const float v = f.rgba[corner[k] * 4 + size_t(ch)];
            lo = std::min(lo, v), hi = std::max(hi, v);
          }
          smooth = hi - lo < limit;
        }
        if (smooth && finite == 4) smooth = noDepthJump(gen, depth, 4, float(kBlock - 1));
        if (smooth && f.tFarLimit) {  // rays stop at a bound: it must be smooth too
          float bound[kBlock * kBlock];
          for (int v = 0; v < kBlock; ++v)
            for (int u = 0; u < kBlock; ++u) bound[v * kBlock + u] = f.tFarLimit[f.index(x + u, y + v)];
          smooth = noDepthJump(gen, bound, kBlock * kBlock, float(kBlock - 1));
        }
        if (smooth) {
          interpolated += kBlock * kBlock - 4;
          if (alpha == 4 || finite == 4) {
            const bool values = std::isfinite(f.value[corner[0]]) && std::isfinite(f.value[corner[1]]) &&
                                std::isfinite(f.value[corner[2]]) && std::isfinite(f.value[corner[3]]);
            for (int v = 0; v < kBlock; ++v)
              for (int u = 0; u < kBlock; ++u) {
                if ((u == 0 || u == kBlock - 1) && (v == 0 || v == kBlock - 1)) continue;
                const float wx = float(u) / float(kBlock - 1), wy = float(v) / float(kBlock - 1);
                const float w[4] = {(1.0f - wx) * (1.0f - wy), wx * (1.0f - wy), (1.0f - wx) * wy, wx * wy};
                const size_t p = f.index(x + u, y + v);
                float d = 0.0f, val = 0.0f, c[4] = {0, 0, 0, 0};
                for (int k = 0; k < 4; ++k) {
                  d += w[k] * depth[k];
                  val += w[k] * f.value[corner[k]];
                  for (int ch = 0; ch < 4; ++ch) c[ch] += w[k] * f.rgba[corner[k] * 4 + size_t(ch)];
                }
                f.depth[p] = finite == 4 ? d : std::numeric_limits<float>::infinity();
                f.value[p] = values ? val : std::numeric_limits<float>::quiet_NaN();
                std::copy_n(c, 4, f.rgba + p * 4);
              }
          }
        }
      }
      if (!smooth && i < nx && runStart < 0) runStart = i;
      if ((smooth || i == nx) && runStart >= 0) {
        const PixelRect run{blocks.x0 + kBlock * runStart, y, blocks.x0 + kBlock * i, y + kBlock};
        clearFragments(f, run);  // the corners are traced again with their neighbours
        object.renderTile(gen, run, f);
        runStart = -1;
      }
    }
  }
  return interpolated;
}

}  // namespace

std::vector<int> centreOutTileOrder(int tilesX, int tilesY) {
  std::vector<int> order(size_t(tilesX) * size_t(tilesY));
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  const double cx = 0.5 * (tilesX - 1), cy = 0.5 * (tilesY - 1);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const double ax = a % tilesX - cx, ay = a / tilesX - cy;
    const double bx = b % tilesX - cx, by = b / tilesX - cy;
    return ax * ax + ay * ay < bx * bx + by * by;
  });
  return order;
}

Frame renderFrame(const std::vector<const ObjectRenderer*>& objects, const Camera& camera,
                  const RenderOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.tileSize < 4 || options.tileSize > 1024)
    throw errorf("tile size ", options.tileSize, " is outside 4..1024");
  if (options.screenInterpolation < 0 || options.screenInterpolation > 255)
    throw errorf("screen interpolation threshold ", options.screenInterpolation, " is outside 0..255");
  if (objects.size() > size_t(kMaxObjects))
    throw errorf("a scene holds at most ", kMaxObjects, " objects, not ", objects.size());
  Frame frame;
  frame.resize(camera.width(), camera.height());

  // Per-object bounding viewports and ray generators (computed once per frame).
  const size_t n = objects.size();
  std::vector<PixelRect> rects(n);
  std::vector<RayGen> gens(n);
  PixelRect all{camera.width(), camera.height(), 0, 0};
  for (size_t k = 0; k < n; ++k) {
    // An object in its own frame sees the camera composed with its transform.
    const Mat4d* placed = objects[k]->frameTransform();
    const Camera objectCamera =
        placed ? Camera::fromMatrices(camera.eyeFromWorld() * *placed, camera.clipFromEye(), camera.width(), camera.height())
               : camera;
    objects[k]->prepareFrame(objectCamera);
    rects[k] = boundingViewport(objectCamera, objects[k]->worldBounds());
    gens[k] = RayGen::make(objectCamera, objects[k]->localOrigin());
    if (rects[k].empty()) continue;
    all = {std::min(all.x0, rects[k].x0), std::min(all.y0, rects[k].y0),
           std::max(all.x1, rects[k].x1), std::max(all.y1, rects[k].y1)};
  }
  if (all.empty()) all = {};
  frame.stats.boundingViewport = all;

  const int ts = options.tileSize;
  const int tilesX = (camera.width() + ts - 1) / ts, tilesY = (camera.height() + ts - 1) / ts;
  frame.stats.tilesTotal = tilesX * tilesY;
  std::vector<int> tiles;
  for (int t : centreOutTileOrder(tilesX, tilesY)) {
    const PixelRect tile{(t % tilesX) * ts, (t / tilesX) * ts,
                         std::min((t % tilesX + 1) * ts, camera.width()),
                         std::min((t / tilesX + 1) * ts, camera.height())};
    if (tile.overlaps(all)) tiles.push_back(t);
  }
  frame.stats.tilesRendered = int(tiles.size());

  for (size_t k = 0; k < n; ++k) objects[k]->beginFrame(gens[k], camera.width(), camera.height());
  struct EndFrame {
    const std::vector<const ObjectRenderer*>& objects;
    ~EndFrame() {
      for (const ObjectRenderer* o : objects) o->endFrame();
    }
  } endFrame{objects};
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::enumerable_thread_specific<uint64_t> rays(0), lost(0), concave(0), interpolated(0);
  std::atomic<bool> cancelled{false};
  const size_t tilePixels = size_t(ts) * size_t(ts);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, tiles.size(), 1),
      [&](const tbb::blocked_range<size_t>& range) {
        Scratch& s = scratch.local();
        s.ensure(n, tilePixels);
        for (size_t ti = range.begin(); ti != range.end(); ++ti) {
          if (options.cancel && options.cancel->load(std::memory_order_relaxed)) {
            cancelled.store(true, std::memory_order_relaxed);
            return;
          }
          const int t = tiles[ti];
          const PixelRect tile{(t % tilesX) * ts, (t / tilesX) * ts,
                               std::min((t % tilesX + 1) * ts, camera.width()),
                               std::min((t / tilesX + 1) * ts, camera.height())};
          // Render each object whose viewport overlaps this tile into its own buffer:
          // opaque ones first, then the others bounded by the nearest opaque depth.
          size_t usedCount = 0;
          TileFragments frags[kMaxObjects];
          float* limit = s.limit.data();
          const float* bound = nullptr;
          if (options.farBound) {
            float* b = s.bound.data();
            std::fill_n(b, tilePixels, std::numeric_limits<float>::infinity());
            for (int y = tile.y0; y < tile.y1; ++y)
              std::copy_n(options.farBound + size_t(y) * size_t(camera.width()) + size_t(tile.x0),
                          tile.x1 - tile.x0, b + size_t(y - tile.y0) * size_t(ts));
            std::copy_n(b, tilePixels, limit);
            bound = b;
          } else {
            std::fill_n(limit, tilePixels, std::numeric_limits<float>::infinity());
          }
          for (int pass = 0; pass < 2; ++pass) {
            for (size_t k = 0; k < n; ++k) {
              if (objects[k]->opaque() != (pass == 0)) continue;
              const PixelRect r = {std::max(tile.x0, rects[k].x0), std::max(tile.y0, rects[k].y0),
                                   std::min(tile.x1, rects[k].x1), std::min(tile.y1, rects[k].y1)};
              if (r.empty()) continue;
              TileFragments& f = frags[usedCount];
              f.x0 = tile.x0;
              f.y0 = tile.y0;
              f.stride = ts;
              f.depth = s.depth.data() + usedCount * tilePixels;
              f.rgba = s.rgba.data() + usedCount * tilePixels * 4;
              f.value = s.value.data() + usedCount * tilePixels;
              f.tFarLimit = pass == 1 ? limit : bound;
              f.rays = 0;
              f.lostRays = 0;
              f.concaveExits = 0;
              std::fill_n(f.depth, tilePixels, std::numeric_limits<float>::infinity());
              std::fill_n(f.rgba, tilePixels * 4, 0.0f);
              std::fill_n(f.value, tilePixels, std::numeric_limits<float>::quiet_NaN());
              if (options.screenInterpolation > 0)
                interpolated.local() +=
                    renderInterpolated(*objects[k], gens[k], tile, r, f, options.screenInterpolation, s);
              else
                objects[k]->renderTile(gens[k], r, f);
              rays.local() += f.rays;
              lost.local() += f.lostRays;
              concave.local() += f.concaveExits;
              ++usedCount;
              if (pass == 0 && bound) {
                // Opaque kernels may ignore the limit: drop what lies behind the bound.
                for (size_t i = 0; i < tilePixels; ++i)
                  if (f.depth[i] > bound[i]) {
                    f.depth[i] = std::numeric_limits<float>::infinity();
                    std::fill_n(f.rgba + i * 4, 4, 0.0f);
                    f.value[i] = std::numeric_limits<float>::quiet_NaN();
                  }
              }
              if (pass == 0)
                for (size_t i = 0; i < tilePixels; ++i) limit[i] = std::min(limit[i], f.depth[i]);
            }
          }
          if (usedCount == 0) continue;
          // Merge: sort the fragments of each pixel by depth, composite front to back.
          for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
              const size_t li = frags[0].index(x, y);
              int order[kMaxObjects];
              int m = 0;
              for (size_t u = 0; u < usedCount; ++u) {
                if (frags[u].rgba[li * 4 + 3] <= 0.0f) continue;
                int pos = m++;
                while (pos > 0 && frags[order[pos - 1]].depth[li] > frags[u].depth[li]) {
                  order[pos] = order[pos - 1];
                  --pos;
                }
                order[pos] = int(u);
              }
              if (m == 0) continue;
              float c[4] = {0, 0, 0, 0};
              for (int o = 0; o < m; ++o) {
                const float* src = frags[order[o]].rgba + li * 4;
                const float keep = 1.0f - c[3];
                for (int ch = 0; ch < 4; ++ch) c[ch] += keep * src[ch];
              }
              const size_t pi = size_t(y) * size_t(camera.width()) + size_t(x);
              for (int ch = 0; ch < 4; ++ch) frame.rgba[pi * 4 + size_t(ch)] = toByte(c[ch]);
              frame.depth[pi] = frags[order[0]].depth[li];
              frame.value[pi] = frags[order[0]].value[li];
            }
          }
        }
      },
      tbb::simple_partitioner());

  frame.stats.cancelled = cancelled.load();
  for (uint64_t r : rays) frame.stats.rays += r;
  for (uint64_t r : lost) frame.stats.lostRays += r;
  for (uint64_t r : concave) frame.stats.concaveExits += r;
  for (uint64_t p : interpolated) frame.stats.interpolatedPixels += p;
  frame.stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace rs
