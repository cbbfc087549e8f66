// Small DOM builders shared by the panels.

export function el<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Record<string, string> = {}, ...children: (Node | string)[]): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

export function labelled(text: string, control: HTMLElement, extra?: HTMLElement): HTMLElement {
  const id = control.id;
  return el('div', { class: 'field', id: `${id}-row` }, el('label', { for: id }, text), control, ...(extra ? [extra] : []));
}

export function select(id: string, options: readonly string[], value?: string): HTMLSelectElement {
  const s = el('select', { id });
  for (const o of options) s.append(el('option', { value: o }, o));
  if (value !== undefined) s.value = value;
  return s;
}

export function range(id: string, min: number, max: number, step: number, value: number): HTMLInputElement {
  return el('input', { id, type: 'range', min: String(min), max: String(max), step: String(step), value: String(value) });
}

export function checkbox(id: string, checked: boolean): HTMLInputElement {
  const c = el('input', { id, type: 'checkbox' });
  c.checked = checked;
  return c;
}

