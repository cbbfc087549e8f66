// Observable state: values that tell their watchers when they change. After Neuroglancer's
// trackable values: whoever changes a setting just sets it, whoever depends on it
// (a redraw, a geometry rebuild, a checkbox) subscribes, and nobody bumps a version
// counter by hand. Everything here runs on the page's main thread.

export type Unsubscribe = () => void;

/** Something to listen to: fn runs on each dispatch until the returned function is called. */
export interface Subscribable<A extends unknown[]> {
  subscribe(fn: (...args: A) => void): Unsubscribe;
}

/** A value that can be read and watched but not set (handed out read-only). */
export interface Watchable<T> extends Subscribable<[value: T, previous: T]> {
  readonly value: T;
}

/** Listeners called in the order they subscribed. */
export class Signal<A extends unknown[] = []> implements Subscribable<A> {
  private listeners: ((...args: A) => void)[] = [];

  subscribe(fn: (...args: A) => void): Unsubscribe {
    // A wrapper per subscription: the same function subscribed twice is two listeners,
    // and each unsubscribe removes its own.
    const listener = (...args: A) => fn(...args);
    this.listeners = [...this.listeners, listener];
    return () => { this.listeners = this.listeners.filter((l) => l !== listener); };
  }

  /**
   * Calls the listeners subscribed now. The list is replaced, never changed in place, so a
   * listener may unsubscribe (itself or others) or subscribe while a dispatch runs: the
   * running dispatch still calls the listeners it started with.
   */
  dispatch(...args: A): void {
    for (const l of this.listeners) l(...args);
  }

  get listenerCount(): number {
    return this.listeners.length;
  }
}

/** A value with change notification: set() tells the subscribers only if the value changed. */
export class Setting<T> implements Watchable<T> {
  private current: T;
  private readonly changed = new Signal<[T, T]>();

  /** equals decides "unchanged" (default Object.is: objects compare by identity). */
  constructor(initial: T, private readonly equals: (a: T, b: T) => boolean = Object.is) {
    this.current = initial;
  }

  get value(): T {
    return this.current;
  }

  /** Sets the value; notifies (value, previous) and returns true if it changed. */
  set(value: T): boolean {
    const previous = this.current;
    if (this.equals(previous, value)) return false;
    this.current = value;
    this.changed.dispatch(value, previous);
    return true;
  }

  subscribe(fn: (value: T, previous: T) => void): Unsubscribe {
    return this.changed.subscribe(fn);
  }
}

/** Calls fn (without arguments) after a change of any of sources; one unsubscribe for all. */
export function watchAll(sources: readonly { subscribe(fn: () => void): Unsubscribe }[], fn: () => void): Unsubscribe {
  const stops = sources.map((s) => s.subscribe(() => fn()));
  return () => { for (const stop of stops) stop(); };
}
