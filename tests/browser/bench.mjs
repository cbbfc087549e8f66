// Browser client benchmark: prints numbers, asserts nothing. Run: cd web && npm run bench
// (needs build/bin/raystream, web/dist, /usr/bin/chromium, mricron-data).
// `npm run bench -- motion [--seconds 20] [--modes iso,mip] [--out DIR] [--target-fps F]`
// measures the picture during motion instead (motion_bench.mjs); `npm run bench -- particles`
// the scene's own particles, 100 k and 1 M (particles_bench.mjs).
// The page and the server share the machine's cores; WebGL is whatever the browser has
// (headless Debian Chromium: SwiftShader, a CPU rasterizer).
//
// Default scene (MRI brain, iso 50), 512x512 viewport. After a warm-up:
//  [1] frames shown: the camera orbits every animation frame for BENCH_SECONDS (12);
//      of the frames the server sent in that window, how many the page displayed; the
//      client's cost per frame (decode on the main thread, decode in the worker, upload,
//      merge pass by GPU timer query), median and p95;
//  [2] full frames: BENCH_STEPS (30) camera steps, each waiting for its full-resolution
//      frame: the same costs per full frame (first shown by the exact merge pass), and
//      the latency from set_camera to the frame on screen;
//  [3] the passes alone, server idle, synchronous (median of 9 x 10 passes): exact merge,
//      reprojection, a whole draw; one full frame's tiles replayed through the decoders;
//  [4] particles: animation fps with 1 000 000 particles (and fewer), camera still.
// BENCH_DECODE=main decodes on the main thread instead of the worker (comparison).
import os from 'node:os';
import { execFileSync } from 'node:child_process';
import { median, missingPrerequisite, openClient, percentile, startBrowser, startServer, chromiumPath } from './lib.mjs';

if (process.argv[2] === 'particles') {
  const { runParticlesBench } = await import('./particles_bench.mjs');
  await runParticlesBench(process.argv.slice(3));
  await new Promise((r) => process.stdout.write('', r));
  process.exit(0);
}

if (process.argv[2] === 'motion') {
  const { runMotionBench } = await import('./motion_bench.mjs');
  await runMotionBench(process.argv.slice(3));
  await new Promise((r) => process.stdout.write('', r)); // flushed before the exit
  process.exit(0);
}

const kSeconds = Number(process.env.BENCH_SECONDS ?? 12);
const kWarmupSeconds = Number(process.env.BENCH_WARMUP_SECONDS ?? 3);
const kSteps = Number(process.env.BENCH_STEPS ?? 30);
const kDecode = process.env.BENCH_DECODE === 'main' ? 'main' : 'worker';
const kParticleCounts = (process.env.BENCH_PARTICLES ?? '1000000,300000,100000,10000').split(',').map(Number).filter((n) => n > 0);

const missing = missingPrerequisite();
if (missing) {
  console.log(`bench skipped: ${missing}`);
  process.exit(0);
}

const fmt = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : String(v));
function cpuModel() {
  try {
    const m = /^Model name:\s*(.+)$/m.exec(execFileSync('lscpu', { encoding: 'utf8' }));
    if (m) return m[1].trim();
  } catch { /* fall back to Node's view */ }
  return os.cpus()[0]?.model ?? 'unknown CPU';
}
let chromiumVersion = 'unknown';
try { chromiumVersion = execFileSync(chromiumPath, ['--version'], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] }).trim(); } catch { /* printed as unknown */ }
console.log(`machine: ${cpuModel()}, ${os.cpus().length} cores, ${Math.round(os.totalmem() / 2 ** 30)} GiB; ${chromiumVersion}; node ${process.version}`);

/** "median m  p95 p" of the defined, finite values. */
function stat(values, d = 2) {
  const v = values.filter((x) => x !== undefined && Number.isFinite(x));
  return v.length ? `median ${fmt(median(v), d)}  p95 ${fmt(percentile(v, 95), d)}` : 'n/a';
}
const line = (name, values, unit = 'ms') => console.log(`    ${name.padEnd(40)} ${stat(values)} ${unit}`);

/** The per-frame cost lines of a set of frame records. */
function costLines(recs) {
  line('decode, main thread', recs.map((r) => r.decodeMs));
  line('decode, worker (off the main thread)', recs.map((r) => r.workerDecodeMs));
  line('upload (texSubImage2D per tile)', recs.map((r) => r.uploadMs));
  line('merge pass (GPU timer query)', recs.map((r) => r.mergeMs));
  line('decode + upload + merge (main thread)', recs.map((r) => r.decodeMs + r.uploadMs + r.mergeMs));
  line('  the same + worker decode', recs.map((r) => r.decodeMs + r.workerDecodeMs + r.uploadMs + r.mergeMs));
  line('decode wall (first tile in -> all decoded)', recs.map((r) => r.decodeWallMs));
  line('wait for a displayed frame', recs.map((r) => r.waitMs));
  const kinds = {};
  for (const r of recs) kinds[r.mergeKind ?? '?'] = (kinds[r.mergeKind ?? '?'] ?? 0) + 1;
  console.log(`    tiles per frame: median ${median(recs.map((r) => r.tiles))}; first shown by: ${Object.entries(kinds).map(([k, n]) => `${k} ${n}`).join(', ')}`);
}

const server = await startServer();
const browser = await startBrowser();
const { page } = browser;
try {
  await openClient(page, server.url, `size=512x512&gputimer=1${kDecode === 'main' ? '&decode=main' : ''}`);
  const info = await page.evaluate(() => {
    const gl = document.createElement('canvas').getContext('webgl2');
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    return {
      renderer: ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER),
      timer: !!gl.getExtension('EXT_disjoint_timer_query_webgl2'),
      decoder: window.raystream.app.decodeOn,
    };
  });
  console.log(`WebGL: ${info.renderer}; GPU timer queries: ${info.timer ? 'yes' : 'no (merge = CPU time of the calls)'}; tiles decoded in: ${info.decoder === 'worker' ? 'the session worker (socket there too)' : 'the main thread'}`);
  console.log(`default scene, 512x512, warm-up ${kWarmupSeconds} s; server ${server.url}`);

  // [1] Continuous orbit: a warm-up, then the measured window.
  const run = await page.evaluate(async ({ seconds, warmup }) => {
    const rs = window.raystream;
    const orbitFor = (s) => new Promise((resolve) => {
      const t0 = performance.now();
      let ticks = 0;
      const step = () => {
        rs.orbit(0.01, 0);
        ticks++;
        if (performance.now() - t0 < s * 1000) requestAnimationFrame(step); else resolve(ticks);
      };
      requestAnimationFrame(step);
    });
    await orbitFor(warmup);
    const r0 = rs.stats.framesReceived, seq0 = rs.state.seq, bytes0 = rs.bytesReceived, draws0 = rs.draws;
    const t0 = performance.now();
    const ticks = await orbitFor(seconds);
    const t1 = performance.now();
    const received = rs.stats.framesReceived - r0;
    const bytes = rs.bytesReceived - bytes0;
    const draws = rs.draws - draws0;
    // The frames in flight arrive and are shown; the camera rests.
    await new Promise((r) => setTimeout(r, 1500));
    const records = rs.records.filter((r) => r.arrivedAt >= t0 && r.arrivedAt < t1);
    return { elapsed: (t1 - t0) / 1000, ticks, draws, cameras: rs.state.seq - seq0, received, bytes, records };
  }, { seconds: kSeconds, warmup: kWarmupSeconds });
  const recs = run.records;
  const shown = recs.filter((r) => r.displayed).length;
  const coarse = recs.filter((r) => r.quality === 'coarse').length;
  console.log(`\n[1] continuous orbit, ${fmt(run.elapsed, 1)} s: ${run.ticks} animation frames (${fmt(run.ticks / run.elapsed, 1)} fps), ${run.draws} draws, ${run.cameras} set_camera sent`);
  console.log(`    server frames received ${run.received} (${recs.length} committed, ${coarse} coarse), displayed ${shown}: ${fmt((100 * shown) / Math.max(1, recs.length), 1)} % shown;` +
    ` ${fmt(run.received / run.elapsed, 1)} frames/s, ${fmt(run.bytes / run.elapsed / 1024, 0)} KiB/s`);
  line('latency set_camera -> frame committed', recs.map((r) => r.latencyMs));
  line('server render', recs.map((r) => r.renderMs));
  costLines(recs);

  // [2] Camera steps, each waiting for its full frame.
  const steps = await page.evaluate(async (n) => {
    const rs = window.raystream;
    const out = [];
    for (let i = 0; i < n; ++i) {
      rs.orbit(0.08, 0);
      await new Promise((r) => requestAnimationFrame(r)); // set_camera goes out in the frame loop
      const seq = rs.state.seq;
      const f = await rs.waitForFrame(`f.seq === ${seq} && f.quality === 'full'`, 30000);
      await new Promise((r) => setTimeout(r, 150)); // drawn, GPU timer result polled
      const rec = rs.records.find((r) => r.frame === f.frame);
      if (rec) out.push(rec);
    }
    return out;
  }, kSteps);
  console.log(`\n[2] ${steps.length} camera steps, each with its full 512x512 frame (progressive: a coarse frame first)`);
  line('latency set_camera -> full frame committed', steps.map((r) => r.latencyMs));
  line('server render', steps.map((r) => r.renderMs));
  costLines(steps);

  // [3] The passes alone, the server idle; a full frame's tiles replayed.
  const passes = await page.evaluate(async () => {
    const rs = window.raystream;
    rs.keepTiles(true);
    const p = rs.waitForFrame("f.quality === 'full'", 30000);
    rs.requestFrame(true);
    await p;
    await new Promise((r) => setTimeout(r, 800));
    rs.app.stop();
    const t = rs.timePasses(9, 10);
    rs.app.start();
    const replay = await rs.benchDecode(7);
    rs.keepTiles(false);
    return { t, replay };
  });
  const pt = (x) => `median ${fmt(x.median)} (min ${fmt(x.min)}, max ${fmt(x.max)}) ms`;
  console.log('\n[3] passes alone, server idle (synchronous; median of 9 x 10)');
  console.log(`    exact merge pass                         ${pt(passes.t.merge)}`);
  console.log(`    reprojection pass                        ${pt(passes.t.reproject)}`);
  console.log(`    whole draw (clear, merge, box, axes, bars) ${pt(passes.t.draw)}`);
  const r = passes.replay;
    console.log(`    one full frame replayed on the main thread (${r.tiles} tiles, median of 7): whole decode ${fmt(r.full)} ms wall;` +
    ` depth alone: fflate ${fmt(r.depthSync)} ms, DecompressionStream ${fmt(r.depthStream)} ms; images alone ${fmt(r.color)} ms wall`);

  // [4] Particles.
  console.log('\n[4] particles (iso mode, camera still; requestAnimationFrame fps over 4 s)');
  for (const n of kParticleCounts) {
    const p = await page.evaluate(async (count) => {
      const rs = window.raystream;
      rs.setParticles(count);
      await new Promise((res) => setTimeout(res, 1500));
      const d0 = rs.draws;
      const t0 = performance.now();
      await new Promise((res) => setTimeout(res, 4000));
      const fps = (rs.draws - d0) / ((performance.now() - t0) / 1000);
      rs.setAnimate(false);
      const stepMs = rs.timeSteps(5);
      const drawMs = rs.timeDraws(5);
      rs.setAnimate(true);
      return { fps, stepMs, drawMs };
    }, n);
    console.log(`    ${String(n).padStart(8)} particles: ${fmt(p.fps, 1)} fps; advection step ${fmt(p.stepMs, 1)} ms, draw (whole picture) ${fmt(p.drawMs, 1)} ms`);
  }
  await page.evaluate(() => window.raystream.setParticles(0));
} finally {
  await browser.close();
  await server.stop();
}
