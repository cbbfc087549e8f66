// The control panel beside the canvas, the stats overlay, the progress bar and the error
// panel. Every render parameter goes through set_params; while one is unanswered, later
// changes are merged and sent when its answer comes (a dragged slider sends at most one
// request per round trip, and the last value always arrives).
import type { App } from '../app';
import {
  kColormaps, kColorEncodings, kDepthCompressions, kDepthEncodings, kRenderModes,
  type Colormap, type ObjectParams, type OpenedMsg, type RenderMode, type StreamSettings, type SummaryMsg, type WelcomeMsg,
} from '../protocol/messages';
import { TransferFunctionEditor } from './tf_editor';
import { formatNumber, niceLength } from '../render/overlays';

function el<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Record<string, string> = {}, ...children: (Node | string)[]): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

function labelled(text: string, control: HTMLElement, extra?: HTMLElement): HTMLElement {
  const id = control.id;
  return el('div', { class: 'field' }, el('label', { for: id }, text), control, ...(extra ? [extra] : []));
}

function select(id: string, options: readonly string[], value?: string): HTMLSelectElement {
  const s = el('select', { id });
  for (const o of options) s.append(el('option', { value: o }, o));
  if (value !== undefined) s.value = value;
  return s;
}

function range(id: string, min: number, max: number, step: number, value: number): HTMLInputElement {
  return el('input', { id, type: 'range', min: String(min), max: String(max), step: String(step), value: String(value) });
}

function checkbox(id: string, checked: boolean): HTMLInputElement {
  const c = el('input', { id, type: 'checkbox' });
  c.checked = checked;
  return c;
}

export const kParticleCounts = [0, 1000, 10000, 100000, 300000, 1000000];

export class Controls {
  private inFlight = false;
  private queued: ObjectParams = {};
  private readonly scene = select('scene', []);
  private readonly mode = select('mode', kRenderModes);
  private readonly iso = range('iso', 0, 1, 0.001, 0.5);
  private readonly isoValue = el('output', { id: 'iso-value', for: 'iso' });
  private readonly mipLevels = el('input', { id: 'mip-levels', type: 'number', min: '0', max: '65536', step: '1', value: '0' });
  private readonly labels = el('div', { id: 'labels', class: 'labels', role: 'group', 'aria-label': 'labels shown' });
  private readonly colormap = select('colormap', kColormaps);
  private readonly tf: TransferFunctionEditor;
  private readonly clip: HTMLInputElement[] = [];
  private readonly clipEnabled = checkbox('clip-enabled', false);
  private readonly shadows = checkbox('shadows', false);
  private readonly colorEncoding = select('color-encoding', kColorEncodings);
  private readonly jpegQuality = range('jpeg-quality', 10, 100, 1, 85);
  private readonly depthEncoding = select('depth-encoding', kDepthEncodings);
  private readonly depthCompression = select('depth-compression', kDepthCompressions);
  private readonly progressive = checkbox('progressive', true);
  private readonly particles = select('particles', kParticleCounts.map(String), '0');
  private readonly trails = checkbox('trails', true);
  private readonly bound = checkbox('depth-bound', true);
  private readonly projection = select('projection', ['perspective', 'parallel']);
  private readonly showBox = checkbox('show-box', true);
  private readonly showAxes = checkbox('show-axes', true);
  private readonly statsBox: HTMLElement;
  private readonly progressBox: HTMLElement;
  private readonly progressBar: HTMLProgressElement;
  private readonly progressText: HTMLElement;
  private readonly errorList: HTMLElement;
  private readonly status: HTMLElement;
  private objectRange: [number, number] = [0, 1];
  private progressTimer: ReturnType<typeof setTimeout> | undefined;
  private selectedLabels = new Set<number>();

  constructor(private readonly app: App, panel: HTMLElement, overlay: HTMLElement) {
    this.tf = new TransferFunctionEditor((w) => this.queue({ window: w }));
    this.status = el('div', { id: 'status', class: 'status', role: 'status' }, 'starting');
    this.isoValue.textContent = '';
    const clipRows: HTMLElement[] = [];
    for (const [a, name] of ['x', 'y', 'z'].entries()) {
      const lo = range(`clip-${name}-min`, 0, 1, 0.001, 0);
      const hi = range(`clip-${name}-max`, 0, 1, 0.001, 1);
      lo.setAttribute('aria-label', `clip ${name} min`);
      hi.setAttribute('aria-label', `clip ${name} max`);
      this.clip[2 * a] = lo;
      this.clip[2 * a + 1] = hi;
      clipRows.push(el('div', { class: 'clip-row' }, el('span', {}, name), lo, hi));
    }
    panel.append(
      el('h1', {}, 'Raystream'),
      this.status,
      el('section', {}, el('h2', {}, 'Scene'),
        labelled('scene', this.scene),
        labelled('projection', this.projection),
        el('div', { class: 'field' }, el('button', { id: 'reset-view', type: 'button' }, 'reset view (R)'))),
      el('section', {}, el('h2', {}, 'Rendering'),
        labelled('mode', this.mode),
        labelled('iso value', this.iso, this.isoValue),
        labelled('MIP levels (0 = exact)', this.mipLevels),
        labelled('shadows', this.shadows),
        el('div', { class: 'field' }, el('span', {}, 'labels'), this.labels)),
      el('section', {}, el('h2', {}, 'Colour map and window'),
        labelled('colour map', this.colormap),
        this.tf.element),
      el('section', {}, el('h2', {}, 'Clip box'), labelled('clip', this.clipEnabled), ...clipRows),
      el('section', {}, el('h2', {}, 'Local geometry'),
        labelled('particles', this.particles),
        labelled('trajectories', this.trails),
        labelled('bounding box', this.showBox),
        labelled('axes', this.showAxes),
        labelled('depth bound (semi-transparent modes)', this.bound)),
      el('section', {}, el('h2', {}, 'Stream quality'),
        labelled('colour', this.colorEncoding),
        labelled('JPEG quality', this.jpegQuality),
        labelled('depth', this.depthEncoding),
        labelled('depth compression', this.depthCompression),
        labelled('progressive', this.progressive)),
    );
    this.statsBox = el('pre', { id: 'stats', class: 'stats', 'aria-live': 'off' });
    this.progressBar = el('progress', { max: '1', value: '0' });
    this.progressText = el('span', {});
    this.progressBox = el('div', { id: 'progress', class: 'progress', hidden: '' }, this.progressText, this.progressBar);
    this.errorList = el('ul', { id: 'errors', class: 'errors', role: 'alert' });
    overlay.append(this.statsBox, this.progressBox, this.errorList);
    this.wire();
    setInterval(() => this.updateStats(), 250);
  }

  private wire(): void {
    const app = this.app;
    this.scene.addEventListener('change', () => app.openScene(this.scene.value));
    this.projection.addEventListener('change', () => app.setProjection(this.projection.value as 'perspective' | 'parallel'));
    document.getElementById('reset-view')!.addEventListener('click', () => app.resetView());
    this.mode.addEventListener('change', () => this.queue({ mode: this.mode.value as RenderMode }));
    this.iso.addEventListener('input', () => {
      this.isoValue.textContent = formatNumber(Number(this.iso.value));
      this.queue({ iso: Number(this.iso.value) });
    });
    this.mipLevels.addEventListener('change', () => {
      const n = Math.round(Number(this.mipLevels.value));
      this.queue({ mip_levels: n });
    });
    this.shadows.addEventListener('change', () => this.queue({ shadows: this.shadows.checked }));
    this.colormap.addEventListener('change', () => {
      this.tf.set(this.tf.window, this.colormap.value as Colormap);
      this.queue({ colormap: this.colormap.value as Colormap });
    });
    const sendClip = () => this.queue({ clip_box: this.clipEnabled.checked ? this.clipBox() : null });
    this.clipEnabled.addEventListener('change', sendClip);
    for (const c of this.clip) c.addEventListener('input', () => { if (this.clipEnabled.checked) sendClip(); });
    const sendStream = () => {
      const s: StreamSettings = {
        color: this.colorEncoding.value as StreamSettings['color'],
        jpeg_quality: Number(this.jpegQuality.value),
        depth: this.depthEncoding.value as StreamSettings['depth'],
        depth_compression: this.depthCompression.value as StreamSettings['depth_compression'],
        progressive: this.progressive.checked,
      };
      app.setStream(s);
    };
    for (const c of [this.colorEncoding, this.depthEncoding, this.depthCompression, this.progressive]) c.addEventListener('change', sendStream);
    this.jpegQuality.addEventListener('change', sendStream);
    this.particles.addEventListener('change', () => app.setParticleCount(Number(this.particles.value)));
    this.trails.addEventListener('change', () => { app.showTrails = this.trails.checked; app.geometryVersion++; });
    this.bound.addEventListener('change', () => { app.boundEnabled = this.bound.checked; });
    this.showBox.addEventListener('change', () => { app.overlay.showBox = this.showBox.checked; app.geometryVersion++; });
    this.showAxes.addEventListener('change', () => { app.overlay.showAxes = this.showAxes.checked; app.geometryVersion++; });
  }

  /** Merges p into what goes out next; sends now if nothing is unanswered. */
  queue(p: ObjectParams): void {
    this.queued = { ...this.queued, ...p };
    this.flush();
  }

  private flush(): void {
    if (this.inFlight || Object.keys(this.queued).length === 0) return;
    const p = this.queued;
    this.queued = {};
    this.inFlight = true;
    this.app.setParams(p).catch(() => { /* shown in the error panel; controls resync */ }).finally(() => {
      this.inFlight = false;
      this.flush();
    });
  }

  private clipBox(): { min: [number, number, number]; max: [number, number, number] } {
    const b = this.app.bounds()!;
    const min: [number, number, number] = [0, 0, 0], max: [number, number, number] = [0, 0, 0];
    for (let a = 0; a < 3; ++a) {
      const lo = Number(this.clip[2 * a].value), hi = Number(this.clip[2 * a + 1].value);
      const size = b.max[a] - b.min[a];
      min[a] = b.min[a] + Math.min(lo, hi) * size;
      max[a] = b.min[a] + Math.max(lo, hi) * size;
    }
    return { min, max };
  }

  setStatus(text: string): void {
    this.status.textContent = text;
  }

  onWelcome(w: WelcomeMsg): void {
    this.scene.replaceChildren(...w.scenes.map((s) => el('option', { value: s }, s)));
  }

  onOpened(o: OpenedMsg, sceneName?: string): void {
    if (sceneName) this.scene.value = sceneName;
    const obj = o.objects[this.app.objectIndex];
    this.objectRange = obj?.range ?? [0, 1];
    const [lo, hi] = this.objectRange;
    this.iso.min = String(lo);
    this.iso.max = String(hi);
    this.iso.step = String(niceLength(Math.max((hi - lo) / 500, 1e-12)));
    this.tf.setRange(this.objectRange);
    this.tf.set(this.objectRange, this.colormap.value as Colormap);
    this.clipEnabled.checked = false;
    for (let a = 0; a < 3; ++a) { this.clip[2 * a].value = '0'; this.clip[2 * a + 1].value = '1'; }
    this.labels.replaceChildren(el('span', { class: 'hint' }, 'waiting for the summary'));
    this.setStatus(`scene open: ${obj?.data ?? ''} (${obj?.kind ?? ''} ${obj?.dims?.join('x') ?? ''} ${obj?.type ?? ''})`);
  }

  onParams(p: ObjectParams): void {
    if (p.mode) this.mode.value = p.mode;
    if (p.iso !== undefined) {
      this.iso.value = String(p.iso);
      this.isoValue.textContent = formatNumber(p.iso);
    }
    if (p.mip_levels !== undefined) this.mipLevels.value = String(p.mip_levels);
    if (p.shadows !== undefined) this.shadows.checked = p.shadows;
    if (p.colormap) this.colormap.value = p.colormap;
    this.tf.set(p.window ?? this.objectRange, (p.colormap ?? this.colormap.value) as Colormap);
    if (p.labels) this.selectedLabels = new Set(p.labels);
    for (const box of this.labels.querySelectorAll<HTMLInputElement>('input[type=checkbox]')) box.checked = this.selectedLabels.has(Number(box.value));
  }

  onSummary(s: SummaryMsg): void {
    this.tf.setHistogram(s.histogram.counts, s.histogram.lo, s.histogram.hi);
    if (!s.labels || s.labels.length === 0) {
      this.labels.replaceChildren(el('span', { class: 'hint' }, 'not a label field'));
      return;
    }
    const boxes = s.labels.map((v) => {
      const c = el('input', { type: 'checkbox', value: String(v), id: `label-${v}` });
      c.checked = this.selectedLabels.has(v);
      c.addEventListener('change', () => {
        if (c.checked) this.selectedLabels.add(v); else this.selectedLabels.delete(v);
        if (this.selectedLabels.size > 0) this.queue({ labels: [...this.selectedLabels].sort((a, b) => a - b) });
      });
      return el('label', { class: 'label-toggle', for: c.id }, c, String(v));
    });
    this.labels.replaceChildren(...boxes);
  }

  onStream(s: StreamSettings): void {
    if (s.color) this.colorEncoding.value = s.color;
    if (s.jpeg_quality !== undefined) this.jpegQuality.value = String(s.jpeg_quality);
    if (s.depth) this.depthEncoding.value = s.depth;
    if (s.depth_compression) this.depthCompression.value = s.depth_compression;
    if (s.progressive !== undefined) this.progressive.checked = s.progressive;
  }

  onProgress(stage: string, fraction: number, message?: string): void {
    if (stage === 'done') {
      this.progressBox.hidden = true;
      return;
    }
    this.progressBox.hidden = false;
    this.progressBar.value = fraction;
    clearTimeout(this.progressTimer);
    // The last progress message of a stage has fraction 1; opened / the next frame follow.
    if (fraction >= 1) this.progressTimer = setTimeout(() => { this.progressBox.hidden = true; }, 600);
    this.progressText.textContent = `${stage === 'build' ? 'building trees' : 'loading'} ${Math.round(fraction * 100)} %${message ? `: ${message}` : ''}`;
  }

  onError(text: string): void {
    const item = el('li', {}, text, el('button', { type: 'button', 'aria-label': 'dismiss' }, '×'));
    item.querySelector('button')!.addEventListener('click', () => item.remove());
    this.errorList.prepend(item);
    while (this.errorList.children.length > 5) this.errorList.lastElementChild!.remove();
    setTimeout(() => item.remove(), 15000);
  }

  setParticles(n: number): void {
    this.particles.value = String(n);
  }

  private updateStats(): void {
    const s = this.app.stats();
    const shown = this.app.layer.shown?.msg;
    this.statsBox.textContent = [
      `fps ${s.fps}   frame ${shown ? `${shown.frame} seq ${shown.seq} ${shown.quality}` : '-'}`,
      `latency ${s.latencyMs.toFixed(0)} ms   server render ${s.renderMs.toFixed(1)} ms`,
      `${(s.bytesPerSecond / 1024).toFixed(0)} KiB/s   frames ${s.framesDisplayed}/${s.framesReceived} shown`,
      `decode ${s.decodeMs.toFixed(1)} upload ${s.uploadMs.toFixed(1)} merge ${s.mergeMs.toFixed(2)} ms`,
      s.particles ? `particles ${s.particles} (step ${s.particleStepMs.toFixed(1)} ms)` : '',
    ].filter(Boolean).join('\n');
  }
}
