#include "accel/grid/grid_trees.h"

#include <algorithm>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "util/error.h"

namespace rs {
namespace {

// Subtrees with more cells than this are built in parallel (thesis 3.18: recursive
// construction spawns work, small subtrees are built by one core).
constexpr int64_t kParallelCells = int64_t(1) << 15;

template <typename L, typename R>
void maybeParallel(int64_t volume, L&& left, R&& right) {
  if (volume > kParallelCells) {
    tbb::parallel_invoke(left, right);
  } else {
    left();
    right();
  }
}

// Per-cell key ranges (the min and max over each cell's 8 corners), x fastest, computed by
// a separable pass: pairs along x, then y within a slice, then the two slices of a cell
// layer. Vectorizes and reads the field once; the trees then read one key per leaf.
// Cells with a non-finite corner (float fields) are empty: min = max key, max = 0.
template <typename T>
struct CellKeys {
  using Key = typename KeyTraits<T>::Key;
  static constexpr Key kMaxKey = std::numeric_limits<Key>::max();
  std::vector<Key> lo, hi;
  int64_t cx = 0, cy = 0, cz = 0;

  CellKeys(const Volume& v, const FieldData& f, bool wantLo, bool wantHi) {
    const int64_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
    cx = nx - 1;
    cy = ny - 1;
    cz = nz - 1;
    const int64_t sliceCells = cx * cy;
    if (wantLo) lo.resize(size_t(sliceCells * cz));
    if (wantHi) hi.resize(size_t(sliceCells * cz));
    const T* data = f.as<T>();
    const bool poison = std::is_floating_point_v<T> && f.range().nonFinite > 0;
    const auto keyOf = [poison](T x, bool forMin) -> Key {
      if constexpr (std::is_floating_point_v<T>) {
        if (poison && !std::isfinite(x)) return forMin ? Key(0) : kMaxKey;
      }
      return KeyTraits<T>::key(x);
    };
    // Reduces one point slice k to its (cx * cy) xy-ranges.
    const auto slice = [&](int64_t k, Key* sLo, Key* sHi) {
      const T* p = data + k * nx * ny;
      for (int64_t j = 0; j < cy; ++j) {
        const T* r0 = p + j * nx;
        const T* r1 = r0 + nx;
        Key* oLo = sLo ? sLo + j * cx : nullptr;
        Key* oHi = sHi ? sHi + j * cx : nullptr;
        for (int64_t i = 0; i < cx; ++i) {
          const Key a = keyOf(r0[i], true), b = keyOf(r0[i + 1], true), c = keyOf(r1[i], true),
                    d = keyOf(r1[i + 1], true);
          if (oLo) oLo[i] = std::min(std::min(a, b), std::min(c, d));
          if (oHi) {
            const Key e = keyOf(r0[i], false), g = keyOf(r0[i + 1], false), h = keyOf(r1[i], false),
                      m = keyOf(r1[i + 1], false);
            oHi[i] = std::max(std::max(e, g), std::max(h, m));
          }
        }
      }
    };
    // Cell layers in parallel chunks; each chunk carries its previous slice along.
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, cz, 8), [&](const tbb::blocked_range<int64_t>& range) {
      std::vector<Key> aLo(wantLo ? size_t(sliceCells) : 0), aHi(wantHi ? size_t(sliceCells) : 0);
      std::vector<Key> bLo(aLo.size()), bHi(aHi.size());
      slice(range.begin(), wantLo ? aLo.data() : nullptr, wantHi ? aHi.data() : nullptr);
      for (int64_t k = range.begin(); k < range.end(); ++k) {
        slice(k + 1, wantLo ? bLo.data() : nullptr, wantHi ? bHi.data() : nullptr);
        const size_t base = size_t(k * sliceCells);
        for (int64_t i = 0; i < sliceCells; ++i) {
          if (wantLo) {
            Key m = std::min(aLo[size_t(i)], bLo[size_t(i)]);
            if (poison && m == 0) m = kMaxKey;  // a non-finite corner: empty
            lo[base + size_t(i)] = m;
          }
          if (wantHi) {
            Key m = std::max(aHi[size_t(i)], bHi[size_t(i)]);
            if (poison && m == kMaxKey) m = 0;
            hi[base + size_t(i)] = m;
          }
        }
        std::swap(aLo, bLo);
        std::swap(aHi, bHi);
      }
    });
    if (poison && wantLo && wantHi)  // a cell empty in one array must be empty in both
      for (size_t i = 0; i < lo.size(); ++i)
        if (lo[i] == kMaxKey || hi[i] == 0) lo[i] = kMaxKey, hi[i] = 0;
  }

  size_t index(int32_t i, int32_t j, int32_t k) const { return size_t((int64_t(k) * cy + j) * cx + i); }
  bool real(const IBox& c) const { return c.lo[0] < cx && c.lo[1] < cy && c.lo[2] < cz; }
};

}  // namespace

std::array<int32_t, 3> cellDims(const Volume& v) {
  for (int a = 0; a < 3; ++a)
    if (v.dims[size_t(a)] - 1 > int64_t(std::numeric_limits<int32_t>::max() / 2))
      throw errorf("grid axis ", "xyz"[a], " is too long for the implicit kd-trees");
  return {int32_t(v.dims[0] - 1), int32_t(v.dims[1] - 1), int32_t(v.dims[2] - 1)};
}

// ---- MinMaxTree (thesis 3.11, Alg. 3 + 6) -------------------------------------------

template <typename T>
MinMaxTree<T>::MinMaxTree(const Volume& volume, const FieldData& field) : cells_(cellDims(volume)) {
  const IBox root = rootBox(cells_.data());
  attr_.resize(size_t(std::max<int64_t>(root.volume() - 1, 0)) * 2);
  const CellKeys<T> cells(volume, field, true, true);
  struct Range {
    Key lo, hi;
  };
  // assign(pos, box) of Alg. 3 with get/merge of Alg. 6.
  auto assign = [&](auto&& self, const IBox& b, int64_t pos) -> Range {
    if (b.volume() == 1) {
      const size_t c = cells.index(b.lo[0], b.lo[1], b.lo[2]);
      return Range{cells.lo[c], cells.hi[c]};
    }
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, medianSplit(b, axis), l, r);
    Range L, R;
    maybeParallel(b.volume(), [&] { L = self(self, l, pos + 1); },
                  [&] { R = self(self, r, pos + l.volume()); });
    const Range m{std::min(L.lo, R.lo), std::max(L.hi, R.hi)};
    attr_[size_t(pos) * 2] = m.lo;
    attr_[size_t(pos) * 2 + 1] = m.hi;
    return m;
  };
  assign(assign, root, 0);
}



// ---- MinMaxOptTree (thesis 3.12, Alg. 7-10) -----------------------------------------

template <typename T>
MinMaxOptTree<T>::MinMaxOptTree(const Volume& volume, const FieldData& field) : cells_(cellDims(volume)) {
  for (int a = 0; a < 3; ++a) padded_[size_t(a)] = roundUpEven(cells_[size_t(a)]);
  const IBox root = rootBox(padded_.data());
  slots_.resize(size_t(root.volume()));
  const CellKeys<T> cells(volume, field, true, true);
  constexpr Key kMaxKey = std::numeric_limits<Key>::max();
  struct Range {
    Key lo, hi;
  };
  const auto cell = [&](const IBox& c) {
    if (!cells.real(c)) return Range{kMaxKey, 0};  // padding cells are empty
    const size_t i = cells.index(c.lo[0], c.lo[1], c.lo[2]);
    return Range{cells.lo[i], cells.hi[i]};
  };
  // merge of Alg. 10: the returned range is discretized conservatively (min down to
  // even, max up to odd); the stored values flag their child in the lowest bit.
  const auto parentRange = [](const Range& L, const Range& R) {
    return Range{floorEven(std::min(L.lo, R.lo)), Key(floorEven(std::max(L.hi, R.hi)) + 1)};
  };
  const auto store = [&](int64_t pos, const Range& L, const Range& R) {
    slots_[size_t(pos)] = L.lo < R.lo ? floorEven(R.lo) : Key(floorEven(L.lo) + 1);
    slots_[size_t(pos) + 1] = L.hi > R.hi ? floorEven(R.hi) : Key(floorEven(L.hi) + 1);
  };
  // A box of two cells: its range from the cells (no slots).
  const auto pair = [&](const IBox& b) {
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, evenSplit(b, axis), l, r);
    return parentRange(cell(l), cell(r));
  };
  auto assign = [&](auto&& self, const IBox& b, int64_t pos) -> Range {
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, evenSplit(b, axis), l, r);
    if (b.volume() <= 2) return parentRange(cell(l), cell(r));
    Range L, R;
    if (b.volume() == 4) {  // two pairs: handled here, without recursion
      L = pair(l);
      R = pair(r);
    } else {
      maybeParallel(b.volume(), [&] { L = self(self, l, pos + 2); },
                    [&] { R = self(self, r, pos + l.volume()); });
    }
    store(pos, L, R);
    return parentRange(L, R);
  };
  const Range top = assign(assign, root, 2);
  slots_[0] = top.lo;
  slots_[1] = top.hi;
}



// ---- MaxOptTree (thesis 3.13) -------------------------------------------------------

template <typename T>
MaxOptTree<T>::MaxOptTree(const Volume& volume, const FieldData& field) : cells_(cellDims(volume)) {
  for (int a = 0; a < 3; ++a) padded_[size_t(a)] = roundUpEven(cells_[size_t(a)]);
  const IBox root = rootBox(padded_.data());
  slots_.resize(size_t(root.volume() / 2));
  const CellKeys<T> cells(volume, field, false, true);
  const auto cellMax = [&](const IBox& c) -> Key {
    return cells.real(c) ? cells.hi[cells.index(c.lo[0], c.lo[1], c.lo[2])] : Key(0);  // padding: empty
  };
  const auto pair = [&](const IBox& b) -> Key {
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, evenSplit(b, axis), l, r);
    return Key(floorEven(std::max(cellMax(l), cellMax(r))) + 1);
  };
  auto assign = [&](auto&& self, const IBox& b, int64_t pos) -> Key {
    const int axis = longestAxis(b);
    IBox l, r;
    splitBox(b, axis, evenSplit(b, axis), l, r);
    if (b.volume() <= 2) return Key(floorEven(std::max(cellMax(l), cellMax(r))) + 1);
    Key L = 0, R = 0;
    if (b.volume() == 4) {  // two pairs: handled here, without recursion
      L = pair(l);
      R = pair(r);
    } else {
      maybeParallel(b.volume(), [&] { L = self(self, l, pos + 1); },
                    [&] { R = self(self, r, pos + l.volume() / 2); });
    }
    slots_[size_t(pos)] = L > R ? floorEven(R) : Key(floorEven(L) + 1);
    return Key(floorEven(std::max(L, R)) + 1);
  };
  slots_[0] = assign(assign, root, 1);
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
  maskBytes_ = span <= 8 ? 1 : span <= 16 ? 2 : span <= 32 ? 4 : 8;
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
