#include "render/scene_json.h"

#include <gtest/gtest.h>

#include "render/scene_builder.h"
#include "test_util.h"

namespace rs {
namespace {

using nlohmann::json;

TEST(SceneJson, ParsesAFullScene) {
  const json j = json::parse(R"({
    "objects": [{"data": "gen:sphere:16", "mode": "mip", "window": [0.1, 0.9], "field": "value",
                 "material": {"color": [1, 0, 0], "shininess": 10}, "accel": "none",
                 "clip_box": {"min": [-1, -1, 0], "max": [1, 1, 1]}},
                {"data": "vol.nii.gz", "iso": 42, "colormap": "bone"}],
    "lights": [{"type": "directional", "direction": [0, 0, -1], "intensity": 0.5}],
    "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 30,
               "near": 0.5, "far": 50},
    "background": [0.1, 0.2, 0.3], "size": [320, 200]})");
  const SceneDesc s = parseScene(j, "scenes");
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_EQ(s.objects[0].mode, RenderMode::kMip);
  EXPECT_EQ(*s.objects[0].windowHi, 0.9);
  EXPECT_EQ(s.objects[0].material.color, Vec3d(1, 0, 0));
  EXPECT_EQ(s.objects[0].clipBox->lo.z, 0.0);
  EXPECT_EQ(s.objects[1].data, "scenes/vol.nii.gz");  // relative to the scene file
  EXPECT_EQ(s.objects[1].iso.value, 42.0);
  EXPECT_EQ(s.objects[1].colormap, "bone");
  EXPECT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.camera.kind, CameraDesc::Kind::kLookAt);
  EXPECT_EQ(*s.camera.zNear, 0.5);
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.height, 200);
}

TEST(SceneJson, ErrorsNameTheField) {
  const auto err = [](const char* text) {
    return test::errorOf([&] { parseScene(json::parse(text), ""); });
  };
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8", "mode": "dvr"}]})").find("objects[0].mode: 'dvr' is not one of"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8", "iso": "high"}]})").find("objects[0].iso: expected a number"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8", "isovalue": 3}]})").find("objects[0].isovalue: unknown key"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"mode": "iso"}]})").find("objects[0].data: is required"), std::string::npos);
  EXPECT_NE(err(R"({"objects": []})").find("objects: needs at least one"), std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8"}], "size": [0, 10]})").find("size"), std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8"}], "camera": {"eye": [0, 0, 1]}})").find("camera.target: is required"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8"}], "camera": {"modelview": [1, 0, 0]}})")
                .find("camera.modelview: expected an array of 16 numbers"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "gen:sphere:8", "clip_box": {"min": [1, 0, 0], "max": [0, 1, 1]}}]})")
                .find("must be <= max"),
            std::string::npos);
  EXPECT_NE(err(R"([1, 2])").find("expected a JSON object"), std::string::npos);
  // Surface and casting keys (issue 18).
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "color_interpolation": "cubic"}]})")
                .find("objects[0].color_interpolation: 'cubic' is not one of linear, nearest"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "color_data": ""}]})").find("objects[0].color_data: must name"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "mode": "casting", "mold_opacity": 1.5}]})").find("mold_opacity"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "mode": "casting", "value_regions": [3, 32]}]})")
                .find("value_regions"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "mode": "casting", "value_regions": [1.5]}]})")
                .find("value_regions: bins are integers 0..31"),
            std::string::npos);
  EXPECT_NE(err(R"({"objects": [{"data": "m.stl", "mode": "casting", "metal_iso": "x"}]})").find("metal_iso"),
            std::string::npos);
}

TEST(SceneJson, BadFilesAreReported) {
  test::TempDir dir;
  test::writeFile(dir.file("broken.json"), "{\"objects\": [");
  EXPECT_NE(test::errorOf([&] { loadSceneFile(dir.file("broken.json")); }).find("is not valid JSON"), std::string::npos);
  EXPECT_NE(test::errorOf([&] { loadSceneFile(dir.file("nope.json")); }).find("cannot open scene file"), std::string::npos);
}

TEST(CameraPath, ExplicitKeyframesAndOrbit) {
  const CameraPath explicitPath = parseCameraPath(json::parse(
      R"({"cameras": [{"eye": [0, 0, 5], "target": [0, 0, 0]}, {"view_direction": [1, 0, 0]}]})"));
  EXPECT_EQ(explicitPath.cameras.size(), 2u);
  EXPECT_EQ(explicitPath.cameras[1].kind, CameraDesc::Kind::kAuto);

  const CameraPath keys = parseCameraPath(json::parse(R"({"frames": 5, "keyframes": [
      {"frame": 0, "eye": [0, 0, 4], "target": [0, 0, 0]},
      {"frame": 4, "eye": [4, 0, 4], "target": [0, 0, 0], "fov_y_deg": 25}]})"));
  ASSERT_EQ(keys.cameras.size(), 5u);
  EXPECT_NEAR(keys.cameras[2].eye.x, 2.0, 1e-12);
  EXPECT_NEAR(keys.cameras[2].fovYDeg, 35.0, 1e-12);
  EXPECT_EQ(keys.cameras[4].eye.x, 4.0);

  const CameraPath orbit = parseCameraPath(json::parse(R"({"preset": "orbit", "frames": 8})"));
  ASSERT_EQ(orbit.cameras.size(), 8u);
  EXPECT_NEAR(glm::length(orbit.cameras[0].viewDirection - Vec3d(0, 0, 1)), 0.0, 1e-12);
  // Half a turn about (1, 1, 0) maps +z to -z.
  EXPECT_NEAR(glm::length(orbit.cameras[4].viewDirection - Vec3d(0, 0, -1)), 0.0, 1e-12);

  EXPECT_NE(test::errorOf([] { parseCameraPath(json::parse(R"({"preset": "spin"})")); }).find("'spin'"), std::string::npos);
  EXPECT_NE(test::errorOf([] { parseCameraPath(json::parse(R"({"frames": 3})")); }).find("needs one of"), std::string::npos);
  EXPECT_NE(test::errorOf([] {
              parseCameraPath(json::parse(R"({"frames": 3, "keyframes": [{"frame": 1, "view_direction": [1, 0, 0]}]})"));
            }).find("eye and target"),
            std::string::npos);
}

TEST(SceneBuilder, AutoCameraFitsTheBounds) {
  CameraDesc c;
  const Box3d box{Vec3d(0), Vec3d(2, 4, 6)};
  const Camera cam = resolveCamera(c, box, 64, 64);
  // Thesis 3.15: on +z at one diagonal from the centre, everything between near and far.
  EXPECT_NEAR(glm::length(cam.eyePosition() - (box.center() + Vec3d(0, 0, box.diagonal()))), 0.0, 1e-9);
  for (int i = 0; i < 8; ++i) {
    const double z = cam.linearDepth(box.corner(i));
    EXPECT_GT(z, cam.zNear());
    EXPECT_LT(z, cam.zFar());
  }
  c.parallel = true;
  const Camera par = resolveCamera(c, box, 64, 32);
  EXPECT_EQ(par.projection(), Projection::kParallel);
}

TEST(SceneBuilder, ObjectErrorsNameTheObject) {
  DataCache cache;
  SceneDesc s;
  s.objects.resize(2);
  s.objects[0].data = "gen:sphere:8";
  s.objects[1].data = "gen:sphere:8";
  s.objects[1].field = "pressure";
  EXPECT_NE(test::errorOf([&] { loadScene(s, cache); }).find("objects[1]: "), std::string::npos);
  s.objects[1].field = "";
  s.objects[1].timeStep = 3;
  EXPECT_NE(test::errorOf([&] { loadScene(s, cache); }).find("step 3 does not exist"), std::string::npos);
}

}  // namespace
}  // namespace rs
