import { defineConfig } from 'vitest/config';

// Relative asset URLs: the server serves web/dist at "/", but a reverse proxy may mount it
// under a prefix, and relative URLs work in both.
export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    sourcemap: true,
  },
  // The tile decode worker is an ES module (new Worker(url, { type: 'module' })).
  worker: { format: 'es' },
  test: {
    include: ['test/**/*.test.ts'],
    environment: 'node',
  },
});
