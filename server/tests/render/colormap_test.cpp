// Colour maps (render/shading/colormap.h) and label tables (data/label_table.h): the presets'
// defining properties, ImageJ / mricron tables in both formats, scene maps, label colours
// and names on real atlases.
#include "render/shading/colormap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "data/label_table.h"
#include "data/source.h"
#include "render/render_test_util.h"
#include "render/scene_json.h"
#include "util/error.h"

namespace rs {
namespace {

// Relative luminance (Rec. 709 on sRGB values; enough to order lightness).
double luma(const Vec3d& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

TEST(ColorMap, EveryPresetExistsAndStaysInTheCube) {
  const std::vector<std::string> names = ColorMap::names();
  EXPECT_GE(names.size(), 11u);
  for (const std::string& n : names) {
    const auto m = ColorMap::preset(n);
    ASSERT_TRUE(m) << n;
    for (int i = 0; i <= 100; ++i) {
      const Vec3d c = m->map(i / 100.0);
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(c[k] >= 0.0 && c[k] <= 1.0) << n;
    }
    EXPECT_EQ(m->hexSamples(256).size(), 256u * 6u);
  }
  EXPECT_FALSE(ColorMap::preset("nonsense"));
}

TEST(ColorMap, PerceptuallyUniformMapsRiseInLightness) {
  for (const char* n : {"viridis", "magma", "inferno", "plasma", "cubehelix", "grayscale"}) {
    const ColorMap m = *ColorMap::preset(n);
    double prev = -1.0;
    for (int i = 0; i <= 64; ++i) {
      const double l = luma(m.map(i / 64.0));
      EXPECT_GT(l, prev - 1e-3) << n << " at " << i;  // monotone up to the tables' rounding
      prev = l;
    }
    EXPECT_GT(luma(m.map(1.0)) - luma(m.map(0.0)), 0.5) << n;
  }
  // viridis' ends, as published: dark purple to yellow.
  const Vec3d lo = ColorMap::preset("viridis")->map(0.0), hi = ColorMap::preset("viridis")->map(1.0);
  EXPECT_NEAR(lo.x, 0.267, 0.01);
  EXPECT_NEAR(lo.z, 0.329, 0.01);
  EXPECT_NEAR(hi.x, 0.993, 0.01);
  EXPECT_NEAR(hi.y, 0.906, 0.01);
}

TEST(ColorMap, CoolWarmDivergesThroughALightMiddle) {
  const ColorMap m = *ColorMap::preset("coolwarm");
  const Vec3d lo = m.map(0.0), mid = m.map(0.5), hi = m.map(1.0);
  EXPECT_NEAR(lo.x, 59 / 255.0, 2 / 255.0);  // Moreland's end points
  EXPECT_NEAR(lo.z, 192 / 255.0, 2 / 255.0);
  EXPECT_NEAR(hi.x, 180 / 255.0, 2 / 255.0);
  EXPECT_NEAR(hi.y, 4 / 255.0, 3 / 255.0);
  EXPECT_GT(luma(mid), luma(lo) + 0.3);
  EXPECT_GT(luma(mid), luma(hi) + 0.3);
  EXPECT_NEAR(mid.x, mid.z, 0.06);  // an unsaturated middle
  // Lightness rises to the middle and falls after it.
  for (int i = 1; i <= 16; ++i) {
    EXPECT_GE(luma(m.map(i / 32.0)), luma(m.map((i - 1) / 32.0)) - 1e-6);
    EXPECT_LE(luma(m.map(0.5 + i / 32.0)), luma(m.map(0.5 + (i - 1) / 32.0)) + 1e-6);
  }
  // The blue half is blue, the red half red.
  EXPECT_GT(m.map(0.2).z, m.map(0.2).x);
  EXPECT_GT(m.map(0.8).x, m.map(0.8).z);
}

TEST(ColorMap, ImageJTablesBinaryAndText) {
  std::string planar(768, '\0');
  for (int i = 0; i < 256; ++i) {
    planar[size_t(i)] = char(i);
    planar[size_t(256 + i)] = char(255 - i);
    planar[size_t(512 + i)] = char(i / 2);
  }
  const ColorMap b = ColorMap::fromLut(planar, "t.lut");
  EXPECT_NEAR(b.map(1.0).x, 1.0, 1e-9);
  EXPECT_NEAR(b.map(1.0).y, 0.0, 1e-9);
  EXPECT_NEAR(b.map(128 / 255.0).z, 64 / 255.0, 1e-6);
  const ColorMap t = ColorMap::fromLut("* s=byte\tindex\tred\tgreen\tblue\r\nS\t0\t0\t0\t0\r\nS\t255\t255\t128\t0\r\n", "t.lut");
  EXPECT_NEAR(t.map(1.0).y, 128 / 255.0, 1e-6);
  EXPECT_NEAR(t.map(0.0).x, 0.0, 1e-9);
  EXPECT_THROW(ColorMap::fromLut("not a table", "x.lut"), Error);
  EXPECT_THROW(ColorMap::fromLut("0 0 0\n1 300 0 0\n", "x.lut"), Error);
  EXPECT_THROW(ColorMap::fromLut("0 0 0 0\n999 1 2 3\n", "x.lut"), Error);
  // mricron's tables (the run packages install them).
  const std::string dir = "/usr/share/mricron/lut";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is not installed";
  const std::vector<std::string> registered = registerColorTables(dir);
  EXPECT_GE(registered.size(), 30u);
  EXPECT_NE(std::find(registered.begin(), registered.end(), "NIH_fire"), registered.end());
  EXPECT_NE(std::find(registered.begin(), registered.end(), "bone-lut"), registered.end());  // bone is built in
  EXPECT_TRUE(ColorMap::preset("blue_otto"));  // a text table
  EXPECT_THROW(ColorMap::registerMap("viridis", ColorMap({{0, Vec3d(0)}, {1, Vec3d(1)}})), Error);
  const ColorMap hot = *ColorMap::preset("1hot");
  EXPECT_LT(luma(hot.map(0.0)), luma(hot.map(1.0)));
  EXPECT_NE(ColorMap::presetNames().find("NIH_fire"), std::string::npos);
}

TEST(ColorMap, SceneStopsAndErrors) {
  const auto parse = [](const std::string& cm) {
    return parseScene(nlohmann::json::parse(R"({"objects": [{"data": "gen:sphere:8", "colormap": )" + cm + "}]}"), "");
  };
  const SceneDesc s = parse(R"({"stops": [[0, 0, 0, 1], [0.25, 1, 0, 0], [1, 1, 1, 1]]})");
  EXPECT_EQ(s.objects[0].colormap, "custom");
  const ColorMap m = objectColorMap(s.objects[0]);
  EXPECT_NEAR(m.map(0.125).x, 0.5, 1e-12);
  EXPECT_NEAR(m.map(0.125).z, 0.5, 1e-12);
  const auto err = [&](const std::string& cm) {
    try {
      parse(cm);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err(R"("nonsense")").find("is not one of grayscale, viridis"), std::string::npos);
  EXPECT_NE(err(R"({"stops": [[0, 0, 0, 0]]})").find("2..256"), std::string::npos);
  EXPECT_NE(err(R"({"stops": [[0, 0, 0, 0], [0, 1, 1, 1]]})").find("increase"), std::string::npos);
  EXPECT_NE(err(R"({"stops": [[0, 0, 0, 0], [1, 2, 1, 1]]})").find("outside [0, 1]"), std::string::npos);
  EXPECT_NE(err(R"({"stops": [[0.1, 0, 0, 0], [1, 1, 1, 1]]})").find("from x = 0 to x = 1"), std::string::npos);
  EXPECT_NE(err(R"({"stops": [[0, 0, 0, 0], [1, 1, 1, 1]], "name": "x"})").find("unknown key"), std::string::npos);
  // Renderers use the scene's stops: a slice of a ramp coloured by them.
  ObjectDesc o = s.objects[0];
  o.data = "gen:ramp:9";
  o.mode = RenderMode::kSlice;
  o.windowLo = 0.0;
  o.windowHi = 1.0;
  const Camera cam = Camera::lookAt(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 45, 0.1, 10, 32, 32);
  const test::Rendered r = test::renderBoth(o, cam);
  EXPECT_LE(r.error.maxAbs, 1.0);
  const size_t c = 16 * 32 + 16;  // the centre: x = 0, value 0.5 -> between (1,0,0) and (1,1,1)
  ASSERT_TRUE(r.fast.hit(c));
  const Vec3d want = m.map(r.fast.value[c]);
  EXPECT_NEAR(r.fast.rgba[c * 4 + 0], std::lround(want.x * 255.0), 1.0);
  EXPECT_NEAR(r.fast.rgba[c * 4 + 1], std::lround(want.y * 255.0), 1.0);
}

TEST(LabelTable, ReadsTheAtlasTablesBesideTheData) {
  const std::string aal = "/usr/share/mricron/templates/aal.nii.gz";
  if (!std::filesystem::exists(aal)) GTEST_SKIP() << aal << " is not installed";
  const DataSet d = openData(aal);
  ASSERT_TRUE(d.volume->labelTable);
  const LabelTable& t = *d.volume->labelTable;
  EXPECT_EQ(t.colors.size(), 256u);
  EXPECT_EQ(t.names.at(1), "Precentral_L");
  EXPECT_EQ(t.names.at(2), "Precentral_R");
  EXPECT_GE(t.names.size(), 116u);
  // aal.nii.lut's first entries (768 bytes, planar): label 0 black... label 1 (255 red).
  std::ifstream in("/usr/share/mricron/templates/aal.nii.lut", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.size(), 768u);
  EXPECT_NEAR(t.colors[1].x, uint8_t(bytes[1]) / 255.0f, 1e-6);
  EXPECT_NEAR(t.colors[1].y, uint8_t(bytes[257]) / 255.0f, 1e-6);
  // A scene showing labels takes the table's colours; the renderers and the reference agree.
  SceneDesc desc;
  ObjectDesc o = test::object(aal, RenderMode::kSlice);
  o.labels = {1, 2, 3, 4};
  desc.objects = {o};
  DataCache cache;
  const BuiltScene scene = loadScene(desc, cache);
  EXPECT_EQ(scene.desc.objects[0].labelColors.size(), 256u);
  EXPECT_EQ(objectLabelColor(scene.desc.objects[0], 257), t.colors[1]);  // l mod 256
  // A grid without tables has none; a broken table beside the data is an error naming it.
  EXPECT_FALSE(openData("gen:labels:8").volume->labelTable);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "raystream-labeltable-test";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(aal, dir / "atlas.nii.gz", std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir / "atlas.nii.lut") << "garbage";
  try {
    openData((dir / "atlas.nii.gz").string());
    ADD_FAILURE() << "a broken table was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("atlas.nii.lut"), std::string::npos) << e.what();
  }
  std::filesystem::remove(dir / "atlas.nii.lut");
  std::ofstream(dir / "atlas.txt") << "1 First\n\n# comment\nx y\n7 Seventh more words\r\n";
  const auto names = openData((dir / "atlas.nii.gz").string()).volume->labelTable->names;
  EXPECT_EQ(names.size(), 2u);
  EXPECT_EQ(names.at(7), "Seventh");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rs
