// End-to-end, pick and probe (issue 20): the value under the cursor and distances, answered by
// the server's reference renderer for the camera the page drew with. The surface: the
// rotation field's velocity[0] = -y at iso 0.05, the exact plane y = -0.05 (trilinear
// interpolation reproduces the linear field), seen from the +y side.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, missingPrerequisite, openClient, startBrowser, startServer, writeRotationPlaneScene } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 400;

describe('pick and probe in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenes;

  before(async () => {
    shots = artifactsDir();
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-pick-'));
    writeRotationPlaneScene(scenes, 'plane');
    server = await startServer({ scenes_dir: scenes });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=plane`);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  it('shows the object, the world position and the values under the cursor', async () => {
    const m = await page.evaluate(() => window.raystream.probeAt(200.5, 200.5));
    assert.equal(m.hit, true);
    assert.equal(m.kind, 'grid');
    assert.ok(Math.abs(m.world[1] + 0.05) < 1e-9, `on the plane y = -0.05: ${m.world}`);
    assert.ok(Math.abs(m.values['velocity[0]'] - 0.05) < 1e-9, `velocity[0] = ${m.values['velocity[0]']}`);
    assert.ok(Math.abs(m.values['velocity[1]'] - m.world[0]) < 1e-9, 'velocity[1] = x at the point');
    // The point projects back to the pixel asked about, at the depth the page drew there.
    const back = await page.evaluate((w) => ({ s: window.raystream.project(w), d: window.raystream.linearDepth(w) }), m.world);
    assert.ok(Math.abs(back.s[0] - 200.5) < 1e-6 && Math.abs(back.s[1] - 200.5) < 1e-6, `projects to ${back.s}`);
    assert.ok(Math.abs(back.d - m.depth) < 1e-9 * m.depth);
    const text = await page.evaluate(() => window.raystream.probeText());
    assert.match(text, /object 0 \(grid, iso\)/);
    assert.match(text, /velocity\[0\] = 0\.05/);
    assert.equal(await page.locator('#probe').isVisible(), true);
    // Off the plane: nothing.
    const none = await page.evaluate(() => window.raystream.probeAt(2, 2));
    assert.equal(none.hit, false);
    assert.equal(await page.evaluate(() => window.raystream.probeText()), 'nothing here');
  });

  it('the resting pointer asks by itself', async () => {
    const box = await page.locator('#view').boundingBox();
    await page.mouse.move(box.x + 180, box.y + 220);
    await page.waitForFunction(() => /velocity\[0\] = 0\.05/.test(window.raystream.probeText()) && !window.raystream.probeText().includes('nothing'), null, { timeout: 10000 });
  });

  it('measures the distance between two picked points', async () => {
    await page.evaluate(() => window.raystream.setMeasuring(true));
    await page.evaluate(() => window.raystream.measureAt(150.5, 180.5));
    await page.evaluate(() => window.raystream.measureAt(260.5, 230.5));
    const m = await page.evaluate(() => window.raystream.measure);
    assert.equal(m.points.length, 2);
    const [a, b] = m.points;
    assert.ok(Math.abs(a[1] + 0.05) < 1e-9 && Math.abs(b[1] + 0.05) < 1e-9, 'both on the plane');
    assert.ok(Math.abs(m.distance - Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2])) < 1e-12);
    const shown = /^distance ([0-9.]+)$/.exec(await page.textContent('#measure-text'));
    assert.ok(shown && Math.abs(Number(shown[1]) - m.distance) < 1e-3 * m.distance, `the panel shows ${shown?.[0]} for ${m.distance}`);
    await page.waitForTimeout(300);
    await page.screenshot({ path: join(shots, 'pick-measure.png') });
    // The line is drawn between them, over the plane: the midpoint's pixel (or one beside it) is yellow.
    const mid = await page.evaluate(([a, b]) => {
      const rs = window.raystream;
      const w = [0, 1, 2].map((c) => (a[c] + b[c]) / 2);
      const s = rs.project(w);
      const pts = [];
      for (let dy = -1; dy <= 1; ++dy) for (let dx = -1; dx <= 1; ++dx) pts.push([Math.floor(s[0]) + dx, Math.floor(s[1]) + dy]);
      return rs.probeMany(pts).map((q) => q.final);
    }, [a, b]);
    assert.ok(mid.some((c) => c[0] > 240 && c[1] > 200 && c[1] < 235 && c[2] < 80), `the measurement line at its midpoint: ${JSON.stringify(mid)}`);
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });
});
