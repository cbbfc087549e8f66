// Lights from the page (issue 20): the scene's headlight and one directional key light, set
// with set_lights (the server shades with them; shadows of the key light where the object has
// shadows on). The key light's direction is given relative to the view (azimuth around the
// view's up, elevation above the view plane) and turned into a world direction when set, so it
// stays fixed on the data as the camera moves, as a light in a room does.
import type { App } from '../app';
import type { LightMsg } from '../protocol/messages';
import { cross, normalize, type Vec3 } from '../math/mat4';
import { checkbox, el, range } from './dom';

export class LightsPanel {
  readonly section: HTMLElement;
  private readonly head = range('light-head', 0, 2, 0.01, 1);
  private readonly key = checkbox('light-key', false);
  private readonly keyIntensity = range('light-key-intensity', 0, 2, 0.01, 0.5);
  private readonly azimuth = range('light-azimuth', -180, 180, 1, -40);
  private readonly elevation = range('light-elevation', -89, 89, 1, 40);
  private readonly status = el('div', { class: 'hint', id: 'lights-status' });
  /** The key light's world direction, while it is on. */
  private keyDirection: Vec3 | null = null;

  constructor(private readonly app: App, panel: HTMLElement) {
    const row = (label: string, c: HTMLInputElement) => el('div', { class: 'field' }, el('label', { for: c.id }, label), c);
    this.section = el('section', { id: 'lights-section' }, el('h2', {}, 'Lights'), row('headlight', this.head),
      el('div', { class: 'field' }, el('label', { for: this.key.id }, this.key, ' key light (directional)')),
      row('key intensity', this.keyIntensity), row('azimuth (deg, from the view)', this.azimuth), row('elevation (deg)', this.elevation),
      this.status);
    panel.append(this.section);
    const send = (aim: boolean) => {
      if (aim || !this.keyDirection) this.keyDirection = this.aimed();
      this.send();
    };
    this.head.addEventListener('change', () => send(false));
    this.keyIntensity.addEventListener('change', () => send(false));
    this.key.addEventListener('change', () => send(true));
    this.azimuth.addEventListener('change', () => send(true));
    this.elevation.addEventListener('change', () => send(true));
    app.lightsChanged.subscribe((lights) => this.show(lights));
  }

  /** The world direction the key light travels, from the sliders and the view now. */
  private aimed(): Vec3 | null {
    const s = this.app.orbitState();
    if (!s) return null;
    const az = (Number(this.azimuth.value) * Math.PI) / 180, el = (Number(this.elevation.value) * Math.PI) / 180;
    let back: Vec3, r: Vec3;
    try {
      back = normalize(s.dir);  // from the target towards the eye
      r = normalize(cross(normalize(s.up), back));
    } catch {
      return null;  // looking along the up axis: no view plane to aim in
    }
    const u = cross(back, r);
    // Where the light comes from, then the way it travels.
    const from = [0, 1, 2].map((i) => Math.cos(el) * Math.sin(az) * r[i] + Math.sin(el) * u[i] + Math.cos(el) * Math.cos(az) * back[i]);
    return from.map((v) => -v) as Vec3;
  }

  /** The lights the controls describe. */
  lights(): LightMsg[] {
    const out: LightMsg[] = [];
    if (Number(this.head.value) > 0) out.push({ type: 'headlight', intensity: Number(this.head.value) });
    if (this.key.checked && this.keyDirection) out.push({ type: 'directional', direction: this.keyDirection, intensity: Number(this.keyIntensity.value) });
    return out;
  }

  private send(): void {
    const sent = this.app.setLights(this.lights());
    this.status.textContent = sent ? '' : 'not connected';
  }

  /** The scene's lights as the server holds them. */
  private show(lights: readonly LightMsg[]): void {
    const head = lights.find((l) => l.type === 'headlight');
    this.head.value = String(head ? head.intensity ?? 1 : 0);
    const key = lights.find((l) => l.type === 'directional');
    this.key.checked = !!key;
    if (key) {
      this.keyIntensity.value = String(key.intensity ?? 1);
      this.keyDirection = (key.direction ?? [0, 0, -1]) as Vec3;
    }
    const n = lights.length;
    this.status.textContent = `${n} light${n === 1 ? '' : 's'}` + (key?.direction ? `; key light travels (${key.direction.map((v) => v.toFixed(2)).join(', ')})` : '');
  }
}
