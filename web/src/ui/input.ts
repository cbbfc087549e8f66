// Mouse, touch and keyboard camera control on the canvas.
//   drag (left button, one finger)          orbit
//   drag with right / middle button, shift+drag, two fingers   pan
//   wheel, pinch, + / -                     zoom
//   arrow keys                              orbit (shift: pan)
//   r                                       reset view
import type { App } from '../app';

const kRadiansPerPixel = 0.008;
const kKeyStep = 0.08;

export function attachInput(app: App, canvas: HTMLCanvasElement): void {
  const pointers = new Map<number, { x: number; y: number }>();
  let mode: 'orbit' | 'pan' | null = null;
  let pinchDistance = 0;
  let pinchCentre = { x: 0, y: 0 };

  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.focus();
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    if (pointers.size === 1) mode = e.button === 1 || e.button === 2 || e.shiftKey ? 'pan' : 'orbit';
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      pinchDistance = Math.hypot(a.x - b.x, a.y - b.y);
      pinchCentre = { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
    }
    e.preventDefault();
  });
  canvas.addEventListener('pointermove', (e) => {
    const p = pointers.get(e.pointerId);
    if (!p) return;
    const dx = e.clientX - p.x, dy = e.clientY - p.y;
    p.x = e.clientX;
    p.y = e.clientY;
    if (pointers.size === 1) {
      if (mode === 'orbit') app.orbit(dx * kRadiansPerPixel, dy * kRadiansPerPixel);
      else if (mode === 'pan') app.pan(dx, dy);
    } else if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      const d = Math.hypot(a.x - b.x, a.y - b.y);
      const c = { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
      if (pinchDistance > 0 && d > 0) app.zoom(pinchDistance / d);
      app.pan(c.x - pinchCentre.x, c.y - pinchCentre.y);
      pinchDistance = d;
      pinchCentre = c;
    }
  });
  const end = (e: PointerEvent) => {
    pointers.delete(e.pointerId);
    if (pointers.size === 0) mode = null;
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const lines = e.deltaMode === 1 ? e.deltaY * 16 : e.deltaY;
    app.zoom(Math.exp(lines * 0.0015));
  }, { passive: false });
  canvas.addEventListener('keydown', (e) => {
    const pan = e.shiftKey;
    let used = true;
    switch (e.key) {
      case 'ArrowLeft': pan ? app.pan(20, 0) : app.orbit(-kKeyStep, 0); break;
      case 'ArrowRight': pan ? app.pan(-20, 0) : app.orbit(kKeyStep, 0); break;
      case 'ArrowUp': pan ? app.pan(0, 20) : app.orbit(0, kKeyStep); break;
      case 'ArrowDown': pan ? app.pan(0, -20) : app.orbit(0, -kKeyStep); break;
      case '+': case '=': app.zoom(0.9); break;
      case '-': case '_': app.zoom(1 / 0.9); break;
      case 'r': case 'R': app.resetView(); break;
      default: used = false;
    }
    if (used) e.preventDefault();
  });
}
