// The control panel beside the canvas, the stats overlay, the progress bar and the error
// panel. Every render parameter goes through App.setParams (the one set_params queue:
// while a request is unanswered, later changes are merged, so a dragged slider sends at
// most one request per round trip and the last value always arrives). The local geometry
// and overlay rows are bound to the App's view settings both ways: a change from
// elsewhere (the URL, the test hook) shows in the panel.
//
// What is offered follows the object: the modes its kind takes (the server's mode table,
// protocol/render_modes.ts), rows only for the parameters the mode uses, label toggles only for label data, tet options only for meshes.
import type { App } from '../app';
import type { TraceRequest } from '../protocol/messages';
import {
  kCastingBins, kColormaps, kColorEncodings, kDefaultColormap, kDepthCompressions, kDepthEncodings, kIsoModes, labelKind, modesFor, valueColoring,
  type Colormap, type ObjectParams, type OpenedMsg, type OpenedObject, type PlayingMsg, type RenderMode, type StreamSettings, type SummaryMsg, type WelcomeMsg,
} from '../protocol/messages';
import { TransferFunctionEditor } from './tf_editor';
import { checkbox, el, labelled, range, select } from './dom';
import { ParticlesPanel } from './particles_panel';
import { colormapNames, mapColor } from '../render/colormaps';
import { formatNumber, niceLength } from '../render/overlays';
import { transferFunctionPoints, type OpacityPoint } from '../render/transfer_function';
import { aboutLine } from '../version';
import type { Setting } from '../state/settings';

function formatBytesShort(n: number): string {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KiB`;
  if (n < 1024 ** 3) return `${(n / 1024 ** 2).toFixed(1)} MiB`;
  return `${(n / 1024 ** 3).toFixed(2)} GiB`;
}

/** The checkbox shows the setting and sets it. */
function bindCheckbox(box: HTMLInputElement, setting: Setting<boolean>): void {
  box.checked = setting.value;
  box.addEventListener('change', () => setting.set(box.checked));
  setting.subscribe((on) => { box.checked = on; });
}

const kProgressDelayMs = 250;
/** Screen interpolation thresholds offered (8-bit colour units; tests/bench sweep_screen). */
const kScreenInterpolation: readonly string[] = ['0', '4', '8', '16', '32', '64'];
// Frames per second the server's time budget aims at while the camera moves (0 = off).
const kTargetFps: readonly string[] = ['0', '10', '15', '20', '30', '60'];

export const kParticleCounts = [0, 1000, 10000, 100000, 300000, 1000000];

export class Controls {
  private readonly scene = select('scene', []);
  private readonly mode = select('mode', []);
  private readonly iso = range('iso', 0, 1, 0.001, 0.5);
  private readonly isoValue = el('output', { id: 'iso-value', for: 'iso' });
  private readonly mipLevels = el('input', { id: 'mip-levels', type: 'number', min: '0', max: '65536', step: '1', value: '0' });
  private readonly labelsBox = el('details', { id: 'labels-box', class: 'labels-box' });
  private readonly labelsSummary = el('summary', { id: 'labels-summary' }, 'labels');
  private readonly labels = el('div', { id: 'labels', class: 'labels', role: 'group', 'aria-label': 'labels shown' });
  private readonly labelsHint = el('div', { class: 'hint', id: 'labels-hint' });
  private readonly regionsInput = el('input', { id: 'regions', type: 'text', placeholder: 'e.g. 0, 1', 'aria-label': 'region ids shown, comma separated' });
  private readonly colormap = select('colormap', kColormaps, kDefaultColormap);
  private readonly tf: TransferFunctionEditor;
  private readonly tfHeading = el('h2', { id: 'tf-heading' }, 'Colour map and window');
  private readonly clip: HTMLInputElement[] = [];
  private readonly clipEnabled = checkbox('clip-enabled', false);
  private readonly shadows = checkbox('shadows', false);
  private readonly meshEdges = checkbox('mesh-edges', false);
  private readonly meshClip = checkbox('mesh-clip', false);
  private readonly isoLines = el('input', { id: 'iso-lines', type: 'number', min: '0', max: '1000', step: '1', value: '0' });
  private readonly tetSection: HTMLElement;
  // Mode casting (thesis 5.6): the mold's opacity, the metal threshold, the colour bar's
  // ranges as region toggles (5.6.2), the result's interpolation (5.4).
  private readonly castingSection: HTMLElement;
  private readonly moldOpacity = range('mold-opacity', 0, 1, 0.01, 0.25);
  private readonly moldOpacityValue = el('output', { id: 'mold-opacity-value', for: 'mold-opacity' });
  private readonly metalIso = el('input', { id: 'metal-iso', type: 'number', step: 'any' });
  private readonly colorInterpolation = select('color-interpolation', ['linear', 'nearest'], 'linear');
  private readonly regionStrip = el('div', { id: 'value-regions', class: 'region-strip', role: 'group', 'aria-label': 'value regions shown (colour bar ranges)' });
  private readonly regionButtons: HTMLButtonElement[] = [];
  private shownRegions = new Set<number>();
  // Tracers (issue 25): a grid's vector fields (the summary's fields NAME[0..2]), seeds spread
  // in the clip box when it is on (else the grid's box), steps; trace / clear.
  private readonly tracerSection: HTMLElement;
  private readonly particlesPanel: ParticlesPanel;
  private readonly objectSelect = select('object-select', []);
  /** The key list (`?`), set by main.ts. */
  keyHelp: { toggle(): void } | null = null;
  private readonly tracerVector = select('tracer-vector', []);
  private readonly tracerCount = el('input', { id: 'tracer-count', type: 'number', min: '1', max: '1000000', step: '1', value: '1000' });
  private readonly tracerSteps = el('input', { id: 'tracer-steps', type: 'number', min: '1', max: '100000', step: '1', value: '200' });
  private readonly tracerSeeding = select('tracer-seeding', ['box', 'plane x', 'plane y', 'plane z', 'largest speed'], 'box');
  private readonly tracerPlaneAt = range('tracer-plane-at', 0, 1, 0.01, 0.5);
  private readonly tracerStatus = el('div', { id: 'tracer-status', class: 'hint' });
  private readonly nearCut = range('near-cut', 0, 0.99, 0.01, 0);
  private readonly nearCutValue = el('output', { id: 'near-cut-value', for: 'near-cut' });
  private readonly timeSection: HTMLElement;
  private readonly time = range('time', 0, 0, 1, 0);
  private readonly timeValue = el('output', { id: 'time-value', for: 'time' });
  private readonly playButton = el('button', { id: 'play', type: 'button' }, 'play');
  private readonly playRate = el('input', { id: 'play-rate', type: 'number', min: '0.1', max: '60', step: '0.5', value: '5' });
  private readonly colorEncoding = select('color-encoding', kColorEncodings);
  private readonly jpegQuality = range('jpeg-quality', 10, 100, 1, 85);
  private readonly depthEncoding = select('depth-encoding', kDepthEncodings);
  private readonly depthCompression = select('depth-compression', kDepthCompressions);
  private readonly progressive = checkbox('progressive', true);
  private readonly screenInterpolation = select('screen-interpolation', kScreenInterpolation, '0');
  private readonly targetFps = select('target-fps', kTargetFps, '0');
  private readonly particles = select('particles', kParticleCounts.map(String), '0');
  private readonly trails = checkbox('trails', true);
  private readonly bound = checkbox('depth-bound', true);
  private readonly projection = select('projection', ['perspective', 'parallel']);
  private readonly showBox = checkbox('show-box', true);
  private readonly backgroundColor = el('input', { id: 'background', type: 'color', value: '#000000' });
  private readonly showAxes = checkbox('show-axes', true);
  private readonly statsBox: HTMLElement;
  private readonly progressBox: HTMLElement;
  private readonly progressBar: HTMLProgressElement;
  private readonly progressText: HTMLElement;
  private readonly errorList: HTMLElement;
  private readonly status: HTMLElement;
  private readonly about: HTMLElement;
  private objectRange: [number, number] = [0, 1];
  private object: OpenedObject | undefined;
  private summary: SummaryMsg | null = null;
  private progressTimer: ReturnType<typeof setTimeout> | undefined;
  private progressShowTimer: ReturnType<typeof setTimeout> | undefined;
  private selectedLabels = new Set<number>();
  /** The label values the checkboxes were built for (built when the box first opens). */
  private builtLabels: number[] | null = null;
  /** Opacity points were sent: colour map changes must resend them. */
  private tfSent = false;

  constructor(private readonly app: App, panel: HTMLElement, overlay: HTMLElement) {
    this.tf = new TransferFunctionEditor({
      onWindow: (w) => {
        this.request({ window: w });
        if (!this.castingSection.hidden) this.paintRegions();
      },
      onOpacity: (points) => this.sendTransferFunction(points),
    });
    this.status = el('div', { id: 'status', class: 'status', role: 'status' }, 'starting');
    this.about = el('p', { id: 'about', class: 'about' }, aboutLine());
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
    this.labelsBox.append(this.labelsSummary, this.labelsHint, this.labels, el('div', { class: 'field', id: 'regions-row' }, el('label', { for: 'regions' }, 'region ids'), this.regionsInput));
    this.labelsBox.hidden = true;
    this.tetSection = el('section', { id: 'tet-options' }, el('h2', {}, 'Tet mesh'),
      labelled('mesh edges', this.meshEdges),
      labelled('clip whole tets', this.meshClip),
      labelled('iso lines (0 = none)', this.isoLines));
    this.tetSection.hidden = true;
    for (let b = 0; b < kCastingBins; ++b) {
      const button = el('button', { type: 'button', class: 'region-toggle', 'data-bin': String(b), 'aria-pressed': 'true' });
      this.regionButtons.push(button);
    }
    const regionAll = el('button', { type: 'button', id: 'regions-all' }, 'all');
    const regionNone = el('button', { type: 'button', id: 'regions-none' }, 'none');
    regionAll.addEventListener('click', () => this.setRegions(new Set(this.regionButtons.map((_, b) => b))));
    regionNone.addEventListener('click', () => this.setRegions(new Set()));
    this.regionStrip.append(...this.regionButtons);
    this.castingSection = el('section', { id: 'casting-options' }, el('h2', {}, 'Casting'),
      labelled('mold opacity', this.moldOpacity, this.moldOpacityValue),
      labelled('metal where metal field >=', this.metalIso),
      el('div', { class: 'region-row', id: 'value-regions-row' },
        el('div', { class: 'region-head' }, el('span', {}, 'value regions: the colour bar\'s ranges (click to hide or show)'), regionAll, regionNone),
        this.regionStrip));
    this.castingSection.hidden = true;
    const traceButton = el('button', { type: 'button', id: 'trace' }, 'trace');
    const clearButton = el('button', { type: 'button', id: 'tracks-clear' }, 'clear');
    traceButton.addEventListener('click', () => this.sendTrace());
    clearButton.addEventListener('click', () => { this.app.clearTracks(); this.tracerStatus.textContent = ''; this.particlesPanel.setsChanged(); });
    this.tracerSection = el('section', { id: 'tracer-options' }, el('h2', {}, 'Tracers'),
      labelled('vector field', this.tracerVector),
      labelled('tracers (in the clip box, else the grid)', this.tracerCount),
      labelled('seeds: at random, on a plane, where fastest', this.tracerSeeding),
      labelled('plane position (fraction of the box)', this.tracerPlaneAt),
      labelled('RK4 steps', this.tracerSteps),
      el('div', { class: 'field' }, traceButton, clearButton),
      this.tracerStatus);
    this.tracerSection.hidden = true;
    this.particlesPanel = new ParticlesPanel(this.app);
    this.timeSection = el('section', { id: 'time-options' }, el('h2', {}, 'Time steps'),
      labelled('time step', this.time, this.timeValue),
      labelled('steps per second', this.playRate),
      el('div', { class: 'field' }, this.playButton));
    this.timeSection.hidden = true;
    panel.append(
      el('h1', {}, 'Raystream'),
      this.status,
      el('section', {}, el('h2', {}, 'Scene'),
        labelled('scene', this.scene),
        labelled('projection', this.projection),
        el('div', { class: 'field' }, el('button', { id: 'reset-view', type: 'button' }, 'reset view (R)'),
          el('button', { id: 'share-link', type: 'button', title: 'put the scene, mode, colours, clip box and camera in the address and copy it' }, 'link to this view'),
          el('button', { id: 'show-keys', type: 'button' }, 'keys (?)'))),
      el('section', {}, el('h2', {}, 'Rendering'),
        labelled('object (of the scene)', this.objectSelect),
        labelled('mode', this.mode),
        labelled('iso value', this.iso, this.isoValue),
        labelled('MIP levels (0 = exact)', this.mipLevels),
        labelled('shadows', this.shadows),
        this.labelsBox),
      this.tetSection,
      this.castingSection,
      this.tracerSection,
      this.particlesPanel.element,
      this.timeSection,
      el('section', {}, this.tfHeading,
        labelled('colour map', this.colormap),
        labelled('values between grid points', this.colorInterpolation),
        this.tf.element),
      el('section', {}, el('h2', {}, 'Slicing: clip box and near plane'), labelled('clip', this.clipEnabled), ...clipRows,
        labelled('near plane cut (fraction of the depth)', this.nearCut, this.nearCutValue)),
      el('section', {}, el('h2', {}, 'Local geometry'),
        labelled('particles', this.particles),
        labelled('trajectories', this.trails),
        labelled('background', this.backgroundColor),
        labelled('bounding box', this.showBox),
        labelled('axes', this.showAxes),
        labelled('depth bound (MIP, volume, x-ray)', this.bound)),
      el('section', {}, el('h2', {}, 'Stream quality'),
        labelled('colour', this.colorEncoding),
        labelled('JPEG quality', this.jpegQuality),
        labelled('depth', this.depthEncoding),
        labelled('depth compression', this.depthCompression),
        labelled('progressive', this.progressive),
        labelled('screen interpolation (0 = off)', this.screenInterpolation),
        labelled('frames/s while moving (time budget, 0 = off)', this.targetFps)),
      this.about,
    );
    this.statsBox = el('pre', { id: 'stats', class: 'stats', 'aria-live': 'off' });
    this.progressBar = el('progress', { max: '1', value: '0' });
    this.progressText = el('span', {});
    this.progressBox = el('div', { id: 'progress', class: 'progress', hidden: '' }, this.progressText, this.progressBar);
    this.errorList = el('ul', { id: 'errors', class: 'errors', role: 'alert' });
    overlay.append(this.statsBox, this.progressBox, this.errorList);
    this.wire();
    this.updateRows();
    setInterval(() => this.updateStats(), 250);
  }

  private wire(): void {
    const app = this.app;
    this.scene.addEventListener('change', () => app.openScene(this.scene.value));
    this.projection.addEventListener('change', () => app.setProjection(this.projection.value as 'perspective' | 'parallel'));
    document.getElementById('reset-view')!.addEventListener('click', () => app.resetView());
    document.getElementById('share-link')!.addEventListener('click', () => {
      const url = app.shareLink();
      history.replaceState(null, '', url);
      navigator.clipboard?.writeText(url).then(() => this.setStatus('link to this view copied (and in the address bar)'),
        () => this.setStatus('link to this view: in the address bar'));
    });
    document.getElementById('show-keys')!.addEventListener('click', () => this.keyHelp?.toggle());
    this.objectSelect.addEventListener('change', () => app.selectObject(Number(this.objectSelect.value)));
    this.backgroundColor.addEventListener('input', () => {
      const h = this.backgroundColor.value;
      app.setBackground([1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16) / 255) as [number, number, number]);
    });
    this.mode.addEventListener('change', () => this.request({ mode: this.mode.value as RenderMode }));
    this.iso.addEventListener('input', () => {
      this.isoValue.textContent = formatNumber(Number(this.iso.value));
      this.request({ iso: Number(this.iso.value) });
    });
    this.mipLevels.addEventListener('change', () => {
      const n = Math.round(Number(this.mipLevels.value));
      this.request({ mip_levels: n });
    });
    this.shadows.addEventListener('change', () => this.request({ shadows: this.shadows.checked }));
    this.meshEdges.addEventListener('change', () => this.request({ mesh_edges: this.meshEdges.checked }));
    this.meshClip.addEventListener('change', () => this.request({ mesh_clip: this.meshClip.checked }));
    this.isoLines.addEventListener('change', () => this.request({ iso_lines: Math.round(Number(this.isoLines.value)) }));
    this.time.addEventListener('input', () => {
      this.timeValue.textContent = this.time.value;
      this.request({ time: Number(this.time.value) }); // stops a playback (protocol.md)
    });
    this.playButton.addEventListener('click', () => {
      const rate = Number(this.playRate.value);
      if (!(rate > 0 && rate <= 1000)) {
        this.app.reportError(`steps per second: "${this.playRate.value}" must be a number in (0, 1000]`);
        return;
      }
      this.app.play(this.app.playing ? 0 : rate);
    });
    this.colormap.addEventListener('change', () => {
      const map = this.colormap.value as Colormap;
      this.tf.set(this.tf.window, this.displayMap());
      const p: ObjectParams = { colormap: map };
      // Sent opacity points carry the old map's colours.
      if (this.tfSent) p.transfer_function = { points: transferFunctionPoints(map, this.tf.opacity) };
      this.request(p);
      if (!this.castingSection.hidden) this.paintRegions();
    });
    this.labelsBox.addEventListener('toggle', () => { if (this.labelsBox.open) this.buildLabelBoxes(); });
    this.regionsInput.addEventListener('change', () => {
      const ids = this.regionsInput.value.split(/[\s,;]+/).filter(Boolean).map(Number);
      if (ids.length === 0) return; // labels cannot be cleared in protocol 1 (minItems 1)
      if (ids.some((v) => !Number.isInteger(v))) {
        this.app.reportError(`region ids: "${this.regionsInput.value}" is not a list of integers (e.g. 0, 1)`);
        return;
      }
      this.request({ labels: ids });
    });
    this.moldOpacity.addEventListener('input', () => {
      this.moldOpacityValue.textContent = this.moldOpacity.value;
      this.request({ mold_opacity: Number(this.moldOpacity.value) });
    });
    this.metalIso.addEventListener('change', () => {
      const v = Number(this.metalIso.value);
      if (this.metalIso.value.trim() === '' || !Number.isFinite(v)) {
        this.app.reportError(`metal threshold: "${this.metalIso.value}" is not a number`);
        return;
      }
      this.request({ metal_iso: v });
    });
    for (const [b, button] of this.regionButtons.entries()) {
      button.addEventListener('click', () => {
        const next = new Set(this.shownRegions);
        if (next.has(b)) next.delete(b); else next.add(b);
        this.setRegions(next);
      });
    }
    this.colorInterpolation.addEventListener('change', () => this.request({ color_interpolation: this.colorInterpolation.value as 'linear' | 'nearest' }));
    this.nearCut.addEventListener('input', () => {
      this.nearCutValue.textContent = this.nearCut.value;
      this.app.setNearCut(Number(this.nearCut.value));
    });
    const sendClip = () => this.request({ clip_box: this.clipEnabled.checked ? this.clipBox() : null });
    this.clipEnabled.addEventListener('change', sendClip);
    for (const c of this.clip) c.addEventListener('input', () => { if (this.clipEnabled.checked) sendClip(); });
    const sendStream = () => {
      const s: StreamSettings = {
        color: this.colorEncoding.value as StreamSettings['color'],
        jpeg_quality: Number(this.jpegQuality.value),
        depth: this.depthEncoding.value as StreamSettings['depth'],
        depth_compression: this.depthCompression.value as StreamSettings['depth_compression'],
        progressive: this.progressive.checked,
        screen_interpolation: Number(this.screenInterpolation.value),
        target_fps: Number(this.targetFps.value),
      };
      app.setStream(s, true);
    };
    for (const c of [this.colorEncoding, this.depthEncoding, this.depthCompression, this.progressive, this.screenInterpolation, this.targetFps]) c.addEventListener('change', sendStream);
    this.jpegQuality.addEventListener('change', sendStream);
    const settings = app.settings;
    const count = settings.particleCount;
    this.particles.value = String(count.value);
    this.particles.addEventListener('change', () => count.set(Number(this.particles.value)));
    count.subscribe((n) => { this.particles.value = String(n); });
    bindCheckbox(this.trails, settings.showTrails);
    bindCheckbox(this.bound, settings.depthBound);
    bindCheckbox(this.showBox, settings.showBox);
    bindCheckbox(this.showAxes, settings.showAxes);
  }

  /** Asks for p (merged with other changes while a request is unanswered). */
  private request(p: ObjectParams): void {
    this.app.setParams(p).catch(() => { /* shown in the error panel; onParams resyncs the controls */ });
  }

  /** Tracers from the panel: count seeds at random in the clip box (when on) or the grid. */
  private sendTrace(): void {
    const count = Math.round(Number(this.tracerCount.value)), steps = Math.round(Number(this.tracerSteps.value));
    if (!(count >= 1 && count <= 1000000)) return this.app.reportError(`tracers: "${this.tracerCount.value}" must be an integer in 1..1000000`);
    if (!(steps >= 1 && steps <= 100000)) return this.app.reportError(`RK4 steps: "${this.tracerSteps.value}" must be an integer in 1..100000`);
    const seeds: TraceRequest['seeds'] = { count };
    const box = this.clipEnabled.checked ? this.clipBox() : null;
    if (box) (seeds as { box?: unknown }).box = box;
    const how = this.tracerSeeding.value;
    if (how.startsWith('plane')) {
      // A plane across the clip box (else the grid's box) at the slider's fraction of its axis.
      const axis = 'xyz'.indexOf(how.slice(-1));
      const b = box ?? this.app.gridBox();
      if (b) {
        const origin: [number, number, number] = [0, 1, 2].map((a) => (b.min[a] + b.max[a]) / 2) as [number, number, number];
        origin[axis] = b.min[axis] + Number(this.tracerPlaneAt.value) * (b.max[axis] - b.min[axis]);
        const normal: [number, number, number] = [0, 0, 0];
        normal[axis] = 1;
        (seeds as { plane?: unknown }).plane = { origin, normal };
      }
    } else if (how === 'largest speed') {
      (seeds as { largest?: string }).largest = 'speed';
    }
    // Time-varying fields: the tracers start at the time step shown.
    const time = this.object?.time_steps && this.object.time_steps > 1 ? Number(this.time.value) : undefined;
    this.tracerStatus.textContent = `tracing ${count} tracers, ${steps} steps ...`;
    if (!this.app.trace({ vector: this.tracerVector.value, seeds, steps, ...(time ? { time } : {}) })) this.tracerStatus.textContent = 'not sent (see the errors)';
  }

  /** What the last tracers did (the App calls this when their tracks are drawn). */
  onTracks(t: { tracers: number; points: number; ends: Record<string, number | undefined> | null }): void {
    this.particlesPanel.setsChanged();
    const ends = t.ends ? Object.entries(t.ends).filter(([, n]) => n).map(([k, n]) => `${n} ${k.replace('_', ' ')}`).join(', ') : '';
    this.tracerStatus.textContent = `${t.tracers} tracks, ${t.points} points${ends ? ` (ended: ${ends})` : ''}`;
  }

  /** Shows the result bins in `bins` (the server's value_regions; null there means all). */
  private setRegions(bins: Set<number>): void {
    this.shownRegions = bins;
    this.paintRegions();
    this.request({ value_regions: bins.size === kCastingBins ? null : [...bins].sort((a, b) => a - b) });
  }

  /** Each toggle in its bin's colour over the window, pressed when shown. */
  private paintRegions(): void {
    const map = this.colormap.value as Colormap;
    const [lo, hi] = this.tf.window;
    for (const [b, button] of this.regionButtons.entries()) {
      const on = this.shownRegions.has(b);
      const [r, g, bl] = mapColor(map, (b + 0.5) / kCastingBins);
      button.style.background = `rgb(${Math.round(255 * r)}, ${Math.round(255 * g)}, ${Math.round(255 * bl)})`;
      button.setAttribute('aria-pressed', String(on));
      const a = lo + ((hi - lo) * b) / kCastingBins, z = lo + ((hi - lo) * (b + 1)) / kCastingBins;
      button.title = `bin ${b}: ${formatNumber(a)} .. ${formatNumber(z)} ${on ? '(shown)' : '(hidden)'}`;
      button.setAttribute('aria-label', button.title);
    }
  }

  private sendTransferFunction(points: OpacityPoint[]): void {
    this.tfSent = true;
    this.app.tfOpacity = points.map((p) => ({ ...p }));
    this.request({ transfer_function: { points: transferFunctionPoints(this.colormap.value as Colormap, points) } });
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
    this.about.textContent = aboutLine(w.server, w.protocol);
    this.scene.replaceChildren(...w.scenes.map((s) => el('option', { value: s }, s)));
    const current = this.colormap.value;
    this.colormap.replaceChildren(...colormapNames().map((n) => el('option', { value: n }, n)));
    this.colormap.value = colormapNames().includes(current) ? current : kDefaultColormap;
    this.particlesPanel.setColormapNames(colormapNames());
  }

  private setObjectRange(r: [number, number]): void {
    this.objectRange = r;
    const [lo, hi] = r;
    this.iso.min = String(lo);
    this.iso.max = String(hi);
    this.iso.step = String(niceLength(Math.max((hi - lo) / 500, 1e-12)));
    this.tf.setRange(r);
  }

  onOpened(o: OpenedMsg, sceneName?: string): void {
    this.particlesPanel.onOpened(o);
    const bg = this.app.background;
    this.backgroundColor.value = '#' + [0, 1, 2].map((c) => Math.round(bg[c] * 255).toString(16).padStart(2, '0')).join('');
    this.objectSelect.replaceChildren(...o.objects.map((x, i) => el('option', { value: String(i) }, `${i}: ${x.data.split('/').pop()} (${x.kind})`)));
    this.objectSelect.value = String(this.app.objectIndex);
    this.objectSelect.parentElement!.hidden = o.objects.length < 2;
    if (sceneName) this.scene.value = sceneName;
    if (o.screen_interpolation !== undefined) this.setScreenInterpolation(o.screen_interpolation);
    const obj = o.objects[this.app.objectIndex];
    this.object = obj;
    this.summary = null;
    this.setObjectRange(obj?.range ?? [0, 1]);
    // The scene's colour map and window, when it sets them (the server reports them).
    if (obj?.colormap) {
      // A scene's own map shows as "custom" until another is chosen.
      if (![...this.colormap.options].some((o) => o.value === obj.colormap)) this.colormap.append(el('option', { value: obj.colormap }, obj.colormap));
      this.colormap.value = obj.colormap;
    }
    this.tf.set(obj?.window ?? this.objectRange, this.displayMap());
    this.tfSent = false;
    this.clipEnabled.checked = false;
    for (let a = 0; a < 3; ++a) { this.clip[2 * a].value = '0'; this.clip[2 * a + 1].value = '1'; }
    this.mode.replaceChildren(...modesFor(obj?.kind).map((m) => el('option', { value: m }, m)));
    this.selectedLabels = new Set(obj?.labels ?? []);
    this.builtLabels = null;
    this.labels.replaceChildren();
    this.regionsInput.value = obj?.labels?.join(', ') ?? '';
    this.meshEdges.checked = false;
    this.meshClip.checked = false;
    this.isoLines.value = '0';
    const casting = obj?.casting;
    this.moldOpacity.value = String(casting?.mold_opacity ?? 0.25);
    this.moldOpacityValue.textContent = this.moldOpacity.value;
    this.metalIso.value = casting ? String(casting.metal_iso) : '';
    this.shownRegions = new Set(casting?.value_regions ?? this.regionButtons.map((_, b) => b));
    this.colorInterpolation.value = obj?.color_interpolation ?? 'linear';
    this.nearCut.value = '0';
    this.nearCutValue.textContent = '0';
    const steps = obj?.time_steps ?? 1;
    this.timeSection.hidden = steps < 2;
    this.time.max = String(Math.max(0, steps - 1));
    this.time.value = '0';
    this.timeValue.textContent = '0';
    this.playButton.textContent = 'play';
    const what = obj?.kind === 'tetmesh' ? `tet mesh, ${obj.tets ?? '?'} tets`
      : obj?.kind === 'surface' ? `surface, ${obj.triangles ?? '?'} triangles`
        : `${obj?.kind ?? ''} ${obj?.dims?.join('x') ?? ''} ${obj?.type ?? ''}`;
    this.setStatus(`scene open: ${obj?.data ?? ''} (${what})`);
    this.updateRows();
  }

  /** The time step of the frame shown (while playing, the slider follows). */
  onTime(steps: number[]): void {
    const t = steps[this.app.objectIndex];
    if (t === undefined) return;
    this.time.value = String(t);
    this.timeValue.textContent = String(t);
  }

  onPlaying(m: PlayingMsg): void {
    if (m.object !== this.app.objectIndex) return;
    this.playButton.textContent = m.playing ? 'pause' : 'play';
    const steps: number[] = [];
    steps[m.object] = m.step;
    this.onTime(steps);
    if (!m.playing) this.setStatus(`stopped at time step ${m.step} of ${m.steps}`);
    if (m.playing && m.data_bytes_per_step !== undefined) {
      this.setStatus(`playing ${m.steps} steps at ${m.rate} / s (per step: data ${formatBytesShort(m.data_bytes_per_step)}, trees ${formatBytesShort(m.accel_bytes_per_step ?? 0)})`);
    }
  }

  onParams(p: ObjectParams): void {
    if (p.mode) {
      if (![...this.mode.options].some((o) => o.value === p.mode)) this.mode.append(el('option', { value: p.mode }, p.mode));
      this.mode.value = p.mode;
    }
    if (p.iso !== undefined) {
      this.iso.value = String(p.iso);
      this.isoValue.textContent = formatNumber(p.iso);
    }
    if (p.mip_levels !== undefined) this.mipLevels.value = String(p.mip_levels);
    if (p.shadows !== undefined) this.shadows.checked = p.shadows;
    if (p.mesh_edges !== undefined) this.meshEdges.checked = p.mesh_edges;
    if (p.mesh_clip !== undefined) this.meshClip.checked = p.mesh_clip;
    if (p.iso_lines !== undefined) this.isoLines.value = String(p.iso_lines);
    if (p.colormap) this.colormap.value = p.colormap;
    // A link's transfer function (the App sent it): the editor shows its opacity points.
    if (this.app.tfOpacity && p.transfer_function && !this.tfSent) {
      this.tf.setOpacity(this.app.tfOpacity.map((q) => ({ ...q })));
      this.tfSent = true;
    }
    this.tf.set(p.window ?? this.objectRange, this.displayMap());
    if (p.labels) {
      this.selectedLabels = new Set(p.labels);
      if (this.object?.kind === 'tetmesh') this.regionsInput.value = p.labels.join(', ');
    }
    for (const box of this.labels.querySelectorAll<HTMLInputElement>('input[type=checkbox]')) box.checked = this.selectedLabels.has(Number(box.value));
    this.updateRows();
  }

  onSummary(s: SummaryMsg): void {
    this.summary = s;
    // Vector fields: NAME[0], NAME[1], NAME[2] among a grid's fields (how VTK vector arrays load).
    const names = new Set(s.fields ?? []);
    const vectors = [...names].filter((f) => f.endsWith('[0]')).map((f) => f.slice(0, -3))
      .filter((v) => names.has(`${v}[1]`) && names.has(`${v}[2]`));
    this.tracerVector.replaceChildren(...vectors.map((v) => el('option', { value: v }, v)));
    this.tracerSection.hidden = (this.object?.kind !== 'grid' && this.object?.kind !== 'tetmesh') || vectors.length === 0;
    // Tet meshes report no range in `opened`: the summary's is the field's.
    if (!this.object?.range && s.range[1] >= s.range[0]) {
      this.setObjectRange([s.range[0], s.range[1]]);
      if (!this.app.params.window) this.tf.set(this.objectRange, this.displayMap());
      if (this.app.params.iso !== undefined) this.iso.value = String(this.app.params.iso);
    }
    this.tf.setHistogram(s.histogram.counts, s.histogram.lo, s.histogram.hi);
    this.builtLabels = null;
    this.labels.replaceChildren();
    const kind = labelKind(this.object, s, this.app.params);
    // A label map whose scene selection the server does not report: all but 0 checked.
    this.labelsHint.textContent = '';
    if (kind === 'labels' && this.selectedLabels.size === 0) {
      for (const v of s.labels ?? []) if (v !== 0) this.selectedLabels.add(v);
      this.labelsHint.textContent = 'the server does not report the scene\'s selection: all are checked until you change one';
    }
    this.labelsBox.open = kind === 'labels';
    this.updateRows();
    if (this.labelsBox.open) this.buildLabelBoxes();
  }

  /** The label checkboxes, built when first shown (an integer field may have 1024 values). */
  private buildLabelBoxes(): void {
    const values = this.summary?.labels ?? [];
    if (this.builtLabels === values) return;
    this.builtLabels = values;
    const boxes = values.map((v) => {
      const c = el('input', { type: 'checkbox', value: String(v), id: `label-${v}` });
      c.checked = this.selectedLabels.has(v);
      c.addEventListener('change', () => {
        this.labelsHint.textContent = '';
        if (c.checked) this.selectedLabels.add(v); else this.selectedLabels.delete(v);
        if (this.selectedLabels.size > 0) this.request({ labels: [...this.selectedLabels].sort((a, b) => a - b) });
      });
      // The label table's name (mricron atlases) as the tooltip, and its colour as a swatch.
      const name = this.object?.label_names?.[String(v)];
      const hex = this.object?.label_colors;
      const k = ((v % 256) + 256) % 256;
      const swatch = hex && hex.length === 256 * 6 ? el('span', { class: 'label-swatch', style: `background:#${hex.slice(k * 6, k * 6 + 6)}` }) : null;
      return el('label', { class: 'label-toggle', for: c.id, ...(name ? { title: `${v} ${name}` } : {}) }, c, ...(swatch ? [swatch] : []), name ? `${v} ${name}` : String(v));
    });
    const all = el('button', { type: 'button', id: 'labels-all' }, 'all');
    all.addEventListener('click', () => {
      this.selectedLabels = new Set(values.filter((v) => v !== 0));
      if (this.selectedLabels.size === 0) return;
      for (const box of this.labels.querySelectorAll<HTMLInputElement>('input[type=checkbox]')) box.checked = this.selectedLabels.has(Number(box.value));
      this.request({ labels: [...this.selectedLabels].sort((a, b) => a - b) });
    });
    this.labels.replaceChildren(...boxes, all);
  }

  /** Shows the rows the object and its mode use, hides the others. */
  private updateRows(): void {
    const obj = this.object;
    const mode = (this.app.params.mode ?? obj?.mode ?? 'iso') as RenderMode;
    const tet = obj?.kind === 'tetmesh';
    const show = (id: string, on: boolean) => { const e = document.getElementById(id) ?? this.findRow(id); if (e) e.hidden = !on; };
    show('iso-row', kIsoModes.includes(mode));
    show('mip-levels-row', !tet && mode === 'mip');
    show('shadows-row', mode === 'iso' || mode === 'semi-iso-above' || mode === 'semi-iso-below' || mode === 'opaque');
    this.tetSection.hidden = !tet;
    this.castingSection.hidden = mode !== 'casting';
    show('color-interpolation-row', obj?.color_data !== undefined);
    const kind = labelKind(obj, this.summary, this.app.params);
    this.labelsBox.hidden = kind === 'none';
    this.labels.hidden = kind === 'regions';
    if (kind === 'regions') {
      const regions = this.summary?.regions;
      this.labelsHint.textContent = regions === undefined
        ? 'this mesh has no "region" cell field'
        : `the mesh's regions: ${regions.join(', ')} (empty: all)`;
    }
    show('regions-row', kind === 'regions');
    const n = this.summary?.labels?.length ?? 0;
    this.labelsSummary.textContent = kind === 'labels' ? `labels (${n})`
      : kind === 'maybe' ? `label toggles (the field has ${n} integer values: for label maps)`
      : 'regions (tet mesh)';
    const volume = mode === 'volume';
    this.tf.setOpacityEditing(volume);
    const coloring = valueColoring(mode, obj?.kind, this.app.params.color_field, obj?.range !== undefined);
    this.tfHeading.textContent = volume ? 'Transfer function' : coloring === 'colormap' ? 'Colour map and window'
      : coloring === 'grey' ? 'Window (grey levels)' : 'Histogram';
    show('colormap-row', coloring === 'colormap');
    this.tf.set(this.tf.window, this.displayMap());
    if (mode === 'casting') this.paintRegions();
  }

  /** The map the pixels show: the chosen one where values are coloured, else grey. */
  private displayMap(): Colormap {
    const mode = (this.app.params.mode ?? this.object?.mode ?? 'iso') as RenderMode;
    return valueColoring(mode, this.object?.kind, this.app.params.color_field, this.object?.range !== undefined) === 'colormap' ? this.colormap.value as Colormap : 'grayscale';
  }

  private findRow(id: string): HTMLElement | null {
    return this.labelsBox.querySelector<HTMLElement>(`#${id}`);
  }

  onStream(s: StreamSettings): void {
    if (s.color) this.colorEncoding.value = s.color;
    if (s.jpeg_quality !== undefined) this.jpegQuality.value = String(s.jpeg_quality);
    if (s.depth) this.depthEncoding.value = s.depth;
    if (s.depth_compression) this.depthCompression.value = s.depth_compression;
    if (s.progressive !== undefined) this.progressive.checked = s.progressive;
    if (s.screen_interpolation !== undefined) this.setScreenInterpolation(s.screen_interpolation);
    if (s.target_fps !== undefined) {
      const v = String(s.target_fps);
      if (!kTargetFps.includes(v)) this.targetFps.append(el('option', { value: v }, v));
      this.targetFps.value = v;
    }
  }

  private setScreenInterpolation(t: number): void {
    const v = String(t);
    if (!kScreenInterpolation.includes(v)) this.screenInterpolation.append(el('option', { value: v }, v));
    this.screenInterpolation.value = v;
  }

  /**
   * Load and build progress. The box appears only for work that takes longer than
   * kProgressDelayMs (a mode change that builds nothing sends 0 % and 100 % at once).
   */
  onProgress(stage: string, fraction: number, message?: string): void {
    clearTimeout(this.progressTimer);
    const done = stage === 'done' || fraction >= 1;
    if (done) {
      clearTimeout(this.progressShowTimer);
      this.progressShowTimer = undefined;
    }
    if (stage === 'done') {
      this.progressBox.hidden = true;
      return;
    }
    this.progressBar.value = fraction;
    const what = stage === 'build' ? 'building trees' : stage === 'bricks' ? 'refining' : 'loading';
    this.progressText.textContent = `${what} ${Math.round(fraction * 100)} %${message ? `: ${message}` : ''}`;
    // The last progress message of a stage has fraction 1; opened / the next frame follow.
    if (done) {
      if (!this.progressBox.hidden) this.progressTimer = setTimeout(() => { this.progressBox.hidden = true; }, 400);
    } else if (this.progressBox.hidden && this.progressShowTimer === undefined) {
      this.progressShowTimer = setTimeout(() => {
        this.progressShowTimer = undefined;
        this.progressBox.hidden = false;
      }, kProgressDelayMs);
    }
  }

  onError(text: string): void {
    const item = el('li', {}, text, el('button', { type: 'button', 'aria-label': 'dismiss' }, '×'));
    item.querySelector('button')!.addEventListener('click', () => item.remove());
    this.errorList.prepend(item);
    while (this.errorList.children.length > 5) this.errorList.lastElementChild!.remove();
    setTimeout(() => item.remove(), 15000);
  }

  private updateStats(): void {
    const s = this.app.stats();
    const shown = this.app.layer.shown?.msg;
    this.statsBox.textContent = [
      `${s.fps} draws/s   frame ${shown ? `${shown.frame} seq ${shown.seq} ${shown.quality}` : '-'}`,
      // What the server's time budget chose, and the error it estimates against full quality.
      shown && shown.quality !== 'full'
        ? `scale ${shown.scale}${shown.chosen?.pyramid_level ? ` level ${shown.chosen.pyramid_level}` : ''}` +
          (shown.estimated_error !== undefined ? `   est. error ${(100 * shown.estimated_error).toFixed(1)} %` : '')
        : '',
      `latency ${s.latencyMs.toFixed(0)} ms   server render ${s.renderMs.toFixed(1)} ms`,
      `${(s.bytesPerSecond / 1024).toFixed(0)} KiB/s   frames ${s.framesDisplayed}/${s.framesReceived} shown`,
      `decode ${s.decodeMs.toFixed(1)} (worker ${s.workerDecodeMs.toFixed(1)}) upload ${s.uploadMs.toFixed(1)} merge ${s.mergeMs.toFixed(2)} ms`,
      s.particles ? `particles ${s.particles} (step ${s.particleStepMs.toFixed(1)} ms)` : '',
    ].filter(Boolean).join('\n');
  }
}
