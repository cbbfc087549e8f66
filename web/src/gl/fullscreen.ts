// A full-screen pass: one triangle that covers the viewport, positions from gl_VertexID
// (no buffers). Fragment shaders read gl_FragCoord.

export const kFullscreenVertexShader = `#version 300 es
void main() {
  // (-1,-1), (3,-1), (-1,3): one triangle covering the clip square.
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}`;

export class FullscreenPass {
  private readonly vao: WebGLVertexArrayObject;
  constructor(private readonly gl: WebGL2RenderingContext) {
    const vao = gl.createVertexArray();
    if (!vao) throw new Error('gl.createVertexArray failed');
    this.vao = vao;
  }
  draw(): void {
    const gl = this.gl;
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindVertexArray(null);
  }
}
