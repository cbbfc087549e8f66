// The binary particles message (proto/protocol.md, "Particles"): decoded as the server writes
// it (server/src/net/particle_message.cpp): 16-bit codes with their origin and scale, 65535
// for an absent particle, float32; refused when its lengths do not add up.
import { describe, expect, it } from 'vitest';
import { decodeParticles, isParticlesMessage, kAbsent, kParticlesMagic, particlePosition, particleValue } from '../src/protocol/particles';

function message(o: { count: number; total?: number; quantized: boolean; values?: number[]; q?: number[]; f?: number[]; noPositions?: boolean }): ArrayBuffer {
  const posBytes = o.noPositions ? 0 : o.quantized ? Math.ceil((6 * o.count) / 4) * 4 : 12 * o.count;
  const valBytes = o.values ? o.count * (o.quantized ? 2 : 4) : 0;
  const b = new ArrayBuffer(64 + posBytes + valBytes);
  const v = new DataView(b);
  v.setUint32(0, kParticlesMagic, true);
  v.setUint16(4, 1, true);
  v.setUint16(6, 64, true);
  v.setUint32(8, 2, true);
  v.setUint32(12, 5, true);
  v.setUint32(16, o.count, true);
  v.setUint32(20, o.total ?? o.count, true);
  v.setUint32(24, (o.quantized ? 1 : 0) | (o.values ? 2 : 0) | (o.values && o.quantized ? 4 : 0) | (o.noPositions ? 8 : 0), true);
  v.setFloat32(28, 0.5, true);
  [10, 20, 30].forEach((x, a) => v.setFloat32(32 + 4 * a, x, true));
  [0.5, 0.25, 2].forEach((x, a) => v.setFloat32(44 + 4 * a, x, true));
  v.setFloat32(56, -1, true);
  v.setFloat32(60, 0.5, true);
  if (o.noPositions) { /* values only */ } else if (o.quantized) o.q!.forEach((x, i) => v.setUint16(64 + 2 * i, x, true));
  else o.f!.forEach((x, i) => v.setFloat32(64 + 4 * i, x, true));
  o.values?.forEach((x, i) => (o.quantized ? v.setUint16(64 + posBytes + 2 * i, x, true) : v.setFloat32(64 + posBytes + 4 * i, x, true)));
  return b;
}

describe('particles message', () => {
  it('decodes 16-bit positions and values with their origin and scale', () => {
    const b = message({ count: 3, total: 10, quantized: true, q: [0, 0, 0, 2, 4, 8, kAbsent, 0, 0], values: [0, 4, kAbsent] });
    expect(isParticlesMessage(b)).toBe(true);
    const s = decodeParticles(b);
    expect([s.set, s.step, s.count, s.total, s.time, s.quantized]).toEqual([2, 5, 3, 10, 0.5, true]);
    expect(particlePosition(s, 0)).toEqual([10, 20, 30]);
    expect(particlePosition(s, 1)).toEqual([11, 21, 46]);
    expect(particlePosition(s, 2).every(Number.isNaN)).toBe(true);
    expect(particleValue(s, 0)).toBe(-1);
    expect(particleValue(s, 1)).toBe(1);
    expect(particleValue(s, 2)).toBeNaN();
  });

  it('decodes float32 positions and values', () => {
    const s = decodeParticles(message({ count: 2, quantized: false, f: [1, 2, 3, NaN, 0, 0], values: [7.5, NaN] }));
    expect(particlePosition(s, 0)).toEqual([1, 2, 3]);
    expect(particlePosition(s, 1)[0]).toBeNaN();
    expect(particleValue(s, 0)).toBe(7.5);
  });

  it('decodes a values-only message (flags bit 3)', () => {
    const s = decodeParticles(message({ count: 3, quantized: true, noPositions: true, values: [0, 2, kAbsent] }));
    expect(s.hasPositions).toBe(false);
    expect(s.positions.length).toBe(0);
    expect([particleValue(s, 0), particleValue(s, 1)]).toEqual([-1, 0]);
  });

  it('refuses messages whose lengths do not add up', () => {
    const b = message({ count: 3, quantized: true, q: new Array(9).fill(0) });
    expect(() => decodeParticles(b.slice(0, b.byteLength - 4))).toThrow(/bytes, \d+ expected/);
    expect(() => decodeParticles(b.slice(0, 40))).toThrow(/64-byte header/);
    const more = message({ count: 3, total: 2, quantized: true, q: new Array(9).fill(0) });
    expect(() => decodeParticles(more)).toThrow(/3 particles of a set of 2/);
    const v = new DataView(b);
    v.setUint16(4, 2, true);
    expect(() => decodeParticles(b)).toThrow(/version 2/);
    expect(isParticlesMessage(new ArrayBuffer(2))).toBe(false);
  });
});
