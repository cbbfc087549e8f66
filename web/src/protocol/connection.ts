// The WebSocket session: JSON text messages and binary tiles, bytes counted for stats.
//
// Two implementations of one interface:
//  - WorkerConnection (default): the socket lives in the session worker, which decodes
//    the tiles and hands over each frame with its decoded tiles (render/session_worker.ts);
//  - Connection (?decode=main, or no workers): the socket on the main thread, tiles
//    passed on raw (onBinary) for the main-thread decoder.
import { checkClientMessage, kSubprotocol, parseServerMessage, type FrameMsg, type ServerMsg } from './messages';
import type { FromWorker, ToWorker } from '../render/session_worker_messages';
import { fromTransferred, type DecodedGpuTile } from '../render/tile_decoder';
import { isTracksMessage } from './tracks';
import { isParticlesMessage } from './particles';
import { isSliceMessage } from './slice';

/** A frame whose tiles were decoded off the main thread. */
export interface DecodedFrame {
  tiles: DecodedGpuTile[];
  /** performance.now() (main thread's clock) of the frame message and of its last tile. */
  arrivedAt: number;
  lastTileAt: number;
  /** Main-thread time spent taking the frame over (parsing its message, wrapping tiles). */
  mainMs: number;
  /** Copies of the raw tile messages, when asked for (keepTiles). */
  raw?: ArrayBuffer[];
}

export interface ConnectionEvents {
  onOpen(): void;
  onMessage(m: ServerMsg): void;
  /** A raw tile (Connection only). */
  onBinary(data: ArrayBuffer): void;
  /** A binary tracks message (the answer to `trace`, protocol/tracks.ts), on either path. */
  onTracks?(data: ArrayBuffer): void;
  /** A binary particles message (the answer to `get_particles`, protocol/particles.ts), on either path. */
  onParticles?(data: ArrayBuffer): void;
  onSlice?(data: ArrayBuffer): void;
  /** A frame with its decoded tiles (WorkerConnection only; frames skip onMessage). */
  onDecodedFrame?(m: FrameMsg, frame: DecodedFrame): void;
  onClose(reason: string): void;
  /** A message we were about to send failed the client-side check (not sent), or the
   * worker reported a broken message. */
  onLocalError(text: string): void;
}

export interface SessionConnection {
  readonly kind: 'main' | 'worker';
  readonly url: string;
  /** The session worker failed (WorkerConnection): the caller may fall back to Connection. */
  readonly workerFailed?: boolean;
  readonly open: boolean;
  bytesReceived: number;
  bytesSent: number;
  connect(): void;
  /** Sends a JSON message after the client-side check; false if refused or not connected. */
  send(m: Record<string, unknown>): boolean;
  /** Sends raw JSON text, unchecked (tests that provoke server errors). */
  sendRaw(text: string): void;
  sendBinary(data: ArrayBuffer): boolean;
  close(): void;
}

/** The client-side check; reports and returns null when the message must not go out. */
function checkedText(m: Record<string, unknown>, events: ConnectionEvents): string | null {
  const err = checkClientMessage(m);
  if (err) {
    events.onLocalError(`not sent: ${err.message}`);
    return null;
  }
  return JSON.stringify(m);
}

export class Connection implements SessionConnection {
  readonly kind = 'main' as const;
  private ws: WebSocket | null = null;
  bytesReceived = 0;
  bytesSent = 0;

  constructor(readonly url: string, private readonly events: ConnectionEvents) {}

  connect(): void {
    const ws = new WebSocket(this.url, kSubprotocol);
    ws.binaryType = 'arraybuffer';
    ws.onopen = () => this.events.onOpen();
    ws.onmessage = (e: MessageEvent) => {
      if (typeof e.data === 'string') {
        this.bytesReceived += e.data.length;
        let m: ServerMsg;
        try {
          m = parseServerMessage(e.data);
        } catch (err) {
          this.events.onLocalError(`unreadable server message: ${(err as Error).message}`);
          return;
        }
        this.events.onMessage(m);
      } else {
        this.bytesReceived += (e.data as ArrayBuffer).byteLength;
        if (isTracksMessage(e.data as ArrayBuffer)) this.events.onTracks?.(e.data as ArrayBuffer);
        else if (isParticlesMessage(e.data as ArrayBuffer)) this.events.onParticles?.(e.data as ArrayBuffer);
        else if (isSliceMessage(e.data as ArrayBuffer)) this.events.onSlice?.(e.data as ArrayBuffer);
        else this.events.onBinary(e.data as ArrayBuffer);
      }
    };
    ws.onclose = (e) => this.events.onClose(e.reason || `connection closed (code ${e.code})`);
    ws.onerror = () => { /* onclose follows with the code */ };
    this.ws = ws;
  }

  get open(): boolean {
    return this.ws?.readyState === WebSocket.OPEN;
  }

  send(m: Record<string, unknown>): boolean {
    const text = checkedText(m, this.events);
    if (text === null || !this.open) return false;
    this.bytesSent += text.length;
    this.ws!.send(text);
    return true;
  }

  sendRaw(text: string): void {
    if (this.open) this.ws!.send(text);
  }

  sendBinary(data: ArrayBuffer): boolean {
    if (!this.open) return false;
    this.bytesSent += data.byteLength;
    this.ws!.send(data);
    return true;
  }

  close(): void {
    this.ws?.close();
  }
}

export class WorkerConnection implements SessionConnection {
  readonly kind = 'worker' as const;
  workerFailed = false;
  private readonly worker: Worker;
  private isOpen = false;
  bytesReceived = 0;
  bytesSent = 0;

  constructor(readonly url: string, private readonly events: ConnectionEvents) {
    this.worker = new Worker(new URL('../render/session_worker.ts', import.meta.url), { type: 'module' });
    this.worker.onmessage = (e: MessageEvent<FromWorker>) => this.onWorker(e.data);
    this.worker.onerror = (e) => {
      this.isOpen = false;
      this.workerFailed = true;
      this.events.onClose(`the session worker failed: ${e.message || 'it could not start'}`);
    };
  }

  private post(m: ToWorker, transfer: Transferable[] = []): void {
    this.worker.postMessage(m, transfer);
  }

  connect(): void {
    this.post({ op: 'connect', url: this.url, protocol: kSubprotocol });
  }

  private onWorker(m: FromWorker): void {
    switch (m.ev) {
      case 'open':
        this.isOpen = true;
        this.events.onOpen();
        break;
      case 'close':
        this.isOpen = false;
        this.events.onClose(m.reason);
        break;
      case 'error':
        this.events.onLocalError(m.text);
        break;
      case 'tracks':
        this.bytesReceived += m.data.byteLength;
        if (isParticlesMessage(m.data)) this.events.onParticles?.(m.data);
        else if (isSliceMessage(m.data)) this.events.onSlice?.(m.data);
        else this.events.onTracks?.(m.data);
        break;
      case 'message':
      case 'frame': {
        const t0 = performance.now();
        this.bytesReceived += m.bytes;
        let msg: ServerMsg;
        try {
          msg = parseServerMessage(m.text);
        } catch (err) {
          this.events.onLocalError(`unreadable server message: ${(err as Error).message}`);
          return;
        }
        if (m.ev === 'message' || msg.type !== 'frame') {
          this.events.onMessage(msg);
          return;
        }
        const tiles = m.tiles.map(fromTransferred);
        const origin = performance.timeOrigin;
        this.events.onDecodedFrame?.(msg, {
          tiles, arrivedAt: m.arrivedAt - origin, lastTileAt: m.lastTileAt - origin, mainMs: performance.now() - t0, raw: m.raw,
        });
        break;
      }
    }
  }

  get open(): boolean {
    return this.isOpen;
  }

  send(m: Record<string, unknown>): boolean {
    const text = checkedText(m, this.events);
    if (text === null || !this.open) return false;
    this.bytesSent += text.length;
    this.post({ op: 'send', text });
    return true;
  }

  sendRaw(text: string): void {
    if (this.open) this.post({ op: 'send', text });
  }

  sendBinary(data: ArrayBuffer): boolean {
    if (!this.open) return false;
    this.bytesSent += data.byteLength;
    this.post({ op: 'sendBinary', data }, [data]);
    return true;
  }

  close(): void {
    this.post({ op: 'close' });
  }

  keepTiles(on: boolean): void {
    this.post({ op: 'keepTiles', on });
  }
}
