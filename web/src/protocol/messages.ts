// JSON messages of protocol 1 (proto/protocol.md, proto/*_messages.schema.json), the
// client-side checks of what we send, and readable text for the server's errors.
import type { Vec3 } from '../math/mat4';
import { kProtocol } from '../version';
import { kRenderModeTable, type DataKind, type RenderMode } from './render_modes';

export const kProtocolVersion = kProtocol;
export const kSubprotocol = 'raystream';

export type { DataKind, RenderMode } from './render_modes';
/** Every mode of scene.schema.json, in its order (the server's table, render_modes.ts). */
export const kRenderModes: readonly RenderMode[] = kRenderModeTable.map((m) => m.name);
const modesOf = (kind: DataKind) => kRenderModeTable.filter((m) => m.kinds.includes(kind)).map((m) => m.name);
/**
 * Modes per data kind in the order the mode menu offers them: grids refuse opaque, tet
 * meshes average; for tet meshes the mesh itself (opaque) comes first.
 */
export const kModesByKind: Record<DataKind, readonly RenderMode[]> = {
  grid: modesOf('grid'),
  tetmesh: ['opaque', ...modesOf('tetmesh').filter((m) => m !== 'opaque')],
  surface: modesOf('surface'),
};
/** The modes an object of this kind can be rendered in (all of them for an unknown kind). */
export function modesFor(kind: string | undefined): readonly RenderMode[] {
  return kind === 'grid' || kind === 'tetmesh' || kind === 'surface' ? kModesByKind[kind] : kRenderModes;
}
/**
 * Modes whose picture is not one opaque surface per pixel (the server's isSemiTransparent):
 * one depth per pixel cannot merge them, so the client sends its depth as the rays' far
 * bound (RSDB, implicit merge) and composites the result over its local geometry. Iso,
 * semi-iso and opaque frames are opaque surfaces (alpha 1): merged by depth (explicit).
 */
export const kSemiTransparentModes: readonly RenderMode[] = kRenderModeTable.filter((m) => m.semiTransparent).map((m) => m.name);
/** The server's colour map where a scene names none (server/src/render/scene.h). */
export const kDefaultColormap = 'viridis';

/**
 * What the pixels' colours say about the values, for the colour bar: 'grey' for MIP, x-ray
 * and average (grey levels over the window, whatever the colour map), 'colormap' where
 * values are coloured by the map (tet opaque, volume, a tet colour field), 'none' for
 * surfaces in their material colour (grid iso / semi-iso, label maps, tet surfaces, triangle
 * surfaces without a point field: hasField false).
 */
export function valueColoring(mode: RenderMode | undefined, kind: string | undefined, colorField?: string,
  hasField = true): 'grey' | 'colormap' | 'none' {
  if (kind === 'surface' && !hasField) return 'none';
  const coloring = kRenderModeTable.find((m) => m.name === mode)?.coloring ?? 'surface';
  if (coloring !== 'surface') return coloring;
  return kind === 'tetmesh' && colorField ? 'colormap' : 'none';
}

/** Modes that use the iso value. */
export const kIsoModes: readonly RenderMode[] = kRenderModeTable.filter((m) => m.keys.includes('iso')).map((m) => m.name);
/** The server's built-in colour maps (it may offer more: welcome.colormaps). */
export const kColormaps = ['grayscale', 'viridis', 'magma', 'inferno', 'plasma', 'cubehelix', 'turbo', 'coolwarm', 'bone', 'hot', 'jet'] as const;
/** A colour map's name: a built-in one, one the server registered, or 'custom' (the scene's stops). */
export type Colormap = string;
export const kColorEncodings = ['jpeg', 'png', 'raw', 'none'] as const;
export const kDepthEncodings = ['u16', 'u24', 'f32', 'none'] as const;
export const kDepthCompressions = ['deflate', 'zstd', 'none'] as const;
export const kAccels = ['auto', 'none', 'bit', 'bitmask', 'minmax', 'minmax-opt', 'max-opt'] as const;

export interface BoundsMsg { min: Vec3; max: Vec3 }

export interface StreamSettings {
  tile_size?: number;
  color?: (typeof kColorEncodings)[number];
  jpeg_quality?: number;
  depth?: (typeof kDepthEncodings)[number];
  depth_compression?: (typeof kDepthCompressions)[number];
  progressive?: boolean;
  /** Thresholded screen interpolation (thesis 5.7.4.2), 8-bit colour units, 0 = off. */
  screen_interpolation?: number;
  refine_after_ms?: number;
  /** Frames per second the server aims at while the camera moves (0..1000, 0 = off). */
  target_fps?: number;
  /** Largest estimated error the server may trade for speed (0..1, 0 = off). */
  max_error?: number;
}

export interface WelcomeMsg {
  type: 'welcome'; protocol: number; server: string; session: number; scenes: string[];
  datasets: string[]; generators?: boolean; limits: Record<string, number>; stream: StreamSettings;
  /** Every colour map the server knows: 256 samples as "rrggbb" each. */
  colormaps?: { name: string; colors: string }[];
}
export interface ProgressMsg {
  type: 'progress'; stage: 'load' | 'build'; fraction: number; message?: string; elapsed_ms?: number;
  eta_ms?: number; trees_built?: number; trees_mapped?: number;
}
/** Mode casting: result values in this many equal bins over the window (value_regions). */
export const kCastingBins = 32;
export interface CastingState {
  metal_field: string; metal_iso: number; mold_opacity: number; value_regions: number[]; bins: number;
}
export interface OpenedObject {
  data: string; mode: RenderMode; renderer?: string; kind: DataKind;
  /** Surfaces coloured by a grid's field (thesis 5.6.3). */
  color_data?: string; color_interpolation?: 'linear' | 'nearest';
  /** Mode casting: what the server holds. */
  casting?: CastingState;
  dims?: [number, number, number]; type?: string; range?: [number, number]; time_steps?: number;
  accel?: string; iso?: number; tets?: number;
  /** The colour window, when the scene sets one; the colour map the server uses. */
  window?: [number, number]; colormap?: string;
  /** Triangle surfaces: their size (range only when they have a point field). */
  triangles?: number; points?: number;
  /** Label + intensity: the data set holding the labels. */
  label_data?: string;
  /** Not sent by protocol-1 servers today; read when present. */
  labels?: number[];
  /** The object's slice planes as the server holds them. */
  slices?: SlicePlaneMsg[];
  /** Grids placed in their physical frame (NIfTI qform / sform, VTK direction): world = world_from_grid * grid
   *  (column major), the grid's own box, and the world frame's name ("RAS"). */
  world_from_grid?: number[]; grid_bounds?: BoundsMsg; space?: string;
  /** A scene's own colour map (colormap "custom"): 256 samples as "rrggbb". */
  colormap_colors?: string;
  /** Label maps with a label table (mricron's .lut / .txt beside the atlas): names by id, colours. */
  label_names?: Record<string, string>;
  label_colors?: string;
  label_table?: { colors: string | null; names: string | null };
}
/** One point set as `opened` describes it (proto/protocol.md, "Particles"). */
export interface OpenedParticles {
  data: string;
  count: number;
  steps: number;
  times: number[];
  attributes: { name: string; components: number; range: [number, number] }[];
  bounds: { min: [number, number, number]; max: [number, number, number] };
  matched_by_id?: boolean;
  color_by: string;
  colormap: string;
  color: [number, number, number];
  radius: number;
  range?: [number, number];
  window?: [number, number];
  notes?: string[];
}

/** The `particles` JSON before each binary step. */
export interface ParticlesMsg {
  type: 'particles'; set: number; step: number; time: number; count: number; total: number; color_by: string;
  encoding: 'uint16' | 'float32'; positions?: boolean; max_error: [number, number, number]; range?: [number, number]; value_max_error?: number; bytes: number;
}

export interface OpenedMsg {
  type: 'opened'; objects: OpenedObject[]; bounds: BoundsMsg; background?: Vec3; screen_interpolation?: number;
  /** The scene's point sets, drawn by the page (render/point_sets.ts). */
  particles?: OpenedParticles[];
  camera: { modelview: number[]; projection: number[]; viewport: [number, number] };
  /** The scene's lights (set_lights replaces them). */
  lights?: LightMsg[];
}
/** A light of the scene schema ($defs/light). */
export interface LightMsg { type: 'headlight' | 'directional'; direction?: Vec3; color?: Vec3; intensity?: number }
/** The answer to set_lights. */
export interface LightsMsg { type: 'lights'; lights: LightMsg[] }
export interface FrameMsg {
  type: 'frame'; frame: number; seq: number; width: number; height: number; scale: number;
  quality: 'coarse' | 'full'; tiles: number; tiles_total?: number; tile_size?: number;
  modelview: number[]; projection: number[]; near?: number; far?: number; render_ms?: number;
  encode_ms?: number; rays?: number; interpolated?: number; bytes?: number; path?: { id: string | number; index: number; count: number };
  /** The rays were cut at our RSDB depth bound of this seq. */
  depth_bound?: boolean;
  /** The time step each object was rendered at (frames of a playback are keyed by it). */
  time?: number[];
  /** The camera viewport [W, H] the frame is for: ceil(W / scale) x ceil(H / scale)
   * texels cover it (scale may be non-integer); absent from older servers (W = width x scale). */
  viewport?: [number, number];
  /** The server's estimate of the frame's error against the full-quality frame. */
  estimated_error?: number;
  /** What the server's time budget chose for this frame. */
  chosen?: { scale: number; mip_levels?: number; sample_step?: number; pyramid_level?: number; rung?: number; error_source?: string };
  /** Scenes with out-of-core (bricked) volumes: what the frame drew from the bricks resident;
   * with missing > 0 the server sends the camera again as bricks arrive. */
  bricks?: BricksMsg;
}
export interface BricksMsg {
  missing: number; regions: number; finest_level: number; coarsest_level: number; resident: number; queued: number;
  loads: number; evictions: number; refused: number; cache_bytes: number; cache_budget: number;
}
export interface SummaryMsg {
  type: 'summary'; object: number; kind: DataKind; scalar_type: string; range: [number, number];
  histogram: { lo: number; hi: number; counts: number[] }; labels?: number[];
  /** Tet meshes with a 'region' cell field: its distinct ids. */
  regions?: number[];
  fields?: string[];
  field?: string;
  /** The labels are those of the object's label_data (label + intensity). */
  label_data?: boolean;
  preview?: { dims: [number, number, number]; bounds: BoundsMsg; data: string };
}
export interface ErrorMsg { type: 'error'; code: string; message: string; field?: string; request?: string }
export interface StreamMsg extends StreamSettings { type: 'stream' }
export interface ParamsMsg { type: 'params'; objects?: unknown[] }
export interface StatsMsg { type: 'stats'; [key: string]: unknown }
export interface PongMsg { type: 'pong'; t?: number }
export interface PathDoneMsg { type: 'path_done'; id: string | number; frames: number }
/** Answer to play, and when a playback ends (playing false). */
export interface PlayingMsg {
  type: 'playing'; object: number; playing: boolean; step: number; steps: number; rate?: number; loop?: boolean;
  skip?: boolean; from?: number; to?: number; data_bytes_per_step?: number; accel_bytes_per_step?: number;
}

/** The answer to trace (a binary tracks message follows: protocol/tracks.ts). */
export interface TracedMsg {
  type: 'traced'; object: number; vector: string[]; tracers: number; points: number; steps: number; step_cells: number;
  keep_every?: number; dt: number; time?: number; max_speed?: number; integrator: 'rk4';
  ends: { steps?: number; left?: number; not_finite?: number; still?: number }; seconds?: number; bytes: number; id?: string | number;
}
export interface TraceRequest {
  vector: string;
  seeds: { points: number[] } | {
    count: number; box?: BoundsMsg; random_seed?: number;
    /** A lattice on this plane (inside box) instead of random seeds. */
    plane?: { origin: Vec3; normal: Vec3 };
    /** The grid points where this is largest ("speed": the field's length; or a field). */
    largest?: string;
  };
  object?: number; steps?: number; step_cells?: number; time?: number; step_time?: number; keep_every?: number; id?: string | number;
}
/** The answer to pick (proto/protocol.md, "Pick"). */
export interface PickedMsg {
  type: 'picked'; x: number; y: number; hit: boolean; id?: string | number;
  object?: number; kind?: DataKind; mode?: string; world?: [number, number, number]; depth?: number; value?: number | null;
  values?: Record<string, number | null>; label?: number | null; tet?: number; region?: number; vertex?: number;
  color_data_values?: Record<string, number | null>;
  /** The point lies on one of the object's slice planes. */
  slice?: boolean;
  /** The label's name from the label table. */
  label_name?: string;
}
/** A slice plane (common.schema.json#/$defs/slice_plane): an axis plane or point + normal. */
export type SlicePlaneMsg = { axis: 'x' | 'y' | 'z'; position: number } | { point: Vec3; normal: Vec3 };
/** The answer to get_slice (proto/protocol.md, "Slices"); a binary slice message follows. */
export interface SliceMsg {
  type: 'slice'; object: number; viewport: [number, number]; id?: string | number;
  plane: { point: Vec3; normal: Vec3; axis?: 'x' | 'y' | 'z' };
  origin: Vec3; u: Vec3; v: Vec3; rect: [number, number, number, number]; pixel_size: [number, number];
  window: [number, number]; colormap: string; labels: boolean; time: number; samples: number;
  range: [number, number] | null; values: boolean; bytes: number;
}
export type ServerMsg = WelcomeMsg | ProgressMsg | OpenedMsg | FrameMsg | SummaryMsg | ErrorMsg | StreamMsg |
  ParamsMsg | StatsMsg | PongMsg | PathDoneMsg | PlayingMsg | TracedMsg | ParticlesMsg | PickedMsg | SliceMsg | LightsMsg;

/** Parameters of set_params the UI changes (scene.schema.json object keys except data). */
export interface ObjectParams {
  mode?: RenderMode;
  iso?: number;
  window?: [number, number] | null;
  mip_levels?: number;
  mip_threshold?: number | null;
  labels?: number[];
  clip_box?: BoundsMsg | null;
  shadows?: boolean;
  packet?: 1 | 4 | 8;
  accel?: (typeof kAccels)[number];
  time?: number;
  field?: string;
  material?: { color?: Vec3; ambient?: number; diffuse?: number; specular?: number; shininess?: number };
  colormap?: Colormap;
  transfer_function?: TransferFunction;
  early_termination?: boolean;
  sample_step?: number;
  integration?: 'sampled' | 'preintegrated';
  label_opacity?: number;
  color_field?: string;
  iso_lines?: number;
  mesh_edges?: boolean;
  mesh_clip?: boolean;
  /** Surfaces with color_data: trilinear (linear) or the nearest grid point's value. */
  color_interpolation?: 'linear' | 'nearest';
  /** Mode casting (thesis 5.6): the metal threshold, the mold's opacity, the result bins shown. */
  metal_field?: string;
  metal_iso?: number | null;
  mold_opacity?: number;
  value_regions?: number[] | null;
  /** Slice planes through grids and tet meshes (null or [] clears). */
  slices?: SlicePlaneMsg[] | null;
}

/** scene.schema.json transfer_function: [x, r, g, b, opacity] over the window, x non-decreasing. */
export interface TransferFunction {
  points?: [number, number, number, number, number][];
  preset?: Colormap;
  unit_distance?: number;
}

/**
 * How the object's values relate to labels:
 *  labels  a label map shown by labels (the scene set `labels`: opened reports the
 *          bitmask tree that only label rendering uses, or the labels themselves);
 *  maybe   an integer field with few distinct values (summary.labels): it may be a label
 *          map or an intensity volume (the MRI brain has 130 values), so the toggles are
 *          offered collapsed;
 *  regions a tet mesh: regions come from its 'region' cell field, which the protocol
 *          does not list, so ids are typed;
 *  none    a float field, or no summary yet.
 */
export type LabelKind = 'labels' | 'maybe' | 'regions' | 'none';

export function labelKind(obj: OpenedObject | undefined, summary: SummaryMsg | null, params: ObjectParams): LabelKind {
  if (!obj) return 'none';
  if (obj.kind === 'tetmesh') return 'regions';
  if (obj.kind === 'surface') return 'none';
  const values = summary?.labels ?? [];
  if (values.length === 0) return 'none';
  if ((obj.labels && obj.labels.length > 0) || obj.accel === 'bitmask' || (params.labels && params.labels.length > 0)) return 'labels';
  return 'maybe';
}

export function helloMsg(client = 'raystream-web'): Record<string, unknown> {
  return { type: 'hello', protocol: kProtocolVersion, client };
}

export function setCameraMsg(seq: number, modelview: ArrayLike<number>, projection: ArrayLike<number>, viewport: [number, number]) {
  return { type: 'set_camera', seq, modelview: Array.from(modelview), projection: Array.from(projection), viewport };
}

export function setParamsMsg(params: ObjectParams, object = 0) {
  return { type: 'set_params', object, ...params };
}

export function parseServerMessage(text: string): ServerMsg {
  const m = JSON.parse(text) as ServerMsg;
  if (typeof m !== 'object' || m === null || typeof (m as { type?: unknown }).type !== 'string') {
    throw new Error('server message without a type');
  }
  return m;
}

// ---- Client-side checks -------------------------------------------------------------
// The server checks everything; the client checks what it sends as well, so that a bug
// or a bad UI value is reported at once, naming the field, with the code the server would
// use. Checks follow client_messages.schema.json; meaning checks (camera singularity, data
// paths, lo < hi) stay with the server ("schema-only" vectors).

export interface ClientCheckError { code: string; field: string; message: string }

type Check = (v: unknown) => string | null;
const isObj = (v: unknown): v is Record<string, unknown> => typeof v === 'object' && v !== null && !Array.isArray(v);
const num: Check = (v) => (typeof v === 'number' && Number.isFinite(v) ? null : 'a finite number');
const int = (lo: number, hi: number): Check => (v) =>
  typeof v === 'number' && Number.isInteger(v) && v >= lo && v <= hi ? null : `an integer in ${lo}..${hi}`;
const bool: Check = (v) => (typeof v === 'boolean' ? null : 'true or false');
const str = (maxLength = Infinity): Check => (v) => (typeof v === 'string' && v.length <= maxLength ? null : 'a string');
const oneOf = (values: readonly unknown[]): Check => (v) => (values.includes(v) ? null : `one of ${values.map((x) => JSON.stringify(x)).join(', ')}`);
const nullable = (c: Check): Check => (v) => (v === null ? null : c(v));
const numArray = (n: number): Check => (v) =>
  Array.isArray(v) && v.length === n && v.every((x) => num(x) === null) ? null : `${n} finite numbers`;
const viewport: Check = (v) =>
  Array.isArray(v) && v.length === 2 && v.every((x) => int(1, 16384)(x) === null) ? null : '[width, height], integers in 1..16384';
const rgb: Check = (v) => (Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number' && x >= 0 && x <= 1) ? null : 'an RGB triple in [0, 1]');
const box: Check = (v) => {
  if (!isObj(v)) return 'an object {min, max}';
  const extra = Object.keys(v).find((k) => k !== 'min' && k !== 'max');
  if (extra) return `an object {min, max} (unknown key ${extra})`;
  return numArray(3)(v.min) === null && numArray(3)(v.max) === null ? null : 'an object {min, max} of 3 numbers each';
};
const material: Check = (v) => {
  if (!isObj(v)) return 'an object';
  const spec: Record<string, Check> = { color: rgb, ambient: range01, diffuse: range01, specular: range01, shininess: (x) => (typeof x === 'number' && x >= 1 && x <= 1000 ? null : 'a number in 1..1000') };
  for (const [k, x] of Object.entries(v)) {
    if (!spec[k]) return `an object without key ${k}`;
    const e = spec[k](x);
    if (e) return `${k}: ${e}`;
  }
  return null;
};
function transferFunction(v: unknown): string | null {
  if (!isObj(v)) return 'an object {points?, preset?, unit_distance?}';
  for (const [k, x] of Object.entries(v)) {
    if (k === 'preset') { const e = str(64)(x); if (e) return `preset: ${e}`; continue; }
    if (k === 'unit_distance') { if (!(typeof x === 'number' && x > 0 && Number.isFinite(x))) return 'unit_distance: a number > 0'; continue; }
    if (k !== 'points') return `an object without key ${k}`;
    if (!Array.isArray(x) || x.length < 2 || x.length > 256) return 'points: 2..256 entries [x, r, g, b, opacity]';
    for (const p of x) {
      if (!Array.isArray(p) || p.length !== 5 || !p.every((c) => typeof c === 'number' && c >= 0 && c <= 1)) {
        return 'points: entries of 5 numbers in [0, 1] ([x, r, g, b, opacity])';
      }
    }
  }
  return null;
}
function range01(v: unknown): string | null {
  return typeof v === 'number' && v >= 0 && v <= 1 ? null : 'a number in [0, 1]';
}

const slicePlane: Check = (v) => {
  if (!isObj(v)) return 'a plane: {axis, position} or {point, normal}';
  const keys = Object.keys(v);
  if ('axis' in v || 'position' in v) {
    if ('point' in v || 'normal' in v) return '@axis either axis and position, or point and normal';
    if (!['x', 'y', 'z'].includes(v.axis as string)) return '@axis one of "x", "y", "z"';
    if (typeof v.position !== 'number' || !Number.isFinite(v.position)) return '@position a finite number';
    return keys.every((k) => k === 'axis' || k === 'position') ? null : `@${keys.find((k) => k !== 'axis' && k !== 'position')} an unknown key`;
  }
  const vec = (x: unknown) => Array.isArray(x) && x.length === 3 && x.every((c) => typeof c === 'number' && Number.isFinite(c));
  if (!vec(v.point)) return '@point three finite numbers';
  if (!vec(v.normal) || (v.normal as number[]).every((c) => c === 0)) return '@normal three finite numbers, not all 0';
  return keys.every((k) => k === 'point' || k === 'normal') ? null : `@${keys.find((k) => k !== 'point' && k !== 'normal')} an unknown key`;
};
const slices: Check = (v) => {
  if (!Array.isArray(v) || v.length > 8) return 'a list of at most 8 planes';
  for (let i = 0; i < v.length; i++) {
    const e = slicePlane(v[i]);
    if (e) return e.startsWith('@') ? `@[${i}].${e.slice(1)}` : `@[${i}] ${e}`;
  }
  return null;
};

const colormapParam: Check = (v) => {
  if (typeof v === 'string') return v.length >= 1 && v.length <= 64 ? null : 'a colour map name';
  if (!isObj(v) || Object.keys(v).some((k) => k !== 'stops')) return 'a colour map name or {stops: [[x, r, g, b], ...]}';
  const s = v.stops;
  if (!Array.isArray(s) || s.length < 2 || s.length > 256) return '@stops 2..256 stops [x, r, g, b]';
  for (const e of s) if (!Array.isArray(e) || e.length !== 4 || !e.every((c) => typeof c === 'number' && c >= 0 && c <= 1)) return '@stops stops of 4 numbers in [0, 1]';
  return null;
};

const kObjectParamChecks: Record<string, Check> = {
  object: int(0, 15), field: str(), time: int(0, Number.MAX_SAFE_INTEGER), mode: oneOf(kRenderModes), iso: num,
  window: nullable(numArray(2)), accel: oneOf(kAccels), material, colormap: colormapParam, clip_box: nullable(box),
  packet: oneOf([1, 4, 8]), shadows: bool, mip_levels: int(0, 65536), mip_threshold: nullable(num),
  labels: (v) => (Array.isArray(v) && v.length >= 1 && v.every((x) => Number.isInteger(x)) ? null : 'a non-empty list of integers'),
  transfer_function: transferFunction, early_termination: bool, sample_step: (v) => (typeof v === 'number' && v >= 1 / 64 && v <= 16 ? null : 'a number in [1/64, 16]'), label_opacity: range01, integration: oneOf(['sampled', 'preintegrated']), color_field: str(), iso_lines: int(0, 1000),
  mesh_edges: bool, mesh_clip: bool, color_interpolation: oneOf(['linear', 'nearest']), metal_field: str(), metal_iso: nullable(num),
  mold_opacity: range01, slices: nullable(slices),
  value_regions: nullable((v) => (Array.isArray(v) && v.length <= kCastingBins && v.every((x) => Number.isInteger(x) && x >= 0 && x < kCastingBins) ? null : `a list of bins 0..${kCastingBins - 1}`)),
};

const kMessageChecks: Record<string, { required: string[]; fields: Record<string, Check>; together?: string[] }> = {
  hello: { required: ['protocol'], fields: { protocol: (v) => (v === kProtocolVersion ? null : `protocol ${kProtocolVersion}`), token: str(256), client: str(256) } },
  open: {
    required: ['scene'],
    fields: { scene: (v) => (typeof v === 'string' || isObj(v) ? null : 'a scene name or a scene object'), viewport },
  },
  set_camera: { required: ['seq', 'modelview', 'projection', 'viewport'], fields: { seq: int(0, 4294967295), modelview: numArray(16), projection: numArray(16), viewport } },
  set_params: { required: [], fields: kObjectParamChecks },
  set_stream: {
    required: [],
    fields: { tile_size: int(8, 1024), color: oneOf(kColorEncodings), jpeg_quality: int(1, 100), depth: oneOf(kDepthEncodings), depth_compression: oneOf(kDepthCompressions), progressive: bool,
      screen_interpolation: int(0, 255), target_fps: (v) => (typeof v === 'number' && v >= 0 && v <= 1000 ? null : 'a number in 0..1000 (0 = off)'),
      max_error: (v) => (typeof v === 'number' && v >= 0 && v <= 1 ? null : 'a number in 0..1 (0 = off)') },
  },
  request_frame: { required: [], fields: { all: bool } },
  trace: {
    required: ['vector', 'seeds'],
    fields: {
      id: (v) => ((typeof v === 'string' && v.length <= 128) || Number.isInteger(v) ? null : 'a string or an integer'),
      object: int(0, 15), vector: (v) => (typeof v === 'string' && v.length >= 1 && v.length <= 256 ? null : 'a vector array name or three field names'),
      seeds: (v) => {
        if (!isObj(v)) return 'an object: points, or count (and box)';
        if ('points' in v) {
          const p = v.points;
          return Array.isArray(p) && p.length >= 3 && p.length % 3 === 0 && p.every((x) => typeof x === 'number' && Number.isFinite(x)) && !('count' in v)
            ? null : '@points x, y, z per seed (a multiple of 3 finite numbers), without count';
        }
        if ('plane' in v && 'largest' in v) return '@largest either plane or largest';
        return typeof v.count === 'number' && Number.isInteger(v.count) && v.count >= 1 && v.count <= 1000000 ? null : '@count an integer in 1..1000000';
      },
      steps: int(0, 100000), step_cells: (v) => (typeof v === 'number' && v >= 0.001 && v <= 64 ? null : 'a number in [0.001, 64]'),
      time: (v) => (typeof v === 'number' && v >= 0 ? null : 'a number >= 0'), step_time: (v) => (typeof v === 'number' && v > 0 ? null : 'a number > 0'),
      keep_every: int(1, 100000),
    },
  },
  render_path: {
    required: ['id', 'path', 'viewport'],
    fields: { id: (v) => (typeof v === 'string' || Number.isInteger(v) ? null : 'a string or an integer'), path: (v) => (isObj(v) ? null : 'a camera path object'), viewport },
  },
  play: {
    required: ['rate'],
    fields: { object: int(0, 15), rate: (v) => (typeof v === 'number' && v >= 0 && v <= 1000 ? null : 'a number in [0, 1000] (0 stops)'), loop: bool, skip: bool, from: int(0, 1000000), to: int(0, 1000000) },
  },
  get_particles: {
    required: [],
    fields: {
      id: (v) => ((typeof v === 'string' && v.length <= 128) || Number.isInteger(v) ? null : 'a string or an integer'),
      set: int(0, 15), steps: (v) => (Array.isArray(v) && v.length >= 1 && v.length <= 64 && v.every((x) => Number.isInteger(x) && x >= 0 && x < 100000) ? null : 'a list of 1..64 step indices'),
      color_by: str(256), max_count: int(0, 50000000), encoding: oneOf(['uint16', 'float32']), positions: bool,
    },
  },
  pick: {
    required: ['x', 'y'],
    fields: {
      id: (v) => ((typeof v === 'string' && v.length <= 128) || Number.isInteger(v) ? null : 'a string or an integer'),
      x: (v) => (typeof v === 'number' && v >= 0 && v <= 1e6 ? null : 'a pixel coordinate >= 0'),
      y: (v) => (typeof v === 'number' && v >= 0 && v <= 1e6 ? null : 'a pixel coordinate >= 0'),
      modelview: numArray(16), projection: numArray(16), viewport,
    },
    together: ['modelview', 'projection', 'viewport'],
  },
  get_slice: {
    required: ['plane', 'viewport'],
    fields: {
      id: (v) => ((typeof v === 'string' && v.length <= 128) || Number.isInteger(v) ? null : 'a string or an integer'),
      object: int(0, 15), plane: slicePlane, viewport,
      rect: (v) => (Array.isArray(v) && v.length === 4 && v.every((x) => typeof x === 'number' && Number.isFinite(x)) ? null : '[s0, t0, s1, t1]'),
      up: numArray(3), time: int(0, 1000000), values: bool,
    },
  },
  set_lights: {
    required: ['lights'],
    fields: {
      lights: (v) => {
        if (!Array.isArray(v) || v.length > 8) return 'a list of at most 8 lights';
        for (let i = 0; i < v.length; i++) {
          const l = v[i];
          if (!isObj(l)) return `@[${i}] an object {type, direction, color, intensity}`;
          const bad = Object.keys(l).find((k) => !['type', 'direction', 'color', 'intensity'].includes(k));
          if (bad) return `@[${i}].${bad} an unknown key`;
          if (l.type !== undefined && l.type !== 'headlight' && l.type !== 'directional') return `@[${i}].type headlight or directional`;
          if (l.intensity !== undefined && !(typeof l.intensity === 'number' && l.intensity >= 0 && l.intensity <= 10)) return `@[${i}].intensity a number in [0, 10]`;
          if (l.direction !== undefined && numArray(3)(l.direction)) return `@[${i}].direction [x, y, z]`;
          if (l.color !== undefined && (numArray(3)(l.color) || !(l.color as number[]).every((c) => c >= 0 && c <= 1))) return `@[${i}].color [r, g, b] in [0, 1]`;
        }
        return null;
      },
    },
  },
  get_stats: { required: [], fields: {} },
  get_summary: { required: [], fields: { object: int(0, 15), preview: (v) => (v !== 1 && int(0, 128)(v) === null ? null : '0 (no preview) or an integer in 2..128') } },
  ping: { required: [], fields: { t: num } },
};

/** Checks a client message; null when it is fine, else the server's code and field. */
export function checkClientMessage(m: unknown): ClientCheckError | null {
  if (!isObj(m) || typeof m.type !== 'string') return { code: 'invalid_field', field: 'type', message: 'a message needs a string "type"' };
  const spec = kMessageChecks[m.type];
  if (!spec) return { code: 'unknown_type', field: 'type', message: `unknown message type "${m.type}" (one of ${Object.keys(kMessageChecks).join(', ')})` };
  if (m.type === 'hello' && m.protocol !== undefined && m.protocol !== kProtocolVersion) {
    return { code: 'unsupported_protocol', field: 'protocol', message: `protocol ${JSON.stringify(m.protocol)} is not supported (1)` };
  }
  // Present fields first, then missing ones: the server reports in that order too.
  for (const [k, v] of Object.entries(m)) {
    if (k === 'type') continue;
    const check = spec.fields[k];
    if (!check) return { code: 'invalid_field', field: k, message: `${m.type}: unknown key "${k}"` };
    const err = check(v);
    // "@sub what": the error is in the key's member sub (the server names "key.sub").
    const sub = err?.startsWith('@') ? err.slice(1, err.indexOf(' ')) : null;
    if (err) return { code: 'invalid_field', field: sub ? (sub.startsWith('[') ? `${k}${sub}` : `${k}.${sub}`) : k, message: `${m.type}: "${k}" is ${JSON.stringify(v)}; it must be ${sub ? err.slice(err.indexOf(' ') + 1) : err}` };
  }
  for (const r of spec.required) {
    if (!(r in m)) return { code: 'invalid_field', field: r, message: `${m.type}: "${r}" is missing` };
  }
  // Keys given all together or not at all (the server names the first missing one).
  if (spec.together && spec.together.some((k) => k in m)) {
    const missing = spec.together.find((k) => !(k in m));
    if (missing) return { code: 'invalid_field', field: missing, message: `${m.type}: "${missing}" is required with ${spec.together.filter((k) => k !== missing).join(' and ')}` };
  }
  return null;
}

const kErrorHints: Record<string, string> = {
  bad_json: 'the message was not valid JSON',
  bad_message: 'the server did not accept a binary message',
  too_large: 'a message was too large for the server',
  unknown_type: 'the server does not know this request',
  invalid_field: 'a request field was invalid',
  unsupported_protocol: 'the server speaks another protocol version',
  not_authenticated: 'a token is needed (add ?token=... to the page address)',
  forbidden: 'the token does not allow this data',
  invalid_path: 'the data path is not allowed',
  not_found: 'no such scene or data file',
  invalid_camera: 'the camera was rejected',
  limit: 'a server limit was reached',
  no_scene: 'no scene is open yet',
  no_camera: 'no camera was set yet',
  over_budget: 'the server has not enough memory for this scene',
  load_failed: 'the data could not be loaded',
  invalid_params: 'these parameters do not work together',
  render_failed: 'the server failed to render',
  internal: 'the server had an internal error',
};

/** One line for the error panel: what failed, where, and the server's own words. */
export function describeError(e: ErrorMsg): string {
  const what = kErrorHints[e.code] ?? e.code;
  const where = [e.request && `in ${e.request}`, e.field && `field "${e.field}"`].filter(Boolean).join(', ');
  return `${what.charAt(0).toUpperCase()}${what.slice(1)}${where ? ` (${where})` : ''}: ${e.message}`;
}
