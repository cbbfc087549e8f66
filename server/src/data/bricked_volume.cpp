#include "data/bricked_volume.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <nlohmann/json.hpp>
#include <zstd.h>

#include "data/pyramid.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {
namespace {

int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void preadAll(int fd, void* dst, uint64_t bytes, uint64_t offset, const std::string& path) {
  auto* p = static_cast<uint8_t*>(dst);
  while (bytes > 0) {
    const ssize_t n = ::pread(fd, p, bytes, off_t(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw errorf("brick file '", path, "': ", n < 0 ? std::strerror(errno) : "truncated (read past its end)");
    p += n;
    bytes -= uint64_t(n);
    offset += uint64_t(n);
  }
}

// One zstd frame of exactly `expect` bytes (or any size when expect is 0) into dst.
uint64_t frameSize(const uint8_t* src, uint64_t size, const std::string& where) {
  const unsigned long long n = ZSTD_getFrameContentSize(src, size);
  if (n == ZSTD_CONTENTSIZE_ERROR || n == ZSTD_CONTENTSIZE_UNKNOWN) throw errorf(where, ": not a zstd frame of known size");
  return uint64_t(n);
}
void decompress(const uint8_t* src, uint64_t size, void* dst, uint64_t bytes, const std::string& where) {
  const size_t r = ZSTD_decompress(dst, bytes, src, size);
  if (ZSTD_isError(r)) throw errorf(where, ": ", ZSTD_getErrorName(r));
  if (r != bytes) throw errorf(where, ": ", r, " bytes where ", bytes, " were expected");
}

}  // namespace

std::vector<BrickLevelGrid> brickLevelGrids(const std::array<std::vector<double>, 3>& planes, int brick) {
  std::vector<BrickLevelGrid> levels;
  BrickLevelGrid g;
  for (int a = 0; a < 3; ++a) {
    g.planes[size_t(a)] = planes[size_t(a)];
    g.dims[size_t(a)] = int64_t(planes[size_t(a)].size());
  }
  for (;;) {
    for (int a = 0; a < 3; ++a) g.bricks[size_t(a)] = bricksAlong(g.dims[size_t(a)], brick);
    levels.push_back(g);
    const bool oneBrick = g.brickCount() == 1;
    bool shrinks = false;
    BrickLevelGrid c;
    for (int a = 0; a < 3; ++a) {
      const int64_t n = g.dims[size_t(a)], m = coarserPoints(n);
      shrinks = shrinks || m < n;
      c.dims[size_t(a)] = m;
      c.planes[size_t(a)].resize(size_t(m));
      for (int64_t j = 0; j < m; ++j)
        c.planes[size_t(a)][size_t(j)] = g.planes[size_t(a)][size_t(pyramidFineIndex(j, m, n))];
    }
    if (oneBrick || !shrinks || int(levels.size()) >= kMaxBrickLevels) break;
    g = std::move(c);
  }
  return levels;
}

BrickGeometry brickGeometry(const BrickLevelGrid& level, int brick, int64_t index) {
  BrickGeometry b;
  int64_t rest = index;
  for (int a = 0; a < 3; ++a) {
    const int64_t n = level.dims[size_t(a)], nb = level.bricks[size_t(a)];
    const int64_t i = rest % nb;
    rest /= nb;
    b.cellLo[size_t(a)] = i * brick;
    b.cellHi[size_t(a)] = std::min<int64_t>((i + 1) * brick, n - 1);
    b.pointLo[size_t(a)] = std::max<int64_t>(b.cellLo[size_t(a)] - 1, 0);
    b.pointHi[size_t(a)] = std::min<int64_t>(b.cellHi[size_t(a)] + 1, n - 1);
  }
  return b;
}

std::shared_ptr<BrickedVolume> BrickedVolume::open(const std::string& sidecar, const std::string& specJson,
                                                   const Volume& grid, uint64_t cacheBudget, uint64_t maxBytes) {
  auto fail = [&](const std::string& what) -> Error { return errorf("bricked volume '", sidecar, "': ", what); };
  nlohmann::json spec;
  try {
    spec = nlohmann::json::parse(specJson);
  } catch (const std::exception& e) {
    throw fail(std::string("'bricks' is not JSON: ") + e.what());
  }
  if (!spec.is_object()) throw fail("'bricks' must be an object");
  for (auto it = spec.begin(); it != spec.end(); ++it)
    if (it.key() != "folder" && it.key() != "brick" && it.key() != "levels" && it.key() != "type" && it.key() != "field" &&
        it.key() != "histogram")
      throw fail("'bricks': unknown key '" + it.key() + "' (allowed: brick, field, folder, histogram, levels, type)");
  if (!spec.contains("folder") || !spec["folder"].is_string() || spec["folder"].get<std::string>().empty())
    throw fail("'bricks.folder' must be a folder name");
  const std::filesystem::path folder(spec["folder"].get<std::string>());
  for (const auto& part : folder)
    if (part == "..") throw fail("'bricks.folder' must lie beside the sidecar or below it");
  if (folder.is_absolute()) throw fail("'bricks.folder' must lie beside the sidecar or below it");
  if (!spec.contains("brick") || !spec["brick"].is_number_integer() || spec["brick"].get<int64_t>() < 4 ||
      spec["brick"].get<int64_t>() > 4096 || spec["brick"].get<int64_t>() % 2 != 0)
    throw fail("'bricks.brick' must be an even integer in 4..4096 (cells per brick and axis)");
  if (!spec.contains("type") || !spec["type"].is_string()) throw fail("'bricks.type' must name the scalar type");
  const std::optional<ScalarType> type = parseScalarType(spec["type"].get<std::string>());
  if (!type) throw fail("'bricks.type' " + spec["type"].dump() + " is not uint8, uint16, int16 or float32");

  std::shared_ptr<BrickedVolume> v(new BrickedVolume());
  v->grid_ = grid;
  v->grid_.fields.clear();
  v->type_ = *type;
  v->brick_ = int(spec["brick"].get<int64_t>());
  v->field_ = spec.contains("field") && spec["field"].is_string() ? spec["field"].get<std::string>() : "value";
  v->stats_.budget = cacheBudget;
  if (spec.contains("histogram")) {
    const auto& h = spec["histogram"];
    const auto bad = [&] {
      return fail("'bricks.histogram' must be {\"values\": [numbers], \"counts\": [counts]} of equal length (at most 65536)");
    };
    if (!h.is_object() || !h.contains("values") || !h.contains("counts") || !h["values"].is_array() ||
        !h["counts"].is_array() || h["values"].size() != h["counts"].size() || h["values"].size() > 65536)
      throw bad();
    for (size_t i = 0; i < h["values"].size(); ++i) {
      const auto& x = h["values"][i];
      const auto& c = h["counts"][i];
      if (!x.is_number() || !std::isfinite(x.get<double>()) || !c.is_number_unsigned()) throw bad();
      v->histogram_.emplace_back(x.get<double>(), c.get<uint64_t>());
    }
  }
  const std::vector<BrickLevelGrid> grids = brickLevelGrids(grid.planes, v->brick_);
  if (spec.contains("levels") && (!spec["levels"].is_number_integer() || spec["levels"].get<int64_t>() != int64_t(grids.size())))
    throw fail("'bricks.levels' says " + spec["levels"].dump() + ", the grid and brick size give " +
               std::to_string(grids.size()));
  const std::filesystem::path dir = std::filesystem::path(sidecar).parent_path() / folder;
  const uint64_t pointBytes = scalarSize(*type);
  v->range_ = ValueRange{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0};
  for (size_t k = 0; k < grids.size(); ++k) {
    Level L;
    L.grid = grids[k];
    L.path = (dir / ("level-" + std::to_string(k) + ".bricks")).string();
    L.fd = ::open(L.path.c_str(), O_RDONLY | O_CLOEXEC);
    if (L.fd < 0) throw fail("cannot open '" + L.path + "': " + std::strerror(errno));
    v->levels_.push_back(L);  // closed by the destructor from here on
    Level& l = v->levels_.back();
    const uint64_t size = uint64_t(::lseek(l.fd, 0, SEEK_END));
    v->diskBytes_ += size;
    const std::string where = "brick file '" + l.path + "'";
    BrickFileHeader h{};
    if (size < sizeof h) throw errorf(where, ": ", size, " bytes, shorter than its header");
    preadAll(l.fd, &h, sizeof h, 0, l.path);
    if (std::memcmp(h.magic, kBrickMagic, 8) != 0) throw errorf(where, ": not a brick file (no RSBRICK1 magic)");
    if (h.version != kBrickVersion) throw errorf(where, ": version ", h.version, ", this server reads ", kBrickVersion);
    if (h.level != k || h.type != uint32_t(*type) || h.brick != uint32_t(v->brick_))
      throw errorf(where, ": its header (level ", h.level, ", type ", h.type, ", brick ", h.brick,
                   ") does not match the sidecar (level ", k, ", type ", uint32_t(*type), ", brick ", v->brick_, ")");
    for (int a = 0; a < 3; ++a)
      if (h.dims[a] != l.grid.dims[size_t(a)] || int64_t(h.bricks[a]) != l.grid.bricks[size_t(a)])
        throw errorf(where, ": dims or brick counts do not match the sidecar's grid");
    const int64_t count = l.grid.brickCount();
    const uint64_t indexEnd = sizeof h + uint64_t(count) * sizeof(BrickIndexEntry);
    if (size < indexEnd) throw errorf(where, ": truncated in its index (", size, " bytes, the index ends at ", indexEnd, ")");
    l.index.resize(size_t(count));
    preadAll(l.fd, l.index.data(), uint64_t(count) * sizeof(BrickIndexEntry), sizeof h, l.path);
    for (int64_t b = 0; b < count; ++b) {
      const BrickIndexEntry& e = l.index[size_t(b)];
      const auto d = brickGeometry(l.grid, v->brick_, b).pointDims();
      const uint64_t raw = uint64_t(d[0] * d[1] * d[2]) * pointBytes;
      const uint64_t bound = ZSTD_compressBound(raw * 3) + 4096;
      const uint64_t total = e.dataBytes + e.minmaxBytes + e.maxBytes;
      if (e.offset < indexEnd || e.dataBytes == 0 || e.minmaxBytes == 0 || e.maxBytes == 0 || total > bound ||
          e.offset > size || total > size - e.offset)
        throw errorf(where, ": brick ", b, " has a damaged index entry (offset ", e.offset, ", ", total,
                     " bytes; the file has ", size, ")");
      if (!(e.min <= e.max)) throw errorf(where, ": brick ", b, " has a damaged range");
      if (k == 0) {
        v->range_.min = std::min(v->range_.min, e.min);
        v->range_.max = std::max(v->range_.max, e.max);
      }
    }
  }
  // The top level (one brick): read now, kept always.
  const int top = v->levels() - 1;
  if (v->levels_.back().grid.brickCount() != 1) throw fail("the top level has more than one brick");
  // The top level's brick is read now and kept: it must fit in the data set's budget (a brick
  // of the other levels that does not fit in the cache is simply never read).
  if (v->estimate(top, 0) > maxBytes)
    throw BudgetError(errorf("bricked volume '", sidecar, "': its top level's brick needs about ",
                             formatBytes(v->estimate(top, 0)), ", over the memory budget of ", formatBytes(maxBytes))
                          .what());
  auto topBrick = v->read(top, 0);
  {
    std::lock_guard<std::mutex> lock(v->mutex_);
    Slot& s = v->slots_[key(top, 0)];
    s.brick = topBrick;
    s.pinned = true;
    v->stats_.bytes += topBrick->bytes;
  }
  auto proxy = std::make_shared<Volume>(*topBrick->volume);
  proxy->source = sidecar;
  proxy->unit = grid.unit;
  proxy->worldFromGrid = grid.worldFromGrid;
  proxy->space = grid.space;
  proxy->notes = grid.notes;
  proxy->notes.push_back("bricked, out of core: " + std::to_string(v->levels()) + " levels of " + std::to_string(v->brick_) +
                         "^3-cell bricks, " + formatBytes(v->diskBytes_) + " on disk; level 0 is " +
                         std::to_string(grid.dims[0]) + " x " + std::to_string(grid.dims[1]) + " x " +
                         std::to_string(grid.dims[2]) + "; slices, picks and histograms use the top level (" +
                         std::to_string(proxy->dims[0]) + " x " + std::to_string(proxy->dims[1]) + " x " +
                         std::to_string(proxy->dims[2]) + ")");
  v->proxy_ = proxy;
  // Two readers: decompressing a 256^3 brick and its trees takes about 0.1 s on one core;
  // at rest the render threads are idle.
  for (int i = 0; i < 2; ++i) v->loaders_.emplace_back([p = v.get()] { p->loaderLoop(); });
  return v;
}

BrickedVolume::~BrickedVolume() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : loaders_) t.join();
  for (Level& l : levels_)
    if (l.fd >= 0) ::close(l.fd);
}

Box3d BrickedVolume::box(int level, int64_t index) const {
  const BrickGeometry g = geometry(level, index);
  const BrickLevelGrid& l = levels_[size_t(level)].grid;
  Box3d b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = l.planes[size_t(a)][size_t(g.cellLo[size_t(a)])];
    b.hi[a] = l.planes[size_t(a)][size_t(g.cellHi[size_t(a)])];
  }
  return b;
}

uint64_t BrickedVolume::estimate(int level, int64_t index) const {
  const auto d = geometry(level, index).pointDims();
  // points + a min/max-opt tree (a key of the points' size per padded cell) + a max-opt tree
  // (half that): a little under 3x the points (the budget is checked again once it is read)
  return uint64_t(d[0] * d[1] * d[2]) * scalarSize(type_) * 3;
}

std::shared_ptr<const LoadedBrick> BrickedVolume::read(int level, int64_t index) const {
  const Level& l = levels_[size_t(level)];
  const BrickIndexEntry& e = l.index[size_t(index)];
  const BrickGeometry g = geometry(level, index);
  const std::string where = "brick file '" + l.path + "' brick " + std::to_string(index);
  std::vector<uint8_t> record(size_t(e.dataBytes + e.minmaxBytes + e.maxBytes));
  preadAll(l.fd, record.data(), record.size(), e.offset, l.path);

  auto out = std::make_shared<LoadedBrick>();
  out->level = level;
  out->index = index;
  auto vol = std::make_shared<Volume>();
  vol->source = grid_.source + " level " + std::to_string(level) + " brick " + std::to_string(index);
  vol->unit = grid_.unit;
  const auto d = g.pointDims();
  vol->dims = d;
  for (int a = 0; a < 3; ++a)
    vol->planes[size_t(a)].assign(l.grid.planes[size_t(a)].begin() + g.pointLo[size_t(a)],
                                  l.grid.planes[size_t(a)].begin() + g.pointHi[size_t(a)] + 1);
  const uint64_t count = uint64_t(d[0] * d[1] * d[2]);
  FieldData data = FieldData::allocate(type_, count);
  if (frameSize(record.data(), e.dataBytes, where) != data.bytes())
    throw errorf(where, ": its points frame does not hold ", data.bytes(), " bytes");
  decompress(record.data(), e.dataBytes, data.mutableData(), data.bytes(), where);
  vol->fields.push_back({field_, type_, {data}});

  // Both trees in one buffer (32-byte aligned heads, keys right behind them).
  const uint8_t* t0 = record.data() + e.dataBytes;
  const uint8_t* t1 = t0 + e.minmaxBytes;
  const uint64_t n0 = frameSize(t0, e.minmaxBytes, where), n1 = frameSize(t1, e.maxBytes, where);
  const uint64_t a0 = (n0 + 63) / 64 * 64;
  if (n0 < sizeof(BrickTreeHead) || n1 < sizeof(BrickTreeHead) || n0 > (uint64_t(1) << 40) || n1 > (uint64_t(1) << 40))
    throw errorf(where, ": a tree frame has a bad size");
  void* mem = std::aligned_alloc(64, size_t(a0 + (n1 + 63) / 64 * 64));
  if (!mem) throw std::bad_alloc();
  std::shared_ptr<uint8_t> storage(static_cast<uint8_t*>(mem), [](uint8_t* p) { std::free(p); });
  decompress(t0, e.minmaxBytes, storage.get(), n0, where + " min/max tree");
  decompress(t1, e.maxBytes, storage.get() + a0, n1, where + " max tree");
  const std::array<int32_t, 3> cells{int32_t(d[0] - 1), int32_t(d[1] - 1), int32_t(d[2] - 1)};
  auto tree = [&](const uint8_t* p, uint64_t n, BrickTree& t, const char* what) {
    BrickTreeHead h;
    std::memcpy(&h, p, sizeof h);
    for (int a = 0; a < 3; ++a) {
      if (h.cells[a] != cells[size_t(a)] || h.padded[a] != h.cells[a] + (h.cells[a] & 1))
        throw errorf(where, ": its ", what, " tree is not the brick's (cells or padding differ)");
      t.cells[size_t(a)] = h.cells[a];
      t.padded[size_t(a)] = h.padded[a];
    }
    if (h.keyCount == 0 || (n - sizeof h) % h.keyCount != 0) throw errorf(where, ": its ", what, " tree has a bad key count");
    t.keyCount = h.keyCount;
    t.keyBytes = uint32_t((n - sizeof h) / h.keyCount);
    t.keys = p + sizeof h;
  };
  tree(storage.get(), n0, out->minmax, "min/max");
  tree(storage.get() + a0, n1, out->max, "max");
  out->storage = storage;
  out->volume = vol;
  out->bytes = data.bytes() + n0 + n1;
  return out;
}

std::shared_ptr<const LoadedBrick> BrickedVolume::resident(int level, int64_t index, double priority, uint64_t cut) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = slots_.find(key(level, index));
  if (it == slots_.end() || !it->second.brick) return nullptr;
  Slot& s = it->second;
  s.lastUseMs = nowMs();
  s.priority = cut != 0 && s.cut == cut ? std::max(s.priority, priority) : priority;
  s.cut = cut;
  return it->second.brick;
}

void BrickedVolume::request(int level, int64_t index, double priority, uint64_t cut) const {
  const int64_t now = nowMs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const uint64_t k = key(level, index);
    auto s = slots_.find(k);
    if ((s != slots_.end() && s->second.brick) || inFlight_.count(k)) return;
    auto r = refusedAt_.find(k);
    if (r != refusedAt_.end() && now - r->second < 1000) return;  // did not fit a moment ago
    Request& q = queue_[k];
    q.priority = cut != 0 && q.cut == cut ? std::max(q.priority, priority) : priority;
    q.cut = cut;
    q.atMs = now;
  }
  cv_.notify_one();
}

void BrickedVolume::loaderLoop() {
  for (;;) {
    uint64_t k = 0;
    double priority = 0.0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      // The best recent request; requests no frame repeated for 2 s are dropped.
      const int64_t now = nowMs();
      double best = -std::numeric_limits<double>::infinity();
      for (auto it = queue_.begin(); it != queue_.end();) {
        if (now - it->second.atMs > 2000) {
          it = queue_.erase(it);
          continue;
        }
        if (it->second.priority > best) {
          best = it->second.priority;
          k = it->first;
        }
        ++it;
      }
      if (queue_.empty()) continue;
      queue_.erase(k);
      const int level = int(k >> 56);
      const int64_t index = int64_t(k & ((uint64_t(1) << 56) - 1));
      // Room for it: drop bricks of lower priority, those no frame used for 2 s first.
      const uint64_t need = estimate(level, index);
      auto rank = [&](const Slot& s) {
        return now - s.lastUseMs > 2000 ? -std::numeric_limits<double>::infinity() : s.priority;
      };
      if (stats_.bytes + need > stats_.budget) {
        // The lowest-ranked bricks below the request's priority, as many as make room; none
        // is dropped unless together they do.
        std::vector<std::pair<std::pair<double, int64_t>, uint64_t>> victims;
        for (const auto& [key, slot] : slots_)
          if (slot.brick && !slot.pinned && rank(slot) < best) victims.push_back({{rank(slot), slot.lastUseMs}, key});
        std::sort(victims.begin(), victims.end());
        uint64_t freed = 0;
        size_t n = 0;
        while (n < victims.size() && stats_.bytes - freed + need > stats_.budget)
          freed += slots_[victims[n++].second].brick->bytes;
        if (stats_.bytes - freed + need <= stats_.budget) {
          for (size_t i = 0; i < n; ++i) {
            auto victim = slots_.find(victims[i].second);
            stats_.bytes -= victim->second.brick->bytes;
            ++stats_.evictions;
            slots_.erase(victim);
          }
        }
      }
      if (stats_.bytes + need > stats_.budget) {
        refusedAt_[k] = now;
        ++stats_.refused;
        continue;
      }
      priority = best;
      ++loading_;
      inFlight_.insert(k);
    }
    const int level = int(k >> 56);
    const int64_t index = int64_t(k & ((uint64_t(1) << 56) - 1));
    const auto start = std::chrono::steady_clock::now();
    std::shared_ptr<const LoadedBrick> b;
    std::string error;
    try {
      b = read(level, index);
    } catch (const std::exception& e) {
      error = e.what();
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --loading_;
      inFlight_.erase(k);
      if (!b) {
        ++stats_.failures;
        stats_.lastError = error;
        refusedAt_[k] = nowMs() + 60000;  // a damaged brick is not read again for a minute
        continue;
      }
      if (auto it = slots_.find(k); it != slots_.end() && it->second.brick) continue;  // (read twice: keep one)
      ++stats_.loads;
      stats_.loadSeconds += seconds;
      const BrickIndexEntry& e = entry(level, index);
      stats_.readBytes += e.dataBytes + e.minmaxBytes + e.maxBytes;
      // The estimate made room; the brick as read may be larger: drop more of lower priority,
      // or the brick itself, so that the budget holds.
      const int64_t now = nowMs();
      auto rank = [&](const Slot& sl) {
        return now - sl.lastUseMs > 2000 ? -std::numeric_limits<double>::infinity() : sl.priority;
      };
      while (stats_.bytes + b->bytes > stats_.budget) {
        auto victim = slots_.end();
        for (auto it = slots_.begin(); it != slots_.end(); ++it)
          if (it->second.brick && !it->second.pinned && rank(it->second) < priority &&
              (victim == slots_.end() || rank(it->second) < rank(victim->second)))
            victim = it;
        if (victim == slots_.end()) break;
        stats_.bytes -= victim->second.brick->bytes;
        ++stats_.evictions;
        slots_.erase(victim);
      }
      if (stats_.bytes + b->bytes > stats_.budget) {
        refusedAt_[k] = now;
        ++stats_.refused;
        continue;
      }
      Slot& s = slots_[k];
      s.brick = b;
      s.lastUseMs = now;
      s.priority = priority;  // as the frame that asked ranked it
      stats_.bytes += b->bytes;
    }
    ++generation_;
  }
}

BrickCacheStats BrickedVolume::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  BrickCacheStats s = stats_;
  s.resident = 0;
  for (const auto& [k, slot] : slots_) s.resident += slot.brick ? 1 : 0;
  s.queued = int64_t(queue_.size());
  s.loading = loading_ > 0;
  s.generation = generation_.load();
  return s;
}

void BrickedVolume::dropAll() const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = slots_.begin(); it != slots_.end();) {
    if (it->second.pinned) {
      ++it;
      continue;
    }
    if (it->second.brick) stats_.bytes -= it->second.brick->bytes;
    it = slots_.erase(it);
  }
  queue_.clear();
  refusedAt_.clear();
}

}  // namespace rs
