// libFuzzer target for out-of-core volumes (data/bricked_volume.h): a bricked sidecar and its
// level files, read and drawn. The input is [u32 n][n bytes of sidecar JSON][u32 m][m bytes
// of level-0.bricks][the rest: level-1.bricks] (little endian; missing parts are empty). The
// seeds (corpus/bricks/lib-*) are what `raystream convert --bricked --brick 4` wrote for
// small volumes. Opening must answer bad input with rs::Error; every brick is then read (a
// damaged one is an rs::Error too), and iso and MIP frames are drawn from what reads, through
// the renderer that turns stored trees into trees (their key counts are checked there).
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "data/bricked_volume.h"
#include "data/source.h"
#include "fuzz_util.h"
#include "render/bricked_renderer.h"
#include "render/frame_renderer.h"
#include "util/error.h"

namespace {

constexpr uint64_t kBudget = 64ull << 20;

std::string_view take(std::string_view& in) {
  uint32_t n = 0;
  if (in.size() < 4) {
    std::string_view all = in;
    in = {};
    return all.substr(0, 0);
  }
  std::memcpy(&n, in.data(), 4);
  in.remove_prefix(4);
  const std::string_view part = in.substr(0, n);
  in.remove_prefix(part.size());
  return part;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::string_view sidecar = take(in), level0 = take(in), level1 = in;
  std::error_code ec;
  std::filesystem::remove_all(rs::fuzz::scratch() / "in.bricks", ec);
  std::filesystem::create_directories(rs::fuzz::scratch() / "in.bricks", ec);
  rs::fuzz::writeFile("in.bricks/level-0.bricks", level0);
  rs::fuzz::writeFile("in.bricks/level-1.bricks", level1);
  const std::string path = rs::fuzz::writeFile("in.json", sidecar);
  rs::DataSet d;
  try {
    rs::LoadOptions o{kBudget};
    o.brickCacheBytes = kBudget;
    d = rs::openData(path, o);
  } catch (const rs::Error&) {
    return 0;  // the expected answer to bad input
  }
  rs::fuzz::checkLoaded(d, kBudget);
  if (!d.bricked) return 0;
  const rs::BrickedVolume& b = *d.bricked;
  for (int k = 0; k < b.levels(); ++k)
    for (int64_t i = 0; i < b.level(k).brickCount() && i < 4096; ++i) {
      try {
        (void)b.read(k, i);
      } catch (const rs::Error&) {
      }
    }
  for (rs::RenderMode mode : {rs::RenderMode::kIso, rs::RenderMode::kMip}) {
    rs::ObjectDesc o;
    o.mode = mode;
    o.iso.value = 0.5 * (b.range().min + b.range().max);
    o.brickPixels = 0.0;
    try {
      const auto r = rs::makeBrickedRenderer(d.bricked, o, {}, 0.0);
      const rs::Box3d box = b.grid().bounds();
      const double diag = glm::length(box.size()) + 1e-9;
      const rs::Camera cam = rs::Camera::lookAt(box.center() + rs::Vec3d(1.0, 0.6, 0.4) * diag, box.center(), {0, 0, 1}, 40.0,
                                                0.01 * diag, 10.0 * diag, 16, 16);
      (void)rs::renderFrameWithBricks({r.get()}, cam, {}, 1.0);
    } catch (const rs::Error&) {
    }
  }
  return 0;
}
