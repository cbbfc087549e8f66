// One time step of one field: count values of a native scalar type, x fastest.
//
// The bytes are either owned (a heap buffer) or borrowed from a memory-mapped file; the
// owner handle keeps either alive, so copies are cheap and share storage. After
// construction the values are immutable; range() may be called from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>

#include "data/scalar_type.h"

namespace rs {

struct ValueRange {
  double min = 0.0;
  double max = 0.0;
  uint64_t nonFinite = 0;  // NaN and +-Inf values (float32 only), excluded from min/max
  bool valid() const { return min <= max; }
};

class FieldData {
 public:
  FieldData() = default;
  // Borrows data, kept alive by owner (e.g. a file mapping).
  FieldData(ScalarType type, uint64_t count, const void* data, std::shared_ptr<const void> owner,
            bool mapped);
  // A zero-filled owned buffer to be written by a loader or generator before sharing.
  static FieldData allocate(ScalarType type, uint64_t count);

  ScalarType type() const { return type_; }
  uint64_t count() const { return count_; }
  uint64_t bytes() const { return count_ * scalarSize(type_); }
  bool mapped() const { return mapped_; }
  const void* data() const { return data_; }
  template <typename T>
  const T* as() const { return static_cast<const T*>(data_); }
  // Only for the creator of an allocate()d buffer, before others see it.
  void* mutableData() { return const_cast<void*>(data_); }

  // Value at index i converted to double (slow; tests, info, reference).
  double valueAt(uint64_t i) const;
  // Min/max over all values, computed once in parallel on first use.
  const ValueRange& range() const;

 private:
  struct RangeCache {
    std::once_flag once;
    ValueRange range;
  };
  ScalarType type_ = ScalarType::kUint8;
  uint64_t count_ = 0;
  const void* data_ = nullptr;
  bool mapped_ = false;
  std::shared_ptr<const void> owner_;
  std::shared_ptr<RangeCache> rangeCache_ = std::make_shared<RangeCache>();
};

}  // namespace rs
