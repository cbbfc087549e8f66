// The implicit kd-tree (thesis 3.5-3.8) over the cells of a rectilinear grid: no node
// stores a split position or a pointer; splits and attribute positions follow from the
// node's integer box.
//
// Boxes are half-open ranges of cell indices [lo, hi) per axis; a box of volume 1 is a
// single cell (a leaf). Two splitting functions:
//   grid median (Alg. 2): longest axis (the first on ties), p = floor((lo + hi) / 2);
//     attributes (Alg. 3): a node at pos has its left child at pos + 1 and its right child
//     at pos + volume(left); cells - 1 attributes for a complete tree.
//   even grid median (Alg. 7): the box is padded to even side lengths and the split is
//     rounded down to an even coordinate while the longest side is > 2, so that every
//     inner node has two inner children down to boxes of two cells (thesis 3.12).
#pragma once

#include <cstdint>

#include "math/simd/packet.h"  // RS_INLINE

namespace rs {

// The box carries its volume (cells), kept up to date by splitBox, so that traversal steps
// need no products to tell leaves or attribute positions.
struct IBox {
  int32_t lo[3], hi[3];
  int64_t vol;
  int64_t volume() const { return vol; }
  int32_t extent(int a) const { return hi[a] - lo[a]; }
};

// The first axis of maximal extent.
RS_INLINE int longestAxis(const IBox& b) {
  const int32_t x = b.extent(0), y = b.extent(1), z = b.extent(2);
  return x >= y ? (x >= z ? 0 : 2) : (y >= z ? 1 : 2);
}

// Alg. 2.
RS_INLINE int32_t medianSplit(const IBox& b, int axis) { return (b.lo[axis] + b.hi[axis]) >> 1; }

// Alg. 7 (the thesis writes the condition on p; the intent, stated in its text, is the
// side length: round to even while the longest side exceeds 2).
RS_INLINE int32_t evenSplit(const IBox& b, int axis) {
  const int32_t mid = (b.lo[axis] + b.hi[axis]) >> 1;
  return b.extent(axis) > 2 ? (mid & ~1) : mid;
}

// Children of b split at p along axis.
RS_INLINE void splitBox(const IBox& b, int axis, int32_t p, IBox& left, IBox& right) {
  left = b;
  right = b;
  left.hi[axis] = p;
  right.lo[axis] = p;
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
  const int64_t cross = int64_t(b.extent(a1)) * b.extent(a2);
  left.vol = int64_t(p - b.lo[axis]) * cross;
  right.vol = b.vol - left.vol;
}

inline int32_t roundUpEven(int32_t n) { return (n + 1) & ~1; }

// The box [0, cells) of a whole grid.
inline IBox rootBox(const int32_t cells[3]) {
  return IBox{{0, 0, 0}, {cells[0], cells[1], cells[2]}, int64_t(cells[0]) * cells[1] * cells[2]};
}

}  // namespace rs
