// Browser client benchmark: prints numbers, asserts nothing. Run: cd web && npm run bench
// (needs build/bin/raystream, web/dist, /usr/bin/chromium, mricron-data).
//
//  1. frames shown: the camera orbits every animation frame for BENCH_SECONDS (default 12)
//     on the default scene at 512x512; counts the frames the server sent and those the
//     page displayed;
//  2. client cost per frame of that run: main-thread decode + upload + merge pass (GPU
//     time by EXT_disjoint_timer_query_webgl2), median and p95 after a warm-up; plus the
//     same tiles replayed through the decoders with the server idle;
//  3. particles: fps of the animated page (static camera) with 1 000 000 particles and
//     smaller counts, and the step / draw times behind it.
import os from 'node:os';
import { execFileSync } from 'node:child_process';
import { median, missingPrerequisite, openClient, percentile, startBrowser, startServer, chromiumPath } from './lib.mjs';

const kSeconds = Number(process.env.BENCH_SECONDS ?? 12);
const kWarmupFrames = 5;

const missing = missingPrerequisite();
if (missing) {
  console.log(`bench skipped: ${missing}`);
  process.exit(0);
}

const fmt = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : String(v));
const cpu = os.cpus()[0]?.model ?? 'unknown CPU';
let chromiumVersion = 'unknown';
try { chromiumVersion = execFileSync(chromiumPath, ['--version'], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] }).trim(); } catch { /* printed as unknown */ }
console.log(`machine: ${cpu}, ${os.cpus().length} cores, ${Math.round(os.totalmem() / 2 ** 30)} GiB; ${chromiumVersion}; node ${process.version}`);

const server = await startServer();
const browser = await startBrowser();
const { page } = browser;
try {
  await openClient(page, server.url, 'size=512x512&gputimer=1');
  const renderer = await page.evaluate(() => {
    const gl = document.createElement('canvas').getContext('webgl2');
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  });
  console.log(`WebGL: ${renderer}`);

  // 1. Continuous orbit.
  const run = await page.evaluate(async (seconds) => {
    const rs = window.raystream;
    const r0 = rs.stats.framesReceived, d0 = rs.stats.framesDisplayed, rec0 = rs.records.length;
    const bytes0 = rs.app.conn.bytesReceived;
    const t0 = performance.now();
    let ticks = 0;
    await new Promise((resolve) => {
      const step = () => {
        rs.orbit(0.01, 0);
        ticks++;
        if (performance.now() - t0 < seconds * 1000) requestAnimationFrame(step); else resolve();
      };
      requestAnimationFrame(step);
    });
    const elapsed = (performance.now() - t0) / 1000;
    // Let the last frame in flight arrive, then stop moving.
    await new Promise((r) => setTimeout(r, 1500));
    return {
      elapsed, ticks, seq: rs.state.seq,
      received: rs.stats.framesReceived - r0, displayed: rs.stats.framesDisplayed - d0,
      records: rs.records.slice(rec0), bytes: rs.app.conn.bytesReceived - bytes0,
    };
  }, kSeconds);
  const recs = run.records.slice(kWarmupFrames);
  const coarse = recs.filter((r) => r.quality === 'coarse').length;
  console.log(`\n[1] orbit ${fmt(run.elapsed, 1)} s, ${run.ticks} animation frames (${fmt(run.ticks / run.elapsed, 1)} fps), ${run.seq} cameras sent`);
  console.log(`    server frames received ${run.received}, displayed ${run.displayed}: ${fmt((100 * run.displayed) / Math.max(1, run.received), 1)} % shown` +
    ` (${coarse} of ${recs.length} measured were coarse), ${fmt(run.received / run.elapsed, 1)} frames/s, ${fmt(run.bytes / run.elapsed / 1024, 0)} KiB/s`);
  const lat = recs.map((r) => r.latencyMs).filter((v) => v !== undefined);
  const renderMs = recs.map((r) => r.renderMs).filter((v) => v !== undefined);
  console.log(`    latency camera -> frame shown: median ${fmt(median(lat), 0)} ms, p95 ${fmt(percentile(lat, 95), 0)} ms; server render median ${fmt(median(renderMs), 1)} ms`);

  // 2. Client cost per frame.
  const withMerge = recs.filter((r) => r.mergeMs !== undefined);
  const total = withMerge.map((r) => r.decodeMs + r.uploadMs + r.mergeMs);
  const line = (name, v) => console.log(`    ${name.padEnd(34)} median ${fmt(median(v))}  p95 ${fmt(percentile(v, 95))} ms`);
  console.log(`\n[2] client cost per frame (${withMerge.length} frames, after ${kWarmupFrames} warm-up frames; server rendering on the same 2 cores)`);
  line('decode (main thread)', withMerge.map((r) => r.decodeMs));
  line('upload (texSubImage2D calls)', withMerge.map((r) => r.uploadMs));
  line('merge pass (GPU timer)', withMerge.map((r) => r.mergeMs));
  line('decode + upload + merge', total);
  line('decode wall (incl. image decode)', withMerge.map((r) => r.decodeWallMs));
  line('last tile -> frame committed', withMerge.map((r) => r.afterLastTileMs));
  const tilesPerFrame = withMerge.map((r) => r.tiles);
  console.log(`    tiles per frame: median ${median(tilesPerFrame)}`);

  // Replay of a full frame's tiles with the server idle.
  const replay = await page.evaluate(async () => {
    const rs = window.raystream;
    const p = rs.waitForFrame('true', 30000);
    rs.requestFrame(true);
    await p;
    await new Promise((r) => setTimeout(r, 500));
    return rs.benchDecode(7);
  });
  console.log(`    replay of one full frame (${replay.tiles} tiles, server idle), median of 7: all decodes ${fmt(replay.full)} ms wall;` +
    ` depth fflate ${fmt(replay.depthSync)} ms, depth DecompressionStream ${fmt(replay.depthStream)} ms, images ${fmt(replay.color)} ms wall`);

  // 3. Particles.
  console.log('\n[3] particles (iso mode, camera still; fps of requestAnimationFrame over 4 s)');
  for (const n of [1000000, 300000, 100000, 30000, 10000]) {
    const r = await page.evaluate(async (count) => {
      const rs = window.raystream;
      rs.setParticles(count);
      await new Promise((res) => setTimeout(res, 1500));
      const t0 = performance.now();
      let frames = 0;
      await new Promise((resolve) => {
        const tick = () => { frames++; if (performance.now() - t0 < 4000) requestAnimationFrame(tick); else resolve(); };
        requestAnimationFrame(tick);
      });
      const fps = frames / ((performance.now() - t0) / 1000);
      rs.setAnimate(false);
      const stepMs = rs.timeSteps(5);
      const drawMs = rs.timeDraws(5);
      rs.setAnimate(true);
      return { fps, stepMs, drawMs };
    }, n);
    console.log(`    ${String(n).padStart(8)} particles: ${fmt(r.fps, 1)} fps; advection step ${fmt(r.stepMs, 1)} ms, draw (whole picture) ${fmt(r.drawMs, 1)} ms`);
  }
  await page.evaluate(() => window.raystream.setParticles(0));
} finally {
  await browser.close();
  await server.stop();
}
