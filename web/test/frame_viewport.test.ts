// Frames at any scale: the viewport a frame is for, and the texel of a viewport pixel.
import { describe, expect, it } from 'vitest';
import { frameViewport, texelOfPixel } from '../src/render/server_layer';
import type { FrameMsg } from '../src/protocol/messages';

function frame(width: number, height: number, scale: number, viewport?: [number, number]): FrameMsg {
  return {
    type: 'frame', frame: 1, seq: 1, width, height, scale, quality: scale === 1 ? 'full' : 'coarse', tiles: 0,
    modelview: [], projection: [], ...(viewport ? { viewport } : {}),
  };
}

describe('frame viewport', () => {
  it('is the message viewport, else (older servers) size x scale', () => {
    expect(frameViewport(frame(256, 128, 2))).toEqual([512, 256]);
    expect(frameViewport(frame(342, 342, 1.5, [512, 512]))).toEqual([512, 512]);
  });

  it('maps viewport pixel p to texel floor(p * width / W) at non-integer scales', () => {
    // ceil(512 / 3) = 171 texels cover 512 pixels: the last pixel lands in the last texel.
    const f = frame(171, 171, 3, [512, 512]);
    expect(texelOfPixel(f, 0, 0)).toEqual([0, 0]);
    expect(texelOfPixel(f, 2, 3)).toEqual([0, 1]);
    expect(texelOfPixel(f, 511, 511)).toEqual([170, 170]);
    // Scale 1.5: ceil(500 / 1.5) = 334 texels over 500 pixels.
    const g = frame(334, 334, 1.5, [500, 500]);
    expect(texelOfPixel(g, 499, 250)).toEqual([333, 167]);
    expect(texelOfPixel(frame(512, 512, 1), 100, 7)).toEqual([100, 7]);
  });
});
