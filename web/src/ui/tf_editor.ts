// Transfer function editor: the histogram of the field (log counts) under the colour
// map, with the window [lo, hi] as two draggable handles. Keyboard: the canvas takes
// focus; Tab-reachable, arrow keys move the selected handle (Shift: faster), L / H pick
// the handle. Two number inputs beside it give exact values.
import type { Colormap } from '../protocol/messages';
import { mapColor } from '../render/colormaps';

export class TransferFunctionEditor {
  readonly element: HTMLElement;
  private readonly canvas: HTMLCanvasElement;
  private readonly loInput: HTMLInputElement;
  private readonly hiInput: HTMLInputElement;
  private counts: number[] = [];
  private histRange: [number, number] = [0, 1];
  private range: [number, number] = [0, 1];
  window: [number, number] = [0, 1];
  colormap: Colormap = 'grayscale';
  private dragging: 0 | 1 | null = null;
  private selected: 0 | 1 = 0;

  constructor(private readonly onChange: (w: [number, number]) => void) {
    this.element = document.createElement('div');
    this.element.className = 'tf-editor';
    this.canvas = document.createElement('canvas');
    this.canvas.width = 260;
    this.canvas.height = 90;
    this.canvas.tabIndex = 0;
    this.canvas.setAttribute('role', 'slider');
    this.canvas.setAttribute('aria-label', 'colour window: drag the handles; arrow keys move the selected handle, L / H select');
    this.loInput = this.numberInput('window lo');
    this.hiInput = this.numberInput('window hi');
    const row = document.createElement('div');
    row.className = 'row';
    row.append('lo ', this.loInput, ' hi ', this.hiInput);
    this.element.append(this.canvas, row);
    this.canvas.addEventListener('pointerdown', (e) => {
      const v = this.valueAt(e.offsetX);
      this.dragging = Math.abs(v - this.window[0]) <= Math.abs(v - this.window[1]) ? 0 : 1;
      this.selected = this.dragging;
      this.canvas.setPointerCapture(e.pointerId);
      this.moveHandle(this.dragging, v, false);
    });
    this.canvas.addEventListener('pointermove', (e) => {
      if (this.dragging !== null) this.moveHandle(this.dragging, this.valueAt(e.offsetX), false);
    });
    this.canvas.addEventListener('pointerup', () => {
      if (this.dragging !== null) this.onChange(this.window);
      this.dragging = null;
    });
    this.canvas.addEventListener('keydown', (e) => {
      const step = (this.range[1] - this.range[0]) / (e.shiftKey ? 20 : 100);
      if (e.key === 'l' || e.key === 'L') this.selected = 0;
      else if (e.key === 'h' || e.key === 'H') this.selected = 1;
      else if (e.key === 'ArrowLeft' || e.key === 'ArrowDown') this.moveHandle(this.selected, this.window[this.selected] - step, true);
      else if (e.key === 'ArrowRight' || e.key === 'ArrowUp') this.moveHandle(this.selected, this.window[this.selected] + step, true);
      else return;
      e.preventDefault();
      this.draw();
    });
  }

  private numberInput(label: string): HTMLInputElement {
    const i = document.createElement('input');
    i.type = 'number';
    i.step = 'any';
    i.setAttribute('aria-label', label);
    i.addEventListener('change', () => {
      const lo = Number(this.loInput.value), hi = Number(this.hiInput.value);
      if (Number.isFinite(lo) && Number.isFinite(hi) && lo < hi) {
        this.window = [lo, hi];
        this.draw();
        this.onChange(this.window);
      }
    });
    return i;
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
    if (commit) this.onChange(this.window);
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

  draw(): void {
    const ctx = this.canvas.getContext('2d');
    if (!ctx) return;
    const W = this.canvas.width, H = this.canvas.height, barH = 12;
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = '#1b1d22';
    ctx.fillRect(0, 0, W, H);
    // Colour map across the window, clamped outside it (as the server maps values).
    for (let px = 0; px < W; ++px) {
      const v = this.valueAt(px + 0.5);
      const t = (v - this.window[0]) / (this.window[1] - this.window[0]);
      const c = mapColor(this.colormap, t).map((x) => Math.round(x * 255));
      ctx.fillStyle = `rgb(${c.join(',')})`;
      ctx.fillRect(px, H - barH, 1, barH);
    }
    if (this.counts.length) {
      const logMax = Math.log1p(Math.max(...this.counts));
      ctx.fillStyle = '#8aa0c8';
      const [hl, hh] = this.histRange;
      const n = this.counts.length;
      for (let i = 0; i < n; ++i) {
        const v0 = hl + ((hh - hl) * i) / n, v1 = hl + ((hh - hl) * (i + 1)) / n;
        const x0 = this.x(v0), x1 = Math.max(this.x(v1), x0 + 1);
        const h = logMax > 0 ? (Math.log1p(this.counts[i]) / logMax) * (H - barH - 4) : 0;
        ctx.fillRect(x0, H - barH - h, x1 - x0, h);
      }
    }
    for (const which of [0, 1] as const) {
      const x = this.x(this.window[which]);
      ctx.fillStyle = which === this.selected ? '#ffd24a' : '#f0f0f0';
      ctx.fillRect(x - 1.5, 0, 3, H);
      ctx.beginPath();
      ctx.moveTo(x - 6, 0);
      ctx.lineTo(x + 6, 0);
      ctx.lineTo(x, 9);
      ctx.fill();
    }
  }
}
