// Direct volume rendering and x-ray of grids (thesis 3.19: the implicit kd-tree traversal
// is kept, only the leaf's colour computation changes).
//
// A ray is sampled at t0 + (n + 1/2) h (h = sample_step smallest cell edges, the same
// positions whatever is skipped), trilinear reconstruction in the cell holding the sample,
// emission-absorption front to back with the opacity corrected for h (1 - exp(-sigma h),
// sigma the transfer function's extinction per world unit), early ray termination at
// 0.995. Empty space is skipped by the max (or min/max) tree: nodes whose value range lies
// outside the transfer function's visible range [first x with opacity > 0, last] are never
// entered, so no sample there could have added anything (exact skipping: the trilinear
// field stays within its cell's corner range). Changing the transfer function changes the
// query only: no rebuild. X-ray integrates the windowed value (clamp((v - lo) / (hi - lo)))
// along the ray, shown as 1 - exp(-integral / unit_distance); it skips nodes at or below lo.
// Average intensity: the same integral divided by the ray's chord through the data (the
// window's mean along the ray), shown as grey.
//
// Label volumes (GridLabelVolume): the selected labels' regions of a label field in their
// label colours. A sample's coverage w is the trilinear interpolation of the selection
// indicator (1 at corners holding a selected label: 1 inside a region, soft edges one cell
// wide), its colour that of the selected corner label of largest trilinear weight. The
// extinction is that of `label_opacity` per unit distance, or with an intensity field on
// the same grid (label + intensity: `label_data` holds the labels) the transfer function's
// at the trilinear intensity; either times w. The bitmask tree skips nodes without a
// selected label, so toggling labels changes the query only.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "accel/grid/grid_trees.h"
#include "accel/grid/keys.h"
#include "accel/grid/tree_traversal.h"
#include "render/kernels/grid/grid_kernel_base.h"
#include "render/kernels/grid/grid_view.h"
#include "render/kernels/grid/grid_volume_simd.h"
#include "render/shading/colormap.h"
#include "render/shading/transfer_function.h"

namespace rs {

// The visible value range of a transfer function over the window [lo, hi]: values whose
// opacity can be > 0 (x outside [0, 1] takes the end's opacity). Empty: lo > hi.
inline void visibleRange(const TransferFunction& tf, const ColorMap& cm, double lo, double hi, double& vLo,
                         double& vHi) {
  constexpr int kN = 4096;
  int first = -1, last = -1;
  for (int i = 0; i <= kN; ++i) {
    const double x = double(i) / kN;
    if (evalTransferFunction(tf, cm, x).opacity > 0.0) {
      if (first < 0) first = i;
      last = i;
    }
  }
  const double inf = std::numeric_limits<double>::infinity();
  if (first < 0) {
    vLo = inf;
    vHi = -inf;
    return;
  }
  // A piecewise linear opacity turns positive just after a zero point: one table step of
  // margin, so the skipped range never holds a visible value.
  const double span = hi - lo;
  vLo = first == 0 ? -inf : lo + span * double(first - 1) / kN;
  vHi = last == kN ? inf : lo + span * double(last + 1) / kN;
}

// The samples t0 + (m + 1/2) h of one ray inside the spans (box, [n, f)) of a front-to-back
// traversal: each sample's cell, found by stepping from the previous one, and its
// cell-local coordinates. fn(idx, u, t, moved) handles one sample (moved: another cell
// than the last sample's) and returns true to end the ray.
struct RaySampler {
  const float* const* planes;
  Vec3f o, d;
  float t0, h;
  int64_t last[3];
  // Uniform planes (the usual case): cells from grid coordinates (p - planes[a][0]) / spacing
  // instead of stepping through the planes.
  const float* inv = nullptr;  // 1 / spacing per axis, or null
  int32_t cell[3] = {-1, -1, -1};

  template <typename F>
  RS_INLINE bool span(const IBox& box, float n, float f, F&& fn) {
    float m = std::ceil((n - t0) / h - 0.5f);
    int32_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = box.lo[a];
      hi[a] = int32_t(std::min<int64_t>(box.hi[a] - 1, last[a]));
    }
    for (float t = t0 + (m + 0.5f) * h; t < f; m += 1.0f, t = t0 + (m + 0.5f) * h) {
      const Vec3f p = o + t * d;
      bool moved = false;
      int32_t idx[3];
      float u[3];
      if (inv) {
        for (int a = 0; a < 3; ++a) {
          const float g = (p[a] - planes[a][0]) * inv[a];
          const int32_t i = std::clamp(int32_t(g), lo[a], hi[a]);  // g >= 0 inside the grid
          idx[a] = i;
          u[a] = std::clamp(g - float(i), 0.0f, 1.0f);
          moved |= i != cell[a];
        }
      } else {
        for (int a = 0; a < 3; ++a) {
          const float* pl = planes[a];
          int32_t i = std::clamp(cell[a], lo[a], hi[a]);
          while (i > lo[a] && p[a] < pl[i]) --i;
          while (i < hi[a] && p[a] >= pl[i + 1]) ++i;
          idx[a] = i;
          moved |= i != cell[a];
          u[a] = std::clamp((p[a] - pl[i]) / (pl[i + 1] - pl[i]), 0.0f, 1.0f);
        }
      }
      if (moved) cell[0] = idx[0], cell[1] = idx[1], cell[2] = idx[2];
      if (fn(idx, u, t, moved)) return true;
    }
    return false;
  }
};

// A semi-transparent pixel: premultiplied colour, opacity a, depth of the first visible
// sample; nothing when a is 0.
inline void writeVolumeFragment(TileFragments& out, size_t pixel, float first, float r, float g, float b, float a) {
  if (!(a > 0.0f)) return;
  out.depth[pixel] = first;
  out.rgba[pixel * 4 + 0] = r;
  out.rgba[pixel * 4 + 1] = g;
  out.rgba[pixel * 4 + 2] = b;
  out.rgba[pixel * 4 + 3] = a;
  out.value[pixel] = std::numeric_limits<float>::quiet_NaN();
}

// What the volume kernels share: semi-transparent, named, one trace per ray of a tile
// (Derived::trace(o, d, t0, t1, pixel, out)).
template <typename T, typename Derived>
class GridVolumeKernel : public GridKernelBase<T> {
 public:
  GridVolumeKernel(std::shared_ptr<const Volume> v, const ObjectDesc& d, const std::vector<Light>& l, std::string name)
      : GridKernelBase<T>(std::move(v), d, l), name_(std::move(name)) {
    if (d.volume.latticeBox) {
      lattice_ = true;
      latticeLo_ = Vec3f(d.volume.latticeBox->lo - this->origin_);
      latticeHi_ = Vec3f(d.volume.latticeBox->hi - this->origin_);
    }
  }
  std::string describe() const override { return name_; }
  bool opaque() const override { return false; }
  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    const Derived& self = static_cast<const Derived&>(*this);
    this->template forEachRay<8>(gen, rect, out, [&](const Vec3f& o, const Vec3f& d, float t0, float t1, int,
                                                     size_t pixel) {
      // The sample lattice's origin: the ray's entry into the lattice box (else t0).
      float tl = t0;
      if (lattice_) {
        float a = gen.tNear, b = std::numeric_limits<float>::max();
        int face;
        if (clipToBox(o, d, latticeLo_, latticeHi_, a, b, face)) tl = a;
      }
      self.trace(o, d, t0, t1, pixel, out, tl);
    });
  }

 private:
  std::string name_;
  bool lattice_ = false;
  Vec3f latticeLo_{0.0f}, latticeHi_{0.0f};
};

template <typename T, typename Tree>
class GridTreeVolume final : public GridVolumeKernel<T, GridTreeVolume<T, Tree>> {
 public:
  using Base = GridVolumeKernel<T, GridTreeVolume<T, Tree>>;
  // skip = false: the same sampler visiting every cell (the no-skipping baseline).
  GridTreeVolume(std::shared_ptr<const Volume> v, const FieldData& field, const ObjectDesc& d,
                 const std::vector<Light>& l, std::shared_ptr<const Tree> tree, bool skip, std::string name)
      : Base(std::move(v), d, l, std::move(name)), tree_(std::move(tree)), skip_(skip) {
    view_ = GridView<T>(field.as<T>(), *this->volume_, this->planes_);
    uniform_ = uniformSpacing(*this->volume_, inv_spacing_);
    double lo, hi;
    valueWindow(field.range(), d, lo, hi);
    if (!(hi > lo)) hi = lo + 1.0;
    lo_ = float(lo);
    inv_ = float(1.0 / (hi - lo));
    const ColorMap cm = objectColorMap(d);
    unitDistance_ = tfUnitDistance(d.volume.transferFunction, this->volume_->bounds());
    table_ = TransferTable(d.volume.transferFunction, cm, unitDistance_);
    stepWorld_ = float(d.volume.sampleStep) * this->minCell_;
    if (d.volume.preintegrated && d.mode == RenderMode::kVolume) pre_ = PreintegratedTable(table_, stepWorld_);
    // Volume, x-ray and average modes on uniform grids: eight samples at a time
    // (grid_volume_simd.h).
    simd_ = uniform_ &&
            (d.mode == RenderMode::kVolume || d.mode == RenderMode::kXray || d.mode == RenderMode::kAverage) &&
            uint64_t(this->volume_->pointCount()) < (uint64_t(1) << 31);
    if (simd_) {
      simdSampler_.data = field.as<T>();
      simdSampler_.nx = int32_t(this->dims_[0]);
      simdSampler_.nxy = int32_t(this->dims_[0] * this->dims_[1]);
      for (int a = 0; a < 3; ++a) {
        simdSampler_.pl0[a] = this->planePtr_[a][0];
        simdSampler_.inv[a] = inv_spacing_[a];
      }
      simdSampler_.table = table_.data();
      if (!pre_.empty()) simdSampler_.pre = pre_.data();
      simdSampler_.lo = lo_;
      simdSampler_.invSpan = inv_;
      simdSampler_.step = stepWorld_;
      simdSampler_.stopEarly = d.volume.earlyTermination;
    }
    query_.qLo = 0;
    query_.qHi = std::numeric_limits<uint64_t>::max();
    if (skip) {
      double vLo, vHi;
      if (d.mode == RenderMode::kXray || d.mode == RenderMode::kAverage) {
        vLo = lo;  // windowed value 0 at and below lo
        vHi = std::numeric_limits<double>::infinity();
        query_.qLo = uint64_t(keyFloor<T>(vLo) + 1 + Tree::kMaxSlack);
      } else {
        visibleRange(d.volume.transferFunction, cm, lo, hi, vLo, vHi);
        if (!(vLo <= vHi)) {
          query_.qLo = std::numeric_limits<uint64_t>::max();  // nothing visible
          query_.qHi = 0;
        } else {
          // Values <= vLo are invisible: a node matters when its maximum is above vLo.
          // The optimized trees round maxima up by up to kMaxSlack keys (the bit that
          // holds the child flag): as for MIP, nodes whose maximum is at most that far
          // into the visible range are skipped too (for uint8: values one step into the
          // ramp's foot, where the opacity is smallest; the error is measured).
          query_.qLo = std::isfinite(vLo) ? uint64_t(keyFloor<T>(vLo) + 1 + Tree::kMaxSlack) : 0;
          if (std::isfinite(vHi)) query_.qHi = keyCeil<T>(vHi);
        }
      }
    }
  }
 private:
  friend class GridVolumeKernel<T, GridTreeVolume<T, Tree>>;
  // Samples at tl + (n + 1/2) h inside [t0, t1] (tl: the lattice's origin, t0 without one).
  void trace(const Vec3f& o, const Vec3f& d, float t0, float t1, size_t pixel, TileFragments& out, float tl) const {
    const float dlen = glm::length(d);
    if (!(dlen > 0.0f)) return;
    const float h = stepWorld_ / dlen;  // sample spacing in t
    const bool xray = this->desc_.mode == RenderMode::kXray || this->desc_.mode == RenderMode::kAverage;
    const bool stopEarly = this->desc_.volume.earlyTermination;
    float tr = 1.0f, r = 0.0f, g = 0.0f, b = 0.0f, sum = 0.0f, first = std::numeric_limits<float>::infinity();
    RaySampler sampler{this->planePtr_, o, d, tl, h, {this->dims_[0] - 2, this->dims_[1] - 2, this->dims_[2] - 2},
                       uniform_ ? inv_spacing_ : nullptr};
    float c[8];
    bool valid = false;
    float prevX = 0.0f, prevT = -std::numeric_limits<float>::infinity();
    const auto sample = [&](const int32_t idx[3], const float u[3], float t, bool moved) {
      if (moved) valid = view_.corners(idx[0], idx[1], idx[2], c);  // a non-finite corner: empty
      if (!valid) return false;
      const float x = (trilinear(c, u[0], u[1], u[2]) - lo_) * inv_;
      if (xray) {
        const float w = std::clamp(x, 0.0f, 1.0f);
        if (w > 0.0f && first == std::numeric_limits<float>::infinity()) first = t;
        sum += w * stepWorld_;
        return false;
      }
      if (!pre_.empty()) {  // the segment from the previous sample (if it was the one just before)
        const float xFront = t - prevT < 1.5f * h ? prevX : x;
        prevX = x;
        prevT = t;
        const PreintegratedTable::Entry& e = pre_.at(xFront, x);
        if (!(e.a > 0.0f)) return false;
        if (first == std::numeric_limits<float>::infinity()) first = t;
        r += tr * e.r;
        g += tr * e.g;
        b += tr * e.b;
        tr *= 1.0f - e.a;
        return stopEarly && tr < 0.005f;
      }
      const TransferTable::Entry e = table_.at(x);
      const float alpha = slabOpacity(e.sigma * stepWorld_);
      if (!(alpha > 0.0f)) return false;
      if (first == std::numeric_limits<float>::infinity()) first = t;
      const float w = tr * alpha;
      r += w * e.r;
      g += w * e.g;
      b += w * e.b;
      tr *= 1.0f - alpha;
      return stopEarly && tr < 0.005f;
    };
    const auto sampleSpan = [&](const IBox& box, float n, float f) { return sampler.span(box, n, f, sample); };
    if (simd_) {
      volume_simd::RayColor col;
      const float ov[3] = {o.x, o.y, o.z}, dv[3] = {d.x, d.y, d.z};
      const auto simdSpan = [&](const IBox& box, float n, float f) {
        int32_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
          lo[a] = box.lo[a];
          hi[a] = int32_t(std::min<int64_t>(box.hi[a] - 1, this->dims_[a] - 2));
        }
        if (xray) {
          simdSampler_.spanSum(lo, hi, ov, dv, tl, h, n, f, col);
          return false;
        }
        return simdSampler_.span(lo, hi, ov, dv, tl, h, n, f, col);
      };
      if (skip_) {
        // Adjacent visible nodes are sampled as one span (full lanes, one setup), at most
        // kMergedSamples at a time so that early termination still ends the traversal.
        const IBox all = wholeGrid();
        float pn = 0.0f, pf = -1.0f;
        const auto flush = [&] {
          const bool stop = pf > pn && simdSpan(all, pn, pf);
          pf = -1.0f;
          return stop;
        };
        const float maxSpan = float(kMergedSamples) * h;
        const auto visit = [&](const IBox&, float n, float f) {
          if (pf >= 0.0f && n <= pf + 1e-6f * std::abs(pf)) {
            pf = std::max(pf, f);
          } else {
            if (flush()) return true;
            pn = n;
            pf = f;
          }
          return pf - pn >= maxSpan && flush();
        };
        bool stopped = false;
        traverseFrontToBackNodes(*tree_, this->planePtr_, o, d, t0, t1, query_, kBrickCells,
                                 [&](const IBox& box, float n, float f) { return stopped = visit(box, n, f); });
        if (!stopped) flush();
      } else {
        simdSpan(wholeGrid(), t0, t1);
      }
      tr = col.tr, r = col.r, g = col.g, b = col.b, first = col.first, sum = col.sum;
    } else if (skip_) {
      traverseFrontToBackNodes(*tree_, this->planePtr_, o, d, t0, t1, query_, kBrickCells, sampleSpan);
    } else {
      sampleSpan(wholeGrid(), t0, t1);
    }
    float a;
    if (this->desc_.mode == RenderMode::kAverage) {
      // The mean over the ray's sample positions in [t0, t1) (skipped ones hold windowed
      // values of 0): their number, not the chord, so that short chords stay exact means.
      const float samples = std::max(0.0f, std::ceil((t1 - t0) / h - 0.5f));
      a = samples > 0.0f ? std::clamp(sum / (samples * stepWorld_), 0.0f, 1.0f) : 0.0f;
      r = g = b = a;
    } else if (xray) {
      a = 1.0f - std::exp(-sum / float(unitDistance_));
      r = g = b = a;
    } else {
      a = 1.0f - tr;
    }
    writeVolumeFragment(out, pixel, first, r, g, b, a);
  }

  // Nodes of at most this many cells are sampled whole (skipping is per node down to it).
  static constexpr int64_t kBrickCells = 32768;
  static constexpr int kMergedSamples = 64;

  // Without skipping the ray is sampled in one span over every cell (no tree).
  IBox wholeGrid() const {
    IBox b{};
    for (int a = 0; a < 3; ++a) b.lo[a] = 0, b.hi[a] = int32_t(this->dims_[a] - 1);
    b.vol = int64_t(b.hi[0]) * b.hi[1] * b.hi[2];
    return b;
  }

  std::shared_ptr<const Tree> tree_;
  bool skip_ = true;
  GridView<T> view_;
  KeyQuery query_;
  TransferTable table_;
  PreintegratedTable pre_;  // empty: sampled
  float lo_ = 0.0f, inv_ = 1.0f, stepWorld_ = 1.0f;
  double unitDistance_ = 1.0;
  bool uniform_ = false;
  float inv_spacing_[3] = {1.0f, 1.0f, 1.0f};
  bool simd_ = false;
  volume_simd::UniformVolumeSampler<T> simdSampler_{};
};

template <typename TL, typename TI>
class GridLabelVolume final : public GridVolumeKernel<TL, GridLabelVolume<TL, TI>> {
 public:
  using Base = GridVolumeKernel<TL, GridLabelVolume<TL, TI>>;
  // intensity: null (label colours with label_opacity) or a field of the same grid.
  // skip = false: every node is entered (the no-skipping baseline).
  GridLabelVolume(std::shared_ptr<const Volume> v, const FieldData& labels, const FieldData* intensity,
                  const ObjectDesc& d, const std::vector<Light>& l, std::shared_ptr<const BitmaskTree<TL>> tree,
                  bool skip, std::string name)
      : Base(std::move(v), d, l, std::move(name)), tree_(std::move(tree)), labels_(labels.as<TL>()) {
    selection_ = tree_->select(d.labels);
    uniform_ = uniformSpacing(*this->volume_, inv_spacing_);
    if (!skip) selection_.mask = ~uint64_t(0);
    unitDistance_ = tfUnitDistance(d.volume.transferFunction, this->volume_->bounds());
    stepWorld_ = float(d.volume.sampleStep) * this->minCell_;
    labelSigma_ = float(extinction(d.volume.labelOpacity, unitDistance_));
    if (intensity) {
      hasIntensity_ = true;
      view_ = GridView<TI>(intensity->as<TI>(), *this->volume_, this->planes_);
      double lo, hi;
      valueWindow(intensity->range(), d, lo, hi);
      if (!(hi > lo)) hi = lo + 1.0;
      lo_ = float(lo);
      inv_ = float(1.0 / (hi - lo));
      const ColorMap cm = objectColorMap(d);
      table_ = TransferTable(d.volume.transferFunction, cm, unitDistance_);
    }
  }
 private:
  friend class GridVolumeKernel<TL, GridLabelVolume<TL, TI>>;
  void trace(const Vec3f& o, const Vec3f& d, float t0, float t1, size_t pixel, TileFragments& out, float) const {
    const float dlen = glm::length(d);
    if (!(dlen > 0.0f)) return;
    const float h = stepWorld_ / dlen;
    const bool stopEarly = this->desc_.volume.earlyTermination;
    const int64_t nx = this->dims_[0], ny = this->dims_[1];
    const uint8_t* selected = selection_.selected.data();
    float tr = 1.0f, r = 0.0f, g = 0.0f, b = 0.0f, first = std::numeric_limits<float>::infinity();
    RaySampler sampler{this->planePtr_, o, d, t0, h, {this->dims_[0] - 2, this->dims_[1] - 2, this->dims_[2] - 2},
                       uniform_ ? inv_spacing_ : nullptr};
    TL lab[8];
    bool sel[8];
    bool any = false, valid = true;
    float ci[8];
    TL colorLabel = 0;
    Vec3f color(0.0f);
    bool haveColor = false;
    const auto sample = [&](const int32_t idx[3], const float u[3], float t, bool moved) {
      if (moved) {
        any = false;
        for (int m = 0; m < 8; ++m) {
          const int64_t i = idx[0] + (m & 1), j = idx[1] + ((m >> 1) & 1), k = idx[2] + ((m >> 2) & 1);
          lab[m] = labels_[(k * ny + j) * nx + i];
          sel[m] = selected[KeyTraits<TL>::key(lab[m])] != 0;
          any |= sel[m];
        }
        if (any && hasIntensity_) valid = view_.corners(idx[0], idx[1], idx[2], ci);
      }
      if (!any || !valid) return false;
      float cover = 0.0f, best = -1.0f;
      TL label = 0;
      for (int m = 0; m < 8; ++m) {
        if (!sel[m]) continue;
        const float w = ((m & 1) ? u[0] : 1.0f - u[0]) * ((m & 2) ? u[1] : 1.0f - u[1]) * ((m & 4) ? u[2] : 1.0f - u[2]);
        cover += w;
        if (w > best) best = w, label = lab[m];
      }
      const float sigma =
          hasIntensity_ ? table_.at((trilinear(ci, u[0], u[1], u[2]) - lo_) * inv_).sigma : labelSigma_;
      const float alpha = slabOpacity(sigma * cover * stepWorld_);
      if (!(alpha > 0.0f)) return false;
      if (!haveColor || label != colorLabel) {
        color = objectLabelColor(this->desc_, int64_t(label));
        colorLabel = label;
        haveColor = true;
      }
      if (first == std::numeric_limits<float>::infinity()) first = t;
      const float w = tr * alpha;
      r += w * color.x;
      g += w * color.y;
      b += w * color.z;
      tr *= 1.0f - alpha;
      return stopEarly && tr < 0.005f;
    };
    const auto sampleSpan = [&](const IBox& box, float n, float f) { return sampler.span(box, n, f, sample); };
    traverseFrontToBackNodes(*tree_, this->planePtr_, o, d, t0, t1, selection_, kBrickCells, sampleSpan);
    const float a = 1.0f - tr;
    writeVolumeFragment(out, pixel, first, r, g, b, a);
  }

  static constexpr int64_t kBrickCells = 512;

  std::shared_ptr<const BitmaskTree<TL>> tree_;
  const TL* labels_;
  LabelSelection selection_;
  bool hasIntensity_ = false;
  GridView<TI> view_;
  TransferTable table_;
  float lo_ = 0.0f, inv_ = 1.0f, stepWorld_ = 1.0f, labelSigma_ = 0.0f;
  double unitDistance_ = 1.0;
  bool uniform_ = false;
  float inv_spacing_[3] = {1.0f, 1.0f, 1.0f};
};

}  // namespace rs
