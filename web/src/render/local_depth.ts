// The local opaque geometry's linear depth per pixel, for the RSDB far bound (thesis
// 2.5.3, implicit merge) and for probes. Local geometry is drawn into an offscreen
// framebuffer (RGBA8 colour + 32-bit float depth texture); a full-screen pass turns the
// window depth into linear depth (-z_eye) in an R32F target that is read back.
//
// The read-back is asynchronous: readPixels into a pixel pack buffer, a fence, and the
// frame loop polls the fence in later ticks (clientWaitSync with a zero timeout) before
// getBufferSubData, so the page never waits for the GPU (a synchronous readPixels of the
// whole target stalls the GPU process: "GPU stall due to ReadPixels").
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

/** A read-back in flight: its pixel pack buffer, fence and the caller's tag. */
interface PendingRead<Tag> {
  slot: PackBuffer;
  sync: WebGLSync;
  width: number;
  height: number;
  format: number;
  tag: Tag;
}

interface PackBuffer { buffer: WebGLBuffer; bytes: number }

/** Read-backs in flight at most (each holds a pixel pack buffer of the viewport). */
const kMaxReadsInFlight = 2;

export class LocalDepth<Tag = unknown> {
  width = 0;
  height = 0;
  private color: WebGLTexture | null = null;
  private windowDepth: WebGLTexture | null = null;
  private linear: WebGLTexture | null = null;
  fb: WebGLFramebuffer | null = null;
  private linearFb: WebGLFramebuffer | null = null;
  private readonly program: Program;
  private readonly pass: FullscreenPass;
  private readFormat = 0;
  private readonly pending: PendingRead<Tag>[] = [];
  private readonly freeBuffers: PackBuffer[] = [];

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

  /** Read-backs started and not yet returned by poll(). */
  get readsInFlight(): number {
    return this.pending.length;
  }

  /**
   * Starts reading the linear depth of the last render() back, tagged; false when
   * kMaxReadsInFlight are in flight already. poll() returns it when the GPU is done.
   */
  startRead(tag: Tag): boolean {
    if (this.pending.length >= kMaxReadsInFlight || !this.linearFb) return false;
    const gl = this.gl;
    const w = this.width, h = this.height;
    const bytes = w * h * 4 * (this.readFormat === gl.RED ? 1 : 4);
    let slot = this.freeBuffers.pop();
    if (!slot) slot = { buffer: gl.createBuffer()!, bytes: 0 };
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, slot.buffer);
    if (slot.bytes !== bytes) {
      gl.bufferData(gl.PIXEL_PACK_BUFFER, bytes, gl.STREAM_READ);
      slot.bytes = bytes;
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.linearFb);
    gl.readPixels(0, 0, w, h, this.readFormat, gl.FLOAT, 0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    if (!sync) {
      this.freeBuffers.push(slot);
      return false;
    }
    gl.flush();
    this.pending.push({ slot, sync, width: w, height: h, format: this.readFormat, tag });
    return true;
  }

  /**
   * The read-backs the GPU has finished, oldest first, without waiting: linear depth,
   * rows from the TOP (RSDB order), +inf where there is no local geometry.
   */
  poll(): { depth: Float32Array; width: number; height: number; tag: Tag }[] {
    const gl = this.gl;
    const done: { depth: Float32Array; width: number; height: number; tag: Tag }[] = [];
    while (this.pending.length > 0) {
      const r = this.pending[0];
      const status = gl.clientWaitSync(r.sync, 0, 0);
      if (status !== gl.ALREADY_SIGNALED && status !== gl.CONDITION_SATISFIED) break;
      this.pending.shift();
      gl.deleteSync(r.sync);
      const stride = r.format === gl.RED ? 1 : 4;
      const raw = new Float32Array(r.width * r.height * stride);
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, r.slot.buffer);
      gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, raw);
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
      this.freeBuffers.push(r.slot);
      const out = new Float32Array(r.width * r.height);
      for (let y = 0; y < r.height; ++y) {
        const src = (r.height - 1 - y) * r.width; // GL rows run from the bottom
        for (let x = 0; x < r.width; ++x) out[y * r.width + x] = raw[(src + x) * stride];
      }
      done.push({ depth: out, width: r.width, height: r.height, tag: r.tag });
    }
    return done;
  }

  /** Forgets the read-backs in flight (a new scene, a mode without a bound). */
  cancel(): void {
    const gl = this.gl;
    for (const r of this.pending.splice(0)) {
      gl.deleteSync(r.sync);
      this.freeBuffers.push(r.slot);
    }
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
