// What the controls offer per object: render modes per data kind (against the schemas'
// mode enum), the semi-transparent modes (implicit merge) against the server's, label
// toggles only for label data, and the volume transfer function the editor sends.
import { describe, expect, it } from 'vitest';
import Ajv2020 from 'ajv/dist/2020';
import { readdirSync } from 'node:fs';
import {
  checkClientMessage, kIsoModes, kModesByKind, kRenderModes, kSemiTransparentModes, labelKind, modesFor, setParamsMsg, valueColoring,
  type OpenedObject, type SummaryMsg,
} from '../src/protocol/messages';
import { defaultOpacity, normalizeOpacity, opacityAt, transferFunctionPoints } from '../src/render/transfer_function';
import { mapColor } from '../src/render/colormaps';
import { protoPath, readJson } from './helpers';

interface Schema { $defs: { object: { properties: { mode: { $ref: string } } }; render_mode: { enum: string[] } } }

function clientValidator() {
  const ajv = new Ajv2020({ strict: false, allErrors: true });
  for (const f of readdirSync(protoPath()).filter((n) => n.endsWith('.schema.json'))) ajv.addSchema(readJson<object>(protoPath(f)), f);
  return ajv.getSchema('client_messages.schema.json')!;
}

describe('render modes', () => {
  const schema = readJson<Schema>(protoPath('scene.schema.json'));
  const schemaModes = schema.$defs.render_mode.enum;
  it('the object key mode refers to the generated enum', () => {
    expect(schema.$defs.object.properties.mode.$ref).toBe('#/$defs/render_mode');
  });

  it('the client knows exactly the modes of scene.schema.json', () => {
    expect([...kRenderModes].sort()).toEqual([...schemaModes].sort());
  });

  it('grids get iso, semi-iso, MIP, volume, x-ray, average and slice; tet meshes also opaque', () => {
    expect(modesFor('grid')).toEqual(['iso', 'semi-iso-above', 'semi-iso-below', 'mip', 'volume', 'xray', 'average', 'slice']);
    expect([...modesFor('tetmesh')].sort()).toEqual(schemaModes.filter((m) => m !== 'average' && m !== 'casting').sort());
    expect(modesFor('grid')).not.toContain('opaque');
    expect(modesFor(undefined)).toEqual(kRenderModes);
    expect(modesFor('surface')).toEqual(['opaque', 'casting']);
  });

  it('every mode offered validates in set_params (schema and client check)', () => {
    const validate = clientValidator();
    for (const kind of ['grid', 'tetmesh'] as const) {
      for (const mode of kModesByKind[kind]) {
        const m = setParamsMsg({ mode });
        expect(checkClientMessage(m)).toBeNull();
        expect(validate(m), JSON.stringify(validate.errors)).toBe(true);
      }
    }
  });

  it('semi-transparent modes are those the server traces to a bound (MIP, volume, x-ray, average)', () => {
    expect([...kSemiTransparentModes].sort()).toEqual(['average', 'casting', 'mip', 'volume', 'xray']);
    // Iso and semi-iso are opaque surfaces: merged by depth, no bound needed.
    for (const m of kIsoModes) expect(kSemiTransparentModes).not.toContain(m);
  });
});

describe('colour bar', () => {
  it('shows the map where values are coloured, grey levels for MIP and x-ray, nothing for material surfaces', () => {
    expect(valueColoring('mip', 'grid')).toBe('grey');
    expect(valueColoring('xray', 'tetmesh')).toBe('grey');
    expect(valueColoring('opaque', 'tetmesh')).toBe('colormap');
    expect(valueColoring('volume', 'tetmesh')).toBe('colormap');
    expect(valueColoring('iso', 'grid')).toBe('none');
    // Triangle surfaces: coloured by their point field, else in the material colour.
    expect(valueColoring('opaque', 'surface', undefined, true)).toBe('colormap');
    expect(valueColoring('opaque', 'surface', undefined, false)).toBe('none');
    expect(valueColoring('semi-iso-above', 'grid')).toBe('none');
    expect(valueColoring('iso', 'tetmesh')).toBe('none');
    expect(valueColoring('iso', 'tetmesh', 'wave')).toBe('colormap');
  });
});

describe('label toggles', () => {
  const grid: OpenedObject = { data: 'ch2better.nii.gz', mode: 'iso', kind: 'grid', type: 'uint8', range: [0, 130], accel: 'minmax-opt' };
  const summary = (labels?: number[]): SummaryMsg => ({
    type: 'summary', object: 0, kind: 'grid', scalar_type: 'uint8', range: [0, 130],
    histogram: { lo: 0, hi: 130, counts: new Array(256).fill(0) }, labels,
  });
  const brainValues = [0, ...Array.from({ length: 80 }, (_, i) => 51 + i)];

  it('an intensity volume with few integer values (the MRI brain) is not label data: collapsed', () => {
    expect(labelKind(grid, summary(brainValues), {})).toBe('maybe');
  });

  it('a scene with labels is label data (opened reports the bitmask tree, or the labels)', () => {
    expect(labelKind({ ...grid, accel: 'bitmask' }, summary([0, 1, 2]), {})).toBe('labels');
    expect(labelKind({ ...grid, labels: [1] }, summary([0, 1, 2]), {})).toBe('labels');
    expect(labelKind(grid, summary([0, 1, 2]), { labels: [2] })).toBe('labels');
  });

  it('float fields and unknown summaries have none; tet meshes have regions', () => {
    expect(labelKind(grid, summary(undefined), {})).toBe('none');
    expect(labelKind(grid, null, {})).toBe('none');
    expect(labelKind(undefined, summary([1]), {})).toBe('none');
    expect(labelKind({ data: 'gen:tetcube:4', mode: 'opaque', kind: 'tetmesh', tets: 1280 }, null, {})).toBe('regions');
  });
});

describe('volume transfer function', () => {
  it('starts from the server default, opacity 0.5 x^2', () => {
    const p = defaultOpacity();
    for (const x of [0, 0.25, 0.5, 0.75, 1]) expect(opacityAt(p, x)).toBeCloseTo(0.5 * x * x, 12);
  });

  it('normalizes: sorted, clamped, with end points at 0 and 1', () => {
    const p = normalizeOpacity([{ x: 0.7, a: 2 }, { x: 0.2, a: 0.1 }, { x: -1, a: 0.3 }]);
    expect(p.map((q) => q.x)).toEqual([0, 0.2, 0.7, 1]);
    expect(p.map((q) => q.a)).toEqual([0.3, 0.1, 1, 1]);
  });

  it('interpolates linearly between points and holds beyond the ends', () => {
    const p = [{ x: 0.2, a: 0.2 }, { x: 0.6, a: 1 }];
    expect(opacityAt(p, 0)).toBe(0.2);
    expect(opacityAt(p, 0.4)).toBeCloseTo(0.6, 12);
    expect(opacityAt(p, 1)).toBe(1);
  });

  it('sends the opacity points and colour-map samples, x non-decreasing, valid for the schema', () => {
    const opacity = [{ x: 0, a: 0 }, { x: 0.3, a: 0.05 }, { x: 0.55, a: 0.8 }, { x: 1, a: 0.2 }];
    const points = transferFunctionPoints('viridis', opacity);
    expect(points.length).toBeGreaterThanOrEqual(17);
    expect(points.length).toBeLessThanOrEqual(256);
    for (let i = 1; i < points.length; ++i) expect(points[i][0]).toBeGreaterThanOrEqual(points[i - 1][0]);
    for (const [x, r, g, b, a] of points) {
      for (const v of [x, r, g, b, a]) { expect(v).toBeGreaterThanOrEqual(0); expect(v).toBeLessThanOrEqual(1); }
      const c = mapColor('viridis', x);
      expect(r).toBeCloseTo(c[0], 5); expect(g).toBeCloseTo(c[1], 5); expect(b).toBeCloseTo(c[2], 5);
      expect(a).toBeCloseTo(opacityAt(opacity, x), 5);
    }
    for (const o of opacity) expect(points.some((p) => Math.abs(p[0] - o.x) < 1e-9 && Math.abs(p[4] - o.a) < 1e-6)).toBe(true);
    const m = setParamsMsg({ mode: 'volume', transfer_function: { points } });
    expect(checkClientMessage(m)).toBeNull();
    const validate = clientValidator();
    expect(validate(m), JSON.stringify(validate.errors)).toBe(true);
  });

  it('the client check refuses what the schema refuses, naming the field', () => {
    expect(checkClientMessage(setParamsMsg({ transfer_function: { points: [[0, 0, 0, 0, 2], [1, 1, 1, 1, 1]] } }))?.field).toBe('transfer_function');
    expect(checkClientMessage(setParamsMsg({ transfer_function: { points: [[0, 0, 0, 0, 0]] } }))?.message).toMatch(/2\.\.256/);
    expect(checkClientMessage(setParamsMsg({ iso_lines: 2000 }))?.field).toBe('iso_lines');
    expect(checkClientMessage(setParamsMsg({ mesh_edges: true, mesh_clip: false, iso_lines: 10, early_termination: true }))).toBeNull();
  });
});
