// Slices as 2D images (get_slice, proto/protocol.md "Slices"): the object's field on the plane
// by the slice renderer's sampler, at the object's time step or the one asked for.
// Pick and probe (issue 20, proto/protocol.md "Pick"): what lies at a pixel, found by the
// reference renderer (double precision, the same merge of objects as its frames), and the data's
// values there: a grid's fields trilinearly at the object's time step (its label at the nearest
// grid point), a tet mesh's fields linearly in the tet that holds the point (its region), a
// surface's fields at the nearest vertex of the hit (and its color_data's values at the point).
#include <algorithm>
#include <cmath>

#include "data/grid_sample.h"
#include "data/label_table.h"
#include "encode/slice_message.h"
#include "net/session.h"
#include "render/kernels/slice/slice_renderer.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/scene_builder.h"
#include "render/slice_image.h"

namespace rs {

using nlohmann::json;

namespace {

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json gridValues(const Volume& g, int timeStep, const Vec3d& p) {
  json values = json::object();
  for (const Field& f : g.fields) values[f.name] = number(sampleTrilinear(g, f.steps[size_t(std::clamp(timeStep, 0, int(f.steps.size()) - 1))], g.gridPoint(p)));
  return values;
}

}  // namespace

void Session::sendPick(const PickRequest& r) {
  const auto fail = [&](const std::string& code, const std::string& message, const std::string& field) {
    sendError(code, message, field, "pick");
  };
  std::optional<Camera> cam;
  if (r.modelview) {
    cam = Camera::fromMatrices(*r.modelview, *r.projection, r.width, r.height);
  } else {
    std::optional<CameraRequest> c;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      c = camera_;
    }
    if (!c) return fail("no_camera", "pick: no camera yet (send set_camera, or give modelview, projection and viewport)", "modelview");
    cam = Camera::fromMatrices(c->modelview, c->projection, c->width, c->height);
  }
  if (r.x > cam->width() || r.y > cam->height())
    return fail("invalid_field",
                "x, y: (" + std::to_string(r.x) + ", " + std::to_string(r.y) + ") lies outside the viewport " +
                    std::to_string(cam->width()) + " x " + std::to_string(cam->height()),
                r.x > cam->width() ? "x" : "y");
  if (pickRefsVersion_ != descVersion_) {
    // Built once per description (a surface's reference builds its BVH), not per pick.
    pickRefs_.clear();
    try {
      pickRefs_ = makeReferenceObjects(*scene_);
    } catch (const Error& e) {
      return fail("invalid_params", ctx_.access.hidePaths(e.what()), "type");
    }
    pickRefsVersion_ = descVersion_;
  }
  std::vector<const ReferenceObject*> objects;
  for (const auto& o : pickRefs_) objects.push_back(o.get());
  // Camera::ray takes the pixel's corner coordinates (its centre at +0.5).
  const RefPick hit = pickReference(objects, *cam, r.x - 0.5, r.y - 0.5);
  json reply = {{"type", "picked"}, {"x", r.x}, {"y", r.y}, {"hit", hit.object >= 0}};
  if (!r.id.is_null()) reply["id"] = r.id;
  if (hit.object >= 0) {
    // The slices of an object drawn in another mode are a reference object of their own.
    const size_t n = scene_->desc.objects.size();
    const bool onSlice = size_t(hit.object) >= n || scene_->desc.objects[size_t(hit.object)].mode == RenderMode::kSlice;
    const size_t i = size_t(hit.object) >= n ? scene_->sliceOwners()[size_t(hit.object) - n] : size_t(hit.object);
    const DataSet& d = scene_->data[i];
    const ObjectDesc& o = scene_->desc.objects[i];
    const Vec3d& p = hit.world;
    reply["object"] = i;
    reply["slice"] = onSlice;
    reply["mode"] = renderModeName(o.mode);
    reply["world"] = {p.x, p.y, p.z};
    reply["depth"] = hit.linearDepth;
    reply["value"] = number(hit.fragment.value);  // what the mode shows there (iso: the iso value; MIP: the maximum)
    if (d.volume) {
      reply["kind"] = "grid";
      if (d.volume->worldFromGrid) {  // where the point lies in the grid (its own frame)
        const Vec3d g = d.volume->gridPoint(p);
        reply["grid"] = {g.x, g.y, g.z};
      }
      reply["values"] = gridValues(*d.volume, o.timeStep, p);
      // Label maps: the label at the nearest grid point (of label_data, or the object's field).
      const Volume* lv = scene_->labelData[i] ? scene_->labelData[i].get() : (!o.labels.empty() ? d.volume.get() : nullptr);
      if (lv) {
        const Field& lf = lv == d.volume.get() ? d.volume->field(o.field) : lv->fields.front();
        const double label = sampleNearest(*lv, lf.steps.front(), lv->gridPoint(p));
        reply["label"] = number(label);
        if (lv->labelTable && std::isfinite(label)) {
          const auto it = lv->labelTable->names.find(int64_t(label));
          if (it != lv->labelTable->names.end()) reply["label_name"] = it->second;
        }
      }
    } else if (d.mesh) {
      reply["kind"] = "tetmesh";
      auto& loc = pickLocators_[d.mesh.get()];
      if (!loc) loc = std::make_shared<const TetLocator>(TetLocator::build(d.mesh));
      int32_t tet = -1;
      std::array<double, 4> w{};
      json values = json::object();
      if (loc->locate(p, tet, w)) {
        const auto& t = d.mesh->tets[size_t(tet)];
        for (const MeshField& f : d.mesh->fields) {
          double v = 0.0;
          for (int k = 0; k < 4; ++k) v += w[size_t(k)] * f.values[size_t(t[size_t(k)])];
          values[f.name] = number(v);
        }
        reply["tet"] = tet;
        if (!d.mesh->regions.empty()) reply["region"] = d.mesh->regions[size_t(tet)];
      }
      reply["values"] = values;
    } else {
      reply["kind"] = "surface";
      const TriMesh& m = *d.surface;
      size_t best = 0;
      double bestD = kInf;
      for (size_t k = 0; k < m.points.size(); ++k) {
        const double dd = glm::length(m.points[k] - p);
        if (dd < bestD) bestD = dd, best = k;
      }
      json values = json::object();
      for (const MeshField& f : m.fields) values[f.name] = number(f.values[best]);
      reply["values"] = values;  // at the nearest vertex
      reply["vertex"] = best;
      if (const auto& cv = scene_->colorData[i]) reply["color_data_values"] = gridValues(*cv, o.timeStep, p);
    }
  }
  sendJson(reply);
}

void Session::sendSlice(const SliceRequest& r) {
  const auto fail = [&](const std::string& code, const std::string& message, const std::string& field) {
    sendError(code, message, field, "get_slice");
  };
  if (size_t(r.object) >= scene_->desc.objects.size())
    return fail("invalid_field", "object: the scene has " + std::to_string(scene_->desc.objects.size()) + " objects",
                "object");
  const size_t i = size_t(r.object);
  const DataSet& d = scene_->data[i];
  if (d.surface) return fail("invalid_field", "object: slices are for grids and tet meshes; object " +
                                                  std::to_string(i) + " is a triangle surface", "object");
  ObjectDesc desc = scene_->desc.objects[i];
  if (r.time) {
    const int steps = d.volume ? d.volume->timeSteps() : 1;
    if (*r.time >= steps)
      return fail("invalid_field", "time: step " + std::to_string(*r.time) + " does not exist (" +
                                       std::to_string(steps) + " steps)", "time");
    desc.timeStep = *r.time;
  }
  SliceImage img;
  double lo = 0.0, hi = 1.0;
  bool labels = false;
  try {
    std::optional<SliceSampler> sampler;
    if (d.volume) {
      sampler.emplace(d.volume, desc);
    } else {
      sampler.emplace(tetLocatorFor(d.mesh, ctx_.accel), desc);
    }
    const SliceView view = makeSliceView(r.plane, sampler->box(), r.width, r.height, r.rect, r.up);
    img = renderSliceImage(*sampler, view);
    lo = sampler->windowLo();
    hi = sampler->windowHi();
    labels = sampler->labels();
  } catch (const Error& e) {
    return fail("invalid_field", ctx_.access.hidePaths(e.what()), r.up ? "up" : "plane");
  }
  const SliceView& v = img.view;
  std::vector<uint8_t> msg = encodeSlice(img, uint32_t(i), r.values, kWirePadding);
  json reply = {{"type", "slice"},
                {"object", r.object},
                {"viewport", {v.width, v.height}},
                {"plane", {{"point", {v.plane.point.x, v.plane.point.y, v.plane.point.z}},
                           {"normal", {v.plane.normal.x, v.plane.normal.y, v.plane.normal.z}}}},
                {"origin", {v.origin.x, v.origin.y, v.origin.z}},
                {"u", {v.u.x, v.u.y, v.u.z}},
                {"v", {v.v.x, v.v.y, v.v.z}},
                {"rect", v.rect},
                {"pixel_size", {(v.rect[2] - v.rect[0]) / v.width, (v.rect[3] - v.rect[1]) / v.height}},
                {"window", {lo, hi}},
                {"colormap", desc.colormap},
                {"labels", labels},
                {"time", desc.timeStep},
                {"samples", img.samples},
                {"values", r.values},
                {"bytes", msg.size() - kWirePadding}};
  if (v.plane.axis >= 0) reply["plane"]["axis"] = std::string(1, char('x' + v.plane.axis));
  reply["range"] = img.samples ? json::array({img.lo, img.hi}) : json(nullptr);
  if (!r.id.is_null()) reply["id"] = r.id;
  queueReplyWithBinary(reply, std::move(msg));
  ctx_.wakeNetwork();
}

}  // namespace rs
