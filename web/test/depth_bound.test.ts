// The RSDB depth-bound message: header layout byte by byte, quantization error bound,
// and a round trip through deflate.
import { describe, expect, it } from 'vitest';
import {
  BoundCompression, BoundEncoding, decodeDepthBound, encodeDepthBound, finiteRange, kDepthBoundMagic, quantizeBound,
} from '../src/protocol/depth_bound';
import { deflateWithStreams, inflateWithStreams } from '../src/protocol/tile';
import { protoPath, readBytes, readJson } from './helpers';

function sampleDepth(w: number, h: number): Float32Array {
  const d = new Float32Array(w * h).fill(Infinity);
  for (let y = 0; y < h; ++y) for (let x = 0; x < w; ++x) if ((x + y) % 3 !== 0) d[y * w + x] = 2 + x * 0.25 + y * 0.01;
  return d;
}

describe('RSDB', () => {
  it('writes the 32-byte header of the spec', async () => {
    const depth = sampleDepth(5, 3);
    const buf = await encodeDepthBound({ seq: 0xfffffffe, width: 5, height: 3, depth }, { encoding: BoundEncoding.Float32, compression: BoundCompression.None });
    const v = new DataView(buf);
    expect(new TextDecoder().decode(new Uint8Array(buf, 0, 4))).toBe('RSDB');
    expect(v.getUint32(0, true)).toBe(kDepthBoundMagic);
    expect(v.getUint16(4, true)).toBe(1);
    expect(v.getUint16(6, true)).toBe(32);
    expect(v.getUint32(8, true)).toBe(0xfffffffe);
    expect(v.getUint16(12, true)).toBe(5);
    expect(v.getUint16(14, true)).toBe(3);
    expect(v.getUint8(16)).toBe(1);
    expect(v.getUint8(17)).toBe(0);
    expect(v.getUint16(18, true)).toBe(0);
    const [lo, hi] = finiteRange(depth);
    expect(v.getFloat32(20, true)).toBe(lo);
    expect(v.getFloat32(24, true)).toBe(hi);
    expect(v.getUint32(28, true)).toBe(5 * 3 * 4);
    expect(buf.byteLength).toBe(32 + 60);
    // float32 payload as is, +inf included, rows from the top.
    const payload = new Float32Array(buf.slice(32));
    expect(Array.from(payload)).toEqual(Array.from(depth));
  });

  it('clears the bound with width = height = 0 and no payload', async () => {
    const buf = await encodeDepthBound({ seq: 9, width: 0, height: 0, depth: new Float32Array(0) }, { encoding: BoundEncoding.Uint16, compression: BoundCompression.Deflate, deflate: deflateWithStreams });
    const v = new DataView(buf);
    expect(buf.byteLength).toBe(32);
    expect([v.getUint16(12, true), v.getUint16(14, true), v.getUint32(28, true), v.getUint8(17)]).toEqual([0, 0, 0, 0]);
  });

  it('uint16: q = 0 where there is no bound; quantized down, within one step', async () => {
    const depth = sampleDepth(64, 48);
    const [lo, hi] = finiteRange(depth);
    const q = quantizeBound(depth, lo, hi);
    const step = (hi - lo) / 65534;
    for (let i = 0; i < depth.length; ++i) {
      if (depth[i] === Infinity) expect(q[i]).toBe(0);
      else {
        expect(q[i]).toBeGreaterThanOrEqual(1);
        const back = lo + (q[i] - 1) * step;
        expect(back).toBeLessThanOrEqual(depth[i] + 1e-6 * depth[i]);
        expect(depth[i] - back).toBeLessThanOrEqual(step + 1e-6 * depth[i]);
      }
    }
    expect(q[depth.indexOf(lo)]).toBe(1);
    expect(q[depth.indexOf(hi)]).toBe(65535);
  });

  describe('vectors of proto/vectors/depth_bound', () => {
    interface BoundVector { name: string; file: string; depth: string; encoding: 'u16' | 'f32'; compression: 'none' | 'deflate'; seq: number; width: number; height: number }
    const dir = (...p: string[]) => protoPath('vectors', 'depth_bound', ...p);
    const vectors = readJson<BoundVector[]>(dir('index.json'));
    const original = new Float32Array(readBytes(dir('f32_none.depth')).slice().buffer);
    for (const v of vectors) {
      it(`${v.name}: decodes to its .depth`, async () => {
        const bin = readBytes(dir(v.file)).slice();
        const { header, depth } = await decodeDepthBound(bin.buffer, inflateWithStreams);
        expect(header).toMatchObject({ version: 1, headerBytes: 32, seq: v.seq, width: v.width, height: v.height });
        const want = new Float32Array(readBytes(dir(v.depth)).slice().buffer);
        expect(Array.from(depth)).toEqual(Array.from(want));
      });
      if (v.compression === 'none') {
        it(`${v.name}: the client's encoder writes the same bytes`, async () => {
          const bin = readBytes(dir(v.file));
          const depth = v.width === 0 ? new Float32Array(0) : original;
          const buf = await encodeDepthBound({ seq: v.seq, width: v.width, height: v.height, depth },
            { encoding: v.encoding === 'u16' ? BoundEncoding.Uint16 : BoundEncoding.Float32, compression: BoundCompression.None });
          expect(Array.from(new Uint8Array(buf))).toEqual(Array.from(bin));
        });
      }
    }
  });

  for (const [encoding, compression] of [[BoundEncoding.Uint16, BoundCompression.Deflate], [BoundEncoding.Float32, BoundCompression.Deflate], [BoundEncoding.Uint16, BoundCompression.None]] as const) {
    it(`round trip encoding ${encoding} compression ${compression}`, async () => {
      const depth = sampleDepth(97, 31);
      const buf = await encodeDepthBound({ seq: 42, width: 97, height: 31, depth }, { encoding, compression, deflate: deflateWithStreams });
      const { header, depth: back } = await decodeDepthBound(buf, inflateWithStreams);
      expect(header).toMatchObject({ version: 1, headerBytes: 32, seq: 42, width: 97, height: 31, encoding, compression });
      expect(header.payloadBytes).toBe(buf.byteLength - 32);
      if (compression === BoundCompression.Deflate) expect(header.payloadBytes).toBeLessThan(97 * 31 * (encoding === BoundEncoding.Float32 ? 4 : 2));
      const step = (header.hi - header.lo) / 65534;
      for (let i = 0; i < depth.length; ++i) {
        if (depth[i] === Infinity) expect(back[i]).toBe(Infinity);
        else if (encoding === BoundEncoding.Float32) expect(back[i]).toBe(depth[i]);
        else {
          expect(back[i]).toBeLessThanOrEqual(depth[i] + 1e-6);
          expect(depth[i] - back[i]).toBeLessThanOrEqual(step + 1e-5);
        }
      }
    });
  }

  it('a bound with no finite depth encodes as all q = 0', async () => {
    const depth = new Float32Array(16).fill(Infinity);
    const buf = await encodeDepthBound({ seq: 1, width: 4, height: 4, depth }, { encoding: BoundEncoding.Uint16, compression: BoundCompression.None });
    expect(Array.from(new Uint16Array(buf.slice(32)))).toEqual(new Array(16).fill(0));
  });
});
