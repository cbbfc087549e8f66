// GPU time of a pass with EXT_disjoint_timer_query_webgl2 where the context has it
// (SwiftShader does: there it is the CPU rasterizer's time). Results arrive frames later;
// poll() hands them out with the tag given at begin().

interface Pending { query: WebGLQuery; tag: number }

export class GpuTimer {
  private readonly ext: { TIME_ELAPSED_EXT: number; GPU_DISJOINT_EXT: number } | null;
  private pending: Pending[] = [];
  private active: Pending | null = null;

  constructor(private readonly gl: WebGL2RenderingContext, enabled: boolean) {
    this.ext = enabled ? gl.getExtension('EXT_disjoint_timer_query_webgl2') as { TIME_ELAPSED_EXT: number; GPU_DISJOINT_EXT: number } | null : null;
  }

  get available(): boolean {
    return this.ext !== null;
  }

  begin(tag: number): void {
    if (!this.ext || this.active || this.pending.length > 8) return;
    const query = this.gl.createQuery();
    if (!query) return;
    this.gl.beginQuery(this.ext.TIME_ELAPSED_EXT, query);
    this.active = { query, tag };
  }

  end(): void {
    if (!this.ext || !this.active) return;
    this.gl.endQuery(this.ext.TIME_ELAPSED_EXT);
    this.pending.push(this.active);
    this.active = null;
  }

  /** Finished measurements as [tag, milliseconds]. */
  poll(): [number, number][] {
    const gl = this.gl;
    const out: [number, number][] = [];
    if (!this.ext) return out;
    const disjoint = gl.getParameter(this.ext.GPU_DISJOINT_EXT) as boolean;
    while (this.pending.length) {
      const p = this.pending[0];
      if (!gl.getQueryParameter(p.query, gl.QUERY_RESULT_AVAILABLE)) break;
      const ns = gl.getQueryParameter(p.query, gl.QUERY_RESULT) as number;
      if (!disjoint) out.push([p.tag, ns / 1e6]);
      gl.deleteQuery(p.query);
      this.pending.shift();
    }
    return out;
  }
}
