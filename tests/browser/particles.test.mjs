// End-to-end, point sets (issue 25): a scene's own particles (a CSV with ids, two time steps
// and a value per particle) from a real server, drawn by the page as world-sized sprites and
// merged by depth with the server's surface both ways. The surface: the rotation field's
// velocity[0] = -y at iso 0.05, the plane y = -0.05 (as in tracers.test.mjs); the camera is
// on the +y side, so particles at y = 0.4 are in front of it, those at y = -0.5 behind.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, missingPrerequisite, openClient, startBrowser, startServer, writeRotationPlaneScene } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 400;
const near = (a, b, tol) => a.every((v, i) => Math.abs(v - b[i]) <= tol);

// Rows: id, time, x, y, z, temp. Ids 0-7 in front of the plane, 8-15 behind it (both steps
// alike); 16 moves between the steps (temp 0 -> 100); 17 exists only at time 0.
function particlesCsv() {
  const rows = ['id,time,x,y,z,temp'];
  for (const t of [0, 1]) {
    for (let i = 0; i < 16; ++i) {
      const x = -0.6 + 0.4 * (i % 4), z = (i < 8 ? -0.45 : -0.25) + 0.5 * Math.floor((i % 8) / 4);
      rows.push([i, t, x, i < 8 ? 0.4 : -0.5, z, 10 + 5 * i].join(','));
    }
    rows.push([16, t, t ? 0.5 : -0.5, 0.3, t ? 0.3 : 0.0, t ? 100 : 0].join(','));
    if (t === 0) rows.push([17, 0, 0.0, 0.35, 0.7, 50].join(','));
  }
  return rows.join('\n') + '\n';
}

describe('particles in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenes;

  before(async () => {
    shots = artifactsDir();
    console.log(`# screenshots in ${shots}`);
    scenes = mkdtempSync(join(tmpdir(), 'raystream-e2e-particles-'));
    writeFileSync(join(scenes, 'dots.csv'), particlesCsv());
    writeRotationPlaneScene(scenes, 'dots', {
      particles: [{ data: 'dots.csv', color_by: 'temp', colormap: 'viridis', window: [0, 100], radius: 0.045 }],
    });
    server = await startServer({ scenes_dir: scenes });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=dots`);
    await page.evaluate(() => window.raystream.setOverlay({ showBox: false, showAxes: false }));
    await page.waitForFunction(() => window.raystream.state.pointSets?.sets[0]?.drawn === 18, null, { timeout: 30000 });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scenes) rmSync(scenes, { recursive: true, force: true });
  });

  // Each particle's centre projected, probed: local depth, server depth, final colour.
  const probeParticles = () => page.evaluate(() => {
    const rs = window.raystream;
    const p = rs.particlePositions(0), v = rs.particleValues(0);
    const pts = [], meta = [];
    for (let i = 0; i < p.length / 3; ++i) {
      const w = [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
      if (Number.isNaN(w[0])) { meta.push({ i, hidden: true }); continue; }
      const s = rs.project(w);
      pts.push([Math.floor(s[0]), Math.floor(s[1])]);
      const value = v ? v[i] : NaN;
      meta.push({ i, world: w, value, linear: rs.linearDepth(w), color: rs.particleColor(0, value).map((c) => Math.round(255 * c)) });
    }
    const shown = meta.filter((m) => !m.hidden);
    const probes = rs.probeMany(pts);
    return { shown: shown.map((m, k) => ({ ...m, ...probes[k] })), hidden: meta.filter((m) => m.hidden).map((m) => m.i) };
  });

  it('draws each particle where it projects, in its colour, in front of and behind the surface', async () => {
    const st = await page.evaluate(() => window.raystream.state);
    assert.equal(st.pointSets.sets[0].count, 18);
    assert.equal(st.pointSets.sets[0].steps, 2);
    await page.evaluate(() => window.raystream.requestFrame(true));
    await page.waitForTimeout(500);
    await page.screenshot({ path: join(shots, 'particles.png') });
    const { shown } = await probeParticles();
    assert.equal(shown.length, 18);
    let front = 0, back = 0;
    for (const q of shown) {
      // The sprite at its centre pixel: the particle's own depth (flat sprites) and colour
      // (the sphere shading is 1 at the centre, within a pixel of it above 0.98).
      assert.ok(Math.abs(q.local.depth - q.linear) < 0.01 * q.linear, `particle ${q.i}: local depth ${q.local.depth}, its own ${q.linear}`);
      assert.ok(near(q.local.rgba.slice(0, 3), q.color, 8), `particle ${q.i}: drawn ${q.local.rgba}, colour map ${q.color}`);
      assert.ok(q.server && Number.isFinite(q.server.depth), `the plane lies behind every pixel probed (particle ${q.i})`);
      if (q.world[1] > 0) {
        front++;
        assert.ok(q.local.depth < q.server.depth, `particle ${q.i} at y = ${q.world[1]} is nearer than the plane`);
        assert.ok(near(q.final.slice(0, 3), q.local.rgba.slice(0, 3), 3), `in front, particle ${q.i}: final ${q.final}, sprite ${q.local.rgba}`);
      } else {
        back++;
        assert.ok(q.local.depth > q.server.depth, `particle ${q.i} at y = ${q.world[1]} is farther than the plane`);
        assert.ok(near(q.final.slice(0, 3), q.server.rgba.slice(0, 3), 3), `behind, particle ${q.i}: final ${q.final}, plane ${q.server.rgba}`);
      }
    }
    assert.equal(front, 10);
    assert.equal(back, 8);
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });

  it('blends positions and values between time steps; a particle missing from a step hides', async () => {
    await page.evaluate(() => window.raystream.setParticleTime(0.5));
    await page.waitForTimeout(300);
    const mid = await probeParticles();
    await page.screenshot({ path: join(shots, 'particles-t0.5.png') });
    const mover = mid.shown.find((q) => Math.abs(q.world[0]) < 0.01 && Math.abs(q.world[1] - 0.3) < 1e-3);
    assert.ok(mover, 'the moving particle at the midpoint of its steps (0, 0.3, 0.15)');
    assert.ok(near(mover.world, [0, 0.3, 0.15], 2e-4), `midpoint ${mover.world}`);
    assert.ok(Math.abs(mover.value - 50) < 0.01, `its value blended to ${mover.value}`);
    assert.ok(Math.abs(mover.local.depth - mover.linear) < 0.01 * mover.linear, `drawn at its blended depth: ${mover.local.depth} vs ${mover.linear}`);
    assert.ok(near(mover.final.slice(0, 3), mover.color, 8), `in its blended colour: ${mover.final} vs ${mover.color}`);
    // Id 17 is only in step 0: shown up to the middle of the interval, hidden after.
    assert.equal(mid.hidden.length, 1);
    await page.evaluate(() => window.raystream.setParticleTime(0.25));
    const early = await probeParticles();
    assert.equal(early.hidden.length, 0);
    const lone = early.shown.find((q) => Math.abs(q.world[2] - 0.7) < 1e-3);
    assert.ok(lone && Number.isFinite(lone.local.depth), 'the particle of step 0 drawn at t = 0.25');
    await page.evaluate(() => window.raystream.setParticleTime(1));
    const gone = await page.evaluate((at) => window.raystream.probe(...at), [lone.x, lone.y]);
    assert.ok(!(gone.local.depth < lone.linear * 1.01), `nothing drawn where it was at t = 1 (local depth ${gone.local.depth})`);
  });

  it('plays the steps, caps the count by the level of detail, and colours from the panel', async () => {
    await page.evaluate(() => window.raystream.setParticleTime(0));
    await page.locator('#particle-play').click();
    await page.waitForTimeout(400);
    const playing = await page.evaluate(() => window.raystream.state.pointSets);
    await page.screenshot({ path: join(shots, 'particles-playing.png') });
    assert.equal(playing.playing, true);
    await page.waitForFunction(() => window.raystream.state.pointSets.time > 0.2, null, { timeout: 10000 });
    await page.locator('#particle-play').click();
    assert.equal((await page.evaluate(() => window.raystream.state.pointSets)).playing, false);
    assert.match(await page.textContent('#particle-status'), /of 18 drawn.*2 of 2 steps here.*uint16, position error <= /);
    // A level of detail: the first 6 of the set's order.
    await page.evaluate(() => window.raystream.setParticleLod(6));
    await page.waitForFunction(() => window.raystream.state.pointSets.sets[0].drawn === 6, null, { timeout: 5000 });
    await page.evaluate(() => window.raystream.setParticleLod(Infinity));
    // One colour: the set's colour (the default, no attribute).
    await page.evaluate(() => window.raystream.setParticleTime(0));
    await page.locator('#particle-color-by').selectOption('');
    await page.waitForFunction(() => window.raystream.state.pointSets.sets[0].colorBy === '' && window.raystream.state.pointSets.sets[0].drawn === 18, null, { timeout: 10000 });
    await page.waitForTimeout(200);
    const { shown } = await probeParticles();
    const frontOne = shown.find((q) => q.world[1] > 0.35 && Math.abs(q.world[2] - 0.7) > 0.01);
    const expected = await page.evaluate(() => window.raystream.particleColor(0, 0).map((c) => Math.round(255 * c)));
    assert.ok(near(frontOne.final.slice(0, 3), expected, 8), `one colour: ${frontOne.final} vs ${expected}`);
    // Back to temp: only the values travel (positions: false); the colours follow them.
    await page.locator('#particle-color-by').selectOption('temp');
    await page.waitForFunction(() => window.raystream.particleValues(0) !== null, null, { timeout: 10000 });
    const info = await page.evaluate(() => window.raystream.state.particlesInfo[0]);
    assert.equal(info.positions, false);
    assert.equal(info.bytes, 64 + 2 * 18);
    await page.waitForTimeout(200);
    const again = await probeParticles();
    for (const q of again.shown.filter((x) => x.world[1] > 0)) {
      assert.ok(near(q.final.slice(0, 3), q.color, 8), `particle ${q.i} back in its colour: ${q.final} vs ${q.color}`);
    }
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });
});
