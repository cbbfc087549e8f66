// The session's answers about its scene (proto/protocol.md): "opened" (objects, bounds,
// camera, fields) and "summary" (value statistics, histogram, preview), built by the worker
// from the loaded data.
#include "accel/pyramid_cache.h"
#include "data/summary.h"
#include "net/replies.h"
#include "net/session.h"
#include "render/kernels/grid/grid_object.h"
#include "render/kernels/surface/surface_kernels.h"
#include "util/base64.h"

namespace rs {

using nlohmann::json;

json Session::openedMessage(int width, int height) const {
  const Camera cam = resolveCamera(scene_->desc.camera, scene_->bounds, width, height);
  json objects = json::array();
  // Paths as the client named them: relative to the data root ("<scenes>/..." beside a scene).
  const auto shown = [&](std::string path) {
    if (path.rfind(ctx_.access.root() + "/", 0) == 0) return path.substr(ctx_.access.root().size() + 1);
    return ctx_.access.hidePaths(path);
  };
  for (size_t i = 0; i < scene_->data.size(); ++i) {
    const DataSet& d = scene_->data[i];
    const ObjectDesc& o = scene_->desc.objects[i];
    json obj = {{"data", shown(d.source())},
                {"mode", renderModeName(o.mode)},
                {"renderer", scene_->renderers[i]->describe()}};
    if (d.volume) {
      const FieldData& f = d.volume->fieldStep(o.field, o.timeStep);
      obj["kind"] = dataKindName(DataKind::kGrid);
      obj["dims"] = {d.volume->dims[0], d.volume->dims[1], d.volume->dims[2]};
      obj["type"] = scalarName(f.type());
      obj["range"] = {f.range().min, f.range().max};
      obj["time_steps"] = d.volume->timeSteps();
      obj["accel"] = accelName(resolveGridAccel(o));
      if (const auto& lv = scene_->labelData[i]) obj["label_data"] = shown(lv->source);
    } else if (d.surface) {
      obj["kind"] = dataKindName(DataKind::kSurface);
      obj["triangles"] = d.surface->triangleCount();
      obj["points"] = d.surface->points.size();
      if (!d.surface->fields.empty()) {
        const ValueRange r = d.surface->field(o.field).range();
        obj["range"] = {r.min, r.max};
      }
      obj["accel"] = "embree-bvh";
      if (const auto& cm = scene_->colorMesh[i]) {
        obj["color_data"] = shown(cm->source);
        obj["time_steps"] = 1;
        const ValueRange r = cm->field(o.tet.colorField).range();
        obj["range"] = {r.min, r.max};
        obj["color_interpolation"] = o.surface.nearest ? "nearest" : "linear";
      }
      if (const auto& cv = scene_->colorData[i]) {
        obj["color_data"] = shown(cv->source);
        obj["time_steps"] = cv->timeSteps();
        const FieldData& f = cv->fieldStep(o.tet.colorField, o.timeStep);
        obj["range"] = {f.range().min, f.range().max};
        obj["color_interpolation"] = o.surface.nearest ? "nearest" : "linear";
        if (o.mode == RenderMode::kCasting) {
          json bins = json::array();
          for (int b = 0; b < CastingOptions::kBins; ++b)
            if (o.casting.regionMask & (1u << b)) bins.push_back(b);
          obj["casting"] = {{"metal_field", cv->field(o.casting.metalField).name},
                            {"metal_iso", castingMetalIso(*cv, o)},
                            {"mold_opacity", o.casting.moldOpacity},
                            {"value_regions", bins},
                            {"bins", CastingOptions::kBins}};
        }
      }
    } else {
      const ValueRange r = d.mesh->field(o.field).range();
      obj["kind"] = dataKindName(DataKind::kTetMesh);
      obj["tets"] = d.mesh->tetCount();
      obj["points"] = d.mesh->points.size();
      obj["range"] = {r.min, r.max};
      obj["accel"] = "skd-tree";
      obj["has_regions"] = !d.mesh->regions.empty();
    }
    // The object's view parameters as the server holds them (after the scene's values).
    obj["iso"] = o.iso.value;
    obj["colormap"] = o.colormap;
    obj["labels"] = o.labels;
    obj["mip_levels"] = o.mip.levels;
    if (o.windowLo && o.windowHi) obj["window"] = {*o.windowLo, *o.windowHi};
    objects.push_back(obj);
  }
  const Box3d& b = scene_->bounds;
  return {{"type", "opened"},
          {"objects", objects},
          {"bounds", {{"min", {b.lo.x, b.lo.y, b.lo.z}}, {"max", {b.hi.x, b.hi.y, b.hi.z}}}},
          {"background", {scene_->desc.background.x, scene_->desc.background.y, scene_->desc.background.z}},
          {"camera",
           {{"modelview", matrixJson(cam.eyeFromWorld())},
            {"projection", matrixJson(cam.clipFromEye())},
            {"viewport", {width, height}}}}};
}

namespace {

// A field's summary, computed once per field step and preview size and shared by every
// session like the trees (a warm page load does not wait for a pass over the data).
struct CachedSummary {
  FieldSummary summary;
  uint64_t bytes() const { return sizeof(FieldSummary) + summary.preview.size() + 4 * summary.labels.size(); }
};

FieldSummary cachedGridSummary(AccelCache& cache, const std::shared_ptr<const Volume>& volume,
                                      const FieldData& field, int preview) {
  auto entry = cache.get<CachedSummary>(volume, field, preview, "summary (preview " + std::to_string(preview) + ") '" +
                                                                     volume->source + "'",
                                        [&] { return CachedSummary{summarizeGridField(*volume, field, preview)}; });
  return entry->summary;
}

}  // namespace

void Session::sendSummary(const SummaryRequest& r) {
  if (r.object >= int(scene_->data.size()))
    return sendError("invalid_field",
                     "object: the scene has " + std::to_string(scene_->data.size()) + " objects", "object",
                     "get_summary");
  const DataSet& d = scene_->data[size_t(r.object)];
  const ObjectDesc& o = scene_->desc.objects[size_t(r.object)];
  json msg = {{"type", "summary"}, {"object", r.object}};
  FieldSummary s;
  if (d.volume) {
    const FieldData& f = d.volume->fieldStep(o.field, o.timeStep);
    s = cachedGridSummary(ctx_.accel, d.volume, f, r.preview);
    msg["kind"] = "grid";
    msg["scalar_type"] = scalarName(f.type());
  } else if (d.surface) {
    // A surface without fields has no values: an empty summary (the page shows no colour bar).
    if (!d.surface->fields.empty()) s = summarizeValues(d.surface->field(o.field).values);
    else s.range.min = s.range.max = 0.0;
    msg["kind"] = "surface";
    msg["scalar_type"] = "float32";
  } else {
    s = summarizeValues(d.mesh->field(o.field).values);
    msg["kind"] = "tetmesh";
    msg["scalar_type"] = "float32";
    if (!d.mesh->regions.empty()) {
      std::vector<int32_t> regions = d.mesh->regions;
      std::sort(regions.begin(), regions.end());
      regions.erase(std::unique(regions.begin(), regions.end()), regions.end());
      if (regions.size() > 1024) regions.resize(1024);
      msg["regions"] = regions;
    }
  }
  json fields = json::array();
  if (d.volume)
    for (const auto& f : d.volume->fields) fields.push_back(f.name);
  else
    for (const auto& f : d.surface ? d.surface->fields : d.mesh->fields) fields.push_back(f.name);
  msg["fields"] = fields;
  if (d.volume) msg["field"] = d.volume->field(o.field).name;
  else if (d.mesh) msg["field"] = d.mesh->field(o.field).name;
  else msg["field"] = d.surface->fields.empty() ? "" : d.surface->field(o.field).name;
  msg["range"] = {s.range.min, s.range.max};
  msg["histogram"] = {{"lo", s.range.min}, {"hi", s.range.max}, {"counts", s.histogram}};
  if (const auto& lv = scene_->labelData[size_t(r.object)]) {
    // label + intensity: the toggles are label_data's labels
    const FieldSummary ls = cachedGridSummary(ctx_.accel, lv, checkLabelData(*d.volume, *lv, o), 0);
    if (ls.hasLabels) msg["labels"] = ls.labels;
    msg["label_data"] = true;
  } else if (s.hasLabels) {
    msg["labels"] = s.labels;
  }
  if (!s.preview.empty()) {
    const Box3d b = d.volume->bounds();
    msg["preview"] = {{"dims", s.previewDims},
                      {"bounds", {{"min", {b.lo.x, b.lo.y, b.lo.z}}, {"max", {b.hi.x, b.hi.y, b.hi.z}}}},
                      {"data", base64Encode(s.preview.data(), s.preview.size())}};
  }
  sendJson(msg);
}

}  // namespace rs
