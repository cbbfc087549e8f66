// The implicit kd-tree variants over grids (thesis 3.9-3.13), each with the get / merge /
// isImportant of the thesis, built in parallel (3.18) and traversed by tree_traversal.h.
//
//   MinMaxTree    (3.11) complete median tree, (min, max) keys per inner node: 2x the field
//   MinMaxOptTree (3.12) even median tree; a node stores one child's min and one child's
//                 max, the lowest bit saying which child: 1x the field
//   MaxOptTree    (3.13) the same with max only: 0.5x the field (semi-iso above, MIP)
//   BitTree       (3.9)  boolean fields: the field as 1 bit per point plus 1 bit per node
//   BitmaskTree   (3.10) label fields: per node the OR of its labels' bits; the importance
//                 mask is chosen per frame. Labels map to bits modulo the mask width
//                 (8, 16 or 32 bits, the smallest that fits the labels); more than 32
//                 labels share bits, which only costs speed: leaves test the exact labels.
//
// Leaves are grid cells (8 corner values); leaf attributes are never stored: a leaf test
// reads the corners. Thread contract: built once, then immutable and shared.
//
// Traversal interface (used by tree_traversal.h), per tree type:
//   Node rootNode(); bool isLeaf(const Node&); int32_t split(const Node&, int axis);
//   void children(const Node&, int axis, int32_t p, Node& left, Node& right);
//   bool important(const Node&, const Query&); bool realCell(const Node&) (padding);
//   int32_t cellCount(int axis) (the grid's cells along axis, without padding);
#pragma once

#include <array>
#include <atomic>
#include <cstring>
#include <cstdint>
#include <memory>
#include <vector>

#include "accel/grid/implicit_tree.h"
#include "accel/grid/keys.h"
#include "math/simd/packet.h"
#include "data/volume.h"
#include "util/pod_buffer.h"

#include <limits>

namespace rs {

// Cells per axis of a volume.
std::array<int32_t, 3> cellDims(const Volume& volume);

// A key tree as it is stored in a file (accel/tree_store.h): its cell counts (and the padded
// ones of the even trees) and its keys; the view is what a tree hands out to be written.
template <typename Key>
struct StoredTree {
  std::array<int32_t, 3> cells, padded;
  PodBuffer<Key> keys;
};
template <typename Key>
struct StoredTreeView {
  std::array<int32_t, 3> cells, padded;
  const Key* keys;
  size_t count;
};

// How the key trees are built; every setting gives the same bytes (tests compare them).
struct TreeBuildOptions {
  // Subtrees of at most this many cells are built by a flat program per box shape (the
  // recursion's merges in post-order over a scratch array of the box's cells) instead of
  // recursive calls; 0 recurses down to single cells (thesis Alg. 3 / 7 as written).
  int64_t programCells = 512;
  // When set, the cells of each finished region (up to 256 K cells) are added here while the
  // build runs, from any of its threads: a session reports the fraction (net/session.cpp).
  std::atomic<uint64_t>* doneCells = nullptr;
};

template <typename T>
class MinMaxTree {
 public:
  using Key = typename KeyTraits<T>::Key;
  using Query = KeyQuery;
  struct Node {
    IBox box;
    int64_t pos;
    Key lo, hi;  // the node's key range (leaves: unknown, the full range)
  };

  MinMaxTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options = {});
  // From its stored form (accel/tree_store.h).
  explicit MinMaxTree(StoredTree<Key> s) : cells_(s.cells), attr_(std::move(s.keys)) {}
  StoredTreeView<Key> stored() const { return {cells_, cells_, attr_.data(), attr_.size()}; }
  Node rootNode() const;
  bool isLeaf(const Node& n) const { return n.box.volume() == 1; }
  int32_t split(const Node& n, int axis) const { return medianSplit(n.box, axis); }
  void children(const Node& n, int axis, int32_t p, Node& l, Node& r) const;
  bool important(const Node& n, const Query& q) const { return q.matches(n.lo, n.hi); }
  bool realCell(const Node&) const { return true; }
  int32_t cellCount(int axis) const { return cells_[size_t(axis)]; }
  void prefetch(const Node& n) const { __builtin_prefetch(attr_.data() + 2 * n.pos); }
  uint64_t bytes() const { return uint64_t(attr_.size()) * sizeof(Key); }
  const Key* keys() const { return attr_.data(); }
  static constexpr const char* kName = "minmax";
  static constexpr int kMaxSlack = 0;  // maxima are exact

 private:
  std::array<int32_t, 3> cells_;
  PodBuffer<Key> attr_;  // pairs (min, max) per inner node
};

template <typename T>
class MinMaxOptTree {
 public:
  using Key = typename KeyTraits<T>::Key;
  using Query = KeyQuery;
  struct Node {
    IBox box;
    int64_t pos;
    Key lo, hi;  // conservative (discretized) range, known before the node is entered
  };

  MinMaxOptTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options = {});
  // From its stored form (accel/tree_store.h).
  explicit MinMaxOptTree(StoredTree<Key> s) : cells_(s.cells), padded_(s.padded), slots_(std::move(s.keys)) {}
  StoredTreeView<Key> stored() const { return {cells_, padded_, slots_.data(), slots_.size()}; }
  Node rootNode() const;
  bool isLeaf(const Node& n) const { return n.box.volume() == 1; }
  int32_t split(const Node& n, int axis) const { return evenSplit(n.box, axis); }
  void children(const Node& n, int axis, int32_t p, Node& l, Node& r) const;
  bool important(const Node& n, const Query& q) const { return q.matches(n.lo, n.hi); }
  bool realCell(const Node& n) const {
    return n.box.lo[0] < cells_[0] && n.box.lo[1] < cells_[1] && n.box.lo[2] < cells_[2];
  }
  int32_t cellCount(int axis) const { return cells_[size_t(axis)]; }
  // The slots a node's children are read from (used one step later).
  void prefetch(const Node& n) const { __builtin_prefetch(slots_.data() + n.pos); }
  uint64_t bytes() const { return uint64_t(slots_.size()) * sizeof(Key); }
  const Key* keys() const { return slots_.data(); }
  static constexpr const char* kName = "minmax-opt";
  static constexpr int kMaxSlack = 1;  // maxima rounded up by up to one key step (3.12)

 private:
  std::array<int32_t, 3> cells_, padded_;
  PodBuffer<Key> slots_;
};

template <typename T>
class MaxOptTree {
 public:
  using Key = typename KeyTraits<T>::Key;
  using Query = KeyQuery;
  struct Node {
    IBox box;
    int64_t pos;
    Key hi;
  };

  MaxOptTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options = {});
  // From its stored form (accel/tree_store.h).
  explicit MaxOptTree(StoredTree<Key> s) : cells_(s.cells), padded_(s.padded), slots_(std::move(s.keys)) {}
  StoredTreeView<Key> stored() const { return {cells_, padded_, slots_.data(), slots_.size()}; }
  Node rootNode() const;
  bool isLeaf(const Node& n) const { return n.box.volume() == 1; }
  int32_t split(const Node& n, int axis) const { return evenSplit(n.box, axis); }
  void children(const Node& n, int axis, int32_t p, Node& l, Node& r) const;
  bool important(const Node& n, const Query& q) const { return q.matches(0, n.hi); }
  bool realCell(const Node& n) const {
    return n.box.lo[0] < cells_[0] && n.box.lo[1] < cells_[1] && n.box.lo[2] < cells_[2];
  }
  int32_t cellCount(int axis) const { return cells_[size_t(axis)]; }
  void prefetch(const Node& n) const { __builtin_prefetch(slots_.data() + n.pos); }
  uint64_t bytes() const { return uint64_t(slots_.size()) * sizeof(Key); }
  const Key* keys() const { return slots_.data(); }
  static constexpr const char* kName = "max-opt";
  static constexpr int kMaxSlack = 1;
  // The max of a node's children, for the MIP priority order (Alg. 11).
  static Key maxOf(const Node& n) { return n.hi; }

 private:
  std::array<int32_t, 3> cells_, padded_;
  PodBuffer<Key> slots_;
};

// Packed bits, 64 per word.
class BitArray {
 public:
  BitArray() = default;
  explicit BitArray(uint64_t n) : words_((n + 63) / 64, 0) {}
  bool get(uint64_t i) const { return (words_[i >> 6] >> (i & 63)) & 1u; }
  void set(uint64_t i) { words_[i >> 6] |= uint64_t(1) << (i & 63); }
  uint64_t bytes() const { return words_.size() * 8; }
  std::vector<uint64_t>& words() { return words_; }

 private:
  std::vector<uint64_t> words_;
};

// What the bit of a BitTree node means (decided when the tree is built).
enum class BitQuery {
  kSurface,  // the boolean field changes inside (iso surfacing at 0.5)
  kAnyOne,   // some point is 1 (semi iso above)
  kAnyZero,  // some point is 0 (semi iso below)
};

class BitTree {
 public:
  using Query = bool;  // unused: the meaning is fixed at build time
  struct Node {
    IBox box;
    int64_t pos;
    bool on;  // leaves: true (tested exactly)
  };

  // The field must hold only two values (0 and one other); throws rs::Error otherwise.
  BitTree(const Volume& volume, const FieldData& field, BitQuery meaning);
  Node rootNode() const;
  bool isLeaf(const Node& n) const { return n.box.volume() == 1; }
  int32_t split(const Node& n, int axis) const { return medianSplit(n.box, axis); }
  void children(const Node& n, int axis, int32_t p, Node& l, Node& r) const;
  bool important(const Node& n, const Query&) const { return n.on; }
  bool realCell(const Node&) const { return true; }
  int32_t cellCount(int axis) const { return cells_[size_t(axis)]; }
  void prefetch(const Node&) const {}
  // The boolean field itself, 1 bit per grid point (x fastest).
  bool point(int64_t i, int64_t j, int64_t k) const { return field_.get(uint64_t((k * dims_[1] + j) * dims_[0] + i)); }
  uint64_t bytes() const { return nodes_.bytes() + field_.bytes(); }
  uint64_t fieldBytes() const { return field_.bytes(); }
  double onValue() const { return onValue_; }
  static constexpr const char* kName = "bit";

 private:
  std::array<int32_t, 3> cells_;
  std::array<int64_t, 3> dims_;
  BitArray nodes_, field_;
  double onValue_ = 1.0;
};

// Label selection for a BitmaskTree: the node mask bits of the selected labels, and an
// exact per-label table for leaves.
struct LabelSelection {
  uint64_t mask = 0;
  std::vector<uint8_t> selected;  // indexed by label key (size 256 or 65536)
};

template <typename T>
class BitmaskTree {
 public:
  static_assert(!std::is_floating_point_v<T>, "labels are integers");
  using Key = typename KeyTraits<T>::Key;
  using Query = LabelSelection;
  struct Node {
    IBox box;
    int64_t pos;
    uint64_t mask;
  };

  BitmaskTree(const Volume& volume, const FieldData& field);
  Node rootNode() const;
  bool isLeaf(const Node& n) const { return n.box.volume() == 1; }
  int32_t split(const Node& n, int axis) const { return medianSplit(n.box, axis); }
  void children(const Node& n, int axis, int32_t p, Node& l, Node& r) const;
  bool important(const Node& n, const Query& q) const { return (n.mask & q.mask) != 0; }
  bool realCell(const Node&) const { return true; }
  int32_t cellCount(int axis) const { return cells_[size_t(axis)]; }
  void prefetch(const Node& n) const { __builtin_prefetch(attr_.data() + n.pos * maskBytes_); }
  uint64_t bytes() const { return uint64_t(attr_.size()); }
  int maskBits() const { return maskBytes_ * 8; }
  uint64_t bitOf(Key label) const {
    return uint64_t(1) << (uint64_t(label - minKey_) % uint64_t(maskBytes_ * 8));
  }
  // The selection for a set of labels (in data units).
  LabelSelection select(const std::vector<int64_t>& labels) const;
  static constexpr const char* kName = "bitmask";

 private:
  uint64_t maskAt(int64_t pos) const {
    uint64_t m = 0;
    std::memcpy(&m, attr_.data() + pos * maskBytes_, size_t(maskBytes_));
    return m;
  }
  std::array<int32_t, 3> cells_;
  Key minKey_ = 0;  // smallest label: bit 0
  int maskBytes_ = 8;
  std::vector<uint8_t> attr_;  // maskBytes_ bytes per inner node (little endian)
};

// ---- inline traversal accessors (called per traversal step) --------------------------

template <typename T>
RS_INLINE typename MinMaxTree<T>::Node MinMaxTree<T>::rootNode() const {
  const IBox root = rootBox(cells_.data());
  if (root.volume() == 1) return {root, 0, 0, std::numeric_limits<Key>::max()};
  return {root, 0, attr_[0], attr_[1]};
}

template <typename T>
RS_INLINE void MinMaxTree<T>::children(const Node& n, int axis, int32_t p, Node& l, Node& r) const {
  splitBox(n.box, axis, p, l.box, r.box);
  l.pos = n.pos + 1;
  r.pos = n.pos + l.box.volume();
  for (Node* c : {&l, &r}) {
    if (c->box.volume() == 1) {
      c->lo = 0;
      c->hi = std::numeric_limits<Key>::max();
    } else {
      c->lo = attr_[size_t(c->pos) * 2];
      c->hi = attr_[size_t(c->pos) * 2 + 1];
    }
  }
}

template <typename T>
RS_INLINE typename MinMaxOptTree<T>::Node MinMaxOptTree<T>::rootNode() const {
  return {rootBox(padded_.data()), 2, slots_[0], slots_[1]};
}

template <typename T>
RS_INLINE void MinMaxOptTree<T>::children(const Node& n, int axis, int32_t p, Node& l, Node& r) const {
  splitBox(n.box, axis, p, l.box, r.box);
  l.pos = n.pos + 2;
  r.pos = n.pos + l.box.volume();
  l.lo = r.lo = n.lo;
  l.hi = r.hi = n.hi;
  if (n.box.volume() > 2) {
    const Key s0 = slots_[size_t(n.pos)], s1 = slots_[size_t(n.pos) + 1];
    if (s0 & 1) l.lo = floorEven(s0);
    else r.lo = s0;
    if (s1 & 1) l.hi = s1;
    else r.hi = Key(s1 + 1);
  }
}

template <typename T>
RS_INLINE typename MaxOptTree<T>::Node MaxOptTree<T>::rootNode() const {
  return {rootBox(padded_.data()), 1, slots_[0]};
}

template <typename T>
RS_INLINE void MaxOptTree<T>::children(const Node& n, int axis, int32_t p, Node& l, Node& r) const {
  splitBox(n.box, axis, p, l.box, r.box);
  l.pos = n.pos + 1;
  r.pos = n.pos + l.box.volume() / 2;
  l.hi = r.hi = n.hi;
  if (n.box.volume() > 2) {
    const Key s = slots_[size_t(n.pos)];
    if (s & 1) l.hi = s;
    else r.hi = Key(s + 1);
  }
}

RS_INLINE BitTree::Node BitTree::rootNode() const {
  const IBox root = rootBox(cells_.data());
  return {root, 0, root.volume() == 1 ? true : nodes_.get(0)};
}

RS_INLINE void BitTree::children(const Node& n, int axis, int32_t p, Node& l, Node& r) const {
  splitBox(n.box, axis, p, l.box, r.box);
  l.pos = n.pos + 1;
  r.pos = n.pos + l.box.volume();
  l.on = l.box.volume() == 1 ? true : nodes_.get(uint64_t(l.pos));
  r.on = r.box.volume() == 1 ? true : nodes_.get(uint64_t(r.pos));
}

template <typename T>
RS_INLINE typename BitmaskTree<T>::Node BitmaskTree<T>::rootNode() const {
  const IBox root = rootBox(cells_.data());
  return {root, 0, root.volume() == 1 ? ~uint64_t(0) : maskAt(0)};
}

template <typename T>
RS_INLINE void BitmaskTree<T>::children(const Node& n, int axis, int32_t p, Node& l, Node& r) const {
  splitBox(n.box, axis, p, l.box, r.box);
  l.pos = n.pos + 1;
  r.pos = n.pos + l.box.volume();
  l.mask = l.box.volume() == 1 ? ~uint64_t(0) : maskAt(l.pos);
  r.mask = r.box.volume() == 1 ? ~uint64_t(0) : maskAt(r.pos);
}

}  // namespace rs
