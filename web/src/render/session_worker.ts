// The session worker: holds the WebSocket, decodes every tile as it arrives (depth with
// fflate / fzstd, JPEG / PNG with createImageBitmap) and hands the main thread each frame
// message together with its decoded tiles in one message (bitmaps and arrays transferred).
// The main thread then has one event per frame instead of one per tile and per decode,
// and does no decoding at all. JSON messages pass through as text, in arrival order: a
// message after a frame waits until that frame's tiles are decoded.
//
// Thread contract: everything here runs on the worker's thread; the main thread talks to
// it only by messages (session_worker_messages.ts).
import { ColorEncoding, isEmptyTile } from '../protocol/tile';
import { decodeTileHere, type DecodedGpuTile } from './tile_decoder';
import type { FromWorker, ToWorker, TransferredTile } from './session_worker_messages';
import { isTracksMessage } from '../protocol/tracks';
import { isParticlesMessage } from '../protocol/particles';
import { isSliceMessage } from '../protocol/slice';

interface WorkerScope {
  onmessage: ((e: MessageEvent<ToWorker>) => void) | null;
  postMessage(message: FromWorker, transfer?: Transferable[]): void;
}
const scope = self as unknown as WorkerScope;
const epochMs = () => performance.timeOrigin + performance.now();

interface Slot {
  ready: boolean;
  message?: FromWorker;
  transfer?: Transferable[];
}

interface Receiving {
  slot: Slot;
  text: string;
  expected: number;
  arrivedAt: number;
  lastTileAt: number;
  bytes: number;
  tiles: Promise<TransferredTile>[];
  raw?: ArrayBuffer[];
}

let ws: WebSocket | null = null;
const out: Slot[] = [];
let receiving: Receiving | null = null;
let keepTiles = false;

function flush(): void {
  while (out.length && out[0].ready) {
    const s = out.shift()!;
    scope.postMessage(s.message!, s.transfer ?? []);
  }
}

function push(message: FromWorker, transfer?: Transferable[]): void {
  out.push({ ready: true, message, transfer });
  flush();
}

async function decode(data: ArrayBuffer): Promise<TransferredTile> {
  const arrivedAt = epochMs();
  const t: DecodedGpuTile = await decodeTileHere(data);
  const tile: TransferredTile = {
    header: t.header, empty: isEmptyTile(t.header), depth: t.depth, cpuMs: t.cpuMs, arrivedAt, endedAt: epochMs(), buffer: data,
  };
  if (t.color instanceof Uint8Array && t.header.color === ColorEncoding.Raw) tile.rawColor = { offset: t.color.byteOffset, length: t.color.byteLength };
  else if (t.color && !(t.color instanceof Uint8Array)) tile.bitmap = t.color;
  return tile;
}

function finishFrame(r: Receiving): void {
  Promise.all(r.tiles).then((tiles) => {
    const transfer: Transferable[] = [];
    for (const t of tiles) {
      if (t.buffer) transfer.push(t.buffer);
      if (t.depth) transfer.push(t.depth.buffer);
      if (t.bitmap) transfer.push(t.bitmap);
    }
    r.slot.message = { ev: 'frame', text: r.text, tiles, arrivedAt: r.arrivedAt, lastTileAt: r.lastTileAt, bytes: r.bytes, raw: r.raw };
    if (r.raw) transfer.push(...r.raw);
    r.slot.transfer = transfer;
  }, (e: Error) => {
    // The frame is lost; say why, in order.
    r.slot.message = { ev: 'error', text: `a tile of a frame could not be decoded: ${e.message}` };
  }).finally(() => {
    r.slot.ready = true;
    flush();
  });
}

function onText(text: string): void {
  let tiles = -1;
  if (text.includes('"frame"')) {
    try {
      const m = JSON.parse(text) as { type?: string; tiles?: number };
      if (m.type === 'frame' && typeof m.tiles === 'number') tiles = m.tiles;
    } catch { /* the main thread reports unreadable messages */ }
  }
  if (tiles < 0) {
    push({ ev: 'message', text, bytes: text.length });
    return;
  }
  if (receiving) push({ ev: 'error', text: `a frame began before the previous one had all its ${receiving.expected} tiles` });
  const slot: Slot = { ready: false };
  out.push(slot);
  const r: Receiving = { slot, text, expected: tiles, arrivedAt: epochMs(), lastTileAt: epochMs(), bytes: text.length, tiles: [], raw: keepTiles ? [] : undefined };
  if (tiles === 0) finishFrame(r);
  else receiving = r;
}

function onBinary(data: ArrayBuffer): void {
  const r = receiving;
  if (!r && (isTracksMessage(data) || isParticlesMessage(data) || isSliceMessage(data))) {
    push({ ev: 'tracks', data }, [data]);
    return;
  }
  if (!r) {
    push({ ev: 'error', text: 'a tile arrived outside a frame' });
    return;
  }
  r.raw?.push(data.slice(0));
  r.tiles.push(decode(data));
  r.lastTileAt = epochMs();
  r.bytes += data.byteLength;
  if (r.tiles.length === r.expected) {
    receiving = null;
    finishFrame(r);
  }
}

scope.onmessage = (e) => {
  const m = e.data;
  switch (m.op) {
    case 'connect': {
      ws = new WebSocket(m.url, m.protocol);
      ws.binaryType = 'arraybuffer';
      ws.onopen = () => push({ ev: 'open' });
      ws.onmessage = (ev: MessageEvent) => (typeof ev.data === 'string' ? onText(ev.data) : onBinary(ev.data as ArrayBuffer));
      ws.onclose = (ev) => push({ ev: 'close', reason: ev.reason || `connection closed (code ${ev.code})` });
      break;
    }
    case 'send':
      if (ws?.readyState === WebSocket.OPEN) ws.send(m.text);
      break;
    case 'sendBinary':
      if (ws?.readyState === WebSocket.OPEN) ws.send(m.data);
      break;
    case 'close':
      ws?.close();
      break;
    case 'keepTiles':
      keepTiles = m.on;
      break;
  }
};
