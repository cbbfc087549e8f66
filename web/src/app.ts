// The client: session state, the frame loop, and what the UI and the test hook call.
//
// Per displayed frame (requestAnimationFrame):
//  1. particles advance (transform feedback);
//  2. at most one set_camera goes out, only if the camera changed; semi-transparent modes
//     follow it with the RSDB depth bound of the local geometry (same seq) as soon as its
//     asynchronous read-back is done (pumpBound), never waiting for the GPU;
//  3. the oldest decoded server frame is uploaded and becomes the one shown (the session
//     worker holds the socket and decodes tiles as they arrive: frame_pipeline.ts);
//  4. the picture is drawn, if anything in it changed: opaque modes merge the server's
//     depth and then draw local geometry depth tested against it; semi-transparent modes
//     draw the local geometry and composite the server layer (cut at our bound) over it.
//     While the camera moved and the server's frame is not there yet, the last frame is
//     reprojected.
//
// State: what the viewer chooses about the page's own picture is in `settings`
// (observable; the App subscribes and redraws or rebuilds the local geometry); render
// parameters go to the server through one ParamsQueue (set_params); what the server
// confirmed (params, stream, playing) is read-only outside. What only tests read (draws,
// bounds sent, the last picture's camera) is dispatched as signals that the test hook counts.
import { Connection, WorkerConnection, type ConnectionEvents, type SessionConnection } from './protocol/connection';
import { decodeSlice, type SliceImage } from './protocol/slice';
import {
  describeError, helloMsg, kDefaultColormap, kSemiTransparentModes, setCameraMsg, setParamsMsg, valueColoring,
  type ErrorMsg, type FrameMsg, type ObjectParams, type OpenedMsg, type PlayingMsg, type ServerMsg, type StreamSettings,
  type SummaryMsg, type WelcomeMsg, type Colormap,
  type TraceRequest, type TracedMsg, type ParticlesMsg, type PickedMsg, type SliceMsg, type SlicePlaneMsg, type LightMsg,
} from './protocol/messages';
import { SliceState } from './state/slice_state';
import { transferFunctionPoints } from './render/transfer_function';
import { decodeTracks, type Tracks } from './protocol/tracks';
import type { ParticleStep } from './protocol/particles';
import { LineBatch } from './gl/lines';
import { PointSets } from './render/point_sets';
import { readViewState, writeViewState, type ViewState } from './state/url_state';
import { mapColor, setColormapColors, setServedColormaps } from './render/colormaps';
import { BoundCompression, BoundEncoding, encodeDepthBound } from './protocol/depth_bound';
import { deflateWithStreams } from './protocol/tile';
import { MainThreadDecoder } from './render/tile_decoder';
import { OrbitCamera, type Bounds, type OrbitState } from './math/orbit_camera';
import type { ViewCamera } from './math/view_camera';
import type { Vec3 } from './math/mat4';
import type { ProjectionKind } from './math/depth';
import { ServerLayer, type ShownFrame } from './render/server_layer';
import { FramePipeline, streamCodecs, type FrameTiming } from './render/frame_pipeline';
import { Overlays, type OverlayOptions } from './render/overlays';
import { ParticleSystem, decodeBase64 } from './render/particles';
import { LocalDepth } from './render/local_depth';
import { GpuTimer } from './gl/gpu_timer';
import { Signal, watchAll, type Subscribable } from './state/settings';
import { ViewSettings } from './state/view_settings';
import { ParamsQueue } from './state/params_queue';

export interface FrameRecord extends FrameTiming {
  /** GPU (or CPU) time of the first merge / composite pass that showed this frame. */
  mergeMs?: number;
  mergeKind?: string;
  displayed: boolean;
  latencyMs?: number;
  renderMs?: number;
}

export interface AppStats {
  fps: number;
  latencyMs: number;
  renderMs: number;
  bytesPerSecond: number;
  decodeMs: number;
  workerDecodeMs: number;
  uploadMs: number;
  mergeMs: number;
  framesReceived: number;
  framesDisplayed: number;
  particles: number;
  particleStepMs: number;
}

export interface AppEvents {
  onWelcome?(w: WelcomeMsg): void;
  onOpened?(o: OpenedMsg): void;
  onSummary?(s: SummaryMsg): void;
  onParams?(p: ObjectParams): void;
  onStream?(s: StreamSettings): void;
  onProgress?(stage: string, fraction: number, message?: string): void;
  onError?(text: string, e?: ErrorMsg): void;
  onStatus?(text: string): void;
  /** A frame arrived rendered at these time steps (one per object). */
  onTime?(steps: number[]): void;
  onPlaying?(m: PlayingMsg): void;
  /** Tracks arrived and are drawn (their counts, how they ended). */
  onTracks?(t: { tracers: number; points: number; ends: TracedMsg['ends'] | null }): void;
}

/** A picture drawn into the canvas: by the frame loop, or on request (probes, snapshots). */
export interface DrawnPicture {
  view: ViewCamera;
  /** How the server layer was drawn (the ServerLayer's kind: merge, reprojection, ...). */
  kind: string;
  byFrameLoop: boolean;
}

/** A depth bound: computed (depth, rows from the top), then possibly sent (bytes). */
export interface BoundEvent {
  seq: number;
  depth: Float32Array;
  bytes?: number;
}

const kMaxRecords = 4000;

/** What a depth bound read-back is for: the camera's seq (and whether it still applies). */
interface BoundTag { seq: number; generation: number }

export class App {
  readonly gl: WebGL2RenderingContext;
  readonly layer: ServerLayer;
  readonly pipeline: FramePipeline;
  readonly particles: ParticleSystem;
  /** The viewer's choices for the page's own picture (the controls and the test hook set them). */
  readonly settings = new ViewSettings();
  private readonly overlays: Overlays;
  private readonly localDepth: LocalDepth<BoundTag>;
  private readonly timer: GpuTimer;
  private conn: SessionConnection | null = null;
  private decoding: 'worker' | 'main';

  private welcome: WelcomeMsg | null = null;
  private openedMsg: OpenedMsg | null = null;
  private summaryMsg: SummaryMsg | null = null;
  private summaryAvailable = true;
  /** Tracers from the server (`trace`): drawn as lines coloured by speed, depth-merged as the box. */
  private readonly trackLines: LineBatch;
  /** The scene's point sets (opened.particles), fetched by step and drawn as sprites. */
  readonly pointSets: PointSets;
  private pointSetsVersion = -1;
  /** The last `particles` message (its encoding error), per set. */
  readonly particlesInfo = new Map<number, ParticlesMsg>();
  private lastCameraVersion = -1;
  private lastCameraChange = 0;
  private ticksSinceCameraChange = 0;
  private drewLastTick = false;
  private tracks: { msg: TracedMsg | null; tracks: Tracks; segments: number } | null = null;
  private lastTraced: TracedMsg | null = null;
  /** The near plane's cut (OrbitCamera.setNearCut), kept across view resets. */
  private nearCut = 0;
  private camera: OrbitCamera | null = null;
  /** What the server has for object `object` (confirmed by `params`). */
  private confirmed: ObjectParams = {};
  /** The one way set_params goes out. */
  private readonly paramsQueue = new ParamsQueue((p, object) => this.sendParams(p, object));
  private streamSettings: StreamSettings = {};
  private object = 0;
  private backgroundRgb: Vec3 = [0, 0, 0];
  private fixedViewport: [number, number] | null = null;
  private openedScene: string | null = null;
  private cameraSeq = 0;
  private sentCameraVersion = -1;
  private sentView: ViewCamera | null = null;
  private readonly cameraSentAt = new Map<number, number>();

  private boundSupported = true;
  private boundInFlight: { seq: number; at: number } | null = null;
  private boundGeometryVersion = -1;
  /** The newest camera whose bound is still to be read back, if any. */
  private boundWanted: { seq: number; view: ViewCamera } | null = null;
  /** Bounds read back and being encoded / sent (in order, through boundChain). */
  private boundEncoding = 0;
  private boundChain: Promise<void> = Promise.resolve();
  /** Bumped when bounds in flight no longer apply (new scene, bound off). */
  private boundGeneration = 0;
  private boundActive = false;
  /** Bumped when local opaque geometry changes (particles moved, box, axes, trails, clip box). */
  private geometryVersion = 0;
  /** Bumped when only the screen overlays change (colour bar, scale bar). */
  private screenVersion = 0;
  /** What the server's params set for the overlays: colour bar and clip box. */
  private readonly legend: { colormap: Colormap; window: [number, number]; clipBox: Bounds | null } = {
    colormap: kDefaultColormap, window: [0, 1], clipBox: null,
  };

  private records: FrameRecord[] = [];
  private recordByFrame = new Map<number, FrameRecord>();
  private framesDisplayed = 0;
  private lastDrawnFrame = -1;
  private lastTick = 0;
  private fpsTimes: number[] = [];
  private bytesWindow: [number, number][] = [];
  private lastLatency = 0;
  private particleStepMs = 0;
  private lastDrawKind = 'none';
  private running = false;
  private frameWaiters: { pred: (f: ShownFrame) => boolean; resolve: (f: ShownFrame) => void }[] = [];

  private readonly drawnSignal = new Signal<[DrawnPicture]>();
  private readonly boundSignal = new Signal<[BoundEvent]>();
  private readonly errorSignal = new Signal<[string]>();
  private readonly lightsSignal = new Signal<[LightMsg[]]>();
  /** The scene's lights as the server holds them (opened, then each set_lights answer). */
  readonly lightsChanged: Subscribable<[LightMsg[]]> = this.lightsSignal;
  /** The transfer function's opacity points as the panel last sent them (the link keeps them). */
  tfOpacity: { x: number; a: number }[] | null = null;
  /** The lights last confirmed. */
  lights: LightMsg[] = [];
  /** Each picture drawn into the canvas. */
  readonly drawn: Subscribable<[DrawnPicture]> = this.drawnSignal;
  /** Each depth bound computed, and again when sent. */
  readonly boundEvents: Subscribable<[BoundEvent]> = this.boundSignal;
  /** Each error reported (also shown through events.onError). */
  readonly errorReported: Subscribable<[string]> = this.errorSignal;

  constructor(readonly canvas: HTMLCanvasElement, private readonly events: AppEvents = {}) {
    const gl = canvas.getContext('webgl2', { antialias: false, alpha: false, depth: true, premultipliedAlpha: true, preserveDrawingBuffer: false });
    if (!gl) throw new Error('WebGL2 is not available in this browser');
    if (!gl.getExtension('EXT_color_buffer_float')) throw new Error('EXT_color_buffer_float is missing: float depth pictures cannot be stored');
    this.gl = gl;
    this.layer = new ServerLayer(gl);
    this.overlays = new Overlays(gl);
    this.particles = new ParticleSystem(gl);
    this.trackLines = new LineBatch(gl);
    this.pointSets = new PointSets(gl, (m) => this.conn?.send(m) ?? false);
    this.measureLines = new LineBatch(gl);
    this.localDepth = new LocalDepth<BoundTag>(gl);
    const query = new URLSearchParams(globalThis.location?.search ?? '');
    // GPU timer queries only when asked for (?gputimer=1, the benchmark): reading their
    // results is a synchronous round trip to the GPU process every frame.
    this.timer = new GpuTimer(gl, query.get('gputimer') === '1');
    const onMain = query.get('decode') === 'main' || query.get('inflate') === 'stream' || typeof Worker === 'undefined';
    this.decoding = onMain ? 'main' : 'worker';
    const decoder = new MainThreadDecoder(query.get('inflate') === 'stream' ? streamCodecs : undefined);
    this.pipeline = new FramePipeline(this.layer, decoder, {
      onCommit: (shown, timing) => this.onCommit(shown, timing),
      onError: (text) => this.reportError(text),
    });
    this.watchSettings();
  }

  /** What each setting changes: the local geometry (redraw, and a new bound at rest), or only the screen. */
  private watchSettings(): void {
    const s = this.settings;
    s.particleCount.subscribe((n) => {
      this.particles.setCount(n);
      this.geometryVersion++;
    });
    watchAll([s.showBox, s.showAxes, s.showTrails], () => { this.geometryVersion++; });
    watchAll([s.showColorBar, s.showScaleBar], () => { this.screenVersion++; });
    // animateParticles and depthBound are read each frame (drawKey, maybeSendCamera).
  }

  // ---- What the rest of the page reads ------------------------------------------------

  get opened(): OpenedMsg | null { return this.openedMsg; }
  get summary(): SummaryMsg | null { return this.summaryMsg; }
  /** False once the server refused get_summary (an older server). */
  get summarySupported(): boolean { return this.summaryAvailable; }
  /** What the server has for the open object (confirmed by `params`). */
  get params(): Readonly<ObjectParams> { return this.confirmed; }
  get stream(): Readonly<StreamSettings> { return this.streamSettings; }
  get playing(): boolean { return this.playingNow; }
  /** The object the controls edit (index into opened.objects). */
  get objectIndex(): number { return this.object; }
  get background(): Readonly<Vec3> { return this.backgroundRgb; }

  /**
   * The view's background (issue 20). The server's tiles carry coverage, not a background, so
   * this is the page's alone: the server's pictures are composited over it.
   */
  setBackground(rgb: Vec3): void {
    if (!rgb.every((c) => Number.isFinite(c) && c >= 0 && c <= 1)) throw new Error(`background: ${rgb} is not three numbers in [0, 1]`);
    this.backgroundRgb = [rgb[0], rgb[1], rgb[2]];
    this.screenVersion++;
  }
  /** The scene name last opened (welcome.scenes). */
  get sceneName(): string | null { return this.openedScene; }
  /** The seq of the last set_camera sent. */
  get seq(): number { return this.cameraSeq; }
  /** Where tiles are decoded: the session worker, or the main thread (?decode=main). */
  get decodeOn(): 'worker' | 'main' { return this.decoding; }
  get connected(): boolean { return !!this.conn?.open; }
  /** Bytes received on the socket so far. */
  get bytesReceived(): number { return this.conn?.bytesReceived ?? 0; }
  /** Per frame committed: timings, latency, how it was merged (the newest kMaxRecords). */
  get frameRecords(): readonly FrameRecord[] { return this.records; }
  /** RSDB: whether the server takes bounds, and whether one applies to its frames now. */
  get depthBoundState(): { supported: boolean; active: boolean } {
    return { supported: this.boundSupported, active: this.boundActive };
  }

  // ---- Session ------------------------------------------------------------------------

  connect(url: string): void {
    this.events.onStatus?.(`connecting to ${url}`);
    const events: ConnectionEvents = {
      onOpen: () => {
        this.events.onStatus?.('connected');
        const hello = helloMsg('raystream-web');
        const token = this.token();
        if (token) hello.token = token;
        this.conn!.send(hello);
      },
      onMessage: (m) => this.onMessage(m),
      onBinary: (d) => this.pipeline.onTile(d),
      onTracks: (d) => this.onTracks(d),
      onSlice: (d) => this.onSliceData(d),
      onParticles: (d) => {
        try {
          this.pointSets.onData(d);
        } catch (e) {
          this.reportError(`particles: ${(e as Error).message}`);
        }
      },
      onDecodedFrame: (m, frame) => {
        this.onFrameArrived(m);
        this.pipeline.onDecodedFrame(m, frame);
      },
      onClose: (reason) => {
        if (this.conn?.kind === 'worker' && !opened && this.conn.workerFailed) {
          // The worker could not start (a policy, an old browser): the same session
          // with the socket and the decoding on the main thread.
          this.reportError(`${reason}; decoding on the main thread instead`);
          this.decoding = 'main';
          this.conn = new Connection(url, events);
          this.conn.connect();
          return;
        }
        this.events.onStatus?.(`disconnected: ${reason}`);
        this.reportError(`Connection closed: ${reason}`);
      },
      onLocalError: (text) => this.reportError(text),
    };
    let opened = false;
    const onOpen = events.onOpen;
    events.onOpen = () => { opened = true; onOpen(); };
    this.conn = null;
    if (this.decoding === 'worker') {
      try {
        this.conn = new WorkerConnection(url, events);
      } catch (e) {
        this.reportError(`the session worker could not start (${(e as Error).message}); decoding on the main thread`);
        this.decoding = 'main';
      }
    }
    this.conn ??= new Connection(url, events);
    this.conn.connect();
  }

  private token(): string | undefined {
    return new URLSearchParams(location.search).get('token') ?? undefined;
  }

  openScene(scene: string): void {
    if (!this.conn) return;
    this.openedScene = scene;
    this.openedMsg = null;
    this.summaryMsg = null;
    this.events.onProgress?.('load', 0, `opening ${scene}`);
    this.conn.send({ type: 'open', scene, viewport: this.viewport() });
  }

  private onMessage(m: ServerMsg): void {
    switch (m.type) {
      case 'welcome': {
        this.welcome = m;
        setServedColormaps(m.colormaps);
        this.streamSettings = { ...m.stream };
        this.events.onWelcome?.(m);
        this.events.onStream?.(this.streamSettings);
        const wanted = new URLSearchParams(location.search).get('scene');
        const scene = wanted && m.scenes.includes(wanted) ? wanted : m.scenes.includes('default') ? 'default' : m.scenes[0];
        if (scene) this.openScene(scene);
        else this.reportError('The server offers no scenes (welcome.scenes is empty)');
        break;
      }
      case 'progress':
        this.events.onProgress?.(m.stage, m.fraction, m.message);
        break;
      case 'opened':
        this.onOpened(m);
        break;
      case 'frame':
        this.onFrameMessage(m);
        break;
      case 'params': {
        const answered = this.paramsQueue.answered();
        if (answered && answered.object === this.object) this.confirmed = { ...this.confirmed, ...answered.params };
        this.events.onParams?.(this.confirmed);
        for (const f of this.sceneListeners) f('params');
        this.syncOverlayFromParams();
        this.syncStreamForMode();
        this.paramsQueue.flush(); // after what the answer sent (set_stream for volume mode)
        break;
      }
      case 'stream': {
        const { type: _t, ...s } = m;
        this.streamSettings = s;
        this.layer.reset();
        this.pipeline.reset();
        this.events.onStream?.(s);
        break;
      }
      case 'summary':
        if (m.object === this.object) this.onSummary(m);
        break;
      case 'playing':
        this.playingNow = m.playing;
        this.events.onPlaying?.(m);
        break;
      case 'traced':
        this.lastTraced = m;
        break;
      case 'slice':
        this.sliceMsgs.push(m);
        break;
      case 'lights':
        this.lights = m.lights;
        this.lightsSignal.dispatch(m.lights);
        break;
      case 'picked': {
        const key = String(m.id);
        const wait = this.pickWaiters.get(key);
        if (wait) { this.pickWaiters.delete(key); wait(m); }
        break;
      }
      case 'particles':
        this.particlesInfo.set(m.set, m);
        this.pointSets.onInfo(m);
        break;
      case 'error':
        this.onServerError(m);
        break;
      default:
        break;
    }
  }

  private onServerError(e: ErrorMsg): void {
    if (e.request === 'get_slice') this.sliceWaiters.shift()?.resolve(null);
    if (e.request === 'set_params') {
      this.paramsQueue.failed(describeError(e));
      this.events.onParams?.(this.confirmed); // controls go back to what the server has
    }
    if (e.request === 'get_summary' || (e.code === 'unknown_type' && !this.summaryMsg)) this.summaryAvailable = false;
    if (e.code === 'bad_message' || (e.code === 'invalid_field' && (e.request === 'depth_bound' || e.request === 'RSDB'))) {
      // A server without RSDB: the implicit merge is off (semi-transparent layers are
      // still composited over local geometry, but not cut at it).
      if (e.code === 'bad_message') this.boundSupported = false;
      this.boundInFlight = null;
    }
    this.reportError(describeError(e), e);
    if (e.request === 'set_params') this.paramsQueue.flush();
  }

  reportError(text: string, e?: ErrorMsg): void {
    this.errorSignal.dispatch(text);
    this.events.onError?.(text, e);
    console.warn(text);
  }

  private onOpened(m: OpenedMsg): void {
    this.openedMsg = m;
    this.layer.reset();
    this.pipeline.reset();
    this.backgroundRgb = (m.background ?? [0, 0, 0]) as Vec3;
    const [w, h] = this.viewport();
    this.camera = OrbitCamera.fromMatrices(m.camera.modelview, m.camera.projection, w, h, m.bounds);
    this.nearCut = 0; // a new scene starts uncut
    this.clearTracks();
    this.particlesInfo.clear();
    this.pointSets.setScene(m.particles);
    this.clearMeasure();
    this.edited.clear();
    const url = new URLSearchParams(location.search);
    if (url.get('projection') === 'parallel') this.camera.setKind('parallel');
    this.sentCameraVersion = -1;
    this.boundInFlight = null;
    this.boundActive = false;
    this.dropBounds();
    this.paramsQueue.sceneChanged();
    this.object = m.objects[this.object] ? this.object : 0;
    this.adoptObject(m.objects[this.object]);
    this.legend.clipBox = null;
    this.events.onProgress?.('done', 1);
    this.events.onOpened?.(m);
    this.events.onParams?.(this.confirmed);
    this.slices.fromOpened(m, this.object);
    this.tfOpacity = null;
    this.lights = m.lights ?? [];
    this.lightsSignal.dispatch(this.lights);
    this.applyUrlViewOnce();
    for (const f of this.sceneListeners) f('opened');
    this.syncStreamForMode();
    if (this.summaryAvailable) this.conn?.send({ type: 'get_summary', object: this.object, preview: 64 });
  }

  // ---- Slices (issue 20) -------------------------------------------------------------

  /** The slice planes' state the panel and the 2D views share (state/slice_state.ts). */
  readonly slices = new SliceState();
  /** Called on a new scene, a confirmed set_params and a new object selected. */
  readonly sceneListeners = new Set<(why: 'opened' | 'params' | 'object') => void>();
  private sliceSeq = 0;
  private readonly sliceMsgs: SliceMsg[] = [];
  private readonly sliceWaiters: { id: string; resolve: (r: { msg: SliceMsg; image: SliceImage } | null) => void }[] = [];

  /**
   * One slice plane of the object being edited as a 2D image (get_slice): resolves with the
   * answer and its decoded image, or null when it could not be sent or the server refused it.
   */
  getSlice(req: { plane: SlicePlaneMsg; viewport: [number, number]; rect?: [number, number, number, number]; object?: number }): Promise<{ msg: SliceMsg; image: SliceImage } | null> {
    if (!this.conn?.open) return Promise.resolve(null);
    const id = `slice${++this.sliceSeq}`;
    if (!this.conn.send({ type: 'get_slice', id, object: req.object ?? this.object, plane: req.plane, viewport: req.viewport, ...(req.rect ? { rect: req.rect } : {}) })) return Promise.resolve(null);
    return new Promise((resolve) => this.sliceWaiters.push({ id, resolve }));
  }

  private onSliceData(d: ArrayBuffer): void {
    const msg = this.sliceMsgs.shift();
    if (!msg) return this.reportError('a slice image arrived without its slice message');
    const at = this.sliceWaiters.findIndex((w) => w.id === String(msg.id));
    const waiter = at >= 0 ? this.sliceWaiters.splice(at, 1)[0] : null;
    try {
      waiter?.resolve({ msg, image: decodeSlice(d) });
    } catch (e) {
      this.reportError(`slice: ${(e as Error).message}`);
      waiter?.resolve(null);
    }
  }

  /** Replaces the scene's lights (set_lights; the answer updates `lights`). */
  setLights(lights: LightMsg[]): boolean {
    return this.conn?.send({ type: 'set_lights', lights }) ?? false;
  }

  /** The object's slice planes shown in the 3D view, as the panel has them, to the server. */
  applySlices3d(): void {
    if (this.slices.object !== this.object) return; // a triangle surface is selected: no slices
    const planes = this.slices.planes3d();
    const now = JSON.stringify(this.confirmed.slices ?? []);
    if (JSON.stringify(planes) === now) return;
    this.setParams({ slices: planes }).catch((e) => this.reportError(`slices: ${(e as Error).message}`));
  }

  // ---- Tracers ----------------------------------------------------------------------

  // ---- Pick and probe ----------------------------------------------------------------

  private pickSeq = 0;
  private readonly pickWaiters = new Map<string, (m: PickedMsg) => void>();
  /** Measured points (world), at most two: the measurement line between them. */
  readonly measure: [number, number, number][] = [];
  private readonly measureLines: LineBatch;

  /**
   * What lies at a pixel of the view drawn (x, y in its pixels from the top left, the centre
   * of pixel i at i + 0.5): the server's reference renderer answers `picked` for exactly the
   * camera the picture was drawn with. Resolves null when nothing could be sent.
   */
  pick(x: number, y: number): Promise<PickedMsg | null> {
    const view = this.currentView();
    if (!view || !this.conn?.open) return Promise.resolve(null);
    const id = `pick${++this.pickSeq}`;
    const sent = this.conn.send({
      type: 'pick', id, x, y, modelview: Array.from(view.eyeFromWorld), projection: Array.from(view.clipFromEye), viewport: [view.width, view.height],
    });
    if (!sent) return Promise.resolve(null);
    return new Promise((resolve) => {
      this.pickWaiters.set(id, resolve);
      setTimeout(() => { if (this.pickWaiters.delete(id)) resolve(null); }, 10000);
    });
  }

  /** Adds a measured point (a third starts over); the distance is measureDistance. */
  addMeasurePoint(p: [number, number, number]): void {
    if (this.measure.length >= 2) this.measure.length = 0;
    this.measure.push(p);
    this.updateMeasureLines();
  }

  clearMeasure(): void {
    this.measure.length = 0;
    this.updateMeasureLines();
  }

  get measureDistance(): number | null {
    const [a, b] = this.measure;
    return a && b ? Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]) : null;
  }

  private updateMeasureLines(): void {
    this.measureLines.clear();
    const [a, b] = this.measure;
    if (a && b) this.measureLines.add(a, b, [1, 0.85, 0.2, 1]);
    this.measureLines.commit();
    this.geometryVersion++;
  }

  /** The panel and the colour bar follow object o of `opened` (its mode, iso, colours). */
  private adoptObject(o: OpenedMsg['objects'][number]): void {
    this.confirmed = { mode: o.mode, iso: o.iso };
    if (o.labels) this.confirmed.labels = o.labels;
    if (o.slices) this.confirmed.slices = o.slices;
    if (o.colormap === 'custom' && o.colormap_colors) setColormapColors('custom', o.colormap_colors);
    // The scene's colour map and window, as the server holds them (the colour bar shows them).
    if (o.colormap) this.confirmed.colormap = o.colormap;
    if (o.window) this.confirmed.window = [o.window[0], o.window[1]];
    if (this.confirmed.colormap) this.legend.colormap = this.confirmed.colormap;
    this.legend.window = o.window ? [o.window[0], o.window[1]] : o.range ? [o.range[0], o.range[1]] : [0, 1];
  }

  /**
   * Edits object i of a multi-object scene (issue 20): the panel's controls, set_params and
   * the summary are then about it. Its parameters as the server last confirmed them are those
   * of `opened` updated by what this page changed since.
   */
  selectObject(i: number): void {
    const m = this.openedMsg;
    if (!m || !m.objects[i] || i === this.object) return;
    this.edited.set(this.object, { ...this.confirmed });
    this.object = i;
    this.adoptObject(m.objects[i]);
    const kept = this.edited.get(i);
    if (kept) this.confirmed = { ...kept };
    this.summaryMsg = null;
    this.events.onOpened?.(m);
    this.events.onParams?.(this.confirmed);
    this.slices.fromOpened(m, i);
    for (const f of this.sceneListeners) f('object');
    this.syncStreamForMode();
    if (this.summaryAvailable) this.conn?.send({ type: 'get_summary', object: this.object, preview: 64 });
  }

  /** Per object: what the server confirmed for it while another was selected. */
  private readonly edited = new Map<number, ObjectParams>();

  // ---- The view in the address (shareable state) -----------------------------------

  private urlViewApplied = false;

  /** The view as a link restores it (state/url_state.ts). */
  viewState(): ViewState {
    const c = this.confirmed;
    return {
      mode: c.mode, iso: c.iso, colormap: c.colormap, window: c.window ?? undefined,
      clip: this.legend.clipBox ?? undefined, camera: this.camera?.state, background: [...this.backgroundRgb] as Vec3,
      tf: this.tfOpacity && this.confirmed.transfer_function ? this.tfOpacity.map((p) => ({ ...p })) : undefined,
      stream: { color: this.streamSettings?.color, jpeg_quality: this.streamSettings?.jpeg_quality, target_fps: this.streamSettings?.target_fps },
      slices: this.slices.position ? { position: [...this.slices.position] as Vec3, shown: [...this.slices.shown], views: this.slices.views, oblique: this.slices.oblique } : undefined,
    };
  }

  /** The page's address with the scene and the view in it (the other parameters kept). */
  shareLink(): string {
    const q = new URLSearchParams(location.search);
    if (this.sceneName) q.set('scene', this.sceneName);
    writeViewState(q, this.viewState());
    return `${location.origin}${location.pathname}?${q.toString()}`;
  }

  /**
   * The first scene opened takes the view the address gives (mode, iso, colour map, window,
   * clip box, camera) when it is the address's scene; what does not parse is reported.
   */
  private applyUrlViewOnce(): void {
    if (this.urlViewApplied) return;
    this.urlViewApplied = true;
    const q = new URLSearchParams(location.search);
    const wanted = q.get('scene');
    if (wanted && wanted !== this.sceneName) return;
    const { state, problems } = readViewState(q);
    for (const p of problems) this.reportError(`address: ${p}`);
    const params: ObjectParams = {};
    if (state.mode) params.mode = state.mode as ObjectParams['mode'];
    if (state.iso !== undefined) params.iso = state.iso;
    if (state.colormap) params.colormap = state.colormap;
    if (state.window) params.window = state.window;
    if (state.clip) params.clip_box = state.clip;
    if (state.tf) {
      this.tfOpacity = state.tf.map((p) => ({ ...p }));
      params.transfer_function = { points: transferFunctionPoints(params.colormap ?? this.confirmed.colormap ?? kDefaultColormap, this.tfOpacity) };
    }
    if (state.slices) {
      this.slices.views = state.slices.views;
      this.slices.shown = [...state.slices.shown];
      this.slices.oblique = state.slices.oblique ?? null;
      state.slices.position.forEach((v, a) => this.slices.setPosition(a, v));
      if (this.slices.object === this.object) params.slices = this.slices.planes3d();
    }
    if (Object.keys(params).length > 0) this.setParams(params).catch((e) => this.reportError(`address: ${(e as Error).message}`));
    if (state.background) this.setBackground(state.background);
    if (state.stream) this.setStream(state.stream as StreamSettings, true);
    if (state.camera && this.camera) {
      try {
        this.camera.setState(state.camera);
      } catch (e) {
        this.reportError(`address: ${(e as Error).message}`);
      }
    }
  }

  /** The scene's box (the tracers' seeding without a clip box). */
  gridBox(): { min: [number, number, number]; max: [number, number, number] } | null {
    const b = this.openedMsg?.bounds;
    return b ? { min: [b.min[0], b.min[1], b.min[2]], max: [b.max[0], b.max[1], b.max[2]] } : null;
  }

  /** Asks the server for tracers through the open object's vector field (answer: onTracks). */
  trace(r: TraceRequest): boolean {
    return this.conn?.send({ type: 'trace', object: this.object, ...r }) ?? false;
  }

  /** What the page shows of the last tracers: their counts (null: none). */
  get tracksShown(): { tracers: number; points: number; segments: number; ends: TracedMsg['ends'] | null } | null {
    const t = this.tracks;
    return t ? { tracers: t.tracks.tracers, points: t.tracks.points, segments: t.segments, ends: t.msg?.ends ?? null } : null;
  }

  /** The tracks' points (world), for probes. */
  get trackPositions(): Float32Array | null { return this.tracks?.tracks.positions ?? null; }
  get trackOffsets(): Uint32Array | null { return this.tracks?.tracks.offsets ?? null; }

  clearTracks(): void {
    this.tracks = null;
    this.pointSets.setLocal(App.kHeadsName, null, null);
    this.trackLines.setVertices(new Float32Array(0));
    this.geometryVersion++;
  }

  private static readonly kMaxTrackSegments = 4_000_000;
  static readonly kHeadsName = 'tracer heads';
  /** Heads are animated for at most this many (tracers x steps). */
  private static readonly kMaxHeadSlots = 8_000_000;

  /**
   * The tracers' heads as a local point set (render/point_sets.ts): step k holds every
   * track's k-th point (hidden once the track has ended), coloured by speed like the tracks,
   * so the panel's time slider and play move a head along each track (its trail drawn behind).
   */
  private setTracerHeads(t: Tracks, top: number): void {
    let steps = 0;
    for (let i = 0; i < t.tracers; ++i) steps = Math.max(steps, t.offsets[i + 1] - t.offsets[i]);
    if (steps < 2 || t.tracers * steps > App.kMaxHeadSlots) {
      this.pointSets.setLocal(App.kHeadsName, null, null);
      return;
    }
    const dt = t.dt * t.keepEvery;
    const msgs: ParticleStep[] = [];
    for (let k = 0; k < steps; ++k) {
      const positions = new Float32Array(3 * t.tracers).fill(NaN), values = new Float32Array(t.tracers).fill(NaN);
      for (let i = 0; i < t.tracers; ++i) {
        const q = t.offsets[i] + k;
        if (q >= t.offsets[i + 1]) continue;
        positions.set(t.positions.subarray(3 * q, 3 * q + 3), 3 * i);
        if (t.speeds) values[i] = t.speeds[q];
      }
      msgs.push({ set: -1, step: k, count: t.tracers, total: t.tracers, time: k * dt, quantized: false, hasPositions: true, origin: [0, 0, 0], scale: [0, 0, 0],
        valueLo: 0, valueScale: 1, positions, values: t.speeds ? values : null });
    }
    const b = this.openedMsg?.bounds;
    const diag = b ? Math.hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]) : 1;
    this.pointSets.setLocal(App.kHeadsName, {
      data: App.kHeadsName, count: t.tracers, steps, times: msgs.map((m) => m.time), attributes: t.speeds ? [{ name: 'speed', components: 1, range: [0, top] }] : [],
      bounds: b ?? { min: [0, 0, 0], max: [1, 1, 1] }, color_by: t.speeds ? 'speed' : '', colormap: this.legend.colormap,
      color: [1, 1, 1], radius: diag / 150, range: [0, top], window: [0, top > 0 ? top : 1],
    }, msgs);
  }

  private onTracks(data: ArrayBuffer): void {
    let t: Tracks;
    try {
      t = decodeTracks(data);
    } catch (e) {
      this.reportError(`tracks: ${(e as Error).message}`);
      return;
    }
    // Segments between consecutive points of each track, coloured by speed through the
    // colour map over [0, the fastest point]; at most kMaxTrackSegments (then every k-th track).
    let top = 0;
    if (t.speeds) for (const v of t.speeds) if (v > top) top = v;
    const total = t.points - t.tracers;
    const every = Math.max(1, Math.ceil(total / App.kMaxTrackSegments));
    let n = 0;
    for (let i = 0; i < t.tracers; i += every) n += Math.max(0, t.offsets[i + 1] - t.offsets[i] - 1);
    const v = new Float32Array(n * 14);
    let at = 0;
    const map = this.legend.colormap;
    const colour = (k: number) => {
      const s = t.speeds ? t.speeds[k] : 0;
      return Number.isFinite(s) && top > 0 ? mapColor(map, s / top) : [1, 1, 1];
    };
    for (let i = 0; i < t.tracers; i += every) {
      for (let k = t.offsets[i]; k + 1 < t.offsets[i + 1]; ++k) {
        for (const q of [k, k + 1]) {
          v[at++] = t.positions[3 * q]; v[at++] = t.positions[3 * q + 1]; v[at++] = t.positions[3 * q + 2];
          const c = colour(q);
          v[at++] = c[0]; v[at++] = c[1]; v[at++] = c[2]; v[at++] = 1;
        }
      }
    }
    this.trackLines.setVertices(v);
    this.tracks = { msg: this.lastTraced, tracks: t, segments: n };
    this.setTracerHeads(t, top);
    this.geometryVersion++;
    this.events.onTracks?.({ tracers: t.tracers, points: t.points, ends: this.lastTraced?.ends ?? null });
  }

  private onSummary(s: SummaryMsg): void {
    this.summaryMsg = s;
    // Tet meshes report no range in `opened`: the colour bar takes the summary's.
    const o = this.openedMsg?.objects[this.object];
    if (o && !o.range && !this.confirmed.window) {
      this.legend.window = [s.range[0], s.range[1]];
      this.geometryVersion++;
    }
    if (s.preview && s.preview.data) {
      const data = decodeBase64(s.preview.data);
      const dims = s.preview.dims;
      if (data.length === dims[0] * dims[1] * dims[2]) {
        this.particles.setField({ dims, bounds: s.preview.bounds, data }, this.camera?.worldUp ?? [0, 0, 1]);
      } else this.reportError(`summary preview has ${data.length} values for dims ${dims.join('x')}`);
    }
    this.events.onSummary?.(s);
  }

  private syncOverlayFromParams(): void {
    const o = this.openedMsg?.objects[this.object];
    const p = this.confirmed;
    this.legend.colormap = (p.colormap ?? this.legend.colormap) as Colormap;
    this.legend.window = p.window ?? (o?.range ? [o.range[0], o.range[1]] : this.legend.window);
    this.legend.clipBox = p.clip_box ?? null;
    this.geometryVersion++;
  }

  /**
   * Asks the server to change the open object's parameters (through the one queue: merged
   * with other changes while a request is unanswered). Resolves when the server confirms
   * them with `params`, rejects with its error or why they were not sent.
   */
  setParams(p: ObjectParams): Promise<void> {
    return this.paramsQueue.request(p, this.object);
  }

  private sendParams(p: ObjectParams, object: number): string | undefined {
    if (!this.conn) return 'not connected';
    // A message the client's checks refuse is reported by the connection (onLocalError).
    return this.conn.send(setParamsMsg(p, object)) ? undefined : 'set_params was not sent (see the error panel)';
  }

  /** user: the viewer chose it (the automatic PNG of volume mode no longer applies). */
  setStream(s: StreamSettings, user = false): void {
    if (user) this.autoPng = false;
    this.conn?.send({ type: 'set_stream', ...s });
  }

  /** PNG instead of JPEG while in volume mode (set by the client, undone on leaving). */
  private autoPng = false;

  /**
   * Volume mode's colours are premultiplied by an opacity that JPEG cannot carry (MIP and
   * x-ray are grey, g = alpha, so their alpha is the largest channel; volume colours are
   * not), and without the true alpha the local geometry behind could not show through.
   * So in volume mode the client asks for PNG tiles, and goes back to JPEG after.
   */
  private syncStreamForMode(): void {
    const volume = this.confirmed.mode === 'volume';
    if (volume && this.streamSettings.color === 'jpeg' && !this.autoPng) {
      this.autoPng = true;
      this.setStream({ color: 'png' });
      this.events.onStatus?.('volume mode: PNG tiles (JPEG has no alpha)');
    } else if (!volume && this.autoPng) {
      this.autoPng = false;
      if (this.streamSettings.color === 'png') this.setStream({ color: 'jpeg' });
    }
  }

  /** Whether the server is playing the object's time steps (its last `playing` message). */
  private playingNow = false;

  /** Plays the object's time steps at rate steps per second (0 stops); answered by `playing`. */
  play(rate: number, loop = true): void {
    this.conn?.send({ type: 'play', object: this.object, rate, loop });
  }

  requestFrame(all = false): void {
    this.conn?.send({ type: 'request_frame', all });
  }

  isSemiTransparent(): boolean {
    return kSemiTransparentModes.includes(this.confirmed.mode ?? 'iso');
  }

  // ---- Frames -------------------------------------------------------------------------

  private bricksPending = false;

  private onFrameMessage(m: FrameMsg): void {
    this.onFrameArrived(m);
    this.pipeline.onFrame(m);
  }

  private onFrameArrived(m: FrameMsg): void {
    // The time slider follows the frames (on either decoding path).
    if (m.time) this.events.onTime?.(m.time);
    // Out-of-core volumes: a full frame drawn partly from coarser levels says so until the
    // bricks it lacked have arrived (the server sends the camera again as they do).
    if (m.bricks && m.quality === 'full') {
      const b = m.bricks;
      if (b.missing > 0) {
        const fraction = Math.max(0, b.regions - b.missing) / Math.max(1, b.regions);
        this.events.onProgress?.('bricks', fraction,
          `reading bricks: ${b.missing} of ${b.regions} regions drawn coarser until theirs arrive`);
      } else if (this.bricksPending) {
        this.events.onProgress?.('done', 1);
      }
      this.bricksPending = b.missing > 0;
    }
    if (this.boundInFlight && m.seq >= this.boundInFlight.seq) this.boundInFlight = null;
  }

  private onCommit(shown: ShownFrame, timing: FrameTiming): void {
    const rec: FrameRecord = { ...timing, displayed: false, renderMs: shown.msg.render_ms };
    const sentAt = this.cameraSentAt.get(shown.msg.seq);
    if (sentAt !== undefined) {
      rec.latencyMs = performance.now() - sentAt;
      this.lastLatency = rec.latencyMs;
      if (shown.msg.quality === 'full') this.cameraSentAt.delete(shown.msg.seq);
    }
    this.records.push(rec);
    this.recordByFrame.set(rec.frame, rec);
    if (this.records.length > kMaxRecords) {
      const old = this.records.shift()!;
      this.recordByFrame.delete(old.frame);
    }
    for (let i = this.frameWaiters.length - 1; i >= 0; --i) {
      if (this.frameWaiters[i].pred(shown)) {
        this.frameWaiters[i].resolve(shown);
        this.frameWaiters.splice(i, 1);
      }
    }
  }

  /** Resolves with the first committed frame (from now on) that satisfies pred. */
  waitForFrame(pred: (f: ShownFrame) => boolean = () => true, timeoutMs = 30000): Promise<ShownFrame> {
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`no matching frame within ${timeoutMs} ms`)), timeoutMs);
      this.frameWaiters.push({ pred, resolve: (f) => { clearTimeout(timer); resolve(f); } });
    });
  }

  /** A viewport of this size whatever the canvas's layout size (?size=WxH); null: the layout's. */
  fixViewport(width: number, height: number): void {
    this.fixedViewport = [width, height];
  }
  /** The server frame shown now, or null. */
  get shownFrame(): FrameMsg | null { return this.layer.shown?.msg ?? null; }
  /** The camera as it is now has been sent to the server (its frames carry seq). */
  get cameraSent(): boolean { return !!this.camera && this.camera.version === this.sentCameraVersion; }
  /** The server's limits (welcome.limits). */
  get limits(): Record<string, number> { return this.welcome?.limits ?? {}; }
  get fixedSize(): [number, number] | null { return this.fixedViewport ? [...this.fixedViewport] : null; }
  unfixViewport(): void { this.fixedViewport = null; }

  /** The orbit camera's state (target, direction, distance, up, field of view), or null. */
  orbitState(): OrbitState | null { return this.camera?.state ?? null; }
  setOrbitState(s: OrbitState): void { this.camera?.setState(s); }

  /**
   * The merged picture as drawn now (the server's frame with the local geometry), copied into
   * a 2D canvas: drawn and read in one task (the WebGL canvas keeps no drawing buffer).
   */
  capturePicture(into?: HTMLCanvasElement): HTMLCanvasElement {
    this.draw();
    const out = into ?? document.createElement('canvas');
    if (out.width !== this.canvas.width || out.height !== this.canvas.height) {
      out.width = this.canvas.width;
      out.height = this.canvas.height;
    }
    out.getContext('2d')!.drawImage(this.canvas, 0, 0);
    return out;
  }

  viewport(): [number, number] {
    if (this.fixedViewport) return [...this.fixedViewport];
    const dpr = 1; // one server pixel per CSS pixel: the server's render cost grows with it
    const rect = this.canvas.getBoundingClientRect();
    const limits = this.welcome?.limits ?? {};
    const w = Math.max(16, Math.min(limits.max_width ?? 4096, Math.round(rect.width * dpr)));
    const h = Math.max(16, Math.min(limits.max_height ?? 4096, Math.round(rect.height * dpr)));
    return [w, h];
  }

  // ---- Frame loop ---------------------------------------------------------------------

  start(): void {
    if (this.running) return;
    this.running = true;
    const loop = (t: number) => {
      if (!this.running) return;
      try {
        this.tick(t);
      } catch (e) {
        this.reportError(`frame loop: ${(e as Error).message}`);
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  stop(): void {
    this.running = false;
  }

  private tick(now: number): void {
    const dt = this.lastTick ? (now - this.lastTick) / 1000 : 0;
    this.lastTick = now;
    const [w, h] = this.viewport();
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.camera?.setViewport(w, h);
    if (this.settings.animateParticles.value && this.particles.count > 0 && this.particles.ready && dt > 0) {
      const t0 = performance.now();
      this.particles.step(dt);
      this.particleStepMs = performance.now() - t0;
      this.geometryVersion++;
    }
    // Point sets: playback, and the level of detail while the view moves (the camera changed
    // in the last 200 ms, or the steps play).
    // Moving: the camera changed in this tick or the last, or within 250 ms (a slow picture
    // longer than that does not end the motion).
    const camVersion = this.camera?.version ?? -1;
    this.ticksSinceCameraChange++;
    if (camVersion !== this.lastCameraVersion) { this.lastCameraVersion = camVersion; this.lastCameraChange = now; this.ticksSinceCameraChange = 0; }
    const moving = now - this.lastCameraChange < 250 || this.ticksSinceCameraChange <= 2 || this.pointSets.playing;
    if (this.pointSets.count > 0) {
      this.pointSets.advance(dt);
      // The interval after a tick that drew is what a picture costs (the GPU work included).
      if (dt > 0 && (this.drewLastTick || !moving)) this.pointSets.noteFrame(dt * 1000, moving);
    }
    if (this.pointSets.version !== this.pointSetsVersion) {
      this.pointSetsVersion = this.pointSets.version;
      this.geometryVersion++;
    }
    this.maybeSendCamera();
    this.pipeline.uploadReady();
    const key = this.drawKey();
    this.drewLastTick = key !== this.lastDrawKey;
    if (key !== this.lastDrawKey) {
      this.drawPicture(true);
      this.lastDrawKey = key;
      this.fpsTimes.push(now);
    }
    while (this.fpsTimes.length && this.fpsTimes[0] < now - 1000) this.fpsTimes.shift();
    if (this.conn) {
      this.bytesWindow.push([now, this.conn.bytesReceived]);
      while (this.bytesWindow.length > 1 && this.bytesWindow[0][0] < now - 1000) this.bytesWindow.shift();
    }
    for (const [frame, ms] of this.timer.poll()) {
      const r = this.recordByFrame.get(frame);
      if (r && r.mergeMs === undefined) r.mergeMs = ms;
    }
  }

  private lastDrawKey = '';

  /**
   * What the picture depends on; an unchanged key skips the redraw, and the canvas keeps
   * showing the last one (the software rasterizer of headless Chromium then leaves the
   * cores to the server).
   */
  private drawKey(): string {
    const shown = this.layer.shown;
    const animating = this.settings.animateParticles.value && this.particles.count > 0 && this.particles.ready;
    return [
      this.camera?.version ?? -1, this.sentCameraVersion, this.cameraSeq, shown?.msg.frame ?? -1, this.geometryVersion, this.confirmed.mode,
      this.canvas.width, this.canvas.height, this.isSemiTransparent(), this.openedMsg ? 1 : 0,
      animating ? this.lastTick : 0, this.particles.count, this.screenVersion,
    ].join(' ');
  }

  private semiBoundWanted(): boolean {
    return this.isSemiTransparent() && this.settings.depthBound.value && this.boundSupported;
  }

  private maybeSendCamera(): void {
    const cam = this.camera;
    const conn = this.conn;
    if (!cam || !this.openedMsg || !conn?.open) return;
    const semi = this.semiBoundWanted();
    if (cam.version !== this.sentCameraVersion) {
      const view = cam.view();
      const seq = ++this.cameraSeq;
      conn.send(setCameraMsg(seq, view.eyeFromWorld, view.clipFromEye, [view.width, view.height]));
      this.cameraSentAt.set(seq, performance.now());
      if (this.cameraSentAt.size > 200) this.cameraSentAt.delete(this.cameraSentAt.keys().next().value!);
      this.sentCameraVersion = cam.version;
      this.sentView = view;
      // Its bound follows when read back; a newer camera replaces a bound not yet started.
      if (semi) this.boundWanted = { seq, view };
    } else if (semi && this.sentView && this.geometryVersion !== this.boundGeometryVersion && !this.boundInFlight && !this.boundWanted &&
        this.localDepth.readsInFlight === 0 && this.boundEncoding === 0) {
      // Camera resting, local geometry moved: a new bound for the seq shown re-renders it.
      this.boundWanted = { seq: this.cameraSeq, view: this.sentView };
    } else if (!semi && this.boundActive && this.boundSupported) {
      this.boundActive = false;
      this.dropBounds();
      this.sendClearBound();
    }
    if (!semi) this.boundWanted = null;
    this.pumpBound(semi);
  }

  /** Forgets bounds being read back or encoded (they no longer apply). */
  private dropBounds(): void {
    this.boundGeneration++;
    this.boundWanted = null;
    this.localDepth.cancel();
  }

  /**
   * Sends the bounds whose read-back finished (also for cameras replaced meanwhile: the
   * server takes the newest bound that fits the frame it renders), and starts the read-back
   * for the newest camera that wants one. One bound at a time is read back and at most one
   * waits to be encoded, so bounds go out as fast as this machine reads and deflates
   * them, in seq order, and the resting camera's bound always follows its set_camera.
   */
  private pumpBound(semi: boolean): void {
    for (const r of this.localDepth.poll()) {
      if (!semi || r.tag.generation !== this.boundGeneration) continue;
      this.queueBound(r.tag.seq, r.width, r.height, r.depth, r.tag.generation);
    }
    const wanted = this.boundWanted;
    if (!semi || !wanted || this.localDepth.readsInFlight > 0 || this.boundEncoding > 1) return;
    const geometry = this.geometryVersion;
    if (this.localOpaqueEmpty()) {
      // Nothing local to cut the rays at: a bound of +inf everywhere, without the GPU.
      const { width, height } = wanted.view;
      if (this.emptyBound.length !== width * height) this.emptyBound = new Float32Array(width * height).fill(Infinity);
      this.boundWanted = null;
      this.boundGeometryVersion = geometry;
      this.queueBound(wanted.seq, width, height, this.emptyBound, this.boundGeneration);
      return;
    }
    this.localDepth.render(wanted.view, () => this.drawLocalOpaque(wanted.view));
    if (this.localDepth.startRead({ seq: wanted.seq, generation: this.boundGeneration })) {
      this.boundWanted = null;
      this.boundGeometryVersion = geometry;
    }
  }

  private emptyBound = new Float32Array(0);

  /** Whether drawLocalOpaque would draw nothing (no box, axes, clip box or particles). */
  private localOpaqueEmpty(): boolean {
    const s = this.settings;
    return !s.showBox.value && !s.showAxes.value && !this.legend.clipBox && this.particles.count === 0 &&
      this.pointSets.count === 0 && !this.tracks;
  }

  /** Encodes and sends a bound after the ones before it (seq order on the wire). */
  private queueBound(seq: number, width: number, height: number, depth: Float32Array, generation: number): void {
    this.boundSignal.dispatch({ seq, depth });
    this.boundEncoding++;
    this.boundChain = this.boundChain
      .then(() => this.sendBound(seq, width, height, depth, generation))
      .catch((e) => this.reportError(`depth bound: ${(e as Error).message}`))
      .finally(() => { this.boundEncoding--; });
  }

  private async sendBound(seq: number, width: number, height: number, depth: Float32Array, generation: number): Promise<void> {
    const msg = await encodeDepthBound({ seq, width, height, depth },
      { encoding: BoundEncoding.Uint16, compression: BoundCompression.Deflate, deflate: deflateWithStreams });
    if (generation !== this.boundGeneration) return;
    const bytes = msg.byteLength; // sendBinary may transfer (detach) the buffer
    if (!this.conn?.sendBinary(msg)) return;
    this.boundSignal.dispatch({ seq, depth, bytes });
    this.boundInFlight = { seq, at: performance.now() };
    this.boundActive = true;
  }

  /** Sends a bound of one depth everywhere for the current camera (tests, debugging). */
  async sendUniformBound(linear: number): Promise<void> {
    const view = this.sentView;
    if (!view) return;
    const depth = new Float32Array(view.width * view.height).fill(linear);
    const msg = await encodeDepthBound({ seq: this.cameraSeq, width: view.width, height: view.height, depth },
      { encoding: BoundEncoding.Float32, compression: BoundCompression.Deflate, deflate: deflateWithStreams });
    this.conn?.sendBinary(msg);
  }

  private sendClearBound(): void {
    void encodeDepthBound({ seq: this.cameraSeq, width: 0, height: 0, depth: new Float32Array(0) },
      { encoding: BoundEncoding.Uint16, compression: BoundCompression.None }).then((m) => this.conn?.sendBinary(m));
  }

  /** The camera to draw with: the one sent, while it is current (exact merge). */
  private drawCamera(): { view: ViewCamera; exact: boolean } | null {
    const cam = this.camera;
    if (!cam) return null;
    const current = cam.version === this.sentCameraVersion && this.sentView ? this.sentView : cam.view();
    const shown = this.layer.shown;
    const exact = !!shown && cam.version === this.sentCameraVersion && shown.msg.seq === this.cameraSeq &&
      shown.camera.width === current.width && shown.camera.height === current.height;
    return { view: current, exact };
  }

  /** What the overlays show: the viewer's settings and what the server's params set. */
  private overlayOptions(): OverlayOptions {
    const s = this.settings;
    return {
      showBox: s.showBox.value, showAxes: s.showAxes.value, showColorBar: s.showColorBar.value, showScaleBar: s.showScaleBar.value,
      ...this.legend, space: this.openedMsg?.objects.find((o) => o.space)?.space ?? '',
    };
  }

  /** Local opaque geometry: box, axes, clip box, particles, trajectories. */
  private drawLocalOpaque(view: ViewCamera): void {
    if (!this.openedMsg) return;
    const gl = this.gl;
    gl.viewport(0, 0, view.width, view.height);
    this.overlays.drawWorld(view, this.openedMsg.bounds, this.overlayOptions());
    const m = this.overlays.clipFromWorld(view);
    this.trackLines.draw(m);
    // The measurement on top of everything (no depth test, so no depth written either).
    if (this.measure.length === 2) {
      gl.disable(gl.DEPTH_TEST);
      this.measureLines.draw(m);
      gl.enable(gl.DEPTH_TEST);
    }
    this.pointSets.draw(view, m);
    this.particles.draw(m);
    if (this.settings.showTrails.value) this.particles.drawTrails(m);
  }

  private drawLocal(view: ViewCamera): void {
    const gl = this.gl;
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    gl.depthMask(true);
    this.drawLocalOpaque(view);
    if (this.openedMsg) {
      gl.enable(gl.BLEND);
      gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
      gl.depthMask(false);
      this.overlays.drawAxisLabels(view, this.openedMsg.bounds, this.overlayOptions());
      gl.depthMask(true);
      gl.disable(gl.BLEND);
    }
  }

  /** Draws the whole picture into the canvas (frameCamera: with the shown frame's own
   * camera, exactly as the server rendered it; tests and benchmarks). */
  draw(opts: { frameCamera?: boolean } = {}): void {
    this.drawPicture(false, opts);
  }

  private drawPicture(byFrameLoop: boolean, opts: { frameCamera?: boolean } = {}): void {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    const bg = this.backgroundRgb;
    gl.clearColor(bg[0], bg[1], bg[2], 1);
    gl.clearDepth(1);
    gl.depthMask(true);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const shown = this.layer.shown;
    const dc = opts.frameCamera && shown ? { view: shown.camera, exact: true } : this.drawCamera();
    if (!dc) return;
    const { view, exact } = dc;
    const firstShow = !!shown && shown.msg.frame !== this.lastDrawnFrame;
    if (firstShow) this.timer.begin(shown!.msg.frame);
    const t0 = performance.now();
    const bounds = this.openedMsg?.bounds;
    if (this.isSemiTransparent()) {
      this.drawLocal(view);
      this.lastDrawKind = this.layer.draw(view, { writeDepth: false, exactCamera: exact, bounds });
    } else {
      this.lastDrawKind = this.layer.draw(view, { writeDepth: true, exactCamera: exact, bounds });
    }
    const mergeCpuMs = performance.now() - t0;
    if (firstShow) this.timer.end();
    if (!this.isSemiTransparent()) this.drawLocal(view);
    // The colour bar tells what the colours mean: the map, grey levels, or nothing.
    const coloring = valueColoring(this.confirmed.mode, this.openedMsg?.objects[this.object]?.kind, this.confirmed.color_field);
    const overlay = this.overlayOptions();
    const screen = {
      ...overlay,
      showColorBar: overlay.showColorBar && coloring !== 'none',
      colormap: coloring === 'grey' ? 'grayscale' as Colormap : overlay.colormap,
    };
    this.overlays.drawScreen(view, this.camera ? (2 * this.camera.halfHeightAtTarget()) / view.height : 0, screen);
    if (firstShow && shown) {
      this.lastDrawnFrame = shown.msg.frame;
      this.framesDisplayed++;
      const r = this.recordByFrame.get(shown.msg.frame);
      if (r) {
        r.displayed = true;
        r.mergeKind = this.lastDrawKind;
        if (!this.timer.available) r.mergeMs = mergeCpuMs;
      }
    }
    this.drawnSignal.dispatch({ view, kind: this.lastDrawKind, byFrameLoop });
  }

  // ---- Interaction --------------------------------------------------------------------

  orbit(yaw: number, pitch: number): void { this.camera?.orbit(yaw, pitch); }
  pan(dx: number, dy: number): void { this.camera?.pan(dx, dy); }
  zoom(f: number): void { this.camera?.zoom(f); }
  setProjection(kind: ProjectionKind): void { this.camera?.setKind(kind); }
  /** Slices by the near plane (a fraction of the bounds' depth; kept across view resets). */
  setNearCut(f: number): void {
    this.nearCut = f;
    this.camera?.setNearCut(f);
  }

  resetView(): void {
    if (!this.openedMsg) return;
    const [w, h] = this.viewport();
    const version = (this.camera?.version ?? 0) + 1;
    this.camera = OrbitCamera.fromMatrices(this.openedMsg.camera.modelview, this.openedMsg.camera.projection, w, h, this.openedMsg.bounds);
    this.camera.setNearCut(this.nearCut);
    this.camera.version = version + 1;
  }

  /** Shows exactly this camera (e.g. one seen earlier) until the camera is moved. */
  pinCamera(modelview: number[], projection: number[]): void {
    this.camera?.pin(modelview, projection);
  }

  // ---- Probes and stats ---------------------------------------------------------------

  /** The camera the picture is drawn with now (the one sent, while it is current). */
  currentView(): ViewCamera | null {
    return this.drawCamera()?.view ?? null;
  }

  /**
   * The local opaque geometry alone, drawn now with the current camera, at these viewport
   * pixels (x, y from the top): colour and linear depth (Infinity: nothing). Null before a
   * scene is open.
   */
  localGeometryAt(points: [number, number][]): { rgba: number[]; depth: number }[] | null {
    const view = this.currentView();
    if (!view) return null;
    this.localDepth.render(view, () => this.drawLocalOpaque(view));
    return points.map(([x, y]) => this.localDepth.readPixel(x, y));
  }

  /** Copies of each complete frame's tile messages, in the worker too (benchmarks). */
  keepTiles(on: boolean): void {
    this.pipeline.keepTiles = on;
    if (this.conn instanceof WorkerConnection) this.conn.keepTiles(on);
  }

  /** Sends text as is (tests of the server's answers to bad messages). */
  sendRaw(text: string): void {
    this.conn?.sendRaw(text);
  }

  bounds(): Bounds | null {
    return this.openedMsg?.bounds ?? null;
  }

  stats(): AppStats {
    const recent = this.records.slice(-20);
    const avg = (f: (r: FrameRecord) => number | undefined) => {
      const v = recent.map(f).filter((x): x is number => x !== undefined && Number.isFinite(x));
      return v.length ? v.reduce((a, b) => a + b, 0) / v.length : 0;
    };
    let bps = 0;
    if (this.bytesWindow.length > 1) {
      const [t0, b0] = this.bytesWindow[0];
      const [t1, b1] = this.bytesWindow[this.bytesWindow.length - 1];
      bps = t1 > t0 ? ((b1 - b0) * 1000) / (t1 - t0) : 0;
    }
    return {
      fps: this.fpsTimes.length,
      latencyMs: this.lastLatency,
      renderMs: this.layer.shown?.msg.render_ms ?? 0,
      bytesPerSecond: bps,
      decodeMs: avg((r) => r.decodeMs),
      workerDecodeMs: avg((r) => r.workerDecodeMs),
      uploadMs: avg((r) => r.uploadMs),
      mergeMs: avg((r) => r.mergeMs),
      framesReceived: this.pipeline.framesReceived,
      framesDisplayed: this.framesDisplayed,
      particles: this.particles.count,
      particleStepMs: this.particleStepMs,
    };
  }
}
