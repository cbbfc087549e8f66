// The binary tracks message (proto/protocol.md, "Tracers"): the answer to `trace` after its
// `traced` message. Little endian: a 32-byte header, uint32 offsets (tracers + 1), float32
// x, y, z per point (world), float32 speed per point (flags bit 0).
export const kTracksMagic = 0x4b545352; // "RSTK"

export interface Tracks {
  tracers: number;
  points: number;
  dt: number;
  keepEvery: number;
  /** Track i is points offsets[i] .. offsets[i + 1] - 1. */
  offsets: Uint32Array;
  /** x, y, z per point. */
  positions: Float32Array;
  /** Speed per point (NaN where the field is not finite), or null. */
  speeds: Float32Array | null;
}

/** Whether a binary message is a tracks message (the rest are tiles). */
export function isTracksMessage(data: ArrayBuffer): boolean {
  return data.byteLength >= 4 && new DataView(data).getUint32(0, true) === kTracksMagic;
}

/** Decodes a tracks message; throws an Error saying what does not add up. */
export function decodeTracks(data: ArrayBuffer): Tracks {
  if (data.byteLength < 32) throw new Error('tracks message shorter than its 32-byte header');
  const v = new DataView(data);
  if (v.getUint32(0, true) !== kTracksMagic) throw new Error('not a tracks message (magic)');
  const version = v.getUint16(4, true), headerBytes = v.getUint16(6, true);
  if (version !== 1) throw new Error(`tracks message version ${version} (this client reads 1)`);
  const tracers = v.getUint32(8, true), points = v.getUint32(12, true), flags = v.getUint32(16, true);
  const speedsFollow = (flags & 1) !== 0;
  const expected = headerBytes + 4 * (tracers + 1) + 12 * points + (speedsFollow ? 4 * points : 0);
  if (headerBytes < 32 || headerBytes % 4 !== 0 || data.byteLength !== expected) {
    throw new Error(`tracks message of ${data.byteLength} bytes, ${expected} expected for ${tracers} tracers and ${points} points`);
  }
  const offsets = new Uint32Array(data, headerBytes, tracers + 1);
  if (offsets[tracers] !== points) throw new Error('tracks message: the last offset is not the point count');
  for (let i = 0; i < tracers; ++i) {
    if (offsets[i] > offsets[i + 1]) throw new Error(`tracks message: offsets decrease at track ${i}`);
  }
  const at = headerBytes + 4 * (tracers + 1);
  return {
    tracers, points, dt: v.getFloat32(20, true), keepEvery: v.getUint32(24, true), offsets,
    positions: new Float32Array(data, at, 3 * points),
    speeds: speedsFollow ? new Float32Array(data, at + 12 * points, points) : null,
  };
}
