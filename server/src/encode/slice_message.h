// The binary slice message (proto/protocol.md, "Slices"): a slice image's colours (RGBA8, rows
// from the top) and, optionally, its values (float32, NaN where the plane has no data). Pure
// function: the session sends what encodeSlice returns.
#pragma once

#include <cstdint>
#include <vector>

#include "render/slice_image.h"

namespace rs {

inline constexpr uint32_t kSliceMagic = 0x4C535352;  // "RSSL"
inline constexpr uint16_t kSliceVersion = 1, kSliceHeader = 32;
inline constexpr uint32_t kSliceHasValues = 1;       // flags bit 0

// `padding` bytes of headroom precede the message (the socket writes its header there).
std::vector<uint8_t> encodeSlice(const SliceImage& img, uint32_t object, bool values, size_t padding);

}  // namespace rs
