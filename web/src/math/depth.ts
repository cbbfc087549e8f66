// Linear depth <-> OpenGL window depth (thesis 2.5.2; proto/README.md "Depth").
//
// Linear depth L is -z_eye. With A = P[10] and B = P[14] of the column-major projection
// (GLM's P[2][2] and P[3][2]) and glDepthRange(0, 1):
//   perspective  d = B / (2 L) + (1 - A) / 2,   L = (B / 2) / (d - (1 - A) / 2)
//   parallel     d = (-A L + B + 1) / 2,        L = (B + 1 - 2 d) / A
// These are exact for the matrix entries, so a client that draws with the same matrix
// gets the same depth buffer values as if it had rasterized the surface itself.

export type ProjectionKind = 'perspective' | 'parallel';

/** Projection kind from the last row (0 0 -1 0 or 0 0 0 1), like the server's Camera. */
export function projectionKind(p: ArrayLike<number>): ProjectionKind {
  let maxAbs = 1;
  for (let i = 0; i < 16; ++i) maxAbs = Math.max(maxAbs, Math.abs(p[i]));
  const tol = 1e-12 * maxAbs;
  const near0 = (v: number, want: number) => Math.abs(v - want) <= tol;
  if (near0(p[3], 0) && near0(p[7], 0) && near0(p[11], -1) && near0(p[15], 0)) return 'perspective';
  if (near0(p[3], 0) && near0(p[7], 0) && near0(p[11], 0) && near0(p[15], 1)) return 'parallel';
  throw new Error('projection must be perspective (last row 0 0 -1 0) or parallel (last row 0 0 0 1)');
}

export function windowDepthFromLinear(p: ArrayLike<number>, linear: number, kind = projectionKind(p)): number {
  const a = p[10], b = p[14];
  if (kind === 'perspective') return b / (2 * linear) + (1 - a) / 2;
  return (-a * linear + b + 1) / 2;
}

export function linearFromWindowDepth(p: ArrayLike<number>, window: number, kind = projectionKind(p)): number {
  const a = p[10], b = p[14];
  if (kind === 'perspective') return (b / 2) / (window - (1 - a) / 2);
  return (b + 1 - 2 * window) / a;
}

/** Near and far linear depths read from the projection (thesis 2.5.1). */
export function nearFar(p: ArrayLike<number>, kind = projectionKind(p)): { near: number; far: number } {
  const a = p[10], b = p[14];
  if (kind === 'perspective') return { near: b / (a - 1), far: b / (a + 1) };
  return { near: (b + 1) / a, far: (b - 1) / a };
}

/** GLSL for the merge passes: the same formulas, uniforms uA, uB, uPerspective. */
export const kWindowDepthGlsl = `
float windowDepthFromLinear(float linearDepth, float a, float b, bool perspective) {
  return perspective ? b / (2.0 * linearDepth) + 0.5 * (1.0 - a)
                     : 0.5 * (-a * linearDepth + b + 1.0);
}`;
