// End-to-end, pictures and movies from the page (issue 20): a PNG of the merged view at the
// view's size and at twice it (the server renders the larger frame; scaled down it is the same
// picture), and a WebM orbit recorded in the page that the browser plays back: its header, its
// length (frames / fps) and its first frame against the picture captured for it.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { artifactsDir, makeScenesDir, missingPrerequisite, openClient, startBrowser, startServer } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const W = 320, H = 240;

describe('pictures and movies from the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots;

  before(async () => {
    shots = artifactsDir();
    server = await startServer({ scenes_dir: makeScenesDir() });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${W}x${H}&scene=default`);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  it('saves the merged view as PNG, also at twice the size', async () => {
    const one = await page.evaluate(() => window.raystream.savePicture(1));
    assert.deepEqual([one.width, one.height], [W, H]);
    assert.equal(one.png, '137,80,78,71,13,10,26,10');  // the PNG signature
    const a = Buffer.from(one.rgba, 'base64');
    const bg = await page.evaluate(() => window.raystream.state.background.map((v) => Math.round(v * 255)));
    let lit = 0;
    for (let i = 0; i < a.length; i += 4) lit += Math.abs(a[i] - bg[0]) + Math.abs(a[i + 1] - bg[1]) + Math.abs(a[i + 2] - bg[2]) > 30 ? 1 : 0;
    assert.ok(lit > 0.15 * W * H, `the picture shows the data (${lit} pixels off the background)`);
    const two = await page.evaluate(() => window.raystream.savePicture(2));
    assert.deepEqual([two.width, two.height], [2 * W, 2 * H]);
    const b = Buffer.from(two.rgba, 'base64');
    // 2 x 2 means of the large picture against the view's picture.
    let diff = 0;
    for (let y = 0; y < H; y++) {
      for (let x = 0; x < W; x++) {
        for (let c = 0; c < 3; c++) {
          let s = 0;
          for (const [dx, dy] of [[0, 0], [1, 0], [0, 1], [1, 1]]) s += b[((2 * y + dy) * 2 * W + 2 * x + dx) * 4 + c];
          diff += Math.abs(s / 4 - a[(y * W + x) * 4 + c]);
        }
      }
    }
    diff /= W * H * 3;
    assert.ok(diff < 8, `the 2x picture scaled down differs from the 1x one by ${diff.toFixed(2)} on average`);
    // The view is back at its own size.
    await page.waitForFunction(([w, h]) => window.raystream.lastFrame?.width === w && window.raystream.lastFrame?.height === h && window.raystream.lastFrame?.quality === 'full', [W, H], { timeout: 30000 });
    assert.deepEqual(await page.evaluate(() => window.raystream.app.fixedSize), [W, H]);
    writeFileSync(join(shots, 'capture-2x.png'), Buffer.from(await page.evaluate(async () => {
      const r = await window.raystream.app.capturePicture();
      return r.toDataURL('image/png').split(',')[1];
    }), 'base64'));
  });

  it('records an orbit as a WebM movie the browser plays back', async () => {
    const before = await page.evaluate(() => window.raystream.app.orbitState());
    const m = await page.evaluate(() => window.raystream.recordOrbit(8, 8));
    assert.deepEqual(m.head, [0x1a, 0x45, 0xdf, 0xa3], 'a WebM (EBML) file');
    assert.match(m.mimeType, /webm/);
    assert.deepEqual([m.width, m.height], [W, H]);
    assert.ok(m.duration > 0.6 && m.duration < 1.8, `8 frames at 8 fps play for ${m.duration} s`);
    assert.ok(m.litFraction > 0.15, `the first frame shows the data (${m.litFraction})`);
    assert.ok(m.meanAbsDiff < 12, `the movie's first frame differs from the captured picture by ${m.meanAbsDiff.toFixed(2)} (lossy VP8/VP9)`);
    const after = await page.evaluate(() => window.raystream.app.orbitState());
    for (let i = 0; i < 3; i++) assert.ok(Math.abs(after.dir[i] - before.dir[i]) < 1e-9, 'the camera is back where it was');
    await page.screenshot({ path: join(shots, 'capture-after-movie.png') });
  });
});
