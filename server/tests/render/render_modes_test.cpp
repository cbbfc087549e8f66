// The render-mode table (render/render_modes.h) and the per-mode option groups (render/scene.h):
// names round-trip, data kinds are enforced with messages that list the allowed modes, the
// grid tree "auto" picks comes from the table, each option group reads only its own keys.
#include "render/render_modes.h"

#include <gtest/gtest.h>

#include "render/kernels/grid/grid_object.h"
#include "render/scene.h"
#include "render/scene_json.h"
#include "util/error.h"
#include "util/json_reader.h"

namespace rs {
namespace {

TEST(RenderModes, NamesRoundTripAndAliasesOnlyWhenAsked) {
  for (const RenderModeInfo& m : renderModes()) {
    EXPECT_EQ(parseRenderMode(m.name), m.mode) << m.name;
    EXPECT_STREQ(renderModeName(m.mode), m.name);
    EXPECT_TRUE(m.grids || m.tets || m.surfaces) << m.name << " takes no data kind";
    EXPECT_GT(std::string(m.summary).size(), 10u) << m.name;
  }
  EXPECT_EQ(parseRenderMode("dvr", /*allowAlias=*/true), RenderMode::kVolume);
  EXPECT_FALSE(parseRenderMode("dvr"));
  EXPECT_FALSE(parseRenderMode("ISO"));
  EXPECT_FALSE(parseRenderMode(""));
}

TEST(RenderModes, KindsAndTheirMessages) {
  EXPECT_EQ(renderModeNames(), "iso, semi-iso-above, semi-iso-below, mip, opaque, volume, xray, average, casting, slice");
  EXPECT_EQ(renderModeNames(DataKind::kGrid), "iso, semi-iso-above, semi-iso-below, mip, volume, xray, average, slice");
  EXPECT_EQ(renderModeNames(DataKind::kTetMesh), "iso, semi-iso-above, semi-iso-below, mip, opaque, volume, xray, slice");
  EXPECT_EQ(renderModeNames(DataKind::kSurface), "opaque, casting");
  EXPECT_NO_THROW(requireModeFor(RenderMode::kOpaque, DataKind::kTetMesh));
  EXPECT_NO_THROW(requireModeFor(RenderMode::kOpaque, DataKind::kSurface));
  try {
    requireModeFor(RenderMode::kIso, DataKind::kSurface);
    FAIL() << "surfaces took iso";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mode 'iso' is for grids and tet meshes; surfaces take opaque, casting");
  }
  try {
    requireModeFor(RenderMode::kOpaque, DataKind::kGrid);
    FAIL() << "grids took opaque";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mode 'opaque' is for tet meshes and surfaces; grids take iso, semi-iso-above, semi-iso-below, mip, "
                           "volume, xray, average, slice");
  }
  try {
    requireModeFor(RenderMode::kAverage, DataKind::kTetMesh);
    FAIL() << "tets took average";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'average' is for grids; tet meshes take iso"), std::string::npos) << e.what();
  }
}

TEST(RenderModes, SemiTransparencyAndDefaultTreesComeFromTheTable) {
  EXPECT_FALSE(isSemiTransparent(RenderMode::kIso));
  EXPECT_FALSE(isSemiTransparent(RenderMode::kOpaque));
  EXPECT_TRUE(isSemiTransparent(RenderMode::kMip));
  EXPECT_TRUE(isSemiTransparent(RenderMode::kAverage));
  for (const RenderModeInfo& m : renderModes()) {
    if (!m.grids || m.mode == RenderMode::kSlice) continue;  // slices sample the grid, no tree
    ObjectDesc o;
    o.mode = m.mode;
    EXPECT_EQ(resolveGridAccel(o), m.gridTree) << m.name;
    EXPECT_NE(m.gridTree, AccelKind::kAuto) << m.name;
    o.labels = {1};
    EXPECT_EQ(resolveGridAccel(o), AccelKind::kBitmask) << m.name << ": labels need the bitmask tree";
    o.accel = AccelKind::kNone;
    EXPECT_EQ(resolveGridAccel(o), AccelKind::kNone) << m.name << ": an explicit accel wins";
  }
  // thesis: min/max for iso, max for MIP and what lies above the iso value.
  EXPECT_EQ(renderModeInfo(RenderMode::kIso).gridTree, AccelKind::kMinMaxOpt);
  EXPECT_EQ(renderModeInfo(RenderMode::kSemiIsoAbove).gridTree, AccelKind::kMaxOpt);
  EXPECT_EQ(renderModeInfo(RenderMode::kMip).gridTree, AccelKind::kMaxOpt);
}

// Each group reads its keys and leaves the others; the object's finish() catches the rest.
TEST(RenderModes, OptionGroupsParseTheirOwnKeys) {
  const nlohmann::json raw = nlohmann::json::parse(R"({"iso": 3, "mip_levels": 16, "mip_threshold": 0.2,
      "sample_step": 0.25, "integration": "preintegrated", "early_termination": false,
      "transfer_function": {"preset": "bone", "unit_distance": 2}, "iso_lines": 4, "mesh_clip": true})");
  {
    JsonObject j(raw, "");
    IsoOptions iso;
    iso.parse(j);
    EXPECT_EQ(iso.value, 3.0);
    EXPECT_THROW(j.finish(), FieldError);  // the other groups' keys were not read
  }
  JsonObject j(raw, "");
  ObjectDesc o;
  o.iso.parse(j);
  o.mip.parse(j);
  o.volume.parse(j);
  o.tet.parse(j);
  EXPECT_NO_THROW(j.finish());
  EXPECT_EQ(o.mip.levels, 16);
  EXPECT_EQ(*o.mip.threshold, 0.2);
  EXPECT_EQ(o.volume.sampleStep, 0.25);
  EXPECT_TRUE(o.volume.preintegrated);
  EXPECT_FALSE(o.volume.earlyTermination);
  EXPECT_EQ(o.volume.transferFunction.points.size(), 17u);
  EXPECT_EQ(o.volume.transferFunction.unitDistance, 2.0);
  EXPECT_EQ(o.tet.isoLines, 4);
  EXPECT_TRUE(o.tet.meshClip);

  const nlohmann::json clear = nlohmann::json::parse(R"({"mip_threshold": null})");
  JsonObject c(clear, "");
  o.mip.parse(c);
  EXPECT_FALSE(o.mip.threshold);

  const nlohmann::json bad = nlohmann::json::parse(R"({"integration": "midpoint"})");
  JsonObject b(bad, "objects[2]");
  VolumeOptions v;
  try {
    v.parse(b);
    FAIL() << "a bad integration was accepted";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field(), "objects[2].integration");
    EXPECT_NE(std::string(e.what()).find("sampled, preintegrated"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rs
