// The WebSocket session: JSON text messages and binary tiles, bytes counted for stats.
import { checkClientMessage, kSubprotocol, parseServerMessage, type ServerMsg } from './messages';

export interface ConnectionEvents {
  onOpen(): void;
  onMessage(m: ServerMsg): void;
  onBinary(data: ArrayBuffer): void;
  onClose(reason: string): void;
  /** A message we were about to send failed the client-side check (not sent). */
  onLocalError(text: string): void;
}

export class Connection {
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
        this.events.onBinary(e.data as ArrayBuffer);
      }
    };
    ws.onclose = (e) => this.events.onClose(e.reason || `connection closed (code ${e.code})`);
    ws.onerror = () => { /* onclose follows with the code */ };
    this.ws = ws;
  }

  get open(): boolean {
    return this.ws?.readyState === WebSocket.OPEN;
  }

  /** Sends a JSON message after the client-side check; false if refused or not connected. */
  send(m: Record<string, unknown>): boolean {
    const err = checkClientMessage(m);
    if (err) {
      this.events.onLocalError(`not sent: ${err.message}`);
      return false;
    }
    if (!this.open) return false;
    const text = JSON.stringify(m);
    this.bytesSent += text.length;
    this.ws!.send(text);
    return true;
  }

  /** Sends raw JSON text, unchecked (tests that provoke server errors). */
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
