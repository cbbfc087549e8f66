// The local opaque geometry's linear depth per pixel, for the RSDB far bound (thesis
// 2.5.3, implicit merge) and for probes. Local geometry is drawn into an offscreen
// framebuffer (RGBA8 colour + 32-bit float depth texture); a full-screen pass turns the
// window depth into linear depth (-z_eye) in an R32F target that is read back.
import { Program } from '../gl/program';
import { createFramebuffer } from '../gl/framebuffer';
import { createTexture2D } from '../gl/texture';
import { FullscreenPass, kFullscreenVertexShader } from '../gl/fullscreen';
import type { ViewCamera } from '../math/view_camera';

const kLinearize = `#version 300 es
precision highp float;
uniform highp sampler2D uWindowDepth;
uniform float uA;
uniform float uB;
uniform bool uPerspective;
layout(location = 0) out vec4 outLinear;
void main() {
  float d = texelFetch(uWindowDepth, ivec2(gl_FragCoord.xy), 0).r;
  // Cleared depth (1.0) means no local geometry: +inf, the "no bound" value.
  float L = d >= 1.0 ? intBitsToFloat(0x7f800000) : (uPerspective ? (0.5 * uB) / (d - 0.5 * (1.0 - uA)) : (uB + 1.0 - 2.0 * d) / uA);
  outLinear = vec4(L, 0.0, 0.0, 1.0);
}`;

export class LocalDepth {
  width = 0;
  height = 0;
  private color: WebGLTexture | null = null;
  private windowDepth: WebGLTexture | null = null;
  private linear: WebGLTexture | null = null;
  fb: WebGLFramebuffer | null = null;
  private linearFb: WebGLFramebuffer | null = null;
  private readonly program: Program;
  private readonly pass: FullscreenPass;
  private readBuffer = new Float32Array(0);
  private readFormat = 0;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.program = new Program(gl, kFullscreenVertexShader, kLinearize);
    this.pass = new FullscreenPass(gl);
  }

  private resize(width: number, height: number): void {
    if (width === this.width && height === this.height && this.fb) return;
    const gl = this.gl;
    for (const t of [this.color, this.windowDepth, this.linear]) if (t) gl.deleteTexture(t);
    for (const f of [this.fb, this.linearFb]) if (f) gl.deleteFramebuffer(f);
    this.width = width;
    this.height = height;
    this.color = createTexture2D(gl, { width, height, internalFormat: gl.RGBA8, format: gl.RGBA, type: gl.UNSIGNED_BYTE });
    this.windowDepth = createTexture2D(gl, { width, height, internalFormat: gl.DEPTH_COMPONENT32F, format: gl.DEPTH_COMPONENT, type: gl.FLOAT });
    this.linear = createTexture2D(gl, { width, height, internalFormat: gl.R32F, format: gl.RED, type: gl.FLOAT });
    this.fb = createFramebuffer(gl, [this.color], this.windowDepth);
    this.linearFb = createFramebuffer(gl, [this.linear]);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.linearFb);
    // RED/FLOAT halves the read-back when the implementation offers it; RGBA/FLOAT always works.
    const fmt = gl.getParameter(gl.IMPLEMENTATION_COLOR_READ_FORMAT) as number;
    const type = gl.getParameter(gl.IMPLEMENTATION_COLOR_READ_TYPE) as number;
    this.readFormat = fmt === gl.RED && type === gl.FLOAT ? gl.RED : gl.RGBA;
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    this.readBuffer = new Float32Array(width * height * (this.readFormat === gl.RED ? 1 : 4));
  }

  /** Draws the local opaque geometry (drawLocal) for the camera into the offscreen buffers. */
  render(camera: ViewCamera, drawLocal: () => void): void {
    const gl = this.gl;
    this.resize(camera.width, camera.height);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fb);
    gl.viewport(0, 0, this.width, this.height);
    gl.clearColor(0, 0, 0, 0);
    gl.clearDepth(1);
    gl.depthMask(true);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    drawLocal();
    gl.disable(gl.DEPTH_TEST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.linearFb);
    const p = camera.clipFromEye;
    this.program.use()
      .texture('uWindowDepth', 0, gl.TEXTURE_2D, this.windowDepth)
      .float('uA', p[10]).float('uB', p[14]).int('uPerspective', camera.kind === 'perspective' ? 1 : 0);
    this.pass.draw();
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  /** Linear depth, rows from the TOP (RSDB order), +inf where there is no local geometry. */
  readLinear(): Float32Array {
    const gl = this.gl;
    const w = this.width, h = this.height;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.linearFb);
    gl.readPixels(0, 0, w, h, this.readFormat, gl.FLOAT, this.readBuffer);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const stride = this.readFormat === gl.RED ? 1 : 4;
    const out = new Float32Array(w * h);
    for (let y = 0; y < h; ++y) {
      const src = (h - 1 - y) * w; // GL rows run from the bottom
      for (let x = 0; x < w; ++x) out[y * w + x] = this.readBuffer[(src + x) * stride];
    }
    return out;
  }

  /** Local colour and linear depth at pixel (x, y from the top), after render(). */
  readPixel(x: number, y: number): { rgba: number[]; depth: number } {
    const gl = this.gl;
    const rgba = new Uint8Array(4);
    const lin = new Float32Array(4);
    const row = this.height - 1 - y;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fb);
    gl.readPixels(x, row, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.linearFb);
    gl.readPixels(x, row, 1, 1, gl.RGBA, gl.FLOAT, lin);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return { rgba: Array.from(rgba), depth: lin[0] };
  }
}
