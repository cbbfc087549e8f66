// What the main thread and the session worker (src/render/session_worker.ts) say to each
// other. Times are epoch milliseconds (performance.timeOrigin + performance.now()): the
// two threads' performance.now() have different origins.
import type { TileHeader } from '../protocol/tile';

export type ToWorker =
  | { op: 'connect'; url: string; protocol: string }
  | { op: 'send'; text: string }
  | { op: 'sendBinary'; data: ArrayBuffer }
  | { op: 'close' }
  /** Send copies of each frame's raw tile messages along (benchmarks replay them). */
  | { op: 'keepTiles'; on: boolean };

/** A decoded tile as it crosses to the main thread (buffers and bitmaps transferred). */
export interface TransferredTile {
  header: TileHeader;
  empty: boolean;
  bitmap?: ImageBitmap;
  /** The tile message itself; raw colour is a view into it. */
  buffer?: ArrayBuffer;
  rawColor?: { offset: number; length: number };
  depth: Float32Array | null;
  /** Worker time of the synchronous decode work (header, depth), ms. */
  cpuMs: number;
  /** Epoch ms: the tile arrived, its decoding ended (image included). */
  arrivedAt: number;
  endedAt: number;
}

export type FromWorker =
  | { ev: 'open' }
  /** A JSON message other than a frame, in arrival order. */
  | { ev: 'message'; text: string; bytes: number }
  /** A frame message with its tiles, all decoded, in arrival order. */
  | { ev: 'frame'; text: string; tiles: TransferredTile[]; arrivedAt: number; lastTileAt: number; bytes: number; raw?: ArrayBuffer[] }
  /** A binary tracks or particles message (protocol/tracks.ts, particles.ts), in arrival order, its buffer transferred. */
  | { ev: 'tracks'; data: ArrayBuffer }
  | { ev: 'close'; reason: string }
  | { ev: 'error'; text: string };
