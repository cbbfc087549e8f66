// End-to-end: the picture stays whole while the camera moves, in every render mode.
// For each mode: the full frame of camera A at rest; frames held (the page keeps A's
// frame), the camera orbits a few degrees to B and the page draws A's frame reprojected;
// frames released, B's full frame. The reprojected picture must show as many object
// pixels as B's full frame (within 5 %: no holes, no smear beyond the silhouette); its
// PSNR against B's full frame is printed (asserted only loosely). Overlays and particles
// are off so that only the server's picture counts.
// Run: cd web && npm run e2e (with the other browser tests); needs what e2e.test.mjs needs.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { rmSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { artifactsDir, makeScenesDir, missingPrerequisite, openClient, startBrowser, startServer } from './lib.mjs';

const missing = missingPrerequisite();
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 512;
/** The orbit from A to B, radians: about 5 degrees of yaw and 2 of pitch (5.2 degrees). */
const kYaw = 0.085, kPitch = 0.03;
/**
 * A loose floor: what reprojection cannot follow is view-dependent shading (the headlight's
 * highlights on surfaces) and, in x-ray and MIP, the picture itself changing with the view
 * direction; the measured values per mode are printed (18-35 dB on this machine).
 */
const kMinPsnrDb = 16;
const kGridModes = ['iso', 'semi-iso-above', 'semi-iso-below', 'mip', 'volume', 'xray', 'average', 'slice'];
const kTetModes = ['opaque', 'iso', 'semi-iso-above', 'volume', 'mip', 'xray', 'slice'];
const kSemiTransparent = ['mip', 'volume', 'xray', 'average'];

/** Waits until the page shows the full frame of its newest camera (with its bound if semi). */
async function waitForRestingFrame(page, semi, afterFrame = -1) {
  await page.waitForFunction(({ semi, afterFrame }) => {
    const rs = window.raystream;
    const f = rs.lastFrame;
    return f && f.frame > afterFrame && f.quality === 'full' && f.seq === rs.state.seq && (!semi || f.depth_bound) && rs.app.pipeline.readyFrames === 0;
  }, { semi, afterFrame }, { timeout: 60000, polling: 50 });
}

/** A -> B in one mode: the reprojected picture against B's full frame. */
async function measureMode(page, mode, shots, label) {
  const semi = kSemiTransparent.includes(mode);
  const f0 = await page.evaluate(() => window.raystream.lastFrame?.frame ?? -1);
  await page.evaluate((m) => window.raystream.setParams({ mode: m }), mode);
  await waitForRestingFrame(page, semi, f0);
  // Frames rendered again for a late bound or the stream change settle first.
  await page.waitForTimeout(300);
  await waitForRestingFrame(page, semi);
  const r = await page.evaluate(({ yaw, pitch }) => {
    const rs = window.raystream;
    rs.hold(true);
    const a = rs.snapshot('A');
    rs.orbit(yaw, pitch);
    const moving = rs.snapshot('moving');
    return { a, moving };
  }, { yaw: kYaw, pitch: kPitch });
  const seqB = await page.evaluate(() => {
    const rs = window.raystream;
    return new Promise((resolve) => requestAnimationFrame(() => { rs.hold(false); resolve(rs.state.seq); }));
  });
  await waitForRestingFrame(page, semi);
  const out = await page.evaluate(() => {
    const rs = window.raystream;
    const full = rs.snapshot('full');
    return {
      full, moved: rs.comparePictures('moving', 'full'), still: rs.comparePictures('A', 'full'),
      png: { moving: rs.picturePng('moving'), full: rs.picturePng('full') },
    };
  });
  for (const [k, url] of Object.entries(out.png)) writeFileSync(join(shots, `motion_${label}_${mode}_${k}.png`), Buffer.from(url.split(',')[1], 'base64'));
  await page.evaluate(() => window.raystream.dropPictures());
  return { mode, seqB, a: r.a, moving: r.moving, full: out.full, moved: out.moved, still: out.still };
}

function check(result, label) {
  const { mode, a, moving, full, moved, still } = result;
  const ratio = moving.objectPixels / full.objectPixels;
  console.log(`# ${label} ${mode.padEnd(15)} object pixels: A ${a.objectPixels}, reprojected ${moving.objectPixels}, B full ${full.objectPixels}` +
    ` -> ${(100 * ratio).toFixed(1)} %; PSNR reprojected vs B ${moved.psnr.toFixed(1)} dB (A unmoved vs B ${still.psnr.toFixed(1)} dB)`);
  assert.equal(a.drawKind, 'merge', `${mode}: A is drawn by the exact merge`);
  assert.equal(moving.drawKind, 'reproject', `${mode}: the moved camera is drawn by the reprojection`);
  assert.equal(full.drawKind, 'merge', `${mode}: B's full frame is drawn by the exact merge`);
  assert.equal(full.frame.seq, result.seqB);
  assert.ok(full.objectPixels > 0.05 * kSize * kSize, `${mode}: B's full frame shows the object (${full.objectPixels} pixels)`);
  assert.ok(ratio >= 0.95 && ratio <= 1.05, `${mode}: reprojected / full object pixels ${ratio.toFixed(3)} not in [0.95, 1.05]`);
  assert.ok(moved.psnr >= kMinPsnrDb, `${mode}: PSNR ${moved.psnr.toFixed(1)} dB < ${kMinPsnrDb} dB`);
}

describe('the picture stays whole while the camera moves', { skip: missing ?? false }, () => {
  let server, browser, page, shots, scenesDir;

  before(async () => {
    shots = artifactsDir();
    scenesDir = makeScenesDir();
    server = await startServer({ scenes_dir: scenesDir });
    browser = await startBrowser();
    page = browser.page;
    await openClient(page, server.url, `size=${kSize}x${kSize}`);
    await page.evaluate(() => {
      const rs = window.raystream;
      rs.setOverlay({ showBox: false, showAxes: false, showColorBar: false, showScaleBar: false });
      rs.setParticles(0);
    });
  });

  after(async () => {
    if (browser && process.env.RAYSTREAM_E2E_LOGS) console.log(browser.logs.join('\n'));
    await browser?.close();
    await server?.stop();
    if (scenesDir) rmSync(scenesDir, { recursive: true, force: true });
  });

  it('grid modes on the MRI brain: the reprojection keeps the picture', async () => {
    for (const mode of kGridModes) check(await measureMode(page, mode, shots, 'brain'), 'brain');
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });

  it('tet modes on the tet cube: the reprojection keeps the picture', async () => {
    await page.evaluate(() => window.raystream.app.openScene('e2e-tetmesh'));
    await page.waitForFunction(() => window.raystream.state.opened && window.raystream.app.sceneName === 'e2e-tetmesh', null, { timeout: 60000 });
    await waitForRestingFrame(page, false);
    for (const mode of kTetModes) check(await measureMode(page, mode, shots, 'tets'), 'tets');
    assert.deepEqual(await page.evaluate(() => window.raystream.state.errors), []);
  });
});
