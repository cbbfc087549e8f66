#include "render/frame_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {
namespace {

// Per-worker scratch: one fragment buffer per object for the current tile.
struct Scratch {
  std::vector<float> depth, rgba, value, limit, bound;
  void ensure(size_t objects, size_t pixels) {
    limit.resize(pixels);
    bound.resize(pixels);
    depth.resize(objects * pixels);
    rgba.resize(objects * pixels * 4);
    value.resize(objects * pixels);
  }
};

uint8_t toByte(float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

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
    rects[k] = boundingViewport(camera, objects[k]->worldBounds());
    gens[k] = RayGen::make(camera, objects[k]->localOrigin());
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

  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::enumerable_thread_specific<uint64_t> rays(0), lost(0);
  const size_t tilePixels = size_t(ts) * size_t(ts);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, tiles.size(), 1),
      [&](const tbb::blocked_range<size_t>& range) {
        Scratch& s = scratch.local();
        s.ensure(n, tilePixels);
        for (size_t ti = range.begin(); ti != range.end(); ++ti) {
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
              std::fill_n(f.depth, tilePixels, std::numeric_limits<float>::infinity());
              std::fill_n(f.rgba, tilePixels * 4, 0.0f);
              std::fill_n(f.value, tilePixels, std::numeric_limits<float>::quiet_NaN());
              objects[k]->renderTile(gens[k], r, f);
              rays.local() += f.rays;
              lost.local() += f.lostRays;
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

  for (uint64_t r : rays) frame.stats.rays += r;
  for (uint64_t r : lost) frame.stats.lostRays += r;
  frame.stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace rs
