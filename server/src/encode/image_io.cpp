#include "encode/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>

#include "util/error.h"

namespace rs {
namespace {

void writePixels(const std::string& path, int w, int h, int channels, OIIO::TypeDesc type,
                 const void* data, const char* channelName = nullptr) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw errorf("cannot write '", path, "': ", OIIO::geterror());
  OIIO::ImageSpec spec(w, h, channels, type);
  if (channelName) spec.channelnames = {channelName};
  // Our RGBA is already straight (unassociated) alpha: OIIO must not divide it again.
  if (channels == 4) spec.attribute("oiio:UnassociatedAlpha", 1);
  if (type == OIIO::TypeDesc::FLOAT) spec.attribute("compression", "zip");
  if (!out->open(path, spec)) throw errorf("cannot write '", path, "': ", out->geterror());
  if (!out->write_image(type, data)) throw errorf("cannot write '", path, "': ", out->geterror());
  if (!out->close()) throw errorf("cannot write '", path, "': ", out->geterror());
}

}  // namespace

void writeColorImage(const std::string& path, const Frame& frame, const Vec3d& background,
                     bool opaque) {
  const size_t n = frame.pixelCount();
  std::vector<uint8_t> px(n * (opaque ? 3 : 4));
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* c = &frame.rgba[i * 4];
    const double a = c[3] / 255.0;
    if (opaque) {
      for (int ch = 0; ch < 3; ++ch)
        px[i * 3 + size_t(ch)] = uint8_t(std::lround(
            std::clamp(c[ch] + (1.0 - a) * background[ch] * 255.0, 0.0, 255.0)));
    } else {
      for (int ch = 0; ch < 3; ++ch)
        px[i * 4 + size_t(ch)] = a > 0.0 ? uint8_t(std::lround(std::clamp(c[ch] / a, 0.0, 255.0))) : 0;
      px[i * 4 + 3] = c[3];
    }
  }
  writePixels(path, frame.width, frame.height, opaque ? 3 : 4, OIIO::TypeDesc::UINT8, px.data());
}

void writeDepthImage(const std::string& path, const Frame& frame) {
  writePixels(path, frame.width, frame.height, 1, OIIO::TypeDesc::FLOAT, frame.depth.data(), "Z");
}

Image8 readImage8(const std::string& path) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // the file's values as stored
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) throw errorf("cannot read image '", path, "': ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image8 img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
  img.pixels.resize(size_t(img.width) * size_t(img.height) * size_t(img.channels));
  if (!in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::UINT8, img.pixels.data()))
    throw errorf("cannot read image '", path, "': ", in->geterror());
  in->close();
  return img;
}

std::string openImageIoVersion() { return OIIO_VERSION_STRING; }

std::vector<float> readFloatImage(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw errorf("cannot read image '", path, "': ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<float> out(size_t(spec.width) * size_t(spec.height));
  if (!in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, out.data()))
    throw errorf("cannot read image '", path, "': ", in->geterror());
  in->close();
  return out;
}

}  // namespace rs
