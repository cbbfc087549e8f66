// set_params, one request at a time: the one queue for render parameters, whoever asks
// (the controls, the test hook, the console). While a request is unanswered, later
// changes for an object merge into that object's next request, so a dragged slider sends
// at most one request per round trip and its last value always arrives. Waiting requests
// go out in the order their objects first asked. The server answers each set_params in
// order (`params`, or an `error` whose request is set_params), and only one is ever
// unanswered, so an answer always belongs to the request in flight.
import type { ObjectParams } from '../protocol/messages';

/** Sends one set_params: undefined when it went out, else why not (the callers' error). */
export type SendParams = (params: ObjectParams, object: number) => string | undefined;

export interface SentParams {
  params: ObjectParams;
  object: number;
}

interface Request extends SentParams {
  waiters: { resolve: () => void; reject: (e: Error) => void }[];
  /** False once another scene opened: the answer then says nothing about its object. */
  current: boolean;
}

export class ParamsQueue {
  /** Requests not sent yet, at most one per object, in the order of their first change. */
  private readonly waiting = new Map<number, Request>();
  private inFlight: Request | null = null;

  constructor(private readonly send: SendParams) {}

  /**
   * Merges params into the object's next request and sends it if nothing is unanswered.
   * Resolves when the server confirms the request that carried them, rejects with its
   * error (or with why it was not sent).
   */
  request(params: ObjectParams, object = 0): Promise<void> {
    return new Promise((resolve, reject) => {
      let r = this.waiting.get(object);
      if (!r) {
        r = { params: {}, object, waiters: [], current: true };
        this.waiting.set(object, r);
      }
      r.params = { ...r.params, ...params };
      r.waiters.push({ resolve, reject });
      this.flush();
    });
  }

  /**
   * Sends the oldest waiting request unless one is unanswered. A request the sender
   * refuses is rejected at once and the next one goes out.
   */
  flush(): void {
    while (!this.inFlight) {
      const next = this.waiting.values().next();
      if (next.done) return;
      const r = next.value;
      this.waiting.delete(r.object);
      const refused = this.send(r.params, r.object);
      if (refused === undefined) {
        this.inFlight = r;
        return;
      }
      for (const w of r.waiters) w.reject(new Error(refused));
    }
  }

  /**
   * The server answered `params`: resolves the request in flight and returns what it set
   * (null if none was in flight, or it was sent before the scene changed). The next
   * request goes out on flush(), so what the answer causes is sent first.
   */
  answered(): SentParams | null {
    const r = this.take();
    if (!r) return null;
    for (const w of r.waiters) w.resolve();
    return r.current ? { params: r.params, object: r.object } : null;
  }

  /** The server refused the request in flight (message: its error as a sentence); next on flush(). */
  failed(message: string): void {
    const r = this.take();
    if (r) for (const w of r.waiters) w.reject(new Error(message));
  }

  /**
   * Another scene opened: the answer to the request in flight will confirm nothing about
   * the new scene's object. Waiting requests still go out.
   */
  sceneChanged(): void {
    if (this.inFlight) this.inFlight.current = false;
  }

  /** Whether a request is unanswered. */
  get unanswered(): boolean {
    return this.inFlight !== null;
  }

  /** Requests waiting to be sent. */
  get waitingCount(): number {
    return this.waiting.size;
  }

  private take(): Request | null {
    const r = this.inFlight;
    this.inFlight = null;
    return r;
  }
}
