// The tet ray tracer's rays and tolerances (tet_kernels.cpp): W rays with their inverse
// directions, the cut of a ray interval by an axis-aligned plane (the skd-tree's nodes and
// leaves, the clip box, the mesh box), what each mode looks for in a node or tet, and the
// numerical tolerances of the ray-tet test with their derivations.
#pragma once

#include <cstdint>

#include "math/simd/packet.h"
#include "math/types.h"
#include "render/kernels/grid/grid_kernel_base.h"

namespace rs::tet {

// Which nodes and tets can hold what a mode looks for (thesis 4.5.3).
enum class Interest { kAll, kIso, kAbove, kBelow };

inline bool interesting(Interest k, float lo, float hi, float iso) {
  switch (k) {
    case Interest::kAll: return true;
    case Interest::kIso: return lo <= iso && iso <= hi;
    case Interest::kAbove: return hi >= iso;
    case Interest::kBelow: return lo <= iso;
  }
  return true;
}

constexpr int kFaceCut = -1;  // the ray starts at a cut (near plane or clip box)
constexpr int kFaceIso = 4;   // the hit is on the iso surface inside the tet
// The rounding of sum s_i b_i admitted at a tet's exit, relative to sum |s_i b_i|: two
// float ulps. On gen:tetcube:6 at 512x512 one ulp leaves 7 pinholes in the iso surface
// (of 92 k pixels), two none, at the price of 6 pixels hit where the ray grazes the surface
// without crossing it (depth error p99.9 3e-4 instead of 7e-5 tet sizes).
constexpr float kIsoSlack = 1.2e-7f;
constexpr int kStackSize = 96;
// A face is parallel to a ray when |n . d| <= kParallel |n|_1 |d|_1: the ray turns towards
// it by less than 1e-20 radians, so over any t a float can hold it stays within rounding of
// its distance at t = 0 (hard case: directions with 1e-30 components, whose crossings
// -beta / gamma at +-1e22 came out on a side by the rounding of beta alone).
constexpr float kParallel = 1e-20f;
// The rounding of beta = n . o + c, relative to |nx ox| + |ny oy| + |nz oz| + |c|: four
// float operations, with a factor of two of margin. A ray parallel to a face lies inside
// its half space when beta >= -that (hard case: rays exactly in a shared face, where beta is
// +-1e-8 and rounding rejected the ray from one tet or both).
constexpr float kPlaneRounding = 4.8e-7f;
// Entry planes this close (in mean tet edges) tie: the ray enters through their common edge
// or vertex (hitNormal). Far above float rounding of t (~1e-7 of the distance in tet sizes
// at the meshes' scale), far below a tet.
constexpr float kFaceTie = 1e-4f;
// Tied hits whose unit normals differ by more than this in |cos| (0.8 degrees) meet at a
// crease (shade).
constexpr float kCreaseCos = 1e-4f;
constexpr uint64_t kMaxSteps = 1u << 22;  // tets per ray in volume modes (a cycle guard)

template <int W>
struct Rays {
  using F = simd::Float<W>;
  F o[3], d[3], inv[3];
  simd::Mask<W> dPos[3];  // d >= 0 (+0 counts as positive)
  simd::Mask<W> dZero[3];
  F dNorm1;               // |dx| + |dy| + |dz|
  F parMax;               // kParallel |d|_1 times the mesh's largest face |n|_1 (a screen)
  void setNorm(float maxFaceNorm1) {
    dNorm1 = simd::abs(d[0]) + simd::abs(d[1]) + simd::abs(d[2]);
    parMax = F(kParallel * maxFaceNorm1) * dNorm1;
  }
};

// The child interval of a ray crossing the plane x[axis] = p: keep <= p (side 0) or >= p.
template <int W>
RS_INLINE void clipToPlane(const Rays<W>& r, int axis, float p, int side, simd::Float<W>& t0, simd::Float<W>& t1) {
  using F = simd::Float<W>;
  const F inf(kInfF);
  const F tp = simd::select(r.dZero[axis],
                            simd::select(side == 0 ? (r.o[axis] <= F(p)) : (r.o[axis] >= F(p)),
                                         side == 0 ? inf : -inf, side == 0 ? -inf : inf),
                            (F(p) - r.o[axis]) * r.inv[axis]);
  // keep <= p: a ray going up leaves at tp; one going down enters at tp.
  const simd::Mask<W> upper = side == 0 ? r.dPos[axis] : !r.dPos[axis];
  t1 = simd::select(upper, simd::min(t1, tp), t1);
  t0 = simd::select(upper, t0, simd::max(t0, tp));
}

}  // namespace rs::tet
