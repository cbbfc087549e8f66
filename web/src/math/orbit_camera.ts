// The interactive camera: a turntable orbit around a target point. It produces the
// modelview / projection pair sent in set_camera. Near and far are fitted to the scene
// bounds every time, so depth precision follows the zoom (and the A, B of the projection
// change with it: the merge must use the camera each frame was rendered with).
import {
  add, cross, dot, invert, length, lookAt, normalize, ortho, perspective, rotate, scale, sub,
  transformDirection, transformPoint, type Mat4, type Vec3,
} from './mat4';
import { projectionKind, type ProjectionKind } from './depth';
import { ViewCamera } from './view_camera';

export interface Bounds {
  min: Vec3;
  max: Vec3;
}

/** Closest pitch to the turntable axis; keeps the view from flipping over the pole. */
const kMinPoleAngle = (3 * Math.PI) / 180;

export interface OrbitState {
  target: Vec3; dir: Vec3; distance: number; up: Vec3; fovY: number; kind: ProjectionKind;
}

export class OrbitCamera {
  target: Vec3 = [0, 0, 0];
  distance = 3;
  /** Unit vector from the target to the eye. */
  private offsetDir: Vec3 = [0, 0, 1];
  /** The turntable axis (world up). */
  worldUp: Vec3 = [0, 1, 0];
  fovY = (45 * Math.PI) / 180;
  kind: ProjectionKind = 'perspective';
  width = 512;
  height = 512;
  bounds: Bounds = { min: [-1, -1, -1], max: [1, 1, 1] };
  /** Incremented on every change, so a frame loop can tell if the camera moved. */
  version = 0;
  /** Slicing by the near plane (thesis 5.6.4): the fraction of the bounds' depth, from their
   * front, that the near plane cuts away (0 = none, below 1). Server and page cut alike. */
  private nearCutFraction = 0;
  /** Exact matrices to show instead of the orbit's (benchmarks revisit a camera they saw);
   * any orbit, pan, zoom or projection change goes back to the orbit. */
  private pinned: { modelview: number[]; projection: number[] } | null = null;

  /** Shows exactly this modelview and projection until the camera is next moved. */
  pin(modelview: ArrayLike<number>, projection: ArrayLike<number>): void {
    this.pinned = { modelview: Array.from(modelview), projection: Array.from(projection) };
    this.version++;
  }

  private unpin(): void {
    this.pinned = null;
  }

  /** Starts from a camera the server proposed (opened.camera) and the scene bounds. */
  static fromMatrices(modelview: ArrayLike<number>, projection: ArrayLike<number>, width: number, height: number, bounds: Bounds): OrbitCamera {
    const cam = new OrbitCamera();
    cam.bounds = bounds;
    cam.width = width;
    cam.height = height;
    const view = new ViewCamera(modelview, projection, width, height);
    const worldFromEye = view.worldFromEye;
    const forward = normalize(transformDirection(worldFromEye, [0, 0, -1]));
    const camUp = normalize(transformDirection(worldFromEye, [0, 1, 0]));
    cam.kind = projectionKind(projection);
    const p = Array.from(projection);
    const centre = boundsCentre(bounds);
    let eye: Vec3;
    if (cam.kind === 'perspective') {
      eye = transformPoint(worldFromEye, [0, 0, 0]);
      cam.fovY = 2 * Math.atan(1 / p[5]);
    } else {
      // A parallel view has no eye point; put one in front of the bounds on the view axis.
      const halfHeight = 1 / p[5];
      cam.fovY = (45 * Math.PI) / 180;
      const d = halfHeight / Math.tan(cam.fovY / 2);
      const onAxis = transformPoint(worldFromEye, [0, 0, 0]);
      const t = dot(sub(centre, onAxis), forward);
      eye = sub(add(onAxis, scale(forward, t)), scale(forward, d));
    }
    const t = dot(sub(centre, eye), forward);
    const dist = t > 1e-9 ? t : length(sub(centre, eye));
    cam.target = t > 1e-9 ? add(eye, scale(forward, t)) : centre;
    cam.distance = Math.max(dist, 1e-6);
    cam.offsetDir = scale(forward, -1);
    cam.worldUp = nearestAxis(camUp);
    cam.version++;
    return cam;
  }

  get eye(): Vec3 {
    return add(this.target, scale(this.offsetDir, this.distance));
  }

  /** What a link restores (state/url_state.ts): target, the direction to the eye, distance, up, field of view, kind. */
  get state(): OrbitState {
    return { target: [...this.target], dir: [...this.offsetDir], distance: this.distance, up: [...this.worldUp], fovY: this.fovY, kind: this.kind };
  }

  setState(s: OrbitState): void {
    const n = length(s.dir);
    if (!(n > 0) || !(s.distance > 0) || !(s.fovY > 0 && s.fovY < Math.PI) || !(length(s.up) > 0)) throw new Error('camera state: a zero direction or up, or a distance or field of view out of range');
    this.unpin();
    this.target = [...s.target];
    this.offsetDir = scale(s.dir, 1 / n);
    this.distance = s.distance;
    this.worldUp = normalize(s.up);
    this.fovY = s.fovY;
    this.kind = s.kind;
    this.version++;
  }

  /** Turntable rotation: yaw about worldUp, then pitch about the camera's right axis (radians). */
  orbit(yaw: number, pitch: number): void {
    if (!Number.isFinite(yaw) || !Number.isFinite(pitch) || (yaw === 0 && pitch === 0)) return;
    this.unpin();
    let dir = rotate(this.offsetDir, this.worldUp, -yaw);
    const right = normalize(cross(this.worldUp, dir));
    // Keep the angle between dir and the pole inside [kMinPoleAngle, pi - kMinPoleAngle].
    const angle = Math.acos(Math.max(-1, Math.min(1, dot(dir, this.worldUp))));
    const wanted = Math.max(kMinPoleAngle, Math.min(Math.PI - kMinPoleAngle, angle - pitch));
    dir = rotate(dir, right, wanted - angle);
    this.offsetDir = normalize(dir);
    this.version++;
  }

  /** Moves the target in the view plane by a number of pixels. */
  pan(dxPixels: number, dyPixels: number): void {
    if (dxPixels === 0 && dyPixels === 0) return;
    this.unpin();
    const worldPerPixel = (2 * this.halfHeightAtTarget()) / this.height;
    const view = this.modelview();
    const worldFromEye = invert(view);
    const right = transformDirection(worldFromEye, [1, 0, 0]);
    const up = transformDirection(worldFromEye, [0, 1, 0]);
    this.target = add(this.target, add(scale(right, -dxPixels * worldPerPixel), scale(up, dyPixels * worldPerPixel)));
    this.version++;
  }

  /** factor < 1 zooms in. The distance stays within sensible multiples of the scene size. */
  zoom(factor: number): void {
    if (!(factor > 0) || factor === 1) return;
    this.unpin();
    const r = boundsRadius(this.bounds);
    this.distance = Math.min(Math.max(this.distance * factor, r * 0.02), r * 50);
    this.version++;
  }

  setViewport(width: number, height: number): void {
    if (width === this.width && height === this.height) return;
    this.unpin();
    this.width = width;
    this.height = height;
    this.version++;
  }

  get nearCut(): number { return this.nearCutFraction; }

  setNearCut(f: number): void {
    const v = Math.min(Math.max(f, 0), 0.99);
    if (v === this.nearCutFraction) return;
    this.unpin();
    this.nearCutFraction = v;
    this.version++;
  }

  setKind(kind: ProjectionKind): void {
    if (kind === this.kind) return;
    this.unpin();
    this.kind = kind;
    this.version++;
  }

  /** Half height of the view at the target's depth (what a parallel view shows). */
  halfHeightAtTarget(): number {
    return this.distance * Math.tan(this.fovY / 2);
  }

  modelview(): Mat4 {
    const dir = this.offsetDir;
    // Up for lookAt: worldUp, unless the view is nearly along it (kMinPoleAngle keeps it off).
    return lookAt(this.eye, this.target, this.worldUp.map((v, i) => v + 1e-12 * dir[i]) as Vec3);
  }

  /** Near and far fitted around the bounds (with a margin for axes and labels). */
  nearFar(): { near: number; far: number } {
    const r = boundsRadius(this.bounds) * 1.3;
    const c = boundsCentre(this.bounds);
    const forward = scale(this.offsetDir, -1);
    const centreDepth = dot(sub(c, this.eye), forward);
    const far = Math.max(centreDepth + r, r * 1e-3);
    // Perspective depth precision falls with far / near: keep near >= far / 1000. A
    // parallel view may start behind its eye (glOrtho allows near < 0), so zooming in,
    // which moves the eye into the bounds, never clips them.
    // The near cut: a plane through the bounds (sphere) at the chosen fraction of its depth.
    const r0 = boundsRadius(this.bounds);
    const cut = centreDepth - r0 + this.nearCutFraction * 2 * r0;
    if (this.kind === 'parallel') {
      const near = this.nearCutFraction > 0 ? Math.max(centreDepth - r, cut) : centreDepth - r;
      return { near, far: centreDepth + r };
    }
    let near = Math.max(centreDepth - r, far / 1000);
    if (this.nearCutFraction > 0) near = Math.min(Math.max(near, cut), far * 0.999);
    return { near, far };
  }

  projection(): Mat4 {
    const { near, far } = this.nearFar();
    const aspect = this.width / this.height;
    if (this.kind === 'perspective') return perspective(this.fovY, aspect, near, far);
    const hh = this.halfHeightAtTarget();
    return ortho(-hh * aspect, hh * aspect, -hh, hh, near, far);
  }

  view(): ViewCamera {
    if (this.pinned) return new ViewCamera(this.pinned.modelview, this.pinned.projection, this.width, this.height);
    return new ViewCamera(this.modelview(), this.projection(), this.width, this.height);
  }
}

export function boundsCentre(b: Bounds): Vec3 {
  return scale(add(b.min, b.max), 0.5);
}

export function boundsRadius(b: Bounds): number {
  return Math.max(0.5 * length(sub(b.max, b.min)), 1e-6);
}

function nearestAxis(v: Vec3): Vec3 {
  let best = 0;
  for (let i = 1; i < 3; ++i) if (Math.abs(v[i]) > Math.abs(v[best])) best = i;
  const axis: Vec3 = [0, 0, 0];
  axis[best] = Math.sign(v[best]) || 1;
  return axis;
}
