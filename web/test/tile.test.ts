// Every tile vector of proto/vectors/tiles decodes to its .rgba / .depth files: exactly
// for raw and PNG colour and f32 depth, quantized depth within index.json's
// depth_tolerance (relative).
//
// JPEG colour: index.json allows 3 levels, which holds for libjpeg-turbo, the decoder in
// Chromium (tests/browser/e2e.test.mjs checks the browser's decode against that bound).
// Node has no JPEG decoder; jpeg-js upsamples the 4:2:0 chroma by replication where
// libjpeg-turbo interpolates ("fancy upsampling"), so at the sharp colour edges of these
// small tiles single channels differ by up to ~41 levels. Here we require the mean error
// over hit pixels to stay within the index tolerance and bound the worst channel by
// kNodeJpegMaxError; a wrong colour conversion or a shifted block fails both.
import { describe, expect, it } from 'vitest';
import { decodeTileToPixels, parseTileHeader, TileFormatError, DepthEncoding, ColorEncoding, isEmptyTile } from '../src/protocol/tile';
import { nodeCodecs, protoPath, readBytes, readJson } from './helpers';

interface TileVector {
  name: string; file: string; rgba: string; depth: string; color: string; compression: string;
  depth_encoding: string; depth_tolerance: number; rgba_tolerance: number; empty: boolean;
  frame: number; seq: number; x: number; y: number; width: number; height: number;
}

const vectors = readJson<TileVector[]>(protoPath('vectors', 'tiles', 'index.json'));
const kColorNames: Record<string, ColorEncoding> = { none: ColorEncoding.None, raw: ColorEncoding.Raw, png: ColorEncoding.Png, jpeg: ColorEncoding.Jpeg };
const kNodeJpegMaxError = 48;
const kDepthNames: Record<string, DepthEncoding> = { none: DepthEncoding.None, f32: DepthEncoding.Float32, u16: DepthEncoding.Uint16, u24: DepthEncoding.Uint24 };

describe('tile vectors', () => {
  it('has every encoding the index names', () => {
    expect(vectors.length).toBeGreaterThanOrEqual(6);
    expect(new Set(vectors.map((v) => v.color))).toEqual(new Set(['raw', 'png', 'jpeg', 'none']));
    expect(new Set(vectors.map((v) => v.compression))).toEqual(new Set(['none', 'deflate', 'zstd']));
  });

  for (const v of vectors) {
    it(`decodes ${v.name}`, async () => {
      const bytes = readBytes(protoPath('vectors', 'tiles', v.file));
      const h = parseTileHeader(bytes);
      expect({ frame: h.frame, seq: h.seq, x: h.x, y: h.y, width: h.width, height: h.height }).toEqual(
        { frame: v.frame, seq: v.seq, x: v.x, y: v.y, width: v.width, height: v.height });
      expect(isEmptyTile(h)).toBe(v.empty);
      if (!v.empty) {
        expect(h.color).toBe(kColorNames[v.color]);
        expect(h.depth).toBe(kDepthNames[v.depth_encoding]);
      }

      const tile = await decodeTileToPixels(bytes, nodeCodecs);
      const wantRgba = readBytes(protoPath('vectors', 'tiles', v.rgba));
      const wantDepthBytes = readBytes(protoPath('vectors', 'tiles', v.depth));
      const wantDepth = new Float32Array(wantDepthBytes.slice().buffer);
      expect(tile.rgba.length).toBe(wantRgba.length);
      expect(tile.depth.length).toBe(wantDepth.length);

      if (v.color === 'jpeg') {
        let sum = 0, count = 0, worstChannel = 0;
        for (let i = 0; i < wantDepth.length; ++i) {
          expect(tile.rgba[4 * i + 3]).toBe(wantRgba[4 * i + 3]);
          if (wantRgba[4 * i + 3] === 0) continue;
          for (let c = 0; c < 3; ++c) {
            const e = Math.abs(tile.rgba[4 * i + c] - wantRgba[4 * i + c]);
            sum += e;
            count++;
            worstChannel = Math.max(worstChannel, e);
          }
        }
        expect(count).toBeGreaterThan(0);
        expect(sum / count).toBeLessThanOrEqual(v.rgba_tolerance);
        expect(worstChannel).toBeLessThanOrEqual(kNodeJpegMaxError);
      } else {
        let maxColorError = 0;
        for (let i = 0; i < wantRgba.length; ++i) maxColorError = Math.max(maxColorError, Math.abs(tile.rgba[i] - wantRgba[i]));
        expect(maxColorError).toBeLessThanOrEqual(v.rgba_tolerance);
      }

      let worst = 0;
      for (let i = 0; i < wantDepth.length; ++i) {
        const got = tile.depth[i], want = wantDepth[i];
        if (want === Infinity || got === Infinity) {
          expect(got, `pixel ${i}`).toBe(want);
          continue;
        }
        const rel = Math.abs(got - want) / Math.max(Math.abs(want), 1e-30);
        worst = Math.max(worst, rel);
      }
      expect(worst).toBeLessThanOrEqual(v.depth_tolerance);
    });
  }

  it('JPEG alpha comes from the depth (255 where finite, 0 where no hit)', async () => {
    const v = vectors.find((x) => x.color === 'jpeg')!;
    const tile = await decodeTileToPixels(readBytes(protoPath('vectors', 'tiles', v.file)), nodeCodecs);
    let hits = 0, misses = 0;
    for (let i = 0; i < tile.depth.length; ++i) {
      expect(tile.rgba[4 * i + 3]).toBe(Number.isFinite(tile.depth[i]) ? 255 : 0);
      if (Number.isFinite(tile.depth[i])) hits++; else misses++;
    }
    expect(hits).toBeGreaterThan(0);
    expect(misses).toBeGreaterThan(0);
  });

  it('refuses broken messages with a reason', () => {
    const good = readBytes(protoPath('vectors', 'tiles', vectors[0].file));
    expect(() => parseTileHeader(good.subarray(0, 20))).toThrow(TileFormatError);
    const badMagic = good.slice();
    badMagic[0] ^= 0xff;
    expect(() => parseTileHeader(badMagic)).toThrow(/magic/);
    expect(() => parseTileHeader(good.subarray(0, good.length - 1))).toThrow(/do not add up/);
    const badVersion = good.slice();
    badVersion[4] = 9;
    expect(() => parseTileHeader(badVersion)).toThrow(/version/);
  });
});
