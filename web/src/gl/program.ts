// Shader programs: compile + link, with compiler errors printed next to the numbered
// source lines they refer to, and uniform locations looked up once.

export class ShaderError extends Error {}

/** "ERROR: 0:12: ..." -> the message with lines 10..14 of the source, numbered. */
export function formatShaderLog(source: string, log: string, stage: string): string {
  const lines = source.split('\n');
  const out: string[] = [`${stage} shader failed to compile:`];
  for (const entry of log.split('\n').filter((l) => l.trim())) {
    out.push(entry);
    const m = /(?:ERROR|WARNING):\s*\d+:(\d+):/.exec(entry);
    if (!m) continue;
    const line = Number(m[1]);
    for (let i = Math.max(1, line - 2); i <= Math.min(lines.length, line + 2); ++i) {
      out.push(`${i === line ? '>' : ' '}${String(i).padStart(4)} | ${lines[i - 1]}`);
    }
  }
  return out.join('\n');
}

function compile(gl: WebGL2RenderingContext, type: number, source: string): WebGLShader {
  const shader = gl.createShader(type);
  if (!shader) throw new ShaderError('gl.createShader failed (context lost?)');
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    const log = gl.getShaderInfoLog(shader) ?? '';
    gl.deleteShader(shader);
    throw new ShaderError(formatShaderLog(source, log, type === gl.VERTEX_SHADER ? 'vertex' : 'fragment'));
  }
  return shader;
}

export class Program {
  readonly program: WebGLProgram;
  private readonly locations = new Map<string, WebGLUniformLocation | null>();

  constructor(
    readonly gl: WebGL2RenderingContext, vertexSource: string, fragmentSource: string,
    options: { transformFeedbackVaryings?: string[]; attributes?: Record<string, number> } = {},
  ) {
    const vs = compile(gl, gl.VERTEX_SHADER, vertexSource);
    const fs = compile(gl, gl.FRAGMENT_SHADER, fragmentSource);
    const program = gl.createProgram();
    if (!program) throw new ShaderError('gl.createProgram failed (context lost?)');
    gl.attachShader(program, vs);
    gl.attachShader(program, fs);
    for (const [name, index] of Object.entries(options.attributes ?? {})) gl.bindAttribLocation(program, index, name);
    if (options.transformFeedbackVaryings) {
      gl.transformFeedbackVaryings(program, options.transformFeedbackVaryings, gl.INTERLEAVED_ATTRIBS);
    }
    gl.linkProgram(program);
    gl.deleteShader(vs);
    gl.deleteShader(fs);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
      const log = gl.getProgramInfoLog(program);
      gl.deleteProgram(program);
      throw new ShaderError(`program failed to link: ${log}`);
    }
    this.program = program;
  }

  use(): this {
    this.gl.useProgram(this.program);
    return this;
  }

  location(name: string): WebGLUniformLocation | null {
    let loc = this.locations.get(name);
    if (loc === undefined) {
      loc = this.gl.getUniformLocation(this.program, name);
      this.locations.set(name, loc);
    }
    return loc;
  }

  // Setters for the program in use; a uniform the compiler removed is ignored.
  int(name: string, v: number): this { this.gl.uniform1i(this.location(name), v); return this; }
  float(name: string, v: number): this { this.gl.uniform1f(this.location(name), v); return this; }
  vec2(name: string, x: number, y: number): this { this.gl.uniform2f(this.location(name), x, y); return this; }
  ivec2(name: string, x: number, y: number): this { this.gl.uniform2i(this.location(name), x, y); return this; }
  vec3(name: string, v: ArrayLike<number>): this { this.gl.uniform3f(this.location(name), v[0], v[1], v[2]); return this; }
  vec4(name: string, v: ArrayLike<number>): this { this.gl.uniform4f(this.location(name), v[0], v[1], v[2], v[3]); return this; }
  mat4(name: string, m: ArrayLike<number>): this {
    this.gl.uniformMatrix4fv(this.location(name), false, m instanceof Float32Array ? m : Float32Array.from(m));
    return this;
  }
  /** Binds a texture to a unit and points the sampler uniform at it. */
  texture(name: string, unit: number, target: number, tex: WebGLTexture | null): this {
    const gl = this.gl;
    gl.activeTexture(gl.TEXTURE0 + unit);
    gl.bindTexture(target, tex);
    gl.uniform1i(this.location(name), unit);
    return this;
  }

  dispose(): void {
    this.gl.deleteProgram(this.program);
  }
}

/** Throws if GL recorded an error (tests and debug builds call it after each pass). */
export function checkGlError(gl: WebGL2RenderingContext, where: string): void {
  const e = gl.getError();
  if (e !== gl.NO_ERROR) throw new Error(`GL error 0x${e.toString(16)} after ${where}`);
}
