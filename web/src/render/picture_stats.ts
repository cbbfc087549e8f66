// Numbers about pictures read back from the canvas (tests and benchmarks): which pixels
// show the object, and how close two pictures are. RGBA8, any row order (both the same).

/** A pixel is object when a colour channel differs from the background by more than this
 * (8-bit levels): the canvas is cleared to the background and the server's background
 * pixels are discarded, so background is exact; 4 ignores rounding of dim blends. */
export const kObjectLevel = 4;

export function isObjectPixel(rgba: ArrayLike<number>, i: number, background: ArrayLike<number>, level = kObjectLevel): boolean {
  const o = 4 * i;
  return Math.abs(rgba[o] - background[0]) > level || Math.abs(rgba[o + 1] - background[1]) > level ||
    Math.abs(rgba[o + 2] - background[2]) > level;
}

/** Object pixels of a picture of `pixels` pixels against the background (8-bit RGB). */
export function countObjectPixels(rgba: ArrayLike<number>, pixels: number, background: ArrayLike<number>, level = kObjectLevel): number {
  let n = 0;
  for (let i = 0; i < pixels; ++i) if (isObjectPixel(rgba, i, background, level)) n++;
  return n;
}

export interface PictureComparison {
  /** Object pixels in a, in b, in either, in both. */
  objectA: number;
  objectB: number;
  union: number;
  both: number;
  /** Mean squared error of the RGB channels over the union (8-bit units). */
  mse: number;
  /** 10 log10(255^2 / mse) over the union, Infinity for equal pictures. */
  psnr: number;
}

/** Compares two pictures of the same size over the pixels that are object in either. */
export function comparePictures(a: ArrayLike<number>, b: ArrayLike<number>, pixels: number, background: ArrayLike<number>, level = kObjectLevel): PictureComparison {
  let objectA = 0, objectB = 0, union = 0, both = 0, sum = 0;
  for (let i = 0; i < pixels; ++i) {
    const inA = isObjectPixel(a, i, background, level), inB = isObjectPixel(b, i, background, level);
    if (inA) objectA++;
    if (inB) objectB++;
    if (!inA && !inB) continue;
    union++;
    if (inA && inB) both++;
    for (let c = 0; c < 3; ++c) {
      const d = a[4 * i + c] - b[4 * i + c];
      sum += d * d;
    }
  }
  const mse = union ? sum / (3 * union) : 0;
  return { objectA, objectB, union, both, mse, psnr: mse > 0 ? 10 * Math.log10((255 * 255) / mse) : Infinity };
}
