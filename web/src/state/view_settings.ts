// What the viewer chooses about the page's own picture: the local geometry and the
// overlays drawn over the server's frames, and whether depth bounds go out. None of it
// is a request to the server (render parameters go through set_params, the stream through
// set_stream: the server's answer is the state there). The controls, the URL and the test
// hook set these; the App subscribes and redraws or rebuilds what depends on them.
import { Setting } from './settings';

export class ViewSettings {
  /** The data's bounding box (local geometry: it cuts the rays in semi-transparent modes). */
  readonly showBox = new Setting(true);
  /** Axes from the box's corner, with tick labels (local geometry). */
  readonly showAxes = new Setting(true);
  /** Particle trajectories (local geometry). */
  readonly showTrails = new Setting(true);
  /** Particles advected on the GPU, 0 = none (kParticleCounts are offered). */
  readonly particleCount = new Setting(0);
  /** Particles move each displayed frame (off: they stay where they are). */
  readonly animateParticles = new Setting(true);
  /** Screen overlays: the colour bar (where colours mean values) and the scale bar. */
  readonly showColorBar = new Setting(true);
  readonly showScaleBar = new Setting(true);
  /** Send RSDB depth bounds in semi-transparent modes, so the server's rays stop at local geometry. */
  readonly depthBound = new Setting(true);
}
