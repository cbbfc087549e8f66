#include "render/shading/colormap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <numbers>
#include <shared_mutex>
#include <sstream>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "data/label_table.h"
#include "util/error.h"

namespace rs {

namespace {

std::vector<ColorMap::Stop> sampled(int n, const auto& f) {
  std::vector<ColorMap::Stop> s;
  for (int i = 0; i < n; ++i) {
    const double x = double(i) / double(n - 1);
    s.push_back({x, glm::clamp(f(x), Vec3d(0.0), Vec3d(1.0))});
  }
  return s;
}

// sRGB transfer functions (linear light <-> display values).
double toLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double toSrgb(double c) {
  c = std::clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
}

// OpenImageIO's named maps, sampled at 65 points of a ramp (its tables are piecewise linear
// over fewer knots, so linear interpolation between the samples reproduces them).
std::vector<ColorMap::Stop> oiioMap(const char* name) {
  constexpr int kSamples = 65;
  OIIO::ImageBuf ramp(OIIO::ImageSpec(kSamples, 1, 1, OIIO::TypeDesc::FLOAT));
  for (int i = 0; i < kSamples; ++i) {
    const float v = float(i) / float(kSamples - 1);
    ramp.setpixel(i, 0, &v, 1);
  }
  const OIIO::ImageBuf rgb = OIIO::ImageBufAlgo::color_map(ramp, 0, name);
  if (rgb.has_error() || rgb.nchannels() != 3) throw errorf("OpenImageIO has no colour map '", name, "'");
  std::vector<ColorMap::Stop> s;
  for (int i = 0; i < kSamples; ++i) {
    float c[3];
    rgb.getpixel(i, 0, c, 3);
    // OpenImageIO's tables are scene-linear; the renderers' colours are display (sRGB) values.
    s.push_back({double(i) / double(kSamples - 1), Vec3d(toSrgb(c[0]), toSrgb(c[1]), toSrgb(c[2]))});
  }
  return s;
}

// Green (2011), "A colour scheme for the display of astronomical intensity images": a helix
// through the colour cube with lightness rising linearly (start 0.5, -1.5 rotations, hue 1).
Vec3d cubehelix(double x) {
  const double phi = 2.0 * std::numbers::pi * (0.5 / 3.0 - 1.5 * x);
  const double a = x * (1.0 - x) / 2.0;
  const double c = std::cos(phi), s = std::sin(phi);
  return {x + a * (-0.14861 * c + 1.78277 * s), x + a * (-0.29227 * c - 0.90649 * s), x + a * (1.97294 * c)};
}

// Moreland (2009), "Diverging Color Maps for Scientific Visualization": the two ends in Msh
// (polar CIELAB), interpolated through an unsaturated white middle, the hue of the
// saturated end adjusted near it. sRGB / D65 conversions.
constexpr Vec3d kWhite{0.95047, 1.0, 1.08883};
double labF(double t) { return t > 216.0 / 24389.0 ? std::cbrt(t) : (24389.0 / 27.0 * t + 16.0) / 116.0; }
double labFinv(double t) { return t * t * t > 216.0 / 24389.0 ? t * t * t : (116.0 * t - 16.0) / (24389.0 / 27.0); }

Vec3d msh(const Vec3d& srgb) {
  const Vec3d l(toLinear(srgb.x), toLinear(srgb.y), toLinear(srgb.z));
  const Vec3d xyz(0.4124 * l.x + 0.3576 * l.y + 0.1805 * l.z, 0.2126 * l.x + 0.7152 * l.y + 0.0722 * l.z,
                  0.0193 * l.x + 0.1192 * l.y + 0.9505 * l.z);
  const double fx = labF(xyz.x / kWhite.x), fy = labF(xyz.y / kWhite.y), fz = labF(xyz.z / kWhite.z);
  const double L = 116.0 * fy - 16.0, a = 500.0 * (fx - fy), b = 200.0 * (fy - fz);
  const double m = std::sqrt(L * L + a * a + b * b);
  return {m, m > 0.0 ? std::acos(L / m) : 0.0, std::atan2(b, a)};
}

Vec3d srgbOfMsh(const Vec3d& v) {
  const double L = v.x * std::cos(v.y), a = v.x * std::sin(v.y) * std::cos(v.z), b = v.x * std::sin(v.y) * std::sin(v.z);
  const double fy = (L + 16.0) / 116.0, fx = fy + a / 500.0, fz = fy - b / 200.0;
  const Vec3d xyz(kWhite.x * labFinv(fx), kWhite.y * labFinv(fy), kWhite.z * labFinv(fz));
  const Vec3d l(3.2406 * xyz.x - 1.5372 * xyz.y - 0.4986 * xyz.z, -0.9689 * xyz.x + 1.8758 * xyz.y + 0.0415 * xyz.z,
                0.0557 * xyz.x - 0.2040 * xyz.y + 1.0570 * xyz.z);
  return {toSrgb(l.x), toSrgb(l.y), toSrgb(l.z)};
}

double adjustHue(const Vec3d& sat, double mUnsat) {
  if (sat.x >= mUnsat) return sat.z;
  const double spin = sat.y * std::sqrt(mUnsat * mUnsat - sat.x * sat.x) / (sat.x * std::sin(sat.y));
  return sat.z > -std::numbers::pi / 3.0 ? sat.z + spin : sat.z - spin;
}

Vec3d diverging(const Vec3d& lo, const Vec3d& hi, double x) {
  Vec3d a = msh(lo), b = msh(hi);
  const double mid = std::max({a.x, b.x, 88.0});
  if (x < 0.5) {
    b = Vec3d(mid, 0.0, 0.0);
    x *= 2.0;
  } else {
    a = Vec3d(mid, 0.0, 0.0);
    x = 2.0 * x - 1.0;
  }
  if (a.y < 0.05 && b.y > 0.05) a.z = adjustHue(b, a.x);
  else if (b.y < 0.05 && a.y > 0.05) b.z = adjustHue(a, b.x);
  return srgbOfMsh((1.0 - x) * a + x * b);
}

std::vector<ColorMap::Stop> builtIn(const std::string& name) {
  if (name == "grayscale") return {{0.0, Vec3d(0.0)}, {1.0, Vec3d(1.0)}};
  if (name == "viridis" || name == "magma" || name == "inferno" || name == "plasma" || name == "turbo")
    return oiioMap(name.c_str());
  if (name == "cubehelix") return sampled(65, cubehelix);
  if (name == "coolwarm")
    return sampled(33, [](double x) { return diverging(Vec3d(59, 76, 192) / 255.0, Vec3d(180, 4, 38) / 255.0, x); });
  if (name == "bone")
    return {{0.0, {0.0, 0.0, 0.0}}, {0.375, {0.319, 0.319, 0.444}}, {0.75, {0.652, 0.777, 0.777}}, {1.0, {1.0, 1.0, 1.0}}};
  if (name == "hot")  // black, red, yellow, white in equal thirds
    return {{0.0, {0.0, 0.0, 0.0}}, {1.0 / 3.0, {1.0, 0.0, 0.0}}, {2.0 / 3.0, {1.0, 1.0, 0.0}}, {1.0, {1.0, 1.0, 1.0}}};
  if (name == "jet")  // dark blue, blue, cyan, yellow, red, dark red
    return {{0.0, {0.0, 0.0, 0.5}}, {0.125, {0.0, 0.0, 1.0}}, {0.375, {0.0, 1.0, 1.0}},
            {0.625, {1.0, 1.0, 0.0}}, {0.875, {1.0, 0.0, 0.0}}, {1.0, {0.5, 0.0, 0.0}}};
  return {};
}

std::vector<std::string> builtInNames() {
  std::vector<std::string> out;
  std::stringstream s(ColorMap::kPresetNames);
  for (std::string n; std::getline(s, n, ',');) out.push_back(n.substr(n.find_first_not_of(' ')));
  return out;
}

struct Registry {
  std::shared_mutex mutex;
  std::map<std::string, ColorMap> maps;  // built-in ones made when first asked for, registered ones
  std::vector<std::string> registered;   // in registration order
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

ColorMap::ColorMap(std::vector<Stop> stops) : stops_(std::move(stops)) {
  std::stable_sort(stops_.begin(), stops_.end(), [](const Stop& a, const Stop& b) { return a.x < b.x; });
}

std::optional<ColorMap> ColorMap::preset(const std::string& name) {
  Registry& r = registry();
  {
    std::shared_lock lock(r.mutex);
    const auto it = r.maps.find(name);
    if (it != r.maps.end()) return it->second;
  }
  std::vector<Stop> stops = builtIn(name);
  if (stops.empty()) return std::nullopt;
  std::unique_lock lock(r.mutex);
  return r.maps.emplace(name, ColorMap(std::move(stops))).first->second;
}

std::vector<std::string> ColorMap::names() {
  std::vector<std::string> out = builtInNames();
  std::shared_lock lock(registry().mutex);
  out.insert(out.end(), registry().registered.begin(), registry().registered.end());
  return out;
}

std::string ColorMap::presetNames() {
  std::string out;
  for (const std::string& n : names()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

void ColorMap::registerMap(const std::string& name, ColorMap map) {
  const auto b = builtInNames();
  if (std::find(b.begin(), b.end(), name) != b.end()) throw errorf("colour map '", name, "' is a built-in name");
  if (name.empty() || name.size() > 64) throw errorf("colour map name '", name, "' must have 1..64 characters");
  Registry& r = registry();
  std::unique_lock lock(r.mutex);
  if (!r.maps.count(name)) r.registered.push_back(name);
  r.maps.insert_or_assign(name, std::move(map));
}

ColorMap ColorMap::fromLut(const std::string& bytes, const std::string& what) {
  const std::vector<Vec3f> c = parseLutColors(bytes, what);
  std::vector<Stop> stops;
  for (int i = 0; i < 256; ++i) stops.push_back({double(i) / 255.0, Vec3d(c[size_t(i)])});
  return ColorMap(std::move(stops));
}

Vec3d ColorMap::map(double x) const {
  if (std::isnan(x) || stops_.empty()) return Vec3d(0.0);
  x = std::clamp(x, 0.0, 1.0);
  if (x <= stops_.front().x) return stops_.front().rgb;
  // Binary search: tables have up to 256 stops.
  const auto it = std::lower_bound(stops_.begin(), stops_.end(), x, [](const Stop& s, double v) { return s.x < v; });
  if (it == stops_.end()) return stops_.back().rgb;
  const Stop& b = *it;
  const Stop& a = *(it - 1);
  const double f = (x - a.x) / std::max(1e-300, b.x - a.x);
  return glm::mix(a.rgb, b.rgb, f);
}

std::string hexColors(const std::vector<Vec3d>& colors) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(colors.size() * 6);
  for (const Vec3d& c : colors)
    for (int ch = 0; ch < 3; ++ch) {
      const int v = int(std::lround(std::clamp(c[ch], 0.0, 1.0) * 255.0));
      out += kHex[v >> 4];
      out += kHex[v & 15];
    }
  return out;
}

std::string ColorMap::hexSamples(int n) const {
  std::vector<Vec3d> c;
  for (int i = 0; i < n; ++i) c.push_back(map(double(i) / double(n - 1)));
  return hexColors(c);
}

std::vector<std::string> registerColorTables(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  if (dir.empty()) return out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    std::fprintf(stderr, "raystream: colormaps_dir '%s' is not a folder; no colour tables registered\n", dir.c_str());
    return out;
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".lut") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const std::vector<std::string> builtIns = builtInNames();
  for (const fs::path& f : files) {
    std::string name = f.stem().string();
    if (std::find(builtIns.begin(), builtIns.end(), name) != builtIns.end()) name += "-lut";
    try {
      ColorMap::registerMap(name, ColorMap::fromLut(readTableFile(f.string()), f.filename().string()));
      out.push_back(name);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "raystream: colour table '%s' skipped: %s\n", f.string().c_str(), e.what());
    }
  }
  return out;
}

Vec3f labelColor(int64_t label) {
  const float h = std::fmod(float(label) * 0.6180339887f, 1.0f) * 6.0f;
  const float s = 0.55f, v = 0.92f;
  const int sector = int(h);
  const float f = h - float(sector), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (sector % 6) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

}  // namespace rs
