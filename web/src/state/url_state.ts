// The view in the page's address (issue 20, shareable state): the scene, mode, iso value,
// colour map and window, clip box, and the camera (target, direction, distance, up, field of
// view, projection) as query parameters, so a link opens the same picture. Values that do not
// parse are ignored and reported (the page opens with the scene's own).
import type { OrbitState } from '../math/orbit_camera';
import { kRenderModes, type Colormap } from '../protocol/messages';

export interface ViewState {
  mode?: string;
  iso?: number;
  colormap?: Colormap;
  window?: [number, number];
  clip?: { min: [number, number, number]; max: [number, number, number] };
  camera?: OrbitState;
  /** The page's background, RGB in [0, 1]. */
  background?: [number, number, number];
  /** The transfer function's opacity points over the window (the editor's), x and opacity in [0, 1]. */
  tf?: { x: number; a: number }[];
  /** Stream settings the viewer chose: colour encoding, JPEG quality, frames/s under motion. */
  stream?: { color?: string; jpeg_quality?: number; target_fps?: number };
  /** The slice planes (state/slice_state.ts): positions, which are in 3D, the 2D views on. */
  slices?: { position: [number, number, number]; shown: [boolean, boolean, boolean]; views: boolean; oblique?: [number, number, number] | null };
}

/** The query keys this module owns (the rest of the address is kept as it is). */
export const kViewKeys = ['mode', 'iso', 'colormap', 'window', 'clip', 'cam', 'bg', 'slices', 'stream', 'tf'] as const;

const fmt = (v: number) => Number(v.toPrecision(9)).toString();

function numbers(text: string | null, n: number): number[] | null {
  if (text === null) return null;
  const v = text.split(',').map(Number);
  return v.length === n && v.every(Number.isFinite) ? v : null;
}

/** Writes the state into the parameters (removing the keys it does not set). */
export function writeViewState(q: URLSearchParams, s: ViewState): void {
  for (const k of kViewKeys) q.delete(k);
  if (s.mode) q.set('mode', s.mode);
  if (s.iso !== undefined) q.set('iso', fmt(s.iso));
  if (s.colormap) q.set('colormap', s.colormap);
  if (s.window) q.set('window', s.window.map(fmt).join(','));
  if (s.clip) q.set('clip', [...s.clip.min, ...s.clip.max].map(fmt).join(','));
  if (s.background) q.set('bg', s.background.map((v) => fmt(v)).join(','));
  // tf=x:a,x:a,... (opacity points over the window)
  if (s.tf && s.tf.length >= 2) q.set('tf', s.tf.map((p) => `${fmt(p.x)}:${fmt(p.a)}`).join(','));
  // stream=color[,jpeg quality][,fps]: e.g. "jpeg,85,30", "png,,15"
  if (s.stream && (s.stream.color || s.stream.jpeg_quality !== undefined || s.stream.target_fps !== undefined)) {
    q.set('stream', [s.stream.color ?? '', s.stream.jpeg_quality ?? '', s.stream.target_fps ?? ''].join(',').replace(/,+$/, ''));
  }
  // slices=x,y,z[,xyz shown in 3D][,2d]: e.g. "0.1,0,-0.3,xz,2d"
  // ...[,nX:Y:Z]: an oblique plane through the point with that normal
  if (s.slices && (s.slices.views || s.slices.shown.some(Boolean) || s.slices.oblique)) {
    const shown = ['x', 'y', 'z'].filter((_, a) => s.slices!.shown[a]).join('');
    const n = s.slices.oblique ? [`n${s.slices.oblique.map(fmt).join(':')}`] : [];
    q.set('slices', [...s.slices.position.map(fmt), ...(shown ? [shown] : []), ...(s.slices.views ? ['2d'] : []), ...n].join(','));
  }
  if (s.camera) {
    const c = s.camera;
    q.set('cam', [...c.target, ...c.dir, c.distance, ...c.up, c.fovY * 180 / Math.PI].map(fmt).join(',') + (c.kind === 'parallel' ? ',parallel' : ''));
  }
}

/** Reads the state; `problems` lists what was given but could not be used. */
export function readViewState(q: URLSearchParams): { state: ViewState; problems: string[] } {
  const state: ViewState = {};
  const problems: string[] = [];
  const mode = q.get('mode');
  if (mode !== null) {
    if ((kRenderModes as readonly string[]).includes(mode)) state.mode = mode;
    else problems.push(`mode "${mode}" is not one of ${kRenderModes.join(', ')}`);
  }
  const iso = numbers(q.get('iso'), 1);
  if (iso) state.iso = iso[0];
  else if (q.has('iso')) problems.push(`iso "${q.get('iso')}" is not a number`);
  const cm = q.get('colormap');
  if (cm !== null) {
    // Any name the server may know (it checks; its list is in welcome.colormaps).
    if (/^[A-Za-z0-9_.+-]{1,64}$/.test(cm) && cm !== 'custom') state.colormap = cm as Colormap;
    else problems.push(`colormap "${cm}" is not a colour map name`);
  }
  const w = numbers(q.get('window'), 2);
  if (w && w[0] < w[1]) state.window = [w[0], w[1]];
  else if (q.has('window')) problems.push(`window "${q.get('window')}" is not lo,hi with lo < hi`);
  const c = numbers(q.get('clip'), 6);
  if (c && c[0] <= c[3] && c[1] <= c[4] && c[2] <= c[5]) state.clip = { min: [c[0], c[1], c[2]], max: [c[3], c[4], c[5]] };
  else if (q.has('clip')) problems.push(`clip "${q.get('clip')}" is not x0,y0,z0,x1,y1,z1 with each min <= max`);
  const bg = numbers(q.get('bg'), 3);
  if (bg && bg.every((v) => v >= 0 && v <= 1)) state.background = [bg[0], bg[1], bg[2]];
  else if (q.has('bg')) problems.push(`bg "${q.get('bg')}" is not r,g,b in [0, 1]`);
  const tf = q.get('tf');
  if (tf !== null) {
    const pts = tf.split(',').map((p) => p.split(':').map(Number));
    if (pts.length >= 2 && pts.length <= 64 && pts.every((p) => p.length === 2 && p.every((v) => Number.isFinite(v) && v >= 0 && v <= 1)) &&
        pts.every((p, i) => i === 0 || p[0] >= pts[i - 1][0])) state.tf = pts.map(([x, a]) => ({ x, a }));
    else problems.push('tf is not x:opacity pairs in [0, 1] with x not decreasing (2..64 of them)');
  }
  const st = q.get('stream');
  if (st !== null) {
    const [color, quality, fps] = st.split(',');
    const out: NonNullable<ViewState['stream']> = {};
    const bad: string[] = [];
    if (color) { if (['jpeg', 'png', 'raw'].includes(color)) out.color = color; else bad.push(`colour "${color}"`); }
    if (quality) { const v = Number(quality); if (Number.isInteger(v) && v >= 1 && v <= 100) out.jpeg_quality = v; else bad.push(`quality "${quality}"`); }
    if (fps) { const v = Number(fps); if (Number.isFinite(v) && v >= 0 && v <= 1000) out.target_fps = v; else bad.push(`fps "${fps}"`); }
    if (bad.length) problems.push(`stream: ${bad.join(', ')} (stream=jpeg|png|raw[,quality 1..100][,frames/s])`);
    if (Object.keys(out).length) state.stream = out;
  }
  const sl = q.get('slices');
  if (sl !== null) {
    const parts = sl.split(',');
    const p = parts.slice(0, 3).map(Number);
    const rest = parts.slice(3);
    const views = rest.includes('2d');
    const normalText = rest.find((x) => x.startsWith('n'));
    const normal = normalText ? normalText.slice(1).split(':').map(Number) : null;
    const letters = rest.filter((x) => x !== '2d' && x !== normalText);
    const normalOk = !normal || (normal.length === 3 && normal.every(Number.isFinite) && normal.some((v) => v !== 0));
    if (p.length === 3 && p.every(Number.isFinite) && letters.length <= 1 && /^x?y?z?$/.test(letters[0] ?? '') && normalOk) {
      const shown = ['x', 'y', 'z'].map((a) => (letters[0] ?? '').includes(a)) as [boolean, boolean, boolean];
      state.slices = { position: [p[0], p[1], p[2]], shown, views, oblique: normal ? [normal[0], normal[1], normal[2]] : null };
    } else {
      problems.push('slices is not x,y,z[,axes in 3D such as xz][,2d][,nX:Y:Z]');
    }
  }
  const cam = q.get('cam');
  if (cam !== null) {
    const parts = cam.split(',');
    const parallel = parts[parts.length - 1] === 'parallel';
    const v = (parallel ? parts.slice(0, -1) : parts).map(Number);
    if (v.length === 11 && v.every(Number.isFinite) && v[6] > 0 && v[10] > 0 && v[10] < 180 && Math.hypot(v[3], v[4], v[5]) > 0 && Math.hypot(v[7], v[8], v[9]) > 0) {
      state.camera = {
        target: [v[0], v[1], v[2]], dir: [v[3], v[4], v[5]], distance: v[6], up: [v[7], v[8], v[9]],
        fovY: (v[10] * Math.PI) / 180, kind: parallel ? 'parallel' : 'perspective',
      };
    } else {
      problems.push('cam is not target x,y,z, direction x,y,z, distance, up x,y,z, fov_deg[,parallel]');
    }
  }
  return { state, problems };
}
