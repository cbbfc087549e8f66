// Pictures and movies from the page (issue 20): a PNG of the merged view (the server's frame at
// full quality with the page's own geometry: box, axes, particles, tracks) at the view's size or
// 2x / 4x larger (the server renders at that size; the canvas grows for the capture and shrinks
// back), and a WebM movie of an orbit about the view's up axis: per step the camera turns, the
// server's full-quality frame of that camera is drawn with the local geometry and handed to the
// browser's MediaRecorder (VP9 or VP8, whichever it has), which is paused while the next frame
// renders so the movie plays at the chosen rate whatever the render time.
import type { App } from '../app';
import type { OrbitState } from '../math/orbit_camera';
import { normalize, rotate } from '../math/mat4';
import { el, select } from './dom';

const kScales = ['1', '2', '4'];

/** Waits for the full-quality frame of the camera as it is now (the next one at that size). */
async function fullFrame(app: App, size: [number, number], timeoutMs = 60000): Promise<void> {
  const seq = app.seq;
  const pending = !app.cameraSent;  // the camera changed: its frames will have a larger seq
  const shown = app.shownFrame;     // at rest the full frame of the camera is there already
  if (!pending && shown && shown.quality === 'full' && shown.width === size[0] && shown.height === size[1] && shown.seq === seq) return;
  await app.waitForFrame((f) => f.msg.quality === 'full' && f.msg.width === size[0] && f.msg.height === size[1] &&
    (pending ? f.msg.seq > seq : f.msg.seq >= seq), timeoutMs);
}

function download(blob: Blob, name: string): void {
  const a = el('a', { href: URL.createObjectURL(blob), download: name });
  document.body.append(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

/** The view at `scale` times its size as a PNG (resolves the blob; also offers it as a download when asked). */
export async function savePicture(app: App, scale = 1, offer = false): Promise<Blob> {
  const before = app.fixedSize;
  const [w, h] = app.viewport();
  const limits = app.limits;
  const size: [number, number] = [Math.min(limits.max_width ?? 4096, w * scale), Math.min(limits.max_height ?? 4096, h * scale)];
  try {
    if (scale !== 1) app.fixViewport(size[0], size[1]);
    await fullFrame(app, size);
    const c = app.capturePicture();
    const blob = await new Promise<Blob>((resolve, reject) => c.toBlob((b) => (b ? resolve(b) : reject(new Error('the browser made no PNG'))), 'image/png'));
    if (offer) download(blob, `raystream-${size[0]}x${size[1]}.png`);
    return blob;
  } finally {
    if (scale !== 1) {
      if (before) app.fixViewport(before[0], before[1]);
      else app.unfixViewport();
      }
  }
}

/** The state with its direction to the eye turned by angle about its up axis. */
function turned(s: OrbitState, angle: number): OrbitState {
  return { ...s, dir: rotate(s.dir, normalize(s.up), angle) };
}

export interface MovieResult { blob: Blob; frames: number; mimeType: string; first: HTMLCanvasElement }

/** An orbit of `frames` steps (one turn) at `fps` as WebM; the camera returns where it was. */
export async function recordOrbit(app: App, frames = 72, fps = 24, offer = false, onProgress?: (i: number) => void): Promise<MovieResult> {
  const start = app.orbitState();
  if (!start) throw new Error('no scene open');
  const [w, h] = app.viewport();
  const canvas = el('canvas', { width: String(w), height: String(h) });
  const stream = canvas.captureStream(0);
  const track = stream.getVideoTracks()[0] as CanvasCaptureMediaStreamTrack;
  const mimeType = ['video/webm;codecs=vp9', 'video/webm;codecs=vp8', 'video/webm'].find((t) => MediaRecorder.isTypeSupported(t));
  if (!mimeType) throw new Error('this browser cannot record WebM');
  const rec = new MediaRecorder(stream, { mimeType, videoBitsPerSecond: 8_000_000 });
  const chunks: Blob[] = [];
  rec.ondataavailable = (e) => { if (e.data.size) chunks.push(e.data); };
  const stopped = new Promise<void>((resolve) => { rec.onstop = () => resolve(); });
  let first: HTMLCanvasElement | null = null;
  try {
    for (let i = 0; i < frames; i++) {
      app.setOrbitState(turned(start, (2 * Math.PI * i) / frames));
        await fullFrame(app, [w, h]);
      app.capturePicture(canvas);
      if (i === 0) {
        first = app.capturePicture();
        rec.start();
      } else {
        rec.resume();
      }
      track.requestFrame();
      await new Promise((r) => setTimeout(r, 1000 / fps)); // this frame's time in the movie
      if (i + 1 < frames) rec.pause();
      onProgress?.(i + 1);
    }
  } finally {
    if (rec.state !== 'inactive') rec.stop();
    app.setOrbitState(start);
  }
  await stopped;
  const blob = new Blob(chunks, { type: 'video/webm' });
  if (offer) download(blob, `raystream-orbit-${frames}.webm`);
  return { blob, frames, mimeType, first: first! };
}

/** The panel's "Picture and movie" section. */
export class CapturePanel {
  readonly section: HTMLElement;
  private readonly scale = select('picture-scale', kScales, '1');
  private readonly frames = el('input', { id: 'movie-frames', type: 'number', min: '2', max: '3600', step: '1', value: '72' });
  private readonly fps = el('input', { id: 'movie-fps', type: 'number', min: '1', max: '60', step: '1', value: '24' });
  private readonly status = el('div', { class: 'hint', id: 'capture-status' });
  private busy = false;

  constructor(private readonly app: App, panel: HTMLElement) {
    const picture = el('button', { type: 'button', id: 'save-picture' }, 'save picture (PNG)');
    const movie = el('button', { type: 'button', id: 'record-movie' }, 'record orbit (WebM)');
    this.section = el('section', { id: 'capture-section' }, el('h2', {}, 'Picture and movie'),
      el('div', { class: 'field' }, el('label', { for: this.scale.id }, 'picture size (x the view)'), this.scale), picture,
      el('div', { class: 'field' }, el('label', { for: this.frames.id }, 'movie frames (one turn)'), this.frames),
      el('div', { class: 'field' }, el('label', { for: this.fps.id }, 'frames per second'), this.fps), movie, this.status);
    panel.append(this.section);
    picture.addEventListener('click', () => void this.run(async () => {
      const b = await savePicture(this.app, Number(this.scale.value), true);
      return `saved a PNG of ${(b.size / 1024).toFixed(0)} KiB`;
    }));
    movie.addEventListener('click', () => void this.run(async () => {
      const n = Math.max(2, Math.min(3600, Math.round(Number(this.frames.value))));
      const r = await recordOrbit(this.app, n, Math.max(1, Math.min(60, Number(this.fps.value))), true, (i) => { this.status.textContent = `frame ${i} of ${n}`; });
      return `recorded ${r.frames} frames (${(r.blob.size / 1024).toFixed(0)} KiB, ${r.mimeType})`;
    }));
  }

  private async run(job: () => Promise<string>): Promise<void> {
    if (this.busy) return;
    this.busy = true;
    this.status.textContent = 'working...';
    try {
      this.status.textContent = await job();
    } catch (e) {
      this.status.textContent = `failed: ${(e as Error).message}`;
    } finally {
      this.busy = false;
    }
  }
}
