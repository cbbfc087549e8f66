// Out-of-core volumes (issue 19): the bricked layout (data/bricked_volume.h, written by
// accel/brick_writer.h) read back point for point and tree for tree; the bricked renderer
// (render/bricked_renderer.h) against one grid's kernels in every mode it serves, with the
// tolerances the merging costs; what it draws before bricks arrive and under budgets too
// small for them; damaged files and sidecars.
#include "render/bricked_renderer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "accel/brick_writer.h"
#include "accel/grid/grid_trees.h"
#include "data/source.h"
#include "render/frame_renderer.h"
#include "render/kernels/grid/grid_factory.h"
#include "render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

std::string writeBricked(const test::TempDir& dir, const Volume& v, int brick, const std::string& name = "b.json") {
  const std::string side = dir.file(name);
  const FieldData& f = v.fields.front().steps.front();
  const uint64_t row = uint64_t(v.dims[0] * v.dims[1]) * scalarSize(f.type());
  const SlabSource source = [&](int64_t z0, int64_t z1, void* dst) {
    std::memcpy(dst, static_cast<const uint8_t*>(f.data()) + uint64_t(z0) * row, size_t(uint64_t(z1 - z0 + 1) * row));
  };
  BrickWriteOptions o;
  o.brick = brick;
  writeBrickedVolume(v, f.type(), v.fields.front().name, source, side, o);
  return side;
}

LoadOptions cacheOf(uint64_t bytes) {
  LoadOptions o;
  o.brickCacheBytes = bytes;
  return o;
}

template <typename T, typename Tree>
void expectTreeEquals(const BrickTree& stored, const Volume& v) {
  const Tree built(v, v.fields.front().steps.front());
  const auto s = built.stored();
  EXPECT_EQ(stored.cells, s.cells);
  EXPECT_EQ(stored.padded, s.padded);
  ASSERT_EQ(stored.keyCount, s.count);
  EXPECT_EQ(std::memcmp(stored.keys, s.keys, s.count * sizeof(typename Tree::Key)), 0);
}

template <typename T>
void roundTrip(const std::string& spec, int brick) {
  test::TempDir dir;
  const DataSet src = openData(spec);
  const Volume& v = *src.volume;
  const DataSet d = openData(writeBricked(dir, v, brick), cacheOf(uint64_t(1) << 30));
  ASSERT_TRUE(d.bricked);
  const BrickedVolume& b = *d.bricked;
  EXPECT_EQ(b.grid().dims, v.dims);
  EXPECT_EQ(b.type(), v.fields.front().type);
  EXPECT_EQ(b.range().min, v.fields.front().steps.front().range().min);
  EXPECT_EQ(b.range().max, v.fields.front().steps.front().range().max);
  EXPECT_EQ(b.level(b.levels() - 1).brickCount(), 1);
  const T* data = v.fields.front().steps.front().as<T>();
  for (int64_t i = 0; i < b.level(0).brickCount(); ++i) {
    const BrickGeometry g = b.geometry(0, i);
    const auto brickData = b.read(0, i);
    const Volume& bv = *brickData->volume;
    ASSERT_EQ(bv.dims, g.pointDims());
    const T* p = bv.fields.front().steps.front().as<T>();
    // Every stored point, ghosts included, is the grid's point.
    int64_t k = 0;
    for (int64_t z = g.pointLo[2]; z <= g.pointHi[2]; ++z)
      for (int64_t y = g.pointLo[1]; y <= g.pointHi[1]; ++y)
        for (int64_t x = g.pointLo[0]; x <= g.pointHi[0]; ++x, ++k)
          ASSERT_EQ(p[k], data[(z * v.dims[1] + y) * v.dims[0] + x]) << spec << " brick " << i;
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(g.pointLo[size_t(a)], std::max<int64_t>(g.cellLo[size_t(a)] - 1, 0));
      EXPECT_NEAR(bv.planes[size_t(a)].front(), v.planes[size_t(a)][size_t(g.pointLo[size_t(a)])], 1e-12);
    }
    expectTreeEquals<T, MinMaxOptTree<T>>(brickData->minmax, bv);
    expectTreeEquals<T, MaxOptTree<T>>(brickData->max, bv);
  }
  // Coarser bricks tile their level the same way.
  for (int k = 1; k < b.levels(); ++k) {
    int64_t cells = 0;
    for (int64_t i = 0; i < b.level(k).brickCount(); ++i) {
      const BrickGeometry g = b.geometry(k, i);
      cells += (g.cellHi[0] - g.cellLo[0]) * (g.cellHi[1] - g.cellLo[1]) * (g.cellHi[2] - g.cellLo[2]);
    }
    const auto& dims = b.level(k).dims;
    EXPECT_EQ(cells, (dims[0] - 1) * (dims[1] - 1) * (dims[2] - 1));
  }
  // The proxy is the top level, placed like the grid.
  EXPECT_EQ(d.volume->dims, b.level(b.levels() - 1).dims);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(d.volume->bounds().lo[a], v.bounds().lo[a], 1e-12);
    EXPECT_NEAR(d.volume->bounds().hi[a], v.bounds().hi[a], 1e-12);
  }
}

TEST(Bricked, LayoutReadsBackPointForPointAndTreeForTree) {
  roundTrip<uint8_t>("gen:marschner-lobb:41:type=uint8", 8);
  roundTrip<uint16_t>("gen:sphere:30:type=uint16", 6);  // odd counts: the short last bricks
  roundTrip<int16_t>("gen:sphere:19:type=int16", 4);
  roundTrip<float>("gen:marschner-lobb:26:type=float32", 8);
}

struct Compared {
  double maxDiff = 0.0, rms = 0.0, over2 = 0.0;  // in 1/255; fraction of pixels differing by > 2/255
  int64_t hits = 0;
};

Compared compare(const Frame& a, const Frame& b) {
  Compared c;
  double sum = 0.0;
  int64_t n = 0, over = 0;
  for (size_t i = 0; i < a.pixelCount(); ++i) {
    c.hits += a.hit(i);
    double m = 0.0;
    for (int k = 0; k < 4; ++k) m = std::max(m, std::abs(double(a.rgba[4 * i + size_t(k)]) - double(b.rgba[4 * i + size_t(k)])));
    if (!a.hit(i) && !b.hit(i)) continue;
    ++n;
    sum += m * m;
    over += m > 2.0;
    c.maxDiff = std::max(c.maxDiff, m);
  }
  c.rms = n ? std::sqrt(sum / double(n)) : 0.0;
  c.over2 = n ? double(over) / double(n) : 0.0;
  return c;
}

Camera viewOf(const Volume& v, int size) {
  const Box3d b = v.bounds();
  const Vec3d c = b.center();
  const double r = glm::length(b.size());
  return Camera::lookAt(c + Vec3d(-1.0, 0.45, 0.3) * r, c, Vec3d(0, 0, 1), 40.0, 0.01 * r, 10.0 * r, size, size);
}

TEST(Bricked, PicturesEqualTheWholeGridsInEveryMode) {
  test::TempDir dir;
  const DataSet src = openData("gen:marschner-lobb:57");
  const DataSet d = openData(writeBricked(dir, *src.volume, 8), cacheOf(uint64_t(1) << 30));
  const Camera camera = viewOf(*src.volume, 160);
  struct Case {
    RenderMode mode;
    double iso, maxDiff, rms, over2;  // tolerances: 1/255 units, fraction of pixels
  };
  // Opaque modes: the same cells and values; float rounding of the bricks' local frames can
  // flip a grazing ray (a pixel or two). Volume modes sample on the whole grid's lattice
  // (VolumeOptions::latticeBox) and composite brick by brick: rounding only.
  // Measured on this case: 0 for the opaque modes and MIP, volume at most 1/255, x-ray 4/255
  // on a few pixels (rms 0.03/255).
  const Case cases[] = {{RenderMode::kIso, 0.5, 255.0, 0.3, 0.001},       {RenderMode::kSemiIsoBelow, 0.4, 255.0, 0.3, 0.001},
                        {RenderMode::kSemiIsoAbove, 0.6, 255.0, 0.3, 0.001}, {RenderMode::kMip, 0.0, 2.0, 0.2, 0.001},
                        {RenderMode::kVolume, 0.0, 3.0, 0.6, 0.001},         {RenderMode::kXray, 0.0, 6.0, 0.2, 0.001}};
  for (const Case& c : cases) {
    ObjectDesc o;
    o.mode = c.mode;
    o.iso.value = c.iso;
    o.brickPixels = 0.0;  // level 0 everywhere: the whole grid's picture
    const auto flat = makeGridRenderer(src.volume, o, {}, test::accelCache());
    const auto bricked = makeBrickedRenderer(d.bricked, o, {}, o.brickPixels);
    const Frame a = renderFrame({flat.get()}, camera);
    int rounds = 0;
    const Frame b = renderFrameWithBricks({bricked.get()}, camera, {}, 60.0, &rounds);
    EXPECT_EQ(bricked->lastFrame().missing, 0) << renderModeName(c.mode);
    EXPECT_EQ(bricked->lastFrame().finestLevel, 0);
    EXPECT_EQ(bricked->lastFrame().coarsestLevel, 0);
    const Compared e = compare(a, b);
    SCOPED_TRACE(renderModeName(c.mode));
    EXPECT_GT(e.hits, 1000);
    EXPECT_LE(e.maxDiff, c.maxDiff);
    EXPECT_LE(e.rms, c.rms);
    EXPECT_LE(e.over2, c.over2);
    std::printf("bricked %-15s vs one grid: max %.0f/255, rms %.3f/255, %.3f %% of pixels > 2/255, %d rounds\n",
                renderModeName(c.mode), e.maxDiff, e.rms, 100.0 * e.over2, rounds);
  }
}

TEST(Bricked, ScreenInterpolationTracesTheBricksOfItsCornerLattices) {
  test::TempDir dir;
  const DataSet src = openData("gen:marschner-lobb:57");
  const DataSet d = openData(writeBricked(dir, *src.volume, 8), cacheOf(uint64_t(1) << 30));
  const Camera camera = viewOf(*src.volume, 160);
  ObjectDesc o;
  o.mode = RenderMode::kIso;
  o.iso.value = 0.5;
  o.brickPixels = 0.0;
  RenderOptions opt;
  opt.screenInterpolation = 8;
  const auto flat = makeGridRenderer(src.volume, o, {}, test::accelCache());
  const auto bricked = makeBrickedRenderer(d.bricked, o, {}, 0.0);
  (void)renderFrameWithBricks({bricked.get()}, camera, {}, 60.0);  // every brick resident
  const Frame a = renderFrame({flat.get()}, camera, opt);
  const Frame b = renderFrame({bricked.get()}, camera, opt);
  EXPECT_GT(b.stats.interpolatedPixels, 1000u);
  const Compared e = compare(a, b);
  EXPECT_GT(e.hits, 1000);
  EXPECT_LE(e.rms, 0.5);
  EXPECT_LE(e.over2, 0.002);
}

TEST(Bricked, CoarseLevelsWhileBricksAreMissingAndBudgetsAreKept) {
  test::TempDir dir;
  const DataSet src = openData("gen:marschner-lobb:57");
  const std::string side = writeBricked(dir, *src.volume, 8);
  const Camera camera = viewOf(*src.volume, 128);
  ObjectDesc o;
  o.mode = RenderMode::kIso;
  o.iso.value = 0.5;
  o.brickPixels = 0.0;
  // A budget of one byte: only the top level (always resident) is drawn, every frame.
  {
    const DataSet d = openData(side, cacheOf(1));
    const auto r = makeBrickedRenderer(d.bricked, o, {}, 0.0);
    for (int i = 0; i < 3; ++i) {
      const Frame f = renderFrame({r.get()}, camera);
      EXPECT_GT(r->lastFrame().missing, 0);
      EXPECT_EQ(r->lastFrame().finestLevel, d.bricked->levels() - 1);
      int64_t hits = 0;
      for (size_t p = 0; p < f.pixelCount(); ++p) hits += f.hit(p);
      EXPECT_GT(hits, 500);  // the surface, coarse
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const BrickCacheStats s = d.bricked->stats();
    EXPECT_EQ(s.resident, 1);
    EXPECT_EQ(s.loads, 0u);
    EXPECT_GT(s.refused, 0u);
  }
  // A budget of a few bricks: never more resident than that, no brick read twice for a view
  // that stands still (the best bricks stay, the others are refused), and what is resident
  // improves the picture over the top level's.
  {
    const uint64_t budget = 200 * 1024;
    const DataSet d = openData(side, cacheOf(budget));
    const auto r = makeBrickedRenderer(d.bricked, o, {}, 0.0);
    const auto full = makeGridRenderer(src.volume, o, {}, test::accelCache());
    const Frame truth = renderFrame({full.get()}, camera);
    const Frame first = renderFrame({r.get()}, camera);
    Frame last = first;
    BrickCacheStats settled;
    // Bricks unused for 2 s make room for refused ones (asked for again after 1 s): settled
    // after 3 s, then nothing is read again.
    for (int i = 0; i < 150; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      last = renderFrame({r.get()}, camera);
      EXPECT_LE(d.bricked->stats().bytes, budget);
      if (i == 100) settled = d.bricked->stats();
    }
    const BrickCacheStats s = d.bricked->stats();
    EXPECT_GT(s.loads, 0u);
    EXPECT_EQ(s.loads, settled.loads) << "a still view keeps trading bricks";
    EXPECT_EQ(s.evictions, settled.evictions);
    EXPECT_GT(r->lastFrame().missing, 0);
    EXPECT_LT(compare(last, truth).rms, compare(first, truth).rms);
  }
}

void expectOpenFails(const std::string& side, const std::string& what) {
  try {
    (void)openData(side, cacheOf(uint64_t(1) << 30));
    ADD_FAILURE() << "opened: " << side << " (expected: " << what << ")";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Bricked, DamagedFilesAndSidecarsAreClearErrors) {
  test::TempDir dir;
  const DataSet src = openData("gen:marschner-lobb:41");
  const std::string side = writeBricked(dir, *src.volume, 8);
  const std::string level0 = dir.file("b.bricks/level-0.bricks");
  std::ifstream in(level0, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto withLevel0 = [&](const std::string& content, const std::string& what) {
    {
      std::ofstream out(level0, std::ios::binary | std::ios::trunc);
      out << content;
    }
    expectOpenFails(side, what);
  };
  withLevel0(bytes.substr(0, 40), "shorter than its header");
  withLevel0(bytes.substr(0, 200), "truncated in its index");
  std::string magic = bytes;
  magic[0] = 'X';
  withLevel0(magic, "not a brick file");
  std::string entry = bytes;
  BrickIndexEntry e;
  std::memcpy(&e, entry.data() + sizeof(BrickFileHeader), sizeof e);
  e.offset = uint64_t(1) << 40;
  std::memcpy(entry.data() + sizeof(BrickFileHeader), &e, sizeof e);
  withLevel0(entry, "damaged index entry");
  // A damaged record: the index is fine, the brick's frame is not (zstd's checksum).
  std::string record = bytes;
  std::memcpy(&e, bytes.data() + sizeof(BrickFileHeader), sizeof e);
  for (uint64_t i = e.offset + 20; i < e.offset + e.dataBytes - 8; i += 7) record[size_t(i)] = char(record[size_t(i)] ^ 0x5a);
  {
    std::ofstream out(level0, std::ios::binary | std::ios::trunc);
    out << record;
  }
  const DataSet d = openData(side, cacheOf(uint64_t(1) << 30));
  try {
    (void)d.bricked->read(0, 0);
    ADD_FAILURE() << "read a damaged brick";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("brick 0"), std::string::npos) << err.what();
  }
  // The renderer draws what it has (the loader counts the failure, keeps going).
  ObjectDesc o;
  o.mode = RenderMode::kMip;
  o.brickPixels = 0.0;
  const auto r = makeBrickedRenderer(d.bricked, o, {}, 0.0);
  const Frame f = renderFrameWithBricks({r.get()}, viewOf(*src.volume, 64), {}, 5.0);
  EXPECT_EQ(d.bricked->stats().failures, 1u) << d.bricked->stats().lastError;
  EXPECT_EQ(r->lastFrame().missing, 1);
  {
    std::ofstream out(level0, std::ios::binary | std::ios::trunc);
    out << bytes;
  }
  // A top level that would exceed the data set's budget is refused before it is read.
  LoadOptions tiny;
  tiny.maxBytes = 1000;
  tiny.brickCacheBytes = 1000;
  EXPECT_THROW((void)openData(side, tiny), BudgetError);
  // Sidecars.
  std::ifstream sin(side);
  const std::string sidecar((std::istreambuf_iterator<char>(sin)), std::istreambuf_iterator<char>());
  auto withSidecar = [&](const std::string& from, const std::string& to, const std::string& what) {
    std::string s = sidecar;
    const size_t at = s.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
    const std::string bad = dir.file("bad.json");
    {
      std::ofstream out(bad, std::ios::trunc);
      out << s;
    }
    expectOpenFails(bad, what);
  };
  withSidecar("\"folder\": \"b.bricks\"", "\"folder\": \"../b.bricks\"", "beside the sidecar or below it");
  withSidecar("\"folder\": \"b.bricks\"", "\"folder\": \"c.bricks\"", "cannot open");
  withSidecar("\"brick\": 8", "\"brick\": 7", "even integer");
  const std::string levels = "\"levels\": " + std::to_string(openData(side).bricked->levels());
  withSidecar(levels, "\"levels\": 9", "'bricks.levels' says 9");
  withSidecar("\"brick\": 8", "\"brick\": 8, \"colour\": 1", "unknown key 'colour'");
  withSidecar("\"bricks\": {", "\"file\": \"x.raw\", \"bricks\": {", "has no 'file'");
  withSidecar("\"brick\": 8", "\"brick\": 16", "the grid and brick size give");
}

TEST(Bricked, ModesThatAreNotDrawnFromBricksAreRefused) {
  test::TempDir dir;
  const DataSet src = openData("gen:marschner-lobb:21");
  const DataSet d = openData(writeBricked(dir, *src.volume, 8), cacheOf(uint64_t(1) << 30));
  ObjectDesc o;
  o.mode = RenderMode::kAverage;
  EXPECT_THROW(makeBrickedRenderer(d.bricked, o, {}, 1.0), Error);
  o.mode = RenderMode::kIso;
  o.timeStep = 1;
  EXPECT_THROW(makeBrickedRenderer(d.bricked, o, {}, 1.0), Error);
  o.timeStep = 0;
  o.field = "other";
  EXPECT_THROW(makeBrickedRenderer(d.bricked, o, {}, 1.0), Error);
}

}  // namespace
}  // namespace rs
