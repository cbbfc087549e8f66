#include "accel/tree_store.h"
#include "render/kernels/grid/grid_factory.h"

#include <array>
#include <cmath>
#include <functional>

#include "accel/accel_cache.h"
#include "accel/pyramid_cache.h"
#include "render/shading/colormap.h"

#include "render/kernels/grid/grid_dda_kernels.h"
#include "render/kernels/grid/grid_object.h"
#include "render/kernels/grid/grid_tree_kernels.h"
#include "render/kernels/grid/grid_volume_kernels.h"
#include "render/kernels/kernel_isa.h"

namespace rs {
namespace {

std::string treeName(const char* tree, const ObjectDesc& desc, ScalarType type) {
  std::string s = std::string("grid-") + renderModeName(desc.mode) + "/" + tree + " " + scalarName(type);
  if (desc.mode != RenderMode::kMip) s += desc.packet == 1 ? " single" : " packet" + std::to_string(desc.packet);
  return s;
}

std::string cacheName(const char* tree, const Volume& v, const ObjectDesc& d, ScalarType type) {
  return std::string(tree) + " " + scalarName(type) + " '" + v.source + "' field '" + d.field + "' step " +
         std::to_string(d.timeStep);
}

template <typename T>
std::unique_ptr<ObjectRenderer> makeTreeRenderer(std::shared_ptr<const Volume> volume, const FieldData& field,
                                                 const ObjectDesc& desc, const std::vector<Light>& lights,
                                                 AccelCache& cache, AccelKind accel) {
  const SurfaceKind kind = surfaceKindOf(desc.mode);
  const ScalarType type = field.type();
  auto scalarSurface = [&](auto treeTag) -> std::unique_ptr<ObjectRenderer> {
    using Tree = typename decltype(treeTag)::type;
    auto tree = cache.get<Tree>(volume, field, 0, cacheName(Tree::kName, *volume, desc, type),
                                [&] { return storedOrBuiltTree<Tree>(*volume, field); });
    ScalarCorners<T> corners;
    corners.view = GridView<T>(field.as<T>(), *volume);
    auto k = std::make_unique<GridTreeSurface<T, Tree, ScalarCorners<T>>>(
        volume, desc, lights, tree, corners, surfaceQuery<T>(kind, desc.iso.value), float(desc.iso.value),
        treeName(Tree::kName, desc, type));
    return k;
  };
  auto mip = [&](auto treeTag) -> std::unique_ptr<ObjectRenderer> {
    using Tree = typename decltype(treeTag)::type;
    auto tree = cache.get<Tree>(volume, field, 0, cacheName(Tree::kName, *volume, desc, type),
                                [&] { return storedOrBuiltTree<Tree>(*volume, field); });
    return std::make_unique<GridTreeMip<T, Tree>>(volume, field, desc, lights, tree, treeName(Tree::kName, desc, type));
  };
  switch (accel) {
    case AccelKind::kMinMax:
      if (desc.mode == RenderMode::kMip) return mip(std::type_identity<MinMaxTree<T>>{});
      return scalarSurface(std::type_identity<MinMaxTree<T>>{});
    case AccelKind::kMinMaxOpt:
      if (desc.mode == RenderMode::kMip) return mip(std::type_identity<MinMaxOptTree<T>>{});
      return scalarSurface(std::type_identity<MinMaxOptTree<T>>{});
    case AccelKind::kMaxOpt:
      if (desc.mode == RenderMode::kMip) return mip(std::type_identity<MaxOptTree<T>>{});
      if (desc.mode == RenderMode::kSemiIsoAbove) return scalarSurface(std::type_identity<MaxOptTree<T>>{});
      throw errorf("accel 'max-opt' keeps only maxima: it serves semi-iso-above and mip, not '",
                   renderModeName(desc.mode), "' (use minmax-opt or minmax)");
    case AccelKind::kBit: {
      if (desc.mode == RenderMode::kMip) throw Error("accel 'bit' serves iso and semi iso modes, not mip");
      const BitQuery meaning = kind == SurfaceKind::kIso     ? BitQuery::kSurface
                               : kind == SurfaceKind::kAbove ? BitQuery::kAnyOne
                                                             : BitQuery::kAnyZero;
      auto tree = cache.get<BitTree>(volume, field, int(meaning), cacheName("bit", *volume, desc, type),
                                     [&] { return BitTree(*volume, field, meaning); });
      BitCorners corners;
      corners.tree = tree.get();
      for (int a = 0; a < 3; ++a) corners.n[a] = volume->dims[size_t(a)];
      return std::make_unique<GridTreeSurface<T, BitTree, BitCorners>>(
          volume, desc, lights, tree, corners, true, 0.5f, treeName("bit", desc, type));
    }
    case AccelKind::kBitmask: {
      if constexpr (std::is_floating_point_v<T>) {
        throw Error("accel 'bitmask' needs an integer label field, not float32");
      } else {
        if (desc.labels.empty()) throw Error("accel 'bitmask' needs 'labels' (the label values to show)");
        if (desc.mode == RenderMode::kMip) throw Error("labels are shown as iso or semi iso surfaces, not mip");
        auto tree = cache.get<BitmaskTree<T>>(volume, field, 0, cacheName("bitmask", *volume, desc, type),
                                              [&] { return BitmaskTree<T>(*volume, field); });
        LabelSelection selection = tree->select(desc.labels);
        LabelCorners<T> corners;
        corners.data = field.as<T>();
        for (int a = 0; a < 3; ++a) corners.n[a] = volume->dims[size_t(a)];
        auto k = std::make_unique<GridTreeSurface<T, BitmaskTree<T>, LabelCorners<T>>>(
            volume, desc, lights, tree, corners, std::move(selection), 0.5f, treeName("bitmask", desc, type));
        return k;
      }
    }
    default:
      throw errorf("accel '", accelName(accel), "' is not a grid tree");
  }
}

// The object with the default transfer function (from the field's histogram, cached)
// when volume mode has no points.
ObjectDesc withDefaultTransferFunction(const std::shared_ptr<const Volume>& volume, const FieldData& field,
                                       const ObjectDesc& desc, AccelCache& cache) {
  ObjectDesc resolved = desc;
  if (desc.mode != RenderMode::kVolume || !desc.volume.transferFunction.points.empty()) return resolved;
  struct DefaultTf {
    TransferFunction tf;
    uint64_t bytes() const { return sizeof(*this) + tf.points.size() * sizeof(TransferFunction::Point); }
  };
  // Keyed by window and colour map: the default depends on both.
  double lo, hi;
  valueWindow(field.range(), desc, lo, hi);
  const std::string key = "default-tf " + desc.colormap + " " + std::to_string(lo) + " " + std::to_string(hi) + " " +
                          std::to_string(desc.volume.transferFunction.unitDistance);
  const int variant = int(std::hash<std::string>{}(key) & 0x3fffffff);
  auto d = cache.get<DefaultTf>(volume, field, variant, cacheName("default-tf", *volume, desc, field.type()),
                                [&] { return DefaultTf{defaultGridTransferFunction(field, desc)}; });
  resolved.volume.transferFunction = d->tf;
  return resolved;
}

// Label volumes: the bitmask tree of the label field (skipping unselected labels) or, with
// accel none, the same sampler entering every node; intensity from the object's own field
// when the labels come from label_data.
template <typename TL>
std::unique_ptr<ObjectRenderer> makeLabelVolumeRenderer(std::shared_ptr<const Volume> volume, const FieldData& field,
                                                        std::shared_ptr<const Volume> labelVolume,
                                                        const FieldData& labels, const ObjectDesc& desc,
                                                        const std::vector<Light>& lights, AccelCache& cache) {
  const AccelKind accel = desc.accel == AccelKind::kAuto ? AccelKind::kBitmask : desc.accel;
  if (accel != AccelKind::kBitmask && accel != AccelKind::kNone)
    throw errorf("label volumes use accel bitmask (or none), not '", accelName(accel), "'");
  const bool skip = accel == AccelKind::kBitmask;
  ObjectDesc named = desc;
  named.field = labelVolume == volume ? desc.field : "";
  auto tree = cache.get<BitmaskTree<TL>>(labelVolume, labels, 0, cacheName("bitmask", *labelVolume, named, labels.type()),
                                         [&] { return BitmaskTree<TL>(*labelVolume, labels); });
  const std::string name = std::string("grid-volume/labels") + (labelVolume == volume ? "" : "+intensity") + " " +
                           scalarName(labels.type()) + (skip ? " bitmask skipping" : " every node");
  if (labelVolume == volume)
    return std::make_unique<GridLabelVolume<TL, TL>>(volume, labels, nullptr, desc, lights, tree, skip, name);
  const ObjectDesc resolved = withDefaultTransferFunction(volume, field, desc, cache);
  return visitScalar(field.type(), [&](auto tag) -> std::unique_ptr<ObjectRenderer> {
    using TI = decltype(tag);
    return std::make_unique<GridLabelVolume<TL, TI>>(volume, labels, &field, resolved, lights, tree, skip,
                                                     name + " " + scalarName(field.type()));
  });
}

// Volume rendering and x-ray: the max tree skips what lies below the visible range (the
// usual case: background transparent); min/max trees also what lies above it; accel none
// runs the same sampler through every cell.
template <typename T>
std::unique_ptr<ObjectRenderer> makeVolumeRenderer(std::shared_ptr<const Volume> volume, const FieldData& field,
                                                   const ObjectDesc& desc, const std::vector<Light>& lights,
                                                   AccelCache& cache, AccelKind accel) {
  const ScalarType type = field.type();
  const ObjectDesc resolved = withDefaultTransferFunction(volume, field, desc, cache);
  auto with = [&](auto treeTag, bool skip) -> std::unique_ptr<ObjectRenderer> {
    using Tree = typename decltype(treeTag)::type;
    std::shared_ptr<const Tree> tree;  // no skipping: one span over the grid, no tree
    if (skip)
      tree = cache.get<Tree>(volume, field, 0, cacheName(Tree::kName, *volume, desc, type),
                             [&] { return storedOrBuiltTree<Tree>(*volume, field); });
    const std::string name = std::string("grid-") + renderModeName(desc.mode) + "/" +
                             (skip ? Tree::kName : "none") + " " + scalarName(type) +
                             (skip ? " skipping" : " every cell") +
                             (resolved.volume.preintegrated && desc.mode == RenderMode::kVolume ? " preintegrated" : "");
    return std::make_unique<GridTreeVolume<T, Tree>>(volume, field, resolved, lights, tree, skip, name);
  };
  switch (accel) {
    case AccelKind::kNone: return with(std::type_identity<MaxOptTree<T>>{}, false);
    case AccelKind::kMaxOpt: return with(std::type_identity<MaxOptTree<T>>{}, true);
    case AccelKind::kMinMaxOpt: return with(std::type_identity<MinMaxOptTree<T>>{}, true);
    case AccelKind::kMinMax: return with(std::type_identity<MinMaxTree<T>>{}, true);
    default:
      throw errorf("accel '", accelName(accel), "' does not serve mode '", renderModeName(desc.mode),
                   "' (use auto, max-opt, minmax-opt, minmax, or none)");
  }
}

}  // namespace

// The factories of this ISA's compilation (kernel_isa.h); grid_factory.h's dispatch to them.
namespace {

std::unique_ptr<ObjectRenderer> gridRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                             const std::vector<Light>& lights, AccelCache& cache,
                                             std::shared_ptr<const Volume> labelVolume) {
  const FieldData& field = volume->fieldStep(desc.field, desc.timeStep);
  requireModeFor(desc.mode, DataKind::kGrid);
  if (!desc.labelData.empty() && !labelVolume) throw Error("label_data is not loaded");  // a caller's bug
  if (labelVolume && desc.mode != RenderMode::kVolume)
    throw errorf("label_data colours volume rendering (mode volume), not mode '", renderModeName(desc.mode), "'");
  if (desc.mode == RenderMode::kVolume && (!desc.labels.empty() || labelVolume)) {
    if (desc.labels.empty()) throw Error("label_data needs 'labels' (the label values to show)");
    const std::shared_ptr<const Volume> lv = labelVolume ? labelVolume : volume;
    const FieldData& labels = labelVolume ? checkLabelData(*volume, *labelVolume, desc) : field;
    if (labels.type() == ScalarType::kFloat32)
      throw Error("labels in volume mode need an integer label field, not float32 (or give label_data)");
    return visitScalar(labels.type(), [&](auto tag) -> std::unique_ptr<ObjectRenderer> {
      using TL = decltype(tag);
      if constexpr (std::is_floating_point_v<TL>) {
        throw Error("labels must be integers");
      } else {
        return makeLabelVolumeRenderer<TL>(volume, field, lv, labels, desc, lights, cache);
      }
    });
  }
  if (desc.mode == RenderMode::kVolume || desc.mode == RenderMode::kXray || desc.mode == RenderMode::kAverage) {
    if (!desc.labels.empty())
      throw errorf("labels are shown as iso or semi iso surfaces or in mode volume; mode '",
                   renderModeName(desc.mode), "' renders the values");
    return visitScalar(field.type(), [&](auto tag) {
      return makeVolumeRenderer<decltype(tag)>(volume, field, desc, lights, cache, resolveGridAccel(desc));
    });
  }
  if (desc.packet != 1 && desc.packet != 4 && desc.packet != 8)
    throw errorf("packet ", desc.packet, " is not one of 1, 4 (2x2), 8 (4x2)");
  const AccelKind accel = resolveGridAccel(desc);
  if (!desc.labels.empty() && accel != AccelKind::kBitmask && accel != AccelKind::kNone)
    throw errorf("objects with 'labels' use accel bitmask (or none), not '", accelName(accel), "'");
  if (accel == AccelKind::kNone) {
    if (!desc.labels.empty()) throw Error("labels need the bitmask tree (accel auto or bitmask)");
    return makeGridDdaRenderer(volume, field, desc, lights);
  }
  return visitScalar(field.type(), [&](auto tag) {
    return makeTreeRenderer<decltype(tag)>(volume, field, desc, lights, cache, accel);
  });
}

std::unique_ptr<ObjectRenderer> gridLevelRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                                  const std::vector<Light>& lights, AccelCache& cache, int level) {
  if (level <= 0) return gridRenderer(std::move(volume), desc, lights, cache, nullptr);
  if (!desc.labels.empty() || !desc.labelData.empty())
    throw Error("objects with labels or label_data have no pyramid levels (labels do not average)");
  ObjectDesc v = desc;
  const FieldData& fine = volume->fieldStep(desc.field, desc.timeStep);
  double lo, hi;
  valueWindow(fine.range(), desc, lo, hi);
  v.windowLo = lo;
  v.windowHi = hi;
  if (desc.mode == RenderMode::kVolume && v.volume.transferFunction.points.empty())
    v.volume.transferFunction = defaultGridTransferFunction(fine, desc);
  // Average levels for every mode, MIP too: max levels keep every maximum but brighten the
  // whole picture (level 2 is the max of 7^3 points), 16 dB against the full frame where
  // average levels give 22 dB (tests/bench/RESULTS.md, interaction under a time budget).
  const std::shared_ptr<const Volume> data =
      pyramidVolume(cache, volume, desc.field, desc.timeStep, PyramidFilter::kAverage, level);
  v.timeStep = 0;
  v.volume.sampleStep = desc.volume.sampleStep * volume->minCellSize() * double(1 << level) / data->minCellSize();
  return gridRenderer(data, v, lights, cache, nullptr);
}

}  // namespace
}  // namespace rs

extern "C" const rs::kernels::GridEntries RS_KERNEL_ENTRY(rs_grid_kernels_) = {&rs::gridRenderer,
                                                                              &rs::gridLevelRenderer};
