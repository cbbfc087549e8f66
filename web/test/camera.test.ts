// The orbit camera keeps valid matrices (what the server's Camera::fromMatrices accepts)
// under orbit / pan / zoom, and ViewCamera's unprojection inverts its projection.
import { describe, expect, it } from 'vitest';
import { OrbitCamera, boundsCentre } from '../src/math/orbit_camera';
import { ViewCamera } from '../src/math/view_camera';
import { dot, invert, length, sub, transformDirection, type Vec3 } from '../src/math/mat4';
import { nearFar, projectionKind } from '../src/math/depth';
import { frustumForTest, lookAt, ortho, perspective } from './math_helpers';

// Seeded: the same sequence on every run (mulberry32).
function rng(seed: number) {
  return () => {
    seed |= 0; seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** What rs::Camera::fromMatrices checks (server/src/math/camera.cpp). */
function expectValidCamera(modelview: Float64Array, projection: Float64Array) {
  for (const v of [...modelview, ...projection]) expect(Number.isFinite(v)).toBe(true);
  expect([modelview[3], modelview[7], modelview[11], modelview[15]]).toEqual([0, 0, 0, 1]);
  // Rotation part orthonormal (a rigid camera), determinant +1.
  const cols: Vec3[] = [0, 1, 2].map((c) => [modelview[c * 4], modelview[c * 4 + 1], modelview[c * 4 + 2]] as Vec3);
  for (let i = 0; i < 3; ++i) {
    expect(length(cols[i])).toBeCloseTo(1, 10);
    for (let j = i + 1; j < 3; ++j) expect(dot(cols[i], cols[j])).toBeCloseTo(0, 10);
  }
  const kind = projectionKind(projection);
  const { near, far } = nearFar(projection, kind);
  if (kind === 'perspective') expect(near).toBeGreaterThan(0);
  expect(far).toBeGreaterThan(near);
}

const bounds = { min: [-75, -110, -70] as Vec3, max: [75, 75, 88] as Vec3 };

function startCamera(kind: 'perspective' | 'parallel' = 'perspective') {
  const c = boundsCentre(bounds);
  const mv = lookAt([c[0] - 400, c[1] + 140, c[2] + 120], c, [0, 0, 1]);
  const p = kind === 'perspective' ? perspective((45 * Math.PI) / 180, 1, 100, 900) : ortho(-150, 150, -150, 150, 100, 900);
  return OrbitCamera.fromMatrices(mv, p, 512, 512, bounds);
}

describe('OrbitCamera', () => {
  it('starts from the server camera: same view direction, target on the axis, z up', () => {
    const cam = startCamera();
    const c = boundsCentre(bounds);
    const v = cam.view();
    const target = v.project(cam.target);
    expect(target[0]).toBeCloseTo(256, 6);
    expect(target[1]).toBeCloseTo(256, 6);
    expect(cam.worldUp).toEqual([0, 0, 1]);
    // The bounds centre stays where the server camera shows it (at the centre here).
    const pc = v.project(c);
    expect(pc[0]).toBeCloseTo(256, 6);
    expect(pc[1]).toBeCloseTo(256, 6);
    expectValidCamera(cam.modelview(), cam.projection());
  });

  for (const kind of ['perspective', 'parallel'] as const) {
    it(`${kind}: random orbit / pan / zoom sequences keep the matrices valid and the bounds inside near..far`, () => {
      const cam = startCamera(kind);
      expect(cam.kind).toBe(kind);
      const r = rng(kind === 'perspective' ? 7 : 11);
      for (let i = 0; i < 300; ++i) {
        const op = Math.floor(r() * 3);
        if (op === 0) cam.orbit((r() - 0.5) * 2, (r() - 0.5) * 2);
        else if (op === 1) cam.pan((r() - 0.5) * 50, (r() - 0.5) * 50);
        else cam.zoom(0.7 + r() * 0.6);
        const mv = cam.modelview(), p = cam.projection();
        expectValidCamera(mv, p);
        // The pole is never crossed: the camera's up keeps a positive share of world up.
        const up = transformDirection(invert(mv), [0, 1, 0]);
        expect(dot(up, cam.worldUp)).toBeGreaterThan(0);
        const v = new ViewCamera(mv, p, 512, 512);
        for (const corner of corners()) {
          const L = v.linearDepth(corner);
          expect(L).toBeGreaterThanOrEqual(v.near - 1e-9);
          expect(L).toBeLessThanOrEqual(v.far + 1e-9);
        }
      }
    });
  }

  it('orbit keeps the target fixed at the centre and the distance', () => {
    const cam = startCamera();
    const d0 = length(sub(cam.eye, cam.target));
    cam.orbit(0.4, 0.2);
    expect(length(sub(cam.eye, cam.target))).toBeCloseTo(d0, 9);
    const t = cam.view().project(cam.target);
    expect(t[0]).toBeCloseTo(256, 6);
    expect(t[1]).toBeCloseTo(256, 6);
  });

  it('positive pitch raises the eye towards world up; it stops short of the pole', () => {
    const cam = startCamera();
    const z0 = cam.eye[2];
    cam.orbit(0, 0.3);
    expect(cam.eye[2]).toBeGreaterThan(z0);
    cam.orbit(0, 10);
    const dir = sub(cam.eye, cam.target);
    const angle = Math.acos(dot(dir, cam.worldUp) / length(dir));
    expect(angle).toBeGreaterThan((2.9 * Math.PI) / 180);
  });

  it('pan moves the scene with the pointer, one pixel per pixel at the target depth', () => {
    for (const kind of ['perspective', 'parallel'] as const) {
      const cam = startCamera(kind);
      const p = cam.target;
      const before = cam.view().project(p);
      cam.pan(30, -20);
      const after = cam.view().project(p);
      expect(after[0] - before[0]).toBeCloseTo(30, 6);
      expect(after[1] - before[1]).toBeCloseTo(-20, 6);
    }
  });

  it('zoom in makes things bigger, and is bounded', () => {
    const cam = startCamera();
    const edge: Vec3 = [cam.target[0], cam.target[1], cam.target[2] + 20];
    const y0 = cam.view().project(edge)[1];
    cam.zoom(0.5);
    const y1 = cam.view().project(edge)[1];
    expect(Math.abs(y1 - 256)).toBeGreaterThan(Math.abs(y0 - 256) * 1.5);
    for (let i = 0; i < 100; ++i) cam.zoom(0.5);
    expect(cam.distance).toBeGreaterThan(0);
    expectValidCamera(cam.modelview(), cam.projection());
  });

  it('counts versions so a frame loop sends set_camera only on change', () => {
    const cam = startCamera();
    const v = cam.version;
    cam.orbit(0, 0);
    cam.pan(0, 0);
    cam.zoom(1);
    expect(cam.version).toBe(v);
    cam.orbit(0.1, 0);
    expect(cam.version).toBe(v + 1);
  });
});

function corners(): Vec3[] {
  const out: Vec3[] = [];
  for (let i = 0; i < 8; ++i) out.push([i & 1 ? bounds.max[0] : bounds.min[0], i & 2 ? bounds.max[1] : bounds.min[1], i & 4 ? bounds.max[2] : bounds.min[2]]);
  return out;
}

describe('OrbitCamera near plane cut (slicing, thesis 5.6.4)', () => {
  for (const kind of ['perspective', 'parallel'] as const) {
    it(`${kind}: the near plane moves through the bounds with the cut, far stays, matrices stay valid`, () => {
      const cam = startCamera(kind);
      const before = nearFar(cam.projection(), kind);
      const c = boundsCentre(bounds);
      const eyeToCentre = dot(sub(c, cam.eye), sub(cam.target, cam.eye)) / length(sub(cam.target, cam.eye));
      const v0 = cam.version;
      cam.setNearCut(0.5);
      expect(cam.version).toBeGreaterThan(v0);
      const half = nearFar(cam.projection(), kind);
      expectValidCamera(cam.modelview(), cam.projection());
      // At 0.5 the plane passes through the bounds' centre.
      expect(half.near).toBeCloseTo(eyeToCentre, 6);
      expect(half.far).toBeCloseTo(before.far, 6);
      cam.setNearCut(0.99);
      const deep = nearFar(cam.projection(), kind);
      expect(deep.near).toBeGreaterThan(half.near);
      expect(deep.near).toBeLessThan(deep.far);
      expect(cam.nearCut).toBe(0.99);
      cam.setNearCut(5); // clamped below 1
      expect(cam.nearCut).toBe(0.99);
      cam.setNearCut(0);
      expect(nearFar(cam.projection(), kind).near).toBeCloseTo(before.near, 6);
    });
  }
});

describe('ViewCamera unprojection', () => {
  const cameras: [string, ViewCamera][] = [
    ['perspective', new ViewCamera(lookAt([3, 2, 5], [0, 0, 0], [0, 1, 0]), perspective(0.8, 640 / 480, 0.5, 30), 640, 480)],
    ['off-axis', new ViewCamera(lookAt([-2, 1, 4], [0.2, 0, 0], [0, 1, 0]), frustumForTest(-0.4, 0.2, -0.1, 0.3, 0.5, 25), 320, 200)],
    ['parallel', new ViewCamera(lookAt([1, 5, 2], [0, 0, 0], [0, 0, 1]), ortho(-3, 2, -1, 2, 0.5, 12), 300, 180)],
  ];
  for (const [name, cam] of cameras) {
    it(`${name}: project(unproject(pixel, L)) = pixel centre and window depth of L`, () => {
      const r = rng(3);
      for (let i = 0; i < 200; ++i) {
        const x = Math.floor(r() * cam.width), y = Math.floor(r() * cam.height);
        const L = cam.near + r() * (cam.far - cam.near);
        const w = cam.unproject(x, y, L);
        expect(cam.linearDepth(w)).toBeCloseTo(L, 8);
        const p = cam.project(w);
        expect(p[0]).toBeCloseTo(x + 0.5, 7);
        expect(p[1]).toBeCloseTo(y + 0.5, 7);
        expect(p[2]).toBeCloseTo(cam.windowDepthFromLinear(L), 9);
        // Rays are o + t d with t the linear depth (proto/README.md).
        const ray = cam.ray(x, y);
        for (let k = 0; k < 3; ++k) expect(ray.origin[k] + L * ray.dir[k]).toBeCloseTo(w[k], 7);
      }
    });
  }

  it('pixel row 0 is the top of the image', () => {
    const cam = cameras[0][1];
    const top = cam.unproject(cam.width / 2 - 0.5, 0, 5);
    const bottom = cam.unproject(cam.width / 2 - 0.5, cam.height - 1, 5);
    const upWorld = transformDirection(cam.worldFromEye, [0, 1, 0]);
    expect(dot(sub(top, bottom), upWorld)).toBeGreaterThan(0);
  });

});
