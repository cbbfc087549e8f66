// Slices (issue 20): the panel's slice section and the three linked 2D views. Each axis plane
// (sagittal x, coronal y, axial z) has a position slider and an "in 3D" toggle (the object's
// `slices`, drawn by the server with the object's mode); the 2D views show each plane as the
// server samples it (get_slice: exact trilinear / barycentric values, the object's colour map),
// with crosshairs where the other two planes cut it. A click or drag in a view moves the other
// two planes to that point; the wheel steps the view's own plane by a cell; the value under the
// pointer is read from the image's float values. Each view has at most one request in flight
// and asks again with the newest position when it returns.
import type { App } from '../app';
import type { SliceMsg } from '../protocol/messages';
import { slicePixelCentre, slicePoint, type SliceImage } from '../protocol/slice';
import { formatNumber } from '../render/overlays';
import { kAxes, kAxisViews, type Axis } from '../state/slice_state';
import { checkbox, el, range } from './dom';

const kViewCss = 220;  // CSS pixels per view side
const kMaxPixels = 512;

interface View {
  axis: Axis;
  canvas: HTMLCanvasElement;
  caption: HTMLElement;
  readout: HTMLElement;
  msg: SliceMsg | null;
  image: SliceImage | null;
  inFlight: boolean;
  dirty: boolean;
  /** Answers drawn (tests). */
  drawn: number;
}

export class SliceViews {
  readonly element: HTMLElement;
  readonly section: HTMLElement;
  private readonly viewsBox = checkbox('slice-views-on', false);
  private readonly obliqueBox = checkbox('slice-oblique', false);
  private readonly shown: HTMLInputElement[] = [];
  private readonly sliders: HTMLInputElement[] = [];
  private readonly outputs: HTMLOutputElement[] = [];
  private readonly hint = el('div', { class: 'hint', id: 'slices-hint' });
  readonly views: View[] = [];
  private sent3d = 0;

  constructor(private readonly app: App, panel: HTMLElement, parent: HTMLElement) {
    const rows: HTMLElement[] = [];
    kAxes.forEach((axis, a) => {
      const box = checkbox(`slice-3d-${axis}`, false);
      const slider = range(`slice-pos-${axis}`, 0, 1, 0.001, 0.5);
      const out = el('output', { id: `slice-pos-${axis}-value`, for: slider.id });
      this.shown.push(box);
      this.sliders.push(slider);
      this.outputs.push(out);
      rows.push(el('div', { class: 'field slice-row', id: `slice-${axis}-row` },
        el('span', { class: 'slice-swatch', style: `background:${kAxisViews[axis].color}` }),
        el('label', { for: slider.id }, `${kAxisViews[axis].name} ${axis}`), slider, out,
        el('label', { for: box.id, title: 'draw this plane in the 3D view' }, box, '3D')));
      box.addEventListener('change', () => {
        this.app.slices.shown[a] = box.checked;
        this.send3d();
      });
      slider.addEventListener('input', () => this.move(a, Number(slider.value)));
    });
    const aim = el('button', { type: 'button', id: 'slice-oblique-aim', title: 'turn the oblique plane to face the view' }, 'face the view');
    this.section = el('section', { id: 'slices-section' }, el('h2', {}, 'Slices'),
      el('div', { class: 'field' }, el('label', { for: this.viewsBox.id }, this.viewsBox, ' 2D views (axial, coronal, sagittal)')),
      ...rows,
      el('div', { class: 'field slice-row' }, el('label', { for: this.obliqueBox.id }, this.obliqueBox, ' oblique plane through the crosshair, in 3D'), aim),
      this.hint);
    this.obliqueBox.addEventListener('change', () => {
      this.app.slices.oblique = this.obliqueBox.checked ? this.viewNormal() : null;
      this.send3d();
    });
    aim.addEventListener('click', () => {
      this.app.slices.oblique = this.viewNormal();
      this.obliqueBox.checked = !!this.app.slices.oblique;
      this.send3d();
    });
    panel.append(this.section);
    this.viewsBox.addEventListener('change', () => {
      this.app.slices.views = this.viewsBox.checked;
      this.syncViews();
    });

    this.element = el('div', { id: 'slice-views', class: 'slice-views' });
    this.element.hidden = true;
    for (const axis of ['z', 'y', 'x'] as Axis[]) {
      const canvas = el('canvas', { id: `slice-view-${axis}`, class: 'slice-view', width: String(kViewCss), height: String(kViewCss), tabindex: '0',
        'aria-label': `${kAxisViews[axis].name} view` });
      const caption = el('div', { class: 'slice-caption', id: `slice-caption-${axis}` });
      const readout = el('div', { class: 'slice-readout', id: `slice-readout-${axis}` });
      const view: View = { axis, canvas, caption, readout, msg: null, image: null, inFlight: false, dirty: false, drawn: 0 };
      this.views.push(view);
      this.element.append(el('figure', { class: 'slice-figure', style: `border-left-color:${kAxisViews[axis].color}` }, canvas, caption, readout));
      this.attach(view);
    }
    parent.append(this.element);
    app.sceneListeners.add((why) => this.onScene(why));
  }

  private onScene(why: 'opened' | 'params' | 'object'): void {
    const s = this.app.slices;
    if (why !== 'params') {
      const b = s.bounds;
      kAxes.forEach((_, a) => {
        const slider = this.sliders[a];
        if (b) {
          slider.min = String(b.min[a]);
          slider.max = String(b.max[a]);
          slider.step = String(s.step[a] > 0 ? s.step[a] / 4 : 'any');
        }
      });
    }
    this.viewsBox.checked = s.views;
    const usable = s.object >= 0;
    this.hint.textContent = !usable ? 'the scene has no grid or tet mesh to slice'
      : s.object !== this.app.objectIndex ? `2D views of object ${s.object}; select it to draw its planes in 3D` : '';
    this.obliqueBox.checked = !!s.oblique;
    this.obliqueBox.disabled = !usable || s.object !== this.app.objectIndex;
    kAxes.forEach((_, a) => {
      this.shown[a].checked = s.shown[a];
      this.shown[a].disabled = !usable || s.object !== this.app.objectIndex;
      this.sliders[a].disabled = !usable;
    });
    this.syncInputs();
    this.syncViews();
    if (why === 'params') for (const v of this.views) this.request(v); // a new window, colour map or step
  }

  private syncInputs(): void {
    const p = this.app.slices.position;
    kAxes.forEach((_, a) => {
      if (!p) return;
      this.sliders[a].value = String(p[a]);
      this.outputs[a].textContent = formatNumber(p[a]);
    });
  }

  private syncViews(): void {
    const on = this.app.slices.views && this.app.slices.object >= 0;
    this.element.hidden = !on;
    if (on) for (const v of this.views) this.request(v);
  }

  /** Moves plane a (world coordinate v): the sliders, the views that show it, the 3D planes. */
  move(a: number, v: number): void {
    this.app.slices.setPosition(a, v);
    this.afterMove([a]);
  }

  private afterMove(axes: number[]): void {
    this.syncInputs();
    if (this.app.slices.views) {
      for (const view of this.views) {
        const own = kAxes.indexOf(view.axis);
        if (axes.includes(own)) this.request(view);
        else this.draw(view); // only its crosshairs moved
      }
    }
    if (axes.some((a) => this.app.slices.shown[a]) || this.app.slices.oblique) this.send3d();
  }

  /** The view's direction (from the target towards the eye), the oblique plane's normal. */
  private viewNormal(): [number, number, number] | null {
    const s = this.app.orbitState();
    if (!s) return null;
    const n = Math.hypot(...s.dir) || 1;
    return s.dir.map((v) => v / n) as [number, number, number];
  }

  private send3d(): void {
    this.sent3d++;
    this.app.applySlices3d();
  }

  private request(view: View): void {
    const s = this.app.slices;
    if (!s.views || s.object < 0 || !s.position) return;
    if (view.inFlight) {
      view.dirty = true;
      return;
    }
    view.inFlight = true;
    view.dirty = false;
    const dpr = Math.min(2, window.devicePixelRatio || 1);
    const side = Math.min(kMaxPixels, Math.round(kViewCss * dpr));
    void this.app.getSlice({ plane: s.plane(view.axis), viewport: [side, side], object: s.object }).then((r) => {
      view.inFlight = false;
      if (r) {
        view.msg = r.msg;
        view.image = r.image;
        view.drawn++;
        this.draw(view);
      }
      if (view.dirty) this.request(view);
    });
  }

  /** The image, then the crosshairs of the other two planes and the caption. */
  draw(view: View): void {
    const { canvas, msg, image } = view;
    const ctx = canvas.getContext('2d');
    const p = this.app.slices.position;
    if (!ctx || !msg || !image || !p) return;
    if (canvas.width !== image.width || canvas.height !== image.height) {
      canvas.width = image.width;
      canvas.height = image.height;
    }
    ctx.putImageData(new ImageData(new Uint8ClampedArray(image.rgba), image.width, image.height), 0, 0);
    const [s0, t0, s1, t1] = msg.rect;
    const toX = (s: number) => ((s - s0) / (s1 - s0)) * image.width;
    const toY = (t: number) => ((t1 - t) / (t1 - t0)) * image.height;
    ctx.lineWidth = Math.max(1, image.width / kViewCss);
    kAxes.forEach((other, b) => {
      if (other === view.axis) return;
      ctx.strokeStyle = kAxisViews[other].color;
      ctx.beginPath();
      // The other plane is where world coordinate b is p[b]: a line along v when u is axis b.
      const along = msg.u[b] !== 0 ? 's' : 't';
      const c = along === 's' ? toX((p[b] - msg.origin[b]) / msg.u[b]) : toY((p[b] - msg.origin[b]) / msg.v[b]);
      if (along === 's') { ctx.moveTo(c, 0); ctx.lineTo(c, image.height); } else { ctx.moveTo(0, c); ctx.lineTo(image.width, c); }
      ctx.stroke();
    });
    const a = kAxes.indexOf(view.axis);
    view.caption.textContent = `${kAxisViews[view.axis].name} ${view.axis} = ${formatNumber(p[a])}`;
  }

  /** The image pixel and world point under a pointer event, or null outside the image. */
  private at(view: View, e: { offsetX: number; offsetY: number }): { i: number; j: number; world: [number, number, number] } | null {
    const { msg, image, canvas } = view;
    if (!msg || !image) return null;
    const i = Math.floor((e.offsetX / Math.max(1, canvas.clientWidth)) * image.width);
    const j = Math.floor((e.offsetY / Math.max(1, canvas.clientHeight)) * image.height);
    if (i < 0 || j < 0 || i >= image.width || j >= image.height) return null;
    const [s, t] = slicePixelCentre(msg, i, j);
    return { i, j, world: slicePoint(msg, s, t) };
  }

  /** Moves the other two planes through the point under the pointer. */
  private cross(view: View, e: PointerEvent): void {
    const hit = this.at(view, e);
    if (!hit) return;
    const own = kAxes.indexOf(view.axis);
    const moved: number[] = [];
    kAxes.forEach((_, b) => {
      if (b === own) return;
      this.app.slices.setPosition(b, hit.world[b]);
      moved.push(b);
    });
    this.afterMove(moved);
  }

  private attach(view: View): void {
    const c = view.canvas;
    c.addEventListener('pointerdown', (e) => {
      c.setPointerCapture(e.pointerId);
      this.cross(view, e);
    });
    c.addEventListener('pointermove', (e) => {
      if (e.buttons & 1) this.cross(view, e);
      const hit = this.at(view, e);
      const img = view.image;
      if (!hit || !img) { view.readout.textContent = ''; return; }
      const v = img.values ? img.values[hit.j * img.width + hit.i] : NaN;
      const w = hit.world.map((x) => formatNumber(x)).join(', ');
      const names = this.app.opened?.objects[this.app.slices.object]?.label_names;
      const label = view.msg?.labels ? `label ${v}${names?.[String(v)] ? ` ${names[String(v)]}` : ''}` : '';
      view.readout.textContent = `(${w}) ${Number.isNaN(v) ? 'no data' : (label || formatNumber(v))}`;
    });
    c.addEventListener('pointerleave', () => { view.readout.textContent = ''; });
    c.addEventListener('wheel', (e) => {
      e.preventDefault();
      const a = kAxes.indexOf(view.axis);
      const p = this.app.slices.position;
      if (!p) return;
      this.move(a, p[a] + Math.sign(e.deltaY) * -this.app.slices.step[a]);
    }, { passive: false });
    c.addEventListener('keydown', (e) => {
      if (e.key !== 'ArrowUp' && e.key !== 'ArrowDown' && e.key !== 'PageUp' && e.key !== 'PageDown') return;
      e.preventDefault();
      const a = kAxes.indexOf(view.axis);
      const p = this.app.slices.position;
      if (p) this.move(a, p[a] + (e.key === 'ArrowUp' || e.key === 'PageUp' ? 1 : -1) * this.app.slices.step[a] * (e.key.startsWith('Page') ? 10 : 1));
    });
  }

  /** What tests read: per view the last answer and how many were drawn; the 3D updates sent. */
  state(): { views: { axis: Axis; drawn: number; msg: SliceMsg | null; inFlight: boolean }[]; sent3d: number } {
    return { views: this.views.map((v) => ({ axis: v.axis, drawn: v.drawn, msg: v.msg, inFlight: v.inFlight || v.dirty })), sent3d: this.sent3d };
  }
}
