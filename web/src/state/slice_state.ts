// The slice planes the page works with (issue 20): one axis plane per world axis at a position
// (sagittal x, coronal y, axial z), each shown in the 3D view or not (the object's `slices`),
// and the three linked 2D views on or off. The panel, the 2D views, the address and the App
// share this one state.
import type { OpenedMsg, SlicePlaneMsg } from '../protocol/messages';
import type { Vec3 } from '../math/mat4';

export const kAxes = ['x', 'y', 'z'] as const;
export type Axis = (typeof kAxes)[number];
/** The views' names and colours, as Slicer shows them (axial red, sagittal yellow, coronal green). */
export const kAxisViews: Record<Axis, { name: string; color: string }> = {
  x: { name: 'sagittal', color: '#e8d44d' },
  y: { name: 'coronal', color: '#5fbf5f' },
  z: { name: 'axial', color: '#e0504a' },
};

export class SliceState {
  /** World position of each axis plane; null until a scene is open. */
  position: Vec3 | null = null;
  /** The axis planes drawn in the 3D view. */
  shown: [boolean, boolean, boolean] = [false, false, false];
  /** The 2D views on. */
  views = false;
  /** An oblique plane through the crosshair point, its normal fixed when it was aimed (the view's
   *  direction then, towards the eye), drawn in 3D; null: none. */
  oblique: Vec3 | null = null;
  /** The scene's box and the smallest step per axis (a grid's cell, else 1/100 of the box). */
  bounds: { min: Vec3; max: Vec3 } | null = null;
  step: Vec3 = [0.01, 0.01, 0.01];
  /** A grid or tet mesh to slice (index), or -1 when the scene has none. */
  object = -1;

  /** A new scene or object: the box, the steps, the planes it has (others at the centre). */
  fromOpened(m: OpenedMsg, selected: number): void {
    const b = m.bounds;
    this.bounds = { min: [...b.min] as Vec3, max: [...b.max] as Vec3 };
    const pick = m.objects[selected] && m.objects[selected].kind !== 'surface' ? selected : m.objects.findIndex((o) => o.kind !== 'surface');
    this.object = pick;
    const o = pick >= 0 ? m.objects[pick] : undefined;
    this.step = [0, 1, 2].map((a) => {
      const extent = b.max[a] - b.min[a];
      const d = o?.dims?.[a];
      return extent > 0 ? (d && d > 1 ? extent / (d - 1) : extent / 100) : 0.01;
    }) as Vec3;
    this.position = [0, 1, 2].map((a) => 0.5 * (b.min[a] + b.max[a])) as Vec3;
    this.shown = [false, false, false];
    this.oblique = null;
    for (const s of o?.slices ?? []) {
      if (!('axis' in s)) {
        if (!this.oblique) {
          this.oblique = [...s.normal] as Vec3;
          this.position = [...s.point] as Vec3;
        }
        continue;
      }
      const a = kAxes.indexOf(s.axis);
      this.position[a] = s.position;
      this.shown[a] = true;
    }
  }

  /** The planes shown in 3D, for the object's `slices`. */
  planes3d(): SlicePlaneMsg[] {
    if (!this.position) return [];
    const out: SlicePlaneMsg[] = [];
    kAxes.forEach((axis, a) => { if (this.shown[a]) out.push({ axis, position: this.position![a] }); });
    if (this.oblique) out.push({ point: [...this.position] as Vec3, normal: [...this.oblique] as Vec3 });
    return out;
  }

  plane(axis: Axis): SlicePlaneMsg {
    return { axis, position: this.position ? this.position[kAxes.indexOf(axis)] : 0 };
  }

  /** Moves one plane, kept inside the box. */
  setPosition(a: number, v: number): void {
    if (!this.position || !Number.isFinite(v)) return;
    const lo = this.bounds?.min[a] ?? -Infinity, hi = this.bounds?.max[a] ?? Infinity;
    this.position[a] = Math.min(hi, Math.max(lo, v));
  }
}
