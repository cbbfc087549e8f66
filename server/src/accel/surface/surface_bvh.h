// The BVH of a triangle surface: Embree 3's (Debian's libembree-dev), built once per surface
// and shared by every renderer of it through the AccelCache. The thesis built an SAH kd-tree
// of its own for the casting molds (5.3); Embree's SAH BVH with its packet kernels
// (rtcIntersect4/8, dispatched by Embree to the CPU's widest ISA) is the well-kept equivalent.
//
// The vertices are stored in the surface's local float frame (points minus a double origin,
// the bounds' low corner; render/ray_packet.h), so surfaces far from the world origin keep
// full float precision. The scene is built with RTC_SCENE_FLAG_ROBUST: Embree's watertight
// triangle test, no pinholes where rays meet shared edges and vertices.
//
// Thread contract: built once, then immutable; rtcIntersect*/rtcOccluded* on scene() may be
// called from any number of threads at once.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/tri_mesh.h"
#include "math/types.h"

struct RTCDeviceTy;
struct RTCSceneTy;

namespace rs {

struct SurfaceBvhStats {
  size_t triangles = 0;
  double normalsSeconds = 0.0;  // corner normals (data/tri_mesh.h)
  double bvhSeconds = 0.0;      // Embree's build (rtcCommitScene)
  uint64_t bvhBytes = 0;        // Embree's memory for the scene (its memory monitor)
  std::string quality;          // "low" | "medium" | "high"
};

class SurfaceBvh {
 public:
  enum class Quality { kLow, kMedium, kHigh };
  // Throws rs::Error with Embree's message when the device or the build fails.
  static SurfaceBvh build(const TriMesh& mesh, const Vec3d& origin, Quality quality = Quality::kMedium);

  SurfaceBvh(SurfaceBvh&&) noexcept;
  SurfaceBvh& operator=(SurfaceBvh&&) noexcept;
  ~SurfaceBvh();

  RTCSceneTy* scene() const { return scene_; }
  const Vec3d& origin() const { return origin_; }
  // Unit shading normal per triangle corner (float; 0 for degenerate triangles).
  const std::vector<std::array<Vec3f, 3>>& normals() const { return normals_; }
  // The mean triangle edge (world units): the shadow rays' offset is a hundredth of it.
  double meanEdge() const { return meanEdge_; }
  const SurfaceBvhStats& stats() const { return stats_; }
  uint64_t bytes() const;

  static constexpr const char* kName = "embree-bvh";

 private:
  SurfaceBvh() = default;
  RTCDeviceTy* device_ = nullptr;
  RTCSceneTy* scene_ = nullptr;
  Vec3d origin_{0.0};
  std::vector<std::array<Vec3f, 3>> normals_;
  double meanEdge_ = 0.0;
  SurfaceBvhStats stats_;
  // Embree's allocations, counted by its memory monitor (a pointer: the callback keeps it
  // across moves).
  std::unique_ptr<std::atomic<int64_t>> embreeBytes_ = std::make_unique<std::atomic<int64_t>>(0);
};

}  // namespace rs
