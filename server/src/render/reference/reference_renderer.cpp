#include "render/reference/reference_renderer.h"
#include "render/transformed_renderer.h"
#include "render/reference/reference_surface.h"
#include "render/reference/reference_tets.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/grid/grid_view.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <tbb/parallel_for.h>

#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "render/shading/transfer_function.h"
#include "util/error.h"

namespace rs {
namespace {

// Bisection to the end of double precision on a bracket [a, b] with f(a), f(b) of
// opposite signs.
template <typename F>
double bisect(const F& f, double a, double b, double fa) {
  for (int it = 0; it < 200; ++it) {
    const double m = 0.5 * (a + b);
    if (m <= a || m >= b) break;
    const double fm = f(m);
    if (fm == 0.0) return m;
    if ((fm < 0.0) == (fa < 0.0)) {
      a = m;
      fa = fm;
    } else {
      b = m;
    }
  }
  return 0.5 * (a + b);
}

// Real roots of a x^2 + b x + c in (lo, hi), ascending.
int quadraticRoots(double a, double b, double c, double lo, double hi, double out[2]) {
  double r[2];
  int n = 0;
  if (a == 0.0) {
    if (b != 0.0) r[n++] = -c / b;
  } else {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
      if (q != 0.0) {
        r[n++] = q / a;
        r[n++] = c / q;
      } else {
        r[n++] = 0.0;  // b = c = 0
      }
    }
  }
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (r[i] > lo && r[i] < hi) out[m++] = r[i];
  if (m == 2 && out[0] > out[1]) std::swap(out[0], out[1]);
  return m;
}

// Interior critical points in (0, 1) of the cubic through f at s = 0, 1/3, 2/3, 1
// (Newton forward differences in x = 3 s).
int cubicCriticalPoints(const double f[4], double out[2]) {
  const double d1 = f[1] - f[0], d2 = f[2] - 2.0 * f[1] + f[0],
               d3 = f[3] - 3.0 * f[2] + 3.0 * f[1] - f[0];
  // dp/dx = d1 + d2 (2x - 1) / 2 + d3 (3x^2 - 6x + 2) / 6
  double x[2];
  const int n = quadraticRoots(0.5 * d3, d2 - d3, d1 - 0.5 * d2 + d3 / 3.0, 0.0, 3.0, x);
  for (int i = 0; i < n; ++i) out[i] = x[i] / 3.0;
  return n;
}

class RefGrid final : public ReferenceObject {
 public:
  RefGrid(std::shared_ptr<const Volume> vol, const ObjectDesc& desc, const std::vector<Light>& lights,
          std::shared_ptr<const Volume> labelVolume)
      : vol_(std::move(vol)), labelVol_(std::move(labelVolume)), desc_(desc), lights_(lights),
        field_(&vol_->fieldStep(desc.field, desc.timeStep)),
        colormap_(objectColorMap(desc)) {
    // Label volumes (mode volume with labels): the label field is label_data's or the
    // object's own; with label_data the object's field is the intensity.
    labelVolume_ = desc_.mode == RenderMode::kVolume && !desc_.labels.empty();
    if (labelVolume_) labelField_ = labelVol_ ? &checkLabelData(*vol_, *labelVol_, desc_) : field_;
    bounds_ = vol_->bounds();
    if (desc_.clipBox) bounds_ = bounds_.intersect(*desc_.clipBox);
    // A clip box without interior (zero thickness) holds nothing, also for rays lying in it.
    const Vec3d size = bounds_.hi - bounds_.lo;
    if (!(size.x > 0.0 && size.y > 0.0 && size.z > 0.0)) bounds_ = Box3d{};
    if (isSemiTransparent(desc_.mode)) {
      const ValueRange& r = field_->range();
      lo_ = desc_.windowLo.value_or(r.valid() ? r.min : 0.0);
      hi_ = desc_.windowHi.value_or(r.valid() ? r.max : 1.0);
    }
    requireModeFor(desc_.mode, DataKind::kGrid);
    unitDistance_ = tfUnitDistance(desc_.volume.transferFunction, vol_->bounds());
    if (desc_.mode == RenderMode::kVolume && desc_.volume.transferFunction.points.empty() &&
        (!labelVolume_ || labelVol_))
      desc_.volume.transferFunction = defaultGridTransferFunction(*field_, desc_);  // as the fast path
    if (desc_.mip.threshold) threshold_ = *desc_.mip.threshold;
    // Label fields: the surfaces of the selected labels' regions, i.e. the iso 0.5 surface
    // of the indicator (1 on selected labels), as the bitmask kernels define it.
    selected_.insert(desc_.labels.begin(), desc_.labels.end());
    if (!selected_.empty() && !labelVolume_) desc_.iso.value = 0.5;
  }

  Box3d worldBounds() const override { return bounds_; }
  bool opaque() const override { return !isSemiTransparent(desc_.mode); }

  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& view) const override {
    if (labelVolume_) return integrateLabels(ray, tNear, tFar);
    if (desc_.mode == RenderMode::kVolume || desc_.mode == RenderMode::kXray || desc_.mode == RenderMode::kAverage)
      return integrate(ray, tNear, tFar);
    return traceRay(ray, tNear, tFar, view.viewDir, true);
  }

  // Volume rendering and x-ray: the fast path's sampling distance h split 8 times
  // (midpoints of h / 8), exact trilinear values and the exact transfer function in
  // double, no skipping, no early termination (stops below 1e-12 transmittance).
  RefFragment integrate(const Ray3d& ray, double tNear, double tFar) const {
    double t0 = tNear, t1 = tFar;
    RefFragment frag;
    if (bounds_.empty() || !clipRayToBox(ray.origin, ray.dir, bounds_, t0, t1)) return frag;
    const double dlen = glm::length(ray.dir);
    const double hWorld = desc_.volume.sampleStep * vol_->minCellSize() / 8.0;
    const double h = hWorld / dlen;
    const double span = hi_ > lo_ ? hi_ - lo_ : 1.0;
    const bool xray = desc_.mode == RenderMode::kXray || desc_.mode == RenderMode::kAverage;
    double tr = 1.0, sum = 0.0, first = kInf;
    Vec3d c(0.0);
    const auto n = int64_t(std::floor((t1 - t0) / h));
    for (int64_t k = 0; k <= n && tr > 1e-12; ++k) {
      const double t = t0 + (double(k) + 0.5) * h;
      if (t >= t1) break;
      const Vec3d p = ray.origin + t * ray.dir;
      int64_t cell[3];
      cellOf(p, cell);
      double cv[8];
      if (!corners(cell, cv)) continue;
      const double x = (trilinearAt(cell, cv, p) - lo_) / span;
      if (xray) {
        const double w = std::clamp(x, 0.0, 1.0);
        if (w > 0.0 && first == kInf) first = t;
        sum += w * hWorld;
        continue;
      }
      const TfSample e = evalTransferFunction(desc_.volume.transferFunction, colormap_, x);
      const double alpha = 1.0 - std::exp(-extinction(e.opacity, unitDistance_) * hWorld);
      if (!(alpha > 0.0)) continue;
      if (first == kInf) first = t;
      c += tr * alpha * e.rgb;
      tr *= 1.0 - alpha;
    }
    // Average: the mean over the sample positions in [t0, t1); as in the fast path a chord
    // that holds none of the coarse positions (shorter than half its step) shows nothing.
    const double samples = std::max(0.0, std::ceil((t1 - t0) / h - 0.5));
    const bool coarseEmpty = std::ceil((t1 - t0) / (8.0 * h) - 0.5) <= 0.0;
    const double a = desc_.mode == RenderMode::kAverage
                         ? (samples > 0.0 && !coarseEmpty ? std::clamp(sum / (samples * hWorld), 0.0, 1.0) : 0.0)
                     : xray                             ? 1.0 - std::exp(-sum / unitDistance_)
                                                        : 1.0 - tr;
    if (!(a > 0.0)) return frag;
    frag.t = first;
    frag.rgba = xray ? Vec4d(a) : Vec4d(c, a);
    return frag;
  }

  // Label volumes at the same 8x finer step: coverage = trilinear selection indicator,
  // colour of the selected corner label of largest weight, extinction label_opacity's
  // or the transfer function's at the trilinear intensity, times the coverage.
  RefFragment integrateLabels(const Ray3d& ray, double tNear, double tFar) const {
    double t0 = tNear, t1 = tFar;
    RefFragment frag;
    if (bounds_.empty() || !clipRayToBox(ray.origin, ray.dir, bounds_, t0, t1)) return frag;
    const double hWorld = desc_.volume.sampleStep * vol_->minCellSize() / 8.0;
    const double h = hWorld / glm::length(ray.dir);
    const double span = hi_ > lo_ ? hi_ - lo_ : 1.0;
    const double labelSigma = extinction(desc_.volume.labelOpacity, unitDistance_);
    double tr = 1.0, first = kInf;
    Vec3d c(0.0);
    const auto n = int64_t(std::floor((t1 - t0) / h));
    for (int64_t k = 0; k <= n && tr > 1e-12; ++k) {
      const double t = t0 + (double(k) + 0.5) * h;
      if (t >= t1) break;
      const Vec3d p = ray.origin + t * ray.dir;
      int64_t cell[3];
      cellOf(p, cell);
      const Vec3d u = cellCoords(cell, p);
      double cover = 0.0, best = -1.0;
      int64_t label = 0;
      double iv[8];
      bool finite = true;
      for (int m = 0; m < 8; ++m) {
        const int64_t i = cell[0] + (m & 1), j = cell[1] + ((m >> 1) & 1), kk = cell[2] + ((m >> 2) & 1);
        const uint64_t at = uint64_t((kk * vol_->dims[1] + j) * vol_->dims[0] + i);
        iv[m] = field_->valueAt(at);
        finite &= std::isfinite(iv[m]);
        const auto l = int64_t(labelField_->valueAt(at));
        if (!selected_.count(l)) continue;
        const double w = ((m & 1) ? u.x : 1.0 - u.x) * ((m & 2) ? u.y : 1.0 - u.y) * ((m & 4) ? u.z : 1.0 - u.z);
        cover += w;
        if (w > best) best = w, label = l;
      }
      if (!(cover > 0.0)) continue;
      double sigma = labelSigma;
      if (labelVol_) {
        if (!finite) continue;
        const double x = (trilinearAt(cell, iv, p) - lo_) / span;
        sigma = extinction(evalTransferFunction(desc_.volume.transferFunction, colormap_, x).opacity, unitDistance_);
      }
      const double alpha = 1.0 - std::exp(-sigma * cover * hWorld);
      if (!(alpha > 0.0)) continue;
      if (first == kInf) first = t;
      c += tr * alpha * Vec3d(objectLabelColor(desc_, label));
      tr *= 1.0 - alpha;
    }
    const double a = 1.0 - tr;
    if (!(a > 0.0)) return frag;
    frag.t = first;
    frag.rgba = Vec4d(c, a);
    return frag;
  }

  // First surface hit (or MIP) along the ray; shade: compute colour (and shadow rays).
  RefFragment traceRay(const Ray3d& ray, double tNear, double tFar, const Vec3d& viewDir, bool shade) const {
    double t0 = tNear, t1 = tFar;
    RefFragment frag;
    if (bounds_.empty() || !clipRayToBox(ray.origin, ray.dir, bounds_, t0, t1)) return frag;
    // The face of the clip volume the ray enters through: the normal of a cut solid.
    int entryAxis = -1;
    for (int a = 0; a < 3; ++a) {
      if (ray.dir[a] == 0.0) continue;
      const double face = ray.dir[a] > 0.0 ? bounds_.lo[a] : bounds_.hi[a];
      if (std::abs((face - ray.origin[a]) / ray.dir[a] - t0) <= 1e-12 * std::max(1.0, std::abs(t0))) entryAxis = a;
    }
    if (t0 <= tNear) entryAxis = -2;  // the near plane
    // Every plane crossing inside (t0, t1), sorted: consecutive crossings bound one cell.
    std::vector<double> ts{t0, t1};
    for (int a = 0; a < 3; ++a) {
      if (ray.dir[a] == 0.0) continue;
      const auto& p = vol_->planes[a];
      const double x0 = ray.origin[a] + t0 * ray.dir[a], x1 = ray.origin[a] + t1 * ray.dir[a];
      auto it = std::upper_bound(p.begin(), p.end(), std::min(x0, x1));
      for (; it != p.end() && *it < std::max(x0, x1); ++it) {
        const double t = (*it - ray.origin[a]) / ray.dir[a];
        if (t > t0 && t < t1) ts.push_back(t);
      }
    }
    std::sort(ts.begin(), ts.end());

    const bool mip = desc_.mode == RenderMode::kMip;
    double best = -kInf, bestT = kInf;
    for (size_t s = 0; s + 1 < ts.size(); ++s) {
      const double ta = ts[s], tb = ts[s + 1];
      if (!(tb > ta)) continue;
      int64_t cell[3];
      const Vec3d mid = ray.origin + 0.5 * (ta + tb) * ray.dir;
      for (int a = 0; a < 3; ++a) {
        const auto& p = vol_->planes[a];
        cell[a] = std::clamp<int64_t>(
            int64_t(std::upper_bound(p.begin(), p.end(), mid[a]) - p.begin()) - 1, 0,
            int64_t(p.size()) - 2);
      }
      double c[8];
      if (!corners(cell, c)) continue;
      const double target = mip ? 0.0 : desc_.iso.value;
      const auto f = [&](double u) {
        return trilinearAt(cell, c, ray.origin + (ta + u * (tb - ta)) * ray.dir) - target;
      };
      const double samples[4] = {f(0.0), f(1.0 / 3.0), f(2.0 / 3.0), f(1.0)};
      double crit[2];
      const int nc = cubicCriticalPoints(samples, crit);
      double ends[4] = {0.0};
      int ne = 1;
      for (int i = 0; i < nc; ++i) ends[ne++] = crit[i];
      ends[ne++] = 1.0;
      if (mip) {
        for (int i = 0; i < ne; ++i) {
          const double v = f(ends[i]);
          if (v > best) best = v, bestT = ta + ends[i] * (tb - ta);
        }
        continue;
      }
      const bool semiAbove = desc_.mode == RenderMode::kSemiIsoAbove;
      const bool semiBelow = desc_.mode == RenderMode::kSemiIsoBelow;
      double fa = f(ends[0]);
      if ((semiAbove && fa >= 0.0) || (semiBelow && fa <= 0.0))
        return finishSurface(ray, cell, ta, s == 0 ? entryAxis : -1, viewDir, shade);
      for (int i = 0; i + 1 < ne; ++i) {
        double u = -1.0;
        const double fb = f(ends[i + 1]);
        if (fa == 0.0) u = ends[i];
        else if (fb == 0.0) u = ends[i + 1];
        else if ((fa < 0.0) != (fb < 0.0)) u = bisect(f, ends[i], ends[i + 1], fa);
        if (u >= 0.0) return finishSurface(ray, cell, ta + u * (tb - ta), -1, viewDir, shade);
        fa = fb;
      }
    }
    if (mip && best > -kInf) {
      if (!(best > threshold_)) return frag;  // background noise (thesis 3.17)
      const double g = std::clamp((best - lo_) / (hi_ > lo_ ? hi_ - lo_ : 1.0), 0.0, 1.0);
      if (hi_ <= lo_ || g <= 0.0) return frag;
      frag.t = bestT;
      frag.rgba = Vec4d(g);
      frag.value = best;
    }
    return frag;
  }

 private:
  // The cell holding p (clamped to the grid).
  void cellOf(const Vec3d& p, int64_t cell[3]) const {
    for (int a = 0; a < 3; ++a) {
      const auto& pl = vol_->planes[a];
      cell[a] = std::clamp<int64_t>(int64_t(std::upper_bound(pl.begin(), pl.end(), p[a]) - pl.begin()) - 1, 0,
                                    int64_t(pl.size()) - 2);
    }
  }

  double raw(int64_t i, int64_t j, int64_t k) const {
    return field_->valueAt(uint64_t((k * vol_->dims[1] + j) * vol_->dims[0] + i));
  }
  double at(int64_t i, int64_t j, int64_t k) const {
    const double v = raw(i, j, k);
    if (selected_.empty()) return v;
    return selected_.count(int64_t(v)) ? 1.0 : 0.0;
  }

  bool corners(const int64_t cell[3], double c[8]) const {
    for (int n = 0; n < 8; ++n) {
      c[n] = at(cell[0] + (n & 1), cell[1] + ((n >> 1) & 1), cell[2] + ((n >> 2) & 1));
      if (!std::isfinite(c[n])) return false;
    }
    return true;
  }

  // Cell-local coordinates; within 1e-10 of a face they are put on it, so that plane
  // crossings interpolate exactly the face's values (touching surfaces).
  Vec3d cellCoords(const int64_t cell[3], const Vec3d& p) const {
    Vec3d u;
    for (int a = 0; a < 3; ++a) {
      const double lo = vol_->planes[a][size_t(cell[a])], hi = vol_->planes[a][size_t(cell[a] + 1)];
      u[a] = std::clamp((p[a] - lo) / (hi - lo), 0.0, 1.0);
      if (u[a] < 1e-10) u[a] = 0.0;
      if (u[a] > 1.0 - 1e-10) u[a] = 1.0;
    }
    return u;
  }

  // std::lerp is exact at both ends and for equal values, so on a face of equal corner
  // values the interpolant is that value exactly.
  double trilinearAt(const int64_t cell[3], const double c[8], const Vec3d& p) const {
    const Vec3d u = cellCoords(cell, p);
    const double x00 = std::lerp(c[0], c[1], u.x), x10 = std::lerp(c[2], c[3], u.x);
    const double x01 = std::lerp(c[4], c[5], u.x), x11 = std::lerp(c[6], c[7], u.x);
    return std::lerp(std::lerp(x00, x10, u.y), std::lerp(x01, x11, u.y), u.z);
  }

  Vec3d pointGradient(int64_t i, int64_t j, int64_t k) const {
    const int64_t idx[3] = {i, j, k};
    Vec3d g;
    for (int a = 0; a < 3; ++a) {
      int64_t lo[3] = {i, j, k}, hi[3] = {i, j, k};
      lo[a] = std::max<int64_t>(idx[a] - 1, 0);
      hi[a] = std::min<int64_t>(idx[a] + 1, vol_->dims[size_t(a)] - 1);
      const auto& p = vol_->planes[a];
      g[a] = (at(hi[0], hi[1], hi[2]) - at(lo[0], lo[1], lo[2])) / (p[size_t(hi[a])] - p[size_t(lo[a])]);
    }
    return g;
  }

  // A surface hit at t; clipFace >= 0: the solid was entered through that clip box face,
  // -2: through the near plane (semi iso modes), -1: a gradient normal.
  RefFragment finishSurface(const Ray3d& ray, const int64_t cell[3], double t, int clipFace, const Vec3d& viewDir,
                            bool shade) const {
    RefFragment frag;
    frag.t = t;
    frag.value = desc_.iso.value;
    if (!shade) {
      frag.rgba = Vec4d(1.0);
      return frag;
    }
    const Vec3d p = ray.origin + t * ray.dir;
    const Vec3d toEye = -glm::normalize(ray.dir);
    Vec3d n;
    if (clipFace >= 0) {
      n = Vec3d(0.0);
      n[clipFace] = ray.dir[clipFace] > 0.0 ? -1.0 : 1.0;
    } else if (clipFace == -2) {
      n = -viewDir;
    } else {
      const Vec3d u = cellCoords(cell, p);
      Vec3d g(0.0);
      double scale = 0.0;  // the terms' size: a gradient cancelled below kGradientCancel of it faces the viewer
      for (int c = 0; c < 8; ++c) {
        const int a = c & 1, b = (c >> 1) & 1, d = (c >> 2) & 1;
        const Vec3d term = ((a ? u.x : 1.0 - u.x) * (b ? u.y : 1.0 - u.y) * (d ? u.z : 1.0 - u.z)) *
                           pointGradient(cell[0] + a, cell[1] + b, cell[2] + d);
        g += term;
        scale += glm::length(term);
      }
      const double len = glm::length(g);
      n = len > double(kGradientCancel) * scale ? g / len : toEye;
    }
    uint8_t shadowed[8] = {};
    if (desc_.shadows) {
      const Vec3d facing = glm::dot(n, toEye) < 0.0 ? -n : n;
      for (size_t li = 0; li < lights_.size() && li < 8; ++li) {
        if (lights_[li].type != Light::Type::kDirectional) continue;
        const Vec3d towards = -glm::normalize(lights_[li].direction);
        if (glm::dot(facing, towards) <= 0.0) continue;
        // The same offset as the fast path: a hundredth of the smallest cell.
        const Ray3d shadow{p + 0.01 * vol_->minCellSize() * facing, towards};
        shadowed[li] = traceRay(shadow, 0.0, kInf, viewDir, false).t < kInf;
      }
    }
    Vec3d base = desc_.material.color;
    if (!selected_.empty()) {  // the selected label nearest to the hit (largest trilinear weight)
      const Vec3d u = cellCoords(cell, p);
      double best = -1.0;
      for (int c = 0; c < 8; ++c) {
        const int a = c & 1, b = (c >> 1) & 1, d = (c >> 2) & 1;
        const double v = raw(cell[0] + a, cell[1] + b, cell[2] + d);
        if (!selected_.count(int64_t(v))) continue;
        const double w = (a ? u.x : 1.0 - u.x) * (b ? u.y : 1.0 - u.y) * (d ? u.z : 1.0 - u.z);
        if (w > best) best = w, frag.value = v;
      }
      base = Vec3d(objectLabelColor(desc_, int64_t(frag.value)));
    }
    frag.rgba = Vec4d(shadePhong<double>(desc_.material, lights_, n, toEye, base, shadowed), 1.0);
    return frag;
  }

  std::shared_ptr<const Volume> vol_;
  std::shared_ptr<const Volume> labelVol_;  // label_data, or null
  ObjectDesc desc_;
  std::vector<Light> lights_;
  const FieldData* field_;
  bool labelVolume_ = false;
  const FieldData* labelField_ = nullptr;
  Box3d bounds_;
  double lo_ = 0.0, hi_ = 1.0;
  double threshold_ = -kInf;
  std::set<int64_t> selected_;
  ColorMap colormap_;
  double unitDistance_ = 1.0;
};

uint8_t toByte(double v) { return uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }

// A reference object in a rigidly placed frame: each world ray enters the frame (its own
// inverse rotation and translation, in double), t unchanged.
class RefInFrame final : public ReferenceObject {
 public:
  RefInFrame(std::unique_ptr<ReferenceObject> inner, const Mat4d& worldFromFrame)
      : inner_(std::move(inner)), rot_(worldFromFrame), origin_(worldFromFrame[3]) {}
  Box3d worldBounds() const override { return boxToWorld(inner_->worldBounds(), worldFrom()); }
  bool opaque() const override { return inner_->opaque(); }
  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& view) const override {
    const Mat3d inv = glm::transpose(rot_);
    Ray3d local = ray;
    local.origin = inv * (ray.origin - origin_);
    local.dir = inv * ray.dir;
    RefView v = view;
    v.viewDir = inv * view.viewDir;
    return inner_->trace(local, tNear, tFar, v);
  }

 private:
  Mat4d worldFrom() const {
    Mat4d m(rot_);
    m[3] = Vec4d(origin_, 1.0);
    return m;
  }
  std::unique_ptr<ReferenceObject> inner_;
  Mat3d rot_;
  Vec3d origin_;
};

}  // namespace

std::unique_ptr<ReferenceObject> makeReferenceObject(const DataSet& data, const ObjectDesc& desc,
                                                     const std::vector<Light>& lights,
                                                     std::shared_ptr<const Volume> labelVolume,
                                                     std::shared_ptr<const Volume> colorVolume,
                                                     std::shared_ptr<const TetMesh> colorMesh) {
  if (desc.mode == RenderMode::kSlice && !data.surface) return makeReferenceSlice(data, desc);
  if (data.volume && data.volume->worldFromGrid) {
    // Traced in the grid's frame: rays (and directional lights) turned into it; t is kept.
    const Mat4d t = *data.volume->worldFromGrid;
    return std::make_unique<RefInFrame>(std::make_unique<RefGrid>(data.volume, desc, lightsInFrame(lights, t),
                                                                  std::move(labelVolume)), t);
  }
  if (data.volume) return std::make_unique<RefGrid>(data.volume, desc, lights, std::move(labelVolume));
  if (data.surface)
    return makeReferenceSurface(data.surface, desc, lights, std::move(colorVolume), std::move(colorMesh));
  return makeReferenceTets(data.mesh, desc, lights);
}

namespace {

RefView refViewOf(const Camera& camera) {
  RefView view;
  view.viewDir = camera.viewDirection();
  view.perspective = camera.projection() == Projection::kPerspective;
  const Camera::RayBasis basis = camera.rayBasis();
  view.pixelDir = glm::length(basis.dDirDx);
  view.pixelOrigin = glm::length(basis.dOriginDx);
  return view;
}

}  // namespace

Frame renderReference(const std::vector<const ReferenceObject*>& objects, const Camera& camera,
                      const float* farBound) {
  const auto start = std::chrono::steady_clock::now();
  Frame frame;
  frame.resize(camera.width(), camera.height());
  const RefView view = refViewOf(camera);
  tbb::parallel_for(0, camera.height(), [&](int y) {
    std::vector<RefFragment> frags;
    for (int x = 0; x < camera.width(); ++x) {
      const Ray3d ray = camera.ray(x, y);
      frags.clear();
      const size_t pixel = size_t(y) * size_t(camera.width()) + size_t(x);
      const double tFar = farBound ? std::min(camera.zFar(), double(farBound[pixel])) : camera.zFar();
      double opaqueT = tFar;
      for (int pass = 0; pass < 2; ++pass) {
        for (const ReferenceObject* o : objects) {
          if (o->opaque() != (pass == 0)) continue;
          RefFragment f = o->trace(ray, camera.zNear(), pass == 0 ? tFar : opaqueT, view);
          if (!(f.t < kInf && f.rgba.a > 0.0)) continue;
          if (pass == 0) opaqueT = std::min(opaqueT, f.t);
          frags.push_back(f);
        }
      }
      if (frags.empty()) continue;
      std::stable_sort(frags.begin(), frags.end(),
                       [](const RefFragment& a, const RefFragment& b) { return a.t < b.t; });
      Vec4d c(0.0);
      for (const RefFragment& f : frags) c += (1.0 - c.a) * f.rgba;
      const size_t i = size_t(y) * size_t(camera.width()) + size_t(x);
      for (int ch = 0; ch < 4; ++ch) frame.rgba[i * 4 + size_t(ch)] = toByte(c[ch]);
      frame.depth[i] = float(frags.front().t);
      frame.value[i] = float(frags.front().value);
    }
  });
  frame.stats.rays = frame.pixelCount();
  frame.stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

RefPick pickReference(const std::vector<const ReferenceObject*>& objects, const Camera& camera, double x, double y) {
  const RefView view = refViewOf(camera);
  const Ray3d ray = camera.ray(x, y);
  RefPick best;
  double opaqueT = camera.zFar();
  for (int pass = 0; pass < 2 && best.object < 0; ++pass) {
    for (size_t i = 0; i < objects.size(); ++i) {
      const ReferenceObject* o = objects[i];
      if (o->opaque() != (pass == 0)) continue;
      const RefFragment f = o->trace(ray, camera.zNear(), pass == 0 ? camera.zFar() : opaqueT, view);
      if (!(f.t < kInf && f.rgba.a > 0.0) || !(f.t < best.t)) continue;
      best.object = int(i);
      best.t = f.t;
      best.fragment = f;
      if (pass == 0) opaqueT = f.t;
    }
  }
  if (best.object >= 0) {
    best.world = ray.origin + best.t * ray.dir;
    best.linearDepth = camera.linearDepth(best.world);
  }
  return best;
}

}  // namespace rs
