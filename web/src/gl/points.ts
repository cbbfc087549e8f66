// Point sprites: one GL_POINTS vertex per particle, position (xyz) and age (w) read from
// a buffer the caller owns (the particle state, written by transform feedback); round
// sprites of a fixed pixel size, depth tested.
//
// The same buffer can drive an instanced draw (one point, instanceCount = particles,
// attribute divisor 1): that is the `instanced` option. It is off by default because
// SwiftShader (headless Chromium's software WebGL) sets up every instance like a separate
// draw: 20 000 instanced points ran at 5 fps there, the same points as plain vertices at
// 60 fps. On hardware both are equally fast.
import { Program } from './program';

const kVertex = `#version 300 es
layout(location = 0) in vec4 aState; // per instance: position, age in seconds (< 0: dead)
uniform mat4 uClipFromWorld;
uniform float uPointSize;
out float vAge;
void main() {
  vAge = aState.w;
  gl_Position = aState.w < 0.0 ? vec4(2.0, 2.0, 2.0, 1.0) : uClipFromWorld * vec4(aState.xyz, 1.0);
  gl_PointSize = uPointSize;
}`;

const kFragment = `#version 300 es
precision highp float;
in float vAge;
uniform vec3 uColorYoung;
uniform vec3 uColorOld;
uniform float uRound;
layout(location = 0) out vec4 outColor;
void main() {
  vec2 d = gl_PointCoord * 2.0 - 1.0;
  if (uRound > 0.5 && dot(d, d) > 1.0) discard;
  float t = clamp(vAge / 4.0, 0.0, 1.0);
  outColor = vec4(mix(uColorYoung, uColorOld, t), 1.0);
}`;

export class PointSprites {
  readonly program: Program;
  private readonly vao: WebGLVertexArrayObject;
  private boundBuffer: WebGLBuffer | null = null;
  private boundInstanced = false;

  constructor(private readonly gl: WebGL2RenderingContext, readonly instanced = false) {
    this.program = new Program(gl, kVertex, kFragment);
    this.vao = gl.createVertexArray()!;
  }

  /** Points the state attribute at a buffer of vec4 (stride 16 bytes). */
  setStateBuffer(buffer: WebGLBuffer): void {
    if (buffer === this.boundBuffer && this.boundInstanced === this.instanced) return;
    const gl = this.gl;
    gl.bindVertexArray(this.vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 4, gl.FLOAT, false, 16, 0);
    gl.vertexAttribDivisor(0, this.instanced ? 1 : 0);
    gl.bindVertexArray(null);
    gl.bindBuffer(gl.ARRAY_BUFFER, null);
    this.boundBuffer = buffer;
    this.boundInstanced = this.instanced;
  }

  draw(clipFromWorld: Float32Array, count: number, pointSize: number, colors: { young: number[]; old: number[] }): void {
    if (count <= 0) return;
    const gl = this.gl;
    this.program.use()
      .mat4('uClipFromWorld', clipFromWorld)
      .float('uPointSize', pointSize)
      .float('uRound', pointSize >= 3 ? 1 : 0)
      .vec3('uColorYoung', colors.young)
      .vec3('uColorOld', colors.old);
    gl.bindVertexArray(this.vao);
    if (this.instanced) gl.drawArraysInstanced(gl.POINTS, 0, 1, count);
    else gl.drawArrays(gl.POINTS, 0, count);
    gl.bindVertexArray(null);
  }
}
