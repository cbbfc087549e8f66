#include "render/bricked_renderer.h"

#include <algorithm>
#include <cmath>
#include <array>
#include <chrono>
#include <thread>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <tuple>
#include <mutex>

#include <tbb/enumerable_thread_specific.h>

#include "accel/accel_cache.h"
#include "accel/grid/grid_trees.h"
#include "data/pyramid.h"
#include "math/bounding_viewport.h"
#include "math/camera.h"
#include "render/frame_renderer.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/grid/grid_object.h"
#include "render/render_modes.h"
#include "util/error.h"

namespace rs {
namespace {

constexpr int kMaxFragments = 48;  // per tile in the volume modes before they composite in chunks

enum class Merge { kOpaque, kMax, kOver };

// A loaded brick with its trees in a cache of its own, so the grid kernels find them.
struct BrickObjects {
  std::shared_ptr<const LoadedBrick> brick;
  AccelCache cache;
};

template <typename T>
void installTrees(BrickObjects& b) {
  const Volume& v = *b.brick->volume;
  const FieldData& f = v.fields.front().steps.front();
  auto install = [&](auto tag, const BrickTree& t, int64_t expected) {
    using Tree = typename decltype(tag)::type;
    using Key = typename Tree::Key;
    if (int64_t(t.keyCount) != expected)
      throw errorf("'", v.source, "': its stored ", Tree::kName, " tree has ", t.keyCount, " keys, not ", expected);
    std::shared_ptr<const void> owner = b.brick->storage;
    (void)b.cache.get<Tree>(b.brick->volume, f, 0, std::string(Tree::kName) + " " + v.source, [&] {
      return Tree(StoredTree<Key>{t.cells, t.padded, PodBuffer<Key>::borrowed(static_cast<const Key*>(t.keys), size_t(t.keyCount), owner)});
    });
  };
  const int64_t slots = int64_t(b.brick->minmax.padded[0]) * b.brick->minmax.padded[1] * b.brick->minmax.padded[2];
  if (b.brick->minmax.keyBytes != sizeof(typename MinMaxOptTree<T>::Key) || b.brick->max.keyBytes != sizeof(typename MaxOptTree<T>::Key))
    throw errorf("'", v.source, "': its stored trees have keys of another size");
  install(std::type_identity<MinMaxOptTree<T>>{}, b.brick->minmax, slots);
  install(std::type_identity<MaxOptTree<T>>{}, b.brick->max, slots / 2);
}

struct Instance {
  const ObjectRenderer* renderer = nullptr;
  PixelRect rect;
  float minDepth = 0.0f;  // nearest linear depth of its region
  RayGen gen;             // the frame's rays in the instance's local frame
  Vec3f shift{0.0f};      // outer local frame -> instance's local frame
};

struct Scratch {
  std::vector<float> depth, rgba, value, limit;
  void ensure(size_t pixels) {
    if (depth.size() < pixels * kMaxFragments) {
      depth.resize(pixels * kMaxFragments);
      rgba.resize(pixels * kMaxFragments * 4);
      value.resize(pixels * kMaxFragments);
      limit.resize(pixels);
    }
  }
};

class Bricked final : public BrickedRenderer {
 public:
  Bricked(std::shared_ptr<const BrickedVolume> b, const ObjectDesc& desc, const std::vector<Light>& lights, double pixelError)
      : bricks_(std::move(b)), desc_(desc), lights_(lights), pixelError_(pixelError) {
    switch (desc.mode) {
      case RenderMode::kIso:
      case RenderMode::kSemiIsoBelow:
      case RenderMode::kSemiIsoAbove: merge_ = Merge::kOpaque; break;
      case RenderMode::kMip: merge_ = Merge::kMax; break;
      case RenderMode::kVolume:
      case RenderMode::kXray: merge_ = Merge::kOver; break;
      default:
        throw errorf("mode '", renderModeName(desc.mode),
                     "' is not drawn from bricks (out-of-core volumes: iso, semi-iso-below, semi-iso-above, mip, volume, xray)");
    }
    if (!desc.labels.empty() || !desc.labelData.empty()) throw Error("out-of-core volumes are drawn without labels");
    if (desc.timeStep != 0) throw errorf("out-of-core volumes have one time step; 'time' ", desc.timeStep, " does not exist");
    if (!desc.field.empty() && desc.field != bricks_->fieldName())
      throw errorf("field '", desc.field, "' does not exist (the bricks hold '", bricks_->fieldName(), "')");
    // The whole volume's window and default transfer function (each level's range differs).
    const ValueRange range = bricks_->range();
    double lo, hi;
    valueWindow(range, desc, lo, hi);
    resolved_ = desc;
    resolved_.field = "";
    resolved_.windowLo = lo;
    resolved_.windowHi = hi;
    if (desc.mode == RenderMode::kVolume && resolved_.volume.transferFunction.points.empty())
      resolved_.volume.transferFunction =
          bricks_->histogram().empty()
              ? defaultGridTransferFunction(bricks_->proxy()->fields.front().steps.front(), resolved_)
              : defaultGridTransferFunction(range, bricks_->histogram(), resolved_);
    // Distances in the whole grid's units (a brick's own box would give each another).
    resolved_.volume.transferFunction.unitDistance =
        tfUnitDistance(resolved_.volume.transferFunction, bricks_->grid().bounds());
    level0Cell_ = bricks_->grid().minCellSize();
    // Level-0 ranges under every brick (what a coarse brick's own averages may miss).
    subtree_.resize(size_t(bricks_->levels()));
    for (int k = 0; k < bricks_->levels(); ++k) {
      const int64_t n = bricks_->level(k).brickCount();
      subtree_[size_t(k)].resize(size_t(n));
      for (int64_t b = 0; b < n; ++b) {
        if (k == 0) {
          const BrickIndexEntry& e = bricks_->entry(0, b);
          subtree_[0][size_t(b)] = {e.min, e.max};
          continue;
        }
        std::pair<double, double> r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
        forChildren(k, b, [&](int64_t c) {
          const auto& cr = subtree_[size_t(k - 1)][size_t(c)];
          if (cr.first <= cr.second) r = {std::min(r.first, cr.first), std::max(r.second, cr.second)};
        });
        subtree_[size_t(k)][size_t(b)] = r;
      }
    }
    const Box3d gb = bricks_->grid().bounds();
    bounds_ = desc.clipBox ? gb.intersect(*desc.clipBox) : gb;
    const std::string tree = merge_ == Merge::kOpaque && desc.mode != RenderMode::kSemiIsoAbove ? "minmax-opt" : "max-opt";
    name_ = std::string("grid-") + renderModeName(desc.mode) + "/bricks " + tree + " " + scalarName(bricks_->type());
  }

  Box3d worldBounds() const override { return bounds_; }
  const Mat4d* frameTransform() const override {
    return bricks_->grid().worldFromGrid ? &*bricks_->grid().worldFromGrid : nullptr;
  }
  std::string describe() const override { return name_; }
  bool opaque() const override { return merge_ == Merge::kOpaque; }
  const BrickedVolume& bricks() const override { return *bricks_; }
  BrickFrameStats lastFrame() const override {
    std::lock_guard<std::mutex> lock(statsMutex_);
    return stats_;
  }

  void prepareFrame(const Camera& camera) const override {
    frame_.clear();
    BrickFrameStats st;
    st.generation = bricks_->generation();
    const bool perspective = camera.projection() == Projection::kPerspective;
    const Vec3d eye = camera.eyePosition(), view = glm::normalize(camera.viewDirection());
    const double p11 = std::abs(camera.clipFromEye()[1][1]);
    const double pixelScale = p11 > 0.0 ? 2.0 / (p11 * double(camera.height())) : 0.0;  // world per pixel per unit depth
    const Vec3d outer = localOrigin();
    std::map<std::tuple<int, int64_t, uint64_t>, bool> used;
    const int top = bricks_->levels() - 1;
    auto nearestDepth = [&](const Box3d& b) {
      double d = std::numeric_limits<double>::infinity();
      for (int c = 0; c < 8; ++c) {
        const Vec3d p((c & 1) ? b.hi.x : b.lo.x, (c & 2) ? b.hi.y : b.lo.y, (c & 4) ? b.hi.z : b.lo.z);
        d = std::min(d, glm::dot(p - eye, view));
      }
      const bool inside = eye.x >= b.lo.x && eye.x <= b.hi.x && eye.y >= b.lo.y && eye.y <= b.hi.y && eye.z >= b.lo.z && eye.z <= b.hi.z;
      return inside ? 0.0 : std::max(d, 0.0);
    };
    auto pixelWorldAt = [&](double depth) {
      return perspective ? pixelScale * std::max(depth, camera.zNear()) : pixelScale;
    };
    auto emitInstance = [&](const std::shared_ptr<const LoadedBrick>& brick, const Box3d& clip) {
      const PixelRect rect = boundingViewport(camera, clip);
      if (rect.empty()) return;
      const ObjectRenderer* r = instanceFor(brick, clip);
      Instance in;
      in.renderer = r;
      in.rect = rect;
      in.minDepth = float(nearestDepth(clip));
      in.gen = RayGen::make(camera, r->localOrigin());
      in.shift = Vec3f(outer - r->localOrigin());
      frame_.push_back(in);
      st.finestLevel = st.finestLevel < 0 ? brick->level : std::min(st.finestLevel, brick->level);
      st.coarsestLevel = std::max(st.coarsestLevel, brick->level);
    };
    // Draw region `clip` of level k's brick b, or else the coarser bricks over it.
    // Coarse levels first (what finer ones fall back on), then near before far.
    const double diag = std::max(glm::length(bounds_.size()), 1e-30);
    const uint64_t cut = bricks_->newCut();
    auto priority = [&](int k, double depth) { return double(k) * 1e3 + 1e2 / (1.0 + depth / diag); };
    // The bricks above a drawn one are kept (and read) too: what the region falls back on
    // if that brick is dropped, so that the cache holds whole chains and a still view settles.
    std::set<uint64_t> kept;
    std::function<void(int, int64_t, double)> keepAbove = [&](int k, int64_t b, double depth) {
      if (k >= top) return;
      forParents(k, b, [&](int64_t p) {
        if (!kept.insert((uint64_t(k + 1) << 56) | uint64_t(p)).second) return;
        if (!bricks_->resident(k + 1, p, priority(k + 1, depth), cut)) bricks_->request(k + 1, p, priority(k + 1, depth), cut);
        keepAbove(k + 1, p, depth);
      });
    };
    std::function<void(int, int64_t, const Box3d&, double)> draw = [&](int k, int64_t b, const Box3d& clip, double depth) {
      if (auto r = bricks_->resident(k, b, priority(k, depth), cut)) {
        keepAbove(k, b, depth);
        return emitInstance(r, clip);
      }
      bricks_->request(k, b, priority(k, depth), cut);
      if (k == top) return;  // cannot happen: the top level stays resident
      forParents(k, b, [&](int64_t p) {
        const Box3d c = clip.intersect(bricks_->box(k + 1, p));
        if (c.hi.x > c.lo.x && c.hi.y > c.lo.y && c.hi.z > c.lo.z) draw(k + 1, p, c, depth);
      });
    };
    std::function<void(int, int64_t, const Box3d&)> visit = [&](int k, int64_t b, const Box3d& clip) {
      if (!wanted(k, b)) return;
      if (boundingViewport(camera, clip).empty()) return;
      const double depth = nearestDepth(clip);
      const double cell = levelCell(k);
      const bool fine = k == 0 || (pixelError_ > 0.0 && cell <= pixelError_ * pixelWorldAt(depth));
      if (!fine) {
        forChildren(k, b, [&](int64_t c) {
          const Box3d cc = clip.intersect(bricks_->box(k - 1, c));
          if (cc.hi.x > cc.lo.x && cc.hi.y > cc.lo.y && cc.hi.z > cc.lo.z) visit(k - 1, c, cc);
        });
        return;
      }
      if (!bricks_->resident(k, b, priority(k, depth), cut)) ++st.missing;
      draw(k, b, clip, depth);
    };
    for (int64_t b = 0; b < bricks_->level(top).brickCount(); ++b) visit(top, b, bounds_.intersect(bricks_->box(top, b)));
    std::sort(frame_.begin(), frame_.end(), [](const Instance& a, const Instance& b) { return a.minDepth < b.minDepth; });
    st.instances = int(frame_.size());
    // Instances not drawn this frame go (their bricks may be dropped from the cache).
    for (auto it = instances_.begin(); it != instances_.end();) {
      if (it->second.frame != frameCounter_) it = instances_.erase(it);
      else ++it;
    }
    std::set<const BrickObjects*> live;
    for (const auto& [k, e] : instances_) live.insert(e.objects);
    for (auto it = objects_.begin(); it != objects_.end();) {
      if (!live.count(it->second.get())) it = objects_.erase(it);
      else ++it;
    }
    ++frameCounter_;
    std::lock_guard<std::mutex> lock(statsMutex_);
    stats_ = st;
  }

  void beginFrame(const RayGen& gen, int width, int height) const override {
    frameGen_ = gen;
    for (const Instance& in : frame_) in.renderer->beginFrame(in.gen, width, height);
  }
  void endFrame() const override {
    for (const Instance& in : frame_) in.renderer->endFrame();
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    const bool same = gen == frameGen_;
    Scratch& s = scratch_.local();
    const size_t pixels = size_t(out.stride) * size_t(rect.y1 - out.y0);
    s.ensure(pixels);
    auto genFor = [&](const Instance& in) {
      if (same) return in.gen;
      RayGen g = gen;  // a lattice of the frame's rays (screen interpolation): shifted in float
      g.origin0 += in.shift;
      g.exact.origin0 += Vec3d(in.shift);
      return g;
    };
    auto clear = [&](size_t slot) {
      for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x) {
          const size_t i = slot * pixels + out.index(x, y);
          s.depth[i] = std::numeric_limits<float>::infinity();
          s.value[i] = std::numeric_limits<float>::quiet_NaN();
          s.rgba[4 * i] = s.rgba[4 * i + 1] = s.rgba[4 * i + 2] = s.rgba[4 * i + 3] = 0.0f;
        }
    };
    auto fragments = [&](size_t slot) {
      TileFragments f;
      f.x0 = out.x0;
      f.y0 = out.y0;
      f.stride = out.stride;
      f.depth = s.depth.data() + slot * pixels;
      f.rgba = s.rgba.data() + slot * pixels * 4;
      f.value = s.value.data() + slot * pixels;
      return f;
    };
    // Regions are culled by their bounding viewports in frame pixels; a lattice's rect is in
    // lattice steps (screen interpolation's corner rays): then every region traces the rect.
    auto overlaps = [&](const Instance& in) {
      return !same || (std::max(rect.x0, in.rect.x0) < std::min(rect.x1, in.rect.x1) &&
                       std::max(rect.y0, in.rect.y0) < std::min(rect.y1, in.rect.y1));
    };
    auto sub = [&](const Instance& in) {
      if (!same) return rect;
      return PixelRect{std::max(rect.x0, in.rect.x0), std::max(rect.y0, in.rect.y0), std::min(rect.x1, in.rect.x1),
                       std::min(rect.y1, in.rect.y1)};
    };
    if (merge_ == Merge::kOpaque) {
      float* limit = s.limit.data();
      for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x) {
          const size_t i = out.index(x, y);
          limit[i] = out.tFarLimit ? out.tFarLimit[i] : std::numeric_limits<float>::infinity();
        }
      for (const Instance& in : frame_) {
        if (!overlaps(in)) continue;
        const PixelRect r = sub(in);
        float farthest = 0.0f;  // occluded everywhere in r: skip
        for (int y = r.y0; y < r.y1; ++y)
          for (int x = r.x0; x < r.x1; ++x) farthest = std::max(farthest, limit[out.index(x, y)]);
        if (in.minDepth >= farthest) continue;
        clear(0);
        TileFragments f = fragments(0);
        f.tFarLimit = limit;
        in.renderer->renderTile(genFor(in), r, f);
        out.rays += f.rays;
        for (int y = r.y0; y < r.y1; ++y)
          for (int x = r.x0; x < r.x1; ++x) {
            const size_t i = out.index(x, y);
            if (f.depth[i] < out.depth[i] && f.depth[i] <= limit[i]) {
              out.depth[i] = f.depth[i];
              out.value[i] = f.value[i];
              for (int c = 0; c < 4; ++c) out.rgba[4 * i + c] = f.rgba[4 * i + c];
              limit[i] = f.depth[i];
            }
          }
      }
      return;
    }
    if (merge_ == Merge::kMax) {
      for (const Instance& in : frame_) {
        if (!overlaps(in)) continue;
        const PixelRect r = sub(in);
        clear(0);
        TileFragments f = fragments(0);
        f.tFarLimit = out.tFarLimit;
        in.renderer->renderTile(genFor(in), r, f);
        out.rays += f.rays;
        for (int y = r.y0; y < r.y1; ++y)
          for (int x = r.x0; x < r.x1; ++x) {
            const size_t i = out.index(x, y);
            const float v = f.value[i];
            if (std::isnan(v)) continue;
            if (std::isnan(out.value[i]) || v > out.value[i] || (v == out.value[i] && f.depth[i] < out.depth[i])) {
              out.depth[i] = f.depth[i];
              out.value[i] = v;
              for (int c = 0; c < 4; ++c) out.rgba[4 * i + c] = f.rgba[4 * i + c];
            }
          }
      }
      return;
    }
    // Volume modes: fragments of up to kMaxFragments regions, sorted per pixel by depth and
    // composited front to back; more regions than that composite chunk after chunk (in the
    // regions' depth order).
    std::vector<const Instance*> list;
    list.reserve(frame_.size());
    for (const Instance& in : frame_)
      if (overlaps(in)) list.push_back(&in);
    for (size_t start = 0; start < list.size(); start += kMaxFragments) {
      const size_t count = std::min<size_t>(kMaxFragments, list.size() - start);
      for (size_t j = 0; j < count; ++j) {
        clear(j);
        TileFragments f = fragments(j);
        f.tFarLimit = out.tFarLimit;
        list[start + j]->renderer->renderTile(genFor(*list[start + j]), sub(*list[start + j]), f);
        out.rays += f.rays;
      }
      for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x) {
          const size_t i = out.index(x, y);
          std::array<std::pair<float, int>, kMaxFragments> order;
          int n = 0;
          for (size_t j = 0; j < count; ++j) {
            const size_t q = j * pixels + i;
            if (s.rgba[4 * q + 3] > 0.0f) order[size_t(n++)] = {s.depth[q], int(j)};
          }
          std::sort(order.begin(), order.begin() + n);
          for (int m = 0; m < n; ++m) {
            const size_t q = size_t(order[size_t(m)].second) * pixels + i;
            const float t = 1.0f - out.rgba[4 * i + 3];
            for (int c = 0; c < 4; ++c) out.rgba[4 * i + c] += t * s.rgba[4 * q + c];
            if (s.depth[q] < out.depth[i]) {
              out.depth[i] = s.depth[q];
              out.value[i] = s.value[q];
            }
          }
        }
    }
  }

 private:
  double levelCell(int k) const {
    const BrickLevelGrid& g = bricks_->level(k);
    double c = 0.0;
    for (int a = 0; a < 3; ++a)
      c = std::max(c, (g.planes[size_t(a)].back() - g.planes[size_t(a)].front()) / double(std::max<int64_t>(g.dims[size_t(a)] - 1, 1)));
    return c;
  }
  // Iso and semi iso: only bricks whose level-0 values can make the surface.
  bool wanted(int k, int64_t b) const {
    const auto& r = subtree_[size_t(k)][size_t(b)];
    if (!(r.first <= r.second)) return false;  // every value missing
    const double iso = desc_.iso.value;
    switch (desc_.mode) {
      case RenderMode::kIso: return r.first <= iso && iso <= r.second;
      case RenderMode::kSemiIsoBelow: return r.first <= iso;
      case RenderMode::kSemiIsoAbove: return r.second >= iso;
      default: return true;
    }
  }
  // Level k - 1 bricks inside level k's brick b; level k + 1 bricks over it.
  template <typename F>
  void forChildren(int k, int64_t b, F&& f) const {
    const BrickGeometry g = bricks_->geometry(k, b);
    const BrickLevelGrid& fine = bricks_->level(k - 1);
    const BrickLevelGrid& coarse = bricks_->level(k);
    std::array<int64_t, 3> lo, hi;
    const int B = bricks_->brickSize();
    for (int a = 0; a < 3; ++a) {
      const int64_t m = coarse.dims[size_t(a)], n = fine.dims[size_t(a)];
      const int64_t f0 = pyramidFineIndex(g.cellLo[size_t(a)], m, n), f1 = pyramidFineIndex(g.cellHi[size_t(a)], m, n);
      lo[size_t(a)] = f0 / B;
      hi[size_t(a)] = std::min<int64_t>(std::max<int64_t>(f1 - 1, f0) / B, fine.bricks[size_t(a)] - 1);
    }
    for (int64_t z = lo[2]; z <= hi[2]; ++z)
      for (int64_t y = lo[1]; y <= hi[1]; ++y)
        for (int64_t x = lo[0]; x <= hi[0]; ++x) f(x + fine.bricks[0] * (y + fine.bricks[1] * z));
  }
  template <typename F>
  void forParents(int k, int64_t b, F&& f) const {
    const BrickGeometry g = bricks_->geometry(k, b);
    const BrickLevelGrid& coarse = bricks_->level(k + 1);
    std::array<int64_t, 3> lo, hi;
    const int B = bricks_->brickSize();
    for (int a = 0; a < 3; ++a) {
      const int64_t m = coarse.dims[size_t(a)];
      const int64_t lastCell = std::max<int64_t>(m - 2, 0);
      lo[size_t(a)] = std::min(g.cellLo[size_t(a)] / 2, lastCell) / B;
      hi[size_t(a)] = std::min(std::max<int64_t>(g.cellHi[size_t(a)] - 1, 0) / 2, lastCell) / B;
      hi[size_t(a)] = std::min<int64_t>(hi[size_t(a)], coarse.bricks[size_t(a)] - 1);
    }
    for (int64_t z = lo[2]; z <= hi[2]; ++z)
      for (int64_t y = lo[1]; y <= hi[1]; ++y)
        for (int64_t x = lo[0]; x <= hi[0]; ++x) f(x + coarse.bricks[0] * (y + coarse.bricks[1] * z));
  }

  const ObjectRenderer* instanceFor(const std::shared_ptr<const LoadedBrick>& brick, const Box3d& clip) const {
    auto h = [](double v) {
      uint64_t u;
      std::memcpy(&u, &v, 8);
      return u;
    };
    uint64_t ck = 1469598103934665603ull;
    for (int a = 0; a < 3; ++a) ck = (ck ^ h(clip.lo[a])) * 1099511628211ull, ck = (ck ^ h(clip.hi[a])) * 1099511628211ull;
    const auto key = std::make_tuple(brick->level, brick->index, ck);
    auto it = instances_.find(key);
    if (it != instances_.end() && it->second.brick == brick.get()) {
      it->second.frame = frameCounter_;
      return it->second.renderer.get();
    }
    const uint64_t bk = (uint64_t(brick->level) << 56) | uint64_t(brick->index);
    auto& objects = objects_[bk];
    if (!objects || objects->brick != brick) {
      objects = std::make_unique<BrickObjects>();
      objects->brick = brick;
      visitScalar(bricks_->type(), [&](auto tag) { installTrees<decltype(tag)>(*objects); });
    }
    ObjectDesc v = resolved_;
    v.clipBox = clip;
    v.volume.latticeBox = bounds_;  // volume modes sample where the whole grid would
    v.timeStep = 0;
    v.volume.sampleStep = desc_.volume.sampleStep * level0Cell_ * double(1 << brick->level) / brick->volume->minCellSize();
    InstanceEntry e;
    e.brick = brick.get();
    e.frame = frameCounter_;
    e.objects = objects.get();
    e.renderer = makeGridRenderer(brick->volume, v, lights_, objects->cache);
    const ObjectRenderer* r = e.renderer.get();
    instances_[key] = std::move(e);
    return r;
  }

  std::shared_ptr<const BrickedVolume> bricks_;
  ObjectDesc desc_, resolved_;
  std::vector<Light> lights_;
  double pixelError_ = 1.0;
  Merge merge_ = Merge::kOpaque;
  double level0Cell_ = 1.0;
  std::vector<std::vector<std::pair<double, double>>> subtree_;
  Box3d bounds_;
  std::string name_;

  // Per frame (prepareFrame and beginFrame run single-threaded; tiles only read these).
  struct InstanceEntry {
    const LoadedBrick* brick = nullptr;
    BrickObjects* objects = nullptr;
    std::unique_ptr<ObjectRenderer> renderer;
    uint64_t frame = 0;
  };
  mutable RayGen frameGen_;
  mutable std::vector<Instance> frame_;
  mutable std::map<std::tuple<int, int64_t, uint64_t>, InstanceEntry> instances_;
  mutable std::map<uint64_t, std::unique_ptr<BrickObjects>> objects_;
  mutable uint64_t frameCounter_ = 0;
  mutable tbb::enumerable_thread_specific<Scratch> scratch_;
  mutable std::mutex statsMutex_;
  mutable BrickFrameStats stats_;
};

}  // namespace

int missingBricks(const std::vector<const ObjectRenderer*>& objects) {
  int missing = 0;
  for (const ObjectRenderer* o : objects)
    if (const auto* b = dynamic_cast<const BrickedRenderer*>(o)) missing += b->lastFrame().missing;
  return missing;
}

Frame renderFrameWithBricks(const std::vector<const ObjectRenderer*>& objects, const Camera& camera,
                            const RenderOptions& options, double timeoutS, int* rounds) {
  const auto start = std::chrono::steady_clock::now();
  Frame frame = renderFrame(objects, camera, options);
  int n = 1;
  for (;;) {
    uint64_t generation = 0;
    bool lacking = false;
    for (const ObjectRenderer* o : objects)
      if (const auto* b = dynamic_cast<const BrickedRenderer*>(o)) {
        const BrickFrameStats st = b->lastFrame();
        lacking = lacking || st.missing > 0;
        generation += st.generation;
      }
    if (!lacking || frame.stats.cancelled) break;
    // Wait for a brick to arrive; stop when none is on its way (the rest did not fit).
    for (;;) {
      uint64_t now = 0;
      bool busy = false;
      for (const ObjectRenderer* o : objects)
        if (const auto* b = dynamic_cast<const BrickedRenderer*>(o)) {
          now += b->bricks().generation();
          const BrickCacheStats s = b->bricks().stats();
          busy = busy || s.queued > 0 || s.loading;
        }
      if (now != generation) break;
      if (!busy) {
        if (rounds) *rounds = n;
        return frame;
      }
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeoutS) {
        if (rounds) *rounds = n;
        return frame;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a few more arrive
    frame = renderFrame(objects, camera, options);
    ++n;
  }
  if (rounds) *rounds = n;
  return frame;
}

std::unique_ptr<BrickedRenderer> makeBrickedRenderer(std::shared_ptr<const BrickedVolume> bricks, const ObjectDesc& desc,
                                                     const std::vector<Light>& lights, double pixelError) {
  return std::make_unique<Bricked>(std::move(bricks), desc, lights, pixelError);
}

}  // namespace rs
