// Reference matrices for tests, written from the OpenGL man pages independently of
// src/math (except perspective / ortho, re-exported to build cameras).
export { perspective, ortho, lookAt } from '../src/math/mat4';

/** glFrustum. */
export function frustumForTest(l: number, r: number, b: number, t: number, n: number, f: number): Float64Array {
  const m = new Float64Array(16);
  m[0] = (2 * n) / (r - l);
  m[5] = (2 * n) / (t - b);
  m[8] = (r + l) / (r - l);
  m[9] = (t + b) / (t - b);
  m[10] = -(f + n) / (f - n);
  m[11] = -1;
  m[14] = (-2 * f * n) / (f - n);
  return m;
}
