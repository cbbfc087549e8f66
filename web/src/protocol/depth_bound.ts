// The binary "RSDB" client message: the client's nearest opaque local depth per pixel,
// which the server uses as the rays' far bound (thesis 2.5.3, implicit merge) in
// semi-transparent modes. 32-byte little-endian header, then width*height values, rows
// from the TOP, linear eye depth (-z_eye), +inf (or q = 0) where there is no local geometry.

export const kDepthBoundMagic = 0x42445352; // "RSDB" in file order
export const kDepthBoundHeaderBytes = 32;

export enum BoundEncoding { Float32 = 1, Uint16 = 2 }
export enum BoundCompression { None = 0, Deflate = 1 }

export interface DepthBound {
  seq: number;
  width: number;
  height: number;
  /** Linear depth, width*height values, rows from the top; +Infinity = no bound. */
  depth: Float32Array;
}

export interface EncodedBoundHeader {
  version: number;
  headerBytes: number;
  seq: number;
  width: number;
  height: number;
  encoding: BoundEncoding;
  compression: BoundCompression;
  lo: number;
  hi: number;
  payloadBytes: number;
}

/** The finite depth range [lo, hi] of the bound, or [0, 0] when there is none. */
export function finiteRange(depth: Float32Array): [number, number] {
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < depth.length; ++i) {
    const d = depth[i];
    if (d < lo) lo = d;
    if (d > hi && d !== Infinity) hi = d;
  }
  return lo === Infinity ? [0, 0] : [lo, hi];
}

/**
 * uint16 quantization, rounding DOWN (protocol.md): q = 0 no bound, else
 * q = 1 + floor((d - lo) / (hi - lo) * 65534), so the decoded bound lo + (q-1)/65534 (hi-lo)
 * is never behind the geometry (a ray never passes a particle). Computed in float32 like
 * the server's and the Python client's encoders, so all three write the same bytes.
 */
export function quantizeBound(depth: Float32Array, lo: number, hi: number): Uint16Array {
  const f = Math.fround;
  const q = new Uint16Array(depth.length);
  const range = f(hi - lo);
  for (let i = 0; i < depth.length; ++i) {
    const d = depth[i];
    if (!(d < Infinity)) continue; // +inf and NaN: no bound
    const steps = range > 0 ? Math.floor(f(f(f(d - lo) / range) * 65534)) : 0;
    q[i] = 1 + Math.min(65534, Math.max(0, steps));
  }
  return q;
}

export async function encodeDepthBound(
  bound: DepthBound,
  options: { encoding: BoundEncoding; compression: BoundCompression; deflate?: (b: Uint8Array) => Promise<Uint8Array> },
): Promise<ArrayBuffer> {
  const { width, height } = bound;
  let depth = bound.depth;
  if (width * height !== 0 && depth.length !== width * height) {
    throw new Error(`depth bound has ${depth.length} values for ${width}x${height}`);
  }
  // The server takes depths >= 0 only. A parallel view may see local geometry behind its
  // eye plane (near < 0); the bound there is the eye plane itself.
  if (depth.some((d) => d < 0)) depth = depth.map((d) => Math.max(0, d));
  let lo = 0, hi = 0;
  let raw: Uint8Array;
  if (width * height === 0) raw = new Uint8Array(0);
  else if (options.encoding === BoundEncoding.Float32) {
    raw = new Uint8Array(depth.buffer.slice(depth.byteOffset, depth.byteOffset + depth.byteLength));
    [lo, hi] = finiteRange(depth);
  } else {
    [lo, hi] = finiteRange(depth);
    const q = quantizeBound(depth, lo, hi);
    raw = new Uint8Array(q.buffer);
  }
  let payload = raw;
  if (options.compression === BoundCompression.Deflate && raw.byteLength > 0) {
    if (!options.deflate) throw new Error('deflate compression needs a deflate function');
    payload = await options.deflate(raw);
  }
  const out = new ArrayBuffer(kDepthBoundHeaderBytes + payload.byteLength);
  const v = new DataView(out);
  v.setUint32(0, kDepthBoundMagic, true);
  v.setUint16(4, 1, true);
  v.setUint16(6, kDepthBoundHeaderBytes, true);
  v.setUint32(8, bound.seq >>> 0, true);
  v.setUint16(12, width, true);
  v.setUint16(14, height, true);
  v.setUint8(16, options.encoding);
  v.setUint8(17, payload.byteLength > 0 ? options.compression : BoundCompression.None);
  v.setUint16(18, 0, true);
  v.setFloat32(20, lo, true);
  v.setFloat32(24, hi, true);
  v.setUint32(28, payload.byteLength, true);
  new Uint8Array(out, kDepthBoundHeaderBytes).set(payload);
  return out;
}

/** Reads an RSDB message back (tests, and a check that what we send is what we mean). */
export async function decodeDepthBound(
  buffer: ArrayBuffer, inflate: (b: Uint8Array) => Promise<Uint8Array>,
): Promise<{ header: EncodedBoundHeader; depth: Float32Array }> {
  const v = new DataView(buffer);
  if (v.getUint32(0, true) !== kDepthBoundMagic) throw new Error('not an RSDB message');
  const header: EncodedBoundHeader = {
    version: v.getUint16(4, true),
    headerBytes: v.getUint16(6, true),
    seq: v.getUint32(8, true),
    width: v.getUint16(12, true),
    height: v.getUint16(14, true),
    encoding: v.getUint8(16),
    compression: v.getUint8(17),
    lo: v.getFloat32(20, true),
    hi: v.getFloat32(24, true),
    payloadBytes: v.getUint32(28, true),
  };
  const count = header.width * header.height;
  let raw: Uint8Array = new Uint8Array(buffer, header.headerBytes, header.payloadBytes);
  if (header.compression === BoundCompression.Deflate) raw = await inflate(raw);
  const depth = new Float32Array(count);
  if (header.encoding === BoundEncoding.Float32) {
    depth.set(new Float32Array(raw.slice().buffer, 0, count));
  } else {
    // In float32 as the server decodes it (server/src/encode/depth_bound.cpp): the step in
    // float, lo + (q-1) step rounded once (the compiler fuses it into an FMA there).
    const f = Math.fround;
    const q = new Uint16Array(raw.slice().buffer, 0, count);
    const step = f(f(header.hi - header.lo) / 65534);
    for (let i = 0; i < count; ++i) depth[i] = q[i] === 0 ? Infinity : f(header.lo + (q[i] - 1) * step);
  }
  return { header, depth };
}
