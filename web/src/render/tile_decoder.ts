// Tile decoding: the header, the depth inflated and expanded (fflate / fzstd), JPEG / PNG
// decoded with createImageBitmap. It runs in the session worker (session_worker.ts),
// which holds the WebSocket, so the main thread only uploads; with ?decode=main (or no
// workers) the same code runs on the main thread, images still decoded by
// createImageBitmap on the browser's decoder threads.
import {
  decodeColor, decodeDepth, decodeDepthSync, isEmptyTile, parseTileHeader, type TileCodecs, type TileHeader,
} from '../protocol/tile';
import { unzlibSync } from 'fflate';
import type { TransferredTile } from './session_worker_messages';

export interface DecodedGpuTile {
  header: TileHeader;
  color: Uint8Array | ImageBitmap | null;
  depth: Float32Array | null;
  empty: boolean;
  startedAt: number;
  endedAt: number;
  /** Main-thread time of the synchronous work (header, inflate / zstd, depth expansion). */
  cpuMs: number;
  /** Session worker time of the same work (0 when decoded on the main thread). */
  workerMs: number;
}

export interface TileDecoder {
  decode(data: ArrayBuffer): Promise<DecodedGpuTile>;
}

/** Image decoding options: the server's bytes unchanged (no premultiplication, no colour
 * management), so colour and alpha reach the texture exactly as encoded. */
export const kBitmapOptions: ImageBitmapOptions = { premultiplyAlpha: 'none', colorSpaceConversion: 'none' };

export const browserCodecs: TileCodecs<ImageBitmap> = {
  async decodeImage(bytes, mime) {
    return createImageBitmap(new Blob([bytes as BlobPart], { type: mime }), kBitmapOptions);
  },
  inflate: async (bytes) => unzlibSync(bytes),
  inflateSync: (bytes) => unzlibSync(bytes),
};

/** Decodes on the calling thread (the worker uses it too). */
export async function decodeTileHere(data: ArrayBuffer, codecs: TileCodecs<ImageBitmap> = browserCodecs): Promise<DecodedGpuTile> {
  const t0 = performance.now();
  const bytes = new Uint8Array(data);
  const header = parseTileHeader(bytes);
  const empty = isEmptyTile(header);
  // The image decode starts first (it runs elsewhere); the depth work runs meanwhile.
  const colorPromise = decodeColor(bytes, header, codecs);
  const depthPromise = codecs.inflateSync
    ? Promise.resolve(decodeDepthSync(bytes, header, codecs.inflateSync))
    : decodeDepth(bytes, header, codecs.inflate);
  const cpuMs = performance.now() - t0;
  const [depth, color] = await Promise.all([depthPromise, colorPromise]);
  const c = color === null ? null : color.kind === 'raw' ? color.data : color.image;
  return { header, color: c, depth, empty, startedAt: t0, endedAt: performance.now(), cpuMs, workerMs: 0 };
}

export class MainThreadDecoder implements TileDecoder {
  constructor(private readonly codecs: TileCodecs<ImageBitmap> = browserCodecs) {}
  decode(data: ArrayBuffer): Promise<DecodedGpuTile> {
    return decodeTileHere(data, this.codecs);
  }
}

/** A tile decoded in the session worker, on the main thread (epoch ms to performance.now()). */
export function fromTransferred(t: TransferredTile): DecodedGpuTile {
  const color = t.bitmap ?? (t.rawColor && t.buffer ? new Uint8Array(t.buffer, t.rawColor.offset, t.rawColor.length) : null);
  const origin = performance.timeOrigin;
  return {
    header: t.header, color, depth: t.depth, empty: t.empty,
    startedAt: t.arrivedAt - origin, endedAt: t.endedAt - origin, cpuMs: 0, workerMs: t.cpuMs,
  };
}
