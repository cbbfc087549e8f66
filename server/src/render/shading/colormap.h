// Colour maps for scalar values in [0, 1]: piecewise linear in RGB between control points.
//
// Presets (ColorMap::preset): grayscale; the perceptually uniform sequential maps viridis,
// magma, inferno, plasma (sampled from OpenImageIO's tables, ImageBufAlgo::color_map) and
// cubehelix (Green 2011, computed); turbo (OpenImageIO: a rainbow with smooth lightness);
// the diverging coolwarm (Moreland 2009: interpolated in Msh space through a white middle,
// computed); the classics bone, hot and jet. More maps are registered at start-up
// (registerMap: the server's colormaps_dir of ImageJ / mricron .lut files), and a scene may
// give its own stops. Lookups are thread-safe; registering happens before serving.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "math/types.h"

namespace rs {

class ColorMap {
 public:
  struct Stop {
    double x;
    Vec3d rgb;
  };
  explicit ColorMap(std::vector<Stop> stops);
  // A preset or a registered map; nullopt for other names.
  static std::optional<ColorMap> preset(const std::string& name);
  // The built-in presets' names, comma-separated (then the registered ones, by presetNames()).
  static constexpr const char* kPresetNames =
      "grayscale, viridis, magma, inferno, plasma, cubehelix, turbo, coolwarm, bone, hot, jet";
  static std::vector<std::string> names();  // built-in, then registered, in order
  static std::string presetNames();         // names() joined by ", "
  // Adds (or replaces) a named map for the whole process; throws rs::Error for a built-in name.
  static void registerMap(const std::string& name, ColorMap map);

  // An ImageJ / mricron colour table (data/label_table.h parseLutColors) as 256 stops.
  // Throws rs::Error saying what is wrong.
  static ColorMap fromLut(const std::string& bytes, const std::string& what);

  Vec3d map(double x) const;  // x clamped to [0, 1]; NaN maps to black
  const std::vector<Stop>& stops() const { return stops_; }
  // n colours at x = i / (n - 1) as "rrggbb..." hex (the page's copy of the map).
  std::string hexSamples(int n = 256) const;

 private:
  std::vector<Stop> stops_;
};

// Colours as "rrggbb" hex per colour (components clamped to [0, 1], rounded to 8 bits): the
// protocol's form of colour tables (welcome.colormaps, opened label_colors).
std::string hexColors(const std::vector<Vec3d>& colors);

// Registers every .lut file of dir (sorted by name) as a colour map named by its file stem
// ("NIH_fire"; a built-in name gets "-lut"); a table that does not parse is skipped with a
// warning on stderr. Returns the names registered; "" registers nothing.
std::vector<std::string> registerColorTables(const std::string& dir);

// A distinct, stable colour per label (golden-ratio hues), for label fields.
Vec3f labelColor(int64_t label);

}  // namespace rs
