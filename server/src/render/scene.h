// What to render: objects (a data source + mode + parameters), lights, camera, background.
//
// The description is plain data; render/scene_json.h reads and writes it as JSON (the
// schema is proto/scene.schema.json). A built Scene (render/scene_builder.h) holds the
// loaded data and one ObjectRenderer per object.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "math/types.h"
#include "render/render_modes.h"
#include "render/shading/colormap.h"

namespace rs {

struct Material {
  Vec3d color{0.92, 0.86, 0.78};
  double ambient = 0.12;
  double diffuse = 0.78;
  double specular = 0.25;
  double shininess = 40.0;
};

struct Light {
  enum class Type { kHeadlight, kDirectional };
  Type type = Type::kHeadlight;
  Vec3d direction{0.0, 0.0, -1.0};  // directional: the direction light travels, world space
  Vec3d color{1.0, 1.0, 1.0};
  double intensity = 1.0;
};

// 1D transfer function: colour and opacity at positions x in [0, 1] of the object's window,
// piecewise linear between points. Opacity is that of a slab `unitDistance` thick (world
// units), so images do not depend on how finely a ray is sampled. Empty points: the
// default, the object's colour map with opacity 0.5 x^2 (low values clear, high ones
// dense); unitDistance 0: 1/32 of the object's bounding-box diagonal.
struct TransferFunction {
  struct Point {
    double x;
    Vec3d rgb;
    double opacity;
  };
  std::vector<Point> points;
  double unitDistance = 0.0;
};

class JsonObject;

// Per-mode options: each group is read from (and checked against) the object keys it owns
// by its parse(); applyObjectParams (render/scene_json.h) hands every group the same
// JSON object. Which mode reads which keys: render/render_modes.h.

// iso, semi-iso-above, semi-iso-below. Key "iso".
struct IsoOptions {
  double value = 0.5;  // the iso value, in data units
  void parse(JsonObject& j);
};

// mip. Keys "mip_levels", "mip_threshold" (null clears it).
struct MipOptions {
  // 0 = exact maxima; N = N discretized grey levels over the window (thesis 3.17).
  int levels = 0;
  // Values at or below this are background noise, not shown (thesis 3.17).
  std::optional<double> threshold;
  void parse(JsonObject& j);
};

// volume, xray, average. Keys "transfer_function", "early_termination", "sample_step",
// "integration", "label_opacity".
struct VolumeOptions {
  TransferFunction transferFunction;
  bool earlyTermination = true;  // stop rays once their opacity reaches 0.995
  double sampleStep = 0.5;       // grids: sampling distance in smallest cell edges
  // Grids, volume mode: false = the sampled midpoint rule (one transfer-function lookup per
  // sample); true = pre-integrated segments between consecutive samples.
  bool preintegrated = false;
  // Label volumes without label_data: the labels' opacity per unit distance of the
  // transfer function.
  double labelOpacity = 0.5;
  // Grids, not from JSON: samples lie at t0 + (n + 1/2) h from the ray's entry t0 into this
  // box (the grid's frame) instead of the object's own: the bricks of an out-of-core volume
  // (render/bricked_renderer.h) sample where the whole grid would.
  std::optional<Box3d> latticeBox;
  void parse(JsonObject& j);
};

// Tet meshes, every mode (thesis 4.7): colour by another field, iso lines of the coloured
// field, mesh edges over the surface, and mesh clipping (whole tets inside the clip box and
// behind the near plane, instead of smooth cuts). Keys "color_field", "iso_lines",
// "mesh_edges", "mesh_clip".
struct TetFeatureOptions {
  std::string colorField;  // "" = the mode's own field
  int isoLines = 0;        // lines at this many equal steps over the window; 0 = none
  bool meshEdges = false;
  bool meshClip = false;
  void parse(JsonObject& j);
};

// Triangle surfaces coloured by another object's field (thesis 5.6.3). Key
// "color_interpolation"; "color_data" is read with the scene (parseObject: not by set_params),
// "color_field" by TetFeatureOptions.
struct SurfaceMapOptions {
  std::string colorData;  // a grid's data source; "" = the surface's own point field
  bool nearest = false;   // the nearest grid point's value instead of the trilinear one
  void parse(JsonObject& j);
};

// Surfaces, mode casting (thesis 5.6): the mold over the metal of a filling simulation
// (color_data). Keys "metal_field", "metal_iso", "mold_opacity", "value_regions".
struct CastingOptions {
  static constexpr int kBins = 32;  // result values discretized over the window (thesis 5.6.1)
  std::string metalField;           // "" = color_data's first field
  std::optional<double> metalIso;   // metal where metal_field >= this; unset: the middle of its range
  double moldOpacity = 0.25;        // the mold's opacity where the metal does not reach it
  uint32_t regionMask = ~0u;        // bit b: result values in bin b are shown (5.6.2)
  void parse(JsonObject& j);
};

// A slice plane through a grid or tet mesh (issue 20): the field sampled exactly on the plane
// (trilinear / barycentric), coloured by the object's colour map over its window (label
// fields: by label), opaque, cut to the object's bounds and clip box. Key "slices": a list of
// {"axis": "x" | "y" | "z", "position": world coordinate} or {"point": [..], "normal": [..]}.
// Mode "slice" draws the slices alone; every other mode of grids and tet meshes draws them
// with the object (a volume in front of a slice is composited over it).
struct SlicePlane {
  Vec3d point{0.0};
  Vec3d normal{0.0, 0.0, 1.0};  // unit
  int axis = -1;                // 0, 1, 2 for an axis plane (normal +x, +y, +z), else -1
  static constexpr size_t kMax = 8;
};

struct ObjectDesc {
  std::string data;       // file path or generator spec
  std::string field;      // "" = first field
  int timeStep = 0;
  RenderMode mode = RenderMode::kIso;
  // MIP / colour window [lo, hi] mapped to [0, 1]; unset: the field's value range.
  std::optional<double> windowLo, windowHi;
  Material material;
  std::string colormap = "viridis";  // value colouring where a mode colours by value
  // A scene's own colour map ("colormap": {"stops": [[x, r, g, b], ...]}); empty: the named one.
  std::vector<ColorMap::Stop> colormapStops;
  // Label colours from the data's label table (data/label_table.h), 256 entries (label l:
  // entry l mod 256), set by loadScene; empty: labelColor's distinct hues.
  std::vector<Vec3f> labelColors;
  AccelKind accel = AccelKind::kAuto;
  std::optional<Box3d> clipBox;  // world space; the object is cut to it
  // Out-of-core grids (render/bricked_renderer.h): the largest cell, in frame pixels, of the
  // levels drawn at full quality (0: level 0 everywhere). Key "brick_pixels".
  double brickPixels = 1.0;
  // Rays traced together through the trees: 1 (single rays), 4 (2x2) or 8 (4x2).
  int packet = 8;
  bool shadows = false;  // hard shadows of directional lights by shadow rays (thesis 2.6)
  // Label fields: the labels shown (rendered as the surfaces / solids of their regions
  // with the bitmask tree); empty: the field is scalar.
  // Tet meshes: the regions shown (the mesh's per-tet "region" ids; thesis 4.5.1.1).
  std::vector<int64_t> labels;
  // Grids, mode volume with labels: a second data set on the same grid whose (first)
  // field holds the labels (label + intensity: colour by label, opacity by this object's
  // field through the transfer function). Empty: the object's field is the label field,
  // shown with volume.labelOpacity.
  std::string labelData;

  std::vector<SlicePlane> slices;

  IsoOptions iso;
  MipOptions mip;
  VolumeOptions volume;
  TetFeatureOptions tet;
  SurfaceMapOptions surface;
  CastingOptions casting;
};

// Camera as the scene file gives it: explicit OpenGL matrices, or a look-at set, or
// "auto" (thesis 3.15 view: looking at the centre of the objects' bounds from
// `viewDirection` at a distance of one bounding-box diagonal, 45 degrees).
struct CameraDesc {
  enum class Kind { kAuto, kLookAt, kMatrices };
  Kind kind = Kind::kAuto;
  // kAuto: direction from the centre towards the eye; up vector.
  Vec3d viewDirection{0.0, 0.0, 1.0};
  double distanceScale = 1.0;  // eye distance in bounding-box diagonals
  // kLookAt:
  Vec3d eye{0.0, 0.0, 5.0}, target{0.0}, up{0.0, 1.0, 0.0};
  bool parallel = false;
  double fovYDeg = 45.0;
  std::optional<double> parallelHalfHeight;  // unset: half the bounds' diagonal
  std::optional<double> zNear, zFar;  // unset: fit to the scene bounds
  // kMatrices (column-major, as glGetDoublev returns them):
  Mat4d modelview{1.0}, projection{1.0};
};

// A point set of the user's (data/point_set.h; scene key "particles"): read and served by
// the server, drawn by the page (round sprites of a world-space radius, coloured by an
// attribute through a colour map), merged by depth with the server's frames.
struct ParticleDesc {
  std::string data;       // .csv, .vtp, .vtp.series, .h5
  std::string positions;  // CSV: "a,b,c" columns; HDF5: the dataset path; "": found
  std::string colorBy;    // an attribute, "v" (a vector's length) or "v[k]"; "": one colour
  std::string colormap = "viridis";
  std::optional<double> windowLo, windowHi;  // unset: the attribute's range
  Vec3d color{0.95, 0.7, 0.25};              // without color_by
  double radius = 0.0;                       // world units; 0: 1/250 of the scene's diagonal
  static constexpr int kMaxSets = 16;
};

struct SceneDesc {
  std::vector<ObjectDesc> objects;
  std::vector<ParticleDesc> particles;
  std::vector<Light> lights{Light{}};
  CameraDesc camera;
  Vec3d background{0.0, 0.0, 0.0};
  int width = 512, height = 512;
  // Thresholded screen interpolation (thesis 5.7.4.2; RenderOptions::screenInterpolation):
  // threshold in 8-bit colour units, 0 = off. Scene key "screen_interpolation"; unset = the
  // server's default (sessions: the config's stream.screen_interpolation, then set_stream).
  std::optional<int> screenInterpolation;
};

// The colour map an object colours values with: its own stops, else its named map (viridis
// for a name that is not known, which parsing refuses).
inline ColorMap objectColorMap(const ObjectDesc& d) {
  if (!d.colormapStops.empty()) return ColorMap(d.colormapStops);
  if (auto m = ColorMap::preset(d.colormap)) return *m;
  return *ColorMap::preset("viridis");
}

// The colour of label l of an object: its label table's, else a distinct hue per label.
inline Vec3f objectLabelColor(const ObjectDesc& d, int64_t l) {
  return d.labelColors.size() == 256 ? d.labelColors[size_t(uint64_t(l) & 255u)] : labelColor(l);
}

}  // namespace rs
