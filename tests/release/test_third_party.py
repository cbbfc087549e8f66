"""THIRD_PARTY.md is current and complete, and web/dist ships the bundled packages' notices.

  cd tests/release && /usr/bin/python3 -m unittest -v test_third_party

RAYSTREAM_ROOT (the repository) and RAYSTREAM_BIN (the built server) come from ctest;
without them the paths are taken relative to this file.
"""
import json, os, re, subprocess, sys, unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = Path(os.environ.get('RAYSTREAM_ROOT') or HERE.parents[1])
BIN = Path(os.environ.get('RAYSTREAM_BIN') or ROOT / 'build/bin/raystream')
sys.path.insert(0, str(HERE))
import third_party  # noqa: E402  (the generator: its package lists)


def section(text, title):
    """The lines of a '## title' section of THIRD_PARTY.md."""
    m = re.search(rf'^## {re.escape(title)}.*?\n(.*?)(?=^## |\Z)', text, re.M | re.S)
    return m.group(1) if m else ''


class ThirdParty(unittest.TestCase):
    def setUp(self):
        self.doc = (ROOT / 'THIRD_PARTY.md').read_text()

    def test_up_to_date(self):
        self.assertTrue(BIN.is_file(), f'{BIN} not built (./setup.sh build)')
        binary = BIN
        # THIRD_PARTY.md describes the release build; a sanitizer build (./setup.sh sanitize,
        # tsan) also loads the sanitizer runtimes, so check the release binary instead.
        if re.search(r'lib(asan|tsan|ubsan)', subprocess.run(['ldd', str(BIN)], capture_output=True, text=True).stdout):
            binary = ROOT / 'build/bin/raystream'
            if not binary.is_file():
                self.skipTest(f'{BIN} is a sanitizer build and {binary} is not built')
        r = subprocess.run([sys.executable, str(HERE / 'third_party.py'), '--check', '--binary', str(binary)],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr or r.stdout)

    def test_direct_dependencies_listed(self):
        table = section(self.doc, 'Server: direct dependencies')
        listed = {line.split('|')[1].strip() for line in table.splitlines() if line.startswith('| ')}
        for pkg in third_party.build_group():
            self.assertIn(pkg, listed, f'{pkg} (build group of docker/packages.txt) missing from THIRD_PARTY.md')
        self.assertNotIn('cmake', listed)

    def test_main_licenses(self):
        # The licenses a reader checks first, as the generator reads them from Debian's files.
        expected = {'libvtk9-dev': 'BSD-3-Clause', 'libopenimageio-dev': 'BSD-3-Clause',
                    'libwebsockets-dev': 'MIT', 'nlohmann-json3-dev': 'MIT', 'libtbb-dev': 'Apache-2.0',
                    'zlib1g-dev': 'Zlib', 'libwebp-dev': 'BSD-3-Clause'}
        table = section(self.doc, 'Server: direct dependencies')
        rows = {c[1].strip(): c[3].strip() for c in (l.split('|') for l in table.splitlines() if l.startswith('| '))}
        for pkg, lic in expected.items():
            self.assertEqual(rows.get(pkg), lic, pkg)

    def test_notices_in_dist(self):
        notices = ROOT / 'web/dist/THIRD_PARTY_NOTICES.txt'
        if not (ROOT / 'web/dist').is_dir():
            self.skipTest('web/dist is absent: build the web client (cd web && npm run build)')
        self.assertTrue(notices.is_file(), f'{notices} missing: web/build/notices_plugin.ts did not run')
        text = notices.read_text()
        runtime = json.loads((ROOT / 'web/package.json').read_text()).get('dependencies', {})
        self.assertTrue(runtime, 'web/package.json has no runtime dependencies')
        for name in runtime:
            pkg = ROOT / 'web/node_modules' / name
            meta = json.loads((pkg / 'package.json').read_text())
            self.assertIn(f'{meta["name"]} {meta["version"]} - license: {meta["license"]}', text, name)
            for f in sorted(pkg.iterdir()):
                if re.match(r'(licen[cs]e|copying)([.-].*)?$', f.name, re.I):
                    self.assertIn(f.read_text().strip(), text, f'{name}: {f.name} not in the notices')
        # Whatever the bundle contains is declared in THIRD_PARTY.md.
        bundled = section(self.doc, 'Web client: npm packages bundled into web/dist')
        declared = {line.split('|')[1].strip() for line in bundled.splitlines() if line.startswith('| ')}
        for name in re.findall(r'^=+\n(\S+) \S+ - license:', text, re.M):
            self.assertIn(name, declared, f'{name} is in the bundle but not in THIRD_PARTY.md')


if __name__ == '__main__':
    unittest.main()
