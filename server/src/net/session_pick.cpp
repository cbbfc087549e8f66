// Pick and probe (issue 20, proto/protocol.md "Pick"): what lies at a pixel, found by the
// reference renderer (double precision, the same merge of objects as its frames), and the data's
// values there: a grid's fields trilinearly at the object's time step (its label at the nearest
// grid point), a tet mesh's fields linearly in the tet that holds the point (its region), a
// surface's fields at the nearest vertex of the hit (and its color_data's values at the point).
#include <algorithm>
#include <cmath>

#include "net/session.h"
#include "render/scene_builder.h"

namespace rs {

using nlohmann::json;

namespace {

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Trilinear value of a grid field at p (NaN outside or where a corner is not finite).
double trilinear(const Volume& g, const FieldData& f, const Vec3d& p) {
  int64_t c[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    const auto& pl = g.planes[size_t(a)];
    if (!(p[a] >= pl.front() && p[a] <= pl.back())) return std::numeric_limits<double>::quiet_NaN();
    int64_t k = int64_t(std::upper_bound(pl.begin(), pl.end(), p[a]) - pl.begin()) - 1;
    k = std::clamp<int64_t>(k, 0, g.dims[size_t(a)] - 2);
    c[a] = k;
    w[a] = (p[a] - pl[size_t(k)]) / (pl[size_t(k) + 1] - pl[size_t(k)]);
  }
  double sum = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const uint64_t i = uint64_t((c[0] + dx) + g.dims[0] * ((c[1] + dy) + g.dims[1] * (c[2] + dz)));
    const double v = f.valueAt(i);
    if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    sum += v * (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
  }
  return sum;
}

// The value at the grid point nearest p (labels are not interpolated).
double nearestValue(const Volume& g, const FieldData& f, const Vec3d& p) {
  uint64_t idx[3];
  for (int a = 0; a < 3; ++a) {
    const auto& pl = g.planes[size_t(a)];
    const auto it = std::lower_bound(pl.begin(), pl.end(), p[a]);
    size_t k = size_t(it - pl.begin());
    if (k == pl.size() || (k > 0 && p[a] - pl[k - 1] < pl[k] - p[a])) k = k > 0 ? k - 1 : 0;
    idx[a] = k;
  }
  return f.valueAt(idx[0] + uint64_t(g.dims[0]) * (idx[1] + uint64_t(g.dims[1]) * idx[2]));
}

json gridValues(const Volume& g, int timeStep, const Vec3d& p) {
  json values = json::object();
  for (const Field& f : g.fields) values[f.name] = number(trilinear(g, f.steps[size_t(std::clamp(timeStep, 0, int(f.steps.size()) - 1))], p));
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
    const size_t i = size_t(hit.object);
    const DataSet& d = scene_->data[i];
    const ObjectDesc& o = scene_->desc.objects[i];
    const Vec3d& p = hit.world;
    reply["object"] = hit.object;
    reply["mode"] = renderModeName(o.mode);
    reply["world"] = {p.x, p.y, p.z};
    reply["depth"] = hit.linearDepth;
    reply["value"] = number(hit.fragment.value);  // what the mode shows there (iso: the iso value; MIP: the maximum)
    if (d.volume) {
      reply["kind"] = "grid";
      reply["values"] = gridValues(*d.volume, o.timeStep, p);
      // Label maps: the label at the nearest grid point (of label_data, or the object's field).
      const Volume* lv = scene_->labelData[i] ? scene_->labelData[i].get() : (!o.labels.empty() ? d.volume.get() : nullptr);
      if (lv) {
        const Field& lf = lv == d.volume.get() ? d.volume->field(o.field) : lv->fields.front();
        reply["label"] = number(nearestValue(*lv, lf.steps.front(), p));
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

}  // namespace rs
