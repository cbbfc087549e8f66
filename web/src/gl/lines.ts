// Line segments (GL_LINES, one pixel wide) with a colour per vertex, in any space the
// given matrix maps to clip space (world for the box and axes, clip for screen overlays).
import { Program } from './program';

const kVertex = `#version 300 es
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec4 aColor;
uniform mat4 uClipFromSpace;
out vec4 vColor;
void main() {
  vColor = aColor;
  gl_Position = uClipFromSpace * vec4(aPosition, 1.0);
}`;

const kFragment = `#version 300 es
precision highp float;
in vec4 vColor;
layout(location = 0) out vec4 outColor;
void main() { outColor = vec4(vColor.rgb * vColor.a, vColor.a); }`;

export type Rgba = [number, number, number, number];

export class LineBatch {
  private readonly program: Program;
  private readonly vao: WebGLVertexArrayObject;
  private readonly buffer: WebGLBuffer;
  private data = new Float32Array(0);
  private count = 0;
  private capacityBytes = 0;
  private readonly staging: number[] = [];

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.program = new Program(gl, kVertex, kFragment);
    this.vao = gl.createVertexArray()!;
    this.buffer = gl.createBuffer()!;
    gl.bindVertexArray(this.vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffer);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 28, 0);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribPointer(1, 4, gl.FLOAT, false, 28, 12);
    gl.bindVertexArray(null);
  }

  clear(): void {
    this.staging.length = 0;
  }

  add(a: ArrayLike<number>, b: ArrayLike<number>, color: Rgba, colorB: Rgba = color): void {
    this.staging.push(a[0], a[1], a[2], ...color, b[0], b[1], b[2], ...colorB);
  }

  /** Uploads what was added since clear(). */
  commit(): void {
    const gl = this.gl;
    this.data = Float32Array.from(this.staging);
    this.count = this.data.length / 7;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffer);
    if (this.data.byteLength > this.capacityBytes) {
      this.capacityBytes = this.data.byteLength;
      gl.bufferData(gl.ARRAY_BUFFER, this.data, gl.DYNAMIC_DRAW);
    } else gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.data);
  }

  /** Replaces the batch with these vertices (x, y, z, r, g, b, a each; pairs are segments). */
  setVertices(v: Float32Array<ArrayBuffer>): void {
    const gl = this.gl;
    this.staging.length = 0;
    this.data = v;
    this.count = v.length / 7;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffer);
    if (v.byteLength > this.capacityBytes) {
      this.capacityBytes = v.byteLength;
      gl.bufferData(gl.ARRAY_BUFFER, v, gl.DYNAMIC_DRAW);
    } else if (v.byteLength > 0) gl.bufferSubData(gl.ARRAY_BUFFER, 0, v);
  }

  get vertexCount(): number {
    return this.count;
  }

  draw(clipFromSpace: Float32Array): void {
    if (this.count === 0) return;
    const gl = this.gl;
    this.program.use().mat4('uClipFromSpace', clipFromSpace);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.LINES, 0, this.count);
    gl.bindVertexArray(null);
  }
}
