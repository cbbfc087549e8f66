// Observable settings: a change notifies once with (value, previous), an unchanged value
// notifies nobody, unsubscribing stops the calls (also from inside a dispatch), and
// watchAll fires for a change of any of its sources.
import { describe, expect, it } from 'vitest';
import { Setting, Signal, watchAll } from '../src/state/settings';
import { ViewSettings } from '../src/state/view_settings';

function recorder<T>() {
  const calls: [T, T][] = [];
  return { calls, fn: (value: T, previous: T) => { calls.push([value, previous]); } };
}

describe('Setting', () => {
  it('holds its initial value and notifies (value, previous) on a change', () => {
    const s = new Setting(3);
    const r = recorder<number>();
    s.subscribe(r.fn);
    expect(s.value).toBe(3);
    expect(s.set(5)).toBe(true);
    expect(s.value).toBe(5);
    expect(r.calls).toEqual([[5, 3]]);
    s.set(7);
    expect(r.calls).toEqual([[5, 3], [7, 5]]);
  });

  it('does not notify when the value is unchanged', () => {
    const s = new Setting(true);
    const r = recorder<boolean>();
    s.subscribe(r.fn);
    expect(s.set(true)).toBe(false);
    expect(r.calls).toEqual([]);
    const n = new Setting(Number.NaN); // Object.is: NaN is NaN
    let nCalls = 0;
    n.subscribe(() => nCalls++);
    n.set(Number.NaN);
    expect(nCalls).toBe(0);
  });

  it('compares with the equality it was given', () => {
    const sameItems = (a: number[], b: number[]) => a.length === b.length && a.every((v, i) => v === b[i]);
    const s = new Setting<number[]>([1, 2], sameItems);
    const r = recorder<number[]>();
    s.subscribe(r.fn);
    expect(s.set([1, 2])).toBe(false);
    expect(r.calls).toEqual([]);
    s.set([1, 3]);
    expect(r.calls).toEqual([[[1, 3], [1, 2]]]);
    // The default compares objects by identity: equal content is still a change.
    const byIdentity = new Setting<number[]>([1, 2]);
    let calls = 0;
    byIdentity.subscribe(() => calls++);
    byIdentity.set([1, 2]);
    expect(calls).toBe(1);
  });

  it('stops calling a listener once it unsubscribed, and only that one', () => {
    const s = new Setting('a');
    const first = recorder<string>(), second = recorder<string>();
    const stopFirst = s.subscribe(first.fn);
    s.subscribe(second.fn);
    s.set('b');
    stopFirst();
    stopFirst(); // twice is harmless
    s.set('c');
    expect(first.calls).toEqual([['b', 'a']]);
    expect(second.calls).toEqual([['b', 'a'], ['c', 'b']]);
  });

  it('calls listeners in subscription order; the same function twice is two listeners', () => {
    const s = new Setting(0);
    const order: string[] = [];
    const shared = () => order.push('shared');
    const stopOne = s.subscribe(shared);
    s.subscribe(() => order.push('other'));
    s.subscribe(shared);
    s.set(1);
    expect(order).toEqual(['shared', 'other', 'shared']);
    order.length = 0;
    stopOne();
    s.set(2);
    expect(order).toEqual(['other', 'shared']);
  });

  it('lets listeners unsubscribe or subscribe during a notification', () => {
    const s = new Setting(0);
    const seen: string[] = [];
    let stopLater = () => {};
    const stopSelf = s.subscribe((v) => { seen.push(`self ${v}`); stopSelf(); });
    s.subscribe((v) => {
      seen.push(`stopper ${v}`);
      stopLater();
      if (v === 1) s.subscribe((w) => seen.push(`late ${w}`));
    });
    stopLater = s.subscribe((v) => seen.push(`later ${v}`));
    s.set(1); // the running notification still reaches `later`, not `late`
    s.set(2);
    expect(seen).toEqual(['self 1', 'stopper 1', 'later 1', 'stopper 2', 'late 2']);
  });

  it('sees the new value from inside a listener', () => {
    const s = new Setting(1);
    let seen = 0;
    s.subscribe(() => { seen = s.value; });
    s.set(9);
    expect(seen).toBe(9);
  });
});

describe('Signal and watchAll', () => {
  it('a signal passes its arguments to every listener', () => {
    const signal = new Signal<[string, number]>();
    const got: [string, number][] = [];
    const stop = signal.subscribe((a, b) => got.push([a, b]));
    signal.dispatch('x', 1);
    expect(signal.listenerCount).toBe(1);
    stop();
    expect(signal.listenerCount).toBe(0);
    signal.dispatch('y', 2);
    expect(got).toEqual([['x', 1]]);
  });

  it('watchAll fires once per change of any source, and one call stops all', () => {
    const a = new Setting(false), b = new Setting(0);
    let fired = 0;
    const stop = watchAll([a, b], () => fired++);
    a.set(true);
    b.set(1);
    b.set(1); // unchanged
    expect(fired).toBe(2);
    stop();
    a.set(false);
    b.set(2);
    expect(fired).toBe(2);
  });
});

describe('ViewSettings', () => {
  it('starts as the page always did: everything shown, particles off, bound on', () => {
    const v = new ViewSettings();
    expect([v.showBox, v.showAxes, v.showTrails, v.showColorBar, v.showScaleBar, v.animateParticles, v.depthBound].map((s) => s.value))
      .toEqual([true, true, true, true, true, true, true]);
    expect(v.particleCount.value).toBe(0);
  });

  it('each instance has its own settings', () => {
    const a = new ViewSettings(), b = new ViewSettings();
    a.showBox.set(false);
    expect(b.showBox.value).toBe(true);
  });
});
