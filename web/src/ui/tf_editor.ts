// Transfer function editor: the histogram of the field (log counts) under the colour
// map, with the window [lo, hi] as two draggable handles and, in volume mode, the opacity
// curve over the window as draggable control points.
//
// Pointer: drag a handle or a point; double-click inside the window adds an opacity
// point, right-click on one removes it. Keyboard (the canvas takes focus): L / H select
// the window's lo / hi handle, P the next opacity point (Shift+P the previous); arrows
// move what is selected (a point: left / right in x, up / down in opacity; Shift: faster);
// A or Insert adds a point after the selected one, Delete removes it. Two number inputs
// give the window exactly.
import type { Colormap } from '../protocol/messages';
import { mapColor } from '../render/colormaps';
import { defaultOpacity, normalizeOpacity, type OpacityPoint } from '../render/transfer_function';

type Selection = { kind: 'handle'; which: 0 | 1 } | { kind: 'point'; index: number };

const kPickPx = 7;
const kBarPx = 12;

export interface TransferFunctionEvents {
  onWindow(w: [number, number]): void;
  onOpacity(points: OpacityPoint[]): void;
}

export class TransferFunctionEditor {
  readonly element: HTMLElement;
  private readonly canvas: HTMLCanvasElement;
  private readonly loInput: HTMLInputElement;
  private readonly hiInput: HTMLInputElement;
  private readonly hint: HTMLElement;
  private counts: number[] = [];
  private histRange: [number, number] = [0, 1];
  private range: [number, number] = [0, 1];
  window: [number, number] = [0, 1];
  colormap: Colormap = 'grayscale';
  /** Opacity points over the window (volume mode). */
  opacity: OpacityPoint[] = defaultOpacity();
  private editOpacity = false;
  private dragging: Selection | null = null;
  private selected: Selection = { kind: 'handle', which: 0 };

  constructor(private readonly events: TransferFunctionEvents) {
    this.element = document.createElement('div');
    this.element.className = 'tf-editor';
    this.canvas = document.createElement('canvas');
    this.canvas.id = 'tf-canvas';
    this.canvas.width = 260;
    this.canvas.height = 90;
    this.canvas.tabIndex = 0;
    this.canvas.setAttribute('role', 'slider');
    this.loInput = this.numberInput('window lo', 'tf-lo');
    this.hiInput = this.numberInput('window hi', 'tf-hi');
    this.hint = document.createElement('div');
    this.hint.className = 'hint';
    const row = document.createElement('div');
    row.className = 'row';
    row.append('lo ', this.loInput, ' hi ', this.hiInput);
    this.element.append(this.canvas, row, this.hint);
    this.canvas.addEventListener('contextmenu', (e) => {
      e.preventDefault();
      const i = this.pointAt(e.offsetX, e.offsetY);
      if (i !== null) this.removePoint(i);
    });
    this.canvas.addEventListener('dblclick', (e) => {
      if (!this.editOpacity) return;
      const x = this.windowFraction(e.offsetX);
      if (x <= 0 || x >= 1) return;
      this.opacity = normalizeOpacity([...this.opacity, { x, a: this.opacityFromY(e.offsetY) }]);
      this.selected = { kind: 'point', index: this.opacity.findIndex((p) => p.x === x) };
      this.commitOpacity();
    });
    this.canvas.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      const point = this.pointAt(e.offsetX, e.offsetY);
      if (point !== null) {
        this.dragging = { kind: 'point', index: point };
      } else {
        const v = this.valueAt(e.offsetX);
        const which = Math.abs(v - this.window[0]) <= Math.abs(v - this.window[1]) ? 0 : 1;
        // Editing opacity, a click away from the handles (and their triangles at the
        // top) leaves the window alone: it may be the first half of a double-click.
        const nearHandle = Math.abs(this.x(this.window[which]) - e.offsetX) <= kPickPx || e.offsetY < kBarPx;
        if (this.editOpacity && !nearHandle) return;
        this.dragging = { kind: 'handle', which };
        this.moveHandle(which, v, false);
      }
      this.selected = this.dragging;
      this.canvas.setPointerCapture(e.pointerId);
      this.draw();
    });
    this.canvas.addEventListener('pointermove', (e) => {
      const d = this.dragging;
      if (!d) return;
      if (d.kind === 'handle') this.moveHandle(d.which, this.valueAt(e.offsetX), false);
      else this.movePoint(d.index, this.windowFraction(e.offsetX), this.opacityFromY(e.offsetY), false);
    });
    this.canvas.addEventListener('pointerup', () => {
      const d = this.dragging;
      this.dragging = null;
      if (d?.kind === 'handle') this.events.onWindow(this.window);
      else if (d?.kind === 'point') this.commitOpacity();
    });
    this.canvas.addEventListener('keydown', (e) => this.onKey(e));
    this.updateLabel();
  }

  private onKey(e: KeyboardEvent): void {
    const fast = e.shiftKey;
    const key = e.key;
    const s = this.selected;
    if (key === 'l' || key === 'L') this.selected = { kind: 'handle', which: 0 };
    else if (key === 'h' || key === 'H') this.selected = { kind: 'handle', which: 1 };
    else if ((key === 'p' || key === 'P') && this.editOpacity) {
      const n = this.opacity.length;
      const cur = s.kind === 'point' ? s.index : -1;
      this.selected = { kind: 'point', index: ((fast ? cur - 1 : cur + 1) + n) % n };
    } else if ((key === 'a' || key === 'A' || key === 'Insert') && this.editOpacity) {
      const i = s.kind === 'point' ? Math.min(s.index, this.opacity.length - 2) : 0;
      const p = this.opacity[i], q = this.opacity[i + 1];
      const x = (p.x + q.x) / 2;
      this.opacity = normalizeOpacity([...this.opacity, { x, a: (p.a + q.a) / 2 }]);
      this.selected = { kind: 'point', index: i + 1 };
      this.commitOpacity();
    } else if ((key === 'Delete' || key === 'Backspace') && s.kind === 'point') {
      this.removePoint(s.index);
    } else if (key.startsWith('Arrow')) {
      const sign = key === 'ArrowLeft' || key === 'ArrowDown' ? -1 : 1;
      if (s.kind === 'handle') {
        const step = (this.range[1] - this.range[0]) / (fast ? 20 : 100);
        this.moveHandle(s.which, this.window[s.which] + sign * step, true);
      } else {
        const p = this.opacity[s.index];
        const step = fast ? 0.1 : 0.02;
        const horizontal = key === 'ArrowLeft' || key === 'ArrowRight';
        this.movePoint(s.index, horizontal ? p.x + sign * step : p.x, horizontal ? p.a : p.a + sign * step, true);
      }
    } else return;
    e.preventDefault();
    this.draw();
  }

  private numberInput(label: string, id: string): HTMLInputElement {
    const i = document.createElement('input');
    i.type = 'number';
    i.step = 'any';
    i.id = id;
    i.setAttribute('aria-label', label);
    i.addEventListener('change', () => {
      const lo = Number(this.loInput.value), hi = Number(this.hiInput.value);
      if (Number.isFinite(lo) && Number.isFinite(hi) && lo < hi) {
        this.window = [lo, hi];
        this.draw();
        this.events.onWindow(this.window);
      }
    });
    return i;
  }

  /** Volume mode: the opacity curve is shown and editable. */
  setOpacityEditing(on: boolean): void {
    this.editOpacity = on;
    if (!on && this.selected.kind === 'point') this.selected = { kind: 'handle', which: 0 };
    this.hint.textContent = on
      ? 'opacity: drag points, double-click adds, right-click removes; keys P, arrows, A, Delete'
      : 'window: drag the handles; keys L / H and arrows';
    this.draw();
  }

  get editingOpacity(): boolean {
    return this.editOpacity;
  }

  setOpacity(points: OpacityPoint[]): void {
    this.opacity = normalizeOpacity(points);
    if (this.selected.kind === 'point' && this.selected.index >= this.opacity.length) this.selected = { kind: 'point', index: 0 };
    this.draw();
  }

  private commitOpacity(): void {
    this.draw();
    this.events.onOpacity(this.opacity.map((p) => ({ ...p })));
  }

  private removePoint(i: number): void {
    // The end points stay: they fix the opacity at the window's ends.
    if (i <= 0 || i >= this.opacity.length - 1) return;
    this.opacity.splice(i, 1);
    this.selected = { kind: 'point', index: i - 1 };
    this.commitOpacity();
  }

  private movePoint(i: number, x: number, a: number, commit: boolean): void {
    const p = this.opacity;
    const last = p.length - 1;
    // End points move in opacity only; inner points stay between their neighbours.
    const lo = i === 0 ? 0 : i === last ? 1 : p[i - 1].x;
    const hi = i === 0 ? 0 : i === last ? 1 : p[i + 1].x;
    p[i] = { x: Math.min(hi, Math.max(lo, x)), a: Math.min(1, Math.max(0, a)) };
    this.draw();
    if (commit) this.commitOpacity();
  }

  private plotTop(): number {
    return 4;
  }

  private plotBottom(): number {
    return this.canvas.height - kBarPx;
  }

  private opacityFromY(y: number): number {
    const t = (this.plotBottom() - y) / (this.plotBottom() - this.plotTop());
    return Math.min(1, Math.max(0, t));
  }

  private yFromOpacity(a: number): number {
    return this.plotBottom() - a * (this.plotBottom() - this.plotTop());
  }

  private windowFraction(px: number): number {
    const v = this.valueAt(px);
    return Math.min(1, Math.max(0, (v - this.window[0]) / (this.window[1] - this.window[0])));
  }

  private pointX(p: OpacityPoint): number {
    return this.x(this.window[0] + p.x * (this.window[1] - this.window[0]));
  }

  /** The opacity point under the pointer (volume mode), or null. */
  private pointAt(px: number, py: number): number | null {
    if (!this.editOpacity) return null;
    let best: number | null = null, bestD = kPickPx;
    this.opacity.forEach((p, i) => {
      const d = Math.hypot(this.pointX(p) - px, this.yFromOpacity(p.a) - py);
      if (d <= bestD) { bestD = d; best = i; }
    });
    return best;
  }

  private valueAt(px: number): number {
    const [a, b] = this.range;
    return a + (Math.min(Math.max(px, 0), this.canvas.width) / this.canvas.width) * (b - a);
  }

  private moveHandle(which: 0 | 1, v: number, commit: boolean): void {
    const [a, b] = this.range;
    const eps = (b - a) / 1000;
    v = Math.min(Math.max(v, a), b);
    const w: [number, number] = [...this.window];
    w[which] = which === 0 ? Math.min(v, w[1] - eps) : Math.max(v, w[0] + eps);
    this.window = w;
    this.syncInputs();
    this.draw();
    if (commit) this.events.onWindow(this.window);
  }

  setHistogram(counts: number[], lo: number, hi: number): void {
    this.counts = counts;
    this.histRange = [lo, hi];
    this.draw();
  }

  setRange(range: [number, number]): void {
    this.range = range[1] > range[0] ? range : [range[0], range[0] + 1];
    this.draw();
  }

  set(window: [number, number], colormap: Colormap): void {
    this.window = window;
    this.colormap = colormap;
    this.syncInputs();
    this.draw();
  }

  private syncInputs(): void {
    this.loInput.value = String(Number(this.window[0].toPrecision(6)));
    this.hiInput.value = String(Number(this.window[1].toPrecision(6)));
  }

  private x(v: number): number {
    const [a, b] = this.range;
    return ((v - a) / (b - a)) * this.canvas.width;
  }

  private updateLabel(): void {
    const f = (v: number) => String(Number(v.toPrecision(4)));
    const s = this.selected;
    const sel = s.kind === 'handle'
      ? `${s.which === 0 ? 'lo' : 'hi'} handle selected`
      : `opacity point ${s.index + 1} of ${this.opacity.length} selected: x ${f(this.opacity[s.index]?.x ?? 0)}, opacity ${f(this.opacity[s.index]?.a ?? 0)}`;
    this.canvas.setAttribute('aria-label', this.editOpacity
      ? 'transfer function: window handles and opacity points; L / H select a handle, P the next point, arrows move, A adds, Delete removes'
      : 'colour window: drag the handles; arrow keys move the selected handle, L / H select');
    this.canvas.setAttribute('aria-valuetext', `window ${f(this.window[0])} to ${f(this.window[1])}; ${sel}`);
  }

  draw(): void {
    this.updateLabel();
    const ctx = this.canvas.getContext('2d');
    if (!ctx) return;
    const W = this.canvas.width, H = this.canvas.height;
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = '#1b1d22';
    ctx.fillRect(0, 0, W, H);
    // Colour map across the window, clamped outside it (as the server maps values).
    for (let px = 0; px < W; ++px) {
      const v = this.valueAt(px + 0.5);
      const t = (v - this.window[0]) / (this.window[1] - this.window[0]);
      const c = mapColor(this.colormap, t).map((x) => Math.round(x * 255));
      ctx.fillStyle = `rgb(${c.join(',')})`;
      ctx.fillRect(px, H - kBarPx, 1, kBarPx);
    }
    if (this.counts.length) {
      const logMax = Math.log1p(Math.max(...this.counts));
      ctx.fillStyle = this.editOpacity ? '#55627c' : '#8aa0c8';
      const [hl, hh] = this.histRange;
      const n = this.counts.length;
      for (let i = 0; i < n; ++i) {
        const v0 = hl + ((hh - hl) * i) / n, v1 = hl + ((hh - hl) * (i + 1)) / n;
        const x0 = this.x(v0), x1 = Math.max(this.x(v1), x0 + 1);
        const h = logMax > 0 ? (Math.log1p(this.counts[i]) / logMax) * (H - kBarPx - 4) : 0;
        ctx.fillRect(x0, H - kBarPx - h, x1 - x0, h);
      }
    }
    if (this.editOpacity) {
      ctx.strokeStyle = '#f0f0f0';
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      this.opacity.forEach((p, i) => (i === 0 ? ctx.moveTo(this.pointX(p), this.yFromOpacity(p.a)) : ctx.lineTo(this.pointX(p), this.yFromOpacity(p.a))));
      ctx.stroke();
      this.opacity.forEach((p, i) => {
        const sel = this.selected.kind === 'point' && this.selected.index === i;
        ctx.fillStyle = sel ? '#ffd24a' : '#f0f0f0';
        ctx.beginPath();
        ctx.arc(this.pointX(p), this.yFromOpacity(p.a), sel ? 4.5 : 3.5, 0, 2 * Math.PI);
        ctx.fill();
      });
    }
    for (const which of [0, 1] as const) {
      const x = this.x(this.window[which]);
      const sel = this.selected.kind === 'handle' && this.selected.which === which;
      ctx.fillStyle = sel ? '#ffd24a' : '#f0f0f0';
      ctx.fillRect(x - 1.5, 0, 3, H);
      ctx.beginPath();
      ctx.moveTo(x - 6, 0);
      ctx.lineTo(x + 6, 0);
      ctx.lineTo(x, 9);
      ctx.fill();
    }
  }
}
