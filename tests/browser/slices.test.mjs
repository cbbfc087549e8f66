// End-to-end, slices (issue 20): the three linked 2D views of the MRI (ch2better, mricron-data)
// and the same planes in the 3D view. Checked: each view's values are the server's exact
// samples (a 3D pick on the drawn plane at the same world point agrees to float precision) and
// its colours the colour map of those values; a click in one view moves the other two planes
// through the clicked point (their views are fetched again, the crosshairs move); the wheel
// steps a plane by one grid cell; a plane switched to 3D is drawn by the server where a pick
// says it is; the link restores the planes and the views.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, missingPrerequisite, openClient, startBrowser, startServer } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 480;

const drawnCounts = (page) => page.evaluate(() => Object.fromEntries(window.raystream.sliceViews().views.map((v) => [v.axis, v.drawn])));
async function waitDrawn(page, before, axes) {
  await page.waitForFunction(([b, axes]) => {
    const s = window.raystream.sliceViews();
    return axes.every((a) => { const v = s.views.find((w) => w.axis === a); return v.drawn > b[a] && !v.inFlight; });
  }, [before, axes], { timeout: 20000 });
}

describe('slices and the 2D views in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenes;

  before(async () => {
    shots = artifactsDir();
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-slices-'));
    writeFileSync(join(scenes, 'brain.json'), JSON.stringify({
      objects: [{ data: 'ch2better.nii.gz', mode: 'volume', colormap: 'grayscale', window: [0, 120] }],
      camera: { view_direction: [0.15, -0.35, 1], up: [0, 1, 0], fov_y_deg: 40, distance: 1.3 },
    }));
    server = await startServer({ scenes_dir: scenes });
    browser = await startBrowser({ width: 1100, height: 760 });
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=brain`);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  it('shows the three planes of the data, sampled exactly and coloured by the colour map', async () => {
    const before0 = await drawnCounts(page);
    await page.locator('#slice-views-on').check();
    await waitDrawn(page, before0, ['x', 'y', 'z']);
    const s = await page.evaluate(() => window.raystream.sliceViews());
    const bounds = await page.evaluate(() => window.raystream.state.bounds);
    for (const v of s.views) {
      const a = 'xyz'.indexOf(v.axis);
      assert.equal(v.msg.plane.axis, v.axis);
      assert.ok(Math.abs(v.msg.plane.point[a] - (bounds.min[a] + bounds.max[a]) / 2) < 1e-9, `${v.axis} starts at the centre`);
      assert.ok(v.msg.samples > 0.3 * v.msg.viewport[0] * v.msg.viewport[1], `${v.axis}: the plane holds data (${v.msg.samples})`);
    }
    await page.screenshot({ path: join(shots, 'slices-2d-views.png') });
    // The axial view at a pixel inside the head: its value against the server's pick in 3D on
    // the same plane (mode slice shows the planes alone; the reference renderer answers picks).
    const axial = s.views.find((v) => v.axis === 'z').msg;
    const i = Math.floor(axial.viewport[0] * 0.45), j = Math.floor(axial.viewport[1] * 0.4);
    const px = await page.evaluate(([i, j]) => window.raystream.slicePixel('z', i, j), [i, j]);
    assert.ok(Number.isFinite(px.value), `a value at ${i},${j}`);
    // Its colour: grayscale over the window [0, 120], then the crosshairs only where they run.
    const g = Math.round(Math.min(1, Math.max(0, px.value / 120)) * 255);
    assert.ok(px.rgba.slice(0, 3).every((c) => Math.abs(c - g) <= 1), `colour ${px.rgba} for value ${px.value} (grey ${g})`);
    const world = [0, 1, 2].map((c) => axial.origin[c] + (axial.rect[0] + (i + 0.5) * (axial.rect[2] - axial.rect[0]) / axial.viewport[0]) * axial.u[c]
      + (axial.rect[3] - (j + 0.5) * (axial.rect[3] - axial.rect[1]) / axial.viewport[1]) * axial.v[c]);
    await page.locator('#slice-3d-z').check();
    await page.evaluate(() => window.raystream.app.setParams({ mode: 'slice' }));
    await page.waitForFunction(() => window.raystream.state.params.mode === 'slice' && (window.raystream.state.params.slices ?? []).length === 1, null, { timeout: 20000 });
    await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 30000 });
    const screen = await page.evaluate((w) => window.raystream.project(w), world);
    const pick = await page.evaluate(([x, y]) => window.raystream.pick(x, y), [screen[0], screen[1]]);
    assert.equal(pick.hit, true);
    assert.equal(pick.slice, true);
    assert.ok(Math.abs(pick.world[2] - world[2]) < 1e-9, `on the axial plane: ${pick.world}`);
    assert.ok(Math.abs(pick.world[0] - world[0]) < 1e-6 && Math.abs(pick.world[1] - world[1]) < 1e-6, `${pick.world} vs ${world}`);
    assert.ok(Math.abs(pick.value - px.value) <= 1e-5 * Math.max(1, Math.abs(px.value)), `2D ${px.value}, 3D pick ${pick.value}`);
    await page.screenshot({ path: join(shots, 'slices-3d-axial.png') });
  });

  it('a click in one view moves the other two planes through the point', async () => {
    const s0 = await page.evaluate(() => window.raystream.sliceViews());
    const axial = s0.views.find((v) => v.axis === 'z').msg;
    const before = await drawnCounts(page);
    const box = await page.locator('#slice-view-z').boundingBox();
    const fx = 0.3, fy = 0.65;
    await page.mouse.click(box.x + fx * box.width, box.y + fy * box.height);
    await waitDrawn(page, before, ['x', 'y']);
    const s1 = await page.evaluate(() => window.raystream.sliceViews());
    const w = axial.viewport[0], h = axial.viewport[1];
    const i = Math.floor(fx * w), j = Math.floor(fy * h);
    const x = axial.rect[0] + (i + 0.5) * (axial.rect[2] - axial.rect[0]) / w;
    const y = axial.rect[3] - (j + 0.5) * (axial.rect[3] - axial.rect[1]) / h;
    assert.ok(Math.abs(s1.position[0] - x) < 1e-9 && Math.abs(s1.position[1] - y) < 1e-9, `planes at ${s1.position}, clicked ${x}, ${y}`);
    assert.equal(s1.position[2], s0.position[2], 'the axial plane stays');
    assert.ok(Math.abs(s1.views.find((v) => v.axis === 'x').msg.plane.point[0] - x) < 1e-9, 'the sagittal view shows the new x');
    // The axial view's crosshairs run through the clicked pixel: the sagittal line (yellow) in its column.
    const line = await page.evaluate(([i, j]) => window.raystream.slicePixel('z', i, Math.max(0, j - 30)), [i, j]);
    assert.ok(line.rgba[0] > 180 && line.rgba[1] > 160 && line.rgba[2] < 140, `sagittal crosshair colour ${line.rgba}`);
    assert.match(await page.textContent('#slice-caption-x'), new RegExp(`sagittal x = `));
    // The value under the pointer.
    await page.mouse.move(box.x + 0.5 * box.width, box.y + 0.5 * box.height);
    await page.waitForFunction(() => document.getElementById('slice-readout-z').textContent.length > 0, null, { timeout: 5000 });
    assert.match(await page.textContent('#slice-readout-z'), /^\(.+\) (no data|[-0-9.e]+)$/);
    await page.screenshot({ path: join(shots, 'slices-crosshair.png') });
  });

  it('the wheel steps a plane by one grid cell', async () => {
    const s0 = await page.evaluate(() => window.raystream.sliceViews());
    const before = await drawnCounts(page);
    const box = await page.locator('#slice-view-y').boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.wheel(0, -100);
    await waitDrawn(page, before, ['y']);
    const s1 = await page.evaluate(() => window.raystream.sliceViews());
    const o = (await page.evaluate(() => window.raystream.state.objects))[0];
    const bounds = await page.evaluate(() => window.raystream.state.bounds);
    const cell = (bounds.max[1] - bounds.min[1]) / (o.dims[1] - 1);
    assert.ok(Math.abs(s1.position[1] - s0.position[1] - cell) < 1e-9, `stepped ${s1.position[1] - s0.position[1]}, cell ${cell}`);
  });

  it('an oblique plane through the crosshair faces the view', async () => {
    await page.evaluate(() => window.raystream.orbit(0.4, 0.25));
    await page.locator('#slice-oblique').check();
    await page.waitForFunction(() => (window.raystream.state.params.slices ?? []).some((p) => p.normal), null, { timeout: 20000 });
    const s = await page.evaluate(() => window.raystream.sliceViews());
    const plane = (await page.evaluate(() => window.raystream.state.params.slices)).find((p) => p.normal);
    const dir = (await page.evaluate(() => window.raystream.app.orbitState())).dir;
    const n = Math.hypot(...dir);
    dir.forEach((v, i) => assert.ok(Math.abs(plane.normal[i] - v / n) < 1e-9, `normal ${plane.normal} faces the view ${dir}`));
    plane.point.forEach((v, i) => assert.ok(Math.abs(v - s.position[i]) < 1e-9, 'through the crosshair point'));
    await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 30000 });
    await page.waitForTimeout(300);
    await page.waitForFunction(() => window.raystream.lastFrame?.quality === 'full', null, { timeout: 30000 });
    // Off the crosshair along the screen's x: the pick lies on the oblique plane.
    const at = await page.evaluate((p) => window.raystream.project(p), s.position);
    const pick = await page.evaluate(([x, y]) => window.raystream.pick(x + 40, y), [at[0], at[1]]);
    assert.equal(pick.hit, true);
    const off = [0, 1, 2].reduce((sum, i) => sum + (pick.world[i] - plane.point[i]) * plane.normal[i], 0);
    assert.ok(Math.abs(off) < 1e-6, `the pick is on the plane (${off} off it)`);
    await page.screenshot({ path: join(shots, 'slices-oblique.png') });
  });

  it('the link restores the planes, which are in 3D, and the views', async () => {
    const link = await page.evaluate(() => window.raystream.app.shareLink());
    const s = await page.evaluate(() => window.raystream.sliceViews());
    assert.match(link, /slices=[^&]*z[^&]*2d/);
    const other = await browser.context.newPage();
    try {
      await other.goto(link);
      await other.waitForFunction(() => window.raystream?.state.opened && window.raystream.sliceViews().views.every((v) => v.drawn > 0), null, { timeout: 60000 });
      const r = await other.evaluate(() => window.raystream.sliceViews());
      r.position.forEach((v, a) => assert.ok(Math.abs(v - s.position[a]) < 1e-6 * Math.max(1, Math.abs(v)), `axis ${a}: ${v} vs ${s.position[a]}`));
      assert.deepEqual(r.shown, s.shown);
      assert.ok(r.oblique && r.oblique.every((v, i) => Math.abs(v - s.oblique[i]) < 1e-6), 'the oblique plane too');
      assert.equal(r.on, true);
      await other.waitForFunction(() => (window.raystream.state.params.slices ?? []).length === 2, null, { timeout: 20000 });  // axial + oblique
    } finally {
      await other.close();
    }
  });
});
