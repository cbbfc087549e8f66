// The key list (issue 20: `?` shows it): a box over the view, toggled by `?` on the view or
// its button, closed by Escape or another `?`.
import { el } from './dom';

export const kKeys: [string, string][] = [
  ['drag', 'orbit'], ['Shift-drag, right-drag', 'pan'], ['wheel', 'zoom'],
  ['arrows', 'orbit (Shift: pan)'], ['+ / -', 'zoom in / out'], ['R', 'reset the view'],
  ['M', 'measure: click two points (their distance)'], ['rest the pointer', 'the values under it'],
  ['?', 'this list (Escape closes it)'],
];

export class KeyHelp {
  readonly element: HTMLElement;

  constructor(canvas: HTMLCanvasElement, parent: HTMLElement) {
    const rows = kKeys.map(([k, what]) => el('tr', {}, el('th', {}, k), el('td', {}, what)));
    this.element = el('div', { id: 'key-help', class: 'key-help', role: 'dialog', 'aria-label': 'keys' },
      el('h2', {}, 'Keys'), el('table', {}, ...rows));
    this.element.hidden = true;
    parent.append(this.element);
    canvas.addEventListener('keydown', (e) => {
      if (e.key === '?') { this.toggle(); e.preventDefault(); } else if (e.key === 'Escape') this.element.hidden = true;
    });
  }

  toggle(): void { this.element.hidden = !this.element.hidden; }
  get shown(): boolean { return !this.element.hidden; }
}
