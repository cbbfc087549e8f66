// Exact ray / trilinear-cell iso-surface intersection (Marmitt et al. 2004, as thesis 3.16
// uses): along a ray the trilinear interpolant is a cubic in t; its first root in the
// cell segment is bracketed between the cubic's extrema and refined.
#pragma once

#include <algorithm>
#include <cmath>

#include "math/types.h"

namespace rs {

struct Cubic {
  float a = 0, b = 0, c = 0, d = 0;  // a s^3 + b s^2 + c s + d
  float eval(float s) const { return ((a * s + b) * s + c) * s + d; }
};

// f(s) - iso along u(s) = u0 + s * du (cell-local coordinates, s = t - tEnter), built by
// interpolating along x (linear in s), then y (quadratic), then z (cubic).
inline Cubic cellCubic(const float c[8], const Vec3f& u0, const Vec3f& du, float iso) {
  // Along x, for the 4 edges (j, k): e + g s.
  float e[4], g[4];
  for (int jk = 0; jk < 4; ++jk) {
    const float lo = c[2 * jk], hi = c[2 * jk + 1];
    e[jk] = lo + (hi - lo) * u0.x;
    g[jk] = (hi - lo) * du.x;
  }
  // Along y: q_k(s) = (e0 + g0 s)(1 - v) + (e1 + g1 s) v with v = v0 + dv s.
  float q0[2], q1[2], q2[2];
  for (int k = 0; k < 2; ++k) {
    const float e0 = e[2 * k], g0 = g[2 * k], e1 = e[2 * k + 1], g1 = g[2 * k + 1];
    q0[k] = e0 + (e1 - e0) * u0.y;
    q1[k] = g0 + (g1 - g0) * u0.y + (e1 - e0) * du.y;
    q2[k] = (g1 - g0) * du.y;
  }
  // Along z: f(s) = q_0(s) (1 - w) + q_1(s) w with w = w0 + dw s.
  Cubic f;
  f.d = q0[0] + (q0[1] - q0[0]) * u0.z - iso;
  f.c = q1[0] + (q1[1] - q1[0]) * u0.z + (q0[1] - q0[0]) * du.z;
  f.b = q2[0] + (q2[1] - q2[0]) * u0.z + (q1[1] - q1[0]) * du.z;
  f.a = (q2[1] - q2[0]) * du.z;
  return f;
}

// First s in [0, sMax] with f(s) = 0, where f changes sign or is 0 at an interval end.
// Monotone pieces between the extrema (roots of f') bracket at most one root each; the
// bracket is refined by Illinois regula falsi. Tangential touches without a sign change
// are not reported (measure zero, as in Marmitt et al.).
inline bool firstRoot(const Cubic& f, float sMax, float& root) {
  float ends[4];
  int n = 0;
  ends[n++] = 0.0f;
  // Critical points: 3a s^2 + 2b s + c = 0, solved without cancellation.
  const float qa = 3.0f * f.a, qb = 2.0f * f.b, qc = f.c;
  float crit[2];
  int nc = 0;
  if (qa != 0.0f) {
    const float disc = qb * qb - 4.0f * qa * qc;
    if (disc > 0.0f) {
      const float q = -0.5f * (qb + std::copysign(std::sqrt(disc), qb));
      crit[nc++] = q / qa;
      if (q != 0.0f) crit[nc++] = qc / q;
    }
  } else if (qb != 0.0f) {
    crit[nc++] = -qc / qb;
  }
  if (nc == 2 && crit[0] > crit[1]) std::swap(crit[0], crit[1]);
  for (int i = 0; i < nc; ++i)
    if (crit[i] > 0.0f && crit[i] < sMax) ends[n++] = crit[i];
  ends[n++] = sMax;

  float fa = f.eval(ends[0]);
  if (fa == 0.0f) {
    root = ends[0];
    return true;
  }
  for (int i = 1; i < n; ++i) {
    float sa = ends[i - 1], sb = ends[i];
    float fb = f.eval(sb);
    if (fb == 0.0f) {
      root = sb;
      return true;
    }
    if ((fa < 0.0f) != (fb < 0.0f)) {
      // Illinois: regula falsi that halves the stale end's value to keep converging fast.
      int side = 0;
      float s = sa;
      for (int it = 0; it < 24; ++it) {
        s = sa + (sb - sa) * (fa / (fa - fb));
        const float fs = f.eval(s);
        if (fs == 0.0f || sb - sa <= 1e-6f * sMax) break;
        if ((fs < 0.0f) == (fa < 0.0f)) {
          sa = s;
          fa = fs;
          if (side == -1) fb *= 0.5f;
          side = -1;
        } else {
          sb = s;
          fb = fs;
          if (side == 1) fa *= 0.5f;
          side = 1;
        }
      }
      root = std::clamp(s, ends[i - 1], ends[i]);
      return true;
    }
    fa = fb;
  }
  return false;
}

}  // namespace rs
