// The render modes, in one table: names, which data kinds take them, how they merge with
// other objects, the grid tree they default to, the object keys they read, a one-line
// description. Parsing, validation, the CLI help, error messages, the schemas' enums
// (proto/common.schema.json#/$defs/render_mode) and the page's module
// (web/src/protocol/render_modes.ts) all come from here: `raystream modes --json` prints
// the table, proto/generate_render_modes.py writes the schema enum and the TypeScript
// module from it, and the ctest proto.render_modes checks that they agree.
//
// Adding a mode: a row in kRenderModeTable and its enumerator, the kernel, the reference
// renderer; then run proto/generate_render_modes.py.
#pragma once

#include <iterator>
#include <optional>
#include <span>
#include <string>

namespace rs {

enum class RenderMode {
  kIso,           // iso surface of a field (grids: exact trilinear, tets: linear)
  kSemiIsoAbove,  // the region where the field is >= iso, as a solid (cut faces shown)
  kSemiIsoBelow,  // the region where the field is <= iso
  kMip,           // maximum intensity projection
  kOpaque,        // tet meshes: the mesh as an opaque solid, coloured by the field
  kVolume,        // emission-absorption volume rendering with a transfer function
  kXray,          // the integral of the (windowed) field along the ray
  kAverage,       // grids: the mean of the windowed field along the ray's chord through the data
  kCasting,       // surfaces: a casting mold over the metal of a filling simulation (thesis 5.6)
  kSlice          // grids and tets: the object's slice planes alone (ObjectDesc::slices)
};

// Which acceleration structure a grid kernel uses. kNone is the unaccelerated baseline
// (cell-by-cell DDA); kAuto picks the mode's default tree (RenderModeInfo::gridTree),
// the bitmask tree for label fields.
enum class AccelKind { kAuto, kNone, kBit, kBitmask, kMinMax, kMinMaxOpt, kMaxOpt };
const char* accelName(AccelKind accel);
std::optional<AccelKind> parseAccel(const std::string& name);
inline constexpr const char* kAccelNames = "auto, none, bit, bitmask, minmax, minmax-opt, max-opt";

// The kinds of data an object renders.
enum class DataKind { kGrid, kTetMesh, kSurface };
inline constexpr DataKind kDataKinds[] = {DataKind::kGrid, DataKind::kTetMesh, DataKind::kSurface};
const char* dataKindName(DataKind kind);  // "grid", "tetmesh", "surface" (the protocol's names)
const char* dataKindPlural(DataKind kind);  // "grids", "tet meshes", "surfaces" (messages)

// What the pixel colours say about the values (the page's colour bar): grey levels over
// the window, the object's colour map, or the material colour of a surface (tet surfaces
// with a colour field are coloured by the map).
enum class ValueColoring { kGrey, kColormap, kSurface };

struct RenderModeInfo {
  RenderMode mode;
  const char* name;
  const char* alias;  // a second name the CLI accepts ("" = none)
  bool grids, tets, surfaces;  // the data kinds that take the mode
  // Composited over opaque objects (rays traced up to their depth), not merged by depth;
  // the page sends its depth as the rays' far bound for these.
  bool semiTransparent;
  ValueColoring coloring;
  AccelKind gridTree;   // grids: the tree accel "auto" picks (render/kernels/grid)
  // The object keys the mode reads beyond the common ones (data, field, time, mode, accel,
  // clip_box, colormap; slices for grids and tet meshes), comma-separated; iso_lines, mesh_edges and mesh_clip are read by tet
  // meshes only, color_data and color_interpolation by surfaces only; color_field by both
  // (tets: a field of the mesh; surfaces: a field of color_data).
  const char* keys;
  const char* summary;  // one line for help texts and the schema
};

inline constexpr RenderModeInfo kRenderModeTable[] = {
    {RenderMode::kIso, "iso", "", true, true, false, false, ValueColoring::kSurface, AccelKind::kMinMaxOpt,
     "iso, labels, material, shadows, packet, color_field, iso_lines, mesh_edges",
     "iso surface of the field at 'iso' (grids: exact trilinear; tets: linear per tet)"},
    {RenderMode::kSemiIsoAbove, "semi-iso-above", "", true, true, false, false, ValueColoring::kSurface, AccelKind::kMaxOpt,
     "iso, labels, material, shadows, packet, color_field, iso_lines, mesh_edges",
     "the region where the field is >= iso, as a solid (cut faces at the clip box and near plane)"},
    {RenderMode::kSemiIsoBelow, "semi-iso-below", "", true, true, false, false, ValueColoring::kSurface,
     AccelKind::kMinMaxOpt,
     "iso, labels, material, shadows, packet, color_field, iso_lines, mesh_edges",
     "the region where the field is <= iso, as a solid"},
    {RenderMode::kMip, "mip", "", true, true, false, true, ValueColoring::kGrey, AccelKind::kMaxOpt,
     "window, mip_levels, mip_threshold, packet", "maximum intensity projection, grey over the window"},
    {RenderMode::kOpaque, "opaque", "", false, true, true, false, ValueColoring::kColormap, AccelKind::kAuto,
     "window, material, shadows, packet, color_field, iso_lines, mesh_edges, mesh_clip, color_data, "
     "color_interpolation",
     "tet meshes: the mesh as an opaque solid, its boundary coloured by the field; surfaces: the triangles, "
     "coloured by a point field or the material"},
    {RenderMode::kVolume, "volume", "dvr", true, true, false, true, ValueColoring::kColormap, AccelKind::kMaxOpt,
     "transfer_function, window, early_termination, sample_step, integration, labels, label_data, label_opacity",
     "emission-absorption volume rendering with transfer_function"},
    {RenderMode::kXray, "xray", "", true, true, false, true, ValueColoring::kGrey, AccelKind::kMaxOpt,
     "window, transfer_function.unit_distance, sample_step",
     "the integral of the windowed field along the ray (1 - exp(-sum / unit_distance))"},
    {RenderMode::kAverage, "average", "", true, false, false, true, ValueColoring::kGrey, AccelKind::kMaxOpt,
     "window, sample_step", "grids: the mean of the windowed field along the ray's chord through the data"},
    {RenderMode::kCasting, "casting", "", false, false, true, true, ValueColoring::kColormap, AccelKind::kAuto,
     "color_data, color_field, metal_field, metal_iso, mold_opacity, value_regions, color_interpolation, window",
     "surfaces: a casting mold, semi-transparent, over the metal of color_data's metal_field (where it is >= "
     "metal_iso) coloured by its color_field, mapped onto the mold where the metal reaches it (thesis 5.6)"},
    {RenderMode::kSlice, "slice", "", true, true, false, false, ValueColoring::kColormap, AccelKind::kNone,
     "slices, window, labels",
     "the object's slices alone: the field sampled exactly on each plane (trilinear / barycentric), coloured by "
     "the colour map over the window (label fields by label), opaque"},
};

constexpr bool tableInEnumOrder() {
  for (size_t i = 0; i < std::size(kRenderModeTable); ++i)
    if (size_t(kRenderModeTable[i].mode) != i) return false;
  return true;
}
static_assert(tableInEnumOrder(), "kRenderModeTable: one row per RenderMode, in enum order");

inline std::span<const RenderModeInfo> renderModes() { return kRenderModeTable; }
constexpr const RenderModeInfo& renderModeInfo(RenderMode mode) { return kRenderModeTable[size_t(mode)]; }
constexpr const char* renderModeName(RenderMode mode) { return renderModeInfo(mode).name; }
// The mode of a name (or the CLI's alias, when allowAlias).
std::optional<RenderMode> parseRenderMode(const std::string& name, bool allowAlias = false);
// "iso, semi-iso-above, ..." in table order: every mode, or those a data kind takes.
std::string renderModeNames();
std::string renderModeNames(DataKind kind);
bool modeTakes(RenderMode mode, DataKind kind);
// Throws rs::Error "mode 'opaque' is for tet meshes and surfaces; grids take iso, ..." when the kind
// does not take the mode.
void requireModeFor(RenderMode mode, DataKind kind);
// Modes composited over opaque objects (traced up to their depth) rather than merged by depth.
constexpr bool isSemiTransparent(RenderMode m) { return renderModeInfo(m).semiTransparent; }

}  // namespace rs
