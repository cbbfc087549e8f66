// The server's colour maps (server/src/render/shading/colormap.cpp), for the colour bar, the
// transfer function editor and the particles: the 256 samples of each map welcome.colormaps
// sends, interpolated linearly (the server interpolates its own stops, so the two agree to a
// fraction of a colour step). Before the welcome, and for servers without the list, a few
// built-in maps by their stops.
import type { Colormap } from '../protocol/messages';

type Stop = [number, [number, number, number]];

const kStops: Record<string, Stop[]> = {
  grayscale: [[0, [0, 0, 0]], [1, [1, 1, 1]]],
  viridis: [
    [0.0, [0.267, 0.005, 0.329]], [0.125, [0.279, 0.175, 0.483]], [0.25, [0.23, 0.322, 0.546]],
    [0.375, [0.173, 0.449, 0.558]], [0.5, [0.128, 0.567, 0.551]], [0.625, [0.158, 0.684, 0.502]],
    [0.75, [0.369, 0.789, 0.383]], [0.875, [0.678, 0.864, 0.19]], [1.0, [0.993, 0.906, 0.144]],
  ],
  bone: [[0, [0, 0, 0]], [0.375, [0.319, 0.319, 0.444]], [0.75, [0.652, 0.777, 0.777]], [1, [1, 1, 1]]],
  coolwarm: [[0, [0.23, 0.299, 0.754]], [0.5, [0.865, 0.865, 0.865]], [1, [0.706, 0.016, 0.15]]],
};

/** The server's maps (welcome.colormaps: 256 samples each), by name; they win over kStops. */
const served = new Map<string, Float32Array>();

/** Takes the server's colour maps ("rrggbb" x 256 per map). */
export function setServedColormaps(maps: readonly { name: string; colors: string }[] | undefined): void {
  for (const m of maps ?? []) setColormapColors(m.name, m.colors);
}

/** One map's samples ("rrggbb" per sample, evenly spaced over [0, 1]); bad text is ignored. */
export function setColormapColors(name: string, hex: string): void {
  if (!/^([0-9a-f]{6}){2,}$/i.test(hex)) return;
  const n = hex.length / 6;
  const out = new Float32Array(n * 3);
  for (let i = 0; i < n * 3; i++) out[i] = parseInt(hex.slice(i * 2, i * 2 + 2), 16) / 255;
  served.set(name, out);
}

/** The names the server offers (in its order), else the built-in ones. */
export function colormapNames(): string[] {
  return served.size ? [...served.keys()].filter((n) => n !== 'custom') : Object.keys(kStops);
}

export function mapColor(name: Colormap, x: number): [number, number, number] {
  if (Number.isNaN(x)) return [0, 0, 0];
  x = Math.min(1, Math.max(0, x));
  const s = served.get(name);
  if (s) {
    const n = s.length / 3;
    const f = x * (n - 1), i = Math.min(n - 2, Math.floor(f)), t = f - i;
    return [0, 1, 2].map((c) => s[i * 3 + c] + (s[(i + 1) * 3 + c] - s[i * 3 + c]) * t) as [number, number, number];
  }
  const stops = kStops[name] ?? kStops.grayscale;
  if (x <= stops[0][0]) return stops[0][1];
  for (let i = 1; i < stops.length; ++i) {
    if (x <= stops[i][0]) {
      const [x0, c0] = stops[i - 1], [x1, c1] = stops[i];
      const f = (x - x0) / Math.max(1e-300, x1 - x0);
      return [c0[0] + (c1[0] - c0[0]) * f, c0[1] + (c1[1] - c0[1]) * f, c0[2] + (c1[2] - c0[2]) * f];
    }
  }
  return stops[stops.length - 1][1];
}

/** A CSS gradient of the map, for HTML controls. */
export function cssGradient(name: Colormap, direction = 'to right'): string {
  const parts: string[] = [];
  for (let i = 0; i <= 16; ++i) {
    const c = mapColor(name, i / 16).map((v) => Math.round(v * 255));
    parts.push(`rgb(${c.join(',')}) ${(i / 16) * 100}%`);
  }
  return `linear-gradient(${direction}, ${parts.join(', ')})`;
}
