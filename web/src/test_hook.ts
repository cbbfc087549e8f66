// window.raystream: a small surface for the end-to-end tests, the benchmarks and the
// browser console. It changes the page only as the controls do (the App's view settings,
// setParams, setStream, a few named App methods), and keeps the probes that only tests
// read: pixel probes, counters of pictures drawn and bounds sent, the last picture's
// camera, the errors reported, kept pictures.
import type { App } from './app';
import type { Probe } from './ui/probe';
import { mapColor } from './render/colormaps';
import { recordOrbit, savePicture } from './ui/capture';
import type { SliceViews } from './ui/slice_views';
import type { KeyHelp } from './ui/help';
import type { ObjectParams, StreamSettings, TraceRequest } from './protocol/messages';
import { texelOfPixel, type ShownFrame } from './render/server_layer';
import { fromArray, multiply, type Vec3 } from './math/mat4';
import { ViewCamera } from './math/view_camera';
import { comparePictures, countObjectPixels, kObjectLevel } from './render/picture_stats';

interface Picture { rgba: Uint8Array; width: number; height: number }

/** A pixel of the picture: the server's texel under it, the local geometry alone, the canvas. */
export interface ProbeResult {
  x: number;
  y: number;
  server: { rgba: number[]; depth: number } | null;
  local: { rgba: number[]; depth: number };
  final: number[];
  frame: number | null;
}

/** The overlay switches setOverlay takes (the view settings of the same names). */
const kOverlaySwitches = ['showBox', 'showAxes', 'showColorBar', 'showScaleBar'] as const;
type OverlaySwitch = typeof kOverlaySwitches[number];

const kMaxErrors = 50;

function frameInfo(f: ShownFrame | null) {
  if (!f) return null;
  const m = f.msg;
  return {
    frame: m.frame, seq: m.seq, quality: m.quality, scale: m.scale, width: m.width, height: m.height, tiles: m.tiles,
    tiles_total: m.tiles_total, render_ms: m.render_ms, rays: m.rays ?? 0, interpolated: m.interpolated ?? 0, depth_bound: m.depth_bound ?? false, modelview: m.modelview, projection: m.projection, jpeg: f.jpeg,
    time: m.time ?? [], viewport: m.viewport ?? null, estimated_error: m.estimated_error ?? null, chosen: m.chosen ?? null,
    bricks: m.bricks ?? null,
  };
}

/** What the App dispatches, counted from the hook's installation on (before the page connects). */
class Probes {
  /** Pictures drawn by the frame loop (not counting probes and snapshots). */
  draws = 0;
  lastDrawKind = 'none';
  lastDrawnView: ViewCamera | null = null;
  boundsSent = 0;
  boundBytes = 0;
  /** The last bound the client computed: linear depth, rows from the top. */
  lastBoundDepth: Float32Array | null = null;
  readonly errors: string[] = [];

  constructor(app: App) {
    app.drawn.subscribe((d) => {
      if (d.byFrameLoop) this.draws++;
      this.lastDrawKind = d.kind;
      this.lastDrawnView = d.view;
    });
    app.boundEvents.subscribe((b) => {
      if (b.bytes === undefined) {
        this.lastBoundDepth = b.depth;
      } else {
        this.boundsSent++;
        this.boundBytes += b.bytes;
      }
    });
    app.errorReported.subscribe((text) => {
      this.errors.push(text);
      if (this.errors.length > kMaxErrors) this.errors.shift();
    });
  }
}

function probeMany(app: App, points: [number, number][]): ProbeResult[] {
  const shown = app.layer.shown;
  const locals = app.localGeometryAt(points);
  const servers = points.map(([x, y]) => (shown ? app.layer.readTexel(...texelOfPixel(shown.msg, x, y)) : null));
  app.draw();
  const gl = app.gl;
  return points.map(([x, y], i) => {
    const px = new Uint8Array(4);
    gl.readPixels(x, app.canvas.height - 1 - y, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const local = locals?.[i] ?? { rgba: [0, 0, 0, 0], depth: Infinity };
    return { x, y, server: servers[i], local, final: Array.from(px), frame: shown?.msg.frame ?? null };
  });
}

/** The shown server frame in numbers: hit pixels, their mean depth and colour. */
function serverFrameSummary(app: App): { hits: number; opaque: number; minDepth: number; meanDepth: number; meanColor: number[]; width: number; height: number } | null {
  if (!app.layer.shown) return null;
  const { rgba, depth, width, height } = app.layer.readAll();
  let hits = 0, opaque = 0, sumDepth = 0, minDepth = Infinity;
  const sumColor = [0, 0, 0, 0];
  for (let i = 0; i < width * height; ++i) {
    if (!(depth[i] < Infinity)) continue;
    hits++;
    if (rgba[4 * i + 3] === 255) opaque++;
    minDepth = Math.min(minDepth, depth[i]);
    sumDepth += depth[i];
    for (let c = 0; c < 4; ++c) sumColor[c] += rgba[4 * i + c];
  }
  return { hits, opaque, minDepth, meanDepth: hits ? sumDepth / hits : 0, meanColor: sumColor.map((v) => (hits ? v / hits : 0)), width, height };
}

export function installTestHook(app: App, probe?: Probe, keyHelp?: KeyHelp, sliceViews?: SliceViews): void {
  const probes = new Probes(app);
  const settings = app.settings;
  /** Pictures read back from the canvas, by name, rows from the top. */
  const pictures = new Map<string, Picture>();
  const background = () => app.background.map((v) => Math.round(v * 255));
  const picture = (name: string) => {
    const p = pictures.get(name);
    if (!p) throw new Error(`no picture named ${name}`);
    return p;
  };
  const hook = {
    app,
    settings,
    get state() {
      return {
        connected: app.connected,
        opened: !!app.opened,
        scene: app.opened ? app.opened.objects.map((o) => o.data) : null,
        bounds: app.bounds(),
        background: app.background,
        objects: app.opened?.objects ?? null,
        params: app.params,
        stream: app.stream,
        seq: app.seq,
        summary: app.summary ? { range: app.summary.range, labels: app.summary.labels ?? null, hasPreview: !!app.summary.preview } : null,
        summarySupported: app.summarySupported,
        semiTransparent: app.isSemiTransparent(),
        bound: { enabled: settings.depthBound.value, ...app.depthBoundState, sent: probes.boundsSent, bytes: probes.boundBytes },
        particles: app.particles.count,
        particlesReady: app.particles.ready,
        lastDrawKind: probes.lastDrawKind,
        errors: [...probes.errors],
        viewport: app.viewport(),
        decodeOn: app.decodeOn,
        tracks: app.tracksShown,
        pointSets: app.pointSets.state,
        particlesInfo: [...app.particlesInfo.values()],
      };
    },
    get stats() { return app.stats(); },
    get lastFrame() { return frameInfo(app.layer.shown); },
    get records() { return app.frameRecords; },
    /** Pictures drawn by the frame loop since the page started. */
    get draws() { return probes.draws; },
    get bytesReceived() { return app.bytesReceived; },
    setParam(key: string, value: unknown): Promise<void> {
      const p = { [key]: value } as ObjectParams;
      return app.setParams(p);
    },
    setParams(p: ObjectParams): Promise<void> { return app.setParams(p); },
    setStream(s: StreamSettings) { app.setStream(s); },
    orbit(dx: number, dy: number) { app.orbit(dx, dy); },
    resetView() { app.resetView(); },
    pan(dx: number, dy: number) { app.pan(dx, dy); },
    zoom(f: number) { app.zoom(f); },
    setParticles(n: number) { settings.particleCount.set(n); },
    setAnimate(on: boolean) { settings.animateParticles.set(on); },
    setBound(on: boolean) { settings.depthBound.set(on); },
    /** Shareable state (issue 20): the link to this view, the view it holds, whether the key list shows. */
    shareLink() { return app.shareLink(); },
    viewState() { return app.viewState(); },
    get keysShown() { return keyHelp?.shown ?? false; },
    /** Pick and probe (issue 20): what the server's reference sees at a view pixel (x, y from the top left, centres at +0.5). */
    pick(x: number, y: number) { return app.pick(x, y); },
    /** The probe box at canvas CSS pixel (x, y), as when the pointer rests there; resolves the answer. */
    probeAt(x: number, y: number) { return probe?.probeAt(x, y) ?? Promise.resolve(null); },
    probeText() { return document.getElementById('probe-text')?.textContent ?? ''; },
    measureAt(x: number, y: number) { return probe?.measureAt(x, y) ?? Promise.resolve(); },
    setMeasuring(on: boolean) { probe?.setMeasuring(on); },
    /** Pictures and movies (issue 20): the PNG at scale x the view, decoded (size, RGBA bytes as base64). */
    async savePicture(scale = 1) {
      const blob = await savePicture(app, scale);
      const bmp = await createImageBitmap(blob);
      const c = document.createElement('canvas');
      c.width = bmp.width;
      c.height = bmp.height;
      const ctx = c.getContext('2d')!;
      ctx.drawImage(bmp, 0, 0);
      const data = ctx.getImageData(0, 0, c.width, c.height).data;
      let bin = '';
      for (let i = 0; i < data.length; i += 0x8000) bin += String.fromCharCode(...data.subarray(i, i + 0x8000));
      return { width: c.width, height: c.height, bytes: blob.size, png: new Uint8Array(await blob.slice(0, 8).arrayBuffer()).join(','), rgba: btoa(bin) };
    },
    /** Records an orbit movie and reads it back in a <video>: its duration and first frame against the captured one. */
    async recordOrbit(frames = 8, fps = 8) {
      const r = await recordOrbit(app, frames, fps);
      const head = Array.from(new Uint8Array(await r.blob.slice(0, 4).arrayBuffer()));
      const video = document.createElement('video');
      video.muted = true;
      video.src = URL.createObjectURL(r.blob);
      await new Promise<void>((res, rej) => { video.onloadedmetadata = () => res(); video.onerror = () => rej(new Error('the movie does not load')); });
      // MediaRecorder's WebM has no duration in its header: seeking to the end finds it.
      if (!Number.isFinite(video.duration)) {
        video.currentTime = 1e9;
        await new Promise<void>((res) => { video.ondurationchange = () => { if (Number.isFinite(video.duration)) res(); }; setTimeout(res, 5000); });
      }
      const duration = video.duration;
      video.currentTime = 0;
      await new Promise<void>((res) => { video.onseeked = () => res(); setTimeout(res, 5000); });
      const c = document.createElement('canvas');
      c.width = r.first.width;
      c.height = r.first.height;
      const ctx = c.getContext('2d')!;
      ctx.drawImage(video, 0, 0, c.width, c.height);
      const a = ctx.getImageData(0, 0, c.width, c.height).data;
      const b = r.first.getContext('2d')!.getImageData(0, 0, c.width, c.height).data;
      let diff = 0, lit = 0;
      for (let i = 0; i < a.length; i += 4) {
        for (let k = 0; k < 3; k++) diff += Math.abs(a[i + k] - b[i + k]);
        lit += b[i] + b[i + 1] + b[i + 2] > 60 ? 1 : 0;
      }
      URL.revokeObjectURL(video.src);
      return { bytes: r.blob.size, mimeType: r.mimeType, head, duration, width: video.videoWidth, height: video.videoHeight,
        meanAbsDiff: diff / (a.length / 4 * 3), litFraction: lit / (a.length / 4) };
    },
    /** The page's colour of x in [0, 1] of a colour map (the server's samples, welcome.colormaps). */
    colormapColor(name: string, x: number) { return mapColor(name, x); },
    /** Slices (issue 20): the 2D views' last answers and counters, the shared slice state. */
    sliceViews() { return { ...(sliceViews?.state() ?? { views: [], sent3d: 0 }), position: app.slices.position, shown: app.slices.shown, on: app.slices.views, oblique: app.slices.oblique }; },
    /** One 2D view's image pixel (i, j) from the top left as drawn (RGBA) and its value. */
    slicePixel(axis: 'x' | 'y' | 'z', i: number, j: number) {
      const c = document.getElementById(`slice-view-${axis}`) as HTMLCanvasElement | null;
      const px = c?.getContext('2d')?.getImageData(i, j, 1, 1).data;
      const v = sliceViews?.views.find((w) => w.axis === axis)?.image;
      return { rgba: px ? Array.from(px) : null, value: v?.values ? v.values[j * v.width + i] : null, width: v?.width ?? 0 };
    },
    get measure() { return { points: app.measure.map((p) => [...p]), distance: app.measureDistance }; },
    /** Point sets (issue 25): the continuous time in steps, playback, colour, size. */
    setParticleTime(t: number) { app.pointSets.setTime(t); },
    playParticles(on: boolean, rate?: number) { app.pointSets.playing = on; if (rate) app.pointSets.rate = rate; },
    setParticleColorBy(set: number, colorBy: string) { app.pointSets.setColorBy(set, colorBy); },
    setParticleRadiusScale(set: number, k: number) { app.pointSets.setRadiusScale(set, k); },
    /** The user's cap on particles drawn (Infinity: all). */
    setParticleLod(n: number) { app.pointSets.setMaxDrawn(n); },
    /** World positions of a set's particles at the current time (x y z flat; NaN hidden), as drawn. */
    particlePositions(set = 0, n?: number) { return app.pointSets.positions(set, n); },
    particleValues(set = 0, n?: number) { return app.pointSets.values(set, n); },
    particleColor(set: number, value: number) { return app.pointSets.colorOf(set, value); },
    /** Tracers (issue 25): sends `trace`; the tracks show when they arrive (state.tracks). */
    trace(r: TraceRequest) { return app.trace(r); },
    /** The drawn tracks' points (world, x y z flat), or null. */
    trackPositions() { const p = app.trackPositions; return p ? Array.from(p) : null; },
    /** Where each drawn track starts in trackPositions (points; tracers + 1 entries). */
    trackOffsets() { const o = app.trackOffsets; return o ? Array.from(o) : null; },
    setTrails(on: boolean) { settings.showTrails.set(on); },
    setOverlay(o: Partial<Record<OverlaySwitch, boolean>>) {
      const unknown = Object.keys(o).filter((k) => !(kOverlaySwitches as readonly string[]).includes(k));
      if (unknown.length) throw new Error(`setOverlay: ${unknown.join(', ')} unknown (allowed: ${kOverlaySwitches.join(', ')})`);
      for (const k of kOverlaySwitches) if (o[k] !== undefined) settings[k].set(o[k]);
    },
    probe(x: number, y: number) { return probeMany(app, [[x, y]])[0]; },
    probeMany(points: [number, number][]) { return probeMany(app, points); },
    sendUniformBound(linear: number) { return app.sendUniformBound(linear); },
    boundAt(x: number, y: number) { const d = probes.lastBoundDepth; const w = app.viewport()[0]; return d ? d[y * w + x] : null; },
    serverFrameSummary() { return serverFrameSummary(app); },
    /** Current camera: world -> [pixel x, pixel y (from the top), window depth]. */
    project(p: Vec3) { return app.currentView()?.project(p) ?? null; },
    linearDepth(p: Vec3) { return app.currentView()?.linearDepth(p) ?? null; },
    requestFrame(all = false) { app.requestFrame(all); },
    sendRaw(text: string) { app.sendRaw(text); },
    async waitForFrame(pred: string | null = null, timeoutMs = 30000) {
      // pred: a JS expression over `f` (frame info), e.g. "f.seq > 3 && f.quality === 'full'"
      const test = pred ? (new Function('f', `return (${pred});`) as (f: unknown) => boolean) : () => true;
      const shown = await app.waitForFrame((s) => test(frameInfo(s)), timeoutMs);
      return frameInfo(shown);
    },
    /** Milliseconds per app.draw() over n draws, GPU work included (a 1-pixel read syncs). */
    timeDraws(n = 20, step = false) {
      const gl = app.gl;
      const px = new Uint8Array(4);
      app.draw();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const t0 = performance.now();
      for (let i = 0; i < n; ++i) {
        if (step) app.particles.step(1 / 60);
        app.draw();
      }
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      return (performance.now() - t0) / n;
    },
    /** Milliseconds per particle step over n steps (a 1-pixel read syncs). */
    timeSteps(n = 10) {
      const gl = app.gl;
      const px = new Uint8Array(4);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const t0 = performance.now();
      for (let i = 0; i < n; ++i) app.particles.step(1 / 60);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      return (performance.now() - t0) / n;
    },
    /** Keep copies of each complete frame's tile messages (for benchDecode). */
    keepTiles(on = true) { app.keepTiles(on); },
    /**
     * Replays the last kept frame's tiles through the decoder on the main thread (the
     * code the session worker runs), median of `runs`, in ms: the whole decode, and its
     * parts (depth with fflate, with DecompressionStream; the images).
     */
    async benchDecode(runs = 5) {
      const tiles = app.pipeline.lastFrameTiles;
      const med = (v: number[]) => [...v].sort((a, b) => a - b)[Math.floor((v.length - 1) / 2)];
      const full: number[] = [], depthStream: number[] = [], depthSync: number[] = [], color: number[] = [];
      const { parseTileHeader, decodeDepth, decodeColor, inflateWithStreams } = await import('./protocol/tile');
      const { unzlibSync } = await import('fflate');
      const { browserCodecs, MainThreadDecoder } = await import('./render/tile_decoder');
      const onMain = new MainThreadDecoder();
      for (let r = 0; r < runs; ++r) {
        let t = performance.now();
        const decoded = await Promise.all(tiles.map((d) => onMain.decode(d.slice(0))));
        full.push(performance.now() - t);
        for (const d of decoded) if (typeof ImageBitmap !== 'undefined' && d.color instanceof ImageBitmap) d.color.close();
        t = performance.now();
        await Promise.all(tiles.map((d) => { const b = new Uint8Array(d); return decodeDepth(b, parseTileHeader(b), inflateWithStreams); }));
        depthStream.push(performance.now() - t);
        t = performance.now();
        await Promise.all(tiles.map((d) => { const b = new Uint8Array(d); return decodeDepth(b, parseTileHeader(b), async (x) => unzlibSync(x)); }));
        depthSync.push(performance.now() - t);
        t = performance.now();
        const imgs = await Promise.all(tiles.map((d) => { const b = new Uint8Array(d); return decodeColor(b, parseTileHeader(b), browserCodecs); }));
        color.push(performance.now() - t);
        for (const c of imgs) if (c?.kind === 'image') c.image.close();
      }
      return { tiles: tiles.length, full: med(full), depthStream: med(depthStream), depthSync: med(depthSync), color: med(color) };
    },
    /**
     * The passes alone, synchronously (a 1-pixel read waits for the GPU), median over
     * `rounds` of `n` passes each, in ms: the exact merge of the shown frame (its own
     * camera), the reprojection of it to a camera turned by 0.05 rad, and a whole draw.
     */
    timePasses(rounds = 9, n = 10) {
      const gl = app.gl;
      const shown = app.layer.shown;
      if (!shown) return null;
      const px = new Uint8Array(4);
      const sync = () => gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const exact = shown.camera;
      const c = Math.cos(0.05), s = Math.sin(0.05);
      const turn = fromArray([c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0, 0, 0, 0, 1]);
      const moved = new ViewCamera(multiply(turn, exact.eyeFromWorld), exact.clipFromEye, exact.width, exact.height);
      const pass = (view: ViewCamera, exactCamera: boolean) => () => {
        gl.bindFramebuffer(gl.FRAMEBUFFER, null);
        gl.viewport(0, 0, view.width, view.height);
        gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
        app.layer.draw(view, { writeDepth: !app.isSemiTransparent(), exactCamera, bounds: app.bounds() ?? undefined });
      };
      // Rounds interleave the measurements, so a busy moment of the machine hits all alike.
      const kinds: Record<string, () => void> = { merge: pass(exact, true), reproject: pass(moved, false), draw: () => app.draw() };
      const times: Record<string, number[]> = { merge: [], reproject: [], draw: [] };
      for (const f of Object.values(kinds)) { f(); sync(); }
      for (let r = 0; r < rounds; ++r) {
        for (const [k, f] of Object.entries(kinds)) {
          const t0 = performance.now();
          for (let i = 0; i < n; ++i) f();
          sync();
          times[k].push((performance.now() - t0) / n);
        }
      }
      const summary = (v: number[]) => {
        v.sort((a, b) => a - b);
        return { median: v[Math.floor((v.length - 1) / 2)], min: v[0], max: v[v.length - 1] };
      };
      return { merge: summary(times.merge), reproject: summary(times.reproject), draw: summary(times.draw) };
    },
    readParticles(n: number) { return Array.from(app.particles.readStates(n)); },
    /**
     * Holds the shown server frame (on) or lets the frames queued meanwhile through (off):
     * while held, a camera change shows the reprojection of the held frame only.
     */
    hold(on: boolean) { app.pipeline.hold = on; },
    /** The reprojection's mesh resolution and its rubber-sheet pass (for comparisons). */
    setReprojection(o: { cells?: number; fill?: boolean }) {
      if (o.cells !== undefined) app.layer.reprojectCells = o.cells;
      if (o.fill !== undefined) app.layer.reprojectFill = o.fill;
    },
    /** Shows exactly this camera (e.g. one seen earlier) until the camera is moved. */
    pinCamera(modelview: number[], projection: number[]) { app.pinCamera(modelview, projection); },
    /** The camera of the last picture drawn. */
    get drawnView() {
      const v = probes.lastDrawnView;
      return v ? { modelview: Array.from(v.eyeFromWorld), projection: Array.from(v.clipFromEye) } : null;
    },
    /**
     * Draws the picture now, reads the canvas back (synchronously: tests only) and keeps
     * it as `name`; returns its object pixels (not background) and how it was drawn.
     * frameCamera: the shown server frame at its own camera (a coarse frame as the server
     * sent it, upsampled), whatever the current camera.
     */
    snapshot(name: string, level = kObjectLevel, opts: { frameCamera?: boolean } = {}) {
      app.draw(opts);
      const gl = app.gl;
      const w = app.canvas.width, h = app.canvas.height;
      const raw = new Uint8Array(w * h * 4);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, raw);
      const rgba = new Uint8Array(w * h * 4);
      for (let y = 0; y < h; ++y) rgba.set(raw.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
      pictures.set(name, { rgba, width: w, height: h });
      const v = probes.lastDrawnView;
      if (opts.frameCamera) app.draw(); // the canvas shows the current camera again
      return {
        objectPixels: countObjectPixels(rgba, w * h, background(), level), width: w, height: h, drawKind: probes.lastDrawKind,
        frame: frameInfo(app.layer.shown), triangles: app.layer.reprojectTriangles,
        view: v ? { modelview: Array.from(v.eyeFromWorld), projection: Array.from(v.clipFromEye) } : null,
      };
    },
    /** Two kept pictures compared over the pixels that are object in either (PSNR in dB). */
    comparePictures(a: string, b: string, level = kObjectLevel) {
      const pa = picture(a), pb = picture(b);
      if (pa.width !== pb.width || pa.height !== pb.height) throw new Error(`pictures ${a} and ${b} differ in size`);
      return comparePictures(pa.rgba, pb.rgba, pa.width * pa.height, background(), level);
    },
    /** A kept picture as a PNG data URL (screenshots of what a snapshot saw). */
    picturePng(name: string) {
      const p = picture(name);
      const c = document.createElement('canvas');
      c.width = p.width;
      c.height = p.height;
      const ctx = c.getContext('2d')!;
      ctx.putImageData(new ImageData(new Uint8ClampedArray(p.rgba), p.width, p.height), 0, 0);
      return c.toDataURL('image/png');
    },
    dropPicture(name: string) { pictures.delete(name); },
    dropPictures() { pictures.clear(); },
  };
  (window as unknown as { raystream: typeof hook }).raystream = hook;
}
