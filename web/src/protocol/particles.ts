// The binary particles message (proto/protocol.md, "Particles"): one step of a scene's point
// set, the answer to `get_particles` after its `particles` message. Little endian: a 64-byte
// header, then positions (uint16 x, y, z per particle, padded to 4 bytes, or float32), then
// optionally one value per particle (uint16 or float32).
export const kParticlesMagic = 0x54505352; // "RSPT"
/** A 16-bit coordinate or value that means "absent" (the particle is not in this step). */
export const kAbsent = 65535;

export interface ParticleStep {
  set: number;
  step: number;
  /** Particles in this message: the first `count` of the set's order (a uniform subsample). */
  count: number;
  total: number;
  time: number;
  quantized: boolean;
  /** False: a values-only message (flags bit 3; get_particles positions: false). */
  hasPositions: boolean;
  /** 16-bit positions: world = origin + q * scale (per axis). */
  origin: [number, number, number];
  scale: [number, number, number];
  /** 16-bit values: value = valueLo + q * valueScale. */
  valueLo: number;
  valueScale: number;
  positions: Uint16Array | Float32Array;
  values: Uint16Array | Float32Array | null;
}

export function isParticlesMessage(data: ArrayBuffer): boolean {
  return data.byteLength >= 4 && new DataView(data).getUint32(0, true) === kParticlesMagic;
}

/** Decodes a particles message; throws an Error saying what does not add up. */
export function decodeParticles(data: ArrayBuffer): ParticleStep {
  if (data.byteLength < 64) throw new Error('particles message shorter than its 64-byte header');
  const v = new DataView(data);
  if (v.getUint32(0, true) !== kParticlesMagic) throw new Error('not a particles message (magic)');
  const version = v.getUint16(4, true), headerBytes = v.getUint16(6, true);
  if (version !== 1) throw new Error(`particles message version ${version} (this client reads 1)`);
  if (headerBytes < 64 || headerBytes % 4 !== 0) throw new Error(`particles message header of ${headerBytes} bytes`);
  const count = v.getUint32(16, true), total = v.getUint32(20, true), flags = v.getUint32(24, true);
  const quantized = (flags & 1) !== 0, withValues = (flags & 2) !== 0, valuesQuantized = (flags & 4) !== 0, hasPositions = (flags & 8) === 0;
  if (count > total) throw new Error(`particles message: ${count} particles of a set of ${total}`);
  const posBytes = !hasPositions ? 0 : quantized ? Math.ceil((6 * count) / 4) * 4 : 12 * count;
  const valBytes = withValues ? count * (valuesQuantized ? 2 : 4) : 0;
  const expected = headerBytes + posBytes + valBytes;
  if (data.byteLength !== expected) {
    throw new Error(`particles message of ${data.byteLength} bytes, ${expected} expected for ${count} particles`);
  }
  const f = (at: number) => v.getFloat32(at, true);
  return {
    set: v.getUint32(8, true), step: v.getUint32(12, true), count, total, time: f(28), quantized, hasPositions,
    origin: [f(32), f(36), f(40)], scale: [f(44), f(48), f(52)], valueLo: f(56), valueScale: f(60),
    positions: quantized ? new Uint16Array(data, headerBytes, hasPositions ? 3 * count : 0) : new Float32Array(data, headerBytes, hasPositions ? 3 * count : 0),
    values: !withValues ? null
      : valuesQuantized ? new Uint16Array(data, headerBytes + posBytes, count) : new Float32Array(data, headerBytes + posBytes, count),
  };
}

/** World position of particle i (NaN where it is absent), for probes and tests. */
export function particlePosition(s: ParticleStep, i: number): [number, number, number] {
  if (s.quantized) {
    const q = s.positions as Uint16Array;
    if (q[3 * i] === kAbsent) return [NaN, NaN, NaN];
    return [0, 1, 2].map((a) => s.origin[a] + q[3 * i + a] * s.scale[a]) as [number, number, number];
  }
  const p = s.positions as Float32Array;
  return [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
}

/** Value of particle i (NaN where absent or without values). */
export function particleValue(s: ParticleStep, i: number): number {
  if (!s.values) return NaN;
  if (s.values instanceof Uint16Array) return s.values[i] === kAbsent ? NaN : s.valueLo + s.values[i] * s.valueScale;
  return s.values[i];
}
