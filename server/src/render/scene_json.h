// Scene files and camera paths as JSON (schemas: proto/scene.schema.json,
// proto/camera_path.schema.json). Errors name the file and the field.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/scene.h"
#include "util/json_reader.h"

namespace rs {

// Relative data paths are resolved against baseDir (the scene file's folder); generator
// specs are kept as they are.
SceneDesc parseScene(const nlohmann::json& j, const std::string& baseDir);
SceneDesc loadSceneFile(const std::string& path);

CameraDesc parseCamera(JsonObject& j);

// Sets the fields of o that j names (every object key of the scene schema except "data");
// null clears window, mip_threshold and clip_box. Throws rs::Error naming the field. The
// caller decides about unknown keys (j.finish()).
void applyObjectParams(ObjectDesc& o, JsonObject& j);
// One entry of "lights" (scene schema $defs/light), and back (set_lights, opened.lights).
Light parseLight(JsonObject& j);
nlohmann::json lightJson(const Light& l);
// One entry of "slices" (scene.h SlicePlane); get_slice reads its plane with it too.
SlicePlane parseSlicePlane(JsonObject& j);

// A camera path, one camera per frame, from any of:
//   {"cameras": [camera, ...]}                              explicit
//   {"keyframes": [{"frame": i, camera...}, ...], "frames": N}  look-at cameras linearly
//                                                           interpolated between keyframes
//   {"preset": "orbit", "frames": N, "axis": [x, y, z], "camera": camera}
//     thesis 3.15: one full turn of the camera about an axis through the target
//     (default axis (1, 1, 0), default camera the auto camera)
struct CameraPath {
  std::vector<CameraDesc> cameras;
};
CameraPath parseCameraPath(const nlohmann::json& j);
CameraPath loadCameraPathFile(const std::string& path);

// The cameras of the orbit preset: the base camera's direction and up turned by
// 2 pi i / frames about the axis, for i = 0 .. frames - 1.
std::vector<CameraDesc> orbitCameras(const CameraDesc& base, const Vec3d& axis, int frames);

nlohmann::json readJsonFile(const std::string& path, const char* what);

}  // namespace rs
