// The binary slice message (proto/protocol.md, "Slices"): a slice image's colours (RGBA8, rows
// from the top) and optionally its float32 values (NaN where the plane has no data).
export const kSliceMagic = 0x4c535352; // "RSSL"
const kHasValues = 1;

export interface SliceImage {
  width: number;
  height: number;
  object: number;
  rgba: Uint8ClampedArray;
  values: Float32Array | null;
}

export function isSliceMessage(data: ArrayBuffer): boolean {
  return data.byteLength >= 4 && new DataView(data).getUint32(0, true) === kSliceMagic;
}

export function decodeSlice(data: ArrayBuffer): SliceImage {
  const v = new DataView(data);
  if (data.byteLength < 32 || v.getUint32(0, true) !== kSliceMagic) throw new Error('not a slice message (magic)');
  if (v.getUint16(4, true) !== 1) throw new Error(`slice message version ${v.getUint16(4, true)} (1 is known)`);
  const header = v.getUint16(6, true);
  const width = v.getUint32(8, true), height = v.getUint32(12, true);
  const flags = v.getUint32(16, true);
  const n = width * height;
  const need = header + n * 4 + (flags & kHasValues ? n * 4 : 0);
  if (data.byteLength < need) throw new Error(`slice message of ${data.byteLength} bytes; ${width}x${height} needs ${need}`);
  const rgba = new Uint8ClampedArray(data, header, n * 4);
  // float32 values start 4-byte aligned (header 32 + 4 n); copy when a view cannot be made
  const off = header + n * 4;
  const values = flags & kHasValues ? (off % 4 === 0 ? new Float32Array(data, off, n) : new Float32Array(data.slice(off, off + n * 4))) : null;
  return { width, height, object: v.getUint32(20, true), rgba, values };
}

/** The world point of plane coordinates (s, t) of a slice answer. */
export function slicePoint(m: { origin: number[]; u: number[]; v: number[] }, s: number, t: number): [number, number, number] {
  return [0, 1, 2].map((a) => m.origin[a] + s * m.u[a] + t * m.v[a]) as [number, number, number];
}

/** Plane coordinates (s, t) of the centre of pixel (i, j) (rows from the top). */
export function slicePixelCentre(m: { rect: number[]; viewport: number[] }, i: number, j: number): [number, number] {
  const [s0, t0, s1, t1] = m.rect;
  const [w, h] = m.viewport;
  return [s0 + ((i + 0.5) * (s1 - s0)) / w, t1 - ((j + 0.5) * (t1 - t0)) / h];
}
