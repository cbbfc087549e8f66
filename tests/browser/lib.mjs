// Shared by the browser end-to-end tests and the benchmark: a real `raystream serve` on a
// free port serving web/dist, and headless Debian Chromium (SwiftShader WebGL2) driven by
// playwright-core. Nothing is downloaded: the browser is /usr/bin/chromium (or
// RAYSTREAM_CHROMIUM).
import { execFileSync, spawn } from 'node:child_process';
import { copyFileSync, existsSync, mkdtempSync, mkdirSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, isAbsolute, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = dirname(fileURLToPath(import.meta.url));
export const repoRoot = resolve(process.env.RAYSTREAM_ROOT ?? join(here, '..', '..'));
const require = createRequire(join(repoRoot, 'web', 'package.json'));
const { chromium } = require('playwright-core');

export const serverBin = (() => {
  const b = process.env.RAYSTREAM_BIN ?? 'build/bin/raystream';
  return isAbsolute(b) ? b : join(repoRoot, b);
})();
export const dataRoot = process.env.RAYSTREAM_DATA_ROOT ?? '/usr/share/mricron/templates';
export const chromiumPath = process.env.RAYSTREAM_CHROMIUM ?? '/usr/bin/chromium';

export const kChromiumArgs = [
  '--headless', '--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
  '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic',
];

/** Why the browser tests cannot run here, or null. */
export function missingPrerequisite() {
  if (!existsSync(serverBin)) return `server binary ${serverBin} not found (build it, or set RAYSTREAM_BIN)`;
  if (!existsSync(chromiumPath)) return `${chromiumPath} not found (apt-get install chromium)`;
  if (!existsSync(join(repoRoot, 'web', 'dist', 'index.html'))) return 'web/dist is not built (cd web && npm run build)';
  for (const f of ['ch2better.nii.gz', 'aal.nii.gz']) {
    if (!existsSync(join(dataRoot, f))) return `${dataRoot}/${f} not found (apt-get install mricron-data)`;
  }
  return null;
}

/** Starts `raystream serve` with web_root = web/dist on port 0; resolves with its URL. */
export async function startServer(extraConfig = {}) {
  const dir = mkdtempSync(join(tmpdir(), 'raystream-e2e-server-'));
  const config = {
    port: 0,
    bind: '127.0.0.1',
    data_root: dataRoot,
    scenes_dir: join(repoRoot, 'configs', 'scenes'),
    web_root: join(repoRoot, 'web', 'dist'),
    ...extraConfig,
  };
  const configPath = join(dir, 'server.json');
  writeFileSync(configPath, JSON.stringify(config));
  const proc = spawn(serverBin, ['serve', '--config', configPath], { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  const url = await new Promise((resolveUrl, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`server did not print its URL in 30 s: ${out} ${stderr}`)), 30000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = /http:\/\/[^\s:]+:(\d+)/.exec(out);
      if (m) {
        clearTimeout(timer);
        resolveUrl(`http://127.0.0.1:${m[1]}`);
      }
    });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited with ${code}: ${out} ${stderr}`)); });
  });
  proc.stdout.resume();
  return {
    url,
    proc,
    stderr: () => stderr,
    async stop() {
      if (proc.exitCode === null) {
        proc.kill('SIGTERM');
        await new Promise((r) => { const t = setTimeout(() => { proc.kill('SIGKILL'); r(); }, 10000); proc.on('exit', () => { clearTimeout(t); r(); }); });
      }
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

/** Headless Chromium with a fresh profile; returns {context, page, close}. */
export async function startBrowser({ width = 900, height = 620 } = {}) {
  const profile = mkdtempSync(join(tmpdir(), 'raystream-e2e-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    args: kChromiumArgs,
    viewport: { width, height },
  });
  const page = context.pages()[0] ?? (await context.newPage());
  const logs = [];
  page.on('console', (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => logs.push(`pageerror: ${e.message}`));
  return {
    context,
    page,
    logs,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** The folder for screenshots: RAYSTREAM_ARTIFACTS or a new temporary folder. */
export function artifactsDir() {
  const dir = process.env.RAYSTREAM_ARTIFACTS ? resolve(process.env.RAYSTREAM_ARTIFACTS) : mkdtempSync(join(tmpdir(), 'raystream-e2e-artifacts-'));
  mkdirSync(dir, { recursive: true });
  return dir;
}

/** Opens the client page and waits until the first full frame is shown. */
export async function openClient(page, serverUrl, query = 'size=512x512') {
  await page.goto(`${serverUrl}/?${query}`);
  await page.waitForFunction(() => window.raystream?.state.opened && window.raystream.lastFrame?.quality === 'full', null, { timeout: 60000 });
}

export function median(values) {
  const v = [...values].sort((a, b) => a - b);
  return v.length ? v[Math.floor((v.length - 1) / 2)] : NaN;
}

export function percentile(values, p) {
  const v = [...values].sort((a, b) => a - b);
  return v.length ? v[Math.min(v.length - 1, Math.ceil((p / 100) * v.length) - 1)] : NaN;
}

/**
 * The repository's scenes plus three for the browser tests: a label map shown by labels
 * (the AAL atlas of mricron-data, labels 1..20), a generated time series and a small
 * generated tet mesh.
 */
export function makeScenesDir() {
  const dir = mkdtempSync(join(tmpdir(), 'raystream-e2e-scenes-'));
  const src = join(repoRoot, 'configs', 'scenes');
  for (const f of readdirSync(src).filter((n) => n.endsWith('.json'))) copyFileSync(join(src, f), join(dir, f));
  writeFileSync(join(dir, 'e2e-labelmap.json'), JSON.stringify({
    objects: [{ data: 'aal.nii.gz', mode: 'iso', labels: Array.from({ length: 20 }, (_, i) => i + 1) }],
    camera: { view_direction: [0, 1, -0.3], up: [0, 0, 1], fov_y_deg: 45, distance: 1.2 },
  }));
  writeFileSync(join(dir, 'e2e-timeseries.json'), JSON.stringify({
    objects: [{ data: 'gen:sphere:40:steps=6', mode: 'iso', iso: 0.5 }],
  }));
  writeFileSync(join(dir, 'e2e-tetmesh.json'), JSON.stringify({
    objects: [{ data: 'gen:tetcube:5', mode: 'opaque' }],
    camera: { view_direction: [-1, -0.7, -0.5], up: [0, 0, 1], fov_y_deg: 45, distance: 1.3 },
  }));
  return dir;
}

/** Moves a range input like a drag does: value, then input and change events. */
export async function setSlider(page, selector, value) {
  await page.locator(selector).evaluate((el, v) => {
    el.value = String(v);
    el.dispatchEvent(new Event('input', { bubbles: true }));
    el.dispatchEvent(new Event('change', { bubbles: true }));
  }, value);
}

/**
 * The browser tests' exact surface: the rotation field of tests/data/make_vector_field.py in
 * DIR/rotation.vtk, and DIR/NAME.json showing its velocity[0] = -y at iso 0.05 (the plane
 * y = -0.05) seen from the +y side; `more` adds scene keys (objects replace the plane's list).
 */
export function writeRotationPlaneScene(dir, name, more = {}) {
  if (!existsSync(join(dir, 'rotation.vtk'))) {
    execFileSync('/usr/bin/python3', [join(repoRoot, 'tests', 'data', 'make_vector_field.py'), join(dir, 'rotation.vtk'), '--n', '17']);
  }
  writeFileSync(join(dir, `${name}.json`), JSON.stringify({
    objects: [{ data: 'rotation.vtk', field: 'velocity[0]', mode: 'iso', iso: 0.05 }],
    camera: { view_direction: [0.35, 1, -0.45], up: [0, 0, 1], fov_y_deg: 45, distance: 1.6 },
    ...more,
  }));
}
