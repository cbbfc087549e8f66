// Values under the cursor and distance measurement (issue 20, pick and probe). When the
// pointer rests on the view (120 ms without moving or a button down), the page asks the server
// what lies there (`pick`, answered by the reference renderer) and shows the object, the world
// position and the data's values beside the cursor. With measuring on (key M, or the box's
// checkbox), a click adds a point: two points show their distance and a line between them.
import type { App } from '../app';
import type { PickedMsg } from '../protocol/messages';
import { formatNumber } from '../render/overlays';
import { el } from './dom';

const kRestMs = 120;

export function describePick(m: PickedMsg): string {
  if (!m.hit || !m.world) return 'nothing here';
  const w = m.world.map((v) => formatNumber(v)).join(', ');
  const lines = [`object ${m.object} (${m.kind}, ${m.mode}${m.slice ? ', on a slice' : ''}) at (${w})`];
  const values = Object.entries(m.values ?? {});
  for (const [k, v] of values.slice(0, 6)) lines.push(`${k} = ${v === null ? 'none' : formatNumber(v)}`);
  if (values.length > 6) lines.push(`... ${values.length - 6} more fields`);
  if (m.label !== undefined && m.label !== null) lines.push(`label ${m.label}${m.label_name ? ` (${m.label_name})` : ''}`);
  if (m.region !== undefined) lines.push(`region ${m.region}`);
  for (const [k, v] of Object.entries(m.color_data_values ?? {}).slice(0, 4)) lines.push(`colour data ${k} = ${v === null ? 'none' : formatNumber(v)}`);
  return lines.join('\n');
}

export class Probe {
  readonly element: HTMLElement;
  private readonly text = el('pre', { id: 'probe-text' });
  private readonly measureBox = el('input', { id: 'measure', type: 'checkbox' });
  private readonly measureText = el('div', { id: 'measure-text' });
  private timer = 0;
  private pending = 0;
  private down: { x: number; y: number } | null = null;
  /** The last answer shown (tests). */
  last: PickedMsg | null = null;

  constructor(private readonly app: App, private readonly canvas: HTMLCanvasElement, parent: HTMLElement) {
    this.element = el('div', { id: 'probe', class: 'probe' }, this.text,
      el('label', { for: 'measure' }, this.measureBox, ' measure (M): click two points'), this.measureText);
    this.element.hidden = true;
    parent.append(this.element);
    // What it showed was about the scene and parameters before.
    app.sceneListeners.add((why) => { if (why !== 'params' || !this.measureBox.checked) this.element.hidden = true; });
    this.measureBox.addEventListener('change', () => { if (!this.measureBox.checked) this.clearMeasure(); });
    canvas.addEventListener('pointermove', (e) => {
      clearTimeout(this.timer);
      if (e.buttons) return;
      this.timer = window.setTimeout(() => void this.probeAt(e.offsetX, e.offsetY), kRestMs);
    });
    canvas.addEventListener('pointerleave', () => { clearTimeout(this.timer); if (!this.measureBox.checked) this.element.hidden = true; });
    canvas.addEventListener('pointerdown', (e) => {
      this.down = { x: e.offsetX, y: e.offsetY };
      clearTimeout(this.timer);
      this.pending++;  // an answer on its way is stale once the view moves
      if (!this.measureBox.checked) this.element.hidden = true;
    });
    canvas.addEventListener('pointerup', (e) => {
      const d = this.down;
      this.down = null;
      if (!d || !this.measureBox.checked || Math.hypot(e.offsetX - d.x, e.offsetY - d.y) > 4) return;
      void this.measureAt(e.offsetX, e.offsetY);
    });
    canvas.addEventListener('keydown', (e) => {
      if (e.key !== 'm' && e.key !== 'M') return;
      this.measureBox.checked = !this.measureBox.checked;
      this.element.hidden = false;
      if (!this.measureBox.checked) this.clearMeasure();
    });
  }

  /** CSS pixels of the canvas to the view's pixels (the picture may be scaled). */
  private toView(x: number, y: number): [number, number] | null {
    const view = this.app.currentView();
    const r = this.canvas.getBoundingClientRect();
    if (!view || r.width === 0 || r.height === 0) return null;
    return [Math.min(view.width, Math.max(0, (x / r.width) * view.width)), Math.min(view.height, Math.max(0, (y / r.height) * view.height))];
  }

  /** Asks what lies at canvas point (x, y) (CSS pixels) and shows it. */
  async probeAt(x: number, y: number): Promise<PickedMsg | null> {
    const p = this.toView(x, y);
    if (!p) return null;
    const seq = ++this.pending;
    const m = await this.app.pick(p[0], p[1]);
    if (!m || seq !== this.pending) return m;
    this.last = m;
    this.text.textContent = describePick(m);
    this.element.hidden = false;
    this.element.style.left = `${Math.min(x + 14, this.canvas.clientWidth - 220)}px`;
    this.element.style.top = `${Math.min(y + 14, this.canvas.clientHeight - 80)}px`;
    return m;
  }

  async measureAt(x: number, y: number): Promise<void> {
    const m = await this.probeAt(x, y);
    if (!m?.hit || !m.world) return;
    this.app.addMeasurePoint(m.world);
    const d = this.app.measureDistance;
    this.measureText.textContent = d === null ? 'first point set: click the second' : `distance ${formatNumber(d)}`;
  }

  clearMeasure(): void {
    this.app.clearMeasure();
    this.measureText.textContent = '';
  }

  setMeasuring(on: boolean): void {
    this.measureBox.checked = on;
    if (!on) this.clearMeasure();
  }
}
