// Browser benchmark of the picture during motion (issue 16); prints numbers, asserts nothing.
//   cd web && npm run bench -- motion [--seconds 20] [--modes iso,mip] [--out DIR]
//                                     [--target-fps F] [--reps 10] [--scene NAME]
// A real server and headless Chromium at ?size=512x512 on the default scene (MRI brain; or
// --scene NAME of configs/scenes, e.g. casting with --modes opaque,casting),
// overlays and particles off, per mode:
//  (a) a circular mouse drag (radius 128 px, one turn per 4 s, page.mouse.move at display
//      rate) for --seconds: pictures drawn per second and server frames received /
//      committed / displayed per second; every 0.5 s the picture drawn then is kept, and the
//      shown server frame at its own camera when it is coarse; afterwards each kept camera
//      is shown at rest (pinned) and its full-quality frame compared with what was drawn:
//      completeness (object pixels drawn / object pixels of the full frame) and PSNR over
//      the object pixels of either; the coarse frames' PSNR against the full frame of their
//      own camera the same way. Some of the pictures drawn during the drag are written as
//      PNG to --out (default: a new temporary folder);
//  (b) one small move (12 px after a 1 s pause) to the first displayed server frame of the
//      new camera, median of --reps;
//  (c) release (mouse up after a short drag) to the full-quality frame displayed, median;
//  (d) first image after a page load, warm (the server has the scene's trees already).
// The server runs with configs/server.json's stream settings (target_fps 30, refine_after_ms
// 60: what `./setup.sh run` serves); --target-fps overrides target_fps.
import { mkdirSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import { join, resolve } from 'node:path';
import { median, missingPrerequisite, openClient, percentile, repoRoot, startBrowser, startServer } from './lib.mjs';

const kSemiTransparent = ['mip', 'volume', 'xray', 'average', 'casting'];
const kSize = 512;
const kDisplayMs = 1000 / 60;

function parseArgs(argv) {
  const o = { seconds: 20, modes: ['iso', 'mip'], out: null, targetFps: null, reps: 10, sampleEvery: 0.5, radius: 128, periodS: 4, scene: null };
  for (let i = 0; i < argv.length; ++i) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--seconds') o.seconds = Number(v);
    else if (k === '--modes') o.modes = v.split(',').filter(Boolean);
    else if (k === '--out') o.out = v;
    else if (k === '--target-fps') o.targetFps = Number(v);
    else if (k === '--reps') o.reps = Number(v);
    else if (k === '--scene') o.scene = v;
    else throw new Error(`unknown option ${k} (--seconds N, --modes a,b, --out DIR, --target-fps F, --reps N, --scene NAME)`);
    i++;
  }
  return o;
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const fmt = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : String(v));
const stat = (v, d = 1) => (v.length ? `${fmt(median(v), d)} (p5 ${fmt(percentile(v, 5), d)}, min ${fmt(Math.min(...v), d)})` : 'n/a');

/** Until the page shows the full frame of its newest camera (with its bound if semi). */
async function waitResting(page, semi, timeout = 60000) {
  await page.waitForFunction((semi) => {
    const rs = window.raystream;
    const f = rs.lastFrame;
    return f && f.quality === 'full' && f.seq === rs.state.seq && (!semi || f.depth_bound) && rs.app.pipeline.readyFrames === 0;
  }, semi, { timeout, polling: 20 });
}

async function setMode(page, mode) {
  const semi = kSemiTransparent.includes(mode);
  const f0 = await page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);
  await page.evaluate((m) => window.raystream.setParams({ mode: m }), mode);
  await page.waitForFunction((f0) => (window.raystream.lastFrame?.frame ?? -1) > f0, f0, { timeout: 60000 });
  await waitResting(page, semi);
  await sleep(300);
  await waitResting(page, semi);
}

async function writePng(dir, name, dataUrl) {
  writeFileSync(join(dir, name), Buffer.from(dataUrl.split(',')[1], 'base64'));
}

/** (a) The circular drag with its samples, then each sample's camera at rest. */
async function dragRun(page, box, mode, o, outDir) {
  const semi = kSemiTransparent.includes(mode);
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  await page.mouse.move(cx + o.radius, cy);
  await page.mouse.down();
  await page.evaluate((everyMs) => {
    const rs = window.raystream;
    const st = {
      samples: [], t0: performance.now(), draws0: rs.draws, received0: rs.stats.framesReceived,
      committed0: rs.app.pipeline.framesCommitted, displayed0: rs.stats.framesDisplayed, seq0: rs.state.seq, scales: {},
      records0: rs.records.length,
    };
    window.__drag = st;
    st.timer = setInterval(() => {
      const i = st.samples.length;
      const drawn = rs.snapshot(`s${i}`);
      const f = drawn.frame;
      const sample = {
        i, t: performance.now() - st.t0, objectPixels: drawn.objectPixels, drawKind: drawn.drawKind, view: drawn.view,
        frame: f && { seq: f.seq, quality: f.quality, scale: f.scale, width: f.width, height: f.height, estimated_error: f.estimated_error, chosen: f.chosen },
      };
      if (f && f.quality !== 'full') {
        const c = rs.snapshot(`c${i}`, undefined, { frameCamera: true });
        sample.coarse = { objectPixels: c.objectPixels, view: c.view };
      }
      st.samples.push(sample);
    }, everyMs);
  }, o.sampleEvery * 1000);
  const t0 = Date.now();
  let moves = 0;
  for (;;) {
    const t = Date.now() - t0;
    if (t >= o.seconds * 1000) break;
    const a = (2 * Math.PI * t) / (o.periodS * 1000);
    await page.mouse.move(cx + o.radius * Math.cos(a), cy + o.radius * Math.sin(a));
    moves++;
    const next = Math.ceil((Date.now() - t0 + 1) / kDisplayMs) * kDisplayMs;
    await sleep(Math.max(0, t0 + next - Date.now()));
  }
  const drag = await page.evaluate(() => {
    const rs = window.raystream;
    const st = window.__drag;
    clearInterval(st.timer);
    const elapsedS = (performance.now() - st.t0) / 1000;
    const recs = rs.records.slice(st.records0);
    const scales = {};
    for (const r of recs) scales[r.quality] = (scales[r.quality] ?? 0) + 1;
    return {
      elapsedS, draws: rs.draws - st.draws0, received: rs.stats.framesReceived - st.received0,
      committed: rs.app.pipeline.framesCommitted - st.committed0, displayed: rs.stats.framesDisplayed - st.displayed0,
      cameras: rs.state.seq - st.seq0, samples: st.samples, qualities: scales,
      latency: recs.map((r) => r.latencyMs).filter((x) => x !== undefined),
    };
  });
  await page.mouse.up();
  drag.moves = moves;
  // Pictures drawn during the drag, as a person saw them: a few as PNG.
  for (const s of drag.samples.filter((_, k) => k % 5 === 2)) {
    await writePng(outDir, `drag_${mode}_${String(s.i).padStart(2, '0')}_${s.frame?.quality ?? 'none'}.png`, await page.evaluate((n) => window.raystream.picturePng(n), `s${s.i}`));
  }
  // Each sample's camera (and its coarse frame's) at rest: the full frame to compare with.
  const restAt = async (view, name) => {
    await page.evaluate((v) => window.raystream.pinCamera(v.modelview, v.projection), view);
    await page.waitForFunction(() => window.raystream.drawnView && window.raystream.state.seq > 0, null, { timeout: 10000 });
    await sleep(20);
    await waitResting(page, semi);
    return page.evaluate((n) => window.raystream.snapshot(n), name);
  };
  for (const s of drag.samples) {
    if (!s.view) continue;
    const full = await restAt(s.view, `f${s.i}`);
    s.full = { objectPixels: full.objectPixels, seq: full.frame.seq };
    s.vsFull = await page.evaluate((i) => window.raystream.comparePictures(`s${i}`, `f${i}`), s.i);
    if (s.coarse) {
      await restAt(s.coarse.view, `fc${s.i}`);
      s.coarse.vsFull = await page.evaluate((i) => window.raystream.comparePictures(`c${i}`, `fc${i}`), s.i);
    }
    await page.evaluate((i) => { for (const n of [`s${i}`, `f${i}`, `c${i}`, `fc${i}`]) window.raystream.dropPicture(n); }, s.i);
  }
  await page.evaluate(() => window.raystream.dropPictures());
  return drag;
}

/** (b) A 12 px move after a 1 s pause: ms to the first displayed frame of the new camera. */
async function smallMoves(page, box, mode, reps) {
  const semi = kSemiTransparent.includes(mode);
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  const out = [];
  for (let r = 0; r < reps; ++r) {
    await waitResting(page, semi);
    await sleep(1000);
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.evaluate(() => {
      const rs = window.raystream;
      const seq0 = rs.state.seq;
      window.__move = null;
      rs.app.canvas.addEventListener('pointermove', () => { window.__move = { t: performance.now(), seq0 }; }, { once: true });
    });
    await page.mouse.move(cx + 12, cy);
    await page.mouse.up();
    out.push(await page.evaluate(async () => {
      const rs = window.raystream;
      for (;;) {
        const m = window.__move;
        const rec = m && rs.records.find((x) => x.seq > m.seq0 && x.displayed);
        if (rec) return { ms: rec.committedAt - m.t, quality: rec.quality };
        await new Promise((res) => setTimeout(res, 5));
      }
    }));
  }
  return out;
}

/** (c) Mouse up after a short drag: ms to the full-quality frame of the last camera shown. */
async function releases(page, box, mode, reps) {
  const semi = kSemiTransparent.includes(mode);
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  const out = [];
  for (let r = 0; r < reps; ++r) {
    await waitResting(page, semi);
    await sleep(500);
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let k = 1; k <= 10; ++k) {
      await page.mouse.move(cx + 8 * k * (r % 2 ? -1 : 1), cy + 2 * k);
      await sleep(kDisplayMs);
    }
    await page.evaluate(() => {
      window.__up = null;
      window.raystream.app.canvas.addEventListener('pointerup', () => { window.__up = performance.now(); }, { once: true });
    });
    await page.mouse.up();
    await sleep(50);
    await waitResting(page, semi);
    out.push(await page.evaluate(() => {
      const rs = window.raystream;
      const f = rs.lastFrame;
      const rec = rs.records.find((x) => x.frame === f.frame);
      return { ms: rec.committedAt - window.__up, seq: f.seq };
    }));
  }
  return out;
}

/** (d) Page loads (warm server): ms from navigation to the first frame and the first full one shown. */
async function pageLoads(page, url, reps) {
  const out = [];
  for (let r = 0; r < reps; ++r) {
    await page.goto(`${url}/?size=${kSize}x${kSize}`);
    out.push(await page.evaluate(async () => {
      for (;;) {
        const recs = window.raystream?.records ?? [];
        const first = recs.find((x) => x.displayed);
        const full = recs.find((x) => x.displayed && x.quality === 'full');
        if (first && full) return { firstMs: first.committedAt, firstQuality: first.quality, fullMs: full.committedAt };
        await new Promise((res) => setTimeout(res, 10));
      }
    }));
  }
  return out;
}

export async function runMotionBench(argv) {
  const o = parseArgs(argv);
  const missing = missingPrerequisite();
  if (missing) {
    console.log(`bench skipped: ${missing}`);
    return;
  }
  const outDir = o.out ? resolve(o.out) : mkdtempSync(join(os.tmpdir(), 'raystream-motion-bench-'));
  mkdirSync(outDir, { recursive: true });
  console.log(`motion benchmark: ${os.cpus()[0]?.model ?? 'unknown CPU'}, ${os.cpus().length} cores; scene ${o.scene ?? 'default'} ${kSize}x${kSize};` +
    ` modes ${o.modes.join(', ')}; drag ${o.seconds} s (radius ${o.radius} px, ${o.periodS} s per turn); output in ${outDir}`);
  // The default config's stream settings (configs/server.json: target_fps, refine_after_ms):
  // what a user of `./setup.sh run` gets; --target-fps overrides target_fps.
  const defaults = JSON.parse(readFileSync(join(repoRoot, 'configs', 'server.json'), 'utf8'));
  const server = await startServer({ stream: defaults.stream ?? {} });
  const browser = await startBrowser();
  const { page } = browser;
  const results = { machine: { cpu: os.cpus()[0]?.model, cores: os.cpus().length }, options: o, modes: {} };
  try {
    await openClient(page, server.url, `size=${kSize}x${kSize}${o.scene ? `&scene=${encodeURIComponent(o.scene)}` : ''}`);
    const renderer = await page.evaluate(() => {
      const gl = document.createElement('canvas').getContext('webgl2');
      const ext = gl.getExtension('WEBGL_debug_renderer_info');
      return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    });
    results.machine.webgl = renderer;
    console.log(`WebGL: ${renderer}`);
    await page.evaluate((fps) => {
      const rs = window.raystream;
      rs.setOverlay({ showBox: false, showAxes: false, showColorBar: false, showScaleBar: false });
      rs.setParticles(0);
      if (fps !== null) rs.setStream({ target_fps: fps });
    }, o.targetFps);
    results.stream = await page.evaluate(() => window.raystream.state.stream);
    const box = await page.locator('#view').boundingBox();
    for (const mode of o.modes) {
      await setMode(page, mode);
      console.log(`\n[${mode}]`);
      const drag = await dragRun(page, box, mode, o, outDir);
      const s = drag.samples.filter((x) => x.full);
      const completeness = s.map((x) => (100 * x.objectPixels) / Math.max(1, x.full.objectPixels));
      const psnr = s.map((x) => x.vsFull.psnr).filter(Number.isFinite);
      const coarse = s.filter((x) => x.coarse?.vsFull);
      const coarsePsnr = coarse.map((x) => x.coarse.vsFull.psnr).filter(Number.isFinite);
      const scales = [...new Set(coarse.map((x) => x.frame.scale))].sort((a, b) => a - b);
      const kinds = {};
      for (const x of s) kinds[x.drawKind] = (kinds[x.drawKind] ?? 0) + 1;
      const per = (n) => n / drag.elapsedS;
      console.log(`  (a) drag ${fmt(drag.elapsedS)} s, ${drag.moves} mouse moves, ${drag.cameras} cameras sent: pictures drawn ${fmt(per(drag.draws))}/s;` +
        ` server frames received ${fmt(per(drag.received))}/s, committed ${fmt(per(drag.committed))}/s, displayed ${fmt(per(drag.displayed))}/s` +
        ` (${Object.entries(drag.qualities).map(([k, n]) => `${k} ${n}`).join(', ')}); latency set_camera -> commit median ${fmt(median(drag.latency), 0)} ms`);
      console.log(`      ${s.length} pictures sampled (${Object.entries(kinds).map(([k, n]) => `${k} ${n}`).join(', ')}): completeness % median ${stat(completeness)};` +
        ` PSNR vs full frame of the same camera dB median ${stat(psnr)}`);
      console.log(`      coarse server frames sampled: ${coarse.length} (scales ${scales.join(', ') || '-'}), PSNR vs their camera's full frame dB median ${stat(coarsePsnr)}`);
      const moves = await smallMoves(page, box, mode, o.reps);
      const movesMs = moves.map((x) => x.ms);
      console.log(`  (b) small move -> first frame of the new camera displayed: median ${fmt(median(movesMs), 0)} ms (p95 ${fmt(percentile(movesMs, 95), 0)});` +
        ` first frames: ${Object.entries(moves.reduce((a, x) => ({ ...a, [x.quality]: (a[x.quality] ?? 0) + 1 }), {})).map(([k, n]) => `${k} ${n}`).join(', ')}`);
      const rel = await releases(page, box, mode, o.reps);
      const relMs = rel.map((x) => x.ms);
      console.log(`  (c) release -> full quality displayed: median ${fmt(median(relMs), 0)} ms (p95 ${fmt(percentile(relMs, 95), 0)})`);
      results.modes[mode] = {
        drag: {
          elapsedS: drag.elapsedS, moves: drag.moves, cameras: drag.cameras, drawsPerS: per(drag.draws), receivedPerS: per(drag.received),
          committedPerS: per(drag.committed), displayedPerS: per(drag.displayed), qualities: drag.qualities, latencyMedianMs: median(drag.latency),
          completenessPct: { median: median(completeness), p5: percentile(completeness, 5), min: Math.min(...completeness) },
          psnrDb: { median: median(psnr), p5: percentile(psnr, 5), min: Math.min(...psnr) },
          coarse: { sampled: coarse.length, scales, psnrDb: { median: median(coarsePsnr), min: Math.min(...coarsePsnr) } },
          samples: s.map((x) => ({
            t: x.t, drawKind: x.drawKind, frame: x.frame, objectPixels: x.objectPixels, fullObjectPixels: x.full.objectPixels,
            psnr: x.vsFull.psnr, coarsePsnr: x.coarse?.vsFull?.psnr ?? null,
          })),
        },
        smallMoveMs: { median: median(movesMs), p95: percentile(movesMs, 95), values: moves },
        releaseToFullMs: { median: median(relMs), p95: percentile(relMs, 95), values: rel },
      };
    }
    const loads = await pageLoads(page, server.url, 3);
    console.log(`\n(d) page load (warm server) -> first frame displayed: median ${fmt(median(loads.map((x) => x.firstMs)), 0)} ms` +
      ` (${loads.map((x) => x.firstQuality).join(', ')}), first full frame ${fmt(median(loads.map((x) => x.fullMs)), 0)} ms`);
    results.pageLoad = { firstMs: median(loads.map((x) => x.firstMs)), fullMs: median(loads.map((x) => x.fullMs)), values: loads };
    printTable(results, o.scene);
    writeFileSync(join(outDir, 'motion.json'), JSON.stringify(results, null, 1));
    console.log(`\nJSON and screenshots in ${outDir}`);
  } finally {
    await browser.close();
    await server.stop();
  }
}

function printTable(r, scene) {
  const modes = Object.keys(r.modes);
  const row = (name, f) => console.log(`| ${name} | ${modes.map((m) => f(r.modes[m])).join(' | ')} |`);
  console.log(`\n| 512x512, scene ${scene ?? 'default'} | ${modes.join(' | ')} |`);
  console.log(`| --- | ${modes.map(() => '---').join(' | ')} |`);
  row('drag: pictures drawn / s', (m) => fmt(m.drag.drawsPerS));
  row('drag: server frames received / committed / displayed per s', (m) => `${fmt(m.drag.receivedPerS)} / ${fmt(m.drag.committedPerS)} / ${fmt(m.drag.displayedPerS)}`);
  row('drag: completeness of pictures drawn, median (min) %', (m) => `${fmt(m.drag.completenessPct.median)} (${fmt(m.drag.completenessPct.min)})`);
  row('drag: PSNR of pictures drawn vs full frame, median (min) dB', (m) => `${fmt(m.drag.psnrDb.median)} (${fmt(m.drag.psnrDb.min)})`);
  row('drag: coarse server frames vs full frame, median PSNR dB (scales)', (m) => `${fmt(m.drag.coarse.psnrDb.median)} (${m.drag.coarse.scales.join(', ')})`);
  row('small move -> first new frame displayed, median (p95) ms', (m) => `${fmt(m.smallMoveMs.median, 0)} (${fmt(m.smallMoveMs.p95, 0)})`);
  row('release -> full quality displayed, median (p95) ms', (m) => `${fmt(m.releaseToFullMs.median, 0)} (${fmt(m.releaseToFullMs.p95, 0)})`);
  console.log(`page load (warm) -> first frame ${fmt(r.pageLoad.firstMs, 0)} ms, first full frame ${fmt(r.pageLoad.fullMs, 0)} ms`);
}
