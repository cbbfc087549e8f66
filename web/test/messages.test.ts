// proto/vectors/messages/client.json: the client's own checks agree with the server's
// answers (code and field) for every vector, and what the client builds validates
// against client_messages.schema.json.
import { describe, expect, it } from 'vitest';
import Ajv2020 from 'ajv/dist/2020';
import { readdirSync } from 'node:fs';
import {
  checkClientMessage, describeError, helloMsg, setCameraMsg, setParamsMsg, parseServerMessage,
} from '../src/protocol/messages';
import { protoPath, readJson } from './helpers';

interface MessageVector { message: Record<string, unknown>; valid: boolean | 'schema-only'; answer?: string; code?: string; field?: string }
const vectors = readJson<MessageVector[]>(protoPath('vectors', 'messages', 'client.json'));

function schemaValidator(name = 'client_messages.schema.json') {
  const ajv = new Ajv2020({ strict: false, allErrors: true });
  for (const f of readdirSync(protoPath()).filter((n) => n.endsWith('.schema.json'))) {
    ajv.addSchema(readJson<object>(protoPath(f)), f);
  }
  return ajv.getSchema(name)!;
}

// proto/vectors/messages/server.json, also read by tests/proto/test_vectors.py.
describe('server message vectors', () => {
  const serverVectors = readJson<{ note: string; message: Record<string, unknown>; valid: boolean }[]>(
    protoPath('vectors', 'messages', 'server.json'));
  const validate = schemaValidator('server_messages.schema.json');
  it('has vectors', () => expect(serverVectors.length).toBeGreaterThanOrEqual(6));
  for (const v of serverVectors) {
    it(v.note, () => {
      expect(validate(v.message), JSON.stringify(validate.errors)).toBe(v.valid);
      if (v.valid) {
        const m = parseServerMessage(JSON.stringify(v.message));
        expect(m.type).toBe(v.message.type);
        if (m.type === 'progress') {
          expect(m.fraction).toBe(v.message.fraction);
          expect(m.eta_ms).toBe(v.message.eta_ms);
          expect(m.trees_mapped).toBe(v.message.trees_mapped);
        }
        if (m.type === 'frame') {
          // Out-of-core volumes: what the frame lacked (the page shows "refining" while > 0).
          expect(m.bricks?.missing).toBe((v.message.bricks as { missing: number }).missing);
          expect(m.bricks?.cache_budget).toBe((v.message.bricks as { cache_budget: number }).cache_budget);
        }
      }
    });
  }
});

describe('client message vectors', () => {
  it('has vectors', () => expect(vectors.length).toBeGreaterThan(10));

  for (const v of vectors) {
    const label = `${JSON.stringify(v.message).slice(0, 80)} -> ${v.valid === true ? v.answer : v.code}`;
    it(label, () => {
      const err = checkClientMessage(v.message);
      if (v.valid === false) {
        expect(err, 'the client must refuse it as the server does').not.toBeNull();
        expect(err!.code).toBe(v.code);
        if (v.field) expect(err!.field).toBe(v.field);
      } else {
        // valid, or refused by the server only on meaning ("schema-only")
        expect(err).toBeNull();
      }
    });
  }
});

describe('messages the client builds', () => {
  const validate = schemaValidator();
  const p = [1.81, 0, 0, 0, 0, 2.414, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.202, 0];
  const built = [
    helloMsg(),
    setCameraMsg(4294967295, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1], p, [512, 512]),
    setParamsMsg({ iso: 40, window: [10, 90], clip_box: { min: [0, 0, 0], max: [1, 1, 1] }, colormap: 'viridis', shadows: true }),
    setParamsMsg({ window: null, clip_box: null, mip_threshold: null, mode: 'mip', mip_levels: 32, labels: [1, 2] }),
    { type: 'set_stream', color: 'jpeg', jpeg_quality: 70, depth: 'u24', depth_compression: 'zstd', progressive: false },
    { type: 'request_frame', all: true },
    { type: 'set_stream', target_fps: 30, max_error: 0.05 },
    { type: 'set_stream', target_fps: 0, max_error: 0 },
  ];
  for (const m of built) {
    it(`${m.type} validates against the schema and the client check`, () => {
      expect(checkClientMessage(m)).toBeNull();
      const ok = validate(m);
      expect(ok, JSON.stringify(validate.errors)).toBe(true);
    });
  }

  it('checks name the bad field and the allowed values', () => {
    const e = checkClientMessage(setParamsMsg({ mode: 'hologram' as never }));
    expect(e).toMatchObject({ code: 'invalid_field', field: 'mode' });
    expect(e!.message).toMatch(/"mip"/);
    expect(checkClientMessage({ type: 'set_camera', seq: -1, modelview: [], projection: [], viewport: [1, 1] })?.field).toBe('seq');
    expect(checkClientMessage({ type: 'get_summary', preview: 129 })?.field).toBe('preview');
    expect(checkClientMessage({ type: 'get_summary', object: 0, preview: 64 })).toBeNull();
    expect(checkClientMessage({ type: 'set_stream', target_fps: 1001 })).toMatchObject({ code: 'invalid_field', field: 'target_fps' });
    expect(checkClientMessage({ type: 'set_stream', max_error: 1.5 })).toMatchObject({ code: 'invalid_field', field: 'max_error' });
  });
});

describe('server messages', () => {
  it('errors read as sentences naming the request and field', () => {
    const text = describeError({ type: 'error', code: 'invalid_field', message: 'iso: 1e9 is outside the range [0, 255]', field: 'iso', request: 'set_params' });
    expect(text).toBe('A request field was invalid (in set_params, field "iso"): iso: 1e9 is outside the range [0, 255]');
    expect(describeError({ type: 'error', code: 'weird', message: 'x' })).toBe('Weird: x');
  });
  it('parses and refuses messages without a type', () => {
    expect(parseServerMessage('{"type":"pong","t":1}')).toEqual({ type: 'pong', t: 1 });
    expect(() => parseServerMessage('[1]')).toThrow(/type/);
  });
});
