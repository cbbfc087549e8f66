// The volume mode's 1D transfer function as the UI edits it: opacity control points over
// the window (x in [0, 1] from window lo to hi), colours from the colour map. The server
// takes piecewise-linear [x, r, g, b, opacity] points (scene.schema.json
// transfer_function.points); opacity is that of a slab unit_distance thick.
import type { Colormap } from '../protocol/messages';
import { mapColor } from './colormaps';

export interface OpacityPoint {
  /** Position over the window, 0 = lo, 1 = hi. */
  x: number;
  /** Opacity of a unit_distance slab, 0..1. */
  a: number;
}

/** The server's default without points: opacity 0.5 x^2 (sampled; the editor's start). */
export function defaultOpacity(): OpacityPoint[] {
  return [0, 0.25, 0.5, 0.75, 1].map((x) => ({ x, a: 0.5 * x * x }));
}

/** Opacity at x, linear between the (sorted) points, constant beyond the ends. */
export function opacityAt(points: readonly OpacityPoint[], x: number): number {
  if (points.length === 0) return 0;
  if (x <= points[0].x) return points[0].a;
  for (let i = 1; i < points.length; ++i) {
    const p = points[i - 1], q = points[i];
    if (x <= q.x) return q.x > p.x ? p.a + ((q.a - p.a) * (x - p.x)) / (q.x - p.x) : q.a;
  }
  return points[points.length - 1].a;
}

/** Sorted by x, clamped to [0, 1], with points at 0 and 1 (the server interpolates from them). */
export function normalizeOpacity(points: readonly OpacityPoint[]): OpacityPoint[] {
  const clamp = (v: number) => Math.min(1, Math.max(0, Number.isFinite(v) ? v : 0));
  const p = points.map((q) => ({ x: clamp(q.x), a: clamp(q.a) })).sort((a, b) => a.x - b.x);
  if (p.length === 0) return defaultOpacity();
  if (p[0].x > 0) p.unshift({ x: 0, a: p[0].a });
  if (p[p.length - 1].x < 1) p.push({ x: 1, a: p[p.length - 1].a });
  return p;
}

const kColorSamples = 17;

/**
 * The points sent in set_params: the union of the opacity points and kColorSamples
 * evenly spaced colour-map samples, so the colours between opacity points follow the
 * map (the server interpolates colour linearly too). x is non-decreasing, every value in
 * [0, 1], at most 256 points (the schema's limit).
 */
export function transferFunctionPoints(colormap: Colormap, opacity: readonly OpacityPoint[]): [number, number, number, number, number][] {
  const p = normalizeOpacity(opacity).slice(0, 256 - kColorSamples);
  const xs = new Set<number>(p.map((q) => q.x));
  for (let i = 0; i < kColorSamples; ++i) xs.add(i / (kColorSamples - 1));
  const round = (v: number) => Math.round(v * 1e6) / 1e6;
  return [...xs].sort((a, b) => a - b).map((x) => {
    const [r, g, b] = mapColor(colormap, x);
    return [round(x), round(r), round(g), round(b), round(opacityAt(p, x))];
  });
}
