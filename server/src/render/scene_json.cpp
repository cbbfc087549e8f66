#include "render/scene_json.h"

#include <filesystem>
#include <fstream>

#include <glm/gtc/matrix_transform.hpp>

#include "data/generators/generators.h"
#include "render/frame_renderer.h"
#include "render/shading/colormap.h"
#include "util/error.h"
#include "util/json_reader.h"

namespace rs {
namespace {

using nlohmann::json;

constexpr double kBig = 1e15;  // largest coordinate magnitude accepted in scene files

Material parseMaterial(JsonObject& j) {
  Material m;
  if (auto c = j.optVec3("color", 0.0, 1.0)) m.color = *c;
  m.ambient = j.optNumber("ambient", 0.0, 1.0).value_or(m.ambient);
  m.diffuse = j.optNumber("diffuse", 0.0, 1.0).value_or(m.diffuse);
  m.specular = j.optNumber("specular", 0.0, 1.0).value_or(m.specular);
  m.shininess = j.optNumber("shininess", 1.0, 1000.0).value_or(m.shininess);
  j.finish();
  return m;
}


// A data source key: a generator, or a path (relative ones against the scene file's folder).
std::string dataSource(JsonObject& j, const char* key, const std::string& baseDir) {
  std::string d = j.string(key);
  if (d.empty()) j.fail(key, "must name a file or a generator (gen:NAME:SIZE)");
  if (!isGeneratorSpec(d) && std::filesystem::path(d).is_relative() && !baseDir.empty())
    d = (std::filesystem::path(baseDir) / d).lexically_normal().string();
  return d;
}

ObjectDesc parseObject(JsonObject& j, const std::string& baseDir) {
  ObjectDesc o;
  o.data = dataSource(j, "data", baseDir);
  if (j.has("label_data")) o.labelData = dataSource(j, "label_data", baseDir);
  if (j.has("color_data")) o.surface.colorData = dataSource(j, "color_data", baseDir);
  applyObjectParams(o, j);
  j.finish();
  return o;
}

}  // namespace

void IsoOptions::parse(JsonObject& j) {
  if (j.has("iso")) value = j.number("iso");
}

void MipOptions::parse(JsonObject& j) {
  if (j.has("mip_levels")) levels = int(j.integer("mip_levels", 0, 65536));
  if (j.has("mip_threshold") && j.raw("mip_threshold").is_null()) threshold.reset();
  else if (j.has("mip_threshold")) threshold = j.number("mip_threshold");
}

void VolumeOptions::parse(JsonObject& j) {
  if (auto tf = j.optObject("transfer_function")) {
    TransferFunction f;
    if (tf->has("points")) {
      const nlohmann::json& pts = tf->raw("points");
      if (!pts.is_array() || pts.size() < 2 || pts.size() > 256)
        tf->fail("points", "expected 2..256 points [x, r, g, b, opacity]");
      for (size_t i = 0; i < pts.size(); ++i) {
        const auto& p = pts[i];
        const std::string where = "points[" + std::to_string(i) + "]";
        if (!p.is_array() || p.size() != 5) tf->fail(where, "expected [x, r, g, b, opacity]");
        double v[5];
        for (int k = 0; k < 5; ++k) {
          if (!p[size_t(k)].is_number()) tf->fail(where, "expected numbers");
          v[k] = p[size_t(k)].get<double>();
          if (!(v[k] >= 0.0 && v[k] <= 1.0)) tf->fail(where, "values must be in [0, 1]");
        }
        if (i > 0 && !(v[0] >= f.points.back().x)) tf->fail(where, "x must not decrease");
        f.points.push_back({v[0], Vec3d(v[1], v[2], v[3]), v[4]});
      }
    }
    if (tf->has("preset")) {
      // Colours of a colour map with the default opacity ramp, sampled at 17 points.
      const std::string name = tf->string("preset");
      const auto cm = ColorMap::preset(name);
      if (!cm) tf->fail("preset", "'" + name + "' is not one of " + ColorMap::presetNames());
      if (!f.points.empty()) tf->fail("preset", "give either 'preset' or 'points'");
      for (int i = 0; i <= 16; ++i) {
        const double x = i / 16.0;
        f.points.push_back({x, cm->map(x), 0.5 * x * x});
      }
    }
    f.unitDistance = tf->optNumber("unit_distance", 1e-12, kBig).value_or(0.0);
    tf->finish();
    transferFunction = std::move(f);
  }
  if (j.has("early_termination")) earlyTermination = *j.optBool("early_termination");
  if (j.has("integration")) {
    const std::string v = j.string("integration");
    if (v != "sampled" && v != "preintegrated") j.fail("integration", "'" + v + "' is not one of sampled, preintegrated");
    preintegrated = v == "preintegrated";
  }
  if (j.has("label_opacity")) labelOpacity = j.number("label_opacity", 0.0, 1.0);
  if (j.has("sample_step")) sampleStep = j.number("sample_step", 1.0 / 64.0, 16.0);
}

void TetFeatureOptions::parse(JsonObject& j) {
  if (j.has("color_field")) colorField = j.string("color_field");
  if (j.has("iso_lines")) isoLines = int(j.integer("iso_lines", 0, 1000));
  if (j.has("mesh_edges")) meshEdges = *j.optBool("mesh_edges");
  if (j.has("mesh_clip")) meshClip = *j.optBool("mesh_clip");
}

void SurfaceMapOptions::parse(JsonObject& j) {
  if (!j.has("color_interpolation")) return;
  const std::string v = j.string("color_interpolation");
  if (v != "linear" && v != "nearest") j.fail("color_interpolation", "'" + v + "' is not one of linear, nearest");
  nearest = v == "nearest";
}

void CastingOptions::parse(JsonObject& j) {
  if (j.has("metal_field")) metalField = j.string("metal_field");
  if (j.has("metal_iso") && j.raw("metal_iso").is_null()) metalIso.reset();
  else if (j.has("metal_iso")) metalIso = j.number("metal_iso");
  if (j.has("mold_opacity")) moldOpacity = j.number("mold_opacity", 0.0, 1.0);
  if (j.has("value_regions")) {
    if (j.raw("value_regions").is_null()) {
      regionMask = ~0u;
    } else {
      regionMask = 0;
      for (double v : j.numbers("value_regions", 0, kBins, 0, kBins - 1)) {
        if (v != std::floor(v)) j.fail("value_regions", "bins are integers 0..31");
        regionMask |= 1u << unsigned(v);
      }
    }
  }
}

Light parseLight(JsonObject& j) {
  Light l;
  const std::string type = j.optString("type").value_or("headlight");
  if (type == "headlight") {
    l.type = Light::Type::kHeadlight;
  } else if (type == "directional") {
    l.type = Light::Type::kDirectional;
    l.direction = j.optVec3("direction", -kBig, kBig).value_or(l.direction);
    if (glm::length(l.direction) == 0.0) j.fail("direction", "must not be the zero vector");
  } else {
    j.fail("type", "'" + type + "' is not one of headlight, directional");
  }
  l.color = j.optVec3("color", 0.0, 1.0).value_or(l.color);
  l.intensity = j.optNumber("intensity", 0.0, 10.0).value_or(l.intensity);
  j.finish();
  return l;
}

nlohmann::json lightJson(const Light& l) {
  nlohmann::json j = {{"type", l.type == Light::Type::kHeadlight ? "headlight" : "directional"},
                      {"color", {l.color.x, l.color.y, l.color.z}},
                      {"intensity", l.intensity}};
  if (l.type == Light::Type::kDirectional) j["direction"] = {l.direction.x, l.direction.y, l.direction.z};
  return j;
}

SlicePlane parseSlicePlane(JsonObject& j) {
  SlicePlane s;
  const bool axis = j.has("axis") || j.has("position");
  const bool general = j.has("point") || j.has("normal");
  if (axis == general) j.fail("axis", "give either axis and position, or point and normal");
  if (axis) {
    if (!j.has("axis")) j.fail("axis", "is required with 'position'");
    const std::string a = j.string("axis", 8);
    if (a != "x" && a != "y" && a != "z") j.fail("axis", "'" + a + "' is not one of x, y, z");
    s.axis = a[0] - 'x';
    if (!j.has("position")) j.fail("position", "is required with 'axis'");
    const double position = j.number("position", -kBig, kBig);
    s.normal = Vec3d(0.0);
    s.normal[s.axis] = 1.0;
    s.point = Vec3d(0.0);
    s.point[s.axis] = position;
  } else {
    const auto point = j.optVec3("point", -kBig, kBig);
    const auto normal = j.optVec3("normal", -kBig, kBig);
    if (!point) j.fail("point", "is required with 'normal'");
    if (!normal) j.fail("normal", "is required with 'point'");
    const double len = glm::length(*normal);
    if (!(len > 1e-300) || !std::isfinite(len)) j.fail("normal", "must not be the zero vector");
    s.point = *point;
    s.normal = *normal / len;
    for (int a = 0; a < 3; ++a)
      if (std::abs(s.normal[a]) == 1.0) s.axis = a;  // an axis plane given as point + normal
    if (s.axis >= 0 && s.normal[s.axis] < 0.0) s.axis = -1;
  }
  j.finish();
  return s;
}

void applyObjectParams(ObjectDesc& o, JsonObject& j) {
  const auto isNull = [&](const char* key) { return j.has(key) && j.raw(key).is_null(); };
  if (j.has("field")) o.field = j.string("field");
  if (j.has("time")) o.timeStep = int(j.integer("time", 0, 1000000));
  if (j.has("mode")) {
    const std::string mode = j.string("mode");
    const auto m = parseRenderMode(mode);
    if (!m) j.fail("mode", "'" + mode + "' is not one of " + renderModeNames());
    o.mode = *m;
  }
  if (isNull("window")) {
    o.windowLo.reset();
    o.windowHi.reset();
  } else if (j.has("window")) {
    const std::vector<double> w = j.numbers("window", 2, 2);
    if (!(w[1] > w[0])) j.fail("window", "needs lo < hi");
    o.windowLo = w[0];
    o.windowHi = w[1];
  }
  if (j.has("accel")) {
    const std::string accel = j.string("accel");
    const auto a = parseAccel(accel);
    if (!a) j.fail("accel", "'" + accel + "' is not one of " + kAccelNames);
    o.accel = *a;
  }
  if (auto mat = j.optObject("material")) o.material = parseMaterial(*mat);
  if (j.has("colormap")) {
    if (j.raw("colormap").is_object()) {
      // The scene's own map: {"stops": [[x, r, g, b], ...]}, x increasing over [0, 1].
      JsonObject cj = j.object("colormap");
      std::vector<ColorMap::Stop> stops;
      const auto& raw = cj.raw("stops");
      if (!raw.is_array() || raw.size() < 2 || raw.size() > 256)
        cj.fail("stops", "must be 2..256 stops [x, r, g, b] (x from 0 to 1, colours in [0, 1])");
      for (size_t i = 0; i < raw.size(); ++i) {
        const nlohmann::json& e = raw[i];
        const std::string at = "stop " + std::to_string(i) + " ";
        if (!e.is_array() || e.size() != 4) cj.fail("stops", at + "must be [x, r, g, b], got " + jsonSnippet(e));
        double v[4];
        for (int k = 0; k < 4; ++k) {
          if (!e[size_t(k)].is_number()) cj.fail("stops", at + "must be 4 numbers, got " + jsonSnippet(e));
          v[k] = e[size_t(k)].get<double>();
          if (!(v[k] >= 0.0 && v[k] <= 1.0)) cj.fail("stops", at + "has " + jsonSnippet(e[size_t(k)]) + " outside [0, 1]");
        }
        if (!stops.empty() && !(v[0] > stops.back().x)) cj.fail("stops", at + "x must increase from stop to stop");
        stops.push_back({v[0], Vec3d(v[1], v[2], v[3])});
      }
      if (stops.front().x != 0.0 || stops.back().x != 1.0) cj.fail("stops", "must run from x = 0 to x = 1");
      cj.finish();
      o.colormap = "custom";
      o.colormapStops = std::move(stops);
    } else {
      const std::string cm = j.string("colormap", 64);
      if (!ColorMap::preset(cm)) j.fail("colormap", "'" + cm + "' is not one of " + ColorMap::presetNames());
      o.colormap = cm;
      o.colormapStops.clear();
    }
  }
  if (j.has("packet")) {
    o.packet = int(j.integer("packet", 1, 8));
    if (o.packet != 1 && o.packet != 4 && o.packet != 8) j.fail("packet", "must be 1, 4 (2x2 rays) or 8 (4x2 rays)");
  }
  if (j.has("shadows")) o.shadows = *j.optBool("shadows");
  if (j.has("brick_pixels")) o.brickPixels = j.number("brick_pixels", 0.0, 64.0);
  if (j.has("labels")) {
    o.labels.clear();
    for (double v : j.numbers("labels", 0, 65536, -32768, 65535)) {
      if (v != std::floor(v)) j.fail("labels", "label values must be integers");
      o.labels.push_back(int64_t(v));
    }
  }
  if (isNull("clip_box")) {
    o.clipBox.reset();
  } else if (auto clip = j.optObject("clip_box")) {
    const std::vector<double> lo = clip->numbers("min", 3, 3, -kBig, kBig);
    const std::vector<double> hi = clip->numbers("max", 3, 3, -kBig, kBig);
    const Box3d b{{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
    if (b.lo.x > b.hi.x || b.lo.y > b.hi.y || b.lo.z > b.hi.z)
      clip->fail("min", "must be <= max on every axis (a box of zero thickness is allowed)");
    clip->finish();
    o.clipBox = b;
  }
  if (isNull("slices")) {
    o.slices.clear();
  } else if (j.has("slices")) {
    o.slices.clear();
    for (JsonObject& sj : j.objects("slices", SlicePlane::kMax)) o.slices.push_back(parseSlicePlane(sj));
  }
  o.iso.parse(j);
  o.mip.parse(j);
  o.volume.parse(j);
  o.tet.parse(j);
  o.surface.parse(j);
  o.casting.parse(j);
}

CameraDesc parseCamera(JsonObject& j) {
  CameraDesc c;
  const bool matrices = j.has("modelview") || j.has("projection");
  const bool lookAt = j.has("eye") || j.has("target");
  if (matrices && lookAt) j.fail("modelview", "give either matrices or eye/target, not both");
  if (matrices) {
    c.kind = CameraDesc::Kind::kMatrices;
    auto mv = j.optMat4("modelview");
    auto pr = j.optMat4("projection");
    if (!mv) j.fail("modelview", "is required with 'projection'");
    if (!pr) j.fail("projection", "is required with 'modelview'");
    c.modelview = *mv;
    c.projection = *pr;
    j.finish();
    return c;
  }
  c.kind = lookAt ? CameraDesc::Kind::kLookAt : CameraDesc::Kind::kAuto;
  if (lookAt) {
    auto eye = j.optVec3("eye", -kBig, kBig);
    auto target = j.optVec3("target", -kBig, kBig);
    if (!eye) j.fail("eye", "is required with 'target'");
    if (!target) j.fail("target", "is required with 'eye'");
    c.eye = *eye;
    c.target = *target;
    if (c.eye == c.target) j.fail("eye", "must differ from 'target'");
  } else {
    c.viewDirection = j.optVec3("view_direction", -kBig, kBig).value_or(c.viewDirection);
    if (glm::length(c.viewDirection) == 0.0) j.fail("view_direction", "must not be the zero vector");
    c.distanceScale = j.optNumber("distance", 1e-6, 1e6).value_or(1.0);
  }
  c.up = j.optVec3("up", -kBig, kBig).value_or(c.up);
  if (glm::length(c.up) == 0.0) j.fail("up", "must not be the zero vector");
  const std::string projection = j.optString("projection_type").value_or("perspective");
  if (projection != "perspective" && projection != "parallel")
    j.fail("projection_type", "'" + projection + "' is not one of perspective, parallel");
  c.parallel = projection == "parallel";
  c.fovYDeg = j.optNumber("fov_y_deg", 1e-3, 179.0).value_or(c.fovYDeg);
  if (auto h = j.optNumber("half_height", 1e-12, kBig)) c.parallelHalfHeight = *h;
  c.zNear = j.optNumber("near", -kBig, kBig);
  c.zFar = j.optNumber("far", -kBig, kBig);
  if (c.zNear && c.zFar && !(*c.zFar > *c.zNear)) j.fail("far", "must be greater than 'near'");
  j.finish();
  return c;
}

ParticleDesc parseParticles(JsonObject& j, const std::string& baseDir) {
  ParticleDesc p;
  p.data = dataSource(j, "data", baseDir);
  p.positions = j.optString("positions", 1024).value_or("");
  p.colorBy = j.optString("color_by", 256).value_or("");
  p.colormap = j.optString("colormap", 64).value_or(p.colormap);
  if (!ColorMap::preset(p.colormap)) j.fail("colormap", "'" + p.colormap + "' is not one of " + ColorMap::presetNames());
  if (j.has("window")) {
    const std::vector<double> w = j.numbers("window", 2, 2);
    if (!(w[0] < w[1])) j.fail("window", "needs lo < hi");
    p.windowLo = w[0];
    p.windowHi = w[1];
  }
  p.color = j.optVec3("color", 0.0, 1.0).value_or(p.color);
  p.radius = j.optNumber("radius", 0.0, 1e30).value_or(0.0);
  j.finish();
  return p;
}

SceneDesc parseScene(const json& root, const std::string& baseDir) {
  JsonObject j(root, "");
  SceneDesc s;
  for (JsonObject& o : j.objects("objects", size_t(kMaxObjects))) s.objects.push_back(parseObject(o, baseDir));
  if (s.objects.empty()) j.fail("objects", "needs at least one object");
  if (j.has("particles"))
    for (JsonObject& p : j.objects("particles", size_t(ParticleDesc::kMaxSets))) s.particles.push_back(parseParticles(p, baseDir));
  if (j.has("lights")) {
    s.lights.clear();
    for (JsonObject& l : j.objects("lights", 8)) s.lights.push_back(parseLight(l));
  }
  if (auto cam = j.optObject("camera")) s.camera = parseCamera(*cam);
  s.background = j.optVec3("background", 0.0, 1.0).value_or(s.background);
  if (j.has("size")) {
    const std::vector<double> size = j.numbers("size", 2, 2, 1, 16384);
    if (size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]))
      j.fail("size", "width and height must be integers");
    s.width = int(size[0]);
    s.height = int(size[1]);
  }
  if (auto t = j.optInteger("screen_interpolation", 0, 255)) s.screenInterpolation = int(*t);
  j.finish();
  return s;
}

json readJsonFile(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw errorf("cannot open ", what, " '", path, "'");
  try {
    return parseJsonStream(in);
  } catch (const Error& e) {
    throw errorf(what, " '", path, "' is not valid JSON: ", e.what());
  }
}

SceneDesc loadSceneFile(const std::string& path) {
  const json j = readJsonFile(path, "scene file");
  try {
    return parseScene(j, std::filesystem::path(path).parent_path().string());
  } catch (const Error& e) {
    throw errorf("scene file '", path, "': ", e.what());
  }
}

std::vector<CameraDesc> orbitCameras(const CameraDesc& base, const Vec3d& axis, int frames) {
  if (glm::length(axis) == 0.0) throw Error("orbit axis must not be the zero vector");
  if (base.kind == CameraDesc::Kind::kMatrices)
    throw Error("the orbit preset needs an auto or eye/target camera, not matrices");
  std::vector<CameraDesc> out;
  const Vec3d unitAxis = glm::normalize(axis);
  for (int i = 0; i < frames; ++i) {
    const double angle = 2.0 * 3.14159265358979323846 * double(i) / double(frames);
    const glm::dmat3 r(glm::rotate(Mat4d(1.0), angle, unitAxis));
    CameraDesc c = base;
    c.up = r * base.up;
    if (base.kind == CameraDesc::Kind::kAuto) c.viewDirection = r * base.viewDirection;
    else c.eye = base.target + r * (base.eye - base.target);
    out.push_back(c);
  }
  return out;
}

CameraPath parseCameraPath(const json& root) {
  JsonObject j(root, "");
  CameraPath path;
  if (j.has("cameras")) {
    for (JsonObject& c : j.objects("cameras", 100000)) path.cameras.push_back(parseCamera(c));
    if (path.cameras.empty()) j.fail("cameras", "needs at least one camera");
  } else if (j.has("keyframes")) {
    const int frames = int(j.integer("frames", 1, 100000));
    struct Key {
      int frame;
      CameraDesc cam;
    };
    std::vector<Key> keys;
    for (JsonObject& k : j.objects("keyframes", 10000)) {
      const int frame = int(k.integer("frame", 0, frames - 1));
      if (!keys.empty() && frame <= keys.back().frame)
        k.fail("frame", "keyframes must have increasing frame numbers");
      CameraDesc c = parseCamera(k);
      if (c.kind != CameraDesc::Kind::kLookAt) k.fail("eye", "keyframes need eye and target cameras");
      keys.push_back({frame, c});
    }
    if (keys.empty()) j.fail("keyframes", "needs at least one keyframe");
    for (int f = 0; f < frames; ++f) {
      size_t i = 0;
      while (i + 1 < keys.size() && keys[i + 1].frame <= f) ++i;
      if (i + 1 >= keys.size() || f <= keys[i].frame) {
        path.cameras.push_back(keys[i].cam);
        continue;
      }
      const double u = double(f - keys[i].frame) / double(keys[i + 1].frame - keys[i].frame);
      CameraDesc c = keys[i].cam;
      const CameraDesc& b = keys[i + 1].cam;
      c.eye = glm::mix(c.eye, b.eye, u);
      c.target = glm::mix(c.target, b.target, u);
      c.up = glm::mix(c.up, b.up, u);
      if (glm::length(c.up) == 0.0) c.up = b.up;
      c.fovYDeg = c.fovYDeg + (b.fovYDeg - c.fovYDeg) * u;
      if (c.parallelHalfHeight && b.parallelHalfHeight)
        c.parallelHalfHeight = *c.parallelHalfHeight + (*b.parallelHalfHeight - *c.parallelHalfHeight) * u;
      path.cameras.push_back(c);
    }
  } else if (j.has("preset")) {
    const std::string preset = j.string("preset");
    if (preset != "orbit") j.fail("preset", "'" + preset + "' is not one of orbit");
    const int frames = int(j.optInteger("frames", 1, 100000).value_or(50));
    const Vec3d axis = j.optVec3("axis", -kBig, kBig).value_or(Vec3d(1.0, 1.0, 0.0));
    if (glm::length(axis) == 0.0) j.fail("axis", "must not be the zero vector");
    CameraDesc base;
    if (auto c = j.optObject("camera")) base = parseCamera(*c);
    if (base.kind == CameraDesc::Kind::kMatrices) j.fail("camera", "the orbit needs an auto or eye/target camera");
    path.cameras = orbitCameras(base, axis, frames);
  } else {
    throw Error("camera path needs one of 'cameras', 'keyframes' or 'preset'");
  }
  j.finish();
  return path;
}

CameraPath loadCameraPathFile(const std::string& path) {
  const json j = readJsonFile(path, "camera path");
  try {
    return parseCameraPath(j);
  } catch (const Error& e) {
    throw errorf("camera path '", path, "': ", e.what());
  }
}

}  // namespace rs
