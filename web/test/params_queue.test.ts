// The one set_params queue: one request unanswered at a time, later changes merged per
// object (the last value wins), requests sent in the order their objects first asked,
// answers and errors settle the request in flight, a refused send rejects and moves on.
import { describe, expect, it } from 'vitest';
import { ParamsQueue } from '../src/state/params_queue';
import type { ObjectParams } from '../src/protocol/messages';

/** A queue whose sender records what went out; refuse(p) makes the sender refuse p. */
function fixture(refuse: (p: ObjectParams) => string | undefined = () => undefined) {
  const sent: { object: number; params: ObjectParams }[] = [];
  const queue = new ParamsQueue((params, object) => {
    const why = refuse(params);
    if (why === undefined) sent.push({ object, params });
    return why;
  });
  return { sent, queue };
}

/** A promise's outcome so far: 'pending', 'resolved' or the rejection's message. */
function track(p: Promise<void>) {
  const t = { state: 'pending' as string };
  p.then(() => { t.state = 'resolved'; }, (e: Error) => { t.state = e.message; });
  return t;
}

const settle = () => new Promise<void>((r) => setTimeout(r, 0));

describe('ParamsQueue', () => {
  it('sends at once when nothing is unanswered and resolves on the answer', async () => {
    const { sent, queue } = fixture();
    const t = track(queue.request({ iso: 1 }));
    expect(sent).toEqual([{ object: 0, params: { iso: 1 } }]);
    expect(queue.unanswered).toBe(true);
    await settle();
    expect(t.state).toBe('pending');
    expect(queue.answered()).toEqual({ object: 0, params: { iso: 1 } });
    await settle();
    expect(t.state).toBe('resolved');
    expect(queue.unanswered).toBe(false);
  });

  it('merges changes made while a request is unanswered: one request, the last value wins', async () => {
    const { sent, queue } = fixture();
    const first = track(queue.request({ iso: 1 }));
    const second = track(queue.request({ iso: 2, mode: 'mip' }));
    const third = track(queue.request({ iso: 3 }));
    expect(sent.length).toBe(1);
    expect(queue.waitingCount).toBe(1);
    queue.answered();
    expect(sent.length).toBe(1); // the next one goes out on flush, after the answer is handled
    queue.flush();
    expect(sent[1]).toEqual({ object: 0, params: { iso: 3, mode: 'mip' } });
    await settle();
    expect([first.state, second.state, third.state]).toEqual(['resolved', 'pending', 'pending']);
    queue.answered();
    queue.flush();
    await settle();
    expect([second.state, third.state]).toEqual(['resolved', 'resolved']);
    expect(sent.length).toBe(2);
    queue.flush(); // nothing waiting: nothing sent
    expect(sent.length).toBe(2);
  });

  it('keeps one request per object, in the order the objects first asked', () => {
    const { sent, queue } = fixture();
    void queue.request({ iso: 1 }, 0);
    void queue.request({ shadows: true }, 1);
    void queue.request({ iso: 2 }, 0);
    void queue.request({ mesh_edges: true }, 1);
    void queue.request({ time: 4 }, 2);
    const next = () => { queue.answered(); queue.flush(); };
    next();
    next();
    next();
    expect(sent).toEqual([
      { object: 0, params: { iso: 1 } },
      { object: 1, params: { shadows: true, mesh_edges: true } },
      { object: 0, params: { iso: 2 } },
      { object: 2, params: { time: 4 } },
    ]);
  });

  it('an error rejects every change the request carried; the next one still goes out', async () => {
    const { sent, queue } = fixture();
    void queue.request({ iso: 1 }).catch(() => {});
    const a = track(queue.request({ window: [90, 10] }));
    const b = track(queue.request({ iso: 5 }));
    queue.answered();
    queue.flush();
    const c = track(queue.request({ iso: 6 }));
    queue.failed('set_params: window must be increasing');
    queue.flush();
    await settle();
    expect([a.state, b.state]).toEqual(['set_params: window must be increasing', 'set_params: window must be increasing']);
    expect(c.state).toBe('pending');
    expect(sent[2]).toEqual({ object: 0, params: { iso: 6 } });
    queue.answered();
    await settle();
    expect(c.state).toBe('resolved');
  });

  it('a request the sender refuses is rejected at once and the next waiting one is sent', async () => {
    const { sent, queue } = fixture((p) => (p.mip_levels !== undefined && p.mip_levels < 0 ? 'mip_levels must be an integer in 0..65536' : undefined));
    void queue.request({ iso: 1 }, 0);
    const bad = track(queue.request({ mip_levels: -3 }, 1));
    const good = track(queue.request({ iso: 2 }, 2));
    queue.answered();
    queue.flush();
    await settle();
    expect(bad.state).toBe('mip_levels must be an integer in 0..65536');
    expect(good.state).toBe('pending');
    expect(sent.map((s) => s.object)).toEqual([0, 2]);
    // Refused with nothing in flight: rejected at once, nothing left unanswered.
    queue.answered();
    const alone = track(queue.request({ mip_levels: -1 }));
    await settle();
    expect(alone.state).toBe('mip_levels must be an integer in 0..65536');
    expect(queue.unanswered).toBe(false);
  });

  it('answers with nothing in flight confirm nothing; errors with nothing in flight reject nothing', () => {
    const { queue } = fixture();
    expect(queue.answered()).toBeNull();
    queue.failed('nobody asked');
    expect(queue.unanswered).toBe(false);
  });

  it('after a scene change the answer resolves the request but confirms nothing about the new object', async () => {
    const { sent, queue } = fixture();
    const t = track(queue.request({ iso: 1 }));
    void queue.request({ iso: 2 });
    queue.sceneChanged();
    expect(queue.answered()).toBeNull();
    await settle();
    expect(t.state).toBe('resolved');
    queue.flush(); // the waiting change still goes out, and counts for the new scene
    expect(sent[1]).toEqual({ object: 0, params: { iso: 2 } });
    expect(queue.answered()).toEqual({ object: 0, params: { iso: 2 } });
  });
});
