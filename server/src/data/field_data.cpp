#include "data/field_data.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>
#include <algorithm>
#include <new>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "util/error.h"

namespace rs {

FieldData::FieldData(ScalarType type, uint64_t count, const void* data,
                     std::shared_ptr<const void> owner, bool mapped)
    : type_(type), count_(count), data_(data), mapped_(mapped), owner_(std::move(owner)) {}

FieldData FieldData::allocate(ScalarType type, uint64_t count) {
  const uint64_t bytes = count * scalarSize(type);
  // 64-byte alignment: whole cache lines, aligned SIMD loads for any width.
  void* p = std::aligned_alloc(64, std::max<uint64_t>(64, (bytes + 63) / 64 * 64));
  if (!p) throw errorf("out of memory allocating a field of ", bytes, " bytes");
  std::memset(p, 0, bytes);
  std::shared_ptr<const void> owner(p, [](const void* q) { std::free(const_cast<void*>(q)); });
  return FieldData(type, count, p, std::move(owner), false);
}

double FieldData::valueAt(uint64_t i) const {
  return visitScalar(type_, [&](auto tag) { return double(as<decltype(tag)>()[i]); });
}

const ValueRange& FieldData::range() const {
  std::call_once(rangeCache_->once, [this] {
    ValueRange init{std::numeric_limits<double>::infinity(),
                    -std::numeric_limits<double>::infinity(), 0};
    rangeCache_->range = visitScalar(type_, [&](auto tag) {
      using T = decltype(tag);
      const T* v = as<T>();
      return tbb::parallel_reduce(
          tbb::blocked_range<uint64_t>(0, count_, 1 << 16), init,
          [v](const tbb::blocked_range<uint64_t>& r, ValueRange acc) {
            T lo = std::numeric_limits<T>::max(), hi = std::numeric_limits<T>::lowest();
            for (uint64_t i = r.begin(); i < r.end(); ++i) {
              const T x = v[i];
              if constexpr (std::is_floating_point_v<T>) {
                if (!std::isfinite(x)) {
                  ++acc.nonFinite;
                  continue;
                }
              }
              lo = x < lo ? x : lo;
              hi = x > hi ? x : hi;
            }
            if (lo <= hi) {
              acc.min = std::min(acc.min, double(lo));
              acc.max = std::max(acc.max, double(hi));
            }
            return acc;
          },
          [](ValueRange a, const ValueRange& b) {
            a.min = std::min(a.min, b.min);
            a.max = std::max(a.max, b.max);
            a.nonFinite += b.nonFinite;
            return a;
          });
    });
  });
  return rangeCache_->range;
}

}  // namespace rs
