// Out-of-core volumes (issue 19): a bricked multi-resolution layout on disk, read brick by
// brick into a cache under a byte budget.
//
// Layout (written by `raystream convert IN OUT.json --bricked`, accel/brick_writer.h):
// OUT.json is a raw sidecar with the grid keys and a "bricks" object; the folder it names
// holds one file per level, level-K.bricks. Level 0 is the data; level K + 1 halves level K
// as the pyramid does (data/pyramid.h: coarse point j on fine point 2j, the last on the
// last), until every axis has at most `brick` cells; the top level is one brick.
// A level of n points per axis has n - 1 cells, cut into bricks of `brick` cells per axis
// (the last one shorter). A brick stores its cells' points plus one layer of ghost points
// on every side inside the grid, so trilinear samples and central-difference gradients at
// its faces equal the whole grid's. Because 2 * brick fine cells make brick coarse cells,
// brick (i, j, k) of level K + 1 covers bricks (2i.., 2j.., 2k..) of level K (up to the
// rounding of odd counts: boxes, not indices, say what covers what).
//
// A level file: a 64-byte header ("RSBRICK1", version, level, scalar type, brick cells,
// dims, bricks per axis), an index of 48 bytes per brick (offset, the three record sizes,
// the brick's min and max over its stored points), then one record per brick: three zstd
// frames with checksums: the points (x fastest), and the brick's min/max-opt and max-opt
// trees (accel/grid/grid_trees.h), each a 32-byte head (cells, padded cells, key count)
// and its keys. Trees are stored with the data so that opening or reopening builds nothing.
//
// The cache: bricks are read (pread + zstd) by two loader threads in the order renderers ask
// for them (priority: coarse first, then nearest the view), and kept while the resident
// bytes (points and trees, as decompressed) stay within the budget; the least recently used
// brick of lower priority is dropped to make room (see resident()), and a brick that does not
// fit is not read. The top level is read at open and never dropped. Nothing a renderer does
// waits for I/O: it draws what is resident (render/bricked_renderer.h).
//
// Thread contract: an opened BrickedVolume is shared read-only; every member may be called
// from any thread (the cache has its own lock).
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "data/volume.h"

namespace rs {

inline constexpr char kBrickMagic[8] = {'R', 'S', 'B', 'R', 'I', 'C', 'K', '1'};
inline constexpr uint32_t kBrickVersion = 1;
inline constexpr int kMaxBrickLevels = 24;  // enough to reach one brick from 2^20 points

#pragma pack(push, 1)
struct BrickFileHeader {
  char magic[8];
  uint32_t version, level, type, brick;
  int64_t dims[3];
  uint32_t bricks[3];
  uint32_t reserved;
};
struct BrickIndexEntry {
  uint64_t offset, dataBytes, minmaxBytes, maxBytes;  // compressed sizes of the three frames
  double min, max;                                    // over the brick's stored points
};
// The uncompressed head of a stored tree.
struct BrickTreeHead {
  int32_t cells[3], padded[3];
  uint64_t keyCount;
};
#pragma pack(pop)
static_assert(sizeof(BrickFileHeader) == 64 && sizeof(BrickIndexEntry) == 48 && sizeof(BrickTreeHead) == 32);

// Cells per axis (n - 1) and bricks per axis of a level.
inline int64_t bricksAlong(int64_t points, int brick) { return (points - 2) / brick + 1; }

struct BrickGeometry {
  std::array<int64_t, 3> cellLo{}, cellHi{};    // cells [lo, hi): points lo..hi bound the brick
  std::array<int64_t, 3> pointLo{}, pointHi{};  // stored points, inclusive (one ghost layer inside the grid)
  std::array<int64_t, 3> pointDims() const {
    return {pointHi[0] - pointLo[0] + 1, pointHi[1] - pointLo[1] + 1, pointHi[2] - pointLo[2] + 1};
  }
};

// The grid of each level: dims and planes, and the bricks along each axis.
struct BrickLevelGrid {
  std::array<int64_t, 3> dims{};
  std::array<std::vector<double>, 3> planes;
  std::array<int64_t, 3> bricks{};
  int64_t brickCount() const { return bricks[0] * bricks[1] * bricks[2]; }
};
// Levels of a grid of these planes: level 0 the grid, each next one coarserPoints() of the
// one before, until every axis has at most `brick` cells (or cannot shrink).
std::vector<BrickLevelGrid> brickLevelGrids(const std::array<std::vector<double>, 3>& planes, int brick);
BrickGeometry brickGeometry(const BrickLevelGrid& level, int brick, int64_t index);

// A stored tree as read back: its head and its keys (inside LoadedBrick::storage).
struct BrickTree {
  std::array<int32_t, 3> cells{}, padded{};
  uint64_t keyCount = 0;
  uint32_t keyBytes = 0;
  const void* keys = nullptr;
};

struct LoadedBrick {
  int level = 0;
  int64_t index = 0;
  std::shared_ptr<const Volume> volume;  // the stored points as a volume (one field, one step)
  BrickTree minmax, max;                 // min/max-opt and max-opt trees of that volume
  std::shared_ptr<const void> storage;   // owns the tree keys
  uint64_t bytes = 0;                    // points + trees
};

struct BrickCacheStats {
  uint64_t budget = 0, bytes = 0;
  int64_t resident = 0, queued = 0;
  bool loading = false;  // bricks are being read
  uint64_t loads = 0, evictions = 0, refused = 0, failures = 0;
  double loadSeconds = 0.0;     // sum over loads
  uint64_t readBytes = 0;       // compressed bytes read
  uint64_t generation = 0;
  std::string lastError;
};

class BrickedVolume {
 public:
  // `grid` has the dims, planes, placement and unit of level 0 (no fields); `spec` is the
  // sidecar's "bricks" object. Reads and checks every level's header and index, and reads
  // the top level (BudgetError when it would exceed maxBytes). Throws rs::Error naming the
  // file and what is wrong.
  static std::shared_ptr<BrickedVolume> open(const std::string& sidecar, const std::string& specJson, const Volume& grid,
                                             uint64_t cacheBudget, uint64_t maxBytes);
  ~BrickedVolume();
  BrickedVolume(const BrickedVolume&) = delete;
  BrickedVolume& operator=(const BrickedVolume&) = delete;

  const std::string& source() const { return grid_.source; }
  const Volume& grid() const { return grid_; }  // level 0's grid, no fields
  const std::string& fieldName() const { return field_; }
  ScalarType type() const { return type_; }
  int brickSize() const { return brick_; }
  int levels() const { return int(levels_.size()); }
  const BrickLevelGrid& level(int k) const { return levels_[size_t(k)].grid; }
  BrickGeometry geometry(int level, int64_t index) const { return brickGeometry(levels_[size_t(level)].grid, brick_, index); }
  // The brick's box in grid coordinates (its cells, without the ghost points).
  Box3d box(int level, int64_t index) const;
  const BrickIndexEntry& entry(int level, int64_t index) const { return levels_[size_t(level)].index[size_t(index)]; }
  ValueRange range() const { return range_; }  // of level 0 (from the index)
  // The top level as one whole volume (the points of its one brick), with level 0's
  // placement: what `info`, slices, picks and histograms use (at that resolution).
  std::shared_ptr<const Volume> proxy() const { return proxy_; }
  uint64_t bytesOnDisk() const { return diskBytes_; }
  // How many level-0 points hold each value (integers) or lie in each 1/256-relative bucket
  // (float32: the bucket's middle value); empty when the sidecar has none.
  const std::vector<std::pair<double, uint64_t>>& histogram() const { return histogram_; }

  // The brick when resident, else null. Marks it used by a frame that ranks it `priority`
  // (as request() does): a brick is dropped for one of higher priority only, and bricks no
  // frame used for 2 s go first, so a view whose bricks do not all fit keeps the best of
  // them instead of trading them round.
  // Within one cut (the same `cut` number, from newCut()) a brick keeps the highest
  // priority it was used or asked for.
  std::shared_ptr<const LoadedBrick> resident(int level, int64_t index, double priority = 0.0, uint64_t cut = 0) const;
  // Asks the loader for the brick (higher priority first; a newer cut's request replaces an
  // older one's).
  void request(int level, int64_t index, double priority, uint64_t cut = 0) const;
  uint64_t newCut() const { return ++cuts_; }
  // Reads a brick now on the calling thread (the top level, tests). Throws rs::Error.
  std::shared_ptr<const LoadedBrick> read(int level, int64_t index) const;
  // Bumped whenever a brick becomes resident: renderers that drew without it can do better.
  uint64_t generation() const { return generation_.load(); }
  BrickCacheStats stats() const;
  // Drops every resident brick except the top level (tests, benchmarks: a cold cache).
  void dropAll() const;

 private:
  BrickedVolume() = default;
  void loaderLoop();
  static uint64_t key(int level, int64_t index) { return (uint64_t(level) << 56) | uint64_t(index); }
  uint64_t estimate(int level, int64_t index) const;  // bytes a brick takes resident

  struct Level {
    BrickLevelGrid grid;
    std::vector<BrickIndexEntry> index;
    std::string path;
    int fd = -1;
  };
  Volume grid_;
  std::string field_;
  ScalarType type_ = ScalarType::kUint8;
  int brick_ = 0;
  std::vector<Level> levels_;
  ValueRange range_;
  std::shared_ptr<const Volume> proxy_;
  uint64_t diskBytes_ = 0;
  std::vector<std::pair<double, uint64_t>> histogram_;

  struct Slot {
    std::shared_ptr<const LoadedBrick> brick;
    int64_t lastUseMs = 0;
    double priority = 0.0;
    uint64_t cut = 0;
    bool pinned = false;
  };
  struct Request {
    double priority = 0.0;
    int64_t atMs = 0;
    uint64_t cut = 0;
  };
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  mutable std::unordered_map<uint64_t, Slot> slots_;
  mutable std::unordered_map<uint64_t, Request> queue_;
  mutable std::unordered_map<uint64_t, int64_t> refusedAt_;
  mutable std::unordered_set<uint64_t> inFlight_;  // being read by a loader  // did not fit: not retried for a while
  mutable BrickCacheStats stats_;
  mutable std::atomic<uint64_t> generation_{0};
  mutable std::atomic<uint64_t> cuts_{0};
  bool stop_ = false;
  int loading_ = 0;  // bricks being read
  std::vector<std::thread> loaders_;
};

}  // namespace rs
