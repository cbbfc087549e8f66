// End-to-end: a real `raystream serve` (default scene: MRI brain iso surface) and the web
// client in headless Chromium (SwiftShader WebGL2). Run: cd web && npm run e2e
// (needs build/bin/raystream, web/dist, /usr/bin/chromium, mricron-data).
// Screenshots go to RAYSTREAM_ARTIFACTS (default: a new temporary folder, printed).
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import {
  artifactsDir, makeScenesDir, missingPrerequisite, openClient, repoRoot, setSlider, startBrowser, startServer,
} from './lib.mjs';

const missing = missingPrerequisite();
// Under ctest (and so in the README test command) a missing prerequisite is a failure, not a skip.
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 512;

/** Samples along the 12 bounding box edges, probed in the page in one call. */
async function probeBoxEdges(page, samplesPerEdge = 100) {
  return page.evaluate(({ n, size }) => {
    const rs = window.raystream;
    const b = rs.state.bounds;
    const corner = (i) => [i & 1 ? b.max[0] : b.min[0], i & 2 ? b.max[1] : b.min[1], i & 4 ? b.max[2] : b.min[2]];
    const points = [];
    const meta = [];
    for (let i = 0; i < 8; ++i) {
      for (const bit of [1, 2, 4]) {
        if (i & bit) continue;
        const a = corner(i), c = corner(i | bit);
        for (let k = 1; k < n; ++k) {
          const t = k / n;
          const p = [a[0] + t * (c[0] - a[0]), a[1] + t * (c[1] - a[1]), a[2] + t * (c[2] - a[2])];
          const w = rs.project(p);
          const x = Math.floor(w[0]), y = Math.floor(w[1]);
          if (x < 2 || y < 2 || x >= size - 2 || y >= size - 2) continue;
          // Not under the 2D overlays drawn last: scale bar (bottom left), colour bar (top right).
          if ((x < 140 && y > size - 45) || (x > size - 100 && y < 240)) continue;
          points.push([x, y]);
          meta.push({ edge: `${i}-${i | bit}`, linear: rs.linearDepth(p) });
        }
      }
    }
    // Each sample with its 4 neighbours' server depth: a pixel at a depth discontinuity of
    // the server's picture (the brain's silhouette, where a pixel's depth and colour mix
    // two surfaces after filtering) proves nothing either way and is left out.
    const around = [];
    for (const [x, y] of points) around.push([x - 1, y], [x + 1, y], [x, y - 1], [x, y + 1]);
    const near4 = rs.probeMany(around);
    return rs.probeMany(points).map((r, i) => {
      const ds = near4.slice(4 * i, 4 * i + 4).map((q) => q.server.depth);
      const finite = ds.filter((d) => Number.isFinite(d));
      const d = r.server.depth;
      const stable = Number.isFinite(d)
        ? finite.length === 4 && finite.every((q) => Math.abs(q - d) <= 0.02 * d)
        : finite.length === 0;
      return { ...r, ...meta[i], stable };
    });
  }, { n: samplesPerEdge, size: kSize });
}

/**
 * The explicit merge on the box edges: where the server's surface is nearer than the
 * edge, the final pixel is the server's colour; where the edge is nearer or alone over
 * the background, it is the box's. Each case must occur at least minEach times.
 */
function checkExplicitMerge(probes, minEach) {
  const drawn = probes.filter((p) => p.stable && Number.isFinite(p.local.depth) && p.local.rgba[3] === 255);
  assert.ok(drawn.length > 50, `${drawn.length} box pixels found`);
  const boxColor = drawn[0].local.rgba.slice(0, 3);
  const hidden = [], inFront = [], alone = [];
  for (const p of drawn) {
    const s = p.server;
    if (!Number.isFinite(s.depth)) alone.push(p);
    else if (s.depth < p.local.depth * 0.98) hidden.push(p);
    else if (s.depth > p.local.depth * 1.02) inFront.push(p);
  }
  assert.ok(hidden.length >= minEach, `box behind the brain at ${hidden.length} pixels`);
  assert.ok(alone.length >= minEach, `box over background at ${alone.length} pixels`);
  assert.ok(inFront.length >= minEach, `box in front of the brain at ${inFront.length} pixels`);
  for (const p of hidden) {
    // The volume is in front: the final pixel is the server's colour, not the box's.
    assert.ok(near(p.final.slice(0, 3), p.server.rgba.slice(0, 3), 2), `hidden box at ${p.x},${p.y}: final ${p.final} server ${p.server.rgba}`);
    assert.ok(!near(p.final.slice(0, 3), boxColor, 10), `hidden box at ${p.x},${p.y} shows the box colour`);
  }
  for (const p of [...alone, ...inFront]) {
    assert.ok(near(p.final.slice(0, 3), boxColor, 2), `visible box at ${p.x},${p.y} (edge ${p.edge}): final ${p.final}, box ${boxColor}, server depth ${p.server.depth}, box depth ${p.local.depth}`);
  }
}

const near = (a, b, tol) => a.every((v, i) => Math.abs(v - b[i]) <= tol);

/** Picks a scene in the scene list (the UI path) and waits for its first full frame. */
async function openSceneFromList(page, name) {
  const before = await page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);
  await page.locator('#scene').selectOption(name);
  await page.waitForFunction((n) => window.raystream.state.opened && window.raystream.app.sceneName === n && window.raystream.state.summary, name, { timeout: 60000 });
  // Poll what is shown: a fast scene's first frame may be on screen before a waiter could be set.
  await page.waitForFunction((f) => { const s = window.raystream.lastFrame; return s && s.frame > f && s.quality === 'full'; },
    before, { timeout: 60000 });
}

const modeOptions = (page) => page.locator('#mode option').evaluateAll((os) => os.map((o) => o.value));

describe('web client against a real server', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenesDir;

  before(async () => {
    shots = artifactsDir();
    console.log(`# screenshots in ${shots}`);
    scenesDir = makeScenesDir();
    server = await startServer({ scenes_dir: scenesDir });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}`);
    // Axes share three edges with the box; the merge test wants box lines only.
    await page.evaluate(() => window.raystream.setOverlay({ showAxes: false }));
  });

  after(async () => {
    if (browser && process.env.RAYSTREAM_E2E_LOGS) console.log(browser.logs.join('\n'));
    await browser?.close();
    await server?.stop();
    if (scenesDir) rmSync(scenesDir, { recursive: true, force: true });
  });

  it('connects, opens the default scene and shows the brain', async () => {
    const st = await page.evaluate(() => window.raystream.state);
    assert.equal(st.connected, true);
    assert.equal(st.params.mode, 'iso');
    assert.deepEqual(st.viewport, [kSize, kSize]);
    const bg = st.background.map((v) => Math.round(v * 255));
    const probes = await page.evaluate(() => window.raystream.probeMany([[256, 256], [240, 250], [270, 262], [256, 230]]));
    for (const p of probes) {
      assert.ok(Number.isFinite(p.server.depth), `server hit at ${p.x},${p.y}`);
      assert.ok(!near(p.final.slice(0, 3), bg, 8), `pixel ${p.x},${p.y} ${p.final} differs from the background ${bg}`);
    }
    const summary = await page.evaluate(() => window.raystream.serverFrameSummary());
    assert.ok(summary.hits > 0.15 * kSize * kSize, `brain covers ${summary.hits} pixels`);
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
    await page.screenshot({ path: join(shots, 'iso.png') });
  });

  it("the about line names the client's and the server's version, both version.json's", async () => {
    const { version, protocol } = JSON.parse(readFileSync(join(repoRoot, 'version.json'), 'utf8'));
    const about = await page.textContent('#about');
    assert.equal(about, `Raystream ${version} (protocol ${protocol}) · server raystream ${version} (protocol ${protocol})`);
  });

  it('offers the grid modes, and no label toggles for the intensity volume', async () => {
    assert.deepEqual(await modeOptions(page), ['iso', 'semi-iso-above', 'semi-iso-below', 'mip', 'volume', 'xray', 'average', 'slice']);
    assert.deepEqual(await page.locator('#scene option').evaluateAll((os) => os.map((o) => o.value)), ['default', 'e2e-labelmap', 'e2e-tetmesh', 'e2e-timeseries']);
    await page.waitForFunction(() => window.raystream.state.summary, null, { timeout: 30000 });
    // The brain is uint8 with 81 distinct values: offered collapsed, as a maybe-label-map,
    // with no checkbox built until it is opened.
    const box = await page.evaluate(() => {
      const d = document.getElementById('labels-box');
      return { hidden: d.hidden, open: d.open, checkboxes: d.querySelectorAll('input[type=checkbox]').length, summary: d.querySelector('summary').textContent };
    });
    assert.equal(box.open, false, 'label toggles collapsed');
    assert.equal(box.checkboxes, 0);
    assert.match(box.summary, /integer values/);
    assert.equal(await page.locator('#labels').isVisible(), false);
    // Rows for other modes and data kinds are hidden.
    assert.equal(await page.locator('#iso').isVisible(), true);
    assert.equal(await page.locator('#mip-levels').isVisible(), false);
    assert.equal(await page.locator('#tet-options').isVisible(), false);
  });

  it("decodes the protocol's JPEG and PNG tile vectors in the browser within their tolerance", async () => {
    const dir = join(repoRoot, 'proto', 'vectors', 'tiles');
    const index = JSON.parse(readFileSync(join(dir, 'index.json'), 'utf8')).filter((v) => v.color === 'jpeg' || v.color === 'png');
    assert.ok(index.length >= 2);
    for (const v of index) {
      const bin = readFileSync(join(dir, v.file));
      const hdr = { colorBytes: bin.readUInt32LE(28), headerBytes: bin.readUInt16LE(6) };
      const colour = [...bin.subarray(hdr.headerBytes, hdr.headerBytes + hdr.colorBytes)];
      const got = await page.evaluate(async ({ bytes, mime, w, h }) => {
        // The client's path: createImageBitmap without premultiplication or colour
        // conversion, uploaded to a texture, read back.
        const bmp = await createImageBitmap(new Blob([new Uint8Array(bytes)], { type: mime }), { premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
        const c = document.createElement('canvas');
        const gl = c.getContext('webgl2');
        const tex = gl.createTexture();
        gl.bindTexture(gl.TEXTURE_2D, tex);
        gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
        gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
        gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, bmp);
        const fb = gl.createFramebuffer();
        gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
        gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
        const out = new Uint8Array(w * h * 4);
        gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, out);
        return Array.from(out);
      }, { bytes: colour, mime: v.color === 'png' ? 'image/png' : 'image/jpeg', w: v.width, h: v.height });
      const want = readFileSync(join(dir, v.rgba));
      let worst = 0;
      for (let i = 0; i < want.length; i += 4) {
        for (let c = 0; c < 3; ++c) worst = Math.max(worst, Math.abs(got[i + c] - want[i + c]));
        if (v.color === 'png') worst = Math.max(worst, Math.abs(got[i + 3] - want[i + 3]));
      }
      assert.ok(worst <= v.rgba_tolerance, `${v.name}: worst channel error ${worst} > ${v.rgba_tolerance}`);
    }
  });

  it('keeps showing the last frame, reprojected, while the camera moves', async () => {
    const r = await page.evaluate(() => {
      const rs = window.raystream;
      rs.orbit(0.05, 0);
      const p = rs.probe(256, 256); // drawn at once, before any new frame can arrive
      return { kind: rs.state.lastDrawKind, p };
    });
    assert.equal(r.kind, 'reproject');
    const bg = (await page.evaluate(() => window.raystream.state.background)).map((v) => Math.round(v * 255));
    assert.ok(!near(r.p.final.slice(0, 3), bg, 8), 'the centre is not blank while waiting');
    await page.evaluate(() => window.raystream.waitForFrame("f.quality === 'full'", 30000));
  });

  it('a mouse drag orbits: new frames with new seq, coarse ones replaced by full', async () => {
    const before = await page.evaluate(() => window.raystream.lastFrame);
    const box = await page.locator('#view').boundingBox();
    await page.mouse.move(box.x + 200, box.y + 260);
    await page.mouse.down();
    for (let i = 1; i <= 12; ++i) await page.mouse.move(box.x + 200 + i * 10, box.y + 260 - i * 2, { steps: 1 });
    await page.mouse.up();
    const after = await page.evaluate((seq) => window.raystream.waitForFrame(`f.seq > ${seq} && f.quality === 'full'`, 30000), before.seq);
    assert.ok(after.seq > before.seq, `seq ${after.seq} > ${before.seq}`);
    assert.notDeepEqual(after.modelview, before.modelview);
    // set_camera went out at most once per displayed frame.
    const st = await page.evaluate(() => ({ seq: window.raystream.state.seq, shown: window.raystream.stats.framesDisplayed }));
    assert.ok(st.seq - before.seq <= 12, `${st.seq - before.seq} cameras for 12 mouse moves`);
    // The last frame shown is the full one of the newest camera.
    await page.waitForTimeout(400);
    const last = await page.evaluate(() => window.raystream.lastFrame);
    assert.equal(last.quality, 'full');
    assert.equal(last.seq, st.seq);
    await page.screenshot({ path: join(shots, 'moved.png') });
  });

  it('the keyboard orbits and zooms the focused canvas', async () => {
    const before = await page.evaluate(() => window.raystream.lastFrame);
    await page.locator('#view').focus();
    await page.keyboard.press('ArrowLeft');
    await page.keyboard.press('+');
    const after = await page.evaluate((seq) => window.raystream.waitForFrame(`f.seq > ${seq} && f.quality === 'full'`, 30000), before.seq);
    assert.notDeepEqual(after.modelview, before.modelview);
  });

  it('pixel probes prove the depth merge both ways on the bounding box edges', async () => {
    // The view the drag and key tests left; probed once the newest camera's full frame is
    // on screen.
    await page.waitForFunction(() => {
      const rs = window.raystream;
      const f = rs.lastFrame;
      return f && f.quality === 'full' && f.seq === rs.state.seq;
    }, null, { timeout: 30000 });
    checkExplicitMerge(await probeBoxEdges(page), 5);
  });

  it('semi-iso is an opaque solid: merged by depth like iso, no bound sent', async () => {
    const frame0 = (await page.evaluate(() => window.raystream.lastFrame)).frame;
    await page.locator('#mode').selectOption('semi-iso-above');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'semi-iso-above', null, { timeout: 30000 });
    const f = await page.evaluate((n) => window.raystream.waitForFrame(`f.frame > ${n} && f.quality === 'full'`, 30000), frame0);
    const st = await page.evaluate(() => window.raystream.state);
    assert.equal(st.semiTransparent, false);
    assert.equal(f.depth_bound, false);
    assert.equal(st.bound.active, false);
    checkExplicitMerge(await probeBoxEdges(page), 3);
    await page.screenshot({ path: join(shots, 'semi_iso_above.png') });
    await page.locator('#mode').selectOption('iso');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'iso', null, { timeout: 30000 });
    await page.evaluate(() => window.raystream.waitForFrame("f.quality === 'full'", 30000));
  });

  it('the iso slider changes the image', async () => {
    const before = await page.evaluate(() => ({ s: window.raystream.serverFrameSummary(), f: window.raystream.lastFrame }));
    await setSlider(page, '#iso', 95);
    await page.waitForFunction(() => window.raystream.state.params.iso === 95, null, { timeout: 30000 });
    await page.evaluate((frame) => window.raystream.waitForFrame(`f.frame > ${frame} && f.quality === 'full'`, 30000), before.f.frame);
    await page.waitForTimeout(300);
    const after = await page.evaluate(() => window.raystream.serverFrameSummary());
    const changed = Math.abs(after.hits - before.s.hits) / before.s.hits + Math.abs(after.meanDepth - before.s.meanDepth) / before.s.meanDepth;
    assert.ok(changed > 0.01, `iso 50 -> 95: hits ${before.s.hits} -> ${after.hits}, mean depth ${before.s.meanDepth} -> ${after.meanDepth}`);
    await page.screenshot({ path: join(shots, 'iso95.png') });
    await setSlider(page, '#iso', 50);
    await page.waitForFunction(() => window.raystream.state.params.iso === 50, null, { timeout: 30000 });
  });

  it('screen interpolation from the stream panel: fewer rays, then every pixel again', async () => {
    const frame0 = (await page.evaluate(() => window.raystream.lastFrame)).frame;
    await page.locator('#screen-interpolation').selectOption('16');
    await page.waitForFunction((n) => { const f = window.raystream.lastFrame; return f && f.frame > n && f.interpolated > 0; },
      frame0, { timeout: 30000 });
    const on = await page.evaluate(() => window.raystream.lastFrame);
    await page.locator('#screen-interpolation').selectOption('0');
    await page.waitForFunction((n) => { const f = window.raystream.lastFrame; return f && f.frame > n && f.quality === 'full' && f.interpolated === 0; },
      on.frame, { timeout: 30000 });
    const off = await page.evaluate(() => window.raystream.lastFrame);
    assert.ok(on.rays < off.rays, `rays with T = 16: ${on.rays}, without: ${off.rays}`);
  });

  it('the time budget from the stream panel: frames/s while moving', async () => {
    await page.locator('#target-fps').selectOption('20');
    await page.waitForFunction(() => window.raystream.state.stream.target_fps === 20, null, { timeout: 30000 });
    await page.locator('#target-fps').selectOption('0');
    await page.waitForFunction(() => window.raystream.state.stream.target_fps === 0, null, { timeout: 30000 });
  });

  it('MIP: the RSDB depth bound cuts the rays at the local geometry', async () => {
    // The server's camera, zoomed out until the whole box is in view: the box corner
    // nearest to the eye projects onto the brain, its three edges in front of the volume.
    await page.locator('#view').focus();
    await page.keyboard.press('r');
    for (let i = 0; i < 4; ++i) await page.keyboard.press('-');
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full"', 30000));
    await page.locator('#mode').selectOption('mip');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'mip', null, { timeout: 30000 });
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full" && f.depth_bound === true', 60000));
    const withBound = await probeBoxEdges(page);
    await page.screenshot({ path: join(shots, 'mip.png') });
    const state = await page.evaluate(() => window.raystream.state.bound);
    assert.ok(state.sent >= 1 && state.active, `bound sent: ${JSON.stringify(state)}`);

    await page.evaluate(() => window.raystream.setBound(false));
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full" && !f.depth_bound', 60000));
    const without = await probeBoxEdges(page);
    await page.screenshot({ path: join(shots, 'mip_no_bound.png') });

    // Box pixels in front of bright MIP content: with the bound the ray ends at the box,
    // so the server pixel there is (nearly) empty; without it, the maximum behind shows.
    // Server MIP colour is premultiplied grey (g, g, g, g); JPEG drops alpha, so the
    // intensity is the largest channel where the ray found a maximum (finite depth).
    const intensity = (s) => (s && Number.isFinite(s.depth) ? Math.max(...s.rgba.slice(0, 3)) : 0);
    let cut = 0, compared = 0, behind = 0, behindSame = 0;
    for (let i = 0; i < withBound.length; ++i) {
      const a = withBound[i], b = without[i];
      if (!Number.isFinite(a.local.depth) || !b.server) continue;
      const lumWithout = intensity(b.server);
      if (lumWithout < 60) continue; // nothing bright behind this box pixel
      compared++;
      if (intensity(a.server) < lumWithout - 40) cut++;
      // An edge behind the whole brain (the maximum lies in front of it) cuts nothing.
      if (b.server.depth < a.local.depth * 0.8) {
        behind++;
        if (Math.abs(intensity(a.server) - lumWithout) <= 12) behindSame++;
      }
    }
    console.log(`# MIP bound: ${cut} of ${compared} bright box pixels cut; ${behindSame} of ${behind} edges behind the brain unchanged`);
    assert.ok(behind < 5 || behindSame >= 0.8 * behind, `edges behind the brain keep the maximum: ${behindSame} of ${behind}`);
    await page.evaluate(() => window.raystream.setBound(true));
    assert.ok(compared >= 10, `${compared} box pixels over bright MIP content`);
    assert.ok(cut >= 5, `the bound cut ${cut} of ${compared} rays`);
  });

  it('MIP with particles: particles cut the rays, composited under the server layer', async () => {
    await page.evaluate(() => window.raystream.setParticles(30000));
    const sent0 = await page.evaluate(() => window.raystream.state.bound.sent);
    await page.waitForFunction((n) => window.raystream.state.bound.sent >= n + 2, sent0, { timeout: 30000 })
      .catch(async (e) => { throw new Error(`${e.message}: ${JSON.stringify(await page.evaluate(() => window.raystream.state))}`); });
    await page.evaluate(() => window.raystream.waitForFrame('f.depth_bound === true', 60000));
    await page.screenshot({ path: join(shots, 'mip_particles.png') });
    const st = await page.evaluate(() => window.raystream.state);
    assert.equal(st.particles, 30000);
    assert.deepEqual(st.errors, []);
  });

  it('iso with particles: particles animate on the GPU and are depth tested', async () => {
    // Polled on screen, not awaited: the new mode's frame can be shown before a waiter is set.
    const f0 = await page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);
    await page.locator('#mode').selectOption('iso');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'iso', null, { timeout: 30000 });
    await page.waitForFunction((f0) => {
      const f = window.raystream.lastFrame;
      return f && f.frame > f0 && f.quality === 'full';
    }, f0, { timeout: 60000, polling: 50 });
    const a = await page.evaluate(() => window.raystream.readParticles(64));
    // Poll: on a loaded machine software WebGL draws few frames per second, so the
    // particles need longer than on a quiet one to move (a CI run saw 25 of 64 in 0.5 s).
    let moved = 0;
    let b = a;
    for (let tries = 0; tries < 20 && moved <= 32; ++tries) {
      await page.waitForTimeout(500);
      b = await page.evaluate(() => window.raystream.readParticles(64));
      moved = 0;
      for (let i = 0; i < 64; ++i) if (Math.hypot(a[4 * i] - b[4 * i], a[4 * i + 1] - b[4 * i + 1], a[4 * i + 2] - b[4 * i + 2]) > 1e-4) moved++;
    }
    assert.ok(moved > 32, `${moved} of 64 particles moved`);
    const bounds = await page.evaluate(() => window.raystream.state.bounds);
    for (let i = 0; i < 64; ++i) {
      for (let k = 0; k < 3; ++k) assert.ok(b[4 * i + k] >= bounds.min[k] - 1 && b[4 * i + k] <= bounds.max[k] + 1, 'particle inside the bounds');
    }
    await page.screenshot({ path: join(shots, 'particles.png') });
    await page.evaluate(() => window.raystream.setParticles(0));
  });

  it('server errors are shown readably and the session stays usable', async () => {
    // lo > hi passes the client's schema check; the server refuses it on meaning.
    const err = await page.evaluate(() => window.raystream.setParam('window', [90, 10]).then(() => null, (e) => e.message));
    assert.ok(err, 'set_params with window [90, 10] must fail');
    const text = await page.locator('#errors li').first().textContent();
    assert.match(text, /set_params/);
    assert.match(text, /window/);
    assert.ok(text.length > 30, `readable message: ${text}`);
    // A client-side check names the field and the allowed values without sending.
    const local = await page.evaluate(() => window.raystream.setParam('mip_levels', -3).then(() => null, (e) => e.message));
    assert.ok(local);
    assert.match(await page.locator('#errors li').first().textContent(), /mip_levels.*integer in 0\.\.65536/);
    // Still usable: a valid change is answered.
    await page.evaluate(() => window.raystream.setParam('window', [10, 90]));
    await page.evaluate(() => window.raystream.waitForFrame('true', 30000));
    await page.screenshot({ path: join(shots, 'error.png') });
  });

  it('a label map scene from the list shows its label toggles; toggling one re-renders', async () => {
    const errors0 = (await page.evaluate(() => window.raystream.state.errors)).length;
    await openSceneFromList(page, 'e2e-labelmap');
    const st = await page.evaluate(() => window.raystream.state);
    assert.match(st.scene[0], /aal\.nii\.gz$/);
    assert.equal(st.objects[0].accel, 'bitmask', 'a scene with labels is rendered from the bitmask tree');
    assert.deepEqual(await modeOptions(page), ['iso', 'semi-iso-above', 'semi-iso-below', 'mip', 'volume', 'xray', 'average', 'slice']);
    assert.equal(await page.locator('#labels').isVisible(), true);
    const boxes = page.locator('#labels input[type=checkbox]');
    assert.equal(await boxes.count(), st.summary.labels.length);
    assert.ok(st.summary.labels.length > 100, `${st.summary.labels.length} labels`);
    const before = await page.evaluate(() => ({ s: window.raystream.serverFrameSummary(), f: window.raystream.lastFrame }));
    assert.ok(before.s.hits > 1000, `label surfaces cover ${before.s.hits} pixels`);
    await page.screenshot({ path: join(shots, 'labels.png') });
    // Keyboard: tab to a checkbox, space toggles it.
    await page.locator('#label-1').focus();
    await page.keyboard.press('Space');
    await page.waitForFunction(() => window.raystream.state.params.labels && !window.raystream.state.params.labels.includes(1), null, { timeout: 30000 });
    await page.locator('#labels-all').click();
    await page.waitForFunction(() => (window.raystream.state.params.labels ?? []).length > 100, null, { timeout: 30000 });
    await page.evaluate((f) => window.raystream.waitForFrame(`f.frame > ${f} && f.quality === 'full'`, 30000), before.f.frame);
    await page.waitForTimeout(300);
    const after = await page.evaluate(() => window.raystream.serverFrameSummary());
    assert.notEqual(after.hits, before.s.hits, 'all labels show more than labels 1..20');
    await page.screenshot({ path: join(shots, 'labels_all.png') });
    assert.deepEqual((await page.evaluate(() => window.raystream.state.errors)).slice(errors0), []);
  });

  it('a time series plays: frames keyed by step, the slider follows, pause and the slider stop it', async () => {
    const errors0 = (await page.evaluate(() => window.raystream.state.errors)).length;
    await openSceneFromList(page, 'e2e-timeseries');
    assert.equal(await page.locator('#time-options').isVisible(), true);
    assert.equal(await page.locator('#time').getAttribute('max'), '5');
    await page.locator('#play-rate').fill('20');
    await page.locator('#play').click();
    await page.waitForFunction(() => window.raystream.app.playing, null, { timeout: 30000 });
    assert.equal(await page.locator('#play').textContent(), 'pause');
    const seen = new Set();
    for (let i = 0; i < 200 && seen.size < 4; ++i) {
      const f = await page.evaluate(() => window.raystream.lastFrame);
      if (f) seen.add(f.time[0]);
      await page.waitForTimeout(50);
    }
    assert.ok(seen.size >= 4, `steps shown: ${[...seen]}`);
    const shown = await page.evaluate(() => window.raystream.lastFrame.time[0]);
    await page.locator('#play').click();
    await page.waitForFunction(() => !window.raystream.app.playing, null, { timeout: 30000 });
    assert.equal(await page.locator('#play').textContent(), 'play');
    assert.ok(Math.abs(Number(await page.locator('#time').inputValue()) - shown) <= 6);
    // The slider picks a step: the next frame shows it.
    await page.locator('#time').fill('2');
    await page.waitForFunction(() => window.raystream.state.params.time === 2, null, { timeout: 30000 });
    // The frame may already be on screen when params arrive: poll what is shown.
    await page.waitForFunction(() => { const f = window.raystream.lastFrame; return f && f.time[0] === 2 && f.quality === 'full'; },
      null, { timeout: 30000 });
    await page.screenshot({ path: join(shots, 'timeseries.png') });
    assert.deepEqual((await page.evaluate(() => window.raystream.state.errors)).slice(errors0), []);
  });

  it('a tet mesh offers the tet modes; volume edits the transfer function, x-ray and volume are cut by the bound', async () => {
    const errors0 = (await page.evaluate(() => window.raystream.state.errors)).length;
    await openSceneFromList(page, 'e2e-tetmesh');
    assert.deepEqual(await modeOptions(page), ['opaque', 'iso', 'semi-iso-above', 'semi-iso-below', 'mip', 'volume', 'xray', 'slice']);
    assert.equal(await page.locator('#tet-options').isVisible(), true);
    assert.equal(await page.locator('#mip-levels').isVisible(), false);
    assert.equal(await page.locator('#iso').isVisible(), false, 'opaque mode has no iso value');
    assert.equal(await page.locator('#labels').isVisible(), false);
    assert.equal(await page.locator('#regions').isVisible(), false, 'region ids are behind the collapsed box');
    const opaque = await page.evaluate(() => window.raystream.serverFrameSummary());
    assert.ok(opaque.hits > 0.1 * kSize * kSize, `mesh covers ${opaque.hits} pixels`);
    await page.screenshot({ path: join(shots, 'tet_opaque.png') });

    // Volume: PNG tiles (JPEG has no alpha), the opacity curve is edited by keyboard.
    await page.locator('#mode').selectOption('volume');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'volume' && window.raystream.state.stream.color === 'png', null, { timeout: 30000 });
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full" && f.depth_bound === true', 60000));
    assert.match(await page.locator('#tf-heading').textContent(), /Transfer function/);
    await page.locator('#tf-canvas').focus();
    await page.keyboard.press('p');
    await page.keyboard.press('p');
    for (let i = 0; i < 5; ++i) await page.keyboard.press('Shift+ArrowUp');
    // The second point (x = 0.25, opacity 0.03125) raised by 5 x 0.1; the last value sent wins.
    await page.waitForFunction(() => (window.raystream.state.params.transfer_function?.points ?? []).some((p) => Math.abs(p[0] - 0.25) < 1e-6 && p[4] > 0.5), null, { timeout: 30000 })
      .catch(async (e) => { throw new Error(`${e.message}: ${JSON.stringify(await page.evaluate(() => window.raystream.state.params.transfer_function))}`); });
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full"', 60000));
    await page.screenshot({ path: join(shots, 'tet_volume.png') });

    await page.locator('#mode').selectOption('xray');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'xray' && window.raystream.state.stream.color === 'jpeg', null, { timeout: 30000 });
    await page.evaluate(() => window.raystream.waitForFrame('f.quality === "full" && f.depth_bound === true', 60000));
    await page.screenshot({ path: join(shots, 'tet_xray.png') });

    await page.locator('#mode').selectOption('iso');
    await page.waitForFunction(() => window.raystream.state.params.mode === 'iso', null, { timeout: 30000 });
    assert.equal(await page.locator('#iso').isVisible(), true);
    const range = await page.evaluate(() => window.raystream.state.summary.range);
    assert.equal(Number(await page.locator('#iso').getAttribute('max')), range[1], 'the iso slider spans the summary range');
    const beforeEdges = await page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);
    await page.locator('#mesh-edges').check();
    await page.waitForFunction(() => window.raystream.state.params.mesh_edges === true, null, { timeout: 30000 });
    // Poll what is shown: the edges' frame may be on screen before a waiter could be set.
    await page.waitForFunction((f) => { const s = window.raystream.lastFrame; return s && s.frame > f && s.quality === 'full'; },
      beforeEdges, { timeout: 60000 });
    await page.screenshot({ path: join(shots, 'tet_iso_edges.png') });
    assert.deepEqual((await page.evaluate(() => window.raystream.state.errors)).slice(errors0), []);
  });
});
