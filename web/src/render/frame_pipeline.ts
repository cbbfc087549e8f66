// Frames from the wire to the GPU, in order. A `frame` message is followed by exactly
// `tiles` binary messages. Each tile's decoding starts when it arrives, so tiles decode
// while later ones arrive: in the session worker, which hands over whole decoded frames
// (onDecodedFrame), or on the main thread (onFrame + onTile, ?decode=main). A frame whose
// tiles are all decoded waits in `ready`; the frame loop uploads it and shows it (commit) at the
// start of a displayed frame (uploadReady), one frame per displayed frame, so that every
// frame the server sends is on screen at least once. Frames are deltas (unchanged tiles
// are not resent), so none may be skipped: when more than kMaxReady wait (the server is
// faster than the display), the older ones are uploaded in the same displayed frame and
// only the newest of them is shown, which bounds the added latency.
//
// Deflate: DecompressionStream('deflate') works (tests use it in Node) but costs ~1.5 ms
// per 64x64 tile in Chromium (a stream, a Blob and a Response per tile, several thread
// hops), 47 ms for a 30-tile frame; fflate's synchronous unzlib takes ~0.1 ms per tile.
import { inflateWithStreams, type TileCodecs } from '../protocol/tile';
import type { FrameMsg } from '../protocol/messages';
import type { ServerLayer, ShownFrame } from './server_layer';
import { browserCodecs, type DecodedGpuTile, type TileDecoder } from './tile_decoder';
import type { DecodedFrame } from '../protocol/connection';

export { browserCodecs };

interface FrameJob {
  msg: FrameMsg;
  arrivedAt: number;
  tiles: Promise<DecodedGpuTile>[];
  lastTileAt: number;
  allReceived: Promise<void>;
  resolveReceived: () => void;
}

interface ReadyFrame {
  job: FrameJob;
  tiles: DecodedGpuTile[];
  readyAt: number;
}

/** Frames decoded and waiting beyond this many are uploaded together (latency bound). */
const kMaxReady = 2;

export interface FrameTiming {
  frame: number;
  seq: number;
  quality: string;
  tiles: number;
  /** Main-thread decode time of the frame's tiles (with the worker: taking the frame over). */
  decodeMs: number;
  /** Worker time of the tiles' synchronous decode work (depth), 0 on the main thread. */
  workerDecodeMs: number;
  /** Wall time in which tile decodes were outstanding (first start to last end; image
   * decoding runs on other threads meanwhile). */
  decodeWallMs: number;
  /** Sum of the tiles' individual decode times (they overlap). */
  decodeSumMs: number;
  /** texSubImage2D calls of the frame's tiles (and the copy of unchanged ones). */
  uploadMs: number;
  /** From the frame message to its commit. */
  assembleMs: number;
  /** From the last tile's arrival to the commit: what the client adds after the network. */
  afterLastTileMs: number;
  /** From "all tiles decoded" to the commit: the wait for a displayed frame. */
  waitMs: number;
  /** Committed in the same displayed frame as a newer one (never on screen). */
  superseded: boolean;
  /** performance.now() when the frame message arrived, and when it was committed. */
  arrivedAt: number;
  committedAt: number;
  bytes: number;
}

/** The platform's DecompressionStream instead of fflate (?inflate=stream, for comparison). */
export const streamCodecs: TileCodecs<ImageBitmap> = { decodeImage: browserCodecs.decodeImage, inflate: inflateWithStreams };

export class FramePipeline {
  private receiving: FrameJob | null = null;
  private chain: Promise<void> = Promise.resolve();
  private readonly ready: ReadyFrame[] = [];
  framesReceived = 0;
  framesCommitted = 0;
  framesSuperseded = 0;
  /** Keep copies of the last complete frame's tile messages (benchmarks replay them;
   * main-thread decoding only: the worker's tiles never reach the main thread raw). */
  keepTiles = false;
  lastFrameTiles: ArrayBuffer[] = [];
  private currentTiles: ArrayBuffer[] = [];
  /** Tests: while set, decoded frames wait in `ready` and the shown picture stays (so a
   * test can move the camera and read the reprojection); they are shown once it clears. */
  hold = false;
  /** Bumped when a frame starts over (new scene / stream): queued frames are dropped. */
  private generation = 0;

  constructor(
    private readonly layer: ServerLayer,
    readonly decoder: TileDecoder,
    private readonly hooks: {
      onCommit(shown: ShownFrame, timing: FrameTiming): void;
      onError(text: string): void;
      /** A frame is ready to show (the app may want to draw outside its idle state). */
      onReady?(): void;
    },
  ) {}

  /** A `frame` message: its tiles follow. */
  onFrame(msg: FrameMsg): void {
    if (this.receiving) this.hooks.onError(`frame ${msg.frame} began before frame ${this.receiving.msg.frame} had all its tiles`);
    let resolveReceived!: () => void;
    const allReceived = new Promise<void>((r) => { resolveReceived = r; });
    const job: FrameJob = { msg, arrivedAt: performance.now(), tiles: [], lastTileAt: performance.now(), allReceived, resolveReceived };
    this.framesReceived++;
    this.currentTiles = [];
    if (msg.tiles === 0) resolveReceived();
    else this.receiving = job;
    const generation = this.generation;
    this.chain = this.chain.then(() => this.collect(job, generation)).catch((e) => this.hooks.onError(`frame ${msg.frame}: ${(e as Error).message}`));
  }

  /** A binary tile message of the frame being received. */
  onTile(data: ArrayBuffer): void {
    const job = this.receiving;
    if (!job) {
      this.hooks.onError('a tile arrived outside a frame');
      return;
    }
    if (this.keepTiles) this.currentTiles.push(data.slice(0));
    job.tiles.push(this.decoder.decode(data));
    job.lastTileAt = performance.now();
    if (job.tiles.length === job.msg.tiles) {
      if (this.keepTiles) this.lastFrameTiles = this.currentTiles;
      this.receiving = null;
      job.resolveReceived();
    }
  }

  /** A frame decoded by the session worker (frames come in order). */
  onDecodedFrame(msg: FrameMsg, frame: DecodedFrame): void {
    this.framesReceived++;
    const job: FrameJob = {
      msg, arrivedAt: frame.arrivedAt, tiles: [], lastTileAt: frame.lastTileAt, allReceived: Promise.resolve(), resolveReceived: () => {},
    };
    if (frame.raw) this.lastFrameTiles = frame.raw;
    const t = frame.tiles;
    if (t.length !== msg.tiles) this.hooks.onError(`frame ${msg.frame} came with ${t.length} of its ${msg.tiles} tiles`);
    for (const tile of t) {
      if (tile.header.frame !== msg.frame) {
        this.hooks.onError(`frame ${msg.frame}: tile of frame ${tile.header.frame} inside frame ${msg.frame}`);
        closeBitmaps(t);
        return;
      }
    }
    // The main thread's share of the decode: taking the frame over.
    if (t.length) t[0] = { ...t[0], cpuMs: frame.mainMs };
    this.ready.push({ job, tiles: t, readyAt: performance.now() });
    this.hooks.onReady?.();
  }

  /** Waits for a frame's tiles (in order with the frames before it) and queues it. */
  private async collect(job: FrameJob, generation: number): Promise<void> {
    await job.allReceived;
    const tiles = await Promise.all(job.tiles);
    for (const t of tiles) {
      if (t.header.frame !== job.msg.frame) throw new Error(`tile of frame ${t.header.frame} inside frame ${job.msg.frame}`);
    }
    if (generation !== this.generation) {
      closeBitmaps(tiles);
      return;
    }
    this.ready.push({ job, tiles, readyAt: performance.now() });
    this.hooks.onReady?.();
  }

  get readyFrames(): number {
    return this.ready.length;
  }

  /** Drops frames not yet shown (the layer starts from an empty picture). */
  reset(): void {
    this.generation++;
    for (const r of this.ready.splice(0)) closeBitmaps(r.tiles);
  }

  /**
   * Called by the frame loop before drawing: uploads and shows the oldest ready frame,
   * and the ones before the newest kMaxReady - 1 if more wait. Returns frames committed.
   */
  uploadReady(): number {
    if (this.hold) return 0;
    let n = 0;
    while (this.ready.length > 0 && (n === 0 || this.ready.length >= kMaxReady)) {
      const r = this.ready.shift()!;
      const superseded = this.ready.length >= kMaxReady;
      try {
        this.upload(r, superseded);
      } catch (e) {
        this.hooks.onError(`frame ${r.job.msg.frame}: ${(e as Error).message}`);
      } finally {
        closeBitmaps(r.tiles);
      }
      n++;
    }
    return n;
  }

  private upload(r: ReadyFrame, superseded: boolean): void {
    const { job, tiles } = r;
    const t0 = performance.now();
    this.layer.beginFrame(job.msg);
    let bytes = 0;
    for (const t of tiles) {
      this.layer.uploadTile(t.header, t.color, t.depth, t.empty);
      bytes += t.header.colorBytes + t.header.depthBytes + t.header.headerBytes;
    }
    const shown = this.layer.commit();
    const t1 = performance.now();
    this.framesCommitted++;
    if (superseded) this.framesSuperseded++;
    const decodeSumMs = tiles.reduce((s, t) => s + (t.endedAt - t.startedAt), 0);
    const decodeMs = tiles.reduce((s, t) => s + t.cpuMs, 0);
    const workerDecodeMs = tiles.reduce((s, t) => s + t.workerMs, 0);
    const decodeWallMs = tiles.length ? Math.max(...tiles.map((t) => t.endedAt)) - Math.min(...tiles.map((t) => t.startedAt)) : 0;
    this.hooks.onCommit(shown, {
      frame: job.msg.frame, seq: job.msg.seq, quality: job.msg.quality, tiles: tiles.length,
      decodeMs, workerDecodeMs, decodeWallMs, decodeSumMs, uploadMs: t1 - t0, assembleMs: t1 - job.arrivedAt,
      afterLastTileMs: t1 - job.lastTileAt, waitMs: t0 - r.readyAt, superseded, bytes,
      arrivedAt: job.arrivedAt, committedAt: t1,
    });
  }
}

function closeBitmaps(tiles: DecodedGpuTile[]): void {
  if (typeof ImageBitmap === 'undefined') return;
  for (const t of tiles) if (t.color instanceof ImageBitmap) t.color.close();
}
