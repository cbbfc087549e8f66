// Particles advected through the volume's gradient, entirely on the GPU.
//
// The server's summary carries a coarse preview grid of the volume (get_summary); its
// gradient (central differences, in value per world unit, scaled so the largest has length
// 1) goes into an RGBA8_SNORM 3D texture (xyz gradient, w value). Every frame a transform
// feedback pass moves the particles (position xyz, age w) along the gradient, uphill,
// with a small swirl around the up axis so that the flow does not freeze on ridges, and
// respawns those that left the bounds or lived their lifetime at random positions.
// A subset's recent positions are copied each frame into a ring texture (one row per
// frame, via a pixel-unpack buffer: no CPU round trip) and drawn as trajectories.
import { Program } from '../gl/program';
import { createTexture3D } from '../gl/texture';
import { PointSprites } from '../gl/points';
import type { Bounds } from '../math/orbit_camera';

export interface PreviewGrid {
  dims: [number, number, number];
  bounds: Bounds;
  /** nx*ny*nz values in 0..255, x fastest, then y, then z. */
  data: Uint8Array;
}

export function decodeBase64(b64: string): Uint8Array {
  if (typeof atob === 'function') {
    const s = atob(b64);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; ++i) out[i] = s.charCodeAt(i);
    return out;
  }
  return new Uint8Array(Buffer.from(b64, 'base64'));
}

/**
 * Central-difference gradient of the preview (one-sided at the border) in value per world
 * unit, normalized so the largest magnitude is 1; w holds the value in [0, 1].
 */
export function gradientField(grid: PreviewGrid): { data: Float32Array; maxMagnitude: number } {
  const [nx, ny, nz] = grid.dims;
  const spacing = [0, 1, 2].map((a) => (grid.bounds.max[a] - grid.bounds.min[a]) / Math.max(1, grid.dims[a] - 1));
  const v = grid.data;
  const at = (x: number, y: number, z: number) => v[(z * ny + y) * nx + x];
  const out = new Float32Array(nx * ny * nz * 4);
  let maxMag = 0;
  for (let z = 0; z < nz; ++z) {
    for (let y = 0; y < ny; ++y) {
      for (let x = 0; x < nx; ++x) {
        const x0 = Math.max(0, x - 1), x1 = Math.min(nx - 1, x + 1);
        const y0 = Math.max(0, y - 1), y1 = Math.min(ny - 1, y + 1);
        const z0 = Math.max(0, z - 1), z1 = Math.min(nz - 1, z + 1);
        const gx = x1 > x0 ? (at(x1, y, z) - at(x0, y, z)) / ((x1 - x0) * spacing[0] * 255) : 0;
        const gy = y1 > y0 ? (at(x, y1, z) - at(x, y0, z)) / ((y1 - y0) * spacing[1] * 255) : 0;
        const gz = z1 > z0 ? (at(x, y, z1) - at(x, y, z0)) / ((z1 - z0) * spacing[2] * 255) : 0;
        const i = ((z * ny + y) * nx + x) * 4;
        out[i] = gx; out[i + 1] = gy; out[i + 2] = gz; out[i + 3] = at(x, y, z) / 255;
        maxMag = Math.max(maxMag, Math.hypot(gx, gy, gz));
      }
    }
  }
  if (maxMag > 0) for (let i = 0; i < out.length; i += 4) { out[i] /= maxMag; out[i + 1] /= maxMag; out[i + 2] /= maxMag; }
  return { data: out, maxMagnitude: maxMag };
}

/**
 * Gradient (unit-scaled, components in [-1, 1]) and value (in [0, 1]) as RGBA8_SNORM:
 * eight-bit texels filter several times faster than half floats in SwiftShader, zero stays
 * exactly zero (no drift in flat regions), and 1/127 of the largest gradient is plenty for
 * advection.
 */
export function packGradient(field: Float32Array): Int8Array {
  const out = new Int8Array(field.length);
  for (let i = 0; i < field.length; ++i) out[i] = Math.round(Math.max(-1, Math.min(1, field[i])) * 127);
  return out;
}

const kAdvectVertex = `#version 300 es
precision highp float;
precision highp int;
layout(location = 0) in vec4 aState;
uniform highp sampler3D uField;
uniform vec3 uBoundsMin;
uniform vec3 uBoundsSize;
uniform vec3 uUp;
uniform float uDt;
uniform float uSpeed;        // world units per second at the largest gradient
uniform uint uFrame;
out vec4 vState;

uint hash(uint x) {
  x ^= x >> 16; x *= 0x7feb352du; x ^= x >> 15; x *= 0x846ca68bu; x ^= x >> 16;
  return x;
}
float rand(uint a, uint b) { return float(hash(a * 0x9e3779b9u ^ hash(b))) / 4294967296.0; }

void main() {
  uint id = uint(gl_VertexID);
  vec3 p = aState.xyz;
  float age = aState.w;
  // Golden-ratio sequence: a per-particle lifetime in [2, 6) s for one multiply.
  float lifetime = 2.0 + 4.0 * fract(float(id) * 0.61803398875);
  vec3 uvw = (p - uBoundsMin) / uBoundsSize;
  bool outside = any(lessThan(uvw, vec3(0.0))) || any(greaterThan(uvw, vec3(1.0)));
  if (age < 0.0 || age > lifetime || outside) {
    uint seed = id ^ (uFrame * 0x27d4eb2du);
    p = uBoundsMin + uBoundsSize * vec3(rand(seed, 1u), rand(seed, 2u), rand(seed, 3u));
    // Spread the first ages so that respawns do not come in waves.
    age = age < 0.0 ? -age * lifetime : 0.0;
  } else {
    vec3 g = texture(uField, uvw).xyz;
    // cross(up, g) has the length of g's part across up: a swirl as strong as the climb.
    p += uDt * uSpeed * (g + 0.6 * cross(uUp, g));
    age += uDt;
  }
  vState = vec4(p, age);
}`;

const kDiscardFragment = `#version 300 es
precision highp float;
out vec4 outColor;
void main() { outColor = vec4(0.0); }`;

const kTrailVertex = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D uHistory; // x: particle, y: frame slot
uniform int uParticles;
uniform int uSlots;
uniform int uHead;                // slot written last
uniform int uValidSlots;          // slots written so far (<= uSlots)
uniform mat4 uClipFromWorld;
out float vFade;
void main() {
  int seg = gl_VertexID / 2;
  int end = gl_VertexID - seg * 2;
  int particle = seg % uParticles;
  int back = seg / uParticles;                    // 0 = newest segment
  int newer = (uHead - back + uSlots) % uSlots;
  int older = (newer - 1 + uSlots) % uSlots;
  vec4 a = texelFetch(uHistory, ivec2(particle, newer), 0);
  vec4 b = texelFetch(uHistory, ivec2(particle, older), 0);
  // A respawn resets the age: the segment would jump across the volume.
  bool broken = back + 1 >= uValidSlots || a.w < b.w || a.w < 0.0 || b.w < 0.0;
  vec4 s = end == 0 ? a : b;
  vFade = 1.0 - float(back + end) / float(uSlots);
  gl_Position = broken ? vec4(2.0, 2.0, 2.0, 1.0) : uClipFromWorld * vec4(s.xyz, 1.0);
}`;

const kTrailFragment = `#version 300 es
precision highp float;
in float vFade;
uniform vec3 uColor;
layout(location = 0) out vec4 outColor;
void main() { outColor = vec4(uColor * (0.35 + 0.65 * vFade), 1.0); }`;

export const kMaxParticles = 1 << 20;

export class ParticleSystem {
  private readonly advect: Program;
  private readonly trail: Program;
  readonly points: PointSprites;
  private readonly vaos: WebGLVertexArrayObject[] = [];
  private readonly buffers: WebGLBuffer[] = [];
  private readonly tf: WebGLTransformFeedback;
  private readonly emptyVao: WebGLVertexArrayObject;
  private field: WebGLTexture | null = null;
  private history: WebGLTexture | null = null;
  private current = 0;
  private frame = 0;
  private capacity = 0;
  count = 0;
  bounds: Bounds = { min: [0, 0, 0], max: [1, 1, 1] };
  up: [number, number, number] = [0, 0, 1];
  readonly trailParticles = 256;
  readonly trailSlots = 48;
  private head = 0;
  private validSlots = 0;
  speedFraction = 0.12;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.advect = new Program(gl, kAdvectVertex, kDiscardFragment, { transformFeedbackVaryings: ['vState'] });
    this.trail = new Program(gl, kTrailVertex, kTrailFragment);
    this.points = new PointSprites(gl, new URLSearchParams(globalThis.location?.search ?? '').get('instanced') === '1');
    this.tf = gl.createTransformFeedback()!;
    this.emptyVao = gl.createVertexArray()!;
  }

  get ready(): boolean {
    return this.field !== null;
  }

  setField(grid: PreviewGrid, up: [number, number, number]): void {
    const gl = this.gl;
    const { data } = gradientField(grid);
    if (this.field) gl.deleteTexture(this.field);
    this.field = createTexture3D(gl, {
      width: grid.dims[0], height: grid.dims[1], depth: grid.dims[2],
      internalFormat: gl.RGBA8_SNORM, format: gl.RGBA, type: gl.BYTE, data: packGradient(data),
    });
    this.bounds = grid.bounds;
    this.up = up;
    this.respawnAll();
  }

  /** Sets the particle count (0..kMaxParticles); particles restart at random positions. */
  setCount(count: number): void {
    const n = Math.max(0, Math.min(kMaxParticles, Math.floor(count)));
    if (n === this.count) return;
    this.count = n;
    this.respawnAll();
  }

  private respawnAll(): void {
    const gl = this.gl;
    const n = this.count;
    if (n > this.capacity) {
      for (const b of this.buffers) gl.deleteBuffer(b);
      for (const v of this.vaos) gl.deleteVertexArray(v);
      this.buffers.length = 0;
      this.vaos.length = 0;
      this.capacity = n;
      for (let i = 0; i < 2; ++i) {
        const buf = gl.createBuffer()!;
        gl.bindBuffer(gl.ARRAY_BUFFER, buf);
        gl.bufferData(gl.ARRAY_BUFFER, n * 16, gl.DYNAMIC_COPY);
        const vao = gl.createVertexArray()!;
        gl.bindVertexArray(vao);
        gl.enableVertexAttribArray(0);
        gl.vertexAttribPointer(0, 4, gl.FLOAT, false, 16, 0);
        gl.bindVertexArray(null);
        this.buffers.push(buf);
        this.vaos.push(vao);
      }
      gl.bindBuffer(gl.ARRAY_BUFFER, null);
    }
    if (n === 0 || this.buffers.length === 0) return;
    // Negative ages mark "respawn now"; their magnitude staggers the first lifetimes.
    const init = new Float32Array(n * 4);
    for (let i = 0; i < n; ++i) init[i * 4 + 3] = -((i * 0.618034) % 1) - 1e-3;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers[this.current]);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, init);
    gl.bindBuffer(gl.ARRAY_BUFFER, null);
    this.validSlots = 0;
    if (!this.history) {
      this.history = gl.createTexture()!;
      gl.bindTexture(gl.TEXTURE_2D, this.history);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, this.trailParticles, this.trailSlots);
    }
  }

  /** One advection step of dt seconds (transform feedback; nothing is drawn). */
  step(dt: number): void {
    if (!this.ready || this.count === 0) return;
    const gl = this.gl;
    const src = this.current, dst = 1 - src;
    const size = [0, 1, 2].map((a) => Math.max(1e-9, this.bounds.max[a] - this.bounds.min[a]));
    const diag = Math.hypot(size[0], size[1], size[2]);
    this.advect.use()
      .texture('uField', 0, gl.TEXTURE_3D, this.field)
      .vec3('uBoundsMin', this.bounds.min)
      .vec3('uBoundsSize', size)
      .vec3('uUp', this.up)
      .float('uDt', Math.min(dt, 0.1))
      .float('uSpeed', this.speedFraction * diag);
    gl.uniform1ui(this.advect.location('uFrame'), this.frame++ >>> 0);
    gl.bindVertexArray(this.vaos[src]);
    gl.bindTransformFeedback(gl.TRANSFORM_FEEDBACK, this.tf);
    gl.bindBufferBase(gl.TRANSFORM_FEEDBACK_BUFFER, 0, this.buffers[dst]);
    gl.enable(gl.RASTERIZER_DISCARD);
    gl.beginTransformFeedback(gl.POINTS);
    gl.drawArrays(gl.POINTS, 0, this.count);
    gl.endTransformFeedback();
    gl.disable(gl.RASTERIZER_DISCARD);
    gl.bindBufferBase(gl.TRANSFORM_FEEDBACK_BUFFER, 0, null);
    gl.bindTransformFeedback(gl.TRANSFORM_FEEDBACK, null);
    gl.bindVertexArray(null);
    this.current = dst;
    this.recordHistory();
  }

  /** Copies the first trailParticles states into the next history row, GPU to GPU. */
  private recordHistory(): void {
    const gl = this.gl;
    const n = Math.min(this.trailParticles, this.count);
    if (n === 0 || !this.history) return;
    this.head = (this.head + 1) % this.trailSlots;
    gl.bindBuffer(gl.PIXEL_UNPACK_BUFFER, this.buffers[this.current]);
    gl.bindTexture(gl.TEXTURE_2D, this.history);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, this.head, n, 1, gl.RGBA, gl.FLOAT, 0);
    gl.bindBuffer(gl.PIXEL_UNPACK_BUFFER, null);
    this.validSlots = Math.min(this.trailSlots, this.validSlots + 1);
  }

  pointSize(): number {
    return this.count > 200000 ? 1.5 : this.count > 20000 ? 2 : 3;
  }

  draw(clipFromWorld: Float32Array): void {
    if (!this.ready || this.count === 0) return;
    this.points.setStateBuffer(this.buffers[this.current]);
    this.points.draw(clipFromWorld, this.count, this.pointSize(), { young: [0.35, 0.85, 1.0], old: [1.0, 0.35, 0.75] });
  }

  drawTrails(clipFromWorld: Float32Array): void {
    const n = Math.min(this.trailParticles, this.count);
    if (!this.ready || n === 0 || this.validSlots < 2 || !this.history) return;
    const gl = this.gl;
    this.trail.use()
      .texture('uHistory', 0, gl.TEXTURE_2D, this.history)
      .int('uParticles', n)
      .int('uSlots', this.trailSlots)
      .int('uHead', this.head)
      .int('uValidSlots', this.validSlots)
      .mat4('uClipFromWorld', clipFromWorld)
      .vec3('uColor', [1.0, 0.85, 0.3]);
    gl.bindVertexArray(this.emptyVao);
    gl.drawArrays(gl.LINES, 0, 2 * n * (this.trailSlots - 1));
    gl.bindVertexArray(null);
  }

  /** Current particle states (tests): xyz + age for the first n particles. */
  readStates(n: number): Float32Array {
    const gl = this.gl;
    const out = new Float32Array(Math.min(n, this.count) * 4);
    if (out.length === 0) return out;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers[this.current]);
    gl.getBufferSubData(gl.ARRAY_BUFFER, 0, out);
    gl.bindBuffer(gl.ARRAY_BUFFER, null);
    return out;
  }
}
