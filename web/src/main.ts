// Entry point: builds the page, connects to the server that served it (or ?server=URL),
// and exposes window.raystream for tests and the console.
import './style.css';
import { App } from './app';
import { Controls } from './ui/controls';
import { attachInput } from './ui/input';
import { installTestHook } from './test_hook';
import { Probe } from './ui/probe';
import { KeyHelp } from './ui/help';
import { SliceViews } from './ui/slice_views';
import { CapturePanel } from './ui/capture';
import { LightsPanel } from './ui/lights_panel';

function serverUrl(): string {
  const q = new URLSearchParams(location.search);
  const explicit = q.get('server');
  if (explicit) return explicit;
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const base = location.pathname.replace(/[^/]*$/, '');
  return `${proto}//${location.host}${base}ws`;
}

function main(): void {
  const canvas = document.getElementById('view') as HTMLCanvasElement;
  const panel = document.getElementById('panel')!;
  const overlay = document.getElementById('overlay')!;
  const q = new URLSearchParams(location.search);
  let controls: Controls | null = null;
  let app: App;
  try {
    app = new App(canvas, {
      onWelcome: (w) => controls?.onWelcome(w),
      onOpened: (o) => controls?.onOpened(o, app.sceneName ?? undefined),
      onSummary: (s) => controls?.onSummary(s),
      onParams: (p) => controls?.onParams(p),
      onStream: (s) => controls?.onStream(s),
      onProgress: (stage, f, m) => controls?.onProgress(stage, f, m),
      onError: (text) => controls?.onError(text),
      onStatus: (text) => controls?.setStatus(text),
      onTime: (steps) => controls?.onTime(steps),
      onPlaying: (m) => controls?.onPlaying(m),
      onTracks: (t) => controls?.onTracks(t),
    });
  } catch (e) {
    overlay.textContent = `This browser cannot run the client: ${(e as Error).message}`;
    overlay.classList.add('fatal');
    return;
  }
  const size = /^(\d+)x(\d+)$/.exec(q.get('size') ?? '');
  if (size) {
    app.fixViewport(Number(size[1]), Number(size[2]));
    canvas.style.width = `${size[1]}px`;
    canvas.style.height = `${size[2]}px`;
  }
  controls = new Controls(app, panel, overlay);
  attachInput(app, canvas);
  const probe = new Probe(app, canvas, canvas.parentElement!);
  const keyHelp = new KeyHelp(canvas, canvas.parentElement!);
  const sliceViews = new SliceViews(app, panel, canvas.parentElement!);
  new LightsPanel(app, panel);
  new CapturePanel(app, panel);
  controls.keyHelp = keyHelp;
  // The particles list follows the setting (Controls subscribes).
  const particles = Number(q.get('particles') ?? 0);
  if (particles > 0) app.settings.particleCount.set(particles);
  installTestHook(app, probe, keyHelp, sliceViews);
  app.connect(serverUrl());
  app.start();
}

main();
