// Linear <-> window depth (thesis 2.5.2) for both projections, against the formulas of
// proto/README.md and against direct projection of eye-space points.
import { describe, expect, it } from 'vitest';
import { linearFromWindowDepth, nearFar, projectionKind, windowDepthFromLinear } from '../src/math/depth';
import { ortho, perspective, frustumForTest } from './math_helpers';
import { transformPoint4 } from '../src/math/mat4';

function windowDepthByProjection(p: Float64Array, linear: number): number {
  const clip = transformPoint4(p, [0.3, -0.2, -linear, 1]);
  return (clip[2] / clip[3] + 1) / 2;
}

const projections: [string, Float64Array][] = [
  ['perspective', perspective((45 * Math.PI) / 180, 1.5, 0.1, 100)],
  ['off-axis frustum', frustumForTest(-0.3, 0.1, -0.05, 0.2, 0.5, 20)],
  ['parallel', ortho(-2, 2, -1, 1, 0.5, 10)],
  ['parallel, near < 0', ortho(-1, 3, -2, 1, -5, 5)],
];

describe('window depth', () => {
  for (const [name, p] of projections) {
    it(`${name}: near -> 0, far -> 1, and the formula matches projecting a point`, () => {
      const { near, far } = nearFar(p);
      expect(windowDepthFromLinear(p, near)).toBeCloseTo(0, 12);
      expect(windowDepthFromLinear(p, far)).toBeCloseTo(1, 12);
      for (let i = 0; i <= 20; ++i) {
        const L = near + ((far - near) * i) / 20;
        const d = windowDepthFromLinear(p, L);
        expect(d).toBeCloseTo(windowDepthByProjection(p, L), 12);
        expect(linearFromWindowDepth(p, d)).toBeCloseTo(L, 9);
      }
    });
  }

  it('uses exactly the README formulas with A = P[10], B = P[14]', () => {
    const p = perspective(1, 1, 0.25, 40);
    const A = p[10], B = p[14], L = 3.5;
    expect(windowDepthFromLinear(p, L)).toBe(B / (2 * L) + (1 - A) / 2);
    const q = ortho(-1, 1, -1, 1, 0.25, 40);
    expect(windowDepthFromLinear(q, L)).toBe((-q[10] * L + q[14] + 1) / 2);
    expect(linearFromWindowDepth(p, 0.7)).toBe((B / 2) / (0.7 - (1 - A) / 2));
  });

  it('perspective depth is monotonic and maps +inf to the far-plane limit (1 - A) / 2', () => {
    const p = perspective(1, 1, 0.25, 40);
    expect(windowDepthFromLinear(p, Infinity)).toBeCloseTo((1 - p[10]) / 2, 15);
    expect(windowDepthFromLinear(p, 2)).toBeLessThan(windowDepthFromLinear(p, 2.001));
  });

  it('tells the projection kinds apart and refuses others', () => {
    expect(projectionKind(perspective(1, 1, 1, 2))).toBe('perspective');
    expect(projectionKind(ortho(-1, 1, -1, 1, 1, 2))).toBe('parallel');
    const bad = perspective(1, 1, 1, 2);
    bad[15] = 1;
    expect(() => projectionKind(bad)).toThrow(/perspective|parallel/);
  });
});
