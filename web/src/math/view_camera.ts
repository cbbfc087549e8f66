// A camera as the protocol states it: modelview + projection + viewport. It mirrors the
// server's rs::Camera (server/src/math/camera.cpp) so that both sides agree on pixels,
// rays and depth: pixel (x, y) has its centre at (x + 0.5, y + 0.5), y = 0 is the TOP row,
// and depth is linear (-z_eye).
import { invert, transformPoint, transformPoint4, type Mat4, type Vec3, fromArray } from './mat4';
import { linearFromWindowDepth, nearFar, projectionKind, windowDepthFromLinear, type ProjectionKind } from './depth';

export class ViewCamera {
  readonly eyeFromWorld: Mat4;
  readonly clipFromEye: Mat4;
  readonly worldFromEye: Mat4;
  readonly kind: ProjectionKind;
  readonly near: number;
  readonly far: number;

  constructor(modelview: ArrayLike<number>, projection: ArrayLike<number>, readonly width: number, readonly height: number) {
    this.eyeFromWorld = fromArray(modelview);
    this.clipFromEye = fromArray(projection);
    this.worldFromEye = invert(this.eyeFromWorld);
    this.kind = projectionKind(this.clipFromEye);
    const nf = nearFar(this.clipFromEye, this.kind);
    this.near = nf.near;
    this.far = nf.far;
  }

  /** World point -> [pixel x, pixel y (from the top), window depth]; pixel centres at +0.5. */
  project(world: Vec3): Vec3 {
    const eye = transformPoint4(this.eyeFromWorld, [world[0], world[1], world[2], 1]);
    const clip = transformPoint4(this.clipFromEye, eye);
    const nx = clip[0] / clip[3], ny = clip[1] / clip[3], nz = clip[2] / clip[3];
    return [(nx + 1) * 0.5 * this.width, (1 - ny) * 0.5 * this.height, (nz + 1) * 0.5];
  }

  linearDepth(world: Vec3): number {
    return -transformPoint(this.eyeFromWorld, world)[2];
  }

  windowDepthFromLinear(linear: number): number {
    return windowDepthFromLinear(this.clipFromEye, linear, this.kind);
  }

  linearFromWindowDepth(window: number): number {
    return linearFromWindowDepth(this.clipFromEye, window, this.kind);
  }

  /**
   * Eye-space point at z_eye = zEye whose projection has the given NDC x, y: solves
   * P_xy (x, y) = ndc w - P_xz z - P_xw, like the server's Camera::eyePointAt.
   */
  private eyePointAt(ndcX: number, ndcY: number, zEye: number): Vec3 {
    const p = this.clipFromEye;
    const w = this.kind === 'perspective' ? -zEye : 1;
    const rx = ndcX * w - p[8] * zEye - p[12];
    const ry = ndcY * w - p[9] * zEye - p[13];
    // 2x2 block [[p0, p4], [p1, p5]] (rows): solve by Cramer's rule.
    const det = p[0] * p[5] - p[4] * p[1];
    return [(rx * p[5] - p[4] * ry) / det, (p[0] * ry - p[1] * rx) / det, zEye];
  }

  /** World point at the centre of pixel (x, y) (fractional allowed) and linear depth. */
  unproject(x: number, y: number, linear: number): Vec3 {
    const ndcX = (2 * (x + 0.5)) / this.width - 1;
    const ndcY = 1 - (2 * (y + 0.5)) / this.height;
    return transformPoint(this.worldFromEye, this.eyePointAt(ndcX, ndcY, -linear));
  }

  /** Ray through pixel (x, y): origin + t * dir reaches linear depth t (as the server's rays). */
  ray(x: number, y: number): { origin: Vec3; dir: Vec3 } {
    const a = this.unproject(x, y, 0);
    const b = this.unproject(x, y, 1);
    if (this.kind === 'perspective') {
      const origin = transformPoint(this.worldFromEye, [0, 0, 0]);
      return { origin, dir: [b[0] - origin[0], b[1] - origin[1], b[2] - origin[2]] };
    }
    return { origin: a, dir: [b[0] - a[0], b[1] - a[1], b[2] - a[2]] };
  }

  eyePosition(): Vec3 {
    return transformPoint(this.worldFromEye, [0, 0, 0]);
  }
}
