// The server's picture on the GPU and the passes that merge it with local geometry.
//
// The picture is colour RGBA8 + linear depth R32F, rows from the top as the server sends
// them. Unchanged tiles are not resent, so a frame's tiles are uploaded into the picture
// in place; the frame loop uploads a whole frame and commits it right before it draws
// (frame_pipeline.ts), so no half-updated picture is ever drawn and no second picture
// (and no copy of the first per frame) is needed. One picture per frame size (full and
// coarse) is kept; a size change starts from an empty picture, as the server does.
// Each picture remembers which tiles hold hits, and the merge pass is scissored to them.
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

interface TileRect { x: number; y: number; width: number; height: number; hit: boolean }

interface Picture {
  width: number;
  height: number;
  /** Tiles uploaded since the last clear, by "x,y": their rects and whether they hold hits. */
  tiles: Map<string, TileRect>;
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

// Shader variants are compiled per combination of the #defines below (a handful in
// practice): SwiftShader, the software WebGL of headless Chromium, pays per fragment for
// every uniform branch, and the merge pass runs over every pixel.
function header(defines: Record<string, number>): string {
  return `#version 300 es
${Object.entries(defines).map(([k, v]) => `#define ${k} ${v}`).join('\n')}
precision highp float;
precision highp int;
uniform highp sampler2D uColor;
uniform highp sampler2D uDepth;
// No hit is +inf in the texture; anything beyond float max is "no hit".
bool noHit(float linearDepth) { return !(linearDepth < 3.0e38); }
vec4 serverColor(vec4 c) {
#if ALPHA_MODE == 1
  c.a = 1.0;
#elif ALPHA_MODE == 2
  c.a = max(c.r, max(c.g, c.b));
#endif
  return c;
}
`;
}

const kMergeBody = `
uniform int uScale;
uniform int uViewportHeight;
uniform float uA;
uniform float uB;
layout(location = 0) out vec4 outColor;
void main() {
  // Server rows run from the top; gl_FragCoord.y from the bottom.
  ivec2 texel = ivec2(int(gl_FragCoord.x), uViewportHeight - 1 - int(gl_FragCoord.y));
#if SCALED
  texel = min(texel / uScale, textureSize(uColor, 0) - 1);
#endif
#if HAS_DEPTH
  float L = texelFetch(uDepth, texel, 0).r;
  if (noHit(L)) discard;
#endif
  vec4 c = serverColor(texelFetch(uColor, texel, 0));
#if ALPHA_MODE != 1
  if (c.a <= 0.0) discard;
#endif
#if HAS_DEPTH && WRITE_DEPTH
  // Window depth of the linear depth with the FRAME's projection (thesis 2.5.2).
#if PERSPECTIVE
  gl_FragDepth = clamp(uB / (2.0 * L) + 0.5 * (1.0 - uA), 0.0, 1.0);
#else
  gl_FragDepth = clamp(0.5 * (-uA * L + uB + 1.0), 0.0, 1.0);
#endif
#elif WRITE_DEPTH
  gl_FragDepth = 1.0;
#endif
  outColor = c;
}`;

// The reprojection mesh: one vertex per grid point (every uStep-th texel), two triangles
// per cell from an index buffer, so each vertex is unprojected once.
const kReprojectVertexBody = `
uniform int uGridPointsX;     // grid points in x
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
  ivec2 g = ivec2(gl_VertexID % uGridPointsX, gl_VertexID / uGridPointsX);
  ivec2 size = textureSize(uDepth, 0);
  ivec2 texel = min(g * uStep, size - 1);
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

const kReprojectFragmentBody = `
in vec2 vUv;
in float vValid;
layout(location = 0) out vec4 outColor;
void main() {
  if (vValid < 0.999) discard;
  vec4 c = serverColor(texture(uColor, vUv));
  if (c.a <= 0.0) discard;
  outColor = c;
}`;

/** Texels per reprojection cell: about kReprojectCells cells across the frame. */
const kReprojectCells = 48;

export class ServerLayer {
  /** The picture shown (and updated in place by the next frame of its size). */
  private front: Picture | null = null;
  private readonly pictures = new Map<string, Picture>();
  private readonly programs = new Map<string, Program>();
  private readonly fullscreen: FullscreenPass;
  private readonly gridVao: WebGLVertexArrayObject;
  private readonly gridIndices: WebGLBuffer;
  private gridKey = '';
  private gridIndexCount = 0;
  private zeros = new Uint8Array(0);
  private infs = new Float32Array(0);
  private backFrame: FrameMsg | null = null;
  private backJpeg = false;
  private backHasDepth = true;
  /** Set by reset(): the next frame starts from an empty picture (new scene / stream). */
  private startEmpty = true;
  shown: ShownFrame | null = null;
  /** The union of the shown picture's non-empty tiles (frame texels), null if none. */
  private hitRect: { x: number; y: number; width: number; height: number } | null = null;
  /** Cells across the reprojection mesh (fewer: cheaper, coarser silhouettes). */
  reprojectCells = kReprojectCells;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.fullscreen = new FullscreenPass(gl);
    this.gridVao = gl.createVertexArray()!;
    this.gridIndices = gl.createBuffer()!;
    // Compile the variants the default scene needs now, not in the first frame.
    this.mergeProgram({ PERSPECTIVE: 1, ALPHA_MODE: AlphaMode.FromDepth, HAS_DEPTH: 1, WRITE_DEPTH: 1, SCALED: 0 });
    this.reprojectProgram({ ALPHA_MODE: AlphaMode.FromDepth });
  }

  private program(key: string, make: () => Program): Program {
    let p = this.programs.get(key);
    if (!p) {
      p = make();
      this.programs.set(key, p);
    }
    return p;
  }

  private mergeProgram(d: { PERSPECTIVE: number; ALPHA_MODE: AlphaMode; HAS_DEPTH: number; WRITE_DEPTH: number; SCALED: number }): Program {
    return this.program(`merge ${JSON.stringify(d)}`, () => new Program(this.gl, kFullscreenVertexShader, header(d) + kMergeBody));
  }

  private reprojectProgram(d: { ALPHA_MODE: AlphaMode }): Program {
    return this.program(`reproject ${JSON.stringify(d)}`, () => new Program(this.gl, header(d) + kReprojectVertexBody, header(d) + kReprojectFragmentBody));
  }

  /** Triangles over a grid of pointsX x pointsY vertices (two per cell), cached. */
  private bindGrid(pointsX: number, pointsY: number): void {
    const gl = this.gl;
    const key = `${pointsX}x${pointsY}`;
    gl.bindVertexArray(this.gridVao);
    if (key === this.gridKey) return;
    const cells = (pointsX - 1) * (pointsY - 1);
    const indices = pointsX * pointsY <= 65536 ? new Uint16Array(cells * 6) : new Uint32Array(cells * 6);
    let k = 0;
    for (let y = 0; y + 1 < pointsY; ++y) {
      for (let x = 0; x + 1 < pointsX; ++x) {
        const a = y * pointsX + x, b = a + 1, c = a + pointsX, d = c + 1;
        indices[k++] = a; indices[k++] = b; indices[k++] = c;
        indices[k++] = c; indices[k++] = b; indices[k++] = d;
      }
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.gridIndices);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices, gl.STATIC_DRAW);
    this.gridKey = key;
    this.gridIndexCount = k;
    this.gridIndexType = indices instanceof Uint16Array ? gl.UNSIGNED_SHORT : gl.UNSIGNED_INT;
  }

  private gridIndexType = 0;

  /** The server starts from an empty picture after open and set_stream: so do we. */
  reset(): void {
    this.startEmpty = true;
  }

  private createPicture(width: number, height: number): Picture {
    const gl = this.gl;
    const color = createTexture2D(gl, { width, height, internalFormat: gl.RGBA8, format: gl.RGBA, type: gl.UNSIGNED_BYTE, filter: gl.LINEAR });
    const depth = createTexture2D(gl, { width, height, internalFormat: gl.R32F, format: gl.RED, type: gl.FLOAT });
    return { width, height, tiles: new Map(), color, depth, colorFb: createFramebuffer(gl, [color]), depthFb: createFramebuffer(gl, [depth]) };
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
    p.tiles.clear();
  }

  /** Prepares the picture of the frame's size for its tiles. */
  beginFrame(msg: FrameMsg): void {
    const key = `${msg.width}x${msg.height}`;
    let p = this.pictures.get(key);
    if (!p) {
      // Keep the picture shown and this one: full and coarse frames alternate.
      for (const [k, old] of this.pictures) {
        if (old !== this.front) {
          this.disposePicture(old);
          this.pictures.delete(k);
        }
      }
      p = this.createPicture(msg.width, msg.height);
      this.pictures.set(key, p);
      this.clearPicture(p);
    } else if (this.startEmpty || p !== this.front) {
      // A new scene, stream or frame size: the server sends the whole frame.
      this.clearPicture(p);
    }
    if (p !== this.front || this.startEmpty || !this.shown) {
      this.backJpeg = false;
      this.backHasDepth = true;
    } else {
      this.backJpeg = this.shown.jpeg;
      this.backHasDepth = this.shown.hasDepth;
    }
    this.startEmpty = false;
    this.back = p;
    this.backFrame = msg;
  }

  /** The picture being updated (between beginFrame and commit). */
  private back: Picture | null = null;

  private ensureScratch(pixels: number): void {
    if (this.zeros.length < pixels * 4) this.zeros = new Uint8Array(pixels * 4);
    if (this.infs.length < pixels) this.infs = new Float32Array(pixels).fill(Infinity);
  }

  /** One decoded tile into the picture. Colour: raw bytes or a decoded image. */
  uploadTile(h: TileHeader, color: Uint8Array | TexImageSource | null, depth: Float32Array | null, empty: boolean): void {
    const gl = this.gl;
    const p = this.back;
    if (!p) throw new Error('uploadTile before beginFrame');
    if (h.x + h.width > p.width || h.y + h.height > p.height) {
      throw new Error(`tile ${h.x},${h.y} ${h.width}x${h.height} outside the ${p.width}x${p.height} frame`);
    }
    setRawUnpack(gl);
    p.tiles.set(`${h.x},${h.y}`, { x: h.x, y: h.y, width: h.width, height: h.height, hit: !empty });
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
    this.front = this.back;
    this.back = null;
    this.shown = { msg, camera, jpeg: this.backJpeg, hasDepth: this.backHasDepth, committedAt: performance.now() };
    this.backFrame = null;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const t of this.front.tiles.values()) {
      if (!t.hit) continue;
      x0 = Math.min(x0, t.x); y0 = Math.min(y0, t.y);
      x1 = Math.max(x1, t.x + t.width); y1 = Math.max(y1, t.y + t.height);
    }
    this.hitRect = x0 < x1 ? { x: x0, y: y0, width: x1 - x0, height: y1 - y0 } : null;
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
    const alphaMode = this.alphaMode(semi);
    // Alpha 1 everywhere (JPEG in opaque modes): replacing is blending.
    if (alphaMode === AlphaMode.FromDepth) gl.disable(gl.BLEND);
    else {
      gl.enable(gl.BLEND);
      gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    }
    if (opts.writeDepth) {
      gl.enable(gl.DEPTH_TEST);
      gl.depthFunc(gl.LEQUAL);
      gl.depthMask(true);
    } else {
      gl.disable(gl.DEPTH_TEST);
      gl.depthMask(false);
    }
    let used: 'merge' | 'reproject';
    const perspective = shown.camera.kind === 'perspective';
    if (opts.exactCamera) {
      const p = shown.camera.clipFromEye;
      // The pass covers the tiles with hits only (window y runs from the bottom); a
      // picture of empty tiles gets a zero-size scissor.
      const r = this.hitRect ?? { x: 0, y: 0, width: 0, height: 0 };
      const s = shown.msg.scale;
      gl.enable(gl.SCISSOR_TEST);
      gl.scissor(r.x * s, current.height - (r.y + r.height) * s, r.width * s, r.height * s);
      this.mergeProgram({
        PERSPECTIVE: perspective ? 1 : 0, ALPHA_MODE: alphaMode, HAS_DEPTH: shown.hasDepth ? 1 : 0,
        WRITE_DEPTH: opts.writeDepth ? 1 : 0, SCALED: shown.msg.scale !== 1 ? 1 : 0,
      }).use()
        .texture('uColor', 0, gl.TEXTURE_2D, this.front.color)
        .texture('uDepth', 1, gl.TEXTURE_2D, this.front.depth)
        .int('uScale', shown.msg.scale)
        .int('uViewportHeight', current.height)
        .float('uA', p[10])
        .float('uB', p[14]);
      this.fullscreen.draw();
      gl.disable(gl.SCISSOR_TEST);
      used = 'merge';
    } else {
      if (!shown.hasDepth) return 'none';
      const f = this.front;
      const step = Math.max(1, Math.round(Math.max(f.width, f.height) / this.reprojectCells));
      const points: [number, number] = [Math.ceil((f.width - 1) / step) + 1, Math.ceil((f.height - 1) / step) + 1];
      const p = shown.camera.clipFromEye;
      // Current clip <- world <- frame eye, in double precision, then to float.
      const clipFromFrameEye = multiply(multiply(current.clipFromEye, current.eyeFromWorld), shown.camera.worldFromEye);
      this.reprojectProgram({ ALPHA_MODE: alphaMode }).use()
        .texture('uColor', 0, gl.TEXTURE_2D, f.color)
        .texture('uDepth', 1, gl.TEXTURE_2D, f.depth)
        .vec2('uViewport', shown.camera.width, shown.camera.height)
        .int('uScale', shown.msg.scale)
        .int('uStep', step)
        .int('uGridPointsX', points[0])
        .mat4('uClipFromFrameEye', toFloat32(clipFromFrameEye))
        .vec4('uPxy', [p[0], p[1], p[4], p[5]])
        .vec4('uPzw', [p[8], p[9], p[12], p[13]])
        .int('uPerspective', perspective ? 1 : 0)
        .float('uFar', shown.camera.far)
        .float('uMaxRelativeJump', 0.04);
      this.bindGrid(points[0], points[1]);
      gl.drawElements(gl.TRIANGLES, this.gridIndexCount, this.gridIndexType, 0);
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
