// proto/vectors/camera/cameras.json: samples computed by the server's C++ Camera
// (rays: pixel + linear depth -> world; projections: world -> window position + window
// depth + linear depth; depths: linear <-> window). The client's ViewCamera must
// reproduce them, so both sides agree on every pixel's depth.
import { describe, expect, it } from 'vitest';
import { existsSync, protoPath, readJson } from './helpers';
import { ViewCamera } from '../src/math/view_camera';
import type { Vec3 } from '../src/math/mat4';

const kFile = protoPath('vectors', 'camera', 'cameras.json');

// The vectors are doubles printed to round-trip precision; the client computes in double
// precision with another operation order (cofactor inverse vs GLM's), so results agree to
// a few ulps of the magnitudes involved.
const kPixelTol = 1e-7;  // window position, pixels
const kDepthTol = 1e-12; // window depth
const kWorldRel = 1e-10; // world position, relative to the far distance
const kLinearRel = 1e-10;

interface CameraVector {
  name: string;
  projection_kind: 'perspective' | 'parallel';
  modelview: number[];
  projection: number[];
  viewport: [number, number];
  near: number;
  far: number;
  view_direction: Vec3;
  depths: { linear: number; window: number }[];
  projections: { world: Vec3; window: Vec3; linear: number }[];
  rays: { pixel: [number, number]; depth: number; world: Vec3 }[];
}

describe('camera vectors of the C++ Camera', () => {
  it('the vectors file exists', () => {
    expect(existsSync(kFile), `missing ${kFile}: the server side writes proto/vectors/camera/cameras.json`).toBe(true);
  });
  if (!existsSync(kFile)) return;
  const cams = readJson<CameraVector[]>(kFile);

  it('has perspective, off-axis and parallel cameras', () => {
    expect(cams.map((c) => c.projection_kind)).toContain('perspective');
    expect(cams.map((c) => c.projection_kind)).toContain('parallel');
    expect(cams.length).toBeGreaterThanOrEqual(3);
  });

  for (const c of cams) {
    const cam = new ViewCamera(c.modelview, c.projection, c.viewport[0], c.viewport[1]);
    const worldTol = kWorldRel * Math.max(1, Math.abs(c.far));

    it(`${c.name}: kind, near, far`, () => {
      expect(cam.kind).toBe(c.projection_kind);
      expect(cam.near).toBeCloseTo(c.near, 9);
      expect(cam.far).toBeCloseTo(c.far, 9);
    });

    it(`${c.name}: rays (pixel + linear depth -> world)`, () => {
      expect(c.rays.length).toBeGreaterThan(0);
      for (const r of c.rays) {
        const got = cam.unproject(r.pixel[0], r.pixel[1], r.depth);
        for (let k = 0; k < 3; ++k) expect(Math.abs(got[k] - r.world[k]), `${r.pixel} ${r.depth} axis ${k}`).toBeLessThanOrEqual(worldTol);
        const ray = cam.ray(r.pixel[0], r.pixel[1]);
        for (let k = 0; k < 3; ++k) expect(Math.abs(ray.origin[k] + r.depth * ray.dir[k] - r.world[k])).toBeLessThanOrEqual(worldTol);
      }
    });

    it(`${c.name}: projections (world -> window x, y, depth; linear depth)`, () => {
      expect(c.projections.length).toBeGreaterThan(0);
      for (const p of c.projections) {
        const got = cam.project(p.world);
        expect(Math.abs(got[0] - p.window[0])).toBeLessThanOrEqual(kPixelTol);
        expect(Math.abs(got[1] - p.window[1])).toBeLessThanOrEqual(kPixelTol);
        expect(Math.abs(got[2] - p.window[2])).toBeLessThanOrEqual(kDepthTol);
        expect(Math.abs(cam.linearDepth(p.world) - p.linear)).toBeLessThanOrEqual(kLinearRel * Math.max(1, p.linear));
        // The merge's formula from the linear depth gives the rasterized depth.
        expect(Math.abs(cam.windowDepthFromLinear(p.linear) - p.window[2])).toBeLessThanOrEqual(kDepthTol);
      }
    });

    it(`${c.name}: linear <-> window depth`, () => {
      expect(c.depths.length).toBeGreaterThan(0);
      for (const d of c.depths) {
        expect(Math.abs(cam.windowDepthFromLinear(d.linear) - d.window)).toBeLessThanOrEqual(kDepthTol);
        expect(Math.abs(cam.linearFromWindowDepth(d.window) - d.linear)).toBeLessThanOrEqual(1e-9 * Math.max(1, d.linear));
      }
    });
  }
});
