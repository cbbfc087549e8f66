"""Every version text agrees with version.json (issue 24): the CLI, /healthz, the welcome
message, the web client's about line (in the built bundle; the e2e test reads the page),
web/package.json and its lock file, the latest CHANGELOG.md release, and the protocol
version in proto/. Run: cd tests/release && python3 -m unittest -v test_versions
(RAYSTREAM_BIN and RAYSTREAM_ROOT are set by ctest)."""
import asyncio
import glob
import json
import os
import re
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(HERE, "..", ".."))
BIN = os.environ.get("RAYSTREAM_BIN", os.path.join(ROOT, "build", "bin", "raystream"))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))

SEMVER = re.compile(r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)(-[0-9A-Za-z.-]+)?(\+[0-9A-Za-z.-]+)?$")


def read(*parts):
    with open(os.path.join(ROOT, *parts), encoding="utf-8") as f:
        return f.read()


with open(os.path.join(ROOT, "version.json")) as _f:
    VERSION = json.load(_f)
V, P = VERSION["version"], VERSION["protocol"]


class Versions(unittest.TestCase):
    def test_version_file(self):
        self.assertRegex(V, SEMVER, "version.json: 'version' must be a semantic version")
        self.assertIsInstance(P, int)
        self.assertGreaterEqual(P, 1)

    def test_cli(self):
        out = subprocess.run([BIN, "version"], capture_output=True, text=True, check=True).stdout
        self.assertIn(f"raystream {V} (protocol {P})", out.splitlines()[0])
        out = subprocess.run([BIN, "--version"], capture_output=True, text=True, check=True).stdout
        self.assertIn(f"raystream {V} (protocol {P})", out)

    def test_server(self):
        from server_fixture import RunningServer
        from raystream import RaystreamClient
        server = RunningServer({})
        try:
            status, text = server.get("/healthz")
            self.assertEqual(status, 200)
            health = json.loads(text)
            self.assertEqual((health["version"], health["protocol"]), (V, P))

            async def welcome():
                async with RaystreamClient(server.url) as c:
                    return await c.hello()
            w = asyncio.run(welcome())
            self.assertEqual(w["server"], f"raystream {V}")
            self.assertEqual(w["protocol"], P)
        finally:
            server.stop()

    def test_python_package(self):
        text = read("proto", "python", "pyproject.toml")
        self.assertRegex(text, r'(?m)^version = "' + re.escape(V) + '"$')
        self.assertIn(f'__version__ = "{V}"', read("proto", "python", "raystream", "_version.py"))
        self.assertRegex(read("proto", "python", "raystream", "client.py"), rf"(?m)^PROTOCOL = {P}$")

    def test_web_package(self):
        self.assertEqual(json.loads(read("web", "package.json"))["version"], V)
        lock = json.loads(read("web", "package-lock.json"))
        self.assertEqual(lock["version"], V)
        self.assertEqual(lock["packages"][""]["version"], V)

    def test_web_bundle(self):
        bundles = glob.glob(os.path.join(ROOT, "web", "dist", "assets", "index-*.js"))
        if not bundles:
            self.skipTest("web/dist is not built (./setup.sh builds it)")
        text = "".join(open(b, encoding="utf-8").read() for b in bundles)
        self.assertIn(json.dumps(V), text, "the built client does not carry version.json's version")
        self.assertNotIn("__RAYSTREAM_VERSION__", text)

    def test_changelog(self):
        text = read("CHANGELOG.md")
        releases = re.findall(r"^## \[(\d[^\]]*)\] - (\d{4}-\d{2}-\d{2})$", text, re.M)
        self.assertTrue(releases, "CHANGELOG.md has no '## [X.Y.Z] - YYYY-MM-DD' release")
        self.assertEqual(releases[0][0], V, "the newest CHANGELOG.md release is not version.json's")
        self.assertIn("## [Unreleased]", text)
        for version, _ in releases:
            self.assertRegex(version, SEMVER)
            self.assertIn(f"[{version}]:", text, f"CHANGELOG.md: no link for [{version}]")

    def test_protocol_docs(self):
        self.assertIn(f"Protocol version: **{P}**", read("proto", "README.md"))
        self.assertRegex(read("proto", "protocol.md").splitlines()[0], rf"version {P}$")

    def test_readme_points_to_release_files(self):
        readme = read("README.md")
        for name in ("LICENSE", "THIRD_PARTY.md", "CHANGELOG.md", "version.json"):
            self.assertIn(f"`{name}`", readme)
            self.assertTrue(os.path.exists(os.path.join(ROOT, name)), name)
        self.assertIn("## Citing", readme)
        self.assertTrue(read("LICENSE").startswith("BSD 3-Clause License"))


if __name__ == "__main__":
    unittest.main()
