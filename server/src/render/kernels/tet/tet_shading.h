// TetRenderer (tet_renderer.h): surfaces hit by a packet shaded: the hit's normal where faces
// or tets tie, the Newton refinement of the hit, colour, iso lines and mesh edges (thesis 4.7).
#pragma once

#include "render/kernels/tet/tet_renderer.h"

namespace rs::tet {

template <int W>
inline bool TetRenderer<W>::innerFace(const TetRecord& r, int f) const {
  const int32_t nb = r.neighbor[f];
  if (nb < 0) return false;
  const int32_t id = nb & kNeighborIdMask;
  const TetRecord& other = acc_->records()[id];
  const bool flat = other.c[0] == -1.0f && other.nx[0] == 0.0f && other.ny[0] == 0.0f && other.nz[0] == 0.0f;
  return !flat && (acc_ == shared_ || (acc_->ids()[id] & skd::kIdImportant));
}

template <int W>
inline auto TetRenderer<W>::hitNormal(const TetRecord& r, const Vec3f& o, const Vec3f& d, float t, int face,
    float tol, bool unit) const -> HitNormal {
  HitNormal h;
  h.face = face;
  Vec3f n(0.0f);
  if (face >= 0 && face < 4) {
    // The entry faces (gamma > 0; flat faces have gamma 0) whose planes the ray crosses
    // within tol of t: |-beta / gamma - t| <= tol, as |beta + t gamma| <= tol gamma, for
    // the four faces at once (this runs for every shaded pixel).
    using F4 = simd::Float<4>;
    const F4 nx = F4::load(r.nx), ny = F4::load(r.ny), nz = F4::load(r.nz);
    const F4 gamma = nx * F4(d.x) + ny * F4(d.y) + nz * F4(d.z);
    const F4 beta = nx * F4(o.x) + ny * F4(o.y) + nz * F4(o.z) + F4::load(r.c);
    const simd::Mask<4> tie = (gamma > F4(0.0f)) & (simd::abs(beta + F4(t) * gamma) <= F4(tol) * gamma);
    int tied[4], ties = 0;
    for (unsigned bits = tie.bits(); bits != 0; bits &= bits - 1) tied[ties++] = __builtin_ctz(bits);
    if (ties == 0) {
      n = Vec3f(r.nx[face], r.ny[face], r.nz[face]);
    } else if (ties == 1) {  // the common case: no edge or vertex, no comparison
      h.face = tied[0];
      n = Vec3f(r.nx[h.face], r.ny[h.face], r.nz[h.face]);
    } else {
      float facing = -1.0f;
      for (int k = 0; k < ties; ++k) {
        const int i = tied[k];
        const Vec3f ni(r.nx[i], r.ny[i], r.nz[i]);
        const float len = glm::length(ni), cosine = glm::dot(ni, d) / len;
        if (facing >= 0.0f && creased(n, ni / len)) h.crease = true;
        if (cosine > facing) facing = cosine, h.face = i, n = ni / len;
      }
    }
  } else if (face == kFaceIso) {
    n = gradientOf(r, r.s);
  }
  if (!unit) {
    h.n = n;
    return h;
  }
  const float len = glm::length(n);
  h.n = len > 0.0f ? n / len : Vec3f(0.0f);
  return h;
}

template <int W>
inline bool TetRenderer<W>::creased(const Vec3f& a, const Vec3f& b) {
  return glm::length(a) > 0.0f && glm::length(b) > 0.0f && std::abs(glm::dot(a, b)) < 1.0f - kCreaseCos;
}

template <int W>
inline void TetRenderer<W>::tracePacket(const RayGen& gen, const RayPacket<W>& p, TileFragments& out) const {
  Setup s;
  if (!setup(gen, p, out, s)) return;
  if (isVolumetric()) {
    march(gen, s, out);
    return;
  }
  Hit h{F(kInfF), I(-1), I(kFaceCut)};
  firstHit(s, s.cut0, s.cut1, s.active, interest_, h);
  for (int lane = 0; lane < W; ++lane) {
    if (!s.active[lane] || !(h.t[lane] < kInfF)) continue;
    shade(gen, s, lane, h.t[lane], h.tet[lane], h.face[lane], h.crease[lane], out);
  }
}

template <int W>
inline void TetRenderer<W>::barycentric(const TetRecord& r, const Vec3f& o, const Vec3f& d, float t,
    float b[4]) const {
  const Vec3f p = o + t * d;
  for (int i = 0; i < 4; ++i) b[i] = r.nx[i] * p.x + r.ny[i] * p.y + r.nz[i] * p.z + r.c[i];
}

template <int W>
inline float TetRenderer<W>::fieldAt(const MeshField& f, int32_t tet, const float b[4]) const {
  const auto& v = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
  float s = 0.0f;
  for (int i = 0; i < 4; ++i) s += b[i] * f.values[size_t(v[size_t(i)])];
  return s;
}

template <int W>
inline Vec3f TetRenderer<W>::gradientOf(const TetRecord& r, const float s[4]) const {
  Vec3f g(0.0f);
  for (int i = 1; i < 4; ++i) g += (s[i] - s[0]) * Vec3f(r.nx[i], r.ny[i], r.nz[i]);
  return g;
}

template <int W>
inline float TetRenderer<W>::refineHit(const TetRecord& r, int32_t tet, int face, const Vec3f& o, const Vec3f& d,
    float t, const Vec3f& g) const {
  if (face != kFaceIso && !(face >= 0 && face < 4)) return t;  // cuts: exact planes already
  const auto& verts = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
  const Vec3f p = o + t * d;
  float residual, slope;
  if (face == kFaceIso) {
    const Vec3f v0(mesh_->points[size_t(verts[0])] - origin_);
    residual = r.s[0] + glm::dot(g, p - v0) - float(desc_.iso.value);
    slope = glm::dot(g, d);
  } else {
    const Vec3f vj(mesh_->points[size_t(verts[size_t((face + 1) % 4)])] - origin_);  // on the face
    const Vec3f n(r.nx[face], r.ny[face], r.nz[face]);
    residual = glm::dot(n, p - vj);
    slope = glm::dot(n, d);
  }
  if (!(slope != 0.0f)) return t;
  const float dt = -residual / slope;
  // A real correction is a small fraction of a tet; anything else is a degenerate case.
  return std::abs(dt) * glm::length(d) < 0.05f * meanEdge_ ? t + dt : t;
}

template <int W>
inline bool TetRenderer<W>::needsPolish(const Vec3f& g, const float b[4], const Vec3f& d) const {
  const float inside = std::min(std::min(b[0], b[1]), std::min(b[2], b[3]));
  if (inside < -kPolishOutside) return true;
  const float gd = glm::dot(g, d);
  return gd * gd < kPolishCos * kPolishCos * glm::dot(g, g) * glm::dot(d, d);  // squared: no root per hit
}

template <int W>
inline void TetRenderer<W>::shade(const RayGen& gen, const Setup& s, int lane, float t, int32_t tet, int face,
    bool crease, TileFragments& out, bool polished) const {
  const TetRecord& r = acc_->records()[tet];
  const Vec3f o(s.rays.o[0][lane], s.rays.o[1][lane], s.rays.o[2][lane]);
  const Vec3f d(s.rays.d[0][lane], s.rays.d[1][lane], s.rays.d[2][lane]);
  const Vec3f toEye = -glm::normalize(d);
  if (face >= 0 && face < 4) {
    const HitNormal hn = hitNormal(r, o, d, t, face, s.tieTol[lane], false);
    face = hn.face;
    crease = crease || hn.crease;
  }
  const Vec3f gIso = face == kFaceIso ? gradientOf(r, r.s) : Vec3f(0.0f);  // the iso surface's normal
  t = refineHit(r, tet, face, o, d, t, gIso);
  float b[4];
  barycentric(r, o, d, t, b);
  if (face == kFaceIso && s.gen && !polished && needsPolish(gIso, b, d)) {
    int32_t exactTet = tet;
    float exact = t;
    bool atEntry = false;
    if (exactCrossing(exactTet, s, lane, interest_, float(desc_.iso.value), exact, atEntry) && !atEntry) {
      // In the neighbour: shaded with its record (normal, value, colour).
      if (exactTet != tet) return shade(gen, s, lane, exact, exactTet, kFaceIso, crease, out, true);
      t = exact;
      barycentric(r, o, d, t, b);
    }
  }
  if (face >= 0 && face < 4) b[face] = 0.0f;  // on that face exactly (thesis 4.6.4.1)
  Vec3f n;
  if (crease || (face >= 0 && face < 4 && innerFace(r, face))) {
    // On a crease, or entering through a face whose neighbour is drawn as well (the ray
    // meets the mesh's surface exactly at an edge or a vertex of it): no normal.
    n = -gen.viewDir;
  } else if (face >= 0 && face < 4) {
    n = Vec3f(r.nx[face], r.ny[face], r.nz[face]);
  } else if (face == kFaceIso) {
    n = gIso;
  } else {
    const int cf = s.cutFace[lane];
    n = Vec3f(0.0f);
    if (cf >= 0) n[cf] = d[cf] > 0.0f ? -1.0f : 1.0f;
    else n = -gen.viewDir;
  }
  const float len = glm::length(n);
  n = len > 0.0f ? n / len : toEye;
  // Colour: opaque by the field (or colour field); surfaces by the material unless a
  // colour field is given.
  const bool byValue = desc_.mode == RenderMode::kOpaque || !desc_.tet.colorField.empty();
  float cs[4];
  const auto& verts = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
  for (int i = 0; i < 4; ++i) cs[i] = colorField_->values[size_t(verts[size_t(i)])];
  float value = 0.0f;
  for (int i = 0; i < 4; ++i) value += b[i] * cs[i];
  const float x = float((value - lo_) / (hi_ - lo_));
  Vec3f base = byValue ? Vec3f(colormap_.map(x)) : Vec3f(desc_.material.color);
  uint8_t shadowed[8] = {};
  if (desc_.shadows) shadowRays(o + t * d, n, toEye, shadowed);
  Vec3f color = shadePhong<float>(desc_.material, lights_, n, toEye, base, shadowed);
  // Iso lines and mesh edges, about a pixel wide at any distance (thesis 4.7.1.3, 4.7.2).
  // A pixel's size at depth t: rays are affine in the pixel (thesis 2.5.1).
  const float footprint =
      (gen.perspective ? glm::length(gen.dDirDx) * t : glm::length(gen.dOriginDx)) / gen.pixelStep;
  if (desc_.tet.isoLines > 0) {
    const float step = 1.0f / float(desc_.tet.isoLines);
    const float dv = std::abs(x - step * std::round(x / step));
    const float gx = glm::length(gradientOf(r, cs)) / float(hi_ - lo_);
    const float dist = gx > 0.0f ? dv / gx : kInfF;
    color = glm::mix(color, Vec3f(0.0f), 0.8f * coverage(dist, footprint));
  }
  if (desc_.tet.meshEdges) {
    // Distance to the nearest other face of the tet: the surface point's distance to
    // the edges of the face it lies on.
    float dist = kInfF;
    for (int i = 0; i < 4; ++i) {
      if (i == face) continue;
      const float nl = glm::length(Vec3f(r.nx[i], r.ny[i], r.nz[i]));
      if (nl > 0.0f) dist = std::min(dist, std::max(b[i], 0.0f) / nl);
    }
    color = glm::mix(color, Vec3f(0.08f, 0.08f, 0.1f), 0.85f * coverage(dist, footprint));
  }
  const size_t px = s.pixel[lane];
  out.depth[px] = t;
  out.rgba[px * 4 + 0] = color.r;
  out.rgba[px * 4 + 1] = color.g;
  out.rgba[px * 4 + 2] = color.b;
  out.rgba[px * 4 + 3] = 1.0f;
  out.value[px] = value;
}

template <int W>
inline float TetRenderer<W>::coverage(float dist, float footprint) {
  return std::clamp(1.5f - dist / std::max(footprint, 1e-30f), 0.0f, 1.0f);
}

template <int W>
inline void TetRenderer<W>::shadowRays(const Vec3f& p, const Vec3f& n, const Vec3f& toEye,
    uint8_t shadowed[8]) const {
  const Vec3f facing = glm::dot(n, toEye) < 0.0f ? -n : n;
  for (size_t li = 0; li < lights_.size() && li < 8; ++li) {
    if (lights_[li].type != Light::Type::kDirectional) continue;
    const Vec3f towards = flushDenormals(-glm::normalize(Vec3f(lights_[li].direction)));
    if (glm::dot(facing, towards) <= 0.0f) continue;
    // Start a hundredth of a tet off the surface, towards the light's side.
    const Vec3f start = p + (0.01f * meanEdge_) * facing;
    shadowed[li] = occluded(start, towards);
  }
}

}  // namespace rs::tet
