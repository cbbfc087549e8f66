// The session's answers about its scene (proto/protocol.md): "opened" (objects, bounds,
// camera, fields), "summary" (value statistics, histogram, preview) and "traced" with its
// tracks, built by the worker from the loaded data.
#include <cstring>
#include <limits>
#include <random>

#include "accel/pyramid_cache.h"
#include "data/bricked_volume.h"
#include "accel/tet/tet_vector_field.h"
#include "data/advection.h"
#include "data/label_table.h"
#include "data/summary.h"
#include "encode/particle_message.h"
#include "net/replies.h"
#include "net/session.h"
#include "render/scene_json.h"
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
      // The physical frame (NIfTI qform / sform, VTK direction): world = world_from_grid * grid,
      // column major; `space` "RAS" when the file places it in scanner / template coordinates.
      if (d.volume->worldFromGrid) {
        json m = json::array();
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) m.push_back((*d.volume->worldFromGrid)[c][r]);
        obj["world_from_grid"] = m;
        const Box3d gb = d.volume->bounds();
        obj["grid_bounds"] = {{"min", {gb.lo.x, gb.lo.y, gb.lo.z}}, {"max", {gb.hi.x, gb.hi.y, gb.hi.z}}};
      }
      if (!d.volume->space.empty()) obj["space"] = d.volume->space;
      if (d.bricked) {
        // Out of core: level 0's grid and range (d.volume is the top level, for slices and picks).
        const BrickedVolume& b = *d.bricked;
        obj["dims"] = {b.grid().dims[0], b.grid().dims[1], b.grid().dims[2]};
        obj["range"] = {b.range().min, b.range().max};
        obj["bricked"] = {{"levels", b.levels()}, {"brick", b.brickSize()}, {"disk_bytes", b.bytesOnDisk()},
                          {"top_dims", {d.volume->dims[0], d.volume->dims[1], d.volume->dims[2]}},
                          {"cache_budget", b.stats().budget}};
      }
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
    if (!o.colormapStops.empty()) obj["colormap_colors"] = objectColorMap(o).hexSamples(256);
    // Label maps: the names (and where colours and names came from) of their label table.
    const Volume* labelGrid = scene_->labelData[i] ? scene_->labelData[i].get() : d.volume.get();
    if (labelGrid && labelGrid->labelTable) {
      const LabelTable& t = *labelGrid->labelTable;
      json names = json::object();
      for (const auto& [id, name] : t.names) names[std::to_string(id)] = name;
      obj["label_names"] = names;
      obj["label_table"] = {{"colors", t.colorsSource.empty() ? json(nullptr) : json(shown(t.colorsSource))},
                            {"names", t.namesSource.empty() ? json(nullptr) : json(shown(t.namesSource))}};
      if (!o.labelColors.empty())  // 256 x "rrggbb": label l takes entry l mod 256
        obj["label_colors"] = hexColors(std::vector<Vec3d>(o.labelColors.begin(), o.labelColors.end()));
    }
    obj["labels"] = o.labels;
    obj["mip_levels"] = o.mip.levels;
    if (o.windowLo && o.windowHi) obj["window"] = {*o.windowLo, *o.windowHi};
    json slices = json::array();
    for (const SlicePlane& s : o.slices) {
      if (s.axis >= 0)
        slices.push_back({{"axis", std::string(1, char('x' + s.axis))}, {"position", s.point[size_t(s.axis)]}});
      else
        slices.push_back({{"point", {s.point.x, s.point.y, s.point.z}}, {"normal", {s.normal.x, s.normal.y, s.normal.z}}});
    }
    obj["slices"] = slices;
    objects.push_back(obj);
  }
  json particles = json::array();
  for (size_t i = 0; i < scene_->particles.size(); ++i) {
    const PointSet& p = *scene_->particles[i];
    const ParticleDesc& d = scene_->desc.particles[i];
    json attrs = json::array();
    for (const PointAttribute& a : p.attributes)
      attrs.push_back({{"name", a.name}, {"components", a.components}, {"range", {a.lo, a.hi}}});
    const Box3d pb = p.bounds();
    json set = {{"data", shown(p.source)},
                {"count", p.count},
                {"steps", p.steps},
                {"times", p.times},
                {"attributes", attrs},
                {"bounds", {{"min", {pb.lo.x, pb.lo.y, pb.lo.z}}, {"max", {pb.hi.x, pb.hi.y, pb.hi.z}}}},
                {"matched_by_id", p.matchedById},
                {"color_by", d.colorBy},
                {"colormap", d.colormap},
                {"color", {d.color.x, d.color.y, d.color.z}},
                {"radius", scene_->particleRadius(i)},
                {"notes", p.notes}};
    if (!d.colorBy.empty()) {
      const auto [lo, hi] = p.channelRange(d.colorBy);
      set["range"] = {lo, hi};
      set["window"] = {d.windowLo.value_or(lo), d.windowHi.value_or(hi)};
    }
    particles.push_back(set);
  }
  const Box3d& b = scene_->bounds;
  return {{"type", "opened"},
          {"objects", objects},
          {"lights", [&] {
             json list = json::array();
             for (const Light& l : scene_->desc.lights) list.push_back(lightJson(l));
             return list;
           }()},
          {"particles", particles},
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
    // The preview's box in the world (a grid placed by a translation, as the MRI templates
    // are, moves with it; a rotated one is given by its world box).
    const Box3d b = d.volume->worldBounds();
    msg["preview"] = {{"dims", s.previewDims},
                      {"bounds", {{"min", {b.lo.x, b.lo.y, b.lo.z}}, {"max", {b.hi.x, b.hi.y, b.hi.z}}}},
                      {"data", base64Encode(s.preview.data(), s.preview.size())}};
  }
  sendJson(msg);
}

}  // namespace rs

namespace rs {

// `trace`: the tracers advected now (on the session's worker; data/advection.h), answered by
// `traced` (what was done, how the tracks ended) and one binary tracks message (RSTK,
// proto/protocol.md "Tracks": offsets, float32 world positions, float32 speeds).
void Session::sendTracks(const TraceRequest& r) {
  const auto fail = [&](const std::string& code, const std::string& message, const std::string& field) {
    sendError(code, message, field, "trace");
  };
  if (r.object >= int(scene_->data.size()))
    return fail("invalid_field", "object: the scene has " + std::to_string(scene_->data.size()) + " objects", "object");
  const DataSet& d = scene_->data[size_t(r.object)];
  if (d.surface)
    return fail("invalid_field",
                "object " + std::to_string(r.object) + " is a triangle surface: tracers need a grid's or a tet mesh's vector field",
                "object");
  std::unique_ptr<VectorField> field;
  try {
    if (d.volume) field = std::make_unique<GridVectorField>(GridVectorField::make(d.volume, r.vector));
    else field = TetVectorField::make(d.mesh, r.vector);
  } catch (const Error& e) {
    return fail("invalid_field", ctx_.access.hidePaths(e.what()), "vector");
  }
  std::vector<Vec3d> seeds = r.points;
  if (r.largest) {
    try {
      seeds = seedsAtLargest(*field, *r.largest, r.count, int(std::floor(r.options.startTime)));
    } catch (const Error& e) {
      return fail("invalid_field", "seeds.largest: " + ctx_.access.hidePaths(e.what()), "seeds.largest");
    }
  } else if (r.plane) {
    seeds = seedsOnPlane(r.box.value_or(field->bounds()), r.plane->first, r.plane->second, r.count);
    if (seeds.empty()) return fail("invalid_field", "seeds.plane: the plane does not cross the box", "seeds.plane");
  } else if (seeds.empty()) {
    const Box3d box = r.box.value_or(field->bounds());
    std::mt19937_64 rng(uint64_t(r.randomSeed));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    seeds.resize(size_t(r.count));
    for (Vec3d& p : seeds)
      for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + u(rng) * (box.hi[a] - box.lo[a]);
  }
  const auto start = Clock::now();
  std::vector<Track> tracks;
  try {
    tracks = advect(*field, seeds, r.options);
  } catch (const Error& e) {
    return fail("invalid_field", e.what(), "step_cells");
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const double dt = advectionStep(*field, r.options);
  // The binary message: header, offsets, positions, speeds.
  uint64_t points = 0;
  for (const Track& t : tracks) points += t.points.size();
  constexpr uint32_t kMagic = 0x4B545352;  // "RSTK"
  constexpr uint16_t kVersion = 1, kHeader = 32;
  const size_t bytes = kHeader + 4 * (tracks.size() + 1) + 16 * points;
  std::vector<uint8_t> msg(kWirePadding + bytes, 0);
  uint8_t* b = msg.data() + kWirePadding;
  auto put32 = [&](size_t at, uint32_t v) { std::memcpy(b + at, &v, 4); };
  auto putF = [&](size_t at, float v) { std::memcpy(b + at, &v, 4); };
  put32(0, kMagic);
  std::memcpy(b + 4, &kVersion, 2);
  std::memcpy(b + 6, &kHeader, 2);
  put32(8, uint32_t(tracks.size()));
  put32(12, uint32_t(points));
  put32(16, 1u);  // flags: bit 0, speeds follow the positions
  putF(20, float(dt));
  put32(24, uint32_t(r.options.keepEvery));
  size_t at = kHeader, xyz = kHeader + 4 * (tracks.size() + 1), speed = xyz + 12 * points;
  uint32_t offset = 0;
  json ends = {{"steps", 0}, {"left", 0}, {"not_finite", 0}, {"still", 0}};
  for (const Track& t : tracks) {
    put32(at, offset);
    at += 4;
    ends[trackEndName(t.end)] = ends[trackEndName(t.end)].get<int64_t>() + 1;
    for (size_t k = 0; k < t.points.size(); ++k) {
      const Vec3d& p = t.points[k];
      for (int c = 0; c < 3; ++c) putF(xyz + 4 * c, float(p[c]));
      xyz += 12;
      // The speed at the point, at its time (its step's, keep_every steps apart; the last
      // point of a track may be nearer the one before).
      Vec3d v(0.0);
      const double time = r.options.startTime + double(k * size_t(r.options.keepEvery)) * dt * r.options.stepTime;
      int32_t hint = -1;
      const bool ok = field->sample(p, time, v, &hint) == VectorField::Sample::kOk;
      putF(speed, ok ? float(glm::length(v)) : std::numeric_limits<float>::quiet_NaN());
      speed += 4;
    }
    offset += uint32_t(t.points.size());
  }
  put32(at, offset);
  json reply = {{"type", "traced"},
                {"object", r.object},
                {"vector", {field->component(0), field->component(1), field->component(2)}},
                {"tracers", tracks.size()},
                {"points", points},
                {"steps", r.options.steps},
                {"step_cells", r.options.stepCells},
                {"keep_every", r.options.keepEvery},
                {"dt", dt},
                {"time", r.options.startTime},
                {"max_speed", field->maxSpeed()},
                {"integrator", "rk4"},
                {"ends", ends},
                {"seconds", seconds},
                {"bytes", bytes}};
  if (!r.id.is_null()) reply["id"] = r.id;
  queueReplyWithBinary(reply, std::move(msg));
  ctx_.wakeNetwork();
}

void Session::queueReplyWithBinary(const json& reply, std::vector<uint8_t> binary) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  queueJsonLocked(reply);
  OutMessage m;
  m.binary = true;
  m.bytes = std::move(binary);
  out_.push_back(std::move(m));
}

}  // namespace rs

namespace rs {

void Session::sendParticles(const ParticlesRequest& r) {
  const auto fail = [&](const std::string& code, const std::string& message, const std::string& field) {
    sendError(code, message, field, "get_particles");
  };
  if (r.set >= int(scene_->particles.size()))
    return fail("invalid_field", "set: the scene has " + std::to_string(scene_->particles.size()) + " particle sets", "set");
  const PointSet& p = *scene_->particles[size_t(r.set)];
  const ParticleDesc& d = scene_->desc.particles[size_t(r.set)];
  for (int s : r.steps)
    if (s >= p.steps)
      return fail("invalid_field", "steps: step " + std::to_string(s) + " does not exist (" + std::to_string(p.steps) + " steps)",
                  "steps");
  const std::string colorBy = r.colorBy.value_or(d.colorBy);
  std::pair<double, double> range{0.0, 0.0};
  try {
    range = p.channelRange(colorBy);
  } catch (const Error& e) {
    return fail("invalid_field", "color_by: " + ctx_.access.hidePaths(e.what()), "color_by");
  }
  ParticleEncoding enc;
  enc.count = r.maxCount;
  enc.float32 = r.float32;
  enc.positions = r.positions;
  if (!r.positions && colorBy.empty())
    return fail("invalid_field", "positions: false needs values (the set has no color_by; name one)", "positions");
  enc.valueLo = range.first;
  enc.valueHi = range.second;
  for (int s : r.steps) {
    ParticleMessageInfo info;
    std::vector<uint8_t> msg = encodeParticles(p, uint32_t(r.set), s, p.channel(colorBy, s), enc, kWirePadding, info);
    json reply = {{"type", "particles"},
                  {"set", r.set},
                  {"step", s},
                  {"time", p.times[size_t(s)]},
                  {"count", std::min(r.maxCount == 0 ? p.count : r.maxCount, p.count)},
                  {"total", p.count},
                  {"color_by", colorBy},
                  {"encoding", r.float32 ? "float32" : "uint16"},
                  {"positions", r.positions},
                  {"max_error", {info.maxError.x, info.maxError.y, info.maxError.z}},
                  {"bytes", info.bytes}};
    if (!colorBy.empty()) {
      reply["range"] = {range.first, range.second};
      reply["value_max_error"] = info.valueMaxError;
    }
    if (!r.id.is_null()) reply["id"] = r.id;
    queueReplyWithBinary(reply, std::move(msg));
  }
  ctx_.wakeNetwork();
}

}  // namespace rs
