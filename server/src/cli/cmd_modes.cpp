// raystream modes: the render-mode table (render/render_modes.h), readable or as JSON.
// The JSON is what proto/generate_render_modes.py turns into the schema enum and the
// page's TypeScript module.
#include <cstdio>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "render/render_modes.h"
#include "util/args.h"

namespace rs {
namespace {

const char* coloringName(ValueColoring c) {
  switch (c) {
    case ValueColoring::kGrey: return "grey";
    case ValueColoring::kColormap: return "colormap";
    case ValueColoring::kSurface: return "surface";
  }
  return "?";
}

nlohmann::json modesJson() {
  nlohmann::json modes = nlohmann::json::array();
  for (const RenderModeInfo& m : renderModes()) {
    nlohmann::json kinds = nlohmann::json::array();
    for (DataKind k : kDataKinds)
      if (modeTakes(m.mode, k)) kinds.push_back(dataKindName(k));
    nlohmann::json keys = nlohmann::json::array();
    for (std::string_view rest = m.keys; !rest.empty();) {
      const size_t comma = rest.find(", ");
      keys.push_back(std::string(rest.substr(0, comma)));
      rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 2);
    }
    nlohmann::json row = {{"name", m.name},
                          {"kinds", kinds},
                          {"semi_transparent", m.semiTransparent},
                          {"coloring", coloringName(m.coloring)},
                          {"keys", keys},
                          {"summary", m.summary}};
    if (*m.alias) row["alias"] = m.alias;
    if (m.grids) row["grid_tree"] = accelName(m.gridTree);
    modes.push_back(std::move(row));
  }
  return modes;
}

}  // namespace

int runModes(int argc, char** argv) {
  ArgParser args("raystream modes", "raystream modes [--json]",
                 "The render modes: which data kinds take each, whether it is composited over opaque\n"
                 "objects (semi-transparent) or merged by depth, the grid tree accel auto picks, the\n"
                 "object keys it reads. --json prints the table proto/generate_render_modes.py reads.");
  args.flag("json", "print the table as JSON");
  if (!args.parse(argc, argv)) return 0;
  const nlohmann::json modes = modesJson();
  if (args.has("json")) {
    std::printf("%s\n", modes.dump(2).c_str());
    return 0;
  }
  for (const nlohmann::json& m : modes) {
    std::string kinds;
    for (const auto& k : m["kinds"]) kinds += (kinds.empty() ? "" : ", ") + k.get<std::string>();
    std::printf("%-15s %s\n", m["name"].get<std::string>().c_str(), m["summary"].get<std::string>().c_str());
    std::printf("%-15s data: %s; %s; colour: %s%s%s\n", "", kinds.c_str(),
                m["semi_transparent"].get<bool>() ? "composited over opaque objects" : "merged by depth",
                m["coloring"].get<std::string>().c_str(),
                m.contains("grid_tree") ? ("; grid tree: " + m["grid_tree"].get<std::string>()).c_str() : "",
                m.contains("alias") ? ("; also: " + m["alias"].get<std::string>()).c_str() : "");
    std::string keys;
    for (const auto& k : m["keys"]) keys += (keys.empty() ? "" : ", ") + k.get<std::string>();
    std::printf("%-15s keys: %s\n", "", keys.c_str());
  }
  return 0;
}

}  // namespace rs
