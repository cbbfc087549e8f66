// The scene's point sets (issue 25): the user's particles, served by `get_particles` one time
// step at a time (protocol/particles.ts) and drawn here as round sprites of a world-space
// radius, coloured by an attribute through the set's colour map, depth-tested with the rest
// of the local geometry (so they merge with the server's frames as the box and axes do).
//
// Time is continuous (in steps): between steps k and k + 1 a particle's position and value are
// blended linearly (the set's particles are matched across steps by the server). The 16-bit
// codes go to the GPU as they arrive (6 bytes a particle) and are decoded in the vertex shader.
//
// Levels of detail: the server orders every set pseudo-randomly (the same order in every
// step), so the first k particles are a uniform subsample. At rest all are drawn; while the
// camera moves or the steps play, `lod` caps the count, adapted to the measured frame time.
import { Program } from '../gl/program';
import { createTexture2D } from '../gl/texture';
import type { ViewCamera } from '../math/view_camera';
import type { Colormap, OpenedParticles, ParticlesMsg } from '../protocol/messages';
import { decodeParticles, particlePosition, particleValue, type ParticleStep } from '../protocol/particles';
import { mapColor } from './colormaps';

const kVertex = `#version 300 es
precision highp float;
layout(location = 0) in vec3 aPosA;
layout(location = 1) in vec3 aPosB;
layout(location = 2) in float aValueA;
layout(location = 3) in float aValueB;
uniform mat4 uClipFromWorld;
uniform vec3 uOriginA, uScaleA, uOriginB, uScaleB;
uniform vec2 uValueA, uValueB;   // lo, scale of the 16-bit values (0, 1 for float32)
uniform bool uQuantized, uHasValues;
uniform float uMix;              // 0: step A, 1: step B
uniform float uRadiusPx;         // world radius x projection[1][1] x height / 2
uniform float uMaxPointSize;
uniform vec2 uWindow;
uniform vec3 uColor;
uniform sampler2D uColormap;
out vec3 vColor;

bool absent(vec3 q) { return uQuantized ? q.x > 65534.5 : isnan(q.x); }

void main() {
  bool noA = absent(aPosA), noB = absent(aPosB);
  // A particle missing from one step shows in the half of the interval nearer the other.
  if ((noA && noB) || (noA && uMix < 0.5) || (noB && uMix >= 0.5)) {
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
    gl_PointSize = 1.0;
    vColor = vec3(0.0);
    return;
  }
  vec3 a = uQuantized ? uOriginA + aPosA * uScaleA : aPosA;
  vec3 b = uQuantized ? uOriginB + aPosB * uScaleB : aPosB;
  float t = noA ? 1.0 : noB ? 0.0 : uMix;
  vec3 p = noA ? b : noB ? a : mix(a, b, t);  // an absent side may be NaN (float32)
  gl_Position = uClipFromWorld * vec4(p, 1.0);
  gl_PointSize = clamp(2.0 * uRadiusPx / gl_Position.w, 1.0, uMaxPointSize);
  if (uHasValues) {
    bool va = uQuantized ? aValueA > 65534.5 : isnan(aValueA);
    bool vb = uQuantized ? aValueB > 65534.5 : isnan(aValueB);
    float x = uValueA.x + aValueA * uValueA.y, y = uValueB.x + aValueB * uValueB.y;
    float v = va ? y : vb ? x : mix(x, y, t);
    vColor = (va && vb) ? vec3(0.5) : texture(uColormap, vec2(clamp((v - uWindow.x) / (uWindow.y - uWindow.x), 0.0, 1.0), 0.5)).rgb;
  } else {
    vColor = uColor;
  }
}`;

const kFragment = `#version 300 es
precision highp float;
in vec3 vColor;
layout(location = 0) out vec4 outColor;
void main() {
  vec2 d = gl_PointCoord * 2.0 - 1.0;
  float r2 = dot(d, d);
  if (r2 > 1.0) discard;
  // A sphere lit from the eye: darker towards the rim.
  outColor = vec4(vColor * (0.35 + 0.65 * sqrt(1.0 - r2)), 1.0);
}`;

interface StepBuffers {
  msg: ParticleStep;
  /** The colour channel the values are of ("" = none). */
  valuesOf: string;
  pos: WebGLBuffer;
  val: WebGLBuffer | null;
  bytes: number;
  used: number;
}

interface SetState {
  info: OpenedParticles;
  /** Made in the page (the tracers' heads): every step here, nothing to request or evict. */
  local: boolean;
  steps: Map<number, StepBuffers>;
  requested: Set<number>;
  colorBy: string;
  colormap: Colormap;
  window: [number, number];
  radiusScale: number;
  visible: boolean;
  lut: WebGLTexture;
  lutName: string;
  drawn: number;
}

export interface PointSetsState {
  time: number;
  playing: boolean;
  rate: number;
  sets: { data: string; count: number; steps: number; loaded: number[]; drawn: number; colorBy: string; visible: boolean; radius: number; lod: number }[];
}

export class PointSets {
  private readonly program: Program;
  private readonly vao: WebGLVertexArrayObject;
  private sets: SetState[] = [];
  /** Continuous time in steps. */
  time = 0;
  playing = false;
  /** Steps per second while playing. */
  rate = 4;
  loop = true;
  /** Most particles drawn while the view moves (adapted to the frame time); Infinity at rest. */
  lod = Infinity;
  /** Most particles drawn at any time (the user's cap; Infinity: all). */
  maxDrawn = Infinity;
  /** Frame time the level of detail aims for while moving. */
  targetMs = 1000 / 30;
  /** Particles asked for per step (the first max of the set's order: a bounded download). */
  maxRequest = 4_000_000;
  /** GPU bytes the cached steps may hold. */
  cacheBytes = 512 * 2 ** 20;
  private frameMs = 0;
  private readonly maxPointSize: number;
  /** Bumped when what is drawn changes (a step arrived, time or settings changed). */
  version = 0;

  constructor(private readonly gl: WebGL2RenderingContext, private readonly send: (m: Record<string, unknown>) => boolean) {
    this.program = new Program(gl, kVertex, kFragment);
    this.vao = gl.createVertexArray()!;
    const range = gl.getParameter(gl.ALIASED_POINT_SIZE_RANGE) as Float32Array | null;
    this.maxPointSize = range ? range[1] : 64;
  }

  get count(): number { return this.sets.length; }
  get totalParticles(): number { return this.sets.reduce((n, s) => n + (s.visible ? s.info.count : 0), 0); }
  get steps(): number { return this.sets.reduce((n, s) => Math.max(n, s.info.steps), 1); }
  info(i: number): OpenedParticles | null { return this.sets[i]?.info ?? null; }

  /** The sets as `opened` describes them (the page's own ones too). */
  get infos(): OpenedParticles[] { return this.sets.map((s) => s.info); }

  /** A new scene's sets (opened.particles); drops what the last scene had. */
  setScene(sets: OpenedParticles[] | undefined): void {
    for (const s of this.sets) this.dropSteps(s);
    for (const s of this.sets) this.gl.deleteTexture(s.lut);
    this.sets = (sets ?? []).map((info) => ({
      info, local: false, steps: new Map(), requested: new Set(), colorBy: info.color_by, colormap: (info.colormap as Colormap) ?? 'viridis',
      window: info.window ?? info.range ?? [0, 1], radiusScale: 1, visible: true, lut: this.makeLut((info.colormap as Colormap) ?? 'viridis'),
      lutName: info.colormap, drawn: 0,
    }));
    this.time = 0;
    this.playing = false;
    this.lod = Infinity;
    this.maxDrawn = Infinity;
    this.version++;
    this.request();
  }

  /** The user's cap on particles drawn (Infinity: all). */
  setMaxDrawn(n: number): void {
    const v = n > 0 ? n : Infinity;
    if (v !== this.maxDrawn) { this.maxDrawn = v; this.version++; }
  }

  /**
   * A set made in the page (name: its `data`), all steps given (decoded messages of float32
   * positions); replaces the local set of that name, or removes it (steps null).
   */
  setLocal(name: string, info: OpenedParticles | null, steps: ParticleStep[] | null): number {
    const at = this.sets.findIndex((s) => s.local && s.info.data === name);
    if (at >= 0) {
      this.dropSteps(this.sets[at]);
      this.gl.deleteTexture(this.sets[at].lut);
      this.sets.splice(at, 1);
    }
    this.version++;
    if (!info || !steps) return -1;
    const colormap = (info.colormap as Colormap) ?? 'viridis';
    const s: SetState = {
      info, local: true, steps: new Map(), requested: new Set(), colorBy: info.color_by, colormap, window: info.window ?? info.range ?? [0, 1],
      radiusScale: 1, visible: true, lut: this.makeLut(colormap), lutName: colormap, drawn: 0,
    };
    this.sets.push(s);
    for (const m of steps) this.upload(s, m);
    return this.sets.length - 1;
  }

  /**
   * Colour by another attribute ("" = the set's one colour). Only the values travel: the steps
   * here keep their positions and ask for the new values (get_particles positions: false).
   */
  setColorBy(i: number, colorBy: string): void {
    const s = this.sets[i];
    if (!s || s.colorBy === colorBy || s.local) return;
    s.colorBy = colorBy;
    const a = s.info.attributes.find((x) => x.name === colorBy || colorBy.startsWith(`${x.name}[`));
    s.window = colorBy === s.info.color_by && s.info.window ? s.info.window : a ? [a.range[0], a.range[1]] : [0, 1];
    const have = [...s.steps.keys()];
    if (colorBy && have.length > 0) {
      const msg: Record<string, unknown> = { type: 'get_particles', set: i, steps: have.slice(0, 64), color_by: colorBy, positions: false };
      if (s.info.count > this.maxRequest) msg.max_count = this.maxRequest;
      this.send(msg);
    }
    this.version++;
    this.request();
  }

  setColormap(i: number, name: Colormap): void {
    const s = this.sets[i];
    if (!s || s.lutName === name) return;
    this.gl.deleteTexture(s.lut);
    s.lut = this.makeLut(name);
    s.lutName = s.colormap = name;
    this.version++;
  }

  setWindow(i: number, w: [number, number]): void {
    const s = this.sets[i];
    if (s && w[1] > w[0]) { s.window = w; this.version++; }
  }

  setRadiusScale(i: number, k: number): void {
    const s = this.sets[i];
    if (s && k > 0) { s.radiusScale = k; this.version++; }
  }

  setVisible(i: number, v: boolean): void {
    const s = this.sets[i];
    if (s) { s.visible = v; this.version++; }
  }

  setTime(t: number): void {
    const max = this.steps - 1;
    const next = Math.min(max, Math.max(0, t));
    if (next !== this.time) { this.time = next; this.version++; }
    this.request();
  }

  /** Advances the playback by dt seconds (loops or stops at the last step). */
  advance(dt: number): void {
    if (!this.playing || this.steps < 2) return;
    let t = this.time + dt * this.rate;
    const last = this.steps - 1;
    if (t > last) {
      if (this.loop) t = t % last;
      else { t = last; this.playing = false; }
    }
    // Wait at a step whose data has not arrived yet (no jumps over missing steps).
    const k = Math.floor(t);
    if (!this.sets.every((s) => !s.visible || (s.steps.has(Math.min(k, s.info.steps - 1)) && s.steps.has(Math.min(k + 1, s.info.steps - 1))))) {
      this.request(k);
      return;
    }
    this.setTime(t);
  }

  /** The frame time of the last drawn frames while moving, for the level of detail. */
  noteFrame(ms: number, moving: boolean): void {
    if (!moving) {
      if (this.lod !== Infinity) { this.lod = Infinity; this.version++; }
      this.frameMs = 0;
      return;
    }
    this.frameMs = this.frameMs ? 0.7 * this.frameMs + 0.3 * ms : ms;
    const total = this.totalParticles;
    if (total === 0) return;
    const current = Math.min(this.lod, this.maxDrawn, total);
    if (this.frameMs > 1.15 * this.targetMs) this.lod = Math.max(20000, Math.floor(current * Math.max(0.5, this.targetMs / this.frameMs)));
    else if (this.frameMs < 0.7 * this.targetMs && current < total) this.lod = Math.min(total, Math.ceil(current * 1.2));
  }

  /** Asks for the steps the time needs (and the next, to play on) that are not here yet. */
  private request(at = Math.floor(this.time)): void {
    this.sets.forEach((s, i) => {
      if (!s.visible || s.local) return;
      const want = [at, at + 1, at + 2].map((k) => Math.min(k, s.info.steps - 1)).filter((k) => k >= 0);
      const missing = [...new Set(want)].filter((k) => !s.steps.has(k) && !s.requested.has(k));
      if (missing.length === 0) return;
      const msg: Record<string, unknown> = { type: 'get_particles', set: i, steps: missing, color_by: s.colorBy };
      if (s.info.count > this.maxRequest) msg.max_count = this.maxRequest;
      if (this.send(msg)) for (const k of missing) s.requested.add(k);
    });
  }

  /** The colour channel of each binary message on its way, from its `particles` message. */
  private readonly channels = new Map<string, string>();

  /** A `particles` message: the binary message after it is of this colour channel. */
  onInfo(m: ParticlesMsg): void {
    this.channels.set(`${m.set}:${m.step}`, m.color_by);
    if (this.channels.size > 4096) this.channels.delete(this.channels.keys().next().value!);
  }

  /** A binary particles message arrived. Throws on a malformed message. */
  onData(data: ArrayBuffer): void {
    const m = decodeParticles(data);
    const s = this.sets[m.set];
    if (!s || s.local) return;
    const key = `${m.set}:${m.step}`;
    const channel = this.channels.get(key) ?? s.colorBy;
    this.channels.delete(key);
    if (!m.hasPositions) {
      // New values for a step here (a new colour channel).
      const b = s.steps.get(m.step);
      if (!b || !m.values) return;
      const gl = this.gl;
      if (!b.val) b.val = gl.createBuffer()!;
      gl.bindBuffer(gl.ARRAY_BUFFER, b.val);
      gl.bufferData(gl.ARRAY_BUFFER, m.values, gl.STATIC_DRAW);
      gl.bindBuffer(gl.ARRAY_BUFFER, null);
      b.msg = { ...b.msg, values: m.values, valueLo: m.valueLo, valueScale: m.valueScale };
      b.valuesOf = channel;
      this.version++;
      return;
    }
    s.requested.delete(m.step);
    this.upload(s, m, m.values ? channel : '');
    this.evict(s);
    this.version++;
    this.request();
  }

  private upload(s: SetState, m: ParticleStep, valuesOf = m.values ? s.colorBy : ''): void {
    const gl = this.gl;
    const pos = gl.createBuffer()!;
    gl.bindBuffer(gl.ARRAY_BUFFER, pos);
    gl.bufferData(gl.ARRAY_BUFFER, m.positions, gl.STATIC_DRAW);
    let val: WebGLBuffer | null = null;
    if (m.values) {
      val = gl.createBuffer()!;
      gl.bindBuffer(gl.ARRAY_BUFFER, val);
      gl.bufferData(gl.ARRAY_BUFFER, m.values, gl.STATIC_DRAW);
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, null);
    const old = s.steps.get(m.step);
    if (old) this.free(old);
    s.steps.set(m.step, { msg: m, valuesOf, pos, val, bytes: m.positions.byteLength + (m.values?.byteLength ?? 0), used: performance.now() });
  }

  /** The two steps and the blend the time needs for set s (the nearest loaded when one is missing). */
  private pair(s: SetState): { a: StepBuffers; b: StepBuffers; mix: number } | null {
    const last = s.info.steps - 1;
    const t = Math.min(this.time, last);
    const k = Math.floor(t), f = t - k;
    const a = s.steps.get(k), b = s.steps.get(Math.min(k + 1, last));
    if (a && b && a.msg.count === b.msg.count) return { a, b, mix: f };
    const one = (f < 0.5 ? a ?? b : b ?? a) ?? this.nearestLoaded(s, t);
    return one ? { a: one, b: one, mix: 0 } : null;
  }

  private nearestLoaded(s: SetState, t: number): StepBuffers | null {
    let best: StepBuffers | null = null, dist = Infinity;
    for (const [k, b] of s.steps) if (Math.abs(k - t) < dist) { dist = Math.abs(k - t); best = b; }
    return best;
  }

  /** Draws every visible set with the view's camera (depth test and write as the caller set them). */
  draw(view: ViewCamera, clipFromWorld: Float32Array): void {
    const gl = this.gl;
    const cap = Math.min(this.lod, this.maxDrawn);
    let budget = cap;
    const total = this.totalParticles;
    for (const s of this.sets) {
      s.drawn = 0;
      if (!s.visible) continue;
      const p = this.pair(s);
      if (!p) continue;
      // The set's share of the level of detail (sets in proportion to their size).
      const share = cap === Infinity ? Infinity : Math.floor(cap * (s.info.count / Math.max(1, total)));
      const n = Math.min(p.a.msg.count, share, budget);
      if (n <= 0) continue;
      const now = performance.now();
      p.a.used = p.b.used = now;
      const radiusPx = s.info.radius * s.radiusScale * view.clipFromEye[5] * view.height / 2;
      const quantized = p.a.msg.quantized;
      // Values of another channel (a new color_by on its way) are not drawn with this window.
      const hasValues = !!(p.a.val && p.b.val) && s.colorBy !== '' && p.a.valuesOf === s.colorBy && p.b.valuesOf === s.colorBy;
      this.program.use()
        .mat4('uClipFromWorld', clipFromWorld)
        .vec3('uOriginA', p.a.msg.origin).vec3('uScaleA', p.a.msg.scale)
        .vec3('uOriginB', p.b.msg.origin).vec3('uScaleB', p.b.msg.scale)
        .vec2('uValueA', quantized ? p.a.msg.valueLo : 0, quantized ? p.a.msg.valueScale : 1)
        .vec2('uValueB', quantized ? p.b.msg.valueLo : 0, quantized ? p.b.msg.valueScale : 1)
        .int('uQuantized', quantized ? 1 : 0).int('uHasValues', hasValues ? 1 : 0)
        .float('uMix', p.mix).float('uRadiusPx', radiusPx).float('uMaxPointSize', this.maxPointSize)
        .vec2('uWindow', s.window[0], s.window[1]).vec3('uColor', s.info.color)
        .texture('uColormap', 0, gl.TEXTURE_2D, s.lut);
      gl.bindVertexArray(this.vao);
      const type = quantized ? gl.UNSIGNED_SHORT : gl.FLOAT;
      const attrib = (loc: number, buf: WebGLBuffer, size: number) => {
        gl.bindBuffer(gl.ARRAY_BUFFER, buf);
        gl.enableVertexAttribArray(loc);
        gl.vertexAttribPointer(loc, size, type, false, 0, 0);
      };
      attrib(0, p.a.pos, 3);
      attrib(1, p.b.pos, 3);
      if (hasValues) {
        attrib(2, p.a.val!, 1);
        attrib(3, p.b.val!, 1);
      } else {
        gl.disableVertexAttribArray(2);
        gl.disableVertexAttribArray(3);
        gl.vertexAttrib1f(2, 0);
        gl.vertexAttrib1f(3, 0);
      }
      gl.bindBuffer(gl.ARRAY_BUFFER, null);
      gl.drawArrays(gl.POINTS, 0, n);
      gl.bindVertexArray(null);
      s.drawn = n;
      if (budget !== Infinity) budget -= n;
    }
  }

  /** World positions of set i's first n drawn particles at the current time (NaN: hidden), for tests. */
  positions(i: number, n = Infinity): Float32Array | null {
    const s = this.sets[i];
    const p = s && this.pair(s);
    if (!p) return null;
    const count = Math.min(p.a.msg.count, n);
    const out = new Float32Array(3 * count);
    for (let k = 0; k < count; ++k) {
      const a = particlePosition(p.a.msg, k), b = particlePosition(p.b.msg, k);
      const noA = Number.isNaN(a[0]), noB = Number.isNaN(b[0]);
      const hidden = (noA && noB) || (noA && p.mix < 0.5) || (noB && p.mix >= 0.5);
      const t = noA ? 1 : noB ? 0 : p.mix;
      for (let c = 0; c < 3; ++c) out[3 * k + c] = hidden ? NaN : noA ? b[c] : noB ? a[c] : a[c] + (b[c] - a[c]) * t;
    }
    return out;
  }

  /** Values of set i's particles at the current time (as the shader blends them), for tests. */
  values(i: number, n = Infinity): Float32Array | null {
    const s = this.sets[i];
    const p = s && this.pair(s);
    if (!p || !p.a.msg.values || !s.colorBy || p.a.valuesOf !== s.colorBy) return null;
    const count = Math.min(p.a.msg.count, n);
    const out = new Float32Array(count);
    for (let k = 0; k < count; ++k) {
      const x = particleValue(p.a.msg, k), y = particleValue(p.b.msg, k);
      out[k] = Number.isNaN(x) ? y : Number.isNaN(y) ? x : x + (y - x) * p.mix;
    }
    return out;
  }

  /** The colour a value of set i is drawn with (before the sprite's shading), for tests. */
  colorOf(i: number, value: number): [number, number, number] {
    const s = this.sets[i];
    if (!s) return [0, 0, 0];
    if (!s.colorBy) return s.info.color;
    return mapColor(s.colormap, (value - s.window[0]) / (s.window[1] - s.window[0]));
  }

  get state(): PointSetsState {
    return {
      time: this.time, playing: this.playing, rate: this.rate,
      sets: this.sets.map((s) => ({
        data: s.info.data, count: s.info.count, steps: s.info.steps, loaded: [...s.steps.keys()].sort((a, b) => a - b),
        drawn: s.drawn, colorBy: s.colorBy, visible: s.visible, radius: s.info.radius * s.radiusScale, lod: this.lod, local: s.local,
      })),
    };
  }

  private makeLut(name: Colormap): WebGLTexture {
    const data = new Uint8Array(256 * 4);
    for (let i = 0; i < 256; ++i) {
      const c = mapColor(name, i / 255);
      data.set([Math.round(c[0] * 255), Math.round(c[1] * 255), Math.round(c[2] * 255), 255], 4 * i);
    }
    return createTexture2D(this.gl, { width: 256, height: 1, internalFormat: this.gl.RGBA8, format: this.gl.RGBA, type: this.gl.UNSIGNED_BYTE, data, filter: this.gl.LINEAR });
  }

  private free(b: StepBuffers): void {
    this.gl.deleteBuffer(b.pos);
    if (b.val) this.gl.deleteBuffer(b.val);
  }

  private dropSteps(s: SetState): void {
    for (const b of s.steps.values()) this.free(b);
    s.steps.clear();
    s.requested.clear();
  }

  /** Keeps the cached steps under cacheBytes: the least recently drawn go first (never the pair in use). */
  private evict(s: SetState): void {
    const all = this.sets.filter((x) => !x.local).flatMap((x) => [...x.steps.entries()].map(([k, b]) => ({ set: x, k, b })));
    let bytes = all.reduce((n, e) => n + e.b.bytes, 0);
    if (bytes <= this.cacheBytes) return;
    const keep = new Set<StepBuffers>();
    for (const x of this.sets) {
      const p = this.pair(x);
      if (p) { keep.add(p.a); keep.add(p.b); }
    }
    all.sort((x, y) => x.b.used - y.b.used);
    for (const e of all) {
      if (bytes <= this.cacheBytes) break;
      if (keep.has(e.b) || (e.set === s && e.k === Math.floor(this.time) + 1)) continue;
      this.free(e.b);
      e.set.steps.delete(e.k);
      bytes -= e.b.bytes;
    }
  }
}
