// Traversal of the implicit kd-trees along rays (thesis Alg. 4, 9, 11).
//
// Kernels do not see nodes: a traversal hands the kernel the leaf cells the ray passes
// with their exact [tEnter, tExit] spans, skipping subtrees the tree marks unimportant
// for the query. Three orders:
//   traverseFrontToBack  one ray, nearest first (iso, semi iso, shadow rays); the visitor
//                        returns true to stop (first hit).
//   traverseMaxFirst     one ray, "highest maximum first" (Alg. 11, MIP): of two children
//                        both on the ray, the one with the lower maximum is stacked; the
//                        query is re-read at every node, so raising it (the ray's current
//                        maximum) prunes the stack as the maximum grows. The visitor returns
//                        true to stop (nothing higher is possible).
//   traversePacket       W rays together (2x2 as in the thesis, or 4x2 for AVX2) front to
//                        back; needs the same direction sign per axis in all active lanes
//                        (packetTraversable checks); the visitor returns the lanes that are
//                        done.
// Planes are the grid's plane coordinates in the kernel's local frame (plane index i is the
// lower face of cell i).
#pragma once

#include <cstdint>

#include "accel/grid/implicit_tree.h"
#include "math/simd/packet.h"
#include "math/types.h"

namespace rs {

struct LeafSpan {
  int32_t i, j, k;
  float tEnter, tExit;
};

// Deepest possible stack: one entry per level; log2 of 2^31 cells per axis, three axes.
inline constexpr int kTraversalStack = 96;

// Whether a ray parallel to the split plane p of axis stays in the left child: the side of
// its origin. A ray lying in the plane goes right, into the cells above it as in the DDA and
// the reference (it matters where only one side is empty: a NaN corner), except on the grid's
// upper face: the optimized trees pad odd cell counts with cells beyond the grid's last
// plane, and going right there lost the rays running exactly along that face (hard case:
// lattice rays on odd-cell axes; the DDA and the reference keep them in the last cell).
template <typename Tree>
bool parallelStaysLeft(const Tree& tree, int axis, int32_t p, float origin, float plane) {
  return origin < plane || p >= tree.cellCount(axis);
}

// Front to back, handing over leaves, or with brickCells > 0 also whole important nodes of
// at most that many cells (a sampler then marches through them without a tree step per
// cell): visit(box, tEnter, tExit) returns true to stop.
template <typename Tree, typename Visit>
void traverseFrontToBackNodes(const Tree& tree, const float* const planes[3], const Vec3f& o, const Vec3f& d,
                              float tEnter, float tExit, const typename Tree::Query& q, int64_t brickCells,
                              Visit&& visit) {
  using Node = typename Tree::Node;
  struct Entry {
    Node node;
    float n, f;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  float inv[3];
  for (int a = 0; a < 3; ++a) inv[a] = d[a] != 0.0f ? 1.0f / d[a] : 0.0f;
  Node node = tree.rootNode();
  float n = tEnter, f = tExit;
  if (!(n <= f)) return;
  for (;;) {
    while (tree.important(node, q)) {
      if (tree.isLeaf(node) || node.box.volume() <= brickCells) {
        if (tree.realCell(node) && visit(node.box, n, f)) return;
        break;
      }
      const int axis = longestAxis(node.box);
      const int32_t p = tree.split(node, axis);
      const float plane = planes[axis][p];
      Node l, r;
      tree.children(node, axis, p, l, r);
      tree.prefetch(l);
      tree.prefetch(r);
      if (d[axis] == 0.0f) {  // parallel to the plane: stays on the side of its origin
        node = parallelStaysLeft(tree, axis, p, o[axis], plane) ? l : r;
        continue;
      }
      const float t = (plane - o[axis]) * inv[axis];
      const bool positive = d[axis] > 0.0f;
      const Node& nearChild = positive ? l : r;
      const Node& farChild = positive ? r : l;
      if (t < n) {
        node = farChild;
      } else if (t > f) {
        node = nearChild;
      } else {
        stack[sp++] = Entry{farChild, t, f};
        node = nearChild;
        f = t;
      }
    }
    if (sp == 0) return;
    const Entry& e = stack[--sp];
    node = e.node;
    n = e.n;
    f = e.f;
  }
}

template <typename Tree, typename Visit>
void traverseFrontToBack(const Tree& tree, const float* const planes[3], const Vec3f& o,
                         const Vec3f& d, float tEnter, float tExit, const typename Tree::Query& q,
                         Visit&& visit) {
  traverseFrontToBackNodes(tree, planes, o, d, tEnter, tExit, q, 0, [&](const IBox& box, float n, float f) {
    return visit(LeafSpan{box.lo[0], box.lo[1], box.lo[2], n, f});
  });
}

// maxOf(node) is the node's (conservative) maximum, in the query's key space.
template <typename Tree, typename MaxOf, typename Visit>
void traverseMaxFirst(const Tree& tree, const float* const planes[3], const Vec3f& o, const Vec3f& d,
                      float tEnter, float tExit, const typename Tree::Query& q, MaxOf&& maxOf,
                      Visit&& visit) {
  using Node = typename Tree::Node;
  struct Entry {
    Node node;
    float n, f;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  float inv[3];
  for (int a = 0; a < 3; ++a) inv[a] = d[a] != 0.0f ? 1.0f / d[a] : 0.0f;
  Node node = tree.rootNode();
  float n = tEnter, f = tExit;
  if (!(n <= f)) return;
  for (;;) {
    while (tree.important(node, q)) {
      if (tree.isLeaf(node)) {
        if (tree.realCell(node) && visit(LeafSpan{node.box.lo[0], node.box.lo[1], node.box.lo[2], n, f})) return;
        break;
      }
      const int axis = longestAxis(node.box);
      const int32_t p = tree.split(node, axis);
      const float plane = planes[axis][p];
      Node l, r;
      tree.children(node, axis, p, l, r);
      if (d[axis] == 0.0f) {
        node = parallelStaysLeft(tree, axis, p, o[axis], plane) ? l : r;
        continue;
      }
      const float t = (plane - o[axis]) * inv[axis];
      const bool positive = d[axis] > 0.0f;
      const Node& nearChild = positive ? l : r;
      const Node& farChild = positive ? r : l;
      if (t < n) {
        node = farChild;
      } else if (t > f) {
        node = nearChild;
      } else if (maxOf(farChild) > maxOf(nearChild)) {  // far first: stack the near part
        stack[sp++] = Entry{nearChild, n, t};
        node = farChild;
        n = t;
      } else {
        stack[sp++] = Entry{farChild, t, f};
        node = nearChild;
        f = t;
      }
    }
    if (sp == 0) return;
    const Entry& e = stack[--sp];
    node = e.node;
    n = e.n;
    f = e.f;
  }
}

// True when all active lanes share the direction sign on every axis and no component is 0.
template <int W>
bool packetTraversable(const simd::Float<W> d[3], simd::Mask<W> active) {
  for (int a = 0; a < 3; ++a) {
    const simd::Mask<W> pos = d[a] > simd::Float<W>(0.0f), neg = d[a] < simd::Float<W>(0.0f);
    const uint32_t act = active.bits();
    if ((pos.bits() & act) != act && (neg.bits() & act) != act) return false;
  }
  return true;
}

// visit(const LeafSpan& cell, Float<W> n, Float<W> f, Mask<W> lanes) -> Mask<W> of lanes done.
template <int W, typename Tree, typename Visit>
void traversePacket(const Tree& tree, const float* const planes[3], const simd::Float<W> o[3],
                    const simd::Float<W> d[3], simd::Float<W> n, simd::Float<W> f, simd::Mask<W> active,
                    const typename Tree::Query& q, Visit&& visit) {
  using F = simd::Float<W>;
  using M = simd::Mask<W>;
  using Node = typename Tree::Node;
  struct Entry {
    Node node;
    F n, f;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  F inv[3];
  bool positive[3];
  const int first = __builtin_ctz(active.bits() | (1u << (W - 1)));
  for (int a = 0; a < 3; ++a) {
    inv[a] = F(1.0f) / d[a];
    positive[a] = d[a][first] > 0.0f;
  }
  M alive = active;
  Node node = tree.rootNode();
  for (;;) {
    for (;;) {
      const M m = alive & (n <= f);
      if (simd::none(m) || !tree.important(node, q)) break;
      if (tree.isLeaf(node)) {
        if (tree.realCell(node)) {
          const M done = visit(LeafSpan{node.box.lo[0], node.box.lo[1], node.box.lo[2], 0.0f, 0.0f}, n, f, m);
          alive = alive & !done;
          if (simd::none(alive)) return;
        }
        break;
      }
      const int axis = longestAxis(node.box);
      const int32_t p = tree.split(node, axis);
      Node l, r;
      tree.children(node, axis, p, l, r);
      tree.prefetch(l);
      tree.prefetch(r);
      const F t = (F(planes[axis][p]) - o[axis]) * inv[axis];
      const Node& nearChild = positive[axis] ? l : r;
      const Node& farChild = positive[axis] ? r : l;
      const bool toNear = simd::any(m & (t >= n));
      const bool toFar = simd::any(m & (t <= f));
      // The far child is written to the stack in any case and kept only when both
      // children are on the rays: one predictable branch instead of three ways.
      stack[sp] = Entry{farChild, simd::max(n, t), f};
      sp += int(toNear & toFar);
      if (toNear) {
        node = nearChild;
        f = simd::min(f, t);
      } else {
        node = farChild;
        n = simd::max(n, t);
      }
    }
    if (sp == 0) return;
    const Entry& e = stack[--sp];
    node = e.node;
    n = e.n;
    f = e.f;
  }
}

}  // namespace rs
