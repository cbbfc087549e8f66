// Mode casting (thesis 5.6): a casting mold (the surface) over the metal of a filling
// simulation on a rectilinear grid (color_data), in two ray casting passes per ray.
//
//   1. The mold: every triangle the ray meets in [t0, t1] (Embree packets, re-entered past
//      each hit), each classified as entering or leaving the mold by its outward normal
//      (the triangles' winding, right-handed). Entering / leaving pairs give the intervals
//      inside the mold; a ray whose first hit leaves starts inside (a cut by the clip box
//      or the near plane, 5.6.4), one whose last hit enters ends inside.
//   2. The metal: in each interval the grid is walked cell by cell (3D DDA) and the first
//      point where metal_field >= metal_iso is found exactly on the trilinear interpolant
//      (the cubic along the ray, render/kernels/grid/iso_cubic.h); only cells holding
//      metal whose result values fall in an active region are tested (5.6.2: results in 32
//      bins over the window, a 32-bit mask per cell, the active mask per frame: toggling
//      regions rebuilds nothing). The result (color_field) at the hit is the trilinear
//      interpolant over the corners that hold metal, normalised by their weight (5.6.1),
//      or the nearest metal corner's (color_interpolation nearest).
//
// Mapping (5.6.3): grid cells that a mold triangle's box overlaps are boundary cells; a
// metal hit reached from a mold entry through boundary cells only lies at the mold wall, and
// its result colour is shown on the mold's triangle (its normal, opaque). Otherwise the mold
// triangles in front are drawn semi-transparent (mold_opacity, material colour) over the metal,
// whose surface is shaded with the metal field's gradient; a pocket of air inside the metal
// (a second entry into air) shows as such. Without metal on the ray the mold layers alone.
//
// 4D animation (5.6.5): the renderers of a playback's time steps share a CastingPassCache.
// The mold's crossings of every pixel's ray are kept there for the frame's rays (the camera):
// while the camera stands still, every step's frame runs only the second passes. A pixel's
// list is reused when it answers the new frame exactly as a new first pass would (it ended
// by a miss, by filling kMaxLayers, or past the new ray end); otherwise the ray is traced
// again. So a cached frame is bit-identical to an uncached one. The cells that mold
// triangles overlap (the boundary, fixed for mold and grid) are shared too.
//
// Not yet: the thesis' explicit kd-tree over metal cells (cells are skipped one by one by
// their masks), the metal surface as voxel faces with nearest interpolation (the result is
// the nearest corner's; the surface stays trilinear), shadows.
#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>

#include "accel/surface/surface_bvh.h"
#include "render/kernels/grid/iso_cubic.h"
#include "render/kernels/surface/embree_packets.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "util/error.h"

namespace rs {
namespace {

using namespace surface;

constexpr int kMaxLayers = 16;  // mold crossings kept per ray

struct Crossing {
  float t;
  float u, v;
  int32_t code;  // 2 prim + enters
  int prim() const { return code >> 1; }
  bool enters() const { return (code & 1) != 0; }
};

// A crossing with the mold's lighting there (phongTerms: colour = base * k + s), as the
// cache keeps it (the thesis keeps the triangles' normals and colours).
struct Layer {
  float t;
  int32_t code;
  Vec3f k, s;
  bool enters() const { return (code & 1) != 0; }
};

// How a ray's first pass ended: what a later frame with another ray end t1 may reuse.
enum class PassEnd : uint8_t {
  kMiss,  // no more crossings: the list is every crossing from t0 on
  kFull,  // kMaxLayers crossings (or rounds) used: a new pass would stop at the same place
  kPast,  // stopped at the first crossing past t1: valid for any t1 before that crossing
};

}  // namespace

// 4D animation's shared state (see the top of the file). Entries are per frame pixel; the
// pool of layers is filled by packets through an atomic bump pointer (no allocation in
// renderTile; a packet that finds the pool full is not cached and the next frame's
// beginFrame grows the pool). One frame at a time: a frame that begins while another is in
// flight turns the cache off until both have ended (a session renders one frame at a time).
class CastingPassCache final : public StepShare {
 public:
  struct Entry {
    uint32_t stamp = 0;  // == generation_: computed for the current rays
    uint32_t offset = 0;
    uint8_t count = 0;
    PassEnd end = PassEnd::kMiss;
    float lastT = 0.0f;
  };

  std::string describe() const override { return "casting first pass cache"; }
  uint64_t reusedRays() const override { return reused_.load(); }
  void addReused(uint64_t n) { reused_.fetch_add(n, std::memory_order_relaxed); }
  uint64_t bytes() const override {
    return entries_.capacity() * sizeof(Entry) + pool_.capacity() * sizeof(Layer) + boundary_.capacity();
  }

  void begin(const RayGen& gen, int width, int height) {
    if (inFlight_.fetch_add(1) != 0) {
      disabled_.store(true);
      return;
    }
    disabled_.store(false);
    const size_t pixels = size_t(width) * size_t(height);
    bool reset = !(haveKey_ && gen == key_ && width == width_ && height == height_);
    const size_t most = std::min(pixels * kMaxPoolPerPixel, kMaxPoolBytes / sizeof(Layer));
    bool grown = false;
    if (overflowed_.exchange(false) && pool_.size() < most) {
      pool_.assign(std::min(most, std::max(pool_.size() * 2, pixels)), Layer{});
      reset = grown = true;
    }
    // New rays (the camera moved): nothing is stored for them until they come a second time,
    // so a moving camera pays only this comparison.
    storing_ = !reset || grown;
    if (reset) {
      key_ = gen;
      haveKey_ = true;
      width_ = width;
      height_ = height;
      if (entries_.size() != pixels) entries_.assign(pixels, Entry{});
      const size_t start = std::min(pixels * kStartPoolPerPixel, most);
      if (pool_.size() < start) pool_.assign(start, Layer{});
      used_.store(0);
      if (++generation_ == 0) {  // wrapped: old stamps could match again
        std::fill(entries_.begin(), entries_.end(), Entry{});
        generation_ = 1;
      }
    }
  }
  void end() { inFlight_.fetch_sub(1); }

  // Whether the rays are this frame's pixels and the cache is on.
  bool usable(const RayGen& gen) const { return !disabled_.load(std::memory_order_relaxed) && haveKey_ && gen == key_; }
  bool storing() const { return storing_; }
  bool inFrame(int x, int y) const { return x >= 0 && y >= 0 && x < width_ && y < height_; }
  Entry& entry(int x, int y) { return entries_[size_t(y) * size_t(width_) + size_t(x)]; }
  // The kept list for ray end t1, or null.
  const Layer* lookup(int x, int y, float t1, int& count) {
    const Entry& e = entry(x, y);
    if (e.stamp != generation_) return nullptr;
    if (e.end == PassEnd::kPast && !(e.lastT > t1)) return nullptr;
    count = e.count;
    return pool_.data() + e.offset;
  }
  // Room for n layers (one bump of the pool's pointer), or null when the pool is full (the
  // next frame's begin grows it).
  Layer* reserve(size_t n) {
    const size_t at = used_.fetch_add(n, std::memory_order_relaxed);
    if (at + n > pool_.size()) {
      overflowed_.store(true, std::memory_order_relaxed);
      return nullptr;
    }
    return pool_.data() + at;
  }
  // Pixel (x, y)'s list: count layers from `at` (in the pool, filled).
  void commit(int x, int y, const Layer* at, int count, PassEnd how) {
    Entry& e = entry(x, y);
    e.offset = uint32_t(at - pool_.data());
    e.count = uint8_t(count);
    e.end = how;
    e.lastT = count > 0 ? at[count - 1].t : 0.0f;
    e.stamp = generation_;
  }

  // The boundary cells of mold and grid, built by the first step's renderer.
  std::once_flag boundaryOnce;
  std::vector<uint8_t> boundary_;

 private:
  static constexpr size_t kStartPoolPerPixel = 4, kMaxPoolPerPixel = 8;
  static constexpr size_t kMaxPoolBytes = size_t(512) << 20;  // beyond, pixels are traced every step
  RayGen key_{};
  bool haveKey_ = false, storing_ = false;
  int width_ = 0, height_ = 0;
  uint32_t generation_ = 0;
  std::vector<Entry> entries_;
  std::vector<Layer> pool_;
  std::atomic<size_t> used_{0};
  std::atomic<bool> overflowed_{false}, disabled_{false};
  std::atomic<int> inFlight_{0};
  std::atomic<uint64_t> reused_{0};
};

namespace {

class CastingRenderer final : public ObjectRenderer {
 public:
  CastingRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
                  std::shared_ptr<const SurfaceBvh> bvh, std::shared_ptr<const Volume> grid,
                  std::shared_ptr<CastingPassCache> cache)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights), bvh_(std::move(bvh)), grid_(std::move(grid)),
        cache_(std::move(cache)),
        colormap_(objectColorMap(desc)) {
    checkSurfaceObject(*mesh_, desc_, grid_.get());
    origin_ = bvh_->origin();
    metal_ = &grid_->fieldStep(desc_.casting.metalField, desc_.timeStep);
    result_ = &grid_->fieldStep(desc_.tet.colorField, desc_.timeStep);
    iso_ = castingMetalIso(*grid_, desc_);
    const ValueRange r = result_->range();
    colorWindow(desc_, r, lo_, hi_);
    for (int a = 0; a < 3; ++a) {
      for (double p : grid_->planes[size_t(a)]) planes_[a].push_back(float(p - origin_[a]));
      dims_[a] = grid_->dims[size_t(a)];
    }
    // The two fields of this step as float (2 x 4 bytes per grid point): the walk reads
    // corners without the per-value type dispatch of FieldData::valueAt.
    metalF_.resize(size_t(grid_->pointCount()));
    resultF_.resize(size_t(grid_->pointCount()));
    for (size_t i = 0; i < metalF_.size(); ++i) {
      metalF_[i] = float(metal_->valueAt(i));
      resultF_[i] = float(result_->valueAt(i));
    }
    buildCells();
    if (cache_) {
      std::call_once(cache_->boundaryOnce, [&] { cache_->boundary_ = boundaryCells(); });
      boundary_ = &cache_->boundary_;
    } else {
      ownBoundary_ = boundaryCells();
      boundary_ = &ownBoundary_;
    }
    bounds_ = surfaceObjectBounds(*mesh_, desc_);
    if (desc_.clipBox) {
      clip_ = LocalBox{Vec3f(desc_.clipBox->lo - origin_), Vec3f(desc_.clipBox->hi - origin_)};
      const Box3d in = mesh_->bounds().intersect(*desc_.clipBox);
      const Vec3d size = in.hi - in.lo;
      empty_ = !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);
    }
    sameCrossing_ = float(1e-5 * mesh_->bounds().diagonal());
  }

  Box3d worldBounds() const override { return bounds_; }
  Vec3d localOrigin() const override { return origin_; }
  bool opaque() const override { return false; }
  std::string describe() const override {
    return std::string("surface-casting/") + SurfaceBvh::kName + "+cells" + (cache_ ? "+pass-cache" : "");
  }
  void beginFrame(const RayGen& gen, int width, int height) const override {
    if (cache_) cache_->begin(gen, width, height);
  }
  void endFrame() const override {
    if (cache_) cache_->end();
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    if (empty_) return;
    CastingPassCache* cache = cache_ && cache_->usable(gen) ? cache_.get() : nullptr;
    constexpr int pw = 4, ph = 2;
    Lanes l;
    l.n = 8;
    int px[kMaxLanes], py[kMaxLanes];
    float t0[kMaxLanes], t1[kMaxLanes];
    Crossing hits[kMaxLanes][kMaxLayers];
    const Layer* layers[kMaxLanes];  // from the cache, else null (hits)
    int count[kMaxLanes];
    PassEnd ends[kMaxLanes];
    uint64_t reused = 0;
    for (int y = rect.y0; y < rect.y1; y += ph)
      for (int x = rect.x0; x < rect.x1; x += pw) {
        int traced = 0, any = 0;
        for (int i = 0; i < l.n; ++i) {
          px[i] = x + i % pw;
          py[i] = y + i / pw;
          l.valid[i] = 0;
          count[i] = 0;
          layers[i] = nullptr;
          if (!rect.contains(px[i], py[i])) continue;
          ++out.rays;
          Vec3f o, d;
          pixelRay(gen, px[i], py[i], out, clip_, o, d, t0[i], t1[i]);
          const float a0 = t0[i], a1 = t1[i];
          l.ox[i] = o.x, l.oy[i] = o.y, l.oz[i] = o.z;
          l.dx[i] = d.x, l.dy[i] = d.y, l.dz[i] = d.z;
          if (!(a0 <= a1)) continue;
          any = 1;
          if (cache && cache->inFrame(px[i], py[i]))
            if ((layers[i] = cache->lookup(px[i], py[i], a1, count[i]))) {
              ++reused;
              continue;
            }
          // The first pass runs to the camera's far plane: a ray's first crossing after t1
          // still tells whether it is inside the mold at t1 (and so at t0).
          l.tnear[i] = a0;
          l.tfar[i] = gen.tFar;
          l.valid[i] = -1, traced = 1;
        }
        if (!any) continue;
        if (traced) {
          int mask[kMaxLanes];
          std::copy_n(l.valid, l.n, mask);
          firstPass(l, hits, count, ends, t1);
          if (cache && cache->storing()) store(*cache, l, mask, px, py, hits, count, ends, layers);
        }
        for (int i = 0; i < l.n; ++i) {
          if (!(t0[i] <= t1[i]) || !rect.contains(px[i], py[i])) continue;
          const Vec3f o(l.ox[i], l.oy[i], l.oz[i]), d(l.dx[i], l.dy[i], l.dz[i]);
          const size_t pixel = out.index(px[i], py[i]);
          if (layers[i])
            shadeRay(o, d, t0[i], t1[i], layers[i], count[i], pixel, out);
          else
            shadeRay(o, d, t0[i], t1[i], hits[i], count[i], pixel, out);
        }
      }
    if (cache && reused) cache->addReused(reused);
  }

 private:
  // --- pass 1: the mold's crossings along each ray ---
  // The traced lanes (mask) into the cache, with the mold's lighting at every crossing.
  void store(CastingPassCache& cache, const Lanes& l, const int* mask, const int* px, const int* py,
             const Crossing (*hits)[kMaxLayers], const int* count, const PassEnd* ends, const Layer** layers) const {
    size_t total = 0;
    for (int i = 0; i < l.n; ++i)
      if (mask[i] && cache.inFrame(px[i], py[i])) total += size_t(count[i]);
    Layer* at = cache.reserve(total);
    if (!at) return;
    for (int i = 0; i < l.n; ++i) {
      if (!mask[i] || !cache.inFrame(px[i], py[i])) continue;
      const Vec3f toEye = -glm::normalize(Vec3f(l.dx[i], l.dy[i], l.dz[i]));
      for (int k = 0; k < count[i]; ++k) {
        at[k].t = hits[i][k].t;
        at[k].code = hits[i][k].code;
        terms(hits[i][k], toEye, at[k].k, at[k].s);
      }
      cache.commit(px[i], py[i], at, count[i], ends[i]);
      layers[i] = at;
      at += count[i];
    }
  }

  // --- pass 1: the mold's crossings along each ray ---
  void firstPass(Lanes& l, Crossing (*hits)[kMaxLayers], int* count, PassEnd* ends, const float* t1) const {
    for (int i = 0; i < l.n; ++i) ends[i] = PassEnd::kFull;
    for (int round = 0; round < kMaxLayers; ++round) {
      int any = 0;
      for (int i = 0; i < l.n; ++i) any |= l.valid[i];
      if (!any) return;
      intersect(bvh_->scene(), l);
      for (int i = 0; i < l.n; ++i) {
        if (!l.valid[i]) continue;
        if (l.prim[i] < 0) {
          l.valid[i] = 0;
          ends[i] = PassEnd::kMiss;
          continue;
        }
        const float t = l.tfar[i];
        const bool enters = entering(size_t(l.prim[i]), Vec3f(l.dx[i], l.dy[i], l.dz[i]));
        // A ray through an edge or vertex meets the triangles there at the same t: one crossing.
        const bool repeat = count[i] > 0 && hits[i][count[i] - 1].enters() == enters &&
                            t - hits[i][count[i] - 1].t <= sameCrossing_;
        if (!repeat) hits[i][count[i]++] = Crossing{t, l.u[i], l.v[i], 2 * l.prim[i] + (enters ? 1 : 0)};
        // Past t1 one crossing is enough (it says whether the ray is inside at t1).
        if (t > t1[i]) {
          l.valid[i] = 0;
          ends[i] = PassEnd::kPast;
        } else if (count[i] == kMaxLayers) {
          l.valid[i] = 0;
        }
        l.tnear[i] = t + sameCrossing_;
        l.tfar[i] = std::numeric_limits<float>::infinity();
      }
    }
  }

  bool entering(size_t prim, const Vec3f& d) const {
    const auto& v = mesh_->triangles[prim];
    const Vec3d& a = mesh_->points[size_t(v[0])];
    const Vec3d n = glm::cross(mesh_->points[size_t(v[1])] - a, mesh_->points[size_t(v[2])] - a);
    return glm::dot(n, Vec3d(d)) < 0.0;
  }

  // --- pass 2 and the pixel ---
  struct Metal {
    bool hit = false;
    float t = 0.0f;
    Vec3f n{0.0f};
    double value = 0.0;
    bool mapped = false;
  };

  // hits: Crossing (traced) or Layer (kept, with the lighting); the same colours either way.
  template <class Hit>
  void shadeRay(const Vec3f& o, const Vec3f& d, float t0, float t1, const Hit* hits, int n, size_t pixel,
                TileFragments& out) const {
    // The intervals inside the mold within [t0, t1].
    const Vec3f toEye = -glm::normalize(d);
    Vec4f acc(0.0f);  // premultiplied, front to back
    float depth = kInfF;
    double value = std::numeric_limits<double>::quiet_NaN();
    bool inside = n > 0 && !hits[0].enters();  // the first crossing leaves: the ray starts inside
    float start = t0;
    int startHit = -1;  // the crossing the interval began at (-1: the cut at t0)
    for (int k = 0; k <= n && acc.a < 0.999f; ++k) {
      const bool past = k == n || hits[k].t > t1;
      const float tk = past ? t1 : hits[k].t;
      if (inside && tk > start) {
        const Metal m = metal(o, d, start, tk, startHit >= 0);
        if (m.hit) {
          Vec3f c;
          if (m.mapped) {
            c = moldColor(hits[startHit], toEye, valueColor(m.value));
          } else {
            c = shadePhong<float>(desc_.material, lights_, m.n, toEye, valueColor(m.value));
          }
          const float w = 1.0f - acc.a;
          acc += Vec4f(w * c, w);
          if (!(depth < kInfF)) depth = m.mapped ? hits[startHit].t : m.t;
          value = m.value;
          break;
        }
      }
      if (past) break;
      // The mold's triangle: semi-transparent.
      const float alpha = float(desc_.casting.moldOpacity);
      if (alpha > 0.0f) {
        const Vec3f c = moldColor(hits[k], toEye, Vec3f(desc_.material.color));
        const float w = (1.0f - acc.a) * alpha;
        acc += Vec4f(w * c, w);
        if (!(depth < kInfF)) depth = hits[k].t;
      }
      inside = hits[k].enters();
      start = hits[k].t;
      startHit = k;
    }
    if (!(acc.a > 0.0f)) return;
    out.depth[pixel] = depth;
    for (int c = 0; c < 4; ++c) out.rgba[4 * pixel + size_t(c)] = acc[c];
    out.value[pixel] = float(value);
  }

  Vec3f valueColor(double v) const { return Vec3f(colormap_.map((v - lo_) / (hi_ - lo_))); }

  // The mold's lighting at a crossing: colour = base * k + s.
  void terms(const Crossing& h, const Vec3f& toEye, Vec3f& k, Vec3f& s) const {
    const auto& cn = bvh_->normals()[size_t(h.prim())];
    Vec3f nrm = (1.0f - h.u - h.v) * cn[0] + h.u * cn[1] + h.v * cn[2];
    const float len = glm::length(nrm);
    nrm = len > 1e-6f ? nrm / len : toEye;
    phongTerms<float>(desc_.material, lights_, nrm, toEye, k, s);
  }
  Vec3f moldColor(const Crossing& h, const Vec3f& toEye, const Vec3f& base) const {
    Vec3f k, s;
    terms(h, toEye, k, s);
    return base * k + s;
  }
  static Vec3f moldColor(const Layer& h, const Vec3f&, const Vec3f& base) { return base * h.k + h.s; }

  // The first metal point in [a, b] (cells of active regions only) by a DDA over the grid.
  Metal metal(const Vec3f& o, const Vec3f& d, float a, float b, bool fromMold) const {
    Metal m;
    // Cut to the grid's box.
    for (int ax = 0; ax < 3; ++ax) {
      const float lo = planes_[ax].front(), hi = planes_[ax].back();
      if (d[ax] == 0.0f) {
        if (o[ax] < lo || o[ax] > hi) return m;
        continue;
      }
      float ta = (lo - o[ax]) / d[ax], tb = (hi - o[ax]) / d[ax];
      if (ta > tb) std::swap(ta, tb);
      if (ta > a) {  // the ray enters the grid after the interval starts: not from the mold wall
        fromMold = false;
        a = ta;
      }
      b = std::min(b, tb);
    }
    if (!(a <= b)) return m;
    // The start cell.
    int c[3];
    float next[3];
    int step[3];
    const Vec3f p = o + a * d;
    for (int ax = 0; ax < 3; ++ax) {
      const auto& pl = planes_[ax];
      int k = int(std::upper_bound(pl.begin(), pl.end(), p[ax]) - pl.begin()) - 1;
      k = std::clamp(k, 0, int(dims_[ax]) - 2);
      c[ax] = k;
      step[ax] = d[ax] > 0.0f ? 1 : d[ax] < 0.0f ? -1 : 0;
      next[ax] = step[ax] > 0 ? (pl[size_t(k) + 1] - o[ax]) / d[ax]
                 : step[ax] < 0 ? (pl[size_t(k)] - o[ax]) / d[ax]
                                : kInfF;
    }
    bool allBoundary = fromMold;
    float tc = a;
    for (int guard = 0; guard < 1 << 20; ++guard) {
      const float te = std::min({next[0], next[1], next[2], b});
      const size_t cell = cellIndex(c);
      allBoundary = allBoundary && (*boundary_)[cell];
      // A block of kBlock^3 cells without active metal is left in one step (5.6.2: the masks
      // skip whole nodes). Not while the walk may still be mapped onto the mold (it must see
      // each cell's boundary flag).
      if (!allBoundary) {
        const size_t blk = blockIndex(c);
        if (!(blockMax_[blk] >= float(iso_) && (blockMask_[blk] & desc_.casting.regionMask))) {
          if (!leaveBlock(c, next, step, o, d, b, tc)) return m;
          continue;
        }
      }
      if (cellMax_[cell] >= float(iso_) && (cellMask_[cell] & desc_.casting.regionMask)) {
        float s;
        if (cellHit(c, o, d, tc, te, s)) {
          m.hit = true;
          m.t = tc + s;
          const Vec3f q = o + m.t * d;
          m.value = resultAt(c, q);
          m.mapped = allBoundary;
          m.n = metalNormal(c, q, d, s == 0.0f && tc == a);
          return m;
        }
      }
      if (te >= b) return m;
      const int ax = next[0] <= next[1] && next[0] <= next[2] ? 0 : next[1] <= next[2] ? 1 : 2;
      c[ax] += step[ax];
      if (c[ax] < 0 || c[ax] > int(dims_[ax]) - 2) return m;
      next[ax] = step[ax] > 0 ? (planes_[ax][size_t(c[ax]) + 1] - o[ax]) / d[ax] : (planes_[ax][size_t(c[ax])] - o[ax]) / d[ax];
      tc = te;
    }
    return m;
  }

  // From cell c to the first cell past its block (the DDA's state updated as the cell by cell
  // walk would leave it); false when the ray ends first or leaves the grid.
  bool leaveBlock(int* c, float* next, const int* step, const Vec3f& o, const Vec3f& d, float b, float& tc) const {
    float tx[3];
    for (int ax = 0; ax < 3; ++ax) {
      const int bc = c[ax] / kBlock, cells = int(dims_[ax]) - 1;
      tx[ax] = step[ax] > 0   ? (planes_[ax][size_t(std::min((bc + 1) * kBlock, cells))] - o[ax]) / d[ax]
               : step[ax] < 0 ? (planes_[ax][size_t(bc * kBlock)] - o[ax]) / d[ax]
                              : kInfF;
    }
    const int ax = tx[0] <= tx[1] && tx[0] <= tx[2] ? 0 : tx[1] <= tx[2] ? 1 : 2;
    const float te = tx[ax];
    if (te >= b) return false;
    for (int a = 0; a < 3; ++a) {
      if (a == ax) continue;
      while (step[a] != 0 && next[a] < te) {
        c[a] += step[a];
        next[a] = step[a] > 0 ? (planes_[a][size_t(c[a]) + 1] - o[a]) / d[a] : (planes_[a][size_t(c[a])] - o[a]) / d[a];
      }
    }
    c[ax] = step[ax] > 0 ? (c[ax] / kBlock + 1) * kBlock : (c[ax] / kBlock) * kBlock - 1;
    if (c[ax] < 0 || c[ax] > int(dims_[ax]) - 2) return false;
    next[ax] = step[ax] > 0 ? (planes_[ax][size_t(c[ax]) + 1] - o[ax]) / d[ax] : (planes_[ax][size_t(c[ax])] - o[ax]) / d[ax];
    tc = te;
    return true;
  }

  size_t blockIndex(const int* c) const {
    return size_t(c[0] / kBlock) + size_t(blocks_[0]) * (size_t(c[1] / kBlock) + size_t(blocks_[1]) * size_t(c[2] / kBlock));
  }
  size_t cellIndex(const int* c) const {
    return size_t(c[0]) + size_t(dims_[0] - 1) * (size_t(c[1]) + size_t(dims_[1] - 1) * size_t(c[2]));
  }
  size_t pointIndex(int i, int j, int k) const {
    return size_t(i) + size_t(dims_[0]) * (size_t(j) + size_t(dims_[1]) * size_t(k));
  }
  void corners(const std::vector<float>& f, const int* c, float v[8]) const {
    const size_t base = pointIndex(c[0], c[1], c[2]), dy = size_t(dims_[0]), dz = size_t(dims_[0] * dims_[1]);
    v[0] = f[base], v[1] = f[base + 1], v[2] = f[base + dy], v[3] = f[base + dy + 1];
    v[4] = f[base + dz], v[5] = f[base + dz + 1], v[6] = f[base + dz + dy], v[7] = f[base + dz + dy + 1];
  }
  Vec3f cellLocal(const int* c, const Vec3f& q) const {
    Vec3f u;
    for (int ax = 0; ax < 3; ++ax) {
      const float lo = planes_[ax][size_t(c[ax])], hi = planes_[ax][size_t(c[ax]) + 1];
      u[ax] = (q[ax] - lo) / (hi - lo);
    }
    return u;
  }

  // The first s in [0, te - tc] where the metal field reaches iso in cell c.
  bool cellHit(const int* c, const Vec3f& o, const Vec3f& d, float tc, float te, float& s) const {
    float v[8];
    corners(metalF_, c, v);
    const Vec3f u0 = cellLocal(c, o + tc * d);
    Vec3f du;
    for (int ax = 0; ax < 3; ++ax) du[ax] = d[ax] / (planes_[ax][size_t(c[ax]) + 1] - planes_[ax][size_t(c[ax])]);
    const Cubic f = cellCubic<float>(v, u0, du, float(iso_));
    if (f.eval(0.0f) >= 0.0f) {
      s = 0.0f;
      return true;
    }
    return firstRoot(f, te - tc, s);
  }

  // 5.6.1: the result over the corners that hold metal, normalised by their weight.
  double resultAt(const int* c, const Vec3f& q) const {
    float mv[8], rv[8];
    corners(metalF_, c, mv);
    corners(resultF_, c, rv);
    const Vec3f u = glm::clamp(cellLocal(c, q), Vec3f(0.0f), Vec3f(1.0f));
    if (desc_.surface.nearest) {
      // The nearest corner that holds metal.
      float best = kInfF;
      double out = std::numeric_limits<double>::quiet_NaN();
      for (int k = 0; k < 8; ++k) {
        if (!(mv[k] >= float(iso_))) continue;
        const Vec3f e(float(k & 1), float((k >> 1) & 1), float(k >> 2));
        const float dist = glm::dot(u - e, u - e);
        if (dist < best) best = dist, out = rv[k];
      }
      return out;
    }
    double sum = 0.0, weight = 0.0;
    for (int k = 0; k < 8; ++k) {
      const double w = double((k & 1) ? u.x : 1.0f - u.x) * double(((k >> 1) & 1) ? u.y : 1.0f - u.y) *
                       double((k >> 2) ? u.z : 1.0f - u.z);
      if (!(mv[k] >= float(iso_)) || !std::isfinite(rv[k])) continue;
      sum += w * rv[k];
      weight += w;
    }
    return weight > 0.0 ? sum / weight : std::numeric_limits<double>::quiet_NaN();
  }

  // The metal surface's normal: minus the gradient of the trilinear metal field; at a cut
  // (metal already at the ray's start), or where the gradient cancels to below
  // kCastingGradientCancel of the corners' scale (inside solid metal, at a region's cell
  // face: float sums leave a random direction there), facing the viewer.
  Vec3f metalNormal(const int* c, const Vec3f& q, const Vec3f& d, bool atStart) const {
    if (atStart) return -glm::normalize(d);
    float v[8];
    corners(metalF_, c, v);
    const Vec3f u = glm::clamp(cellLocal(c, q), Vec3f(0.0f), Vec3f(1.0f));
    Vec3f g(0.0f);
    for (int k = 0; k < 8; ++k) {
      const float x = (k & 1) ? u.x : 1.0f - u.x, y = ((k >> 1) & 1) ? u.y : 1.0f - u.y, z = (k >> 2) ? u.z : 1.0f - u.z;
      const float sx = (k & 1) ? 1.0f : -1.0f, sy = ((k >> 1) & 1) ? 1.0f : -1.0f, sz = (k >> 2) ? 1.0f : -1.0f;
      g += v[k] * Vec3f(sx * y * z, x * sy * z, x * y * sz);
    }
    float scale = 0.0f;
    for (int ax = 0; ax < 3; ++ax) {
      const float edge = planes_[ax][size_t(c[ax]) + 1] - planes_[ax][size_t(c[ax])];
      g[ax] /= edge;
      for (int k = 0; k < 8; ++k) scale = std::max(scale, std::abs(v[k]) / edge);
    }
    const float len = glm::length(g);
    return len > float(kCastingGradientCancel) * scale ? -g / len : -glm::normalize(d);
  }

  // Per cell: the largest metal value and the mask of the result bins of its metal corners;
  // per block of kBlock^3 cells the same over its cells.
  void buildCells() {
    const size_t cells = size_t(dims_[0] - 1) * size_t(dims_[1] - 1) * size_t(dims_[2] - 1);
    cellMax_.assign(cells, -kInfF);
    cellMask_.assign(cells, 0u);
    for (int k = 0; k + 1 < dims_[2]; ++k)
      for (int j = 0; j + 1 < dims_[1]; ++j)
        for (int i = 0; i + 1 < dims_[0]; ++i) {
          const int c[3] = {i, j, k};
          float mv[8], rv[8];
          corners(metalF_, c, mv);
          corners(resultF_, c, rv);
          const size_t cell = cellIndex(c);
          for (int q = 0; q < 8; ++q) {
            if (std::isfinite(mv[q])) cellMax_[cell] = std::max(cellMax_[cell], mv[q]);
            if (mv[q] >= float(iso_) && std::isfinite(rv[q])) cellMask_[cell] |= 1u << castingBin(rv[q], lo_, hi_);
          }
        }
    for (int a = 0; a < 3; ++a) blocks_[a] = int((dims_[a] - 1 + kBlock - 1) / kBlock);
    blockMax_.assign(size_t(blocks_[0]) * size_t(blocks_[1]) * size_t(blocks_[2]), -kInfF);
    blockMask_.assign(blockMax_.size(), 0u);
    for (int k = 0; k + 1 < dims_[2]; ++k)
      for (int j = 0; j + 1 < dims_[1]; ++j)
        for (int i = 0; i + 1 < dims_[0]; ++i) {
          const int c[3] = {i, j, k};
          const size_t cell = cellIndex(c), blk = blockIndex(c);
          blockMax_[blk] = std::max(blockMax_[blk], cellMax_[cell]);
          blockMask_[blk] |= cellMask_[cell];
        }
  }

  // Cells that a mold triangle's box overlaps. A triangle in a grid plane (a mold face on a
  // cell face) marks the cells on both sides: rays meet it a rounding away on either side.
  // Boxes grow by a hundredth of a cell.
  std::vector<uint8_t> boundaryCells() const {
    std::vector<uint8_t> boundary(cellMax_.size(), 0);
    const double pad = 0.01 * grid_->minCellSize();
    for (const auto& tri : mesh_->triangles) {
      Box3d b;
      for (int32_t v : tri) b.extend(mesh_->points[size_t(v)]);
      b.lo -= Vec3d(pad);
      b.hi += Vec3d(pad);
      int r0[3], r1[3];
      bool outside = false;
      for (int ax = 0; ax < 3; ++ax) {
        const auto& pl = grid_->planes[size_t(ax)];
        r0[ax] = std::max(0, int(std::upper_bound(pl.begin(), pl.end(), b.lo[ax]) - pl.begin()) - 1);
        r1[ax] = std::min(int(dims_[ax]) - 2, int(std::lower_bound(pl.begin(), pl.end(), b.hi[ax]) - pl.begin()) - 1);
        if (b.hi[ax] < pl.front() || b.lo[ax] > pl.back()) outside = true;
        r1[ax] = std::max(r1[ax], r0[ax]);
      }
      if (outside) continue;
      for (int k = r0[2]; k <= r1[2]; ++k)
        for (int j = r0[1]; j <= r1[1]; ++j)
          for (int i = r0[0]; i <= r1[0]; ++i) {
            const int c[3] = {i, j, k};
            boundary[cellIndex(c)] = 1;
          }
    }
    return boundary;
  }

  std::shared_ptr<const TriMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  std::shared_ptr<const SurfaceBvh> bvh_;
  std::shared_ptr<const Volume> grid_;
  std::shared_ptr<CastingPassCache> cache_;
  ColorMap colormap_;
  const FieldData* metal_ = nullptr;
  const FieldData* result_ = nullptr;
  double iso_ = 0.5, lo_ = 0.0, hi_ = 1.0;
  std::vector<float> planes_[3];
  int64_t dims_[3] = {0, 0, 0};
  std::vector<float> metalF_, resultF_;
  std::vector<float> cellMax_;
  std::vector<uint32_t> cellMask_;
  static constexpr int kBlock = 4;  // cells per block edge
  int blocks_[3] = {0, 0, 0};
  std::vector<float> blockMax_;
  std::vector<uint32_t> blockMask_;
  std::vector<uint8_t> ownBoundary_;  // without a cache
  const std::vector<uint8_t>* boundary_ = nullptr;
  Box3d bounds_;
  Vec3d origin_{0.0};
  std::optional<LocalBox> clip_;
  bool empty_ = false;
  float sameCrossing_ = 0.0f;
};

}  // namespace

int castingBin(double value, double lo, double hi) {
  const double x = (value - lo) / (hi - lo) * CastingOptions::kBins;
  return std::clamp(int(std::floor(x)), 0, CastingOptions::kBins - 1);
}

double castingMetalIso(const Volume& grid, const ObjectDesc& desc) {
  if (desc.casting.metalIso) return *desc.casting.metalIso;
  const ValueRange r = grid.fieldStep(desc.casting.metalField, desc.timeStep).range();
  return r.valid() ? 0.5 * (r.min + r.max) : 0.5;
}

std::unique_ptr<ObjectRenderer> makeCastingRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights,
                                                    std::shared_ptr<const SurfaceBvh> bvh,
                                                    std::shared_ptr<const Volume> grid,
                                                    std::shared_ptr<StepShare> share) {
  auto cache = std::dynamic_pointer_cast<CastingPassCache>(share);
  if (share && !cache) throw Error("casting: the step share is not a casting first pass cache");
  return std::make_unique<CastingRenderer>(std::move(mesh), desc, lights, std::move(bvh), std::move(grid),
                                           std::move(cache));
}

std::shared_ptr<StepShare> makeCastingPassCache() { return std::make_shared<CastingPassCache>(); }

}  // namespace rs
