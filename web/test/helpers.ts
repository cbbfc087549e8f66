// Shared by the unit tests: where the protocol vectors are, and Node codecs for tiles.
import { readFileSync, existsSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { PNG } from 'pngjs';
import jpeg from 'jpeg-js';
import { inflateWithStreams, type DecodedPixels, type TileCodecs } from '../src/protocol/tile';

const here = dirname(fileURLToPath(import.meta.url));
export const kRepoRoot = resolve(process.env.RAYSTREAM_ROOT ?? join(here, '..', '..'));
export const kProtoDir = join(kRepoRoot, 'proto');

export function protoPath(...parts: string[]): string {
  return join(kProtoDir, ...parts);
}

export function readJson<T>(path: string): T {
  return JSON.parse(readFileSync(path, 'utf8')) as T;
}

export function readBytes(path: string): Uint8Array {
  const b = readFileSync(path);
  return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
}

export { existsSync };

/** PNG via pngjs and JPEG via jpeg-js: pure JS decoders, no colour management. */
export const nodeCodecs: TileCodecs<DecodedPixels> = {
  async decodeImage(bytes, mime) {
    if (mime === 'image/png') {
      const png = PNG.sync.read(Buffer.from(bytes));
      return { width: png.width, height: png.height, data: new Uint8Array(png.data) };
    }
    const img = jpeg.decode(Buffer.from(bytes), { useTArray: true, formatAsRGBA: true });
    return { width: img.width, height: img.height, data: img.data };
  },
  inflate: inflateWithStreams,
};
