// End-to-end, out-of-core volumes (issue 19): a bricked volume in the page. The first frame is
// drawn at once from the top level while bricks are read; the page says "refining" while full
// frames lack bricks and hides it when none is missing; the first picture already shows the
// whole object (coarse), and the last one is the refined picture. Then the camera moves: the
// reprojected picture while moving covers the new full frame (within 5 %), which arrives refined
// again. Screenshots: bricks_first.png, bricks_refined.png, bricks_moving.png, bricks_moved.png.
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { artifactsDir, dataRoot, missingPrerequisite, openClient, serverBin, startBrowser, startServer } from './lib.mjs';

const missing = missingPrerequisite() ?? (existsSync(join(dataRoot, 'ch2better.nii.gz')) ? null : 'mricron-data is not installed');
if (missing && process.env.RAYSTREAM_E2E_REQUIRED === '1') throw new Error(`browser tests cannot run: ${missing}`);
const kSize = 512;

async function restingRefined(page, afterFrame = -1) {
  await page.waitForFunction((afterFrame) => {
    const rs = window.raystream;
    const f = rs.lastFrame;
    return f && f.frame > afterFrame && f.quality === 'full' && f.seq === rs.state.seq && f.bricks && f.bricks.missing === 0 &&
      rs.app.pipeline.readyFrames === 0;
  }, afterFrame, { timeout: 120000, polling: 50 });
}

describe('out-of-core volume in the page', { skip: missing ?? false }, () => {
  let server, browser, page, shots, root;

  before(async () => {
    shots = artifactsDir();
    root = mkdtempSync(join(tmpdir(), 'raystream-e2e-bricks-'));
    copyFileSync(join(dataRoot, 'ch2better.nii.gz'), join(root, 'brain.nii.gz'));
    // 602 x 740 x 632 points in bricks of 64^3 cells: about 1400 bricks, read as the view wants them.
    const p = spawnSync(serverBin, ['convert', join(root, 'brain.nii.gz'), join(root, 'brain.json'), '--bricked', '--brick', '64',
      '--upsample', '2'], { encoding: 'utf8' });
    assert.equal(p.status, 0, p.stderr);
    writeFileSync(join(root, 'bricks.json'), JSON.stringify({
      objects: [{ data: 'brain.json', mode: 'iso', iso: 50, material: { color: [0.93, 0.82, 0.74] } }],
      camera: { view_direction: [-1, 0.35, 0.3], up: [0, 0, 1], fov_y_deg: 45, distance: 1.1 },
    }));
    server = await startServer({ data_root: root, scenes_dir: root, brick_cache_mb: 512 });
    browser = await startBrowser();
    page = browser.page;
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (root) rmSync(root, { recursive: true, force: true });
  });

  it('draws at once, refines as bricks arrive, and stays whole while moving', async () => {
    // Watch the progress text and the frames from the start.
    await page.addInitScript(() => {
      window.__bricks = { texts: [], missing: [], errors: [] };
      const poll = () => {
        requestAnimationFrame(poll);
        try {
          const t = document.querySelector('#progress span')?.textContent ?? '';
          if (t && window.__bricks.texts[window.__bricks.texts.length - 1] !== t) window.__bricks.texts.push(t);
          const f = window.raystream?.lastFrame;
          if (f?.bricks && f.quality === 'full') {
            window.__bricks.missing.push(f.bricks.missing);
            if (!window.__bricks.first) {  // the first picture, as it was drawn (retried until it can be taken)
              window.raystream.setOverlay({ showBox: false, showAxes: false, showColorBar: false, showScaleBar: false });
              window.__bricks.first = { frame: f, shot: window.raystream.snapshot('first') };
            }
          }
        } catch (e) {
          if (window.__bricks.errors.length < 5) window.__bricks.errors.push(String(e));
        }
      };
      requestAnimationFrame(poll);
    });
    await openClient(page, server.url, `size=${kSize}x${kSize}&scene=bricks`);
    await page.waitForFunction(() => window.__bricks.first, null, { timeout: 60000, polling: 50 }).catch(() => {});
    const first = await page.evaluate(() => window.__bricks.first);
    assert.ok(first, `no first picture taken: ${JSON.stringify(await page.evaluate(() => window.__bricks))}`);
    const firstPng = await page.evaluate(() => window.raystream.picturePng('first'));
    writeFileSync(join(shots, 'bricks_first.png'), Buffer.from(firstPng.split(',')[1], 'base64'));
    await restingRefined(page);
    await page.waitForTimeout(600);  // the progress box hides 400 ms after the last step
    const refined = await page.evaluate(() => ({ frame: window.raystream.lastFrame, shot: window.raystream.snapshot('refined'),
      watch: window.__bricks, boxHidden: document.querySelector('#progress')?.hidden }));
    await page.screenshot({ path: join(shots, 'bricks_refined.png') });
    console.log(`# first frame: missing ${first.frame.bricks.missing} of ${first.frame.bricks.regions} regions, ` +
      `levels ${first.frame.bricks.finest_level}-${first.frame.bricks.coarsest_level}, object pixels ${first.shot.objectPixels}; ` +
      `refined: levels ${refined.frame.bricks.finest_level}-${refined.frame.bricks.coarsest_level}, object pixels ${refined.shot.objectPixels}, ` +
      `${refined.frame.bricks.loads} bricks read; progress texts: ${JSON.stringify(refined.watch.texts.slice(0, 3))}`);
    assert.ok(first.frame.bricks.missing > 0, 'the first frame comes before its bricks');
    assert.ok(refined.watch.missing.some((m) => m > 0), 'a full frame lacked bricks');
    assert.ok(refined.watch.texts.some((t) => t.includes('refining') && t.includes('reading bricks')), JSON.stringify(refined.watch.texts));
    assert.equal(refined.boxHidden, true, 'the progress box hides once nothing is missing');
    assert.ok(refined.frame.bricks.finest_level < first.frame.bricks.finest_level, 'refined to finer levels');
    // The coarse first picture already shows the whole object.
    assert.ok(first.shot.objectPixels > 0.9 * refined.shot.objectPixels, `${first.shot.objectPixels} vs ${refined.shot.objectPixels}`);
    const still = await page.evaluate(() => window.raystream.comparePictures('first', 'refined'));
    console.log(`# first (coarse) vs refined: PSNR ${still.psnr.toFixed(1)} dB`);

    // Moving: frames held, the camera orbits; the page reprojects the refined frame.
    const f0 = refined.frame.frame;
    const moving = await page.evaluate(() => {
      const rs = window.raystream;
      rs.hold(true);
      rs.orbit(0.085, 0.03);
      return rs.snapshot('moving');
    });
    await page.screenshot({ path: join(shots, 'bricks_moving.png') });
    await page.evaluate(() => new Promise((resolve) => requestAnimationFrame(() => { window.raystream.hold(false); resolve(); })));
    await restingRefined(page, f0);
    const moved = await page.evaluate(() => ({ shot: window.raystream.snapshot('moved'), cmp: window.raystream.comparePictures('moving', 'moved') }));
    await page.screenshot({ path: join(shots, 'bricks_moved.png') });
    const ratio = moving.objectPixels / moved.shot.objectPixels;
    console.log(`# moving: reprojected ${moving.objectPixels} object pixels, moved full ${moved.shot.objectPixels} -> ${(100 * ratio).toFixed(1)} %, ` +
      `PSNR ${moved.cmp.psnr.toFixed(1)} dB`);
    assert.equal(moving.drawKind, 'reproject');
    assert.ok(Math.abs(ratio - 1) <= 0.05, `reprojected coverage ${ratio}`);
    await page.evaluate(() => window.raystream.dropPictures());
    assert.deepEqual(browser.logs.filter((l) => l.startsWith('pageerror')), []);
  });
});
