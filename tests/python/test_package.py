"""The raystream Python package (proto/python) as a user installs it, against a real server:
it is imported from the installed location, not the source tree; a Session opens a scene,
renders frames as NumPy arrays whose depth agrees with a pick, changes parameters, writes a
camera path's frames to files, reads a slice, and reports server errors with their field;
the command line writes a frame. Run by ctest (python.package) with build/pyenv's python."""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
from server_fixture import ROOT, RunningServer  # noqa: E402

import raystream  # noqa: E402

SCENE = {"objects": [{"data": "gen:ramp:33:dir=x", "mode": "iso", "iso": 0.5}],
         "camera": {"view_direction": [1, 0.4, 0.3], "up": [0, 0, 1]}}


class Package(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = RunningServer({})

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_installed_not_the_source_tree(self):
        if os.environ.get("RAYSTREAM_PACKAGE_FROM_SOURCE") == "1":
            self.skipTest("RAYSTREAM_PACKAGE_FROM_SOURCE=1")
        source = os.path.realpath(os.path.join(ROOT, "proto", "python"))
        self.assertFalse(os.path.realpath(raystream.__file__).startswith(source), raystream.__file__)
        self.assertIn("site-packages", raystream.__file__)
        self.assertEqual(raystream.PROTOCOL, 1)

    def test_a_session(self):
        with tempfile.TemporaryDirectory() as tmp, raystream.connect(self.server.url) as rs:
            self.assertIn("default", rs.scenes())
            with self.assertRaises(RuntimeError):
                rs.render()  # no scene yet
            opened = rs.open(SCENE, size=(64, 48))
            frame = rs.render()
            self.assertEqual(frame.rgba.shape, (48, 64, 4))
            self.assertEqual(frame.rgba.dtype, np.uint8)
            self.assertEqual(frame.depth.shape, (48, 64))
            self.assertEqual(frame.depth.dtype, np.float32)
            hit = np.isfinite(frame.depth)
            self.assertGreater(hit.mean(), 0.2)
            self.assertTrue((frame.rgba[..., 3][hit] == 255).all())
            self.assertTrue((frame.rgba[..., 3][~hit] == 0).all())
            self.assertEqual(frame.image().shape, (48, 64, 3))
            # The frame's depth where a pick (the reference renderer) finds the plane x = 0.
            p = rs.pick(32.5, 24.5)
            self.assertTrue(p["hit"])
            self.assertAlmostEqual(p["world"][0], 0.0, places=9)
            self.assertLess(abs(frame.depth[24, 32] - p["depth"]) / p["depth"], 1e-5)
            # Another camera: the orbit helper turns it about its up axis.
            turned = rs.render(modelview=raystream.orbit_modelview(opened, 0.4))
            self.assertFalse(np.array_equal(turned.depth, frame.depth))
            # Parameters, and errors that name the field.
            rs.set_params(iso=0.75)
            moved = rs.render()
            self.assertAlmostEqual(rs.pick(32.5, 24.5)["world"][0], 0.5, places=9)
            self.assertFalse(np.array_equal(moved.depth, frame.depth))
            with self.assertRaises(raystream.ServerError) as e:
                rs.set_params(mode="nonsense")
            self.assertEqual((e.exception.code, e.exception.field), ("invalid_field", "mode"))
            # A camera path to files.
            frames = rs.render_path({"preset": "orbit", "frames": 3}, out=os.path.join(tmp, "orbit", "f%02d.png"))
            self.assertEqual(len(frames), 3)
            self.assertEqual(sorted(os.listdir(os.path.join(tmp, "orbit"))), ["f00.png", "f01.png", "f02.png"])
            # A slice with its values: the ramp's (x + 1) / 2.
            msg, rgba, values = rs.slice({"axis": "z", "position": 0.0}, size=(32, 32))
            self.assertEqual(rgba.shape, (32, 32, 4))
            s0, _, s1, _ = msg["rect"]
            x = s0 + (np.arange(32) + 0.5) * (s1 - s0) / 32
            np.testing.assert_allclose(values[16], (x + 1) / 2, atol=1e-6)
            self.assertGreater(rs.stats()["frames_full"], 0)

    def test_command_line(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "frame.png")
            r = subprocess.run([sys.executable, "-m", "raystream", "--url", self.server.url, "--scene", "default",
                                "--size", "40x30", "--out", out], capture_output=True, text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr)
            from PIL import Image
            self.assertEqual(Image.open(out).size, (40, 30))


if __name__ == "__main__":
    unittest.main()
