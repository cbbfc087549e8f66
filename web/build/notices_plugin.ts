// Vite/Rollup plugin: writes THIRD_PARTY_NOTICES.txt into the build output, listing the npm
// packages whose code is in the emitted JavaScript with their name, version, license and
// license text (LICENSE / LICENCE / COPYING of the package), sorted by name.
//
// Vite bundles each worker (new Worker(new URL(..., import.meta.url))) in a Rollup run of
// its own, with the plugins of `worker.plugins`, while the main build transforms the module
// that creates it. So the plugin is registered twice: thirdPartyNotices('worker') in
// worker.plugins records what the worker bundles contain, and thirdPartyNotices() in the
// main plugins adds that to its own chunks and emits the one file in generateBundle.
import { readdirSync, readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname } from 'node:path';
import type { Plugin } from 'vite';

const FILE = 'THIRD_PARTY_NOTICES.txt';
const LICENSE_FILE = /^(licen[cs]e|copying)([.-].*)?$/i;
const RULE = '='.repeat(80);
// Build tools (vite, rollup) append the licenses of the code bundled into the tool itself
// under this heading; none of that is in our output, only the tool's own license above it.
const TOOL_DEPENDENCIES = /^# Licenses of bundled dependencies[\s\S]*/m;

// Package directories seen by the worker builds of the current main build.
const fromWorkers = new Set<string>();

// The package directory of a module id: the part up to node_modules/<name> (or
// node_modules/@scope/<name>). Vite's own helpers that it injects into the bundle (the
// module preload polyfill, the preload helper) are virtual modules "\0vite/...": vite's code.
function packageDir(id: string): string | null {
  const path = id.replace(/^\0/, '').split('?')[0].replace(/\\/g, '/');
  if (path.startsWith('vite/')) {
    return dirname(createRequire(import.meta.url).resolve('vite/package.json'));
  }
  const at = path.lastIndexOf('/node_modules/');
  if (at < 0) return null;
  const parts = path.slice(at + '/node_modules/'.length).split('/');
  const name = parts[0].startsWith('@') ? `${parts[0]}/${parts[1]}` : parts[0];
  return `${path.slice(0, at)}/node_modules/${name}`;
}

interface PackageInfo {
  name: string;
  version: string;
  license: string;
  text: string;
}

function describe(dir: string): PackageInfo {
  const pkg = JSON.parse(readFileSync(`${dir}/package.json`, 'utf8')) as {
    name: string;
    version: string;
    license?: string;
  };
  const files = readdirSync(dir).filter((f) => LICENSE_FILE.test(f)).sort();
  const text = files.map((f) => readFileSync(`${dir}/${f}`, 'utf8').replace(TOOL_DEPENDENCIES, '').trim()).join('\n\n');
  return {
    name: pkg.name,
    version: pkg.version,
    license: pkg.license ?? 'UNKNOWN',
    text: text || `(The package has no license file; its package.json names the license "${pkg.license ?? 'UNKNOWN'}".)`,
  };
}

function render(dirs: Iterable<string>): string {
  const packages = [...new Set(dirs)]
    .map(describe)
    .sort((a, b) => (a.name === b.name ? a.version.localeCompare(b.version) : a.name < b.name ? -1 : 1));
  const lines = [
    'Third-party software in the Raystream web client',
    '',
    'The JavaScript files in this directory contain code from these npm packages:',
    '',
    ...packages.map((p) => `  ${p.name} ${p.version} (${p.license})`),
    '',
    'Their license texts follow.',
  ];
  for (const p of packages) {
    lines.push('', RULE, `${p.name} ${p.version} - license: ${p.license}`, RULE, '', p.text);
  }
  return `${lines.join('\n')}\n`;
}

export function thirdPartyNotices(role: 'main' | 'worker' = 'main'): Plugin {
  return {
    name: `raystream-third-party-notices-${role}`,
    apply: 'build',
    buildStart() {
      if (role === 'main') fromWorkers.clear();
    },
    generateBundle(_options, bundle) {
      const dirs = new Set<string>(role === 'main' ? fromWorkers : []);
      for (const out of Object.values(bundle)) {
        if (out.type !== 'chunk') continue;
        for (const [id, module] of Object.entries(out.modules)) {
          const dir = module.renderedLength > 0 ? packageDir(id) : null;
          if (dir) dirs.add(dir);
        }
      }
      if (role === 'worker') {
        for (const dir of dirs) fromWorkers.add(dir);
        return;
      }
      this.emitFile({ type: 'asset', fileName: FILE, source: render(dirs) });
    },
  };
}
