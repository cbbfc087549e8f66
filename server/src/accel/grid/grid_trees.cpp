#include "accel/grid/grid_trees.h"

#include <algorithm>
#include <limits>
#include <map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "util/error.h"

namespace rs {
namespace {

// Subtrees with more cells than this are built in parallel (thesis 3.18: recursive
// construction spawns work, small subtrees are built by one core).
constexpr int64_t kParallelCells = int64_t(1) << 15;

// Subtrees of at most this many key bytes per cell pair get their own cell keys, computed
// by the thread that builds them right before it does (the keys stay in its L2 cache; no
// grid-sized key arrays: 2 key bytes per cell less at the peak).
template <typename Key>
constexpr int64_t regionCells() {
  return std::max<int64_t>(int64_t(256) << 10 >> (sizeof(Key) > 1 ? (sizeof(Key) == 2 ? 1 : 2) : 0), 4096);
}

template <typename L, typename R>
void maybeParallel(int64_t volume, L&& left, R&& right) {
  if (volume > kParallelCells) {
    tbb::parallel_invoke(left, right);
  } else {
    left();
    right();
  }
}

template <typename Key>
struct KeyRange {
  Key lo, hi;
};

// Per-cell key ranges (the min and max over each cell's 8 corners), x fastest, computed by
// a separable pass: the four points of each cell face in a slice, then the two slices of a
// cell layer. Plain loops over keys that the compiler vectorizes; the trees then read one
// key per leaf. Cells with a non-finite corner (float fields) are empty: lo = max key,
// hi = 0. Both keys of a cell are stored side by side (one cache line holds both for the
// tree builds' reads), or the max alone for max-only trees.
template <typename T>
struct CellKeys {
  using Key = typename KeyTraits<T>::Key;
  static constexpr Key kMaxKey = std::numeric_limits<Key>::max();
  PodBuffer<KeyRange<Key>> both;  // wantLo (and wantHi)
  PodBuffer<Key> hiOnly;          // wantHi alone
  int64_t cx = 0, cy = 0, cz = 0;  // the grid's cells
  int64_t ox = 0, oy = 0, oz = 0, lx = 0, ly = 0, lz = 0;  // the cells held: [o, o + l)
  Key loAt(size_t c) const { return both[c].lo; }
  Key hiAt(size_t c) const { return both.size() ? both[c].hi : hiOnly[c]; }

  // The keys of the grid's cells inside region (all cells when null). A region is computed
  // by the calling thread (the tree builds hand each thread its own regions).
  CellKeys(const Volume& v, const FieldData& f, bool wantLo, bool wantHi, const IBox* region = nullptr) {
    const int64_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
    cx = nx - 1;
    cy = ny - 1;
    cz = nz - 1;
    const int64_t c[3] = {cx, cy, cz};
    int64_t o[3] = {0, 0, 0}, l[3] = {cx, cy, cz};
    if (region)
      for (int a = 0; a < 3; ++a) {
        o[a] = std::min<int64_t>(region->lo[a], c[a]);
        l[a] = std::clamp<int64_t>(region->hi[a], o[a], c[a]) - o[a];
      }
    ox = o[0], oy = o[1], oz = o[2], lx = l[0], ly = l[1], lz = l[2];
    const int64_t sliceCells = lx * ly;
    wantHi = wantHi || wantLo;
    if (!wantHi || sliceCells * lz == 0) return;
    if (wantLo) both = PodBuffer<KeyRange<Key>>(size_t(sliceCells * lz));
    else hiOnly = PodBuffer<Key>(size_t(sliceCells * lz));
    const T* data = f.as<T>() + oy * nx + ox;  // the region's first point in every slice
    const int64_t points = lx + 1;             // per row
    const bool poison = std::is_floating_point_v<T> && f.range().nonFinite > 0;
    const auto body = [&](const tbb::blocked_range<int64_t>& range) {
      std::vector<Key> keys(static_cast<size_t>(points)), keysNext(static_cast<size_t>(points));
      std::vector<Key> keysHi(poison ? keys.size() : 0), keysHiNext(keysHi.size());
      std::vector<Key> aLo(size_t(wantLo ? sliceCells : 0)), aHi(static_cast<size_t>(sliceCells));
      std::vector<Key> bLo(aLo.size()), bHi(aHi.size());
      // Keys of a row of points; non-finite floats become 0 for min and max key for max
      // (both flagged below), decided per value so the loop has no other branch.
      // Loop bounds are copied into locals first: the stores go through Key pointers (char
      // for uint8), which may alias any variable whose address escaped, so the compiler would
      // reload such a bound every iteration and not vectorize.
      const auto rowKeys = [&](const T* row, Key* out, bool forMin) {
        const int64_t n = points;
        for (int64_t i = 0; i < n; ++i) {
          Key k = KeyTraits<T>::key(row[i]);
          if constexpr (std::is_floating_point_v<T>)
            if (poison && !std::isfinite(row[i])) k = forMin ? Key(0) : kMaxKey;
          out[i] = k;
        }
      };
      // One pass over the points for min and max; float fields with non-finite values key
      // their points twice (min and max keys differ there).
      const auto slice = [&](int64_t k, Key* sLo, Key* sHi) {
        const T* p = data + k * nx * ny;
        const bool split = poison;
        rowKeys(p, keys.data(), true);
        if (split) rowKeys(p, keysHi.data(), false);
        const int64_t rows = ly, n = lx;
        for (int64_t j = 0; j < rows; ++j) {
          rowKeys(p + (j + 1) * nx, keysNext.data(), true);
          if (split) rowKeys(p + (j + 1) * nx, keysHiNext.data(), false);
          const Key* __restrict l0 = keys.data();
          const Key* __restrict l1 = keysNext.data();
          const Key* __restrict h0 = split ? keysHi.data() : l0;
          const Key* __restrict h1 = split ? keysHiNext.data() : l1;
          Key* __restrict oHi = sHi + j * n;
          if (sLo) {
            Key* __restrict oLo = sLo + j * n;
            for (int64_t i = 0; i < n; ++i) {
              oLo[i] = std::min(std::min(l0[i], l0[i + 1]), std::min(l1[i], l1[i + 1]));
              oHi[i] = std::max(std::max(h0[i], h0[i + 1]), std::max(h1[i], h1[i + 1]));
            }
          } else {
            for (int64_t i = 0; i < n; ++i) oHi[i] = std::max(std::max(h0[i], h0[i + 1]), std::max(h1[i], h1[i + 1]));
          }
          std::swap(keys, keysNext);
          std::swap(keysHi, keysHiNext);
        }
      };
      slice(range.begin(), wantLo ? aLo.data() : nullptr, aHi.data());
      for (int64_t k = range.begin(); k < range.end(); ++k) {
        slice(k + 1, wantLo ? bLo.data() : nullptr, bHi.data());
        const int64_t n = sliceCells;
        const size_t base = size_t((k - oz) * n);
        if (wantLo) {
          KeyRange<Key>* __restrict o = both.data() + base;
          const Key* __restrict a = aLo.data();
          const Key* __restrict b = bLo.data();
          const Key* __restrict c = aHi.data();
          const Key* __restrict e = bHi.data();
          for (int64_t i = 0; i < n; ++i) o[i] = KeyRange<Key>{std::min(a[i], b[i]), std::max(c[i], e[i])};
        } else {
          Key* __restrict o = hiOnly.data() + base;
          const Key* __restrict a = aHi.data();
          const Key* __restrict b = bHi.data();
          for (int64_t i = 0; i < n; ++i) o[i] = std::max(a[i], b[i]);
        }
        std::swap(aLo, bLo);
        std::swap(aHi, bHi);
      }
    };
    if (region) body(tbb::blocked_range<int64_t>(oz, oz + lz));
    else tbb::parallel_for(tbb::blocked_range<int64_t>(0, cz, 4), body);
    if (poison) {  // flagged cells (a non-finite corner) become empty
      const size_t n = size_t(sliceCells * lz);
      for (size_t i = 0; i < n; ++i) {
        if (wantLo) {
          if (both[i].lo == 0 || both[i].hi == kMaxKey) both[i] = KeyRange<Key>{kMaxKey, 0};
        } else if (hiOnly[i] == kMaxKey) {
          hiOnly[i] = 0;
        }
      }
    }
  }

  size_t index(int32_t i, int32_t j, int32_t k) const { return size_t(((k - oz) * ly + (j - oy)) * lx + (i - ox)); }
  bool real(const IBox& c) const { return c.lo[0] < cx && c.lo[1] < cy && c.lo[2] < cz; }

  // The two cells of a box of volume 2 (a pair, the bottom of the optimized trees):
  // their keys, or fallback for padding cells.
  template <bool kHi>
  RS_INLINE void pairKeys(const IBox& b, Key fallback, Key& first, Key& second) const {
    const int axis = b.extent(0) == 2 ? 0 : (b.extent(1) == 2 ? 1 : 2);
    const auto key = [&](size_t c) { return kHi ? hiAt(c) : loAt(c); };
    const int32_t i = b.lo[0], j = b.lo[1], k = b.lo[2];
    const bool inside = i < cx && j < cy && k < cz;
    const size_t at = inside ? index(i, j, k) : 0;
    first = inside ? key(at) : fallback;
    const int32_t c2[3] = {i + (axis == 0), j + (axis == 1), k + (axis == 2)};
    const bool inside2 = c2[0] < cx && c2[1] < cy && c2[2] < cz;
    const int64_t stride = axis == 0 ? 1 : (axis == 1 ? lx : lx * ly);
    second = inside2 ? key(at + size_t(stride)) : fallback;
  }
};

// ---- Subtree programs ------------------------------------------------------------------
// Below TreeBuildOptions::programCells a subtree is built without recursion. A box's
// splits depend on its extents only (median: lo + floor(extent / 2); even median: the
// boxes it splits start at even coordinates, so the rounding is relative too), so one
// program per box shape serves every box of that shape.
//
// The program lays the subtree out as a complete binary tree by depth: level l has 2^l
// entries, entry k's children are entries 2k and 2k + 1 of level l + 1. Cells sit on the
// deepest level (a cell higher up takes the leftmost entry below it); empty entries hold
// the merge's neutral value. An entry of a real node merges its children; any other entry
// passes its left child up unchanged. Each level is then one loop over contiguous arrays
// that the compiler vectorizes, and the nodes' stored values are scattered to their slots
// (positions relative to the subtree's) at the end.
enum class SplitRule { kMedian, kEvenMinMax, kEvenMax };

struct Program {
  struct Store {
    int32_t entry;  // in the concatenated levels
    int32_t slot;   // position relative to the subtree's
  };
  int32_t cells = 0, depth = 0;
  std::vector<int32_t> cellEntry;  // per cell of the box (x fastest): its entry on the deepest level
  std::vector<uint8_t> real;       // per entry of levels 0 .. depth - 1: 0xff merges, 0 passes up
  std::vector<Store> stores;       // the nodes that store, in the order the recursion stores them
  static size_t levelBase(int l) { return (size_t(1) << l) - 1; }  // level l starts here
  size_t entries() const { return levelBase(depth + 1); }
};

using Shape = std::array<int32_t, 3>;

Program makeProgram(const Shape& ext, SplitRule rule) {
  Program p;
  p.cells = ext[0] * ext[1] * ext[2];
  struct Leaf {
    int32_t cell, depth, k;
  };
  struct Node {
    int32_t depth, k, slot;  // slot -1: merges without storing (pairs)
  };
  std::vector<Leaf> leaves;
  std::vector<Node> nodes;
  const auto cell = [&](const IBox& b) { return (b.lo[2] * ext[1] + b.lo[1]) * ext[0] + b.lo[0]; };
  const auto gen = [&](auto&& self, const IBox& b, int32_t pos, int32_t depth, int32_t k) -> void {
    if (rule == SplitRule::kMedian) {
      if (b.vol == 1) {
        leaves.push_back({cell(b), depth, k});
        return;
      }
    } else if (b.vol <= 2) {  // a pair: merges its one or two cells, stores nothing
      nodes.push_back({depth, k, -1});
      const int axis = b.extent(0) == 2 ? 0 : (b.extent(1) == 2 ? 1 : 2);
      leaves.push_back({cell(b), depth + 1, 2 * k});
      if (b.vol == 2) {
        IBox second = b;
        second.lo[axis] += 1;
        leaves.push_back({cell(second), depth + 1, 2 * k + 1});
      }
      return;
    }
    nodes.push_back({depth, k, pos});
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, rule == SplitRule::kMedian ? medianSplit(b, axis) : evenSplit(b, axis), l, r);
    const int32_t lv = int32_t(l.vol);
    self(self, l, rule == SplitRule::kEvenMinMax ? pos + 2 : pos + 1, depth + 1, 2 * k);
    self(self, r, rule == SplitRule::kMedian || rule == SplitRule::kEvenMinMax ? pos + lv : pos + lv / 2, depth + 1,
         2 * k + 1);
  };
  gen(gen, rootBox(ext.data()), 0, 0, 0);
  for (const Leaf& l : leaves) p.depth = std::max(p.depth, l.depth);
  p.cellEntry.assign(size_t(p.cells), -1);
  for (const Leaf& l : leaves)
    p.cellEntry[size_t(l.cell)] = int32_t(Program::levelBase(p.depth)) + (l.k << (p.depth - l.depth));
  p.real.assign(Program::levelBase(p.depth), 0);
  for (const Node& n : nodes) {
    const int32_t entry = int32_t(Program::levelBase(n.depth)) + n.k;
    p.real[size_t(entry)] = 0xff;
    if (n.slot >= 0) p.stores.push_back({entry, n.slot});
  }
  return p;
}

// The programs for every shape the top of the tree reaches at or below `cutoff` cells
// (the recursion above it visits a few nodes per `cutoff` cells).
std::map<Shape, Program> collectPrograms(const IBox& root, SplitRule rule, int64_t cutoff) {
  std::map<Shape, Program> programs;
  if (cutoff <= 0) return programs;
  const auto visit = [&](auto&& self, const IBox& b) -> void {
    if (b.vol <= cutoff) {
      const Shape s{b.extent(0), b.extent(1), b.extent(2)};
      if (!programs.count(s)) programs.emplace(s, makeProgram(s, rule));
      return;
    }
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, rule == SplitRule::kMedian ? medianSplit(b, axis) : evenSplit(b, axis), l, r);
    self(self, l);
    self(self, r);
  };
  visit(visit, root);
  return programs;
}

// The merges of each key tree for its subtree programs (the recursion below uses the same).
// Stores go through restrict pointers: Key is a char type for uint8 fields and would
// otherwise alias every pointer and bound in the loops.
template <typename Key>
struct MinMaxMerge {  // MinMaxTree: exact (min, max) pairs at 2 * pos
  using V = KeyRange<Key>;
  static constexpr int kStride = 2;
  static V pad() { return V{std::numeric_limits<Key>::max(), 0}; }  // empty program entries
  static V cell(const KeyRange<Key>* both, const Key*, size_t c) { return both[c]; }
  static RS_INLINE V node(V L, V R, Key* __restrict at) {
    const V m{std::min(L.lo, R.lo), std::max(L.hi, R.hi)};
    at[0] = m.lo;
    at[1] = m.hi;
    return m;
  }
  // Program levels: the neutral empty entries make passing up the same as merging.
  static Key lo(V v) { return v.lo; }
  static Key hi(V v) { return v.hi; }
  static V make(Key l, Key h) { return V{l, h}; }
  static void level(const Key* __restrict lo1, const Key* __restrict hi1, const uint8_t* __restrict, Key* __restrict lo0,
                    Key* __restrict hi0, Key* __restrict, Key* __restrict, size_t n) {
    for (size_t k = 0; k < n; ++k) {
      lo0[k] = std::min(lo1[2 * k], lo1[2 * k + 1]);
      hi0[k] = std::max(hi1[2 * k], hi1[2 * k + 1]);
    }
  }
  static RS_INLINE void put(Key* __restrict at, const Key* lo, const Key* hi, const Key*, const Key*, int32_t e) {
    at[0] = lo[e];
    at[1] = hi[e];
  }
};

template <typename Key>
struct MinMaxOptMerge {  // MinMaxOptTree: Alg. 10
  using V = KeyRange<Key>;
  static constexpr int kStride = 1;
  static V pad() { return V{std::numeric_limits<Key>::max(), 0}; }  // padding cells are empty
  static V cell(const KeyRange<Key>* both, const Key*, size_t c) { return both[c]; }
  // The range a parent passes on: discretized conservatively (min down to even, max up to odd).
  static RS_INLINE V pair(V L, V R) {
    return V{floorEven(std::min(L.lo, R.lo)), Key(floorEven(std::max(L.hi, R.hi)) + 1)};
  }
  // The stored values flag their child in the lowest bit.
  static RS_INLINE void store(V L, V R, Key* __restrict at) {
    at[0] = L.lo < R.lo ? floorEven(R.lo) : Key(floorEven(L.lo) + 1);
    at[1] = L.hi > R.hi ? floorEven(R.hi) : Key(floorEven(L.hi) + 1);
  }
  static RS_INLINE V node(V L, V R, Key* __restrict at) {
    store(L, R, at);
    return pair(L, R);
  }
  static Key lo(V v) { return v.lo; }
  static Key hi(V v) { return v.hi; }
  static V make(Key l, Key h) { return V{l, h}; }
  static void level(const Key* __restrict lo1, const Key* __restrict hi1, const uint8_t* __restrict real,
                    Key* __restrict lo0, Key* __restrict hi0, Key* __restrict s0, Key* __restrict s1, size_t n) {
    for (size_t k = 0; k < n; ++k) {
      const Key Llo = lo1[2 * k], Rlo = lo1[2 * k + 1], Lhi = hi1[2 * k], Rhi = hi1[2 * k + 1];
      const Key mlo = floorEven(std::min(Llo, Rlo)), mhi = Key(floorEven(std::max(Lhi, Rhi)) + 1);
      lo0[k] = real[k] ? mlo : Llo;
      hi0[k] = real[k] ? mhi : Lhi;
      s0[k] = Llo < Rlo ? floorEven(Rlo) : Key(floorEven(Llo) + 1);
      s1[k] = Lhi > Rhi ? floorEven(Rhi) : Key(floorEven(Lhi) + 1);
    }
  }
  static RS_INLINE void put(Key* __restrict at, const Key*, const Key*, const Key* s0, const Key* s1, int32_t e) {
    at[0] = s0[e];
    at[1] = s1[e];
  }
};

template <typename Key>
struct MaxOptMerge {  // MaxOptTree: 3.13
  using V = Key;
  static constexpr int kStride = 1;
  static V pad() { return Key(0); }  // padding cells are empty
  static V cell(const KeyRange<Key>*, const Key* hi, size_t c) { return hi[c]; }
  static RS_INLINE V pair(V a, V b) { return Key(floorEven(std::max(a, b)) + 1); }
  static RS_INLINE void store(V L, V R, Key* __restrict at) { at[0] = L > R ? floorEven(R) : Key(floorEven(L) + 1); }
  static RS_INLINE V node(V L, V R, Key* __restrict at) {
    store(L, R, at);
    return pair(L, R);
  }
  static Key lo(V) { return Key(0); }
  static Key hi(V v) { return v; }
  static V make(Key, Key h) { return h; }
  static void level(const Key* __restrict, const Key* __restrict hi1, const uint8_t* __restrict real, Key* __restrict,
                    Key* __restrict hi0, Key* __restrict s0, Key* __restrict, size_t n) {
    for (size_t k = 0; k < n; ++k) {
      const Key L = hi1[2 * k], R = hi1[2 * k + 1];
      const Key m = Key(floorEven(std::max(L, R)) + 1);
      hi0[k] = real[k] ? m : L;
      s0[k] = L > R ? floorEven(R) : Key(floorEven(L) + 1);
    }
  }
  static RS_INLINE void put(Key* __restrict at, const Key*, const Key*, const Key* s0, const Key*, int32_t e) {
    at[0] = s0[e];
  }
};

// Runs a subtree's program: the box's cells onto the deepest level (padding and empty
// entries neutral), the levels bottom-up with Merge::level, then the stores; returns the
// subtree's value.
template <typename Merge, typename T>
RS_INLINE typename Merge::V runProgram(const Program& p, const CellKeys<T>& cells, const IBox& b, int64_t pos,
                                       typename KeyTraits<T>::Key* __restrict out) {
  using V = typename Merge::V;
  using Key = typename KeyTraits<T>::Key;
  // Per thread: the levels' values (lo, hi) and stored values (s0, s1), SoA.
  thread_local std::vector<Key> buffer;
  const size_t n = p.entries();
  if (buffer.size() < 4 * n) buffer.resize(4 * n);
  Key* __restrict lo = buffer.data();
  Key* __restrict hi = lo + n;
  Key* __restrict s0 = hi + n;
  Key* __restrict s1 = s0 + n;
  const V pad = Merge::pad();
  {
    const size_t base = Program::levelBase(p.depth), count = n - base;
    Key* __restrict l = lo + base;
    Key* __restrict h = hi + base;
    const Key padLo = Merge::lo(pad), padHi = Merge::hi(pad);
    for (size_t i = 0; i < count; ++i) l[i] = padLo, h[i] = padHi;
  }
  const KeyRange<Key>* __restrict both = cells.both.data();
  const Key* __restrict hiOnly = cells.hiOnly.data();
  const int32_t* __restrict entry = p.cellEntry.data();
  const int32_t ex = b.extent(0);
  const int32_t realX = int32_t(std::clamp<int64_t>(cells.cx - b.lo[0], 0, ex));
  const int64_t cy = cells.cy, cz = cells.cz;
  for (int32_t k = b.lo[2]; k < b.hi[2]; ++k)
    for (int32_t j = b.lo[1]; j < b.hi[1]; ++j, entry += ex) {
      if (j >= cy || k >= cz) continue;  // padding: neutral already
      const size_t base = cells.index(b.lo[0], j, k);
      for (int32_t i = 0; i < realX; ++i) {
        const V v = Merge::cell(both, hiOnly, base + size_t(i));
        lo[entry[i]] = Merge::lo(v);
        hi[entry[i]] = Merge::hi(v);
      }
    }
  for (int l = p.depth - 1; l >= 0; --l) {
    const size_t at = Program::levelBase(l), below = Program::levelBase(l + 1);
    Merge::level(lo + below, hi + below, p.real.data() + at, lo + at, hi + at, s0 + at, s1 + at, size_t(1) << l);
  }
  Key* __restrict base = out + Merge::kStride * pos;
  for (const Program::Store& st : p.stores) Merge::put(base + Merge::kStride * int64_t(st.slot), lo, hi, s0, s1, st.entry);
  return Merge::make(lo[0], hi[0]);
}

const Program& programFor(const std::map<Shape, Program>& programs, const IBox& b) {
  return programs.find(Shape{b.extent(0), b.extent(1), b.extent(2)})->second;
}

// The even trees above their regions: splits, child positions (minmax-opt: pos + 2 and
// pos + left volume; max-opt: pos + 1 and pos + left volume / 2), parallel halves, and
// region(box, pos) for every subtree of at most `cells` cells.
template <typename V, typename Region, typename Node>
V buildEvenTop(const IBox& b, int64_t pos, SplitRule rule, int64_t cells, Region&& region, Node&& node) {
  if (b.vol <= cells) return region(b, pos);
  const int axis = longestAxis(b);
  IBox l, r;
  splitBox(b, axis, evenSplit(b, axis), l, r);
  const int64_t lp = rule == SplitRule::kEvenMinMax ? pos + 2 : pos + 1;
  const int64_t rp = rule == SplitRule::kEvenMinMax ? pos + l.vol : pos + l.vol / 2;
  V L, R;
  maybeParallel(b.vol, [&] { L = buildEvenTop<V>(l, lp, rule, cells, region, node); },
                [&] { R = buildEvenTop<V>(r, rp, rule, cells, region, node); });
  return node(L, R, pos);
}

}  // namespace

std::array<int32_t, 3> cellDims(const Volume& v) {
  for (int a = 0; a < 3; ++a)
    if (v.dims[size_t(a)] - 1 > int64_t(std::numeric_limits<int32_t>::max() / 2))
      throw errorf("grid axis ", "xyz"[a], " is too long for the implicit kd-trees");
  return {int32_t(v.dims[0] - 1), int32_t(v.dims[1] - 1), int32_t(v.dims[2] - 1)};
}

// ---- MinMaxTree (thesis 3.11, Alg. 3 + 6) -------------------------------------------

template <typename T>
MinMaxTree<T>::MinMaxTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options)
    : cells_(cellDims(volume)) {
  const IBox root = rootBox(cells_.data());
  attr_ = PodBuffer<Key>(size_t(std::max<int64_t>(root.volume() - 1, 0)) * 2);
  using Range = KeyRange<Key>;
  using Merge = MinMaxMerge<Key>;
  const auto programs = collectPrograms(root, SplitRule::kMedian, options.programCells);
  Key* attr = attr_.data();
  // assign(pos, box) of Alg. 3 with get/merge of Alg. 6; small subtrees by their program,
  // the cells' keys per region.
  auto assign = [&](auto&& self, const IBox& b, int64_t pos, const CellKeys<T>* cells) -> Range {
    if (!cells && b.volume() <= regionCells<Key>()) {
      const CellKeys<T> region(volume, field, true, true, &b);
      const Range out = self(self, b, pos, &region);
      if (options.doneCells) options.doneCells->fetch_add(uint64_t(b.volume()), std::memory_order_relaxed);
      return out;
    }
    if (cells && b.volume() <= options.programCells)
      return runProgram<Merge>(programFor(programs, b), *cells, b, pos, attr);
    if (b.volume() == 1) return cells->both[cells->index(b.lo[0], b.lo[1], b.lo[2])];
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, medianSplit(b, axis), l, r);
    Range L, R;
    maybeParallel(b.volume(), [&] { L = self(self, l, pos + 1, cells); },
                  [&] { R = self(self, r, pos + l.volume(), cells); });
    return Merge::node(L, R, attr + 2 * pos);
  };
  assign(assign, root, 0, nullptr);
}



// ---- MinMaxOptTree (thesis 3.12, Alg. 7-10) -----------------------------------------

template <typename T>
MinMaxOptTree<T>::MinMaxOptTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options)
    : cells_(cellDims(volume)) {
  for (int a = 0; a < 3; ++a) padded_[size_t(a)] = roundUpEven(cells_[size_t(a)]);
  const IBox root = rootBox(padded_.data());
  slots_ = PodBuffer<Key>(size_t(root.volume()));
  constexpr Key kMaxKey = std::numeric_limits<Key>::max();
  using Range = KeyRange<Key>;
  using Merge = MinMaxOptMerge<Key>;
  struct Builder {
    const CellKeys<T>& cells;
    Key* slots;
    const std::map<Shape, Program>& programs;
    int64_t programCells;
    Range cell(const IBox& c) const {
      if (!cells.real(c)) return Merge::pad();
      return cells.both[cells.index(c.lo[0], c.lo[1], c.lo[2])];
    }
    static Range parentRange(const Range& L, const Range& R) { return Merge::pair(L, R); }
    RS_INLINE Range pair(const IBox& b) const {
      if (b.vol == 1) return parentRange(cell(b), cell(b));
      Key lo0, lo1, hi0, hi1;
      cells.template pairKeys<false>(b, kMaxKey, lo0, lo1);  // padding: empty
      cells.template pairKeys<true>(b, Key(0), hi0, hi1);
      return parentRange(Range{lo0, hi0}, Range{lo1, hi1});
    }
    RS_INLINE void store(int64_t pos, const Range& L, const Range& R) { Merge::store(L, R, slots + pos); }
    RS_INLINE Range quad(const IBox& b, int64_t pos) {
      const int axis = longestAxis(b);
      IBox l, r;
      splitBox(b, axis, evenSplit(b, axis), l, r);
      const Range L = pair(l), R = pair(r);
      store(pos, L, R);
      return parentRange(L, R);
    }
    Range build(const IBox& b, int64_t pos) {
      if (b.vol <= programCells) return runProgram<Merge>(programFor(programs, b), cells, b, pos, slots);
      if (b.vol <= 2) return pair(b);
      if (b.vol == 4) return quad(b, pos);
      const int axis = longestAxis(b);
      IBox l, r;
      splitBox(b, axis, evenSplit(b, axis), l, r);
      Range L, R;
      if (b.vol == 8) {  // two quads, without recursion
        L = quad(l, pos + 2);
        R = quad(r, pos + l.vol);
      } else if (b.vol > kParallelCells) {
        tbb::parallel_invoke([&] { L = build(l, pos + 2); }, [&] { R = build(r, pos + l.vol); });
      } else {
        L = build(l, pos + 2);
        R = build(r, pos + l.vol);
      }
      store(pos, L, R);
      return parentRange(L, R);
    }
  };
  const auto programs = collectPrograms(root, SplitRule::kEvenMinMax, options.programCells);
  Key* slots = slots_.data();
  const Range top = buildEvenTop<Range>(
      root, 2, SplitRule::kEvenMinMax, regionCells<Key>(),
      [&](const IBox& b, int64_t pos) {
        const CellKeys<T> cells(volume, field, true, true, &b);
        const Range out = Builder{cells, slots, programs, options.programCells}.build(b, pos);
        if (options.doneCells) options.doneCells->fetch_add(uint64_t(b.vol), std::memory_order_relaxed);
        return out;
      },
      [&](const Range& L, const Range& R, int64_t pos) { return Merge::node(L, R, slots + pos); });
  slots_[0] = top.lo;
  slots_[1] = top.hi;
}



// ---- MaxOptTree (thesis 3.13) -------------------------------------------------------

template <typename T>
MaxOptTree<T>::MaxOptTree(const Volume& volume, const FieldData& field, const TreeBuildOptions& options)
    : cells_(cellDims(volume)) {
  for (int a = 0; a < 3; ++a) padded_[size_t(a)] = roundUpEven(cells_[size_t(a)]);
  const IBox root = rootBox(padded_.data());
  slots_ = PodBuffer<Key>(size_t(root.volume() / 2));
  struct Builder {
    const CellKeys<T>& cells;
    Key* slots;
    const std::map<Shape, Program>& programs;
    int64_t programCells;
    Key cellMax(const IBox& c) const {
      return cells.real(c) ? cells.hiOnly[cells.index(c.lo[0], c.lo[1], c.lo[2])] : Key(0);  // padding: empty
    }
    // Max of a box of two cells (no slots).
    RS_INLINE Key pair(const IBox& b) const {
      if (b.vol == 1) return Key(floorEven(cellMax(b)) + 1);
      Key a, c;
      cells.template pairKeys<true>(b, Key(0), a, c);  // padding: empty
      return Key(floorEven(std::max(a, c)) + 1);
    }
    // A node of 4 cells: two pairs and one slot.
    RS_INLINE Key quad(const IBox& b, int64_t pos) {
      const int axis = longestAxis(b);
      IBox l, r;
      splitBox(b, axis, evenSplit(b, axis), l, r);
      const Key L = pair(l), R = pair(r);
      slots[pos] = L > R ? floorEven(R) : Key(floorEven(L) + 1);
      return Key(floorEven(std::max(L, R)) + 1);
    }
    Key build(const IBox& b, int64_t pos) {
      if (b.vol <= programCells)
        return runProgram<MaxOptMerge<Key>>(programFor(programs, b), cells, b, pos, slots);
      if (b.vol <= 2) return pair(b);
      if (b.vol == 4) return quad(b, pos);
      const int axis = longestAxis(b);
      IBox l, r;
      splitBox(b, axis, evenSplit(b, axis), l, r);
      Key L, R;
      if (b.vol == 8) {  // two quads, without recursion
        L = quad(l, pos + 1);
        R = quad(r, pos + l.vol / 2);
      } else if (b.vol > kParallelCells) {
        tbb::parallel_invoke([&] { L = build(l, pos + 1); }, [&] { R = build(r, pos + l.vol / 2); });
      } else {
        L = build(l, pos + 1);
        R = build(r, pos + l.vol / 2);
      }
      slots[pos] = L > R ? floorEven(R) : Key(floorEven(L) + 1);
      return Key(floorEven(std::max(L, R)) + 1);
    }
  };
  const auto programs = collectPrograms(root, SplitRule::kEvenMax, options.programCells);
  Key* slots = slots_.data();
  slots_[0] = buildEvenTop<Key>(
      root, 1, SplitRule::kEvenMax, regionCells<Key>(),
      [&](const IBox& b, int64_t pos) {
        const CellKeys<T> cells(volume, field, false, true, &b);
        const Key out = Builder{cells, slots, programs, options.programCells}.build(b, pos);
        if (options.doneCells) options.doneCells->fetch_add(uint64_t(b.vol), std::memory_order_relaxed);
        return out;
      },
      [&](Key L, Key R, int64_t pos) { return MaxOptMerge<Key>::node(L, R, slots + pos); });
}



// ---- BitTree (thesis 3.9, Alg. 5) ---------------------------------------------------

BitTree::BitTree(const Volume& volume, const FieldData& field, BitQuery meaning)
    : cells_(cellDims(volume)), dims_(volume.dims) {
  // The field must be boolean: at most two distinct values; "on" is the larger.
  const ValueRange& range = field.range();
  if (range.nonFinite) throw Error("the bit tree needs a boolean field; this one has non-finite values");
  onValue_ = range.max;
  const uint64_t n = field.count();
  field_ = BitArray(n);
  for (uint64_t i = 0; i < n; ++i) {
    const double v = field.valueAt(i);
    if (v == range.max && range.max != range.min) field_.set(i);
    else if (v != range.min)
      throw errorf("the bit tree needs a boolean field (two values); '", volume.source, "' has ",
                   range.min, ", ", range.max, " and ", v, " (use minmax, minmax-opt or max-opt)");
  }
  const IBox root = rootBox(cells_.data());
  nodes_ = BitArray(uint64_t(std::max<int64_t>(root.volume() - 1, 0)));
  // Words are written by one task each only when subtrees do not share words; building
  // sequentially keeps it simple (1 bit per node: this is fast).
  auto cellBit = [&](int64_t i, int64_t j, int64_t k) {
    int ones = 0;
    for (int c = 0; c < 8; ++c) ones += point(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
    switch (meaning) {
      case BitQuery::kSurface: return ones > 0 && ones < 8;
      case BitQuery::kAnyOne: return ones > 0;
      case BitQuery::kAnyZero: return ones < 8;
    }
    return true;
  };
  auto assign = [&](auto&& self, const IBox& b, int64_t pos) -> bool {
    if (b.volume() == 1) return cellBit(b.lo[0], b.lo[1], b.lo[2]);
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, medianSplit(b, axis), l, r);
    const bool L = self(self, l, pos + 1);
    const bool R = self(self, r, pos + l.volume());
    const bool on = L || R;  // merge: OR
    if (on) nodes_.set(uint64_t(pos));
    return on;
  };
  assign(assign, root, 0);
}



// ---- BitmaskTree (thesis 3.10) ------------------------------------------------------

template <typename T>
BitmaskTree<T>::BitmaskTree(const Volume& volume, const FieldData& field) : cells_(cellDims(volume)) {
  const ValueRange& range = field.range();
  const Key maxKey = KeyTraits<T>::key(T(range.max));
  minKey_ = KeyTraits<T>::key(T(range.min));
  const uint64_t span = uint64_t(maxKey - minKey_) + 1;  // labels in use
  // More than 32 labels share bits (label modulo 32): 64-bit masks would cost 8x a uint8
  // field for little pruning gained; leaves test the exact labels either way.
  maskBytes_ = span <= 8 ? 1 : span <= 16 ? 2 : 4;
  const IBox root = rootBox(cells_.data());
  attr_.resize(size_t(std::max<int64_t>(root.volume() - 1, 0)) * size_t(maskBytes_));
  const T* data = field.as<T>();
  const int64_t nx = volume.dims[0], nxy = volume.dims[0] * volume.dims[1];
  auto cellMask = [&](const IBox& c) {
    const T* p = data + c.lo[2] * nxy + c.lo[1] * nx + c.lo[0];
    const T v[8] = {p[0], p[1], p[nx], p[nx + 1], p[nxy], p[nxy + 1], p[nxy + nx], p[nxy + nx + 1]};
    uint64_t m = 0;
    for (T x : v) m |= bitOf(KeyTraits<T>::key(x));
    return m;
  };
  auto assign = [&](auto&& self, const IBox& b, int64_t pos) -> uint64_t {
    if (b.volume() == 1) return cellMask(b);
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, medianSplit(b, axis), l, r);
    uint64_t L = 0, R = 0;
    maybeParallel(b.volume(), [&] { L = self(self, l, pos + 1); },
                  [&] { R = self(self, r, pos + l.volume()); });
    const uint64_t m = L | R;  // merge: OR
    std::memcpy(attr_.data() + pos * maskBytes_, &m, size_t(maskBytes_));
    return m;
  };
  assign(assign, root, 0);
}



template <typename T>
LabelSelection BitmaskTree<T>::select(const std::vector<int64_t>& labels) const {
  LabelSelection s;
  s.selected.assign(size_t(std::numeric_limits<Key>::max()) + 1, 0);
  for (int64_t label : labels) {
    if (label < int64_t(std::numeric_limits<T>::lowest()) || label > int64_t(std::numeric_limits<T>::max()))
      continue;
    const Key k = KeyTraits<T>::key(T(label));
    s.selected[k] = 1;
    if (k >= minKey_) s.mask |= bitOf(k);
  }
  return s;
}

template class MinMaxTree<uint8_t>;
template class MinMaxTree<uint16_t>;
template class MinMaxTree<int16_t>;
template class MinMaxTree<float>;
template class MinMaxOptTree<uint8_t>;
template class MinMaxOptTree<uint16_t>;
template class MinMaxOptTree<int16_t>;
template class MinMaxOptTree<float>;
template class MaxOptTree<uint8_t>;
template class MaxOptTree<uint16_t>;
template class MaxOptTree<int16_t>;
template class MaxOptTree<float>;
template class BitmaskTree<uint8_t>;
template class BitmaskTree<uint16_t>;
template class BitmaskTree<int16_t>;

}  // namespace rs
