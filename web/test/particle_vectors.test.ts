// Every particles vector of proto/vectors/particles (written by the server's encoder,
// server/tests/tools/make_proto_vectors.cpp) decodes to its positions and values, exactly.
import { describe, expect, it } from 'vitest';
import { decodeParticles, particlePosition, particleValue } from '../src/protocol/particles';
import { protoPath, readBytes, readJson } from './helpers';

interface ParticleVector {
  name: string; file: string; set: number; step: number; count: number; total: number; time: number;
  encoding: 'uint16' | 'float32'; has_positions: boolean;
  positions: (number | null)[][] | null; values: (number | null)[] | null;
}

describe('vectors of proto/vectors/particles', () => {
  const dir = (...p: string[]) => protoPath('vectors', 'particles', ...p);
  const vectors = readJson<ParticleVector[]>(dir('index.json'));
  it('has the four encodings', () => expect(vectors.map((v) => v.name).sort()).toEqual(['float32_values', 'uint16_first3', 'uint16_values', 'uint16_values_only']));
  for (const v of vectors) {
    it(`${v.name}: decodes to its positions and values`, () => {
      const s = decodeParticles(readBytes(dir(v.file)).slice().buffer);
      expect([s.set, s.step, s.count, s.total, s.quantized, s.hasPositions]).toEqual([v.set, v.step, v.count, v.total, v.encoding === 'uint16', v.has_positions]);
      expect(s.time).toBeCloseTo(v.time, 6);
      for (let i = 0; i < s.count; ++i) {
        if (v.positions) {
          const got = particlePosition(s, i), want = v.positions[i];
          for (let a = 0; a < 3; ++a) {
            if (want[a] === null) expect(got[a]).toBeNaN();
            else expect(got[a]).toBe(want[a]);
          }
        }
        if (v.values) {
          const want = v.values[i];
          if (want === null) expect(particleValue(s, i)).toBeNaN();
          else expect(particleValue(s, i)).toBe(want);
        } else {
          expect(s.values).toBeNull();
        }
      }
    });
  }
});
