// raystream convert IN OUT: a data set in another layout.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "accel/brick_writer.h"
#include "accel/pyramid_cache.h"
#include "accel/tree_store.h"
#include "cli/commands.h"
#include "data/raw_writer.h"
#include "data/resample.h"
#include "data/source.h"
#include "util/args.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace {

// --bricked: one field step written as bricks, slab by slab (from the data, or upsampled).
int convertBricked(ArgParser& args, const DataSet& d, int factor, const std::string& out) {
  BrickWriteOptions opt;
  opt.brick = args.getInt("brick", 256, 4, 4096);
  if (opt.brick % 2 != 0) throw errorf("raystream convert: --brick ", opt.brick, " must be even");
  const Volume& v = *d.volume;
  const Field& field = v.field(args.get("field", ""));
  if (v.timeSteps() > 1) std::fprintf(stderr, "raystream convert: --bricked writes time step 0 of %d\n", v.timeSteps());
  std::shared_ptr<Volume> grid = factor > 1 ? upsampledGrid(v, factor) : std::make_shared<Volume>(v);
  grid->fields.clear();
  const FieldData& data = field.steps.front();
  const uint64_t rowBytes = uint64_t(grid->dims[0] * grid->dims[1]) * scalarSize(field.type);
  const SlabSource source = [&](int64_t z0, int64_t z1, void* dst) {
    if (factor > 1) upsampleSlab(v, field.name, 0, factor, z0, z1, dst);
    else std::memcpy(dst, static_cast<const uint8_t*>(data.data()) + uint64_t(z0) * rowBytes, size_t(uint64_t(z1 - z0 + 1) * rowBytes));
  };
  const BrickWriteReport r = writeBrickedVolume(*grid, field.type, field.name, source, out, opt);
  const double points = double(r.points);
  nlohmann::json report = {{"out", out}, {"dims", grid->dims}, {"bricked", true}, {"brick", opt.brick},
                           {"levels", r.levels}, {"bricks", r.bricks}, {"disk_bytes", r.diskBytes},
                           {"raw_bytes", r.rawBytes}, {"seconds", r.seconds}, {"points_per_s", points / r.seconds},
                           {"source_s", r.sourceSeconds}, {"bricks_s", r.brickSeconds},
                           {"downsample_s", r.downsampleSeconds}};
  if (args.has("json")) std::printf("%s\n", report.dump(1).c_str());
  else
    std::printf("%s: %lld x %lld x %lld points in %d levels of %lld bricks (%d^3 cells), %s on disk (%s of points and "
                "trees), %.1f s (%.0f M points/s; source %.1f s, bricks and trees %.1f s, levels %.1f s)\n",
                out.c_str(), (long long)grid->dims[0], (long long)grid->dims[1], (long long)grid->dims[2], r.levels,
                (long long)r.bricks, opt.brick, formatBytes(r.diskBytes).c_str(), formatBytes(r.rawBytes).c_str(),
                r.seconds, points / r.seconds / 1e6, r.sourceSeconds, r.brickSeconds, r.downsampleSeconds);
  return 0;
}

}  // namespace

int runConvert(int argc, char** argv) {
  ArgParser args("raystream convert", "raystream convert IN OUT [options]",
                 "Reads a grid volume in any format `raystream info` reads and writes it out.\n"
                 "OUT.json: a raw file (OUT.raw, every field and time step in its stored type) and\n"
                 "its JSON sidecar, with the grid's spacing, unit and world placement, which every\n"
                 "--data opens again (memory-mapped), and the key trees of every field step in\n"
                 "OUT.trees/ (min/max for iso surfaces, max for MIP and volume rendering), with the\n"
                 "coarse levels drawn while the camera moves and their trees, which the server\n"
                 "maps instead of building them (accel/tree_store.h).");
  args.positional("IN", std::string("the data: ") + kSupportedSources);
  args.positional("OUT", "where to write it: NAME.json (raw + sidecar)");
  args.option("max-bytes", "N", "memory budget for the data set (default: 3/4 of RAM)");
  args.option("upsample", "K", "upsample the first field K times per axis first (trilinear): big test volumes from a small one");
  args.flag("bricked", "write the out-of-core layout instead (OUT.bricks/: every level in bricks with their trees, "
                       "read brick by brick under a cache budget; level 0 streams through in slabs, so IN may be "
                       "larger than RAM, and --upsample K never holds the result)");
  args.option("brick", "N", "cells per brick and axis of --bricked (even, default 256)");
  args.option("field", "NAME", "the field --bricked writes (default: the first)");
  args.flag("no-trees", "write the data only (trees are then built at first use, in memory)");
  args.flag("json", "print one JSON object (times, sizes, trees)");
  if (!args.parse(argc, argv)) return 0;
  LoadOptions options;
  if (args.has("max-bytes")) options.maxBytes = uint64_t(args.getInt("max-bytes", 0, 1, INT32_MAX));
  const std::string in = args.get("IN"), out = args.get("OUT");
  if (!out.ends_with(".json")) throw errorf("raystream convert: OUT '", out, "' must end in .json (a raw volume's sidecar)");
  const auto t0 = std::chrono::steady_clock::now();
  DataSet d = openData(in, options);
  if (d.bricked)
    throw errorf("raystream convert: '", in, "' is out of core (bricked); convert the volume it was made from instead");
  if (!d.volume) throw errorf("raystream convert: '", in, "' is not a grid volume (meshes and surfaces are not converted)");
  const int factor = args.getInt("upsample", 1, 1, 16);
  if (args.has("bricked")) return convertBricked(args, d, factor, out);
  if (factor > 1) {
    auto up = upsample(*d.volume, "", 0, factor, options.budget());
    up->worldFromGrid = d.volume->worldFromGrid;
    up->space = d.volume->space;
    d.volume = up;
  }
  const auto t1 = std::chrono::steady_clock::now();
  const bool trees = !args.has("no-trees");
  const uint64_t bytes = writeRawVolume(*d.volume, out, trees);
  const auto t2 = std::chrono::steady_clock::now();
  const double readS = std::chrono::duration<double>(t1 - t0).count(), writeS = std::chrono::duration<double>(t2 - t1).count();
  const double points = double(d.volume->pointCount());
  nlohmann::json report = {{"out", out}, {"dims", d.volume->dims}, {"fields", d.volume->fields.size()}, {"bytes", bytes},
                           {"read_s", readS}, {"read_points_per_s", points / readS}, {"write_s", writeS},
                           {"trees", nlohmann::json::array()}, {"levels", nlohmann::json::array()}};
  if (!args.has("json"))
    std::printf("%s: %lld x %lld x %lld points, %zu field(s), %s read in %.2f s (%.0f M points/s), written in %.2f s\n",
                out.c_str(), (long long)d.volume->dims[0], (long long)d.volume->dims[1], (long long)d.volume->dims[2],
                d.volume->fields.size(), formatBytes(bytes).c_str(), readS, points / readS / 1e6, writeS);
  d.volume.reset();  // the copy in memory goes before the trees are built (huge volumes)
  if (trees) {
    // Built from the written copy (memory-mapped), as a server opening OUT would.
    const DataSet written = openData(out, options);
    for (const Field& f : written.volume->fields)
      for (size_t s = 0; s < f.steps.size(); ++s) {
        const auto build = [&](auto treeTag) {
          using Tree = typename decltype(treeTag)::type;
          const auto b0 = std::chrono::steady_clock::now();
          bool loaded = false;
          const Tree t = storedOrBuiltTree<Tree>(*written.volume, f.steps[s], &loaded);
          const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
          report["trees"].push_back({{"field", f.name}, {"step", s}, {"kind", Tree::kName}, {"bytes", t.bytes()},
                                     {"seconds", sec}, {"points_per_s", points / sec}, {"was_stored", loaded}});
          if (!args.has("json"))
            std::printf("  tree %s of '%s' step %zu: %s in %.2f s (%.0f M points/s)%s\n", Tree::kName, f.name.c_str(), s,
                        formatBytes(t.bytes()).c_str(), sec, points / sec / 1e6, loaded ? " (already stored)" : "");
        };
        visitScalar(f.type, [&](auto tag) {
          using T = decltype(tag);
          build(std::type_identity<MinMaxOptTree<T>>{});
          build(std::type_identity<MaxOptTree<T>>{});
        });
        // The coarse levels the server draws while the camera moves (accel/pyramid_cache.h):
        // averaged ones with min/max trees (iso, volume rendering), max ones with max trees (MIP).
        AccelCache cache;
        for (int level = 1; level <= pyramidLevels(*written.volume); ++level)
          for (PyramidFilter filter : {PyramidFilter::kAverage, PyramidFilter::kMax}) {
            const auto l0 = std::chrono::steady_clock::now();
            const auto lv = pyramidVolume(cache, written.volume, f.name, int(s), filter, level);
            const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - l0).count();
            const FieldData& lf = lv->fields.front().steps.front();
            const bool stored = !lv->notes.empty() && lv->notes.back().starts_with("stored in ");
            report["levels"].push_back({{"field", f.name}, {"step", s}, {"level", level}, {"filter", pyramidFilterName(filter)},
                                        {"dims", lv->dims}, {"seconds", sec}, {"was_stored", stored}});
            if (!args.has("json"))
              std::printf("  level %d (%s) of '%s' step %zu: %lld x %lld x %lld in %.2f s%s\n", level, pyramidFilterName(filter),
                          f.name.c_str(), s, (long long)lv->dims[0], (long long)lv->dims[1], (long long)lv->dims[2], sec,
                          stored ? " (already stored)" : "");
            visitScalar(f.type, [&](auto tag) {
              using T = decltype(tag);
              bool loaded = false;
              if (filter == PyramidFilter::kAverage) (void)storedOrBuiltTree<MinMaxOptTree<T>>(*lv, lf, &loaded);
              else (void)storedOrBuiltTree<MaxOptTree<T>>(*lv, lf, &loaded);
            });
          }
      }
  }
  if (args.has("json")) std::printf("%s\n", report.dump(1).c_str());
  return 0;
}

}  // namespace rs
