// Every slice vector of proto/vectors/slices (written by the server's encoder,
// server/tests/tools/make_proto_vectors.cpp) decodes to its colours and values, exactly.
import { describe, expect, it } from 'vitest';
import { decodeSlice } from '../src/protocol/slice';
import { protoPath, readBytes, readJson } from './helpers';

interface SliceVector {
  name: string; file: string; width: number; height: number; object: number; has_values: boolean;
  rgba: number[]; values: (number | null)[] | null;
}

describe('vectors of proto/vectors/slices', () => {
  const dir = (...p: string[]) => protoPath('vectors', 'slices', ...p);
  const vectors = readJson<SliceVector[]>(dir('index.json'));
  it('has an image with values and one without', () => expect(vectors.map((v) => v.has_values).sort()).toEqual([false, true]));
  for (const v of vectors) {
    it(`${v.name}: decodes to its colours and values`, () => {
      const s = decodeSlice(readBytes(dir(v.file)).slice().buffer);
      expect([s.width, s.height, s.object]).toEqual([v.width, v.height, v.object]);
      expect(Array.from(s.rgba)).toEqual(v.rgba);
      if (!v.values) {
        expect(s.values).toBeNull();
        return;
      }
      v.values.forEach((want, i) => {
        if (want === null) expect(s.values![i]).toBeNaN();
        else expect(s.values![i]).toBe(Math.fround(want));
      });
    });
  }
});
