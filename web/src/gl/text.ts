// Text and images as sprites: each label string is drawn once into a 2D canvas, kept as
// a texture, and drawn as a screen-aligned quad, either at a projected world anchor
// (axis labels: depth tested, so the volume hides them) or at a pixel rectangle (colour
// bar, scale bar text).
import { Program } from './program';
import { textureFromCanvas } from './texture';

const kVertex = `#version 300 es
uniform mat4 uClipFromWorld;
uniform vec3 uAnchor;      // world anchor, or pixel position when uScreen = 1
uniform float uScreen;
uniform vec2 uOffsetPx;    // quad's top-left relative to the anchor, pixels (y down)
uniform vec2 uSizePx;
uniform vec2 uViewportPx;
out vec2 vUv;
void main() {
  vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
  vUv = corner;
  vec2 px = uOffsetPx + corner * uSizePx;
  vec4 clip;
  if (uScreen > 0.5) {
    vec2 p = uAnchor.xy + px;
    clip = vec4(2.0 * p.x / uViewportPx.x - 1.0, 1.0 - 2.0 * p.y / uViewportPx.y, -1.0, 1.0);
  } else {
    clip = uClipFromWorld * vec4(uAnchor, 1.0);
    clip.xy += vec2(2.0 * px.x, -2.0 * px.y) / uViewportPx * clip.w;
  }
  gl_Position = clip;
}`;

const kFragment = `#version 300 es
precision highp float;
in vec2 vUv;
uniform sampler2D uImage;
layout(location = 0) out vec4 outColor;
void main() {
  vec4 c = texture(uImage, vUv);
  if (c.a < 0.02) discard;
  outColor = c; // premultiplied
}`;

interface Sprite { texture: WebGLTexture; width: number; height: number }

export interface LabelStyle {
  font?: string;
  color?: string;
  background?: string;
}

export class TextSprites {
  private readonly program: Program;
  private readonly vao: WebGLVertexArrayObject;
  private readonly cache = new Map<string, Sprite>();
  private readonly canvas: HTMLCanvasElement | OffscreenCanvas;

  constructor(private readonly gl: WebGL2RenderingContext) {
    this.program = new Program(gl, kVertex, kFragment);
    this.vao = gl.createVertexArray()!;
    this.canvas = typeof OffscreenCanvas !== 'undefined' ? new OffscreenCanvas(16, 16) : document.createElement('canvas');
  }

  sprite(text: string, style: LabelStyle = {}): Sprite {
    const key = `${text}\u0000${style.font ?? ''}\u0000${style.color ?? ''}\u0000${style.background ?? ''}`;
    const cached = this.cache.get(key);
    if (cached) return cached;
    const font = style.font ?? '13px sans-serif';
    const ctx = this.canvas.getContext('2d') as CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D;
    ctx.font = font;
    const m = ctx.measureText(text);
    const pad = 3;
    const width = Math.ceil(m.width) + 2 * pad;
    const height = Math.ceil(parseFloat(/(\d+(\.\d+)?)px/.exec(font)?.[1] ?? '13') * 1.35) + 2 * pad;
    this.canvas.width = width;
    this.canvas.height = height;
    ctx.font = font; // resizing resets the context state
    ctx.clearRect(0, 0, width, height);
    if (style.background) {
      ctx.fillStyle = style.background;
      ctx.fillRect(0, 0, width, height);
    }
    ctx.fillStyle = style.color ?? '#e8e8e8';
    ctx.textBaseline = 'middle';
    ctx.fillText(text, pad, height / 2);
    const sprite = { texture: textureFromCanvas(this.gl, this.canvas), width, height };
    this.cache.set(key, sprite);
    return sprite;
  }

  private begin(viewport: [number, number]): void {
    const gl = this.gl;
    this.program.use().vec2('uViewportPx', viewport[0], viewport[1]);
    gl.bindVertexArray(this.vao);
  }

  /** A label whose box is centred on the projected world point, shifted by offsetPx. */
  drawAtWorld(text: string, world: ArrayLike<number>, clipFromWorld: Float32Array, viewport: [number, number], offsetPx: [number, number] = [0, 0], style?: LabelStyle): void {
    const s = this.sprite(text, style);
    this.begin(viewport);
    this.program.mat4('uClipFromWorld', clipFromWorld).vec3('uAnchor', world).float('uScreen', 0)
      .vec2('uOffsetPx', offsetPx[0] - s.width / 2, offsetPx[1] - s.height / 2).vec2('uSizePx', s.width, s.height)
      .texture('uImage', 0, this.gl.TEXTURE_2D, s.texture);
    this.gl.drawArrays(this.gl.TRIANGLE_STRIP, 0, 4);
    this.gl.bindVertexArray(null);
  }

  /** A label with its top-left (or, align 'right', top-right) corner at a pixel (y down). */
  drawAtPixel(text: string, x: number, y: number, viewport: [number, number], align: 'left' | 'right' | 'center' = 'left', style?: LabelStyle): void {
    const s = this.sprite(text, style);
    const dx = align === 'left' ? 0 : align === 'right' ? -s.width : -s.width / 2;
    this.drawTexture(s.texture, x + dx, y, s.width, s.height, viewport);
  }

  /** Any texture (premultiplied) in a pixel rectangle, top-left at (x, y), y down. */
  drawTexture(texture: WebGLTexture, x: number, y: number, w: number, h: number, viewport: [number, number]): void {
    this.begin(viewport);
    this.program.vec3('uAnchor', [x, y, 0]).float('uScreen', 1).vec2('uOffsetPx', 0, 0).vec2('uSizePx', w, h)
      .texture('uImage', 0, this.gl.TEXTURE_2D, texture);
    this.gl.drawArrays(this.gl.TRIANGLE_STRIP, 0, 4);
    this.gl.bindVertexArray(null);
  }
}
