// The frame pipeline's order and display policy with a fake layer and decoder: frames are
// committed in order, one per displayed frame, none skipped (they are deltas), the
// backlog is bounded, and a reset drops the frames of the old stream.
import { describe, expect, it } from 'vitest';
import { FramePipeline, type FrameTiming } from '../src/render/frame_pipeline';
import type { DecodedGpuTile, TileDecoder } from '../src/render/tile_decoder';
import type { ServerLayer, ShownFrame } from '../src/render/server_layer';
import type { FrameMsg } from '../src/protocol/messages';
import { ColorEncoding, DepthCompression, DepthEncoding, type TileHeader } from '../src/protocol/tile';

function header(frame: number, x: number): TileHeader {
  return {
    version: 1, headerBytes: 48, frame, seq: frame, x, y: 0, width: 8, height: 8, color: ColorEncoding.Raw,
    depth: DepthEncoding.Float32, compression: DepthCompression.None, scale: 1, colorBytes: 256, depthBytes: 256,
    depthLo: 0, depthHi: 0, flags: 0,
  };
}

/** Tiles are ArrayBuffers holding [frame, x]; decoding is immediate. */
const decoder: TileDecoder = {
  async decode(data: ArrayBuffer): Promise<DecodedGpuTile> {
    const [frame, x] = new Uint32Array(data);
    return { header: header(frame, x), color: new Uint8Array(256), depth: new Float32Array(64), empty: false, startedAt: 0, endedAt: 0, cpuMs: 0, workerMs: 0 };
  },
};

function fakeLayer() {
  const log: string[] = [];
  let current: FrameMsg | null = null;
  const layer = {
    beginFrame(m: FrameMsg) { current = m; log.push(`begin ${m.frame}`); },
    uploadTile(h: TileHeader) { log.push(`tile ${h.frame}:${h.x}`); },
    commit(): ShownFrame { log.push(`commit ${current!.frame}`); return { msg: current!, camera: null as never, jpeg: false, hasDepth: true, committedAt: 0 }; },
  };
  return { layer: layer as unknown as ServerLayer, log };
}

function frameMsg(frame: number, tiles: number): FrameMsg {
  return { type: 'frame', frame, seq: frame, width: 64, height: 64, scale: 1, quality: 'full', tiles, modelview: [], projection: [] };
}

function send(p: FramePipeline, frame: number, tiles: number): void {
  p.onFrame(frameMsg(frame, tiles));
  for (let i = 0; i < tiles; ++i) p.onTile(new Uint32Array([frame, i * 8]).buffer);
}

const settle = () => new Promise((r) => setTimeout(r, 0));

describe('frame pipeline', () => {
  it('uploads nothing until the frame loop asks, then one frame per displayed frame, in order', async () => {
    const { layer, log } = fakeLayer();
    const commits: FrameTiming[] = [];
    const p = new FramePipeline(layer, decoder, { onCommit: (_s, t) => commits.push(t), onError: (e) => { throw new Error(e); } });
    send(p, 1, 2);
    send(p, 2, 1);
    await settle();
    expect(log).toEqual([]);
    expect(p.readyFrames).toBe(2);
    expect(p.uploadReady()).toBe(1);
    expect(log).toEqual(['begin 1', 'tile 1:0', 'tile 1:8', 'commit 1']);
    expect(p.uploadReady()).toBe(1);
    expect(p.uploadReady()).toBe(0);
    expect(commits.map((c) => [c.frame, c.superseded])).toEqual([[1, false], [2, false]]);
  });

  it('a backlog beyond two frames is uploaded at once; only the newest of those is shown', async () => {
    const { layer } = fakeLayer();
    const commits: FrameTiming[] = [];
    const p = new FramePipeline(layer, decoder, { onCommit: (_s, t) => commits.push(t), onError: (e) => { throw new Error(e); } });
    for (let f = 1; f <= 4; ++f) send(p, f, 1);
    await settle();
    expect(p.uploadReady()).toBe(3); // 1 and 2 superseded by 3; 4 waits for the next one
    expect(p.readyFrames).toBe(1);
    expect(p.uploadReady()).toBe(1);
    expect(commits.map((c) => c.frame)).toEqual([1, 2, 3, 4]);
    expect(commits.filter((c) => c.superseded).map((c) => c.frame)).toEqual([1, 2]);
    expect(p.framesSuperseded).toBe(2);
  });

  it('held frames wait (the shown picture stays) and are all shown, in order, once released', async () => {
    const { layer } = fakeLayer();
    const commits: FrameTiming[] = [];
    const p = new FramePipeline(layer, decoder, { onCommit: (_s, t) => commits.push(t), onError: (e) => { throw new Error(e); } });
    p.hold = true;
    for (let f = 1; f <= 3; ++f) send(p, f, 1);
    await settle();
    expect(p.uploadReady()).toBe(0);
    expect(p.readyFrames).toBe(3);
    p.hold = false;
    while (p.uploadReady() > 0);
    expect(commits.map((c) => c.frame)).toEqual([1, 2, 3]);
  });

  it('frames without tiles pass through; frames of an old stream are dropped on reset', async () => {
    const { layer, log } = fakeLayer();
    const p = new FramePipeline(layer, decoder, { onCommit: () => {}, onError: (e) => { throw new Error(e); } });
    send(p, 1, 0);
    send(p, 2, 1);
    p.reset();
    send(p, 3, 1);
    await settle();
    while (p.uploadReady() > 0);
    expect(log.filter((l) => l.startsWith('commit'))).toEqual(['commit 3']);
  });

  it('reports a tile of another frame', async () => {
    const { layer } = fakeLayer();
    const errors: string[] = [];
    const p = new FramePipeline(layer, decoder, { onCommit: () => {}, onError: (e) => errors.push(e) });
    p.onFrame(frameMsg(5, 1));
    p.onTile(new Uint32Array([6, 0]).buffer);
    await settle();
    expect(errors.join()).toMatch(/tile of frame 6 inside frame 5/);
  });
});
