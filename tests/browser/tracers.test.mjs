// End-to-end, tracers (issue 25): `trace` from the page against a real server, the tracks
// drawn as local geometry and merged by depth with the server's surface both ways. The
// field: the rotation (-y, x, 0) of tests/data/make_vector_field.py; the surface: its
// component velocity[0] = -y at iso 0.05, the plane y = -0.05 (off the grid plane y = 0, where
// the iso value would equal grid values), which the tracks' circles about the
// z axis cross: the half towards the camera is in front of it, the other half behind.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, missingPrerequisite, openClient, startBrowser, startServer, writeRotationPlaneScene } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 400;
const near = (a, b, tol) => a.every((v, i) => Math.abs(v - b[i]) <= tol);

describe('tracers in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenes;

  before(async () => {
    shots = artifactsDir();
    console.log(`# screenshots in ${shots}`);
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-tracers-'));
    writeRotationPlaneScene(scenes, 'flow');
    server = await startServer({ scenes_dir: scenes });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=flow`);
    await page.evaluate(() => window.raystream.setOverlay({ showBox: false, showAxes: false }));
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  it('draws the tracks where their points project, in front of and behind the surface', async () => {
    const sent = await page.evaluate(() => window.raystream.trace({
      vector: 'velocity', seeds: { points: [0.5, 0, 0.2, 0.35, 0, -0.25, 0.6, 0, 0.4] }, steps: 300,
    }));
    assert.equal(sent, true);
    await page.waitForFunction(() => window.raystream.state.tracks?.tracers === 3, null, { timeout: 30000 });
    const st = await page.evaluate(() => window.raystream.state.tracks);
    assert.equal(st.points, 3 * 301);
    assert.equal(st.ends.steps, 3);
    await page.evaluate(() => window.raystream.requestFrame(true));
    await page.waitForTimeout(500);
    await page.screenshot({ path: join(shots, 'tracers.png') });
    // Segment midpoints, projected; the pixel there shows the track where it is nearer than
    // the plane, the plane where it is farther.
    const probes = await page.evaluate(() => {
      const rs = window.raystream;
      const p = rs.trackPositions();
      const pts = [], meta = [];
      for (let t = 0; t < 3; ++t)
        for (let k = 0; k < 300; k += 3) {
          const a = 3 * (t * 301 + k), b = a + 3;
          const m = [(p[a] + p[b]) / 2, (p[a + 1] + p[b + 1]) / 2, (p[a + 2] + p[b + 2]) / 2];
          const w = rs.project(m);
          if (!w) continue;
          pts.push([Math.floor(w[0]), Math.floor(w[1])]);
          meta.push({ y: m[1], linear: rs.linearDepth(m) });
        }
      return rs.probeMany(pts).map((r, i) => ({ ...r, ...meta[i] }));
    });
    const drawn = probes.filter((q) => Number.isFinite(q.local.depth));
    assert.ok(drawn.length > 0.6 * probes.length, `${drawn.length} of ${probes.length} midpoints on a track pixel`);
    // The local depth is the track's own at that pixel (but where another track crosses it
    // nearer, on screen).
    const own = drawn.filter((q) => Math.abs(q.local.depth - q.linear) < 0.02 * q.linear);
    assert.ok(own.length >= 0.9 * drawn.length, `${own.length} of ${drawn.length} track pixels at their own depth`);
    const inFront = [], behind = [];
    for (const q of own) {
      if (!q.server || !Number.isFinite(q.server.depth)) continue;
      if (q.local.depth < q.server.depth * 0.97) inFront.push(q);
      else if (q.local.depth > q.server.depth * 1.03) behind.push(q);
    }
    assert.ok(inFront.length >= 10, `track in front of the plane at ${inFront.length} pixels`);
    assert.ok(behind.length >= 10, `track behind the plane at ${behind.length} pixels`);
    // In front: the track's colour; behind: the plane's. The camera is on the +y side (a
    // scene's view_direction points from the target to the eye).
    for (const q of inFront) {
      assert.ok(q.y > -0.05 - 0.03, `a track point at y = ${q.y} in front of the plane y = -0.05`);
      assert.ok(near(q.final.slice(0, 3), q.local.rgba.slice(0, 3), 3), `in front at ${q.x},${q.y}: final ${q.final}, track ${q.local.rgba}`);
    }
    for (const q of behind) {
      assert.ok(q.y < -0.05 + 0.03, `a track point at y = ${q.y} behind the plane y = -0.05`);
      assert.ok(near(q.final.slice(0, 3), q.server.rgba.slice(0, 3), 3), `behind at ${q.x},${q.y}: final ${q.final}, plane ${q.server.rgba}`);
    }
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });

  it('moves a head along each track (the time slider of the Particles panel)', async () => {
    const heads = await page.evaluate(() => window.raystream.state.pointSets.sets.findIndex((s) => s.local && s.data === 'tracer heads'));
    assert.ok(heads >= 0, 'the tracks come with a local point set of their heads');
    assert.equal(await page.locator('#particle-options').isVisible(), true);
    await page.evaluate(() => window.raystream.setParticleTime(120.5));
    await page.waitForTimeout(300);
    await page.screenshot({ path: join(shots, 'tracers-heads.png') });
    const r = await page.evaluate((heads) => {
      const rs = window.raystream;
      const p = rs.trackPositions(), h = rs.particlePositions(heads);
      const out = [];
      for (let t = 0; t < 3; ++t) {
        const a = 3 * (t * 301 + 120), b = a + 3;
        const want = [0, 1, 2].map((c) => (p[a + c] + p[b + c]) / 2); // halfway between points 120 and 121
        const got = [h[3 * t], h[3 * t + 1], h[3 * t + 2]];
        const s = rs.project(got);
        const probe = rs.probe(Math.floor(s[0]), Math.floor(s[1]));
        out.push({ want, got, local: probe.local.depth, linear: rs.linearDepth(got) });
      }
      return out;
    }, heads);
    for (const q of r) {
      assert.ok(near(q.got, q.want, 1e-5), `head at ${q.got}, the track halfway between its points 120 and 121 at ${q.want}`);
      assert.ok(q.local <= q.linear * 1.01, `the head is drawn there (local depth ${q.local}, its own ${q.linear})`);
    }
  });

  it('a bad trace is refused with a readable error and the tracks stay', async () => {
    const refused = await page.evaluate(() => window.raystream.trace({ vector: 'velocity', seeds: { points: [1, 2] } }));
    assert.equal(refused, false); // the client-side check
    await page.evaluate(() => window.raystream.trace({ vector: 'wind', seeds: { count: 5 } }));
    await page.waitForFunction(() => window.raystream.state.errors.some((e) => e.includes('wind')), null, { timeout: 30000 });
    assert.equal((await page.evaluate(() => window.raystream.state.tracks)).tracers, 3);
  });

  it('the panel traces: the vector fields offered, seeds in the clip box, the status, clear', async () => {
    assert.equal(await page.locator('#tracer-options').isVisible(), true);
    assert.deepEqual(await page.locator('#tracer-vector option').evaluateAll((os) => os.map((o) => o.value)), ['velocity']);
    await page.locator('#tracer-count').fill('50');
    await page.locator('#tracer-steps').fill('100');
    // Seeds in the clip box's lower x quarter.
    await page.locator('#clip-enabled').check();
    await page.locator('#clip-x-max').evaluate((el) => { el.value = '0.25'; el.dispatchEvent(new Event('input', { bubbles: true })); });
    await page.locator('#trace').click();
    await page.waitForFunction(() => window.raystream.state.tracks?.tracers === 50, null, { timeout: 30000 });
    assert.match(await page.textContent('#tracer-status'), /^50 tracks, \d+ points/);
    const seedsX = await page.evaluate(() => {
      const p = window.raystream.trackPositions(), o = window.raystream.trackOffsets();
      const xs = o.slice(0, -1).map((k) => p[3 * k]);
      return { min: Math.min(...xs), max: Math.max(...xs) };
    });
    assert.ok(seedsX.max <= -0.5 + 1e-6, `seeds up to x = ${seedsX.max} (the clip box ends at x = -0.5)`);
    assert.ok(seedsX.min >= -1 - 1e-6, `seeds from x = ${seedsX.min}`);
    await page.screenshot({ path: join(shots, 'tracers-panel.png') });
    await page.locator('#tracks-clear').click();
    assert.equal(await page.evaluate(() => window.raystream.state.tracks), null);
    await page.locator('#clip-enabled').uncheck();
  });
});
