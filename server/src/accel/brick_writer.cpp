#include "accel/brick_writer.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <type_traits>

#include <nlohmann/json.hpp>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <zstd.h>

#include "accel/grid/grid_trees.h"
#include "data/pyramid.h"
#include "data/raw_writer.h"
#include "util/error.h"

namespace rs {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::vector<uint8_t> compress(const void* head, size_t headBytes, const void* data, size_t bytes, int level) {
  std::vector<uint8_t> in;
  const void* src = data;
  size_t n = bytes;
  if (headBytes) {  // a tree: its head and keys in one frame
    in.resize(headBytes + bytes);
    std::memcpy(in.data(), head, headBytes);
    std::memcpy(in.data() + headBytes, data, bytes);
    src = in.data();
    n = in.size();
  }
  std::vector<uint8_t> out(ZSTD_compressBound(n));
  ZSTD_CCtx* c = ZSTD_createCCtx();
  ZSTD_CCtx_setParameter(c, ZSTD_c_compressionLevel, level);
  ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1);
  const size_t r = ZSTD_compress2(c, out.data(), out.size(), src, n);
  ZSTD_freeCCtx(c);
  if (ZSTD_isError(r)) throw errorf("zstd: ", ZSTD_getErrorName(r));
  out.resize(r);
  out.shrink_to_fit();  // a row's records wait in memory until they are written: no slack
  return out;
}

struct Record {
  std::vector<uint8_t> data, minmax, max;
  double min = 0.0, maxValue = 0.0;
  uint64_t rawBytes = 0;
};

template <typename Tree>
std::vector<uint8_t> treeFrame(const Volume& v, const FieldData& f, int level, uint64_t& raw) {
  const Tree t(v, f);
  const auto s = t.stored();
  BrickTreeHead h{};
  for (int a = 0; a < 3; ++a) {
    h.cells[a] = s.cells[size_t(a)];
    h.padded[a] = s.padded[size_t(a)];
  }
  h.keyCount = s.count;
  raw += sizeof h + s.count * sizeof(typename Tree::Key);
  return compress(&h, sizeof h, s.keys, s.count * sizeof(typename Tree::Key), level);
}

// One level's file: header and index first (the index written last), records in order.
class LevelWriter {
 public:
  LevelWriter(const std::string& path, int level, ScalarType type, int brick, const BrickLevelGrid& g)
      : path_(path), tmp_(path + ".tmp"), out_(tmp_, std::ios::binary | std::ios::trunc) {
    if (!out_) throw errorf("cannot write '", tmp_, "'");
    std::memcpy(h_.magic, kBrickMagic, 8);
    h_.version = kBrickVersion;
    h_.level = uint32_t(level);
    h_.type = uint32_t(type);
    h_.brick = uint32_t(brick);
    for (int a = 0; a < 3; ++a) {
      h_.dims[a] = g.dims[size_t(a)];
      h_.bricks[a] = uint32_t(g.bricks[size_t(a)]);
    }
    index_.resize(size_t(g.brickCount()));
    offset_ = sizeof h_ + index_.size() * sizeof(BrickIndexEntry);
    out_.seekp(std::streamoff(offset_));
  }
  void add(int64_t b, const Record& r) {
    BrickIndexEntry& e = index_[size_t(b)];
    e.offset = offset_;
    e.dataBytes = r.data.size();
    e.minmaxBytes = r.minmax.size();
    e.maxBytes = r.max.size();
    e.min = r.min;
    e.max = r.maxValue;
    for (const auto* v : {&r.data, &r.minmax, &r.max}) out_.write(reinterpret_cast<const char*>(v->data()), std::streamsize(v->size()));
    offset_ += e.dataBytes + e.minmaxBytes + e.maxBytes;
    if (!out_) throw errorf("writing '", tmp_, "' failed (disk full?)");
  }
  uint64_t finish() {
    out_.seekp(0);
    out_.write(reinterpret_cast<const char*>(&h_), sizeof h_);
    out_.write(reinterpret_cast<const char*>(index_.data()), std::streamsize(index_.size() * sizeof(BrickIndexEntry)));
    out_.close();
    if (!out_) throw errorf("writing '", tmp_, "' failed (disk full?)");
    std::filesystem::rename(tmp_, path_);
    return offset_;
  }

 private:
  std::string path_, tmp_;
  std::ofstream out_;
  BrickFileHeader h_{};
  std::vector<BrickIndexEntry> index_;
  uint64_t offset_ = 0;
};

// The pyramid's average filter of one axis: coarse point j of m from fine points around f.
struct AxisTaps {
  std::vector<int64_t> fine;  // centre fine index per coarse point
  explicit AxisTaps(int64_t n) {
    const int64_t m = coarserPoints(n);
    fine.resize(size_t(m));
    for (int64_t j = 0; j < m; ++j) fine[size_t(j)] = pyramidFineIndex(j, m, n);
  }
};

// Coarse planes k0..k1 (inclusive) of the next level from a slab of fine planes z0.. (every
// x, y) of a grid of fine dims n; output planes of coarse dims, x fastest.
template <typename T>
void downsampleSlab(const T* slab, int64_t z0, int64_t zCount, const std::array<int64_t, 3>& n, int64_t k0, int64_t k1,
                    T* out) {
  const AxisTaps tx(n[0]), ty(n[1]), tz(n[2]);
  const int64_t mx = int64_t(tx.fine.size()), my = int64_t(ty.fine.size());
  // Row by row (three fine planes, three fine rows per coarse row: a few KB of scratch), the
  // same sums in the same order as a whole-plane pass: z first, then y, then x.
  for (int64_t dz = -1; dz <= 1; ++dz)
    for (int64_t k = k0; k <= k1; ++k) {
      const int64_t z = tz.fine[size_t(k)] + dz;
      if (z >= 0 && z < n[2] && (z < z0 || z >= z0 + zCount)) throw errorf("internal: slab misses fine plane ", z);
    }
  tbb::parallel_for(tbb::blocked_range2d<int64_t>(k0, k1 + 1, 0, my), [&](const tbb::blocked_range2d<int64_t>& r) {
    const size_t nx = static_cast<size_t>(n[0]);
    std::vector<float> zs(nx), zw(nx), rs(nx), rw(nx);
    for (int64_t k = r.rows().begin(); k != r.rows().end(); ++k) {
      const int64_t fz = tz.fine[size_t(k)];
      for (int64_t j = r.cols().begin(); j != r.cols().end(); ++j) {
        const int64_t fy = ty.fine[size_t(j)];
        std::fill(rs.begin(), rs.end(), 0.0f);
        std::fill(rw.begin(), rw.end(), 0.0f);
        for (int64_t dy = -1; dy <= 1; ++dy) {
          const int64_t y = fy + dy;
          if (y < 0 || y >= n[1]) continue;
          std::fill(zs.begin(), zs.end(), 0.0f);
          std::fill(zw.begin(), zw.end(), 0.0f);
          for (int64_t dz = -1; dz <= 1; ++dz) {
            const int64_t z = fz + dz;
            if (z < 0 || z >= n[2]) continue;
            const float w = dz == 0 ? 0.5f : 0.25f;
            const T* p = slab + ((z - z0) * n[1] + y) * n[0];
            for (int64_t i = 0; i < n[0]; ++i) {
              const float v = float(p[i]);
              if (std::isfinite(v)) {
                zs[size_t(i)] += w * v;
                zw[size_t(i)] += w;
              }
            }
          }
          const float wy = dy == 0 ? 0.5f : 0.25f;
          for (int64_t i = 0; i < n[0]; ++i) {
            rs[size_t(i)] += wy * zs[size_t(i)];
            rw[size_t(i)] += wy * zw[size_t(i)];
          }
        }
        T* o = out + ((k - k0) * my + j) * mx;
        for (int64_t i = 0; i < mx; ++i) {
          const int64_t fx = tx.fine[size_t(i)];
          float sx = 0.0f, wx = 0.0f;
          for (int64_t dx = -1; dx <= 1; ++dx) {
            const int64_t x = fx + dx;
            if (x < 0 || x >= n[0]) continue;
            const float w = dx == 0 ? 0.5f : 0.25f;
            sx += w * rs[size_t(x)];
            wx += w * rw[size_t(x)];
          }
          o[i] = wx > 0.0f ? roundToScalar<T>(sx / wx) : roundToScalar<T>(std::numeric_limits<double>::quiet_NaN());
        }
      }
    }
  });
}

// The bricks of brick row bz of a level from a slab of its points z0.. (every x, y).
template <typename T>
void writeRow(LevelWriter& writer, const BrickLevelGrid& g, int level, int brick, int64_t bz, const T* slab, int64_t z0,
              const std::string& field, int zstdLevel, BrickWriteReport& report) {
  const int64_t nbx = g.bricks[0], nby = g.bricks[1];
  std::vector<Record> records(size_t(nbx * nby));
  tbb::parallel_for(int64_t(0), nbx * nby, [&](int64_t r) {
    // Isolated: a thread waiting inside this brick's parallel tree build must not start
    // another brick (every brick in flight holds its points and trees: a row of 180 bricks
    // of 256^3 would hold 11 GB).
    tbb::this_task_arena::isolate([&] {
    const int64_t b = r + nbx * nby * bz;
    const BrickGeometry geo = brickGeometry(g, brick, b);
    const auto d = geo.pointDims();
    Volume v;
    v.dims = d;
    for (int a = 0; a < 3; ++a)
      v.planes[size_t(a)].assign(g.planes[size_t(a)].begin() + geo.pointLo[size_t(a)],
                                 g.planes[size_t(a)].begin() + geo.pointHi[size_t(a)] + 1);
    FieldData f = FieldData::allocate(scalarTypeOf<T>(), uint64_t(d[0] * d[1] * d[2]));
    T* dst = static_cast<T*>(f.mutableData());
    for (int64_t z = 0; z < d[2]; ++z)
      for (int64_t y = 0; y < d[1]; ++y)
        std::memcpy(dst + (z * d[1] + y) * d[0],
                    slab + ((geo.pointLo[2] + z - z0) * g.dims[1] + geo.pointLo[1] + y) * g.dims[0] + geo.pointLo[0],
                    size_t(d[0]) * sizeof(T));
    v.fields.push_back({field, scalarTypeOf<T>(), {f}});
    Record& rec = records[size_t(r)];
    const ValueRange range = f.range();
    rec.min = range.valid() ? range.min : std::numeric_limits<double>::quiet_NaN();
    rec.maxValue = range.valid() ? range.max : std::numeric_limits<double>::quiet_NaN();
    rec.rawBytes = f.bytes();
    rec.data = compress(nullptr, 0, f.data(), f.bytes(), zstdLevel);
    rec.minmax = treeFrame<MinMaxOptTree<T>>(v, f, zstdLevel, rec.rawBytes);
    rec.max = treeFrame<MaxOptTree<T>>(v, f, zstdLevel, rec.rawBytes);
    });
  });
  for (int64_t r = 0; r < nbx * nby; ++r) {
    writer.add(r + nbx * nby * bz, records[size_t(r)]);
    report.rawBytes += records[size_t(r)].rawBytes;
  }
  report.bricks += nbx * nby;
  (void)level;
}

template <typename T>
BrickWriteReport writeTyped(const Volume& grid, const std::string& field, const SlabSource& source,
                            const std::string& sidecar, const BrickWriteOptions& opt) {
  const auto t0 = Clock::now();
  BrickWriteReport report;
  const std::vector<BrickLevelGrid> levels = brickLevelGrids(grid.planes, opt.brick);
  report.levels = int(levels.size());
  report.points = uint64_t(grid.pointCount());
  const std::filesystem::path side(sidecar);
  const std::string folderName = side.stem().string() + ".bricks";
  const std::filesystem::path folder = side.parent_path() / folderName;
  std::filesystem::create_directories(folder);
  auto levelPath = [&](size_t k) { return (folder / ("level-" + std::to_string(k) + ".bricks")).string(); };

  // How many level-0 points hold each value (the default transfer function's histogram,
  // render/kernels/grid/grid_object.h): per value for integers, per bucket of the float's
  // top 16 bits (sign, exponent, 7 mantissa bits: 1/256 relative) for float32.
  std::vector<uint64_t> counts(65536);
  const int64_t countBase = std::is_floating_point_v<T> ? 0 : int64_t(std::numeric_limits<T>::lowest());
  auto bucket = [&](T v) -> size_t {
    if constexpr (std::is_floating_point_v<T>) {
      uint32_t u;
      std::memcpy(&u, &v, 4);
      u = (u & 0x80000000u) ? ~u : (u | 0x80000000u);  // order-preserving
      return size_t(u >> 16);
    } else {
      return size_t(int64_t(v) - countBase);
    }
  };
  auto bucketValue = [&](size_t b) -> double {
    if constexpr (std::is_floating_point_v<T>) {
      uint32_t u = uint32_t(b << 16) | 0x8000u;
      u = (u & 0x80000000u) ? (u & 0x7fffffffu) : ~u;
      float f;
      std::memcpy(&f, &u, 4);
      return double(f);
    } else {
      return double(int64_t(b) + countBase);
    }
  };
  // Level 0 in slabs of a brick row; level 1 filled on the way.
  std::vector<T> next;  // level 1 (when there is one)
  const bool more = levels.size() > 1;
  if (more) next.resize(size_t(levels[1].dims[0] * levels[1].dims[1] * levels[1].dims[2]));
  {
    const BrickLevelGrid& g = levels[0];
    LevelWriter writer(levelPath(0), 0, scalarTypeOf<T>(), opt.brick, g);
    const AxisTaps tz(g.dims[2]);
    std::vector<T> slab;
    int64_t k = 0;  // next level-1 plane
    for (int64_t bz = 0; bz < g.bricks[2]; ++bz) {
      const BrickGeometry geo = brickGeometry(g, opt.brick, bz * g.bricks[0] * g.bricks[1]);
      const int64_t z0 = geo.pointLo[2], z1 = geo.pointHi[2];
      slab.resize(size_t((z1 - z0 + 1) * g.dims[0] * g.dims[1]));
      auto ts = Clock::now();
      source(z0, z1, slab.data());
      report.sourceSeconds += since(ts);
      {
        // Each point once: the row's own planes (the last row: up to the end).
        const int64_t c0 = geo.cellLo[2], c1 = bz + 1 == g.bricks[2] ? g.dims[2] : geo.cellHi[2];
        const T* p = slab.data() + (c0 - z0) * g.dims[0] * g.dims[1];
        const int64_t n = (c1 - c0) * g.dims[0] * g.dims[1];
        std::vector<std::vector<uint64_t>> partial(size_t(std::max(1, int(n / (int64_t(1) << 24)))) + 1);
        tbb::parallel_for(size_t(0), partial.size(), [&](size_t part) {
          std::vector<uint64_t>& c = partial[part];
          c.assign(65536, 0);
          const int64_t a = n * int64_t(part) / int64_t(partial.size()), b = n * int64_t(part + 1) / int64_t(partial.size());
          for (int64_t i = a; i < b; ++i)
            if (!std::is_floating_point_v<T> || std::isfinite(float(p[i]))) ++c[bucket(p[i])];
        });
        for (const auto& c : partial)
          for (size_t v = 0; v < 65536; ++v) counts[v] += c[v];
      }
      ts = Clock::now();
      writeRow<T>(writer, g, 0, opt.brick, bz, slab.data(), z0, field, opt.zstdLevel, report);
      report.brickSeconds += since(ts);
      if (more) {
        ts = Clock::now();
        // Level-1 planes whose centre lies in this row's cells (the last row: up to the end).
        const bool last = bz + 1 == g.bricks[2];
        int64_t k1 = k;
        while (k1 < int64_t(tz.fine.size()) && (tz.fine[size_t(k1)] < geo.cellHi[2] || last)) ++k1;
        if (k1 > k) {
          const auto& m = levels[1].dims;
          downsampleSlab<T>(slab.data(), z0, z1 - z0 + 1, g.dims, k, k1 - 1, next.data() + k * m[0] * m[1]);
        }
        k = k1;
        report.downsampleSeconds += since(ts);
      }
    }
    report.diskBytes += writer.finish();
  }
  // Coarser levels from the one before, in memory.
  for (size_t lv = 1; lv < levels.size(); ++lv) {
    const BrickLevelGrid& g = levels[lv];
    std::vector<T> cur = std::move(next);
    LevelWriter writer(levelPath(lv), int(lv), scalarTypeOf<T>(), opt.brick, g);
    for (int64_t bz = 0; bz < g.bricks[2]; ++bz) {
      const auto ts = Clock::now();
      writeRow<T>(writer, g, int(lv), opt.brick, bz, cur.data(), 0, field, opt.zstdLevel, report);
      report.brickSeconds += since(ts);
    }
    report.diskBytes += writer.finish();
    if (lv + 1 < levels.size()) {
      const auto ts = Clock::now();
      const auto& m = levels[lv + 1].dims;
      next.assign(size_t(m[0] * m[1] * m[2]), T{});
      downsampleSlab<T>(cur.data(), 0, g.dims[2], g.dims, 0, m[2] - 1, next.data());
      report.downsampleSeconds += since(ts);
    }
  }

  nlohmann::json j = gridSidecarKeys(grid);
  j["type"] = scalarName(scalarTypeOf<T>());
  j["field"] = field;
  j["bricks"] = {{"folder", folderName}, {"brick", opt.brick}, {"levels", levels.size()},
                 {"type", scalarName(scalarTypeOf<T>())}, {"field", field}};
  {
    nlohmann::json values = nlohmann::json::array(), n = nlohmann::json::array();
    for (size_t b = 0; b < counts.size(); ++b)
      if (counts[b]) {
        values.push_back(bucketValue(b));
        n.push_back(counts[b]);
      }
    j["bricks"]["histogram"] = {{"values", values}, {"counts", n}};
  }
  const std::string tmp = sidecar + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << j.dump(1) << "\n";
    if (!out) throw errorf("cannot write '", tmp, "'");
  }
  std::filesystem::rename(tmp, sidecar);
  report.seconds = since(t0);
  return report;
}

}  // namespace

BrickWriteReport writeBrickedVolume(const Volume& grid, ScalarType type, const std::string& field,
                                    const SlabSource& source, const std::string& sidecar,
                                    const BrickWriteOptions& options) {
  if (!sidecar.ends_with(".json")) throw errorf("'", sidecar, "': a bricked volume's sidecar must end in .json");
  if (options.brick < 4 || options.brick > 4096 || options.brick % 2 != 0)
    throw errorf("brick size ", options.brick, " must be even and in 4..4096 cells");
  return visitScalar(type, [&](auto tag) { return writeTyped<decltype(tag)>(grid, field, source, sidecar, options); });
}

}  // namespace rs
