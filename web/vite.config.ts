import { readFileSync } from 'node:fs';
import { defineConfig } from 'vitest/config';
import { thirdPartyNotices } from './build/notices_plugin';

// One version for server and client: version.json at the repository root.
const version = JSON.parse(readFileSync(new URL('../version.json', import.meta.url), 'utf8')) as {
  version: string;
  protocol: number;
};

// Relative asset URLs: the server serves web/dist at "/", but a reverse proxy may mount it
// under a prefix, and relative URLs work in both.
export default defineConfig({
  base: './',
  // dist/THIRD_PARTY_NOTICES.txt: the npm packages in the bundles and their license texts.
  plugins: [thirdPartyNotices()],
  define: {
    __RAYSTREAM_VERSION__: JSON.stringify(version.version),
    __RAYSTREAM_PROTOCOL__: JSON.stringify(version.protocol),
  },
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    sourcemap: true,
  },
  // The tile decode worker is an ES module (new Worker(url, { type: 'module' })).
  worker: { format: 'es', plugins: () => [thirdPartyNotices('worker')] },
  test: {
    include: ['test/**/*.test.ts'],
    environment: 'node',
  },
});
