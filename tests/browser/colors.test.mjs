// End-to-end, colour maps and label tables (issue 20): the page offers the server's colour maps
// (built in and mricron's .lut tables through colormaps_dir) and draws its colour bar with the
// server's samples, so a pixel the server coloured equals the page's colour of its value; the
// AAL atlas (mricron-data) shows its labels in the colours of aal.nii.lut and names them from
// aal.nii.txt in picks, the 2D views and the label toggles.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, dataRoot, missingPrerequisite, openClient, setSlider, startBrowser, startServer } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 360;
const kLuts = '/usr/share/mricron/lut';

describe('colour maps and label tables in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenes;
  const lut = readFileSync(join(dataRoot, 'aal.nii.lut'));
  const names = Object.fromEntries(readFileSync(join(dataRoot, 'aal.nii.txt'), 'utf8').split(/\r?\n/).filter((l) => l.trim())
    .map((l) => l.trim().split(/\s+/)).map(([i, n]) => [Number(i), n]));

  before(async () => {
    shots = artifactsDir();
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-colors-'));
    writeFileSync(join(scenes, 'atlas.json'), JSON.stringify({
      objects: [{ data: 'aal.nii.gz', mode: 'slice', labels: Array.from({ length: 116 }, (_, i) => i + 1) }],
      camera: { view_direction: [0, 0, 1], up: [0, 1, 0], fov_y_deg: 40, distance: 1.2 },
    }));
    writeFileSync(join(scenes, 'mri.json'), JSON.stringify({
      objects: [{ data: 'ch2better.nii.gz', mode: 'slice', colormap: 'grayscale', window: [0, 100] }],
      camera: { view_direction: [0, 0, 1], up: [0, 1, 0], fov_y_deg: 40, distance: 1.2 },
    }));
    server = await startServer({ scenes_dir: scenes, colormaps_dir: kLuts });
    browser = await startBrowser({ width: 1000, height: 720 });
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=atlas`);
    await page.evaluate(() => window.raystream.setStream({ color: 'png' }));
    await page.waitForFunction(() => window.raystream.state.stream?.color === 'png', null, { timeout: 20000 });
    // A new picture in PNG (exact colours): the same parameters again render it.
    await page.evaluate(() => window.raystream.app.setParams({ mode: 'slice' }));
    await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full' && window.raystream.lastFrame.jpeg === false, null, { timeout: 20000 });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  it('draws the atlas labels in the colours of its table and names them', async () => {
    const o = (await page.evaluate(() => window.raystream.state.objects))[0];
    assert.equal(o.label_names['1'], 'Precentral_L');
    assert.match(o.label_table.colors, /aal\.nii\.lut$/);
    await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 20000 });
    let checked = 0;
    // Off the centre row and column: the sagittal and coronal planes stand edge-on there.
    for (const [x, y] of [[165.5, 150.5], [150.5, 200.5], [210.5, 120.5], [200.5, 220.5], [130.5, 160.5], [230.5, 200.5]]) {
      const p = await page.evaluate(([x, y]) => window.raystream.pick(x, y), [x, y]);
      if (!p?.hit || !p.label) continue;
      assert.equal(p.label_name, names[p.label], `label ${p.label}`);
      const px = await page.evaluate(([x, y]) => window.raystream.probe(Math.floor(x), Math.floor(y)), [x, y]);
      const want = [lut[p.label % 256], lut[256 + (p.label % 256)], lut[512 + (p.label % 256)]];
      assert.ok(px.server.rgba.slice(0, 3).every((c, k) => Math.abs(c - want[k]) <= 1), `label ${p.label}: server pixel ${px.server.rgba} vs table ${want}`);
      checked++;
    }
    assert.ok(checked >= 3, `${checked} labelled pixels checked`);
    // The probe names the label under the pointer.
    const m = await page.evaluate(() => window.raystream.probeAt(165.5, 150.5));
    if (m.label) assert.match(await page.evaluate(() => window.raystream.probeText()), new RegExp(`label ${m.label} \\(${names[m.label]}\\)`));
    // The label toggles carry the names and the table's colours.
    await page.waitForFunction(() => (window.raystream.state.summary?.labels ?? []).length > 0, null, { timeout: 20000 });
    if (!(await page.locator('#labels-box').evaluate((e) => e.open))) await page.locator('#labels-summary').click();
    await page.waitForSelector('label[for="label-1"]', { timeout: 10000 });
    assert.match(await page.textContent('label[for="label-1"]'), /1 Precentral_L/);
    await page.screenshot({ path: join(shots, 'colors-atlas.png') });
  });

  it('offers the server maps and colours the picture with the same samples the colour bar uses', async () => {
    const offered = await page.$$eval('#colormap option', (os) => os.map((o) => o.value));
    for (const n of ['viridis', 'magma', 'inferno', 'plasma', 'cubehelix', 'turbo', 'coolwarm', 'hot', 'jet', 'NIH_fire', 'bone-lut']) {
      assert.ok(offered.includes(n), `${n} offered (${offered.join(', ')})`);
    }
    await page.evaluate(() => window.raystream.app.openScene('mri'));
    await page.waitForFunction(() => window.raystream.state.objects?.[0]?.data.endsWith('ch2better.nii.gz') && window.raystream.lastFrame?.quality === 'full', null, { timeout: 60000 });
    for (const map of ['NIH_fire', 'magma', 'coolwarm']) {
      await page.locator('#colormap').selectOption(map);
      await page.waitForFunction((m) => window.raystream.state.params.colormap === m, map, { timeout: 20000 });
      await page.waitForTimeout(300);
      await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 20000 });
      let checked = 0;
      for (const [x, y] of [[180.5, 180.5], [150.5, 140.5], [210.5, 200.5], [170.5, 230.5]]) {
        const p = await page.evaluate(([x, y]) => window.raystream.pick(x, y), [x, y]);
        if (!p?.hit || !Number.isFinite(p.value)) continue;
        const px = await page.evaluate(([x, y]) => window.raystream.probe(Math.floor(x), Math.floor(y)), [x, y]);
        const want = await page.evaluate(([m, v]) => window.raystream.colormapColor(m, v / 100), [map, p.value]);
        assert.ok(px.server.rgba.slice(0, 3).every((c, k) => Math.abs(c - Math.round(want[k] * 255)) <= 2), `${map} at ${p.value}: server ${px.server.rgba} vs page ${want.map((v) => Math.round(v * 255))}`);
        checked++;
      }
      assert.ok(checked >= 3, `${map}: ${checked} pixels checked`);
    }
    await page.screenshot({ path: join(shots, 'colors-coolwarm.png') });
  });

  it('sets the lights from the panel: a dimmer headlight, then a key light', async () => {
    await page.evaluate(() => window.raystream.app.setParams({ mode: 'iso', iso: 50 }));
    await page.waitForFunction(() => window.raystream.state.params.mode === 'iso', null, { timeout: 20000 });
    const settle = async () => {
      await page.waitForTimeout(300);
      await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 30000 });
      return page.evaluate(() => window.raystream.serverFrameSummary());
    };
    const lit = await settle();
    const sum = (c) => c[0] + c[1] + c[2];
    await setSlider(page, '#light-head', 0.25);
    await page.waitForFunction(() => window.raystream.app.lights.length === 1 && Math.abs(window.raystream.app.lights[0].intensity - 0.25) < 1e-9, null, { timeout: 20000 });
    const dim = await settle();
    assert.ok(sum(dim.meanColor) < 0.6 * sum(lit.meanColor), `a quarter headlight darkens the surface: ${dim.meanColor} vs ${lit.meanColor}`);
    await page.locator('#light-key').check();
    await page.waitForFunction(() => window.raystream.app.lights.some((l) => l.type === 'directional' && l.direction), null, { timeout: 20000 });
    const key = await settle();
    assert.ok(sum(key.meanColor) > sum(dim.meanColor) + 10, `the key light adds light: ${key.meanColor} vs ${dim.meanColor}`);
    assert.match(await page.textContent('#lights-status'), /2 lights; key light travels/);
    await page.screenshot({ path: join(shots, 'colors-lights.png') });
  });
});
