// End-to-end, the casting demo (issue 18, thesis ch. 5): the shipped scene
// configs/scenes/casting.json (gmsh mold and synthetic filling simulation, made by setup.sh)
// in headless Chromium against a real `raystream serve`. It opens, shows the metal through
// the semi-transparent mold, toggles value regions from the colour bar's toggles, changes
// the mold's opacity, slices by the clip box and by the near plane, and plays the time steps.
// Rates during playback are printed (speed lives in benchmarks, not in assertions).
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { artifactsDir, median, missingPrerequisite, openClient, repoRoot, setSlider, startBrowser, startServer } from './lib.mjs';

const kSize = 512;
const castingData = join(repoRoot, 'configs', 'scenes', 'casting', 'sim.raw.json');
const missing = missingPrerequisite() ?? (existsSync(castingData) ? null : `${castingData} (run setup.sh: tests/data/make_casting.py)`);
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);

/** The next full-quality lossless frame after `after` (frame counter), and its summary. */
async function nextFullFrame(page, after) {
  await page.waitForFunction((f) => { const s = window.raystream.lastFrame; return s && s.frame > f && s.quality === 'full' && !s.jpeg; },
    after, { timeout: 60000 });
  return page.evaluate(() => ({ frame: window.raystream.lastFrame, summary: window.raystream.serverFrameSummary() }));
}

const frameNumber = (page) => page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);

/**
 * Waits until the server confirmed params (pred over state.params), lets frames rendered
 * before them drain, then asks for a new frame: what it shows is rendered with them.
 */
async function changeAndWait(page, act, pred) {
  await act();
  await page.waitForFunction(pred, null, { timeout: 60000 });
  await page.waitForTimeout(300);
  const before = await frameNumber(page);
  await page.evaluate(() => window.raystream.requestFrame(true));
  return nextFullFrame(page, before);
}

describe('the casting demo in the browser', { skip: missing ?? false }, () => {
  let server, browser, page, shots, first;

  before(async () => {
    shots = artifactsDir();
    console.log(`# screenshots in ${shots}`);
    server = await startServer();
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=casting`);
    // Lossless tiles: the tests count opaque pixels (alpha 255: metal, or the mold it maps onto).
    const f = await frameNumber(page);
    await page.evaluate(() => window.raystream.setStream({ color: 'png' }));
    await page.evaluate(() => window.raystream.requestFrame(true));
    first = await nextFullFrame(page, f);
  });

  after(async () => {
    if (browser && process.env.RAYSTREAM_E2E_LOGS) console.log(browser.logs.join('\n'));
    await browser?.close();
    await server?.stop();
  });

  it('opens the casting scene: a surface in mode casting, its controls, the metal through the mold', async () => {
    const st = await page.evaluate(() => window.raystream.state);
    assert.equal(st.objects[0].kind, 'surface');
    assert.equal(st.objects[0].mode, 'casting');
    assert.equal(st.objects[0].casting.bins, 32);
    assert.match(await page.textContent('#status'), /surface, \d+ triangles/);
    assert.deepEqual(await page.locator('#mode option').evaluateAll((os) => os.map((o) => o.value)), ['opaque', 'casting']);
    assert.equal(await page.locator('#casting-options').isVisible(), true);
    assert.equal(await page.locator('#time-options').isVisible(), true);
    assert.equal(await page.locator('#mold-opacity').inputValue(), '0.25');
    // The scene's colour map, window and time step are what the page shows.
    assert.equal(await page.locator('#colormap').inputValue(), 'coolwarm');
    assert.deepEqual(st.params.window, [1000, 1420]);
    assert.equal(await page.locator('#time').inputValue(), '16');
    const pressed = await page.locator('.region-toggle').evaluateAll((bs) => bs.map((b) => b.getAttribute('aria-pressed')));
    assert.equal(pressed.length, 32);
    assert.ok(pressed.every((p) => p === 'true'));
    // The toggles carry the colour bar's colours: the first and last differ (coolwarm).
    const colours = await page.locator('.region-toggle').evaluateAll((bs) => [bs[0].style.background, bs[31].style.background]);
    assert.notEqual(colours[0], colours[1]);
    const s = first.summary;
    assert.ok(s.hits > 0.1 * kSize * kSize, `the mold covers ${s.hits} pixels`);
    assert.ok(s.opaque > 0.02 * kSize * kSize, `metal (opaque) at ${s.opaque} pixels`);
    assert.ok(s.opaque < s.hits, 'the mold without metal behind it is semi-transparent');
    await page.screenshot({ path: join(shots, 'casting.png') });
    assert.deepEqual(st.errors, []);
  });

  it('value regions: none hides the metal, the upper half shows part of it, all brings it back', async () => {
    const all = first.summary.opaque;
    const none = await changeAndWait(page, () => page.locator('#regions-none').click(),
      () => { const v = window.raystream.state.params.value_regions; return Array.isArray(v) && v.length === 0; });
    assert.ok(none.summary.opaque < 0.1 * all, `opaque pixels with no region: ${none.summary.opaque} (all: ${all})`);
    assert.ok(none.summary.hits > 0.5 * first.summary.hits, 'the mold stays');
    await page.screenshot({ path: join(shots, 'casting-regions-none.png') });
    // Bins 16..31 (the hotter half of the window) one click each, the last click decides.
    for (let b = 16; b < 32; ++b) await page.locator(`.region-toggle[data-bin="${b}"]`).click();
    const hot = await changeAndWait(page, async () => {},
      () => { const v = window.raystream.state.params.value_regions; return Array.isArray(v) && v.length === 16 && v[0] === 16; });
    assert.ok(hot.summary.opaque > none.summary.opaque && hot.summary.opaque < all,
      `hot half: ${hot.summary.opaque} opaque pixels (none ${none.summary.opaque}, all ${all})`);
    assert.equal(await page.locator('.region-toggle[data-bin="3"]').getAttribute('aria-pressed'), 'false');
    await page.screenshot({ path: join(shots, 'casting-regions-hot.png') });
    const back = await changeAndWait(page, () => page.locator('#regions-all').click(),
      () => window.raystream.state.params.value_regions === null);
    assert.equal(back.summary.opaque, all, 'all regions: the first picture again');
  });

  it('the mold opacity slider: at 0 only the metal is drawn', async () => {
    const zero = await changeAndWait(page, () => setSlider(page, '#mold-opacity', 0),
      () => window.raystream.state.params.mold_opacity === 0);
    assert.ok(zero.summary.hits < first.summary.hits, `hits ${zero.summary.hits} < ${first.summary.hits}`);
    assert.ok(zero.summary.hits >= first.summary.opaque * 0.9, 'the metal stays');
    await changeAndWait(page, () => setSlider(page, '#mold-opacity', 0.25),
      () => window.raystream.state.params.mold_opacity === 0.25);
  });

  it('slices: the clip box cuts mold and metal at a plane; the near plane cuts along the view', async () => {
    const b = await page.evaluate(() => window.raystream.state.bounds);
    await page.locator('#clip-enabled').check();
    const cut = await changeAndWait(page, () => setSlider(page, '#clip-x-max', 0.5),
      () => { const c = window.raystream.state.params.clip_box; return c && c.max[0] < 0.75 * window.raystream.state.bounds.max[0] + 0.25 * window.raystream.state.bounds.min[0]; });
    assert.ok(cut.summary.hits < first.summary.hits, 'half the mold is gone');
    assert.ok(cut.summary.opaque > 0, 'the metal shows at the cut');
    // No server pixel lies outside the screen box of the kept half.
    const outside = await page.evaluate(({ b }) => {
      const rs = window.raystream;
      const xMax = rs.state.params.clip_box.max[0];
      let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
      for (let i = 0; i < 8; ++i) {
        const p = rs.project([i & 1 ? xMax : b.min[0], i & 2 ? b.max[1] : b.min[1], i & 4 ? b.max[2] : b.min[2]]);
        x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]);
      }
      const pts = [];
      for (let y = 2; y < 512; y += 6) for (let x = 2; x < 512; x += 6) if (x < x0 - 3 || x > x1 + 3 || y < y0 - 3 || y > y1 + 3) pts.push([x, y]);
      return rs.probeMany(pts).filter((r) => r.server && Number.isFinite(r.server.depth)).length;
    }, { b });
    assert.equal(outside, 0, 'server pixels outside the kept half');
    await page.screenshot({ path: join(shots, 'casting-clip.png') });
    const uncut = await changeAndWait(page, () => page.locator('#clip-enabled').uncheck(),
      () => window.raystream.state.params.clip_box === null);
    assert.equal(uncut.summary.hits, first.summary.hits);
    // The near plane through the middle of the bounds: every server pixel lies behind it,
    // and the metal shows where the plane cuts it.
    await setSlider(page, '#near-cut', 0.5);
    await page.waitForTimeout(300);
    const before = await frameNumber(page);
    await page.evaluate(() => window.raystream.requestFrame(true));
    const near = await page.waitForFunction((f) => {
      const s = window.raystream.lastFrame;
      if (!s || s.frame <= f || s.quality !== 'full' || s.jpeg) return null;
      const p = s.projection;
      const n = p[14] / (p[10] - 1); // perspective near from the projection (math/depth.ts)
      return n > 0 ? { near: n, summary: window.raystream.serverFrameSummary() } : null;
    }, before, { timeout: 60000 }).then((h) => h.jsonValue());
    const firstNear = first.frame.projection[14] / (first.frame.projection[10] - 1);
    assert.ok(near.near > firstNear * 1.2, `near ${near.near} (was ${firstNear})`);
    assert.ok(near.summary.minDepth >= near.near * (1 - 1e-3), `a pixel at depth ${near.summary.minDepth} before the near plane ${near.near}`);
    assert.ok(near.summary.opaque > 0, 'metal at the near cut');
    await page.screenshot({ path: join(shots, 'casting-near.png') });
    await setSlider(page, '#near-cut', 0);
    await nextFullFrame(page, await frameNumber(page) - 1);
  });

  it('plays the filling: frames keyed by step, each step another picture; steps per second printed', async () => {
    const errors0 = (await page.evaluate(() => window.raystream.state.errors)).length;
    await page.locator('#play-rate').fill('30');
    await page.locator('#play').click();
    await page.waitForFunction(() => window.raystream.app.playing, null, { timeout: 60000 });
    const seen = new Map();
    const times = [];
    for (let i = 0; i < 400 && seen.size < 8; ++i) {
      const f = await page.evaluate(() => window.raystream.lastFrame);
      if (f && !seen.has(f.time[0])) {
        seen.set(f.time[0], (await page.evaluate(() => window.raystream.serverFrameSummary())).opaque);
        times.push({ step: f.time[0], ms: Date.now(), render: f.render_ms });
      }
      await page.waitForTimeout(25);
    }
    await page.locator('#play').click();
    await page.waitForFunction(() => !window.raystream.app.playing, null, { timeout: 60000 });
    assert.ok(seen.size >= 8, `steps shown: ${[...seen.keys()]}`);
    assert.ok(new Set(seen.values()).size >= 3, `the metal changes between steps: ${[...seen.values()]}`);
    const gaps = times.slice(1).map((t, i) => t.ms - times[i].ms);
    const render = times.map((t) => t.render).filter((v) => v !== undefined);
    console.log(`# casting playback: ${seen.size} steps, median ${median(gaps)} ms between new steps on screen, server render median ${median(render)} ms`);
    await page.screenshot({ path: join(shots, 'casting-play.png') });
    assert.deepEqual((await page.evaluate(() => window.raystream.state.errors)).slice(errors0), []);
  });
});
