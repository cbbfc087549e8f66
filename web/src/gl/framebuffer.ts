// Framebuffers over textures, with the completeness check reported by name.

export function createFramebuffer(
  gl: WebGL2RenderingContext, colors: WebGLTexture[], depth?: WebGLRenderbuffer | WebGLTexture | null,
): WebGLFramebuffer {
  const fb = gl.createFramebuffer();
  if (!fb) throw new Error('gl.createFramebuffer failed');
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  colors.forEach((tex, i) => gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D, tex, 0));
  if (depth instanceof WebGLRenderbuffer) gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
  else if (depth) gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.TEXTURE_2D, depth, 0);
  gl.drawBuffers(colors.map((_, i) => gl.COLOR_ATTACHMENT0 + i));
  const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  if (status !== gl.FRAMEBUFFER_COMPLETE) {
    const names: Record<number, string> = {
      [gl.FRAMEBUFFER_INCOMPLETE_ATTACHMENT]: 'incomplete attachment',
      [gl.FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT]: 'missing attachment',
      [gl.FRAMEBUFFER_INCOMPLETE_DIMENSIONS]: 'attachments of different sizes',
      [gl.FRAMEBUFFER_UNSUPPORTED]: 'unsupported format combination (float colour buffers need EXT_color_buffer_float)',
    };
    throw new Error(`framebuffer incomplete: ${names[status] ?? `status 0x${status.toString(16)}`}`);
  }
  return fb;
}

export function createDepthRenderbuffer(gl: WebGL2RenderingContext, width: number, height: number): WebGLRenderbuffer {
  const rb = gl.createRenderbuffer();
  if (!rb) throw new Error('gl.createRenderbuffer failed');
  gl.bindRenderbuffer(gl.RENDERBUFFER, rb);
  gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, width, height);
  gl.bindRenderbuffer(gl.RENDERBUFFER, null);
  return rb;
}
