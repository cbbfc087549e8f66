// Browser benchmark of the scene's own particles (issue 25); prints numbers, asserts nothing.
//   cd web && npm run bench -- particles [--counts 100000,1000000] [--steps 4] [--seconds 10]
// Per count N: tests/data/make_particles.py writes N particles swirling round the MRI brain
// over --steps steps (a VTK file series, 3 % of the particles missing per step); a real server
// serves the brain (iso 50) with them; headless Chromium at ?size=512x512 draws them (point
// sprites, colour by speed) over the server's frames. Measured:
//  [a] at rest: ms per whole picture with all N drawn (timeDraws: the GPU work included), and
//      without particles (the server's picture, the merge);
//  [b] orbit: a circular mouse drag for --seconds: pictures drawn per second (the page redraws
//      per camera change, the server's coarse frames behind), the particles drawn per picture
//      (the level of detail, median), and the server frames shown per second;
//  [c] playback: camera still, the steps playing at 8 steps/s (positions blended): pictures per
//      second and particles drawn;
//  [d] the download: bytes per step, the 16-bit encoding's position error (world units and
//      pixels at this view), time to the first picture with particles after the page load.
import { execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import { join } from 'node:path';
import { median, missingPrerequisite, openClient, repoRoot, startBrowser, startServer } from './lib.mjs';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const fmt = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : String(v));

function parseArgs(argv) {
  const o = { counts: [100000, 1000000], steps: 4, seconds: 10 };
  for (let i = 0; i < argv.length; i += 2) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--counts') o.counts = v.split(',').map(Number).filter((n) => n > 0);
    else if (k === '--steps') o.steps = Number(v);
    else if (k === '--seconds') o.seconds = Number(v);
    else throw new Error(`unknown option ${k} (--counts a,b, --steps T, --seconds S)`);
  }
  return o;
}

async function orbit(page, seconds) {
  const box = await page.locator('canvas').first().boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2, r = 128;
  await page.mouse.move(cx + r, cy);
  await page.mouse.down();
  const before = await page.evaluate(() => ({ draws: window.raystream.draws, shown: window.raystream.stats.framesDisplayed, t: performance.now() }));
  const drawn = [];
  const t0 = Date.now();
  let k = 0;
  while (Date.now() - t0 < seconds * 1000) {
    const a = (2 * Math.PI * (Date.now() - t0)) / 4000;
    await page.mouse.move(cx + r * Math.cos(a), cy + r * Math.sin(a));
    if (++k % 10 === 0) drawn.push(await page.evaluate(() => window.raystream.state.pointSets.sets[0].drawn));
    await sleep(16);
  }
  const after = await page.evaluate(() => ({ draws: window.raystream.draws, shown: window.raystream.stats.framesDisplayed, t: performance.now() }));
  await page.mouse.up();
  const s = (after.t - before.t) / 1000;
  return { fps: (after.draws - before.draws) / s, serverFps: (after.shown - before.shown) / s, drawn: median(drawn) };
}

export async function runParticlesBench(argv) {
  const o = parseArgs(argv);
  const missing = missingPrerequisite();
  if (missing) return console.log(`bench skipped: ${missing}`);
  const cpu = os.cpus()[0]?.model ?? 'unknown CPU';
  console.log(`particles bench: ${cpu}, ${os.cpus().length} cores; 512x512, MRI brain iso 50 behind; counts ${o.counts.join(', ')}, ${o.steps} steps`);
  for (const n of o.counts) {
    const dir = mkdtempSync(join(os.tmpdir(), 'raystream-particles-bench-'));
    let server, browser;
    try {
      execFileSync('/usr/bin/python3', [join(repoRoot, 'tests', 'data', 'make_particles.py'), join(dir, 'swirl.vtp.series'),
        '--count', String(n), '--steps', String(o.steps), '--box=-75,-107,-69.5,75,77.5,88', '--missing', '0.03']);
      writeFileSync(join(dir, 'bench.json'), JSON.stringify({
        objects: [{ data: '/usr/share/mricron/templates/ch2better.nii.gz', mode: 'iso', iso: 50 }],
        particles: [{ data: 'swirl.vtp.series', color_by: 'speed', radius: 0.5 }],
        camera: { view_direction: [-1.0, 0.6, 0.55], up: [0, 0, 1], distance: 1.25 },
      }));
      server = await startServer({ scenes_dir: dir });
      browser = await startBrowser();
      const page = browser.page;
      const t0 = Date.now();
      await openClient(page, server.url, 'size=512x512&scene=bench');
      await page.evaluate(() => window.raystream.setOverlay({ showBox: false, showAxes: false }));
      await page.waitForFunction((n) => window.raystream.state.pointSets?.sets[0]?.drawn >= 0.9 * n, n, { timeout: 120000, polling: 50 });
      const firstMs = Date.now() - t0;
      await page.waitForFunction(() => window.raystream.state.pointSets.sets[0].loaded.length >= 2, null, { timeout: 120000 });
      await sleep(1000);
      const restMs = await page.evaluate(() => window.raystream.timeDraws(10));
      const baseMs = await page.evaluate(() => { window.raystream.setParticleLod(1); const ms = window.raystream.timeDraws(10); window.raystream.setParticleLod(Infinity); return ms; });
      const info = await page.evaluate(() => {
        const rs = window.raystream;
        const m = rs.state.particlesInfo[0];
        // The error in pixels: world error over the pixel size at the scene centre's depth.
        const b = rs.app.openedMsg.bounds;
        const c = [0, 1, 2].map((a) => (b.min[a] + b.max[a]) / 2);
        const p0 = rs.project(c), p1 = rs.project([c[0] + 1, c[1], c[2]]);
        const pxPerUnit = Math.hypot(p1[0] - p0[0], p1[1] - p0[1]);
        return { bytes: m.bytes, err: Math.max(...m.max_error), px: Math.max(...m.max_error) * pxPerUnit };
      });
      const moving = await orbit(page, o.seconds);
      await sleep(1500);
      await page.evaluate(() => window.raystream.playParticles(true, 8));
      const p0 = await page.evaluate(() => ({ draws: window.raystream.draws, t: performance.now() }));
      const drawn = [];
      for (let k = 0; k < 10; ++k) { await sleep(o.seconds * 100); drawn.push(await page.evaluate(() => window.raystream.state.pointSets.sets[0].drawn)); }
      const p1 = await page.evaluate(() => ({ draws: window.raystream.draws, t: performance.now(), time: window.raystream.state.pointSets.time }));
      await page.evaluate(() => window.raystream.playParticles(false));
      const playFps = (p1.draws - p0.draws) / ((p1.t - p0.t) / 1000);
      console.log(`\n${n.toLocaleString('en')} particles`);
      console.log(`  [a] at rest, all drawn: ${fmt(restMs)} ms per picture (${fmt(1000 / restMs)} fps); the picture without particles ${fmt(baseMs)} ms`);
      console.log(`  [b] orbit: ${fmt(moving.fps)} pictures/s, ${Math.round(moving.drawn).toLocaleString('en')} particles drawn (median), server frames shown ${fmt(moving.serverFps)}/s`);
      console.log(`  [c] playback at 8 steps/s: ${fmt(playFps)} pictures/s, ${Math.round(median(drawn)).toLocaleString('en')} particles drawn (median)`);
      console.log(`  [d] ${(info.bytes / 2 ** 20).toFixed(1)} MiB per step, position error <= ${info.err.toPrecision(2)} world units (${info.px.toPrecision(2)} px); first picture with particles ${firstMs} ms after the page load`);
    } finally {
      await browser?.close();
      await server?.stop();
      rmSync(dir, { recursive: true, force: true });
    }
  }
}
