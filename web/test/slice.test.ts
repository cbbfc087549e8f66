// Slices on the page (issue 20): the binary slice message, plane coordinates, the shared slice
// state, its address form, and the client-side checks of get_slice and slices.
import { describe, expect, it } from 'vitest';
import { decodeSlice, isSliceMessage, kSliceMagic, slicePixelCentre, slicePoint } from '../src/protocol/slice';
import { SliceState } from '../src/state/slice_state';
import { readViewState, writeViewState } from '../src/state/url_state';
import { checkClientMessage, type OpenedMsg } from '../src/protocol/messages';

function sliceMessage(w: number, h: number, values: boolean): ArrayBuffer {
  const n = w * h;
  const buf = new ArrayBuffer(32 + n * 4 + (values ? n * 4 : 0));
  const v = new DataView(buf);
  v.setUint32(0, kSliceMagic, true);
  v.setUint16(4, 1, true);
  v.setUint16(6, 32, true);
  v.setUint32(8, w, true);
  v.setUint32(12, h, true);
  v.setUint32(16, values ? 1 : 0, true);
  v.setUint32(20, 3, true);
  for (let i = 0; i < n * 4; i++) v.setUint8(32 + i, i & 255);
  if (values) for (let i = 0; i < n; i++) v.setFloat32(32 + n * 4 + i * 4, i === 1 ? NaN : i * 0.5, true);
  return buf;
}

describe('slice message', () => {
  it('decodes colours and values as protocol.md lays them out', () => {
    const m = decodeSlice(sliceMessage(3, 2, true));
    expect([m.width, m.height, m.object]).toEqual([3, 2, 3]);
    expect(Array.from(m.rgba.slice(0, 6))).toEqual([0, 1, 2, 3, 4, 5]);
    expect(m.values![0]).toBe(0);
    expect(Number.isNaN(m.values![1])).toBe(true);
    expect(m.values![5]).toBe(2.5);
    expect(decodeSlice(sliceMessage(2, 2, false)).values).toBeNull();
    expect(isSliceMessage(sliceMessage(1, 1, false))).toBe(true);
  });

  it('refuses what is not a whole version 1 message', () => {
    expect(() => decodeSlice(new ArrayBuffer(8))).toThrow(/magic/);
    expect(() => decodeSlice(sliceMessage(4, 4, true).slice(0, 100))).toThrow(/needs/);
    const b = sliceMessage(1, 1, false);
    new DataView(b).setUint16(4, 2, true);
    expect(() => decodeSlice(b)).toThrow(/version 2/);
  });

  it('maps pixel centres to plane and world coordinates', () => {
    const m = { rect: [-2, -1, 2, 1], viewport: [40, 20], origin: [0, 0, 0.3], u: [1, 0, 0], v: [0, 1, 0] };
    const close = (a: number[], b: number[]) => a.forEach((x, k) => expect(x).toBeCloseTo(b[k], 12));
    close(slicePixelCentre(m, 0, 0), [-1.95, 0.95]);
    close(slicePixelCentre(m, 39, 19), [1.95, -0.95]);
    expect(slicePoint(m, 0.5, -0.25)).toEqual([0.5, -0.25, 0.3]);
  });
});

const opened = {
  type: 'opened', bounds: { min: [-1, -2, 0], max: [1, 2, 4] },
  objects: [{ data: 'gen:sphere:9', mode: 'iso', kind: 'grid', dims: [9, 17, 5], slices: [{ axis: 'z', position: 1.5 }] }],
} as unknown as OpenedMsg;

describe('slice state', () => {
  it('takes the box, a cell per step and the planes the object has', () => {
    const s = new SliceState();
    s.fromOpened(opened, 0);
    expect(s.position).toEqual([0, 0, 1.5]);
    expect(s.step).toEqual([0.25, 0.25, 1]);
    expect(s.shown).toEqual([false, false, true]);
    expect(s.planes3d()).toEqual([{ axis: 'z', position: 1.5 }]);
    s.setPosition(0, 7);
    expect(s.position![0]).toBe(1); // kept inside the box
    s.shown = [true, false, true];
    expect(s.planes3d()).toEqual([{ axis: 'x', position: 1 }, { axis: 'z', position: 1.5 }]);
  });

  it('a surface-only scene has nothing to slice', () => {
    const s = new SliceState();
    s.fromOpened({ ...opened, objects: [{ data: 'a.ply', mode: 'opaque', kind: 'surface' }] } as unknown as OpenedMsg, 0);
    expect(s.object).toBe(-1);
  });

  it('goes into the address and back', () => {
    const q = new URLSearchParams('scene=x');
    writeViewState(q, { slices: { position: [0.1, -0.25, 3], shown: [true, false, true], views: true } });
    expect(q.get('slices')).toBe('0.1,-0.25,3,xz,2d');
    expect(readViewState(q).state.slices).toEqual({ position: [0.1, -0.25, 3], shown: [true, false, true], views: true, oblique: null });
    const bad = readViewState(new URLSearchParams('slices=1,2'));
    expect(bad.state.slices).toBeUndefined();
    expect(bad.problems[0]).toMatch(/slices/);
    writeViewState(q, { slices: { position: [1, 2, 3], shown: [false, false, false], views: false, oblique: [0, 0.6, 0.8] } });
    expect(q.get('slices')).toBe('1,2,3,n0:0.6:0.8');
    expect(readViewState(q).state.slices?.oblique).toEqual([0, 0.6, 0.8]);
    expect(readViewState(new URLSearchParams('slices=1,2,3,n0:0:0')).problems[0]).toMatch(/slices/);
    writeViewState(q, { slices: { position: [0, 0, 0], shown: [false, false, false], views: false } });
    expect(q.has('slices')).toBe(false); // nothing to restore
  });
});

describe('stream settings in the address', () => {
  it('round-trips and reports what does not parse', () => {
    const q = new URLSearchParams();
    writeViewState(q, { stream: { color: 'png', jpeg_quality: 90, target_fps: 15 } });
    expect(q.get('stream')).toBe('png,90,15');
    expect(readViewState(q).state.stream).toEqual({ color: 'png', jpeg_quality: 90, target_fps: 15 });
    expect(readViewState(new URLSearchParams('stream=jpeg,,30')).state.stream).toEqual({ color: 'jpeg', target_fps: 30 });
    const bad = readViewState(new URLSearchParams('stream=gif,500'));
    expect(bad.state.stream).toBeUndefined();
    expect(bad.problems[0]).toMatch(/colour "gif", quality "500"/);
  });
});

describe('the transfer function in the address', () => {
  it('keeps the opacity points and refuses what is not one', () => {
    const q = new URLSearchParams();
    writeViewState(q, { tf: [{ x: 0, a: 0 }, { x: 0.25, a: 0.5 }, { x: 1, a: 1 }] });
    expect(q.get('tf')).toBe('0:0,0.25:0.5,1:1');
    expect(readViewState(q).state.tf).toEqual([{ x: 0, a: 0 }, { x: 0.25, a: 0.5 }, { x: 1, a: 1 }]);
    for (const bad of ['0:0', '0:0,0.5:2', '0.5:0,0.2:1', 'a:b,c:d']) {
      const r = readViewState(new URLSearchParams(`tf=${bad}`));
      expect(r.state.tf).toBeUndefined();
      expect(r.problems[0]).toMatch(/^tf /);
    }
  });
});

describe('client checks', () => {
  it('get_slice and slices name the field the server names', () => {
    expect(checkClientMessage({ type: 'get_slice', plane: { axis: 'z', position: 0 }, viewport: [8, 8] })).toBeNull();
    expect(checkClientMessage({ type: 'get_slice', viewport: [8, 8] })?.field).toBe('plane');
    expect(checkClientMessage({ type: 'get_slice', plane: { axis: 'w', position: 0 }, viewport: [8, 8] })?.field).toBe('plane.axis');
    expect(checkClientMessage({ type: 'set_params', slices: [{ axis: 'q', position: 0 }] })?.field).toBe('slices[0].axis');
    expect(checkClientMessage({ type: 'set_params', slices: null })).toBeNull();
    expect(checkClientMessage({ type: 'set_params', slices: [{ point: [0, 0, 0], normal: [0, 0, 0] }] })?.field).toBe('slices[0].normal');
    expect(checkClientMessage({ type: 'set_params', colormap: { stops: [[0, 0, 0, 0], [1, 1, 1, 1]] } })).toBeNull();
    expect(checkClientMessage({ type: 'set_params', colormap: { stops: [[0, 0, 0]] } })?.field).toBe('colormap.stops');
    expect(checkClientMessage({ type: 'set_lights', lights: [{ type: 'directional', direction: [1, 0, 0], intensity: 0.5 }] })).toBeNull();
    expect(checkClientMessage({ type: 'set_lights', lights: [{ type: 'spot' }] })?.field).toBe('lights[0].type');
  });
});
