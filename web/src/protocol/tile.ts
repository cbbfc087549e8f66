// Binary tile messages (proto/protocol.md "Tile messages"): a 48-byte little-endian
// header, the colour payload, then the depth payload.
//
// This module runs in the browser and in Node (unit tests): everything that needs a DOM
// or a platform codec (JPEG / PNG decoding, deflate) comes in through TileCodecs.
import { decompress as zstdDecompress } from 'fzstd';

export const kTileMagic = 0x4c545352; // "RSTL" in file order
export const kTileHeaderBytes = 48;
export const kTileFlagEmpty = 1;

export enum ColorEncoding { None = 0, Raw = 1, Png = 2, Jpeg = 3 }
export enum DepthEncoding { None = 0, Float32 = 1, Uint16 = 2, Uint24 = 3 }
export enum DepthCompression { None = 0, Deflate = 1, Zstd = 2 }

export interface TileHeader {
  version: number;
  headerBytes: number;
  frame: number;
  seq: number;
  x: number;
  y: number;
  width: number;
  height: number;
  color: ColorEncoding;
  depth: DepthEncoding;
  compression: DepthCompression;
  scale: number;
  colorBytes: number;
  depthBytes: number;
  depthLo: number;
  depthHi: number;
  flags: number;
}

export class TileFormatError extends Error {}

export function parseTileHeader(buffer: ArrayBuffer | Uint8Array): TileHeader {
  const bytes = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  if (bytes.byteLength < kTileHeaderBytes) {
    throw new TileFormatError(`tile message of ${bytes.byteLength} bytes is shorter than its ${kTileHeaderBytes}-byte header`);
  }
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const magic = v.getUint32(0, true);
  if (magic !== kTileMagic) throw new TileFormatError(`tile magic 0x${magic.toString(16)} is not 0x${kTileMagic.toString(16)} ("RSTL")`);
  const h: TileHeader = {
    version: v.getUint16(4, true),
    headerBytes: v.getUint16(6, true),
    frame: v.getUint32(8, true),
    seq: v.getUint32(12, true),
    x: v.getUint16(16, true),
    y: v.getUint16(18, true),
    width: v.getUint16(20, true),
    height: v.getUint16(22, true),
    color: v.getUint8(24),
    depth: v.getUint8(25),
    compression: v.getUint8(26),
    scale: v.getUint8(27),
    colorBytes: v.getUint32(28, true),
    depthBytes: v.getUint32(32, true),
    depthLo: v.getFloat32(36, true),
    depthHi: v.getFloat32(40, true),
    flags: v.getUint32(44, true),
  };
  if (h.version !== 1) throw new TileFormatError(`tile version ${h.version} is not 1`);
  if (h.headerBytes < kTileHeaderBytes) throw new TileFormatError(`tile header bytes ${h.headerBytes} < ${kTileHeaderBytes}`);
  if (h.headerBytes + h.colorBytes + h.depthBytes !== bytes.byteLength) {
    throw new TileFormatError(
      `tile lengths do not add up: header ${h.headerBytes} + colour ${h.colorBytes} + depth ${h.depthBytes} != ${bytes.byteLength} bytes`);
  }
  if (h.color > ColorEncoding.Jpeg) throw new TileFormatError(`unknown colour encoding ${h.color} (0..3)`);
  if (h.depth > DepthEncoding.Uint24) throw new TileFormatError(`unknown depth encoding ${h.depth} (0..3)`);
  if (h.compression > DepthCompression.Zstd) throw new TileFormatError(`unknown depth compression ${h.compression} (0..2)`);
  return h;
}

export function isEmptyTile(h: TileHeader): boolean {
  return (h.flags & kTileFlagEmpty) !== 0;
}

export function colorPayload(bytes: Uint8Array, h: TileHeader): Uint8Array {
  return bytes.subarray(h.headerBytes, h.headerBytes + h.colorBytes);
}

export function depthPayload(bytes: Uint8Array, h: TileHeader): Uint8Array {
  return bytes.subarray(h.headerBytes + h.colorBytes, h.headerBytes + h.colorBytes + h.depthBytes);
}

/** Decoded image: RGBA8 pixels (rows from the top), or a platform image (ImageBitmap). */
export interface DecodedPixels {
  width: number;
  height: number;
  data: Uint8Array | Uint8ClampedArray;
}

export interface TileCodecs<Image = DecodedPixels> {
  /** JPEG or PNG bytes -> an image of the tile's size (no colour space conversion, no premultiplication). */
  decodeImage(bytes: Uint8Array, mime: 'image/png' | 'image/jpeg'): Promise<Image>;
  /** zlib stream (RFC 1950) -> bytes. */
  inflate(bytes: Uint8Array): Promise<Uint8Array>;
  /** The same, synchronous, where the platform has one (preferred when present). */
  inflateSync?(bytes: Uint8Array): Uint8Array;
}

/** zlib inflate with the platform's DecompressionStream (browsers; Node >= 18). */
export async function inflateWithStreams(bytes: Uint8Array): Promise<Uint8Array> {
  const stream = new Blob([bytes as BlobPart]).stream().pipeThrough(new DecompressionStream('deflate'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/** zlib deflate with the platform's CompressionStream. */
export async function deflateWithStreams(bytes: Uint8Array): Promise<Uint8Array> {
  const stream = new Blob([bytes as BlobPart]).stream().pipeThrough(new CompressionStream('deflate'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function bytesPerDepth(e: DepthEncoding): number {
  return e === DepthEncoding.Float32 ? 4 : e === DepthEncoding.Uint16 ? 2 : e === DepthEncoding.Uint24 ? 3 : 0;
}

/**
 * The tile's linear depth (rows from the top, +Infinity where nothing was hit), or null
 * when the tile carries no depth. `out` may be passed to reuse a buffer of w*h floats.
 */
export async function decodeDepth(
  bytes: Uint8Array, h: TileHeader, inflate: (b: Uint8Array) => Promise<Uint8Array>, out?: Float32Array,
): Promise<Float32Array | null> {
  if (h.compression === DepthCompression.Deflate && !isEmptyTile(h) && h.depth !== DepthEncoding.None) {
    const raw = await inflate(depthPayload(bytes, h));
    return decodeDepthSync(bytes, h, () => raw, out);
  }
  return decodeDepthSync(bytes, h, () => { throw new Error('unreachable'); }, out);
}

/** decodeDepth with a synchronous inflate (fflate's unzlibSync in the browser). */
export function decodeDepthSync(
  bytes: Uint8Array, h: TileHeader, inflateSync: (b: Uint8Array) => Uint8Array, out?: Float32Array,
): Float32Array | null {
  const count = h.width * h.height;
  if (isEmptyTile(h)) return (out ?? new Float32Array(count)).fill(Infinity, 0, count);
  if (h.depth === DepthEncoding.None) return null;
  const rawBytes = count * bytesPerDepth(h.depth);
  const payload = depthPayload(bytes, h);
  let raw: Uint8Array;
  if (h.compression === DepthCompression.None) raw = payload;
  else if (h.compression === DepthCompression.Deflate) raw = inflateSync(payload);
  else raw = zstdDecompress(payload, new Uint8Array(rawBytes));
  if (raw.byteLength !== rawBytes) {
    throw new TileFormatError(`depth payload decompresses to ${raw.byteLength} bytes, expected ${rawBytes} (${h.width}x${h.height})`);
  }
  const depth = out && out.length >= count ? out : new Float32Array(count);
  return expandDepth(raw, h, depth);
}

/** Raw (decompressed) depth bytes -> linear depth. Quantized: q = 0 no hit, else lo + (q-1)/(2^bits-2) (hi-lo). */
export function expandDepth(raw: Uint8Array, h: TileHeader, depth: Float32Array): Float32Array {
  const count = h.width * h.height;
  if (h.depth === DepthEncoding.Float32) {
    if (raw.byteOffset % 4 === 0) depth.set(new Float32Array(raw.buffer, raw.byteOffset, count));
    else depth.set(new Float32Array(raw.slice().buffer, 0, count));
    return depth;
  }
  // Double precision, like the reference decoders: the result is rounded to float once.
  const lo = h.depthLo, range = h.depthHi - h.depthLo;
  if (h.depth === DepthEncoding.Uint16) {
    const step = range / 65534;
    for (let i = 0; i < count; ++i) {
      const q = raw[2 * i] | (raw[2 * i + 1] << 8);
      depth[i] = q === 0 ? Infinity : lo + (q - 1) * step;
    }
  } else {
    const step = range / 16777214;
    for (let i = 0; i < count; ++i) {
      const q = raw[3 * i] | (raw[3 * i + 1] << 8) | (raw[3 * i + 2] << 16);
      depth[i] = q === 0 ? Infinity : lo + (q - 1) * step;
    }
  }
  return depth;
}

/** Colour payload as a codec image (PNG / JPEG) or raw RGBA8 bytes; null for none / empty. */
export async function decodeColor<Image>(
  bytes: Uint8Array, h: TileHeader, codecs: TileCodecs<Image>,
): Promise<{ kind: 'raw'; data: Uint8Array } | { kind: 'image'; image: Image } | null> {
  if (isEmptyTile(h) || h.color === ColorEncoding.None) return null;
  const payload = colorPayload(bytes, h);
  if (h.color === ColorEncoding.Raw) {
    if (payload.byteLength !== h.width * h.height * 4) {
      throw new TileFormatError(`raw colour payload has ${payload.byteLength} bytes, expected ${h.width * h.height * 4}`);
    }
    return { kind: 'raw', data: payload };
  }
  const image = await codecs.decodeImage(payload, h.color === ColorEncoding.Png ? 'image/png' : 'image/jpeg');
  return { kind: 'image', image };
}

export interface DecodedTile {
  header: TileHeader;
  /** Premultiplied RGBA8, rows from the top. */
  rgba: Uint8Array;
  /** Linear depth, +Infinity for no hit. */
  depth: Float32Array;
}

/**
 * Decodes a tile completely to CPU pixels (tests, probes): JPEG alpha is 255 where the
 * depth is finite and 0 elsewhere (protocol.md); an empty tile is transparent at +inf.
 */
export async function decodeTileToPixels(buffer: ArrayBuffer | Uint8Array, codecs: TileCodecs<DecodedPixels>): Promise<DecodedTile> {
  const bytes = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  const header = parseTileHeader(bytes);
  const count = header.width * header.height;
  const depth = (await decodeDepth(bytes, header, codecs.inflate)) ?? new Float32Array(count).fill(Infinity);
  const rgba = new Uint8Array(count * 4);
  const color = await decodeColor(bytes, header, codecs);
  if (color?.kind === 'raw') rgba.set(color.data);
  else if (color?.kind === 'image') {
    const img = color.image;
    if (img.width !== header.width || img.height !== header.height) {
      throw new TileFormatError(`image is ${img.width}x${img.height}, the tile ${header.width}x${header.height}`);
    }
    rgba.set(img.data.subarray(0, count * 4));
    if (header.color === ColorEncoding.Jpeg) {
      const hasDepth = header.depth !== DepthEncoding.None;
      for (let i = 0; i < count; ++i) rgba[4 * i + 3] = !hasDepth || Number.isFinite(depth[i]) ? 255 : 0;
    }
  }
  return { header, rgba, depth };
}
