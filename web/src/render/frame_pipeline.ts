// Frames from the wire to the GPU, in order. A `frame` message is followed by exactly
// `tiles` binary messages. Each tile's decoding starts when it arrives (JPEG / PNG via
// createImageBitmap, off the main thread; depth inflated with fflate or fzstd, on it), so
// tiles decode while later ones arrive; uploads happen in frame order into the back
// picture, and the frame is committed (shown) when its last tile is uploaded.
//
// Deflate: DecompressionStream('deflate') works (tests use it in Node) but costs ~1.5 ms
// per 64x64 tile in Chromium (a stream, a Blob and a Response per tile, several thread
// hops), 47 ms for a 30-tile frame; fflate's synchronous unzlib takes ~0.1 ms per tile.
import {
  decodeColor, decodeDepth, decodeDepthSync, inflateWithStreams, isEmptyTile, parseTileHeader, type TileCodecs, type TileHeader,
} from '../protocol/tile';
import type { FrameMsg } from '../protocol/messages';
import { unzlibSync } from 'fflate';
import type { ServerLayer, ShownFrame } from './server_layer';

interface DecodedGpuTile {
  header: TileHeader;
  color: Uint8Array | ImageBitmap | null;
  depth: Float32Array | null;
  empty: boolean;
  startedAt: number;
  endedAt: number;
  /** Main-thread time of the synchronous work: header, inflate / zstd, depth expansion. */
  cpuMs: number;
}

interface FrameJob {
  msg: FrameMsg;
  arrivedAt: number;
  tiles: Promise<DecodedGpuTile>[];
  lastTileAt: number;
  allReceived: Promise<void>;
  resolveReceived: () => void;
}

export interface FrameTiming {
  frame: number;
  seq: number;
  quality: string;
  tiles: number;
  /** Main-thread decode time of the frame's tiles (depth decompression and expansion). */
  decodeMs: number;
  /** Wall time in which tile decodes were outstanding (first start to last end; image
   * decoding runs on other threads meanwhile). */
  decodeWallMs: number;
  /** Sum of the tiles' individual decode times (they overlap). */
  decodeSumMs: number;
  uploadMs: number;
  /** From the frame message to its commit. */
  assembleMs: number;
  /** From the last tile's arrival to the commit: what the client adds after the network. */
  afterLastTileMs: number;
  bytes: number;
}

export const browserCodecs: TileCodecs<ImageBitmap> = {
  async decodeImage(bytes, mime) {
    const blob = new Blob([bytes as BlobPart], { type: mime });
    return createImageBitmap(blob, { premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
  },
  inflate: async (bytes) => unzlibSync(bytes),
  inflateSync: (bytes) => unzlibSync(bytes),
};

/** The same with the platform's DecompressionStream (?inflate=stream, for comparison). */
export const streamCodecs: TileCodecs<ImageBitmap> = { decodeImage: browserCodecs.decodeImage, inflate: inflateWithStreams };

export class FramePipeline {
  private receiving: FrameJob | null = null;
  private chain: Promise<void> = Promise.resolve();
  framesReceived = 0;
  framesCommitted = 0;
  /** The raw tile messages of the last complete frame (benchmarks replay them). */
  lastFrameTiles: ArrayBuffer[] = [];
  private currentTiles: ArrayBuffer[] = [];

  constructor(
    private readonly layer: ServerLayer,
    private readonly codecs: TileCodecs<ImageBitmap>,
    private readonly hooks: {
      onCommit(shown: ShownFrame, timing: FrameTiming): void;
      onError(text: string): void;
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
    this.chain = this.chain.then(() => this.apply(job)).catch((e) => this.hooks.onError(`frame ${msg.frame}: ${(e as Error).message}`));
  }

  /** A binary tile message of the frame being received. */
  onTile(data: ArrayBuffer): void {
    const job = this.receiving;
    if (!job) {
      this.hooks.onError('a tile arrived outside a frame');
      return;
    }
    job.tiles.push(this.decode(data));
    job.lastTileAt = performance.now();
    this.currentTiles.push(data);
    if (job.tiles.length === job.msg.tiles) {
      this.lastFrameTiles = this.currentTiles;
      this.receiving = null;
      job.resolveReceived();
    }
  }

  async decode(data: ArrayBuffer): Promise<DecodedGpuTile> {
    const t0 = performance.now();
    const bytes = new Uint8Array(data);
    const header = parseTileHeader(bytes);
    const empty = isEmptyTile(header);
    // The image decode starts first (it runs elsewhere); the depth work runs meanwhile.
    const colorPromise = decodeColor(bytes, header, this.codecs);
    const inflateSync = this.codecs.inflateSync;
    const depthPromise = inflateSync
      ? Promise.resolve(decodeDepthSync(bytes, header, inflateSync))
      : decodeDepth(bytes, header, this.codecs.inflate);
    const cpuMs = performance.now() - t0;
    const [depth, color] = await Promise.all([depthPromise, colorPromise]);
    const c = color === null ? null : color.kind === 'raw' ? color.data : color.image;
    return { header, color: c, depth, empty, startedAt: t0, endedAt: performance.now(), cpuMs };
  }

  private async apply(job: FrameJob): Promise<void> {
    await job.allReceived;
    const tiles = await Promise.all(job.tiles);
    const t0 = performance.now();
    this.layer.beginFrame(job.msg);
    let bytes = 0;
    for (const t of tiles) {
      if (t.header.frame !== job.msg.frame) throw new Error(`tile of frame ${t.header.frame} inside frame ${job.msg.frame}`);
      this.layer.uploadTile(t.header, t.color, t.depth, t.empty);
      bytes += t.header.colorBytes + t.header.depthBytes + t.header.headerBytes;
      if (typeof ImageBitmap !== 'undefined' && t.color instanceof ImageBitmap) t.color.close();
    }
    const shown = this.layer.commit();
    const t1 = performance.now();
    this.framesCommitted++;
    const decodeSumMs = tiles.reduce((s, t) => s + (t.endedAt - t.startedAt), 0);
    const decodeMs = tiles.reduce((s, t) => s + t.cpuMs, 0);
    const decodeWallMs = tiles.length ? Math.max(...tiles.map((t) => t.endedAt)) - Math.min(...tiles.map((t) => t.startedAt)) : 0;
    this.hooks.onCommit(shown, {
      frame: job.msg.frame, seq: job.msg.seq, quality: job.msg.quality, tiles: tiles.length,
      decodeMs, decodeWallMs, decodeSumMs, uploadMs: t1 - t0, assembleMs: t1 - job.arrivedAt,
      afterLastTileMs: t1 - job.lastTileAt, bytes,
    });
  }
}
