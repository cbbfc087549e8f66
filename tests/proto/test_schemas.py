"""proto/ schemas and the C++ parser agree: every example that the JSON Schema accepts, the
server accepts (and renders); every invalid example both reject.

Uses Debian's python3-jsonschema (run with /usr/bin/python3, see tests/CMakeLists.txt).
"""
import glob
import json
import os
import subprocess
import tempfile
import unittest

import jsonschema

BIN = os.environ.get("RAYSTREAM_BIN", "build/bin/raystream")
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
PROTO = os.path.join(ROOT, "proto")
BASE = "https://raystream.dev/proto/"


def load(path):
    with open(path) as f:
        return json.load(f)


STORE = {s["$id"]: s for s in (load(p) for p in glob.glob(os.path.join(PROTO, "*.schema.json")))}


def validator(kind):
    resolver = jsonschema.RefResolver(BASE, None, store=STORE)
    return jsonschema.Draft202012Validator(STORE[BASE + kind + ".schema.json"], resolver=resolver)


def kind_of(path):
    scene = os.path.basename(path).startswith("scene") or os.path.basename(os.path.dirname(path)) == "scenes"
    return "scene" if scene else "camera_path"


def examples(valid):
    pattern = "invalid/*.json" if not valid else "*.json"
    return sorted(glob.glob(os.path.join(PROTO, "examples", pattern)))


def render(scene, tmp, *extra):
    data = load(scene)
    tets = any(o["data"].startswith("gen:tetcube") for o in data.get("objects", []))
    args = [BIN, "render", "--scene", scene, "--size", "16x16", "--out", os.path.join(tmp, "x.png"), *extra]
    if tets:
        args.append("--reference")  # the fast tet kernels arrive with the tet issue
    return subprocess.run(args, capture_output=True, text=True, timeout=300)


class Schemas(unittest.TestCase):
    def test_schemas_are_valid_json_schema(self):
        for schema in STORE.values():
            jsonschema.Draft202012Validator.check_schema(schema)

    def test_valid_examples_validate_and_render(self):
        files = examples(True) + sorted(glob.glob(os.path.join(ROOT, "configs", "scenes", "*.json")))
        self.assertGreater(len(files), 5)
        tiny_scene = {"objects": [{"data": "gen:sphere:8", "iso": 0.5}]}
        with tempfile.TemporaryDirectory() as tmp:
            scene_path = os.path.join(tmp, "tiny.json")
            with open(scene_path, "w") as f:
                json.dump(tiny_scene, f)
            for path in files:
                with self.subTest(path=os.path.relpath(path, ROOT)):
                    errors = list(validator(kind_of(path)).iter_errors(load(path)))
                    self.assertEqual(errors, [], [e.message for e in errors])
                    if kind_of(path) == "scene":
                        p = render(path, tmp)
                    else:
                        p = render(scene_path, tmp, "--camera-path", path)
                    self.assertEqual(p.returncode, 0, p.stderr)

    def test_server_configs_validate_and_load(self):
        for path in sorted(glob.glob(os.path.join(ROOT, "configs", "server*.json"))):
            with self.subTest(path=os.path.basename(path)):
                errors = list(validator("server_config").iter_errors(load(path)))
                self.assertEqual(errors, [], [e.message for e in errors])
        # The server refuses what the schema refuses.
        with tempfile.TemporaryDirectory() as tmp:
            bad = os.path.join(tmp, "bad.json")
            with open(bad, "w") as f:
                json.dump({"port": 8080, "limits": {"max_sessoins": 3}}, f)
            self.assertFalse(validator("server_config").is_valid(load(bad)))
            p = subprocess.run([BIN, "serve", "--config", bad], capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 1)
            self.assertIn("max_sessoins", p.stderr)

    def test_invalid_examples_are_rejected_by_both(self):
        with tempfile.TemporaryDirectory() as tmp:
            scene_path = os.path.join(tmp, "tiny.json")
            with open(scene_path, "w") as f:
                json.dump({"objects": [{"data": "gen:sphere:8"}]}, f)
            for path in examples(False):
                with self.subTest(path=os.path.basename(path)):
                    self.assertFalse(validator(kind_of(path)).is_valid(load(path)))
                    if kind_of(path) == "scene":
                        p = render(path, tmp)
                    else:
                        p = render(scene_path, tmp, "--camera-path", path)
                    self.assertEqual(p.returncode, 1, p.stderr)
                    self.assertTrue(p.stderr.strip(), "an error message is expected")


if __name__ == "__main__":
    unittest.main()
