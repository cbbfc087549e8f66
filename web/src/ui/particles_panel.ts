// The Particles panel (issue 25): the scene's point sets (opened.particles). Which set, colour
// by which attribute (a vector's length or a component) through which colour map, the sprite
// size (a multiple of the set's world radius), the time (continuous: positions blend between
// steps) with play / pause and the rate, and what is drawn (count, level of detail, the
// encoding's error).
import type { App } from '../app';
import { kColormaps, type Colormap, type OpenedMsg, type OpenedParticles } from '../protocol/messages';
import { checkbox, el, labelled, range, select } from './dom';

export class ParticlesPanel {
  readonly element: HTMLElement;
  private readonly set = select('particle-set', []);
  private readonly visible = checkbox('particle-visible', true);
  private readonly colorBy = select('particle-color-by', []);
  private readonly colormap = select('particle-colormap', kColormaps);
  private readonly size = range('particle-size', -2, 3, 0.05, 0);
  private readonly sizeValue = el('output', { id: 'particle-size-value', for: 'particle-size' });
  private readonly time = range('particle-time', 0, 0, 0.01, 0);
  private readonly timeValue = el('output', { id: 'particle-time-value', for: 'particle-time' });
  private readonly play = el('button', { id: 'particle-play', type: 'button' }, 'play');
  private readonly rate = el('input', { id: 'particle-rate', type: 'number', min: '0.1', max: '120', step: '0.5', value: '4' });
  private readonly maxDrawn = select('particle-max', ['all', '3000000', '1000000', '300000', '100000', '30000', '10000'], 'all');
  private readonly status = el('div', { id: 'particle-status', class: 'hint' });
  private sets: OpenedParticles[] = [];

  /** The colour maps offered (the server's list, from welcome). */
  setColormapNames(names: readonly string[]): void {
    const current = this.colormap.value;
    this.colormap.replaceChildren(...names.map((n) => el('option', { value: n }, n)));
    if (names.includes(current)) this.colormap.value = current;
  }

  constructor(private readonly app: App) {
    this.element = el('section', { id: 'particle-options' }, el('h2', {}, 'Particles'),
      labelled('point set', this.set),
      labelled('shown', this.visible),
      labelled('colour by', this.colorBy),
      labelled('colour map', this.colormap),
      labelled('size (x the set\'s radius, log2)', this.size, this.sizeValue),
      labelled('time (steps, blended between)', this.time, this.timeValue),
      labelled('steps per second', this.rate),
      labelled('most drawn (the first of a uniform order)', this.maxDrawn),
      el('div', { class: 'field' }, this.play),
      this.status);
    this.element.hidden = true;
    const ps = () => this.app.pointSets;
    const index = () => Number(this.set.value) || 0;
    this.set.addEventListener('change', () => this.showSet());
    this.visible.addEventListener('change', () => ps().setVisible(index(), this.visible.checked));
    this.colorBy.addEventListener('change', () => ps().setColorBy(index(), this.colorBy.value));
    this.colormap.addEventListener('change', () => ps().setColormap(index(), this.colormap.value as Colormap));
    this.size.addEventListener('input', () => {
      const k = 2 ** Number(this.size.value);
      this.sizeValue.textContent = `x${k.toFixed(2)}`;
      ps().setRadiusScale(index(), k);
    });
    this.time.addEventListener('input', () => { ps().playing = false; ps().setTime(Number(this.time.value)); this.refresh(); });
    this.rate.addEventListener('change', () => {
      const r = Number(this.rate.value);
      if (r > 0) ps().rate = r;
    });
    this.maxDrawn.addEventListener('change', () => ps().setMaxDrawn(this.maxDrawn.value === 'all' ? Infinity : Number(this.maxDrawn.value)));
    this.play.addEventListener('click', () => { ps().playing = !ps().playing; this.refresh(); });
    setInterval(() => this.refresh(), 250);
  }

  onOpened(_o: OpenedMsg): void {
    this.setsChanged();
  }

  /** The page's sets changed (a scene opened, tracer heads came or went). */
  setsChanged(): void {
    const keep = this.set.value;
    this.sets = this.app.pointSets.infos;
    this.element.hidden = this.sets.length === 0;
    this.set.replaceChildren(...this.sets.map((s, i) => el('option', { value: String(i) }, `${i}: ${s.data} (${s.count.toLocaleString('en')})`)));
    this.set.parentElement!.hidden = this.sets.length < 2;
    if (keep && Number(keep) < this.sets.length) this.set.value = keep;
    this.showSet();
  }

  private showSet(): void {
    const s = this.sets[Number(this.set.value) || 0];
    if (!s) return;
    const options = [''];
    for (const a of s.attributes) {
      options.push(a.name);
      if (a.components === 3) options.push(`${a.name}[0]`, `${a.name}[1]`, `${a.name}[2]`);
    }
    this.colorBy.replaceChildren(...options.map((v) => el('option', { value: v }, v === '' ? '(one colour)' : v)));
    this.colorBy.value = s.color_by;
    if (![...this.colormap.options].some((o) => o.value === s.colormap)) this.colormap.append(el('option', { value: s.colormap }, s.colormap));
    this.colormap.value = s.colormap;
    this.time.max = String(Math.max(0, s.steps - 1));
    this.time.parentElement!.hidden = s.steps < 2;
    this.rate.parentElement!.hidden = s.steps < 2;
    this.play.parentElement!.hidden = s.steps < 2;
    this.refresh();
  }

  private refresh(): void {
    if (this.element.hidden) return;
    const ps = this.app.pointSets;
    const st = ps.state;
    const i = Number(this.set.value) || 0;
    const s = st.sets[i];
    const info = this.sets[i];
    if (!s || !info) return;
    if (document.activeElement !== this.time) this.time.value = String(st.time);
    const k = Math.min(Math.floor(st.time), info.steps - 1), f = st.time - k;
    const t = info.times.length > 1 ? info.times[k] + f * ((info.times[Math.min(k + 1, info.steps - 1)] ?? info.times[k]) - info.times[k]) : info.times[0] ?? 0;
    this.timeValue.textContent = info.steps > 1 ? `${st.time.toFixed(2)} (t = ${t.toPrecision(4)})` : '';
    this.play.textContent = st.playing ? 'pause' : 'play';
    const msg = this.app.particlesInfo.get(i);
    const err = msg ? Math.max(...msg.max_error) : 0;
    this.status.textContent = [
      `${s.drawn.toLocaleString('en')} of ${s.count.toLocaleString('en')} drawn`,
      Number.isFinite(s.lod) ? `level of detail ${Math.round(s.lod).toLocaleString('en')} while moving` : '',
      `${s.loaded.length} of ${s.steps} steps here`,
      msg ? `${msg.encoding}, position error <= ${err.toPrecision(2)}` : '',
    ].filter(Boolean).join(' · ');
  }
}
