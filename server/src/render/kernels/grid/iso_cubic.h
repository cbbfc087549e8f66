// Exact ray / trilinear-cell iso-surface intersection (Marmitt et al. 2004, as thesis 3.16
// uses): along a ray the trilinear interpolant is a cubic in t; its first root in the
// cell segment is bracketed between the cubic's extrema and refined.
#pragma once

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "math/types.h"

namespace rs {

template <typename T>
struct CubicT {
  T a = 0, b = 0, c = 0, d = 0;  // a s^3 + b s^2 + c s + d
  T eval(T s) const { return ((a * s + b) * s + c) * s + d; }
};
using Cubic = CubicT<float>;

// f(s) - iso along u(s) = u0 + s * du (cell-local coordinates, s = t - tEnter), built by
// interpolating along x (linear in s), then y (quadratic), then z (cubic).
template <typename T, typename V>
inline CubicT<T> cellCubic(const float c[8], const V& u0, const V& du, T iso) {
  // Along x, for the 4 edges (j, k): e + g s.
  T e[4], g[4];
  for (int jk = 0; jk < 4; ++jk) {
    const T lo = c[2 * jk], hi = c[2 * jk + 1];
    e[jk] = lo + (hi - lo) * u0.x;
    g[jk] = (hi - lo) * du.x;
  }
  // Along y: q_k(s) = (e0 + g0 s)(1 - v) + (e1 + g1 s) v with v = v0 + dv s.
  T q0[2], q1[2], q2[2];
  for (int k = 0; k < 2; ++k) {
    const T e0 = e[2 * k], g0 = g[2 * k], e1 = e[2 * k + 1], g1 = g[2 * k + 1];
    q0[k] = e0 + (e1 - e0) * u0.y;
    q1[k] = g0 + (g1 - g0) * u0.y + (e1 - e0) * du.y;
    q2[k] = (g1 - g0) * du.y;
  }
  // Along z: f(s) = q_0(s) (1 - w) + q_1(s) w with w = w0 + dw s.
  CubicT<T> f;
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
// Bracket width at which the refinement stops, relative to the segment: a few ulps.
template <typename T>
inline constexpr T kRootTolerance = std::is_same_v<T, float> ? T(1e-6) : T(1e-13);

template <typename T>
inline bool firstRoot(const CubicT<T>& f, T sMax, T& root) {
  T ends[4];
  int n = 0;
  ends[n++] = T(0);
  // Critical points: 3a s^2 + 2b s + c = 0, solved without cancellation.
  const T qa = T(3) * f.a, qb = T(2) * f.b, qc = f.c;
  T crit[2];
  int nc = 0;
  if (qa != T(0)) {
    const T disc = qb * qb - T(4) * qa * qc;
    if (disc > T(0)) {
      const T q = T(-0.5) * (qb + std::copysign(std::sqrt(disc), qb));
      crit[nc++] = q / qa;
      if (q != T(0)) crit[nc++] = qc / q;
    }
  } else if (qb != T(0)) {
    crit[nc++] = -qc / qb;
  }
  if (nc == 2 && crit[0] > crit[1]) std::swap(crit[0], crit[1]);
  for (int i = 0; i < nc; ++i)
    if (crit[i] > T(0) && crit[i] < sMax) ends[n++] = crit[i];
  ends[n++] = sMax;

  T fa = f.eval(ends[0]);
  if (fa == T(0)) {
    root = ends[0];
    return true;
  }
  for (int i = 1; i < n; ++i) {
    T sa = ends[i - 1], sb = ends[i];
    T fb = f.eval(sb);
    if (fb == T(0)) {
      root = sb;
      return true;
    }
    if ((fa < T(0)) != (fb < T(0))) {
      // Illinois: regula falsi that halves the stale end's value to keep converging fast.
      int side = 0;
      T s = sa;
      for (int it = 0; it < 24; ++it) {
        s = sa + (sb - sa) * (fa / (fa - fb));
        const T fs = f.eval(s);
        if (fs == T(0) || sb - sa <= kRootTolerance<T> * sMax) break;
        if ((fs < T(0)) == (fa < T(0))) {
          sa = s;
          fa = fs;
          if (side == -1) fb *= T(0.5);
          side = -1;
        } else {
          sb = s;
          fb = fs;
          if (side == 1) fa *= T(0.5);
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
