#include "accel/surface/surface_bvh.h"

#include <embree3/rtcore.h>

#include <chrono>
#include <mutex>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {

namespace {

// Embree reports errors through a callback; the first one of a build is kept and thrown
// after the call that failed.
struct ErrorSink {
  std::mutex mutex;
  std::string message;
};

void onEmbreeError(void* user, RTCError code, const char* str) {
  auto* sink = static_cast<ErrorSink*>(user);
  std::lock_guard<std::mutex> lock(sink->mutex);
  if (sink->message.empty()) sink->message = "Embree error " + std::to_string(int(code)) + ": " + (str ? str : "");
}

bool onEmbreeMemory(void* user, ssize_t bytes, bool /*post*/) {
  static_cast<std::atomic<int64_t>*>(user)->fetch_add(int64_t(bytes), std::memory_order_relaxed);
  return true;  // never refuse: the data set's budget was checked when it was loaded
}

const char* qualityName(SurfaceBvh::Quality q) {
  return q == SurfaceBvh::Quality::kLow ? "low" : q == SurfaceBvh::Quality::kMedium ? "medium" : "high";
}

}  // namespace

SurfaceBvh::SurfaceBvh(SurfaceBvh&& o) noexcept { *this = std::move(o); }

SurfaceBvh& SurfaceBvh::operator=(SurfaceBvh&& o) noexcept {
  std::swap(device_, o.device_);
  std::swap(scene_, o.scene_);
  origin_ = o.origin_;
  normals_ = std::move(o.normals_);
  meanEdge_ = o.meanEdge_;
  stats_ = o.stats_;
  std::swap(embreeBytes_, o.embreeBytes_);
  return *this;
}

SurfaceBvh::~SurfaceBvh() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

uint64_t SurfaceBvh::bytes() const {
  return uint64_t(std::max<int64_t>(0, embreeBytes_->load())) + normals_.size() * sizeof(normals_[0]);
}

SurfaceBvh SurfaceBvh::build(const TriMesh& mesh, const Vec3d& origin, Quality quality) {
  SurfaceBvh out;
  out.origin_ = origin;
  out.stats_.triangles = mesh.triangleCount();
  out.stats_.quality = qualityName(quality);

  auto t0 = std::chrono::steady_clock::now();
  const auto normals = mesh.cornerNormals();
  out.normals_.resize(normals.size());
  tbb::parallel_for(size_t(0), normals.size(), [&](size_t t) {
    for (int c = 0; c < 3; ++c) out.normals_[t][size_t(c)] = Vec3f(normals[t][size_t(c)]);
  });
  out.meanEdge_ = mesh.meanEdge();
  auto t1 = std::chrono::steady_clock::now();
  out.stats_.normalsSeconds = std::chrono::duration<double>(t1 - t0).count();

  ErrorSink sink;
  // Debian's Embree uses oneTBB as its tasking system: builds run on the process's TBB
  // workers (a tbb::global_control limit, e.g. bench --threads, applies); traversal runs in
  // the calling render worker.
  out.device_ = rtcNewDevice("verbose=0");
  if (!out.device_) throw errorf("surface '", mesh.source, "': Embree could not create a device (error ",
                                 int(rtcGetDeviceError(nullptr)), ")");
  rtcSetDeviceErrorFunction(out.device_, onEmbreeError, &sink);
  rtcSetDeviceMemoryMonitorFunction(out.device_, onEmbreeMemory, out.embreeBytes_.get());
  auto check = [&](const char* what) {
    std::lock_guard<std::mutex> lock(sink.mutex);
    if (!sink.message.empty()) throw errorf("surface '", mesh.source, "': ", what, ": ", sink.message);
  };

  out.scene_ = rtcNewScene(out.device_);
  rtcSetSceneFlags(out.scene_, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(out.scene_, quality == Quality::kLow      ? RTC_BUILD_QUALITY_LOW
                                      : quality == Quality::kMedium ? RTC_BUILD_QUALITY_MEDIUM
                                                                    : RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(out.device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  check("new geometry");
  rtcSetGeometryBuildQuality(geom, quality == Quality::kLow      ? RTC_BUILD_QUALITY_LOW
                                   : quality == Quality::kMedium ? RTC_BUILD_QUALITY_MEDIUM
                                                                 : RTC_BUILD_QUALITY_HIGH);
  // Embree reads vertices with 16-byte loads: its buffers are padded (rtcSetNewGeometryBuffer).
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), mesh.points.size()));
  auto* indices = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(uint32_t), mesh.triangles.size()));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geom);
    check("buffers");
    throw errorf("surface '", mesh.source, "': Embree could not allocate its buffers");
  }
  tbb::parallel_for(size_t(0), mesh.points.size(), [&](size_t i) {
    const Vec3f p(mesh.points[i] - origin);
    vertices[3 * i + 0] = p.x;
    vertices[3 * i + 1] = p.y;
    vertices[3 * i + 2] = p.z;
  });
  tbb::parallel_for(size_t(0), mesh.triangles.size(), [&](size_t t) {
    for (int c = 0; c < 3; ++c) indices[3 * t + size_t(c)] = uint32_t(mesh.triangles[t][size_t(c)]);
  });
  rtcCommitGeometry(geom);
  rtcAttachGeometry(out.scene_, geom);
  rtcReleaseGeometry(geom);
  check("geometry");
  auto t2 = std::chrono::steady_clock::now();
  rtcCommitScene(out.scene_);
  check("BVH build");
  out.stats_.bvhSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count();
  out.stats_.bvhBytes = uint64_t(std::max<int64_t>(0, out.embreeBytes_->load()));
  // The sink dies with this call: later errors (none are expected from traversal) go to
  // Embree's default, stderr.
  rtcSetDeviceErrorFunction(out.device_, nullptr, nullptr);
  return out;
}

}  // namespace rs
