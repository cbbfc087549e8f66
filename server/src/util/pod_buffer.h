// A heap array of trivially copyable values that is NOT zero-filled: large buffers written
// in parallel (trees, cell keys) are first touched by the threads that fill them instead
// of by one memset. Or values borrowed from elsewhere (a tree memory-mapped from its stored
// file, accel/tree_store.h), kept alive by their owner; those are read-only.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <type_traits>

namespace rs {

template <typename T>
class PodBuffer {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  PodBuffer() = default;
  explicit PodBuffer(size_t n) : size_(n) {
    if (n == 0) return;
    const size_t bytes = n * sizeof(T);
    // Large buffers on 2 MiB boundaries in transparent huge pages where the kernel offers
    // them (madvise mode): a tree of 70 MB then takes 35 page faults instead of 17000,
    // which cost as much as building it.
    const size_t align = bytes >= kHuge ? kHuge : 64;
    void* p = std::aligned_alloc(align, (bytes + align - 1) / align * align);
    if (!p) throw std::bad_alloc();
    if (bytes >= kHuge) madvise(p, (bytes + align - 1) / align * align, MADV_HUGEPAGE);
    data_ = std::shared_ptr<T>(static_cast<T*>(p), [](T* q) { std::free(q); });
  }
  // n values at p, alive as long as owner is; never written.
  static PodBuffer borrowed(const T* p, size_t n, std::shared_ptr<const void> owner) {
    PodBuffer b;
    b.size_ = n;
    b.data_ = std::shared_ptr<T>(std::const_pointer_cast<void>(std::move(owner)), const_cast<T*>(p));
    return b;
  }
  PodBuffer(PodBuffer&&) noexcept = default;
  PodBuffer& operator=(PodBuffer&&) noexcept = default;
  PodBuffer(const PodBuffer&) = delete;
  PodBuffer& operator=(const PodBuffer&) = delete;
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  size_t size() const { return size_; }
  T& operator[](size_t i) { return data_.get()[i]; }
  const T& operator[](size_t i) const { return data_.get()[i]; }

 private:
  static constexpr size_t kHuge = size_t(2) << 20;
  std::shared_ptr<T> data_;
  size_t size_ = 0;
};

}  // namespace rs
