import { describe, expect, it } from 'vitest';
import { comparePictures, countObjectPixels } from '../src/render/picture_stats';

function picture(pixels: number[][]): Uint8Array {
  return Uint8Array.from(pixels.flatMap((p) => [...p, 255]));
}

describe('picture stats', () => {
  const bg = [10, 20, 30];

  it('counts pixels that differ from the background beyond the level', () => {
    const p = picture([[10, 20, 30], [14, 20, 30], [15, 20, 30], [10, 20, 200]]);
    expect(countObjectPixels(p, 4, bg)).toBe(2);
    expect(countObjectPixels(p, 4, bg, 3)).toBe(3);
  });

  it('PSNR over the pixels that are object in either picture', () => {
    const a = picture([[10, 20, 30], [100, 100, 100], [200, 200, 200], [10, 20, 30]]);
    const b = picture([[10, 20, 30], [100, 100, 100], [10, 20, 30], [110, 100, 100]]);
    const c = comparePictures(a, b, 4, bg);
    expect(c).toMatchObject({ objectA: 2, objectB: 2, union: 3, both: 1 });
    const sum = 190 ** 2 + 180 ** 2 + 170 ** 2 + 100 ** 2 + 80 ** 2 + 70 ** 2;
    expect(c.mse).toBeCloseTo(sum / 9, 9);
    expect(c.psnr).toBeCloseTo(10 * Math.log10((255 * 255 * 9) / sum), 9);
    expect(comparePictures(a, a, 4, bg).psnr).toBe(Infinity);
  });
});
