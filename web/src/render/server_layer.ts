// The server's picture on the GPU and the passes that merge it with local geometry.
//
// Tiles of a frame are uploaded into a back picture (colour RGBA8 + linear depth R32F,
// rows from the top as the server sends them) while the front picture, the last complete
// frame, keeps being shown; commit() swaps them. Unchanged tiles are not resent, so a
// frame that sends only some tiles starts from a copy of the front picture.
//
// Passes:
//  - merge (opaque modes, current camera == frame camera): writes the server colour and
//    gl_FragDepth = window depth of the server's linear depth with the FRAME's projection
//    (thesis 2.5.2), so local geometry drawn afterwards is depth tested against it;
//  - composite (semi-transparent modes): premultiplied server colour over the local
//    geometry already drawn; the server cut its rays at our depth bound (thesis 2.5.3);
//  - reproject (camera moved, waiting for the server): a grid mesh over the last frame's
//    pixels, unprojected with its camera and projected with the current one; background
//    pixels and depth discontinuities are discarded.
import { Program } from '../gl/program';
import { createTexture2D, setRawUnpack } from '../gl/texture';
import { createFramebuffer } from '../gl/framebuffer';
import { FullscreenPass, kFullscreenVertexShader } from '../gl/fullscreen';
import { ViewCamera } from '../math/view_camera';
import { multiply, toFloat32 } from '../math/mat4';
import type { FrameMsg } from '../protocol/messages';
import { ColorEncoding, DepthEncoding, type TileHeader } from '../protocol/tile';

/** How the pass gets alpha: as stored (raw, PNG), 1 where depth is finite (JPEG, opaque
 * modes, protocol.md), or the largest colour channel (JPEG in semi-transparent modes:
 * exact for the server's grey MIP, whose premultiplied colour is (g, g, g, g)). */
export enum AlphaMode { Stored = 0, FromDepth = 1, MaxChannel = 2 }

interface Picture {
  width: number;
  height: number;
  color: WebGLTexture;
  depth: WebGLTexture;
  colorFb: WebGLFramebuffer;
  depthFb: WebGLFramebuffer;
}

export interface ShownFrame {
  msg: FrameMsg;
  camera: ViewCamera;
  /** Colour encoding and whether depth came with the tiles of this picture. */
  jpeg: boolean;
  hasDepth: boolean;
  committedAt: number;
}

const kCommon = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D uColor;
uniform highp sampler2D uDepth;
uniform int uAlphaMode;
uniform bool uHasDepth;
// No hit is +inf in the texture; anything beyond float max is "no hit".
bool noHit(float linearDepth) { return !(linearDepth < 3.0e38); }
vec4 serverColor(vec4 c, float linearDepth) {
  if (uAlphaMode == 1) c.a = 1.0;
  else if (uAlphaMode == 2) c.a = max(c.r, max(c.g, c.b));
  return c;
}
`;

const kMergeFragment = `${kCommon}
uniform int uScale;
uniform int uViewportHeight;
uniform float uA;
uniform float uB;
uniform bool uPerspective;
uniform bool uWriteDepth;
layout(location = 0) out vec4 outColor;
void main() {
  // Server rows run from the top; gl_FragCoord.y from the bottom.
  ivec2 px = ivec2(gl_FragCoord.xy);
  ivec2 texel = ivec2(px.x, uViewportHeight - 1 - px.y) / uScale;
  texel = clamp(texel, ivec2(0), textureSize(uColor, 0) - 1);
  float L = texelFetch(uDepth, texel, 0).r;
  if (uHasDepth && noHit(L)) discard;
  vec4 c = serverColor(texelFetch(uColor, texel, 0), L);
  if (c.a <= 0.0) discard;
  float d = uPerspective ? uB / (2.0 * L) + 0.5 * (1.0 - uA) : 0.5 * (-uA * L + uB + 1.0);
  gl_FragDepth = (uHasDepth && uWriteDepth) ? clamp(d, 0.0, 1.0) : 1.0;
  outColor = c;
}`;

const kReprojectVertex = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D uDepth;
uniform ivec2 uGridCells;     // cells in x and y
uniform int uStep;            // texels per cell
uniform int uScale;           // frame scale (1 or 2)
uniform vec2 uViewport;       // the frame camera's viewport (pixels)
uniform mat4 uClipFromFrameEye;
uniform vec4 uPxy;            // frame projection P[0], P[1], P[4], P[5]
uniform vec4 uPzw;            // P[8], P[9], P[12], P[13]
uniform bool uPerspective;
uniform float uFar;
uniform float uMaxRelativeJump;
out vec2 vUv;
out float vValid;

vec3 eyePointAt(vec2 ndc, float zEye) {
  float w = uPerspective ? -zEye : 1.0;
  vec2 rhs = vec2(ndc.x * w - uPzw.x * zEye - uPzw.z, ndc.y * w - uPzw.y * zEye - uPzw.w);
  float det = uPxy.x * uPxy.w - uPxy.z * uPxy.y;
  return vec3((rhs.x * uPxy.w - uPxy.z * rhs.y) / det, (uPxy.x * rhs.y - uPxy.y * rhs.x) / det, zEye);
}

float depthAt(ivec2 t, ivec2 size) {
  return texelFetch(uDepth, clamp(t, ivec2(0), size - 1), 0).r;
}

void main() {
  // Two triangles per cell, 6 vertices: corners (0,0) (1,0) (0,1) (0,1) (1,0) (1,1).
  int cell = gl_VertexID / 6;
  int corner = gl_VertexID - cell * 6;
  ivec2 c = ivec2(cell % uGridCells.x, cell / uGridCells.x);
  ivec2 off = ivec2((corner == 1 || corner == 4 || corner == 5) ? 1 : 0, (corner == 2 || corner == 3 || corner == 5) ? 1 : 0);
  ivec2 size = textureSize(uDepth, 0);
  ivec2 texel = min((c + off) * uStep, size - 1);
  float L = depthAt(texel, size);
  // Neighbours one cell away: a vertex next to a silhouette is not part of the surface.
  float n0 = depthAt(texel + ivec2(uStep, 0), size), n1 = depthAt(texel - ivec2(uStep, 0), size);
  float n2 = depthAt(texel + ivec2(0, uStep), size), n3 = depthAt(texel - ivec2(0, uStep), size);
  float lo = min(min(L, n0), min(min(n1, n2), n3));
  float hi = max(max(L, n0), max(max(n1, n2), n3));
  bool valid = hi < 3.0e38 && (hi - lo) <= uMaxRelativeJump * lo;
  float linearDepth = L < 3.0e38 ? L : uFar;
  vec2 window = (vec2(texel) + 0.5) * float(uScale);          // frame viewport pixels, y down
  vec2 ndc = vec2(2.0 * window.x / uViewport.x - 1.0, 1.0 - 2.0 * window.y / uViewport.y);
  vec3 eye = eyePointAt(ndc, -linearDepth);
  gl_Position = uClipFromFrameEye * vec4(eye, 1.0);
  vUv = (vec2(texel) + 0.5) / vec2(size);
  vValid = valid ? 1.0 : 0.0;
}`;

const kReprojectFragment = `${kCommon}
in vec2 vUv;
in float vValid;
layout(location = 0) out vec4 outColor;
void main() {
  if (vValid < 0.999) discard;
  vec4 c = serverColor(texture(uColor, vUv), 1.0);
  if (c.a <= 0.0) discard;
  outColor = c;
}`;

export class ServerLayer {
  private front: Picture | null = null;
  private back: Picture | null = null;
  private readonly merge: Program;
  private readonly reproject: Program;
  private readonly fullscreen: FullscreenPass;
  private readonly emptyVao: WebGLVertexArrayObject;
  private zeros = new Uint8Array(0);
  private infs = new Float32Array(0);
  private backFrame: FrameMsg | null = null;
  private backJpeg = false;
  private backHasDepth = true;
  /** Set by reset(): the next frame starts from an empty picture (new scene / stream). */
  private startEmpty = true;
  shown: ShownFrame | null = null;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.merge = new Program(gl, kFullscreenVertexShader, kMergeFragment);
    this.reproject = new Program(gl, kReprojectVertex, kReprojectFragment);
    this.fullscreen = new FullscreenPass(gl);
    this.emptyVao = gl.createVertexArray()!;
  }

  /** The server starts from an empty picture after open and set_stream: so do we. */
  reset(): void {
    this.startEmpty = true;
  }

  private createPicture(width: number, height: number): Picture {
    const gl = this.gl;
    const color = createTexture2D(gl, { width, height, internalFormat: gl.RGBA8, format: gl.RGBA, type: gl.UNSIGNED_BYTE, filter: gl.LINEAR });
    const depth = createTexture2D(gl, { width, height, internalFormat: gl.R32F, format: gl.RED, type: gl.FLOAT });
    return { width, height, color, depth, colorFb: createFramebuffer(gl, [color]), depthFb: createFramebuffer(gl, [depth]) };
  }

  private disposePicture(p: Picture | null): void {
    if (!p) return;
    const gl = this.gl;
    gl.deleteTexture(p.color);
    gl.deleteTexture(p.depth);
    gl.deleteFramebuffer(p.colorFb);
    gl.deleteFramebuffer(p.depthFb);
  }

  private clearPicture(p: Picture): void {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, p.colorFb);
    gl.clearBufferfv(gl.COLOR, 0, [0, 0, 0, 0]);
    gl.bindFramebuffer(gl.FRAMEBUFFER, p.depthFb);
    gl.clearBufferfv(gl.COLOR, 0, [Infinity, 0, 0, 0]);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  private copyPicture(from: Picture, to: Picture): void {
    const gl = this.gl;
    for (const [src, dst] of [[from.colorFb, to.colorFb], [from.depthFb, to.depthFb]]) {
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, src);
      gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, dst);
      gl.blitFramebuffer(0, 0, from.width, from.height, 0, 0, to.width, to.height, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    }
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
  }

  /** Prepares the back picture for a frame's tiles. */
  beginFrame(msg: FrameMsg): void {
    if (!this.back || this.back.width !== msg.width || this.back.height !== msg.height) {
      this.disposePicture(this.back);
      this.back = this.createPicture(msg.width, msg.height);
      this.clearPicture(this.back);
    } else if (this.startEmpty) {
      this.clearPicture(this.back);
    } else if (this.front && this.front.width === msg.width && this.front.height === msg.height) {
      // Only changed tiles come: start from what is shown (unless every tile is resent).
      if (msg.tiles < (msg.tiles_total ?? Infinity)) this.copyPicture(this.front, this.back);
    } else {
      this.clearPicture(this.back);
    }
    this.startEmpty = false;
    this.backFrame = msg;
    if (!this.front || this.front.width !== msg.width || this.front.height !== msg.height) {
      this.backJpeg = false;
      this.backHasDepth = true;
    } else if (this.shown) {
      this.backJpeg = this.shown.jpeg;
      this.backHasDepth = this.shown.hasDepth;
    }
  }

  private ensureScratch(pixels: number): void {
    if (this.zeros.length < pixels * 4) this.zeros = new Uint8Array(pixels * 4);
    if (this.infs.length < pixels) this.infs = new Float32Array(pixels).fill(Infinity);
  }

  /** One decoded tile into the back picture. Colour: raw bytes or a decoded image. */
  uploadTile(h: TileHeader, color: Uint8Array | TexImageSource | null, depth: Float32Array | null, empty: boolean): void {
    const gl = this.gl;
    const p = this.back;
    if (!p) throw new Error('uploadTile before beginFrame');
    if (h.x + h.width > p.width || h.y + h.height > p.height) {
      throw new Error(`tile ${h.x},${h.y} ${h.width}x${h.height} outside the ${p.width}x${p.height} frame`);
    }
    setRawUnpack(gl);
    if (empty) {
      this.ensureScratch(h.width * h.height);
      gl.bindTexture(gl.TEXTURE_2D, p.color);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, h.x, h.y, h.width, h.height, gl.RGBA, gl.UNSIGNED_BYTE, this.zeros);
      gl.bindTexture(gl.TEXTURE_2D, p.depth);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, h.x, h.y, h.width, h.height, gl.RED, gl.FLOAT, this.infs);
      return;
    }
    if (h.color !== ColorEncoding.None) this.backJpeg = h.color === ColorEncoding.Jpeg;
    this.backHasDepth = h.depth !== DepthEncoding.None;
    if (color) {
      gl.bindTexture(gl.TEXTURE_2D, p.color);
      if (color instanceof Uint8Array) gl.texSubImage2D(gl.TEXTURE_2D, 0, h.x, h.y, h.width, h.height, gl.RGBA, gl.UNSIGNED_BYTE, color);
      else gl.texSubImage2D(gl.TEXTURE_2D, 0, h.x, h.y, gl.RGBA, gl.UNSIGNED_BYTE, color);
    }
    if (depth) {
      gl.bindTexture(gl.TEXTURE_2D, p.depth);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, h.x, h.y, h.width, h.height, gl.RED, gl.FLOAT, depth);
    }
  }

  /** The back picture becomes the one shown, with the camera its frame was rendered with. */
  commit(): ShownFrame {
    const msg = this.backFrame;
    if (!msg || !this.back) throw new Error('commit without a frame');
    const viewportW = msg.width * msg.scale, viewportH = msg.height * msg.scale;
    const camera = new ViewCamera(msg.modelview, msg.projection, viewportW, viewportH);
    [this.front, this.back] = [this.back, this.front];
    this.shown = { msg, camera, jpeg: this.backJpeg, hasDepth: this.backHasDepth, committedAt: performance.now() };
    this.backFrame = null;
    return this.shown;
  }

  private alphaMode(semiTransparent: boolean): AlphaMode {
    if (!this.shown?.jpeg) return AlphaMode.Stored;
    return semiTransparent ? AlphaMode.MaxChannel : AlphaMode.FromDepth;
  }

  /**
   * Draws the shown frame into the bound framebuffer for the current camera.
   * exactCamera: the current camera is the frame's (full-screen pass); otherwise the
   * reprojection mesh. writeDepth: opaque merge (depth test + write); else composite.
   */
  draw(current: ViewCamera, opts: { writeDepth: boolean; exactCamera: boolean }): 'merge' | 'reproject' | 'none' {
    const shown = this.shown;
    if (!shown || !this.front) return 'none';
    const gl = this.gl;
    const semi = !opts.writeDepth;
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    if (opts.writeDepth) {
      gl.enable(gl.DEPTH_TEST);
      gl.depthFunc(gl.LEQUAL);
      gl.depthMask(true);
    } else {
      gl.disable(gl.DEPTH_TEST);
      gl.depthMask(false);
    }
    let used: 'merge' | 'reproject';
    if (opts.exactCamera) {
      const p = shown.camera.clipFromEye;
      this.merge.use()
        .texture('uColor', 0, gl.TEXTURE_2D, this.front.color)
        .texture('uDepth', 1, gl.TEXTURE_2D, this.front.depth)
        .int('uAlphaMode', this.alphaMode(semi))
        .int('uHasDepth', shown.hasDepth ? 1 : 0)
        .int('uScale', shown.msg.scale)
        .int('uViewportHeight', current.height)
        .float('uA', p[10])
        .float('uB', p[14])
        .int('uPerspective', shown.camera.kind === 'perspective' ? 1 : 0)
        .int('uWriteDepth', opts.writeDepth ? 1 : 0);
      this.fullscreen.draw();
      used = 'merge';
    } else {
      if (!shown.hasDepth) return 'none';
      const f = this.front;
      const step = Math.max(1, Math.round(Math.max(f.width, f.height) / 160));
      const cells: [number, number] = [Math.ceil((f.width - 1) / step), Math.ceil((f.height - 1) / step)];
      const p = shown.camera.clipFromEye;
      // Current clip <- world <- frame eye, in double precision, then to float.
      const clipFromFrameEye = multiply(multiply(current.clipFromEye, current.eyeFromWorld), shown.camera.worldFromEye);
      this.reproject.use()
        .texture('uColor', 0, gl.TEXTURE_2D, f.color)
        .texture('uDepth', 1, gl.TEXTURE_2D, f.depth)
        .int('uAlphaMode', this.alphaMode(semi))
        .int('uHasDepth', 1)
        .vec2('uViewport', shown.camera.width, shown.camera.height)
        .int('uScale', shown.msg.scale)
        .int('uStep', step)
        .mat4('uClipFromFrameEye', toFloat32(clipFromFrameEye))
        .vec4('uPxy', [p[0], p[1], p[4], p[5]])
        .vec4('uPzw', [p[8], p[9], p[12], p[13]])
        .int('uPerspective', shown.camera.kind === 'perspective' ? 1 : 0)
        .float('uFar', shown.camera.far)
        .float('uMaxRelativeJump', 0.04);
      gl.uniform2i(this.reproject.location('uGridCells'), cells[0], cells[1]);
      gl.bindVertexArray(this.emptyVao);
      gl.drawArrays(gl.TRIANGLES, 0, cells[0] * cells[1] * 6);
      gl.bindVertexArray(null);
      used = 'reproject';
    }
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    return used;
  }

  /** The whole shown frame (tests): RGBA8 and linear depth, rows from the top. */
  readAll(): { rgba: Uint8Array; depth: Float32Array; width: number; height: number } {
    const f = this.front;
    if (!f) return { rgba: new Uint8Array(0), depth: new Float32Array(0), width: 0, height: 0 };
    const gl = this.gl;
    const rgba = new Uint8Array(f.width * f.height * 4);
    const d4 = new Float32Array(f.width * f.height * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, f.colorFb);
    gl.readPixels(0, 0, f.width, f.height, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.bindFramebuffer(gl.FRAMEBUFFER, f.depthFb);
    gl.readPixels(0, 0, f.width, f.height, gl.RGBA, gl.FLOAT, d4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const depth = new Float32Array(f.width * f.height);
    for (let i = 0; i < depth.length; ++i) depth[i] = d4[4 * i];
    return { rgba, depth, width: f.width, height: f.height };
  }

  /** The shown frame's premultiplied RGBA8 and linear depth at frame texel (x, y from the top). */
  readTexel(x: number, y: number): { rgba: number[]; depth: number } | null {
    const f = this.front;
    if (!f || x < 0 || y < 0 || x >= f.width || y >= f.height) return null;
    const gl = this.gl;
    const rgba = new Uint8Array(4);
    const depth = new Float32Array(4);
    // Texture row y (from the top, as uploaded) is framebuffer row y: no flip.
    gl.bindFramebuffer(gl.FRAMEBUFFER, f.colorFb);
    gl.readPixels(x, y, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.bindFramebuffer(gl.FRAMEBUFFER, f.depthFb);
    gl.readPixels(x, y, 1, 1, gl.RGBA, gl.FLOAT, depth);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return { rgba: Array.from(rgba), depth: depth[0] };
  }
}
