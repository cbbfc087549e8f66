// Local metadata geometry: bounding box, axes with labels, clip box, scale bar and colour
// bar. World-space parts are depth tested against the merged depth (so the volume hides
// what is behind it and what is in front stays visible); screen-space parts are drawn on
// top at the end.
import { LineBatch, type Rgba } from '../gl/lines';
import { TextSprites } from '../gl/text';
import { textureFromCanvas } from '../gl/texture';
import type { Bounds } from '../math/orbit_camera';
import { multiply, toFloat32, type Vec3 } from '../math/mat4';
import type { ViewCamera } from '../math/view_camera';
import { mapColor } from './colormaps';
import type { Colormap } from '../protocol/messages';

export const kBoxColor: Rgba = [1.0, 0.78, 0.1, 1];
export const kClipColor: Rgba = [0.2, 0.9, 0.9, 1];
const kAxisColors: Rgba[] = [[0.95, 0.3, 0.3, 1], [0.35, 0.9, 0.35, 1], [0.4, 0.55, 1.0, 1]];

function boxEdges(b: Bounds): [Vec3, Vec3][] {
  const c = (i: number): Vec3 => [i & 1 ? b.max[0] : b.min[0], i & 2 ? b.max[1] : b.min[1], i & 4 ? b.max[2] : b.min[2]];
  const edges: [Vec3, Vec3][] = [];
  for (let i = 0; i < 8; ++i) for (const bit of [1, 2, 4]) if (!(i & bit)) edges.push([c(i), c(i | bit)]);
  return edges;
}

/** 1, 2 or 5 times a power of ten, nearest below x. */
export function niceLength(x: number): number {
  const p = Math.pow(10, Math.floor(Math.log10(x)));
  const m = x / p;
  return (m >= 5 ? 5 : m >= 2 ? 2 : 1) * p;
}

export function formatNumber(v: number): string {
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(1);
  return Number(v.toPrecision(4)).toString();
}

export interface OverlayOptions {
  showBox: boolean;
  showAxes: boolean;
  clipBox: Bounds | null;
  colormap: Colormap;
  window: [number, number];
  showColorBar: boolean;
  showScaleBar: boolean;
  /** The world frame's anatomical meaning ("RAS": +x right, +y anterior, +z superior), or "". */
  space?: string;
}

export class Overlays {
  readonly world: LineBatch;
  private readonly screen: LineBatch;
  readonly text: TextSprites;
  private colorBar: WebGLTexture | null = null;
  private colorBarMap: Colormap | null = null;
  private key = '';

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.world = new LineBatch(gl);
    this.screen = new LineBatch(gl);
    this.text = new TextSprites(gl);
  }

  private rebuildWorld(bounds: Bounds, o: OverlayOptions): void {
    const key = JSON.stringify([bounds, o.showBox, o.showAxes, o.clipBox]);
    if (key === this.key) return;
    this.key = key;
    const lines = this.world;
    lines.clear();
    if (o.showBox) for (const [a, b] of boxEdges(bounds)) lines.add(a, b, kBoxColor);
    if (o.clipBox) for (const [a, b] of boxEdges(o.clipBox)) lines.add(a, b, kClipColor);
    if (o.showAxes) {
      const size = [0, 1, 2].map((a) => bounds.max[a] - bounds.min[a]);
      for (let a = 0; a < 3; ++a) {
        const end: Vec3 = [...bounds.min] as Vec3;
        end[a] += size[a] * 1.15;
        lines.add(bounds.min, end, kAxisColors[a]);
        // Ticks at nice steps along the axis.
        const step = niceLength(size[a] / 4);
        const other = (a + 1) % 3;
        const tick = Math.max(...size) * 0.015;
        for (let t = Math.ceil(bounds.min[a] / step) * step; t <= bounds.max[a] + 1e-9; t += step) {
          const p: Vec3 = [...bounds.min] as Vec3;
          p[a] = t;
          const q: Vec3 = [...p] as Vec3;
          q[other] -= tick;
          lines.add(p, q, kAxisColors[a]);
        }
      }
    }
    lines.commit();
  }

  clipFromWorld(camera: ViewCamera): Float32Array {
    return toFloat32(multiply(camera.clipFromEye, camera.eyeFromWorld));
  }

  /** World-space lines (box, clip box, axes); depth test is set by the caller. */
  drawWorld(camera: ViewCamera, bounds: Bounds, o: OverlayOptions): void {
    this.rebuildWorld(bounds, o);
    this.world.draw(this.clipFromWorld(camera));
  }

  /** Axis labels at the axis ends, depth tested like the axes. */
  drawAxisLabels(camera: ViewCamera, bounds: Bounds, o: OverlayOptions): void {
    if (!o.showAxes) return;
    const m = this.clipFromWorld(camera);
    const viewport: [number, number] = [camera.width, camera.height];
    const size = [0, 1, 2].map((a) => bounds.max[a] - bounds.min[a]);
    // Scanner / template coordinates (NIfTI qform / sform): the axes' anatomical directions.
    const names = o.space === 'RAS' ? ['x  R', 'y  A', 'z  S'] : ['x', 'y', 'z'];
    const colors = ['#ff6b6b', '#66e066', '#7f9bff'];
    for (let a = 0; a < 3; ++a) {
      const end: Vec3 = [...bounds.min] as Vec3;
      end[a] += size[a] * 1.22;
      this.text.drawAtWorld(names[a], end, m, viewport, [0, 0], { font: 'bold 15px sans-serif', color: colors[a] });
      const far: Vec3 = [...bounds.min] as Vec3;
      far[a] = bounds.max[a];
      this.text.drawAtWorld(formatNumber(bounds.max[a]), far, m, viewport, [0, 12], { font: '11px sans-serif', color: colors[a] });
    }
    this.text.drawAtWorld(`(${bounds.min.map(formatNumber).join(', ')})`, bounds.min, m, viewport, [0, 14], { font: '11px sans-serif', color: '#cccccc' });
  }

  /** Scale bar and colour bar in pixels, on top of everything (no depth test). */
  drawScreen(camera: ViewCamera, worldPerPixel: number, o: OverlayOptions): void {
    const gl = this.gl;
    const w = camera.width, h = camera.height;
    const viewport: [number, number] = [w, h];
    gl.disable(gl.DEPTH_TEST);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    // Pixels to clip: x' = 2x/w - 1, y' = 1 - 2y/h (y down).
    const pixelToClip = new Float32Array([2 / w, 0, 0, 0, 0, -2 / h, 0, 0, 0, 0, 1, 0, -1, 1, 0, 1]);
    this.screen.clear();
    if (o.showScaleBar && worldPerPixel > 0 && Number.isFinite(worldPerPixel)) {
      const length = niceLength(worldPerPixel * Math.min(140, w * 0.3));
      const px = length / worldPerPixel;
      const x0 = 16, y0 = h - 18;
      const white: Rgba = [0.95, 0.95, 0.95, 1];
      this.screen.add([x0, y0, 0], [x0 + px, y0, 0], white);
      this.screen.add([x0, y0 - 5, 0], [x0, y0 + 5, 0], white);
      this.screen.add([x0 + px, y0 - 5, 0], [x0 + px, y0 + 5, 0], white);
      this.screen.commit();
      this.screen.draw(pixelToClip);
      this.text.drawAtPixel(`${formatNumber(length)} units`, x0 + px / 2, y0 - 24, viewport, 'center', { font: '12px sans-serif' });
    }
    if (o.showColorBar) {
      if (!this.colorBar || this.colorBarMap !== o.colormap) {
        const c = typeof OffscreenCanvas !== 'undefined' ? new OffscreenCanvas(1, 256) : Object.assign(document.createElement('canvas'), { width: 1, height: 256 });
        const ctx = c.getContext('2d') as CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D;
        const img = ctx.createImageData(1, 256);
        for (let i = 0; i < 256; ++i) {
          const rgb = mapColor(o.colormap, 1 - i / 255); // top = high
          img.data.set([...rgb.map((v) => Math.round(v * 255)), 255], i * 4);
        }
        ctx.putImageData(img, 0, 0);
        this.colorBar = textureFromCanvas(gl, c, this.colorBar ?? undefined);
        this.colorBarMap = o.colormap;
      }
      const bw = 14, bh = Math.min(180, h * 0.4), x = w - bw - 54, y = 40;
      this.text.drawTexture(this.colorBar, x, y, bw, bh, viewport);
      this.text.drawAtPixel(formatNumber(o.window[1]), x + bw + 4, y - 9, viewport, 'left', { font: '11px sans-serif' });
      this.text.drawAtPixel(formatNumber(o.window[0]), x + bw + 4, y + bh - 9, viewport, 'left', { font: '11px sans-serif' });
      this.text.drawAtPixel(o.colormap, x + bw / 2, y - 28, viewport, 'center', { font: '11px sans-serif', color: '#bbbbbb' });
    }
    gl.disable(gl.BLEND);
  }
}
