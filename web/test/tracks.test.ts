// The binary tracks message (proto/protocol.md, "Tracers"): decoded as the server writes it
// (server/src/net/session_replies.cpp), and refused when its lengths do not add up.
import { describe, expect, it } from 'vitest';
import { decodeTracks, isTracksMessage, kTracksMagic } from '../src/protocol/tracks';

function message(tracks: number[][][], speeds = true): ArrayBuffer {
  const points = tracks.reduce((n, t) => n + t.length, 0);
  const bytes = 32 + 4 * (tracks.length + 1) + 12 * points + (speeds ? 4 * points : 0);
  const b = new ArrayBuffer(bytes);
  const v = new DataView(b);
  v.setUint32(0, kTracksMagic, true);
  v.setUint16(4, 1, true);
  v.setUint16(6, 32, true);
  v.setUint32(8, tracks.length, true);
  v.setUint32(12, points, true);
  v.setUint32(16, speeds ? 1 : 0, true);
  v.setFloat32(20, 0.5, true);
  v.setUint32(24, 3, true);
  let off = 0, at = 32, xyz = 32 + 4 * (tracks.length + 1), sp = xyz + 12 * points;
  for (const t of tracks) {
    v.setUint32(at, off, true); at += 4;
    for (const p of t) {
      for (const c of p) { v.setFloat32(xyz, c, true); xyz += 4; }
      if (speeds) { v.setFloat32(sp, Math.hypot(p[0], p[1]), true); sp += 4; }
    }
    off += t.length;
  }
  v.setUint32(at, off, true);
  return b;
}

describe('tracks message', () => {
  it('decodes offsets, positions and speeds', () => {
    const m = message([[[1, 0, 0], [0, 1, 0], [-1, 0, 0]], [[0.5, 0.5, 2]]]);
    expect(isTracksMessage(m)).toBe(true);
    const t = decodeTracks(m);
    expect([t.tracers, t.points, t.keepEvery, t.dt]).toEqual([2, 4, 3, 0.5]);
    expect(Array.from(t.offsets)).toEqual([0, 3, 4]);
    expect(Array.from(t.positions.subarray(9, 12))).toEqual([0.5, 0.5, 2]);
    expect(t.speeds![1]).toBeCloseTo(1, 6);
    expect(decodeTracks(message([[[1, 2, 3]]], false)).speeds).toBeNull();
  });

  it('refuses what does not add up', () => {
    const good = message([[[1, 0, 0], [0, 1, 0]]]);
    expect(() => decodeTracks(good.slice(0, 20))).toThrow(/header/);
    expect(() => decodeTracks(good.slice(0, good.byteLength - 4))).toThrow(/bytes/);
    const bad = good.slice(0);
    new DataView(bad).setUint32(12, 5, true); // points
    expect(() => decodeTracks(bad)).toThrow();
    const tile = new ArrayBuffer(48);
    new DataView(tile).setUint32(0, 0x4c545352, true); // "RSTL": a tile
    expect(isTracksMessage(tile)).toBe(false);
    const order = message([[[1, 0, 0]], [[2, 0, 0]]]);
    new DataView(order).setUint32(36, 2, true); // offsets 0, 2, 2 with 2 points: offsets[1] > offsets[2]? no: last check
    new DataView(order).setUint32(40, 1, true);
    expect(() => decodeTracks(order)).toThrow(/offsets|last offset/);
  });
});
