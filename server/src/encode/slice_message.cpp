#include "encode/slice_message.h"

#include <cstring>

namespace rs {

namespace {
template <class T>
void put(std::vector<uint8_t>& b, size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);  // little endian (x86, ARM: the targets)
}
}  // namespace

std::vector<uint8_t> encodeSlice(const SliceImage& img, uint32_t object, bool values, size_t padding) {
  const size_t n = size_t(img.view.width) * size_t(img.view.height);
  std::vector<uint8_t> b(padding + kSliceHeader + n * 4 + (values ? n * 4 : 0), 0);
  const size_t h = padding;
  put<uint32_t>(b, h + 0, kSliceMagic);
  put<uint16_t>(b, h + 4, kSliceVersion);
  put<uint16_t>(b, h + 6, kSliceHeader);
  put<uint32_t>(b, h + 8, uint32_t(img.view.width));
  put<uint32_t>(b, h + 12, uint32_t(img.view.height));
  put<uint32_t>(b, h + 16, values ? kSliceHasValues : 0u);
  put<uint32_t>(b, h + 20, object);
  std::memcpy(b.data() + h + kSliceHeader, img.rgba.data(), n * 4);
  if (values) std::memcpy(b.data() + h + kSliceHeader + n * 4, img.values.data(), n * 4);
  return b;
}

}  // namespace rs
