#include "accel/pyramid_cache.h"

#include <algorithm>

#include "accel/tree_store.h"
#include "util/error.h"

namespace rs {

namespace {

// What the AccelCache holds for a level: the level's volume.
struct PyramidLevel {
  std::shared_ptr<const Volume> volume;
  uint64_t bytes() const { return volume->memory().total(); }
};

}  // namespace

int pyramidLevels(const Volume& volume) {
  std::array<int64_t, 3> d = volume.dims;
  const double finest = double(volume.pointCount());
  double total = 0.0;
  int levels = 0;
  while (levels < kMaxPyramidLevel) {
    const std::array<int64_t, 3> next{coarserPoints(d[0]), coarserPoints(d[1]), coarserPoints(d[2])};
    const double points = double(next[0]) * double(next[1]) * double(next[2]);
    if (next == d || *std::max_element(next.begin(), next.end()) < 8 || (total + points) * 7.0 > finest) break;
    total += points;
    d = next;
    ++levels;
  }
  return levels;
}

std::shared_ptr<const Volume> pyramidVolume(AccelCache& cache, const std::shared_ptr<const Volume>& volume,
                                            const std::string& field, int step, PyramidFilter filter, int level) {
  level = std::clamp(level, 0, pyramidLevels(*volume));
  if (level == 0) return volume;
  const FieldData& key = volume->fieldStep(field, step);
  const std::string name = std::string("pyramid level ") + std::to_string(level) + " (" + pyramidFilterName(filter) +
                           ") '" + volume->source + "' field '" + field + "' step " + std::to_string(step);
  const int variant = (filter == PyramidFilter::kMax ? 100 : 0) + level;
  auto entry = cache.get<PyramidLevel>(volume, key, variant, name, [&] {
    // The level below (cached too), then one more halving of its only field.
    const std::shared_ptr<const Volume> below = pyramidVolume(cache, volume, field, step, filter, level - 1);
    const int belowStep = level - 1 == 0 ? step : 0;
    const std::string belowField = level - 1 == 0 ? field : std::string();
    // A volume with a tree folder (a converted one, accel/tree_store.h) keeps its levels there
    // too: mapped when stored, else built and stored, with their own trees beside them.
    const FieldData& base = volume->fieldStep(field, step);
    const std::string kind = "level" + std::to_string(level) + "-" + pyramidFilterName(filter);
    std::shared_ptr<Volume> v;
    std::string path;
    uint64_t fp = 0;
    if (!volume->treeDir.empty()) {
      fp = fieldFingerprint(base);
      path = treeFilePath(volume->treeDir, kind.c_str(), base.type(), fp);
      v = coarserGrid(*below, filter);
      const std::array<int32_t, 3> dims{int32_t(v->dims[0]), int32_t(v->dims[1]), int32_t(v->dims[2])};
      if (auto f = loadTreeFile(path, kind.c_str(), uint32_t(scalarSize(base.type())), fp, dims);
          f && f->keyCount == uint64_t(v->pointCount())) {
        v->fields.push_back({volume->field(field).name, base.type(), {FieldData(base.type(), f->keyCount, f->keys, f->owner, true)}});
        v->notes.push_back("stored in " + path);
      } else {
        v.reset();
      }
    }
    if (!v) {
      v = downsampleVolume(*below, belowField, belowStep, filter);
      if (!path.empty()) {
        const FieldData& d = v->fields.front().steps.front();
        const std::array<int32_t, 3> dims{int32_t(v->dims[0]), int32_t(v->dims[1]), int32_t(v->dims[2])};
        try {
          saveTreeFile(path, kind.c_str(), uint32_t(scalarSize(d.type())), fp, dims, dims, d.data(), d.count());
        } catch (const Error&) {
          // a read-only folder: the level still serves this process
        }
      }
    }
    v->treeDir = volume->treeDir;
    // Its trees are listed under this name (stats, /metrics), apart from the finest's.
    v->source = volume->source + " (pyramid level " + std::to_string(level) + ")";
    return PyramidLevel{v};
  });
  return entry->volume;
}

}  // namespace rs
