// Image files through OpenImageIO: colour (PNG, JPEG, TIFF, ... by extension) and float
// depth (EXR). Errors are rs::Error naming the file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "math/types.h"
#include "render/frame.h"

namespace rs {

// Writes the frame's colour. opaque: composited over background as RGB; otherwise RGBA
// with straight (not premultiplied) alpha, as PNG expects.
void writeColorImage(const std::string& path, const Frame& frame, const Vec3d& background,
                     bool opaque = true);
// Writes linear depth as one float channel "Z" (+inf where nothing was hit).
void writeDepthImage(const std::string& path, const Frame& frame);

struct Image8 {
  int width = 0, height = 0, channels = 0;
  std::vector<uint8_t> pixels;
};
Image8 readImage8(const std::string& path);
std::string openImageIoVersion();

// First channel of an image as floats (e.g. a depth EXR), row-major.
std::vector<float> readFloatImage(const std::string& path);

}  // namespace rs
