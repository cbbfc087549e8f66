// End-to-end, shareable state (issue 20): the view in the address (mode, colour map, window,
// clip box, camera) opens the same picture in a new page; a bad address is reported, not
// fatal; `?` shows the key list.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { missingPrerequisite, openClient, startBrowser, startServer, writeRotationPlaneScene } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);

describe('the view in the address', { skip: missing ?? false }, () => {
  let server, browser, page, scenes;

  before(async () => {
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-share-'));
    writeRotationPlaneScene(scenes, 'two', {
      objects: [{ data: 'rotation.vtk', field: 'velocity[0]', mode: 'iso', iso: 0.05 }, { data: 'gen:sphere:24', mode: 'iso', iso: 0.3 }],
    });
    writeRotationPlaneScene(scenes, 'plane');
    server = await startServer({ scenes_dir: scenes });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, 'size=256x256&scene=plane');
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  const view = (p) => p.evaluate(() => {
    const v = window.raystream.app.currentView();
    return { mv: Array.from(v.eyeFromWorld), pr: Array.from(v.clipFromEye) };
  });

  it('a link opens the same mode, colours, clip box and camera', async () => {
    await page.evaluate(() => window.raystream.orbit(0.5, 0.2));
    await page.evaluate(() => window.raystream.setParams({
      mode: 'mip', colormap: 'coolwarm', window: [-0.5, 0.75], clip_box: { min: [-0.8, -1, -1], max: [0.6, 1, 0.9] },
    }));
    await page.evaluate(() => window.raystream.app.setBackground([0.2, 0.4, 0.6]));
    const link = await page.evaluate(() => window.raystream.shareLink());
    assert.match(link, /[?&]bg=0\.2%2C0\.4%2C0\.6/);
    assert.match(link, /[?&]scene=plane/);
    assert.match(link, /[?&]mode=mip/);
    assert.match(link, /[?&]cam=/);
    const want = await view(page);
    const second = await browser.context.newPage();
    await second.setViewportSize({ width: 900, height: 620 });
    await second.goto(link);
    await second.waitForFunction(() => window.raystream?.state.opened && window.raystream.state.params.mode === 'mip' &&
      window.raystream.lastFrame?.quality === 'full', null, { timeout: 60000 });
    const st = await second.evaluate(() => window.raystream.state);
    assert.equal(st.params.colormap, 'coolwarm');
    assert.deepEqual(st.params.window, [-0.5, 0.75]);
    assert.deepEqual(st.params.clip_box, { min: [-0.8, -1, -1], max: [0.6, 1, 0.9] });
    const got = await view(second);
    for (let i = 0; i < 16; ++i) {
      assert.ok(Math.abs(got.mv[i] - want.mv[i]) < 1e-6, `modelview[${i}]: ${got.mv[i]} vs ${want.mv[i]}`);
      assert.ok(Math.abs(got.pr[i] - want.pr[i]) < 1e-6, `projection[${i}]: ${got.pr[i]} vs ${want.pr[i]}`);
    }
    assert.deepEqual(st.errors, []);
    // The background, page side: a pixel outside the data shows it.
    const corner = await second.evaluate(() => window.raystream.probe(1, 1).final);
    assert.deepEqual(corner.slice(0, 3), [51, 102, 153]);
    await second.close();
  });

  it('a link keeps the transfer function and the stream settings', async () => {
    await page.evaluate(() => window.raystream.setParams({ mode: 'volume', window: null, clip_box: null }));
    await page.waitForFunction(() => window.raystream.state.params.mode === 'volume', null, { timeout: 20000 });
    // The editor's opacity points, as the panel sends them.
    const opacity = [{ x: 0, a: 0 }, { x: 0.3, a: 0.05 }, { x: 0.7, a: 0.6 }, { x: 1, a: 0.9 }];
    await page.evaluate((o) => {
      window.raystream.app.tfOpacity = o;
      return window.raystream.app.setParams({ transfer_function: { points: [[0, 0, 0, 1, 0], [0.3, 0, 0, 1, 0.05], [0.7, 1, 0, 0, 0.6], [1, 1, 1, 0, 0.9]] } });
    }, opacity);
    await page.waitForFunction(() => window.raystream.state.params.transfer_function, null, { timeout: 20000 });
    await page.evaluate(() => window.raystream.setStream({ color: 'png', jpeg_quality: 70, target_fps: 15 }));
    await page.waitForFunction(() => window.raystream.state.stream.color === 'png' && window.raystream.state.stream.target_fps === 15, null, { timeout: 20000 });
    const link = await page.evaluate(() => window.raystream.shareLink());
    assert.match(link, /[?&]tf=0%3A0%2C0\.3%3A0\.05%2C0\.7%3A0\.6%2C1%3A0\.9/);
    assert.match(link, /[?&]stream=png%2C70%2C15/);
    const second = await browser.context.newPage();
    await second.goto(link);
    await second.waitForFunction(() => window.raystream?.state.opened && window.raystream.state.params.mode === 'volume' &&
      window.raystream.state.params.transfer_function && window.raystream.state.stream.color === 'png', null, { timeout: 60000 });
    const st = await second.evaluate(() => window.raystream.state);
    // The opacity at the points as sent (the colours are the colour map's samples there).
    const pts = st.params.transfer_function.points;
    for (const o of opacity) {
      const p = pts.find((q) => Math.abs(q[0] - o.x) < 1e-9);
      assert.ok(p && Math.abs(p[4] - o.a) < 1e-6, `opacity at ${o.x}: ${p}`);
    }
    assert.equal(st.stream.target_fps, 15);
    assert.equal(st.stream.jpeg_quality, 70);
    assert.deepEqual(await second.evaluate(() => window.raystream.app.tfOpacity), opacity);
    await second.close();
  });

  it('an address that does not parse is reported and the scene opens as it is', async () => {
    const bad = await browser.context.newPage();
    await bad.goto(`${server.url}/?size=256x256&scene=plane&mode=wobble&cam=1,2,3&window=5,1`);
    await bad.waitForFunction(() => window.raystream?.state.opened && window.raystream.lastFrame?.quality === 'full', null, { timeout: 60000 });
    const st = await bad.evaluate(() => window.raystream.state);
    assert.equal(st.params.mode, 'iso');
    assert.ok(st.errors.some((e) => e.includes('address: mode "wobble"')), JSON.stringify(st.errors));
    assert.ok(st.errors.some((e) => e.includes('address: cam is not')));
    assert.ok(st.errors.some((e) => e.includes('address: window "5,1"')));
    await bad.close();
  });

  it('edits each object of a multi-object scene', async () => {
    const multi = await browser.context.newPage();
    await multi.goto(`${server.url}/?size=256x256&scene=two`);
    await multi.waitForFunction(() => window.raystream?.state.opened && window.raystream.lastFrame?.quality === 'full', null, { timeout: 60000 });
    assert.equal(await multi.locator('#object-select-row').isVisible(), true);
    await multi.locator('#object-select').selectOption('1');
    await multi.waitForFunction(() => window.raystream.state.params.iso === 0.3, null, { timeout: 10000 });
    await multi.locator('#mode').selectOption('mip');
    await multi.waitForFunction(() => window.raystream.state.params.mode === 'mip', null, { timeout: 20000 });
    await multi.locator('#object-select').selectOption('0');
    await multi.waitForFunction(() => window.raystream.state.params.iso === 0.05, null, { timeout: 10000 });
    assert.equal((await multi.evaluate(() => window.raystream.state.params)).mode, 'iso');  // object 0 unchanged
    await multi.locator('#object-select').selectOption('1');
    await multi.waitForFunction(() => window.raystream.state.params.mode === 'mip', null, { timeout: 10000 });  // kept
    assert.deepEqual(await multi.evaluate(() => window.raystream.state.errors), []);
    await multi.close();
  });

  it('? shows the key list and Escape closes it', async () => {
    await page.locator('#view').focus();
    await page.keyboard.press('?');
    assert.equal(await page.evaluate(() => window.raystream.keysShown), true);
    assert.match(await page.textContent('#key-help'), /measure: click two points/);
    await page.keyboard.press('Escape');
    assert.equal(await page.evaluate(() => window.raystream.keysShown), false);
    await page.locator('#show-keys').click();
    assert.equal(await page.evaluate(() => window.raystream.keysShown), true);
  });
});
