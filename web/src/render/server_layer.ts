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
//    pixels, unprojected with its camera and projected with the current one. It never
//    loses the picture: background texels stay background, object texels are all drawn.
//    Surface modes (per-pixel depth) draw the mesh cut at depth jumps with true depths,
//    then the same mesh uncut (a rubber sheet) pushed to the back of the depth range, so
//    what the cut leaves open (disocclusions) is filled from the neighbouring surfaces.
//    Modes without a surface depth (MIP, volume, x-ray, average) warp over a proxy that
//    keeps every pixel: the midpoint of each ray's chord through the bounding box. Large
//    turns (the server far behind) go over to a billboard: the old picture moved with the
//    box centre but not turned, so it stays whole.
//
// Frames may be coarse at any scale: a frame of width x height texels covers the camera
// viewport W x H of msg.viewport (older servers: size x scale), pixel p in texel
// floor(p * width / W).
import { Program } from '../gl/program';
import { createTexture2D, setRawUnpack } from '../gl/texture';
import { createFramebuffer } from '../gl/framebuffer';
import { FullscreenPass, kFullscreenVertexShader } from '../gl/fullscreen';
import { ViewCamera } from '../math/view_camera';
import { multiply, toFloat32, transformPoint, translation } from '../math/mat4';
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
  /** The frame's camera, with the viewport it is for (msg.viewport, else size x scale). */
  camera: ViewCamera;
  /** Colour encoding and whether depth came with the tiles of this picture. */
  jpeg: boolean;
  hasDepth: boolean;
  committedAt: number;
}

// Shader variants are compiled per combination of the #defines below (a handful in
// practice): SwiftShader, the software WebGL of headless Chromium, pays per fragment for
// every uniform branch, and the merge pass runs over every pixel.
function header(defines: Record<string, number | string>): string {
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
uniform ivec2 uFrameViewport; // the frame camera's viewport (pixels), = the current one here
layout(location = 0) out vec4 outColor;
uniform float uA;
uniform float uB;
void main() {
  // Server rows run from the top; gl_FragCoord.y from the bottom.
  ivec2 texel = ivec2(int(gl_FragCoord.x), uFrameViewport.y - 1 - int(gl_FragCoord.y));
#if SCALED
  // Viewport pixel p lies in texel floor(p * size / viewport): ceil(W / scale) texels
  // cover W pixels, for any scale (integer arithmetic: exact).
  texel = min((texel * textureSize(uColor, 0)) / uFrameViewport, textureSize(uColor, 0) - 1);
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
// per cell from an index buffer, so each vertex is unprojected once. Positions are in
// texel units (texel t spans [t, t + 1)): inner grid points sit on texel centres, the
// outer ones on the frame's edges, so the mesh covers the whole frame.
//
// Depth per vertex:
//  PROXY 0 (surfaces): the texel's linear depth; a background vertex takes the nearest of
//    its eight neighbours' depths one cell away (so cells on a silhouette move with the
//    surface), else the depth of the bounds' centre. With CUT, a vertex next to a relative
//    depth jump is invalid and its triangles are not drawn (true depths, depth tested).
//  PROXY 1 (no surface depth: MIP, volume, x-ray, average): the midpoint of the frame
//    ray's chord through the bounding box, or for rays that miss it the plane through the
//    box centre facing the frame camera. Smooth, so nothing folds or tears. Over the turns
//    of kChordTurn the warp goes over to a billboard: the picture on the plane through the
//    box centre facing the frame camera, moved with the centre but not turned, so it keeps
//    its size and shape instead of being seen edge-on (a projection shows nothing of the
//    depth it was summed along, and from far off any view of it is as good).
const kReprojectVertexBody = `
uniform int uGridPointsX;     // grid points in x and y
uniform int uGridPointsY;
uniform int uStep;            // texels per cell
uniform vec2 uPixelsPerTexel; // frame viewport / frame size (the scale, maybe non-integer)
uniform vec2 uViewport;       // the frame camera's viewport (pixels)
uniform mat4 uClipFromFrameEye;
uniform vec4 uPxy;            // frame projection P[0], P[1], P[4], P[5]
uniform vec4 uPzw;            // P[8], P[9], P[12], P[13]
uniform float uCentreDepth;   // linear depth of the bounds' centre for the frame camera
uniform mat4 uClipFromBillboard; // current clip <- frame eye, moved with the box centre, not turned
uniform float uBillboardWeight;  // 0: the warp; 1: the billboard (large turns)
#if CUT
uniform float uMaxRelativeJump;
out float vValid;
#endif
#if PROXY == 1
uniform mat4 uWorldFromFrameEye;
uniform vec3 uBoxMin;
uniform vec3 uBoxMax;
uniform float uNear;
#endif
out vec2 vTexel;

vec3 eyePointAt(vec2 ndc, float zEye) {
#if PERSPECTIVE
  float w = -zEye;
#else
  float w = 1.0;
#endif
  vec2 rhs = vec2(ndc.x * w - uPzw.x * zEye - uPzw.z, ndc.y * w - uPzw.y * zEye - uPzw.w);
  float det = uPxy.x * uPxy.w - uPxy.z * uPxy.y;
  return vec3((rhs.x * uPxy.w - uPxy.z * rhs.y) / det, (uPxy.x * rhs.y - uPxy.y * rhs.x) / det, zEye);
}

#if PROXY == 0
float depthAt(ivec2 t, ivec2 size) {
  return texelFetch(uDepth, clamp(t, ivec2(0), size - 1), 0).r;
}
#else
float boxDepth(vec2 ndc) {
  // The frame's ray through this point: origin + t dir is at linear depth t.
#if PERSPECTIVE
  vec3 a = vec3(0.0);
#else
  vec3 a = eyePointAt(ndc, 0.0);
#endif
  vec3 o = (uWorldFromFrameEye * vec4(a, 1.0)).xyz;
  vec3 d = (uWorldFromFrameEye * vec4(eyePointAt(ndc, -1.0) - a, 0.0)).xyz;
  // Axis-parallel rays: a tiny component instead of a division by zero.
  d += vec3(lessThan(abs(d), vec3(1e-20))) * 1e-20;
  vec3 t0 = (uBoxMin - o) / d, t1 = (uBoxMax - o) / d;
  vec3 lo = min(t0, t1), hi = max(t0, t1);
  float tNear = max(max(lo.x, lo.y), max(lo.z, uNear));
  float tFar = min(min(hi.x, hi.y), hi.z);
  return tFar > tNear ? 0.5 * (tNear + tFar) : uCentreDepth;
}
#endif

void main() {
  ivec2 g = ivec2(gl_VertexID % uGridPointsX, gl_VertexID / uGridPointsX);
  ivec2 size = textureSize(uDepth, 0);
  vec2 p = vec2(g * uStep) + 0.5;
  p = mix(p, vec2(0.0), vec2(equal(g, ivec2(0))));
  p = mix(p, vec2(size), vec2(equal(g, ivec2(uGridPointsX - 1, uGridPointsY - 1))));
  vec2 window = p * uPixelsPerTexel;                              // frame viewport pixels, y down
  vec2 ndc = vec2(2.0 * window.x / uViewport.x - 1.0, 1.0 - 2.0 * window.y / uViewport.y);
#if PROXY == 0
  ivec2 texel = clamp(ivec2(p), ivec2(0), size - 1);
  float L = depthAt(texel, size);
  float n[8];
  n[0] = depthAt(texel + ivec2(uStep, 0), size);
  n[1] = depthAt(texel - ivec2(uStep, 0), size);
  n[2] = depthAt(texel + ivec2(0, uStep), size);
  n[3] = depthAt(texel - ivec2(0, uStep), size);
  n[4] = depthAt(texel + ivec2(uStep, uStep), size);
  n[5] = depthAt(texel - ivec2(uStep, uStep), size);
  n[6] = depthAt(texel + ivec2(uStep, -uStep), size);
  n[7] = depthAt(texel + ivec2(-uStep, uStep), size);
  float nearest = min(min(min(n[0], n[1]), min(n[2], n[3])), min(min(n[4], n[5]), min(n[6], n[7])));
  float depth = !noHit(L) ? L : (!noHit(nearest) ? nearest : uCentreDepth);
#if CUT
  // Background neighbours do not cut: their texels are discarded per fragment.
  float lo = depth, hi = depth;
  for (int i = 0; i < 8; ++i) {
    if (!noHit(n[i])) { lo = min(lo, n[i]); hi = max(hi, n[i]); }
  }
  vValid = (hi - lo) <= uMaxRelativeJump * lo ? 1.0 : 0.0;
#endif
#else
  float depth = boxDepth(ndc);
#endif
  vec3 eye = eyePointAt(ndc, -depth);
  gl_Position = uClipFromFrameEye * vec4(eye, 1.0);
  if (uBillboardWeight > 0.0) {
#if PROXY == 1
    eye = eyePointAt(ndc, -uCentreDepth);  // flat: a projection has no relief to show
#endif
    gl_Position = mix(gl_Position, uClipFromBillboard * vec4(eye, 1.0), uBillboardWeight);
  }
  vTexel = p;
}`;

// Background texels stay background (the nearest texel decides, as in the merge pass);
// every object texel the mesh covers is drawn, its colour filtered between texels.
// CUT: triangles across a depth jump (a vertex invalid) are either dropped (FILL 0) or
// drawn as the rubber sheet, pushed behind every true surface (FILL 1; see kFillDepthNear).
// One pass does both: a cut triangle's fragments get the pushed-back depth, so the sheet
// shows only where no uncut triangle lies in front, and stays depth tested within itself.
const kReprojectFragmentBody = `
in vec2 vTexel;
#if CUT
in float vValid;
#endif
uniform vec2 uInvSize;
layout(location = 0) out vec4 outColor;
void main() {
#if CUT
  bool cut = vValid < 0.999;
#if FILL
  gl_FragDepth = cut ? FILL_NEAR + (1.0 - FILL_NEAR) * gl_FragCoord.z : gl_FragCoord.z;
#else
  if (cut) discard;
#endif
#endif
  ivec2 t = clamp(ivec2(vTexel), ivec2(0), textureSize(uColor, 0) - 1);
#if HAS_DEPTH
  if (noHit(texelFetch(uDepth, t, 0).r)) discard;
#else
  if (serverColor(texelFetch(uColor, t, 0)).a <= 0.0) discard;
#endif
  outColor = serverColor(texture(uColor, vTexel * uInvSize));
}`;

/** Cells across the reprojection mesh's longer side (see ServerLayer.reprojectCells). */
const kReprojectCells = 48;

/**
 * The window depth range of the rubber sheet: [kFillDepthNear, 1], behind every true
 * surface, so it shows only where the cut mesh drew nothing, yet still depth tested
 * within itself (0.001 of a 24-bit depth buffer: 16 777 levels).
 */
const kFillDepthNear = 0.999;

/**
 * Turns (radians between the frame's and the current view direction) over which the warp
 * of modes without surface depth goes from the chord midpoints (parallax, right for small
 * turns) to the billboard (large turns, where a projection seen from the side collapses).
 */
const kChordTurn: [number, number] = [(10 * Math.PI) / 180, (30 * Math.PI) / 180];

/**
 * The same for surfaces, later: their warp is right for what the old frame saw, but past
 * these turns more of the object is out of its sight than in it (the picture shrinks to
 * half an object with streaks); the billboard keeps the old picture whole, with its relief.
 */
const kSurfaceBillboardTurn: [number, number] = [(25 * Math.PI) / 180, (50 * Math.PI) / 180];

/** Relative depth jump between grid neighbours that cuts the mesh (a silhouette). */
const kMaxRelativeJump = 0.04;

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
  /** Cells across the reprojection mesh's longer side (fewer: cheaper, coarser warp near
   * depth jumps; silhouettes against the background stay per texel either way). */
  reprojectCells = kReprojectCells;
  /** Draw the rubber sheet behind the cut mesh in surface modes (off: the cut mesh alone). */
  reprojectFill = true;
  /** Triangles of the last reprojection (the cells over tiles with hits, per pass). */
  reprojectTriangles = 0;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.fullscreen = new FullscreenPass(gl);
    this.gridVao = gl.createVertexArray()!;
    this.gridIndices = gl.createBuffer()!;
    // Compile the variants the default scene needs now, not in the first frame.
    this.mergeProgram({ PERSPECTIVE: 1, ALPHA_MODE: AlphaMode.FromDepth, HAS_DEPTH: 1, WRITE_DEPTH: 1, SCALED: 0 });
    this.reprojectProgram({ ALPHA_MODE: AlphaMode.FromDepth, HAS_DEPTH: 1, PROXY: 0, CUT: 1, FILL: 1, PERSPECTIVE: 1 });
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

  private reprojectProgram(d: { ALPHA_MODE: AlphaMode; HAS_DEPTH: number; PROXY: number; CUT: number; FILL: number; PERSPECTIVE: number }): Program {
    const defines = { ...d, FILL_NEAR: kFillDepthNear.toFixed(6) };
    return this.program(`reproject ${JSON.stringify(d)}`, () => new Program(this.gl, header(defines) + kReprojectVertexBody, header(defines) + kReprojectFragmentBody));
  }

  /**
   * Binds the grid's index buffer: two triangles per cell of a grid of pointsX x pointsY
   * vertices, step texels apart, for the cells that overlap a tile with hits (the others
   * hold background only, which the fragment pass would discard). Rebuilt when the grid
   * or the shown picture changes.
   */
  private bindGrid(f: Picture, step: number, pointsX: number, pointsY: number): void {
    const gl = this.gl;
    const key = `${pointsX}x${pointsY}/${step} ${this.frontVersion}`;
    gl.bindVertexArray(this.gridVao);
    if (key === this.gridKey) return;
    // Hit tiles on the tile grid (tiles are square but for the right and bottom edges).
    let tileSize = 1;
    for (const t of f.tiles.values()) tileSize = Math.max(tileSize, t.width, t.height);
    const tilesX = Math.ceil(f.width / tileSize), tilesY = Math.ceil(f.height / tileSize);
    const hit = new Uint8Array(tilesX * tilesY);
    for (const t of f.tiles.values()) if (t.hit) hit[Math.floor(t.y / tileSize) * tilesX + Math.floor(t.x / tileSize)] = 1;
    const cellsX = pointsX - 1, cellsY = pointsY - 1;
    const big = pointsX * pointsY > 65536;
    const indices = big ? new Uint32Array(cellsX * cellsY * 6) : new Uint16Array(cellsX * cellsY * 6);
    let k = 0;
    for (let y = 0; y < cellsY; ++y) {
      // A cell spans texels y * step ..= (y + 1) * step (its vertices' texels).
      const ty0 = Math.floor((y * step) / tileSize), ty1 = Math.floor(Math.min(f.height - 1, (y + 1) * step) / tileSize);
      for (let x = 0; x < cellsX; ++x) {
        const tx0 = Math.floor((x * step) / tileSize), tx1 = Math.floor(Math.min(f.width - 1, (x + 1) * step) / tileSize);
        let any = 0;
        for (let ty = ty0; ty <= ty1 && !any; ++ty) for (let tx = tx0; tx <= tx1; ++tx) any |= hit[ty * tilesX + tx];
        if (!any) continue;
        const a = y * pointsX + x, b = a + 1, c = a + pointsX, d = c + 1;
        indices[k++] = a; indices[k++] = b; indices[k++] = c;
        indices[k++] = c; indices[k++] = b; indices[k++] = d;
      }
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.gridIndices);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices.subarray(0, k), gl.DYNAMIC_DRAW);
    this.gridKey = key;
    this.gridIndexCount = k;
    this.gridIndexType = big ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT;
  }

  private gridIndexType = 0;
  /** Bumped at every commit: the shown picture's tiles may have changed. */
  private frontVersion = 0;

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
    const [viewportW, viewportH] = frameViewport(msg);
    const camera = new ViewCamera(msg.modelview, msg.projection, viewportW, viewportH);
    this.front = this.back;
    this.frontVersion++;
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
   * bounds: the scene's box (the reprojection proxy of modes without surface depth).
   */
  draw(current: ViewCamera, opts: { writeDepth: boolean; exactCamera: boolean; bounds?: { min: ArrayLike<number>; max: ArrayLike<number> } }): 'merge' | 'reproject' | 'none' {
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
    const f = this.front;
    const [viewportW, viewportH] = [shown.camera.width, shown.camera.height];
    if (opts.exactCamera) {
      const p = shown.camera.clipFromEye;
      // The pass covers the tiles with hits only (window y runs from the bottom); a
      // picture of empty tiles gets a zero-size scissor. Texel t covers the pixels
      // [t W / width, (t + 1) W / width).
      const r = this.hitRect ?? { x: 0, y: 0, width: 0, height: 0 };
      const sx = viewportW / f.width, sy = viewportH / f.height;
      const x0 = Math.floor(r.x * sx), x1 = Math.min(viewportW, Math.ceil((r.x + r.width) * sx));
      const y0 = Math.floor(r.y * sy), y1 = Math.min(viewportH, Math.ceil((r.y + r.height) * sy));
      gl.enable(gl.SCISSOR_TEST);
      gl.scissor(x0, viewportH - y1, Math.max(0, x1 - x0), Math.max(0, y1 - y0));
      this.mergeProgram({
        PERSPECTIVE: perspective ? 1 : 0, ALPHA_MODE: alphaMode, HAS_DEPTH: shown.hasDepth ? 1 : 0,
        WRITE_DEPTH: opts.writeDepth ? 1 : 0, SCALED: f.width !== viewportW || f.height !== viewportH ? 1 : 0,
      }).use()
        .texture('uColor', 0, gl.TEXTURE_2D, f.color)
        .texture('uDepth', 1, gl.TEXTURE_2D, f.depth)
        .ivec2('uFrameViewport', viewportW, viewportH)
        .float('uA', p[10])
        .float('uB', p[14]);
      this.fullscreen.draw();
      gl.disable(gl.SCISSOR_TEST);
      used = 'merge';
    } else {
      this.reproject(current, shown, f, opts.writeDepth && shown.hasDepth, alphaMode, opts.bounds);
      used = 'reproject';
    }
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    return used;
  }

  /**
   * The shown frame warped to the current camera by the grid mesh, keeping every object
   * texel. surface: the frame has per-pixel surface depth (opaque modes): the cut mesh
   * at true depths, then the uncut rubber sheet behind it where the cut mesh drew
   * nothing (disocclusions are filled from the neighbouring surfaces); else one pass
   * over the bounding-box proxy.
   */
  private reproject(current: ViewCamera, shown: ShownFrame, f: Picture, surface: boolean, alphaMode: AlphaMode,
    bounds: { min: ArrayLike<number>; max: ArrayLike<number> } | undefined): void {
    const gl = this.gl;
    const cam = shown.camera;
    const step = Math.max(1, Math.round(Math.max(f.width, f.height) / this.reprojectCells));
    const points: [number, number] = [Math.ceil((f.width - 1) / step) + 1, Math.ceil((f.height - 1) / step) + 1];
    const p = cam.clipFromEye;
    const box = bounds ?? { min: [-1, -1, -1], max: [1, 1, 1] };
    const centre: [number, number, number] = [0, 1, 2].map((i) => 0.5 * (box.min[i] + box.max[i])) as [number, number, number];
    // Current clip <- world <- frame eye, in double precision, then to float.
    const clipFromFrameEye = multiply(multiply(current.clipFromEye, current.eyeFromWorld), cam.worldFromEye);
    const perspective = cam.kind === 'perspective' ? 1 : 0;
    const hasDepth = this.shown?.hasDepth ? 1 : 0;
    this.bindGrid(f, step, points[0], points[1]);
    const cut = surface ? 1 : 0;
    const prog = this.reprojectProgram({
      ALPHA_MODE: alphaMode, HAS_DEPTH: hasDepth, PROXY: surface ? 0 : 1, CUT: cut, FILL: this.reprojectFill ? 1 : 0, PERSPECTIVE: perspective,
    }).use()
      .texture('uColor', 0, gl.TEXTURE_2D, f.color)
      .texture('uDepth', 1, gl.TEXTURE_2D, f.depth)
      .vec2('uViewport', cam.width, cam.height)
      .vec2('uPixelsPerTexel', cam.width / f.width, cam.height / f.height)
      .vec2('uInvSize', 1 / f.width, 1 / f.height)
      .int('uStep', step)
      .int('uGridPointsX', points[0])
      .int('uGridPointsY', points[1])
      .mat4('uClipFromFrameEye', toFloat32(clipFromFrameEye))
      .vec4('uPxy', [p[0], p[1], p[4], p[5]])
      .vec4('uPzw', [p[8], p[9], p[12], p[13]])
      .float('uCentreDepth', Math.max(cam.linearDepth(centre), cam.near));
    if (cut) prog.float('uMaxRelativeJump', kMaxRelativeJump);
    else {
      prog.mat4('uWorldFromFrameEye', toFloat32(cam.worldFromEye))
        .vec3('uBoxMin', box.min).vec3('uBoxMax', box.max).float('uNear', cam.near);
    }
    const range = surface ? kSurfaceBillboardTurn : kChordTurn;
    const t = Math.min(1, Math.max(0, (turnBetween(cam, current) - range[0]) / (range[1] - range[0])));
    // Frame eye -> current eye by the centre's offset only: the billboard's transform.
    const cFrame = transformPoint(cam.eyeFromWorld, centre), cNow = transformPoint(current.eyeFromWorld, centre);
    const shift = translation([cNow[0] - cFrame[0], cNow[1] - cFrame[1], cNow[2] - cFrame[2]]);
    prog.mat4('uClipFromBillboard', toFloat32(multiply(current.clipFromEye, shift)))
      .float('uBillboardWeight', t * t * (3 - 2 * t));
    gl.drawElements(gl.TRIANGLES, this.gridIndexCount, this.gridIndexType, 0);
    this.reprojectTriangles = this.gridIndexCount / 3;
    gl.bindVertexArray(null);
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

/** The camera viewport a frame is for: msg.viewport, or (older servers) its size x scale. */
export function frameViewport(msg: FrameMsg): [number, number] {
  if (msg.viewport && msg.viewport.length === 2) return [msg.viewport[0], msg.viewport[1]];
  return [Math.round(msg.width * msg.scale), Math.round(msg.height * msg.scale)];
}

/** The frame texel that viewport pixel (x, y) lies in: floor(p * size / viewport). */
export function texelOfPixel(msg: FrameMsg, x: number, y: number): [number, number] {
  const [w, h] = frameViewport(msg);
  return [Math.min(msg.width - 1, Math.floor((x * msg.width) / w)), Math.min(msg.height - 1, Math.floor((y * msg.height) / h))];
}

/** The angle between two cameras' view directions (radians). */
export function turnBetween(a: ViewCamera, b: ViewCamera): number {
  // Column-major: the eye's -z axis in world coordinates is minus the third column.
  const fa = [a.worldFromEye[8], a.worldFromEye[9], a.worldFromEye[10]];
  const fb = [b.worldFromEye[8], b.worldFromEye[9], b.worldFromEye[10]];
  const dot = fa[0] * fb[0] + fa[1] * fb[1] + fa[2] * fb[2];
  return Math.acos(Math.max(-1, Math.min(1, dot / ((Math.hypot(...fa) * Math.hypot(...fb)) || 1))));
}
