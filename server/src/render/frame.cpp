#include "render/frame.h"

#include <cmath>
#include <limits>

namespace rs {

void Frame::resize(int w, int h) {
  width = w;
  height = h;
  rgba.assign(pixelCount() * 4, 0);
  depth.assign(pixelCount(), std::numeric_limits<float>::infinity());
  value.assign(pixelCount(), std::numeric_limits<float>::quiet_NaN());
}

}  // namespace rs
