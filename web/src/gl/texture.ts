// Textures: 2D (colour, float depth, sprites) and 3D (the gradient field), with the
// unpack state the protocol needs (rows from the top as given, no premultiplication, no
// colour space conversion: the server's bytes go into the texture unchanged).

export interface Texture2DOptions {
  width: number;
  height: number;
  internalFormat: number;
  format: number;
  type: number;
  filter?: number;
  data?: ArrayBufferView | null;
}

export function setRawUnpack(gl: WebGL2RenderingContext): void {
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
}

export function createTexture2D(gl: WebGL2RenderingContext, o: Texture2DOptions): WebGLTexture {
  const tex = gl.createTexture();
  if (!tex) throw new Error('gl.createTexture failed');
  gl.bindTexture(gl.TEXTURE_2D, tex);
  const filter = o.filter ?? gl.NEAREST;
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, filter);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, filter);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  setRawUnpack(gl);
  gl.texStorage2D(gl.TEXTURE_2D, 1, o.internalFormat, o.width, o.height);
  if (o.data) gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, o.width, o.height, o.format, o.type, o.data);
  return tex;
}

export interface Texture3DOptions {
  width: number;
  height: number;
  depth: number;
  internalFormat: number;
  format: number;
  type: number;
  data: ArrayBufferView;
}

export function createTexture3D(gl: WebGL2RenderingContext, o: Texture3DOptions): WebGLTexture {
  const tex = gl.createTexture();
  if (!tex) throw new Error('gl.createTexture failed');
  gl.bindTexture(gl.TEXTURE_3D, tex);
  gl.texParameteri(gl.TEXTURE_3D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_3D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  for (const wrap of [gl.TEXTURE_WRAP_S, gl.TEXTURE_WRAP_T, gl.TEXTURE_WRAP_R]) gl.texParameteri(gl.TEXTURE_3D, wrap, gl.CLAMP_TO_EDGE);
  setRawUnpack(gl);
  gl.texStorage3D(gl.TEXTURE_3D, 1, o.internalFormat, o.width, o.height, o.depth);
  gl.texSubImage3D(gl.TEXTURE_3D, 0, 0, 0, 0, o.width, o.height, o.depth, o.format, o.type, o.data);
  return tex;
}

/** A canvas (text, colour bar) as an RGBA8 texture, premultiplied for blending. */
export function textureFromCanvas(gl: WebGL2RenderingContext, canvas: TexImageSource, tex?: WebGLTexture): WebGLTexture {
  const t = tex ?? gl.createTexture();
  if (!t) throw new Error('gl.createTexture failed');
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, true);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, canvas);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  return t;
}
