"""The raystream CLI on real data: info, render (fast and reference), camera paths, bad input.

Run by ctest (tests/CMakeLists.txt), which sets RAYSTREAM_BIN and RAYSTREAM_ROOT.
Every test uses its own temporary folder.
"""
import json
import os
import struct
import subprocess
import tempfile
import textwrap
import unittest
import numpy as np

BIN = os.environ.get("RAYSTREAM_BIN", "build/bin/raystream")
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CH2BETTER = "/usr/share/mricron/templates/ch2better.nii.gz"
DEFAULT_SCENE = os.path.join(ROOT, "configs", "scenes", "default.json")


def run(*args, check=True):
    p = subprocess.run([BIN, *args], capture_output=True, text=True, timeout=600)
    # A crash (signal) is never acceptable, whatever the input.
    assert p.returncode >= 0, f"raystream killed by signal {-p.returncode}: {args}\n{p.stderr}"
    if check and p.returncode != 0:
        raise AssertionError(f"raystream {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def stats_lines(stdout):
    return [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]


class Temp(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="raystream-cli-")
        self.dir = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def path(self, name):
        return os.path.join(self.dir, name)

    def write_json(self, name, obj):
        with open(self.path(name), "w") as f:
            json.dump(obj, f)
        return self.path(name)


@unittest.skipUnless(os.path.exists(CH2BETTER), "mricron-data is not installed")
class Info(Temp):
    def test_ch2better(self):
        out = run("info", CH2BETTER).stdout
        self.assertIn("301 x 370 x 316", out)
        self.assertIn("0.5 mm", out)
        self.assertIn("uint8", out)
        self.assertIn("range 0 .. 130", out)

    def test_json(self):
        info = json.loads(run("info", CH2BETTER, "--json").stdout)
        self.assertEqual(info["dims"], [301, 370, 316])
        self.assertEqual(info["unit"], "mm")
        self.assertEqual(info["fields"][0]["type"], "uint8")
        self.assertAlmostEqual(info["spacing"][0], 0.5, places=6)
        self.assertGreater(info["memory"]["owned_bytes"], 301 * 370 * 316)

    def test_point_sets(self):
        gen = os.path.join(ROOT, "tests", "data", "make_particles.py")
        csv = os.path.join(self.dir, "p.csv")
        subprocess.run(["/usr/bin/python3", gen, csv, "--count", "200", "--steps", "3", "--missing", "0.05"], check=True)
        out = run("info", csv).stdout
        self.assertIn("kind:       point set", out)
        self.assertIn("200 per step (matched across steps by id)", out)
        self.assertIn("velocity         vector", out)
        info = json.loads(run("info", csv, "--json").stdout)
        self.assertEqual((info["kind"], info["count"], info["steps"]), ("points", 200, 3))
        self.assertEqual([a["name"] for a in info["attributes"]], ["speed", "velocity", "height"])
        series = os.path.join(self.dir, "s.vtp.series")
        subprocess.run(["/usr/bin/python3", gen, series, "--count", "50", "--steps", "2"], check=True)
        self.assertEqual(json.loads(run("info", series, "--json").stdout)["steps"], 2)
        one = json.loads(run("info", "--points", os.path.join(self.dir, "s_0000.vtp"), "--json").stdout)
        self.assertEqual(one["count"], 50)
        with open(os.path.join(self.dir, "bad.csv"), "w") as f:
            f.write("x,y\n1,2\n")
        p = run("info", os.path.join(self.dir, "bad.csv"), check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("no position columns", p.stderr)

    def test_generator_and_mesh(self):
        out = run("info", "gen:tetcube:2").stdout
        self.assertIn("320 (192 boundary faces", out)
        out = run("info", "gen:marschner-lobb:32x16x8:type=uint16").stdout
        self.assertIn("32 x 16 x 8", out)
        self.assertIn("uint16", out)

    def test_help(self):
        for cmd in (["--help"], ["info", "--help"], ["render", "--help"]):
            p = run(*cmd)
            self.assertIn("usage:", p.stdout)


@unittest.skipUnless(os.path.exists(CH2BETTER), "mricron-data is not installed")
class Render(Temp):
    def test_default_scene_matches_the_reference(self):
        out = self.path("brain.png")
        p = run("render", "--scene", DEFAULT_SCENE, "--size", "160x160", "--out", out,
                "--compare-reference", "--depth-out", self.path("brain.exr"))
        self.assertEqual(png_size(out), (160, 160))
        with open(self.path("brain.exr"), "rb") as f:
            self.assertEqual(f.read(4), b"\x76\x2f\x31\x01")  # OpenEXR magic
        s = stats_lines(p.stdout)[0]
        # The brain fills a good part of the view (the view is not empty or full).
        self.assertGreater(s["hit_pixels"], 0.2 * 160 * 160)
        self.assertLess(s["hit_pixels"], 0.8 * 160 * 160)
        e = s["error"]
        self.assertLessEqual(e["hit_mismatch_frac"], 0.002, e)
        self.assertLessEqual(e["depth_err_p999"], 1e-3, e)
        self.assertGreaterEqual(e["psnr_db"], 45, e)

    def test_slices_pick_and_colour_tables(self):
        # A slice through a ramp seen from +z: the pick lands on the plane z = 0.25 with the ramp's
        # value (x + 1) / 2 there; the colour table comes from --colormaps-dir.
        scene = {"objects": [{"data": "gen:ramp:33:dir=x", "mode": "slice", "slices": [{"axis": "z", "position": 0.25}],
                              "colormap": "NIH_fire"}],
                 "camera": {"view_direction": [0, 0, 1], "up": [0, 1, 0]}, "size": [64, 64]}
        path = self.write_json("slice.json", scene)
        out = self.path("slice.png")
        luts = "/usr/share/mricron/lut"
        if not os.path.isdir(luts):
            self.skipTest(f"{luts} is not installed")
        p = run("render", "--scene", path, "--out", out, "--pick", "40.5,32.5", "--colormaps-dir", luts,
                "--compare-reference")
        pick = next(json.loads(l)["pick"] for l in p.stdout.splitlines() if l.startswith('{"pick"'))
        self.assertTrue(pick["hit"] and pick["slice"])
        self.assertAlmostEqual(pick["world"][2], 0.25, places=9)
        self.assertAlmostEqual(pick["value"], (pick["world"][0] + 1) / 2, places=9)
        e = stats_lines(p.stdout)[0]["error"]
        self.assertEqual(e["hit_mismatch_frac"], 0)
        self.assertLessEqual(e["max_abs"], 1)
        # Without the tables the name is unknown; a bad --pick is refused, each with one clear line.
        bad = run("render", "--scene", path, "--out", out, check=False)
        self.assertEqual(bad.returncode, 1)
        self.assertIn("'NIH_fire' is not one of grayscale", bad.stderr)
        bad = run("render", "--scene", path, "--out", out, "--colormaps-dir", luts, "--pick", "4,x", check=False)
        self.assertEqual(bad.stderr.strip(), "raystream render: --pick '4,x' is not X,Y (pixel coordinates >= 0)")

    def test_mip_matches_the_reference(self):
        with open(DEFAULT_SCENE) as f:
            scene = json.load(f)
        scene["objects"][0]["mode"] = "mip"
        path = self.write_json("mip.json", scene)
        p = run("render", "--scene", path, "--size", "96x96", "--out", self.path("mip.png"),
                "--compare-reference")
        e = stats_lines(p.stdout)[0]["error"]
        # Samples at cell exits (thesis 3.17) miss maxima inside cells; on this uint8 MRI
        # with one-voxel edges that costs up to ~8 % at a few silhouette pixels, where the
        # maximum is also near 0 (so a few rays differ in whether they show anything).
        self.assertLessEqual(e["hit_mismatch_frac"], 0.002, e)
        self.assertLessEqual(e["value_max_abs"], 0.10, e)
        self.assertLessEqual(e["value_mean_abs"], 0.002, e)
        self.assertGreaterEqual(e["psnr_db"], 45, e)

    def test_reference_renders_tet_meshes(self):
        scene = {"objects": [{"data": "gen:tetcube:2", "mode": "opaque"}], "size": [48, 48]}
        path = self.write_json("tets.json", scene)
        p = run("render", "--scene", path, "--out", self.path("tets.png"), "--reference", "--stats")
        self.assertGreater(stats_lines(p.stdout)[0]["hit_pixels"], 200)
        # The fast path (skd-tree, SIMD) agrees with it.
        for mode in ["opaque", "iso", "volume", "mip", "xray"]:
            scene["objects"][0]["mode"] = mode
            path = self.write_json(f"tets_{mode}.json", scene)
            p = run("render", "--scene", path, "--out", self.path(f"tets_{mode}.png"), "--compare-reference",
                    "--stats")
            s = stats_lines(p.stdout)[0]
            self.assertIn("skd-tree", s["renderer"])
            self.assertLessEqual(s["error"]["hit_mismatch_frac"], 0.003, mode)
            self.assertGreaterEqual(s["error"]["psnr_db"], 40.0, mode)

    def test_repeat_and_threads(self):
        scene = {"objects": [{"data": "gen:marschner-lobb:48", "iso": 0.5}], "size": [64, 64]}
        path = self.write_json("ml.json", scene)
        p = run("render", "--scene", path, "--out", self.path("ml.png"), "--repeat", "3",
                "--threads", "1", "--tile", "16", "--stats")
        s = stats_lines(p.stdout)[0]
        self.assertEqual(s["repeat"], 3)
        self.assertLessEqual(s["ms_min"], s["ms_median"])


AAL = "/usr/share/mricron/templates/aal.nii.gz"
BENCH_KEYS = ["mode", "accel", "width", "height", "frames", "threads", "fps", "ms_per_frame_median",
              "mrays_per_s", "build_s", "data_bytes", "accel_bytes"]
ERROR_KEYS = ["hit_mismatch_frac", "depth_err_p50", "depth_err_p999", "rmse", "psnr_db", "max_abs"]


def bench(*args):
    return json.loads(run("bench", *args, "--json").stdout)


class Bench(Temp):
    def test_json_fields_and_reference_error(self):
        b = bench("--data", "gen:marschner-lobb:40", "--mode", "iso", "--iso", "0.5", "--frames", "3",
                  "--size", "64x64", "--reference", "--reference-frames", "2")
        for key in BENCH_KEYS:
            self.assertIn(key, b)
        for key in ERROR_KEYS:
            self.assertIn(key, b["error"])
        self.assertEqual((b["mode"], b["accel"], b["width"], b["frames"]), ("iso", "minmax-opt", 64, 3))
        self.assertLessEqual(b["error"]["hit_mismatch_frac"], 0.002)
        self.assertLessEqual(b["error"]["depth_err_p999"], 1e-3)
        self.assertGreater(b["fps"], 0)
        self.assertLessEqual(b["accel_bytes"], b["data_bytes"])

    def test_every_accel_and_mode(self):
        runs = [
            ("gen:marschner-lobb:32", "iso", "none", []), ("gen:marschner-lobb:32", "iso", "minmax", []),
            ("gen:marschner-lobb:32", "semi-iso-below", "minmax-opt", []),
            ("gen:marschner-lobb:32", "semi-iso-above", "max-opt", ["--shadows"]),
            ("gen:marschner-lobb:32", "mip", "max-opt", ["--mip-levels", "32"]),
            ("gen:mask:32", "iso", "bit", []), ("gen:labels:32", "iso", "bitmask", ["--labels", "2,3"]),
        ]
        for data, mode, accel, extra in runs:
            with self.subTest(mode=mode, accel=accel):
                b = bench("--data", data, "--mode", mode, "--accel", accel, "--frames", "2", "--size", "48x48",
                          "--packet", "4", "--reference", "--reference-frames", "1", *extra)
                self.assertEqual(b["accel"], accel)
                e = b["error"]
                if mode == "mip":
                    # Maxima in the lowest of 32 levels show black (no pixel): coverage differs
                    # at the faint rim of the volume.
                    self.assertLessEqual(e["hit_mismatch_frac"], 0.01, e)
                    self.assertLessEqual(e["max_abs"], 1 / 32 + 0.06, e)
                else:
                    self.assertLessEqual(e["hit_mismatch_frac"], 0.003, e)
                    self.assertLessEqual(e["depth_err_p999"], 1e-3, e)

    def test_time_series_playback(self):
        b = bench("--data", "gen:marschner-lobb:24:steps=4", "--mode", "iso", "--iso", "0.5", "--play",
                  "--frames", "8", "--size", "48x48")
        self.assertEqual((b["play"], b["time_steps"]), (True, 4))
        self.assertEqual(b["data_bytes"], 4 * b["data_bytes_per_step"])
        self.assertAlmostEqual(b["accel_bytes_per_step"] * 4, b["accel_bytes"])
        p = run("bench", "--data", "gen:sphere:8", "--mode", "iso", "--play", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("--play needs a grid with time steps", p.stderr)

    def test_upsample_keeps_the_surface(self):
        b = bench("--data", "gen:sphere:20", "--mode", "iso", "--iso", "0.6", "--frames", "1", "--size", "48x48",
                  "--upsample", "2")
        self.assertEqual(b["dims"], [40, 40, 40])

    @unittest.skipUnless(os.path.exists(CH2BETTER) and os.path.exists(AAL), "mricron-data is not installed")
    def test_real_data(self):
        b = bench("--data", CH2BETTER, "--mode", "iso", "--iso", "50", "--frames", "2", "--size", "96x96",
                  "--reference", "--reference-frames", "1")
        self.assertEqual(b["dims"], [301, 370, 316])
        self.assertLessEqual(b["error"]["hit_mismatch_frac"], 0.002)
        self.assertLessEqual(b["error"]["depth_err_p999"], 1e-3)
        self.assertLessEqual(b["accel_to_data"], 1.0)
        m = bench("--data", CH2BETTER, "--mode", "mip", "--frames", "2", "--size", "64x64")
        self.assertLessEqual(m["accel_to_data"], 0.5)
        l = bench("--data", AAL, "--mode", "iso", "--labels", "37,38", "--frames", "2", "--size", "64x64")
        self.assertEqual(l["accel"], "bitmask")

    def test_tet_modes_lost_rays_memory_and_deformation(self):
        for mode in ["opaque", "iso", "semi-iso-above", "semi-iso-below", "volume", "mip", "xray"]:
            with self.subTest(mode=mode):
                extra = ["--no-early-termination", "--deform"] if mode == "volume" else []
                b = bench("--data", "gen:tetcube:3", "--mode", mode, "--frames", "4", "--size", "64x64",
                          "--reference", "--reference-frames", "1", *extra)
                self.assertEqual((b["accel"], b["tets"]), ("skd-tree", 2560))
                self.assertIn("tet-" + mode, b["renderer"])
                self.assertLessEqual(b["error"]["hit_mismatch_frac"], 0.003, b["error"])
                self.assertGreaterEqual(b["error"]["psnr_db"], 40.0, b["error"])
                self.assertLessEqual(b["accel_bytes_per_tet"], 150.0)
                if mode in ("volume", "mip", "xray"):
                    self.assertEqual(b["lost_rays"], 0)
                else:
                    self.assertNotIn("lost_rays", b)
                if mode == "volume":
                    self.assertFalse(b["early_termination"])
                    d = b["deform"]
                    self.assertGreater(d["update_s"], 0.0)
                    self.assertEqual(d["lost_rays"], 0)
                    self.assertGreater(d["fps"], 0.0)
        p = run("bench", "--data", "gen:tetcube:2", "--mode", "volume", "--tf", "nosuch.json", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("nosuch.json", p.stderr)
        tf = self.write_json("tf.json", {"points": [[0, 0, 0, 0, 0], [1, 1, 0.5, 0, 0.8]]})
        b = bench("--data", "gen:tetcube:2", "--mode", "volume", "--tf", tf, "--frames", "1", "--size", "32x32")
        self.assertGreater(b["fps"], 0)
        p = run("bench", "--data", "gen:sphere:8", "--mode", "opaque", check=False)
        self.assertIn("for tet meshes", p.stderr)

    def test_grid_dvr_and_xray_with_and_without_skipping(self):
        tf = self.write_json("tf.json", {"points": [[0, 0, 0, 0, 0], [0.5, 1, 0.5, 0, 0], [1, 1, 1, 1, 0.8]]})
        for mode in ["dvr", "xray"]:
            runs = {}
            for accel in ["auto", "none"]:
                b = bench("--data", "gen:marschner-lobb:32", "--mode", mode, "--accel", accel, "--tf", tf,
                          "--frames", "2", "--size", "64x64", "--step", "0.5", "--reference", "--reference-frames", "1")
                self.assertEqual(b["mode"], "volume" if mode == "dvr" else "xray")
                self.assertGreaterEqual(b["error"]["psnr_db"], 40.0, b["error"])
                self.assertEqual(b["sample_step"], 0.5)
                runs[accel] = b
            self.assertIn("skipping", runs["auto"]["renderer"])
            self.assertIn("every cell", runs["none"]["renderer"])
        p = run("bench", "--data", "gen:sphere:8", "--mode", "dvr", "--step", "0", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("--step", p.stderr)

    def test_bad_arguments(self):
        p = run("bench", "--data", "gen:sphere:8", "--mode", "nosuch", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("--mode 'nosuch'", p.stderr)
        p = run("bench", "--data", "gen:sphere:8", "--mode", "iso", "--accel", "max-opt", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("keeps only maxima", p.stderr)
        p = run("bench", "--data", "gen:sphere:8", "--mode", "iso", "--accel", "bit", check=False)
        self.assertIn("needs a boolean field", p.stderr)


class BenchEncode(Temp):
    def test_every_encoding_reports_size_time_and_error(self):
        scene = self.write_json("scene.json", {
            "objects": [{"data": "gen:marschner-lobb:40", "mode": "iso", "iso": 0.5}], "size": [128, 128]})
        b = json.loads(run("bench-encode", "--scene", scene, "--frames", "2", "--size", "128x128", "--json").stdout)
        self.assertEqual(b["frames"], 2)
        rows = {r["encoding"]: r for r in b["results"]}
        default = rows["jpeg85 + u16 deflate (default)"]
        for key in ["encode_ms", "bytes_per_frame", "psnr_db", "depth_err_p99_cells", "wrong_merge_frac"]:
            self.assertIn(key, default)
        # Lossless encodings decode exactly; lossy ones get better with more bits.
        self.assertGreaterEqual(rows["raw"]["psnr_db"], 99)
        self.assertGreaterEqual(rows["png"]["psnr_db"], 99)
        self.assertLess(rows["jpeg50"]["psnr_db"], rows["jpeg95"]["psnr_db"])
        self.assertGreater(rows["jpeg85"]["psnr_db"], 30)
        self.assertEqual(rows["depth f32 zstd"]["depth_err_max_cells"], 0)
        self.assertLess(rows["depth u24 zstd"]["depth_err_max_cells"], rows["depth u16 zstd"]["depth_err_max_cells"])
        # 16-bit depth between near and far: an error well below a cell, almost no wrong merges.
        self.assertLess(default["depth_err_max_cells"], 0.05)
        self.assertLess(default["wrong_merge_frac"], 1e-3)
        self.assertLess(rows["depth u16 zstd"]["bytes_per_frame"], rows["depth u16 none"]["bytes_per_frame"])

    def test_bad_arguments(self):
        p = run("bench-encode", "--frames", "0", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("--frames", p.stderr)


class CameraPaths(Temp):
    def test_orbit_preset_writes_numbered_frames(self):
        scene = self.write_json("s.json", {"objects": [{"data": "gen:sphere:24", "iso": 0.6}]})
        path = self.write_json("orbit.json", {"preset": "orbit", "frames": 4, "axis": [1, 1, 0]})
        p = run("render", "--scene", scene, "--camera-path", path, "--size", "40x30",
                "--out", self.path("f.png"), "--stats")
        lines = stats_lines(p.stdout)
        self.assertEqual([l["frame"] for l in lines], [0, 1, 2, 3])
        for i in range(4):
            self.assertEqual(png_size(self.path(f"f_{i:04d}.png")), (40, 30))
            self.assertGreater(lines[i]["hit_pixels"], 100)

    def test_keyframes_and_printf_pattern(self):
        scene = self.write_json("s.json", {"objects": [{"data": "gen:sphere:24", "iso": 0.6}]})
        path = self.write_json("keys.json", {"frames": 3, "keyframes": [
            {"frame": 0, "eye": [0, 0, 4], "target": [0, 0, 0]},
            {"frame": 2, "eye": [4, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]})
        run("render", "--scene", scene, "--camera-path", path, "--size", "32x32",
            "--out", os.path.join(self.dir, "k%02d.png"))
        for i in range(3):
            self.assertTrue(os.path.exists(self.path(f"k{i:02d}.png")))


    def test_play_renders_every_time_step_against_the_reference(self):
        scene = self.write_json("s.json", {"objects": [{"data": "gen:marschner-lobb:32:steps=3", "mode": "volume",
                                                        "time": 1}]})
        p = run("render", "--scene", scene, "--play", "--size", "64x64", "--out", self.path("t.png"),
                "--compare-reference")
        lines = stats_lines(p.stdout)
        self.assertEqual([l["time"] for l in lines], [[1], [2], [0]])
        for l in lines:
            self.assertGreaterEqual(l["error"]["psnr_db"], 40, l)
        frames = [open(self.path(f"t_{i:04d}.png"), "rb").read() for i in range(3)]
        self.assertEqual(len(set(frames)), 3, "time steps differ")
        path = self.write_json("orbit.json", {"preset": "orbit", "frames": 5})
        p = run("render", "--scene", scene, "--play", "--camera-path", path, "--size", "32x32",
                "--out", self.path("o%03d.png"), "--stats")
        self.assertEqual([l["time"][0] for l in stats_lines(p.stdout)], [1, 2, 0, 1, 2])
        still = self.write_json("still.json", {"objects": [{"data": "gen:sphere:8"}]})
        p = run("render", "--scene", still, "--play", "--out", self.path("x.png"), check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("--play needs an object with time steps", p.stderr)
        p = run("render", "--scene", scene, "--play", "--out", self.path("x%s.png"), check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("one %d", p.stderr)


class BadInput(Temp):
    def expect_error(self, args, message):
        p = run(*args, check=False)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn(message, p.stderr)

    def test_bad_files(self):
        self.expect_error(["info", self.path("nothing.nii")], "does not exist")
        with open(self.path("junk.nii"), "wb") as f:
            f.write(os.urandom(2000))
        self.expect_error(["info", self.path("junk.nii")], "junk.nii")
        with open(self.path("junk.vtk"), "wb") as f:
            f.write(b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4000 4000 4000\n")
        self.expect_error(["info", self.path("junk.vtk")], "truncated or wrong header")
        self.expect_error(["info", "gen:nothing:8"], "unknown generator")

    def test_bad_scenes(self):
        bad_mode = self.write_json("m.json", {"objects": [{"data": "gen:sphere:8", "mode": "dvr"}]})
        self.expect_error(["render", "--scene", bad_mode, "--out", self.path("x.png")], "objects[0].mode")
        missing = self.write_json("d.json", {"objects": [{"data": "no/such/file.nii"}]})
        self.expect_error(["render", "--scene", missing, "--out", self.path("x.png")], "does not exist")
        nan_cam = self.path("n.json")
        with open(nan_cam, "w") as f:
            f.write('{"objects": [{"data": "gen:sphere:8"}], "camera": {"modelview": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],'
                    ' "projection": [1,0,0,0, 0,1,0,0, 0,0,0,0, 0,0,0,0]}}')
        self.expect_error(["render", "--scene", nan_cam, "--out", self.path("x.png")], "projection must be")
        with open(self.path("broken.json"), "w") as f:
            f.write("{ not json")
        self.expect_error(["render", "--scene", self.path("broken.json"), "--out", self.path("x.png")],
                          "is not valid JSON")

    def test_bad_arguments(self):
        good = self.write_json("g.json", {"objects": [{"data": "gen:sphere:8"}]})
        self.expect_error(["render", "--scene", good], "--out is required")
        self.expect_error(["render", "--scene", good, "--out", self.path("x.png"), "--size", "0x10"], "--size")
        self.expect_error(["render", "--scene", good, "--out", self.path("x.png"), "--bogus"], "unknown option")
        self.expect_error(["render", "--scene", good, "--out", self.path("x.png"), "--threads", "many"],
                          "--threads")
        self.expect_error(["render", "--scene", good, "--out", self.path("x.unknownext")], "x.unknownext")
        p = run("frobnicate", check=False)
        self.assertEqual(p.returncode, 2)


if __name__ == "__main__":
    unittest.main()


MAKE_TET_MESH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "make_tet_mesh.py")
MAKE_SURFACE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "make_surface.py")


def gmsh_available():
    return subprocess.run(["/usr/bin/python3", "-c", "import gmsh"], capture_output=True).returncode == 0


def make_mesh(test, name, *args):
    """tests/data/make_tet_mesh.py into the test's folder."""
    if not gmsh_available():
        test.fail("python3-gmsh is not installed (docker/packages.txt, group test)")
    out = test.path(name)
    subprocess.run(["/usr/bin/python3", MAKE_TET_MESH, out, *args], check=True, capture_output=True, text=True)
    return out


class TetMeshes(Temp):
    """Real unstructured meshes made by gmsh (tests/data/make_tet_mesh.py): non-convex,
    several regions, inverted tets. The fast tet path against the reference, every mode."""

    def make(self, name, *args):
        return make_mesh(self, name, *args)

    def compare(self, scene, name):
        path = self.write_json(name + ".json", scene)
        p = run("render", "--scene", path, "--out", self.path(name + ".png"), "--compare-reference", "--stats")
        return stats_lines(p.stdout)[0]

    def test_bracket_regions_every_mode(self):
        mesh = self.make("bracket.vtu", "--size", "0.2", "--flip-fraction", "0.3")
        info = run("info", mesh).stdout
        self.assertIn("regions from cell array 'region'", info)
        modes = [("opaque", {}), ("iso", {"iso": 2.0, "color_field": "wave"}),
                 ("semi-iso-below", {"iso": 2.0}), ("volume", {}), ("mip", {}), ("xray", {}),
                 ("opaque", {"labels": [1], "mesh_edges": True}), ("volume", {"labels": [0]})]
        for mode, extra in modes:
            obj = {"data": mesh, "mode": mode, **extra}
            s = self.compare({"objects": [obj], "size": [96, 96]}, f"bracket_{mode}")
            e = s["error"]
            self.assertGreater(s["hit_pixels"], 500, (mode, extra))
            self.assertLessEqual(e["hit_mismatch_frac"], 0.003, (mode, extra, e))
            self.assertGreaterEqual(e["psnr_db"], 30.0 if extra.get("mesh_edges") else 40.0, (mode, extra, e))

    def test_torus_knot_is_entered_several_times(self):
        mesh = self.make("knot.vtu", "--shape", "torus-knot", "--size", "0.25")
        for mode in ["volume", "xray", "mip", "opaque"]:
            s = self.compare({"objects": [{"data": mesh, "mode": mode}], "size": [96, 96]}, f"knot_{mode}")
            self.assertLessEqual(s["error"]["hit_mismatch_frac"], 0.003, (mode, s["error"]))
            self.assertGreaterEqual(s["error"]["psnr_db"], 40.0, (mode, s["error"]))

    def test_regions_of_a_mesh_without_regions_is_a_clear_error(self):
        scene = {"objects": [{"data": "gen:tetcube:2", "mode": "opaque", "labels": [1]}], "size": [32, 32]}
        p = run("render", "--scene", self.write_json("bad.json", scene), "--out", self.path("x.png"), check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("no per-tet 'region' cell field", p.stderr)


class RealMeshAccuracy(Temp):
    """Issue 23's real-data classes on the suite's own meshes (tests/data/make_tet_mesh.py):
    the fast tet paths against the double reference with `raystream bench --reference`.

    - Iso on a gmsh aneurysm (gmsh-doc's vessel surface) with a Laplace potential and on the
      bracket's wave field: rays that graze the surface took a hit where they only came near
      it (a layer or 5 mean edges away) until such hits were decided again in double
      (TetRenderer::exactCrossing, verifyClose, needsPolish). Targets: hit mismatch <= 1e-3,
      depth p99.9 <= 1e-3 mean edges, and no far hit (max <= 1e-2).
    - Volume rendering of a sliver-rich jittered cavity: 0 lost rays (cracks), with the real
      exits at concave edges of the cavity counted apart (concave_exits)."""

    def make(self, name, *args):
        return make_mesh(self, name, *args)

    def bench(self, mesh, *args):
        p = run("bench", "--data", mesh, "--json", *args)
        return json.loads(p.stdout.strip().splitlines()[-1])

    def check_iso(self, mesh, field, iso, size="192x192"):
        s = self.bench(mesh, "--field", field, "--mode", "iso", "--iso", str(iso), "--size", size, "--frames", "4",
                       "--reference", "--reference-frames", "4")
        e = s["error"]
        what = (mesh, field, iso, e)
        self.assertGreater(sum(c["pixels"] for c in e["depth_err_by_class"].values()), 300, what)
        self.assertLessEqual(e["hit_mismatch_frac"], 1e-3, what)
        self.assertLessEqual(e["depth_err_p999"], 1e-3, what)
        self.assertLessEqual(e["depth_err_max"], 1e-2, what)
        # where the worst pixels are, for the record
        self.assertLessEqual(len(e["worst_pixels"]), 5, what)

    def test_aneurysm_iso_of_a_laplace_potential(self):
        mesh = self.make("aneurysm.vtu", "--shape", "aneurysm", "--field", "laplace")
        for iso in (0.5, 0.3, 0.7):
            self.check_iso(mesh, "potential", iso)

    def test_bracket_iso_of_the_wave_field(self):
        mesh = self.make("bracket.vtu")
        self.check_iso(mesh, "wave", 0.5, "256x256")

    def test_jittered_cavity_volume_loses_no_ray(self):
        mesh = self.make("cavity.vtu", "--shape", "shell", "--jitter", "0.4", "--field", "laplace")
        s = self.bench(mesh, "--field", "potential", "--mode", "volume", "--size", "512x512", "--frames", "8")
        self.assertEqual(s["lost_rays"], 0, s)
        # The cavity's grazing rays leave and re-enter at once: real exits, counted apart.
        self.assertGreater(s["concave_exits"], 0, s)


def vtk_available():
    return subprocess.run(["/usr/bin/python3", "-c", "import vtk"], capture_output=True).returncode == 0


# A tetrahedron's boundary: 4 points, 4 triangles, in each surface format by hand.
TET_POINTS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


class SurfaceFiles(Temp):
    """Triangle surfaces (issue 18): STL (binary, ASCII), OBJ, PLY (ASCII, binary), VTK
    polydata (.vtp, legacy .vtk) through `raystream info`; written by hand and by VTK's own
    writers; bad files are clear errors, never crashes."""

    def info(self, path):
        return json.loads(run("info", path, "--json").stdout)

    def write(self, name, data):
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(self.path(name), mode) as f:
            f.write(data)
        return self.path(name)

    def check_tet(self, path, fields=(), points=4):
        j = self.info(path)
        self.assertEqual(j["kind"], "surface", j)
        self.assertEqual(j["triangles"], 4, j)
        self.assertEqual(j["points"], points, j)
        self.assertEqual(j["degenerate_triangles"], 0, j)
        self.assertEqual(j["bounds"], [[0, 0, 0], [1, 1, 1]], j)
        self.assertEqual([f["name"] for f in j["fields"]], list(fields), j)

    def test_hand_written_files(self):
        ascii_stl = "solid tet\n"
        for f in TET_FACES:
            ascii_stl += " facet normal 0 0 0\n  outer loop\n"
            for v in f:
                ascii_stl += "   vertex %g %g %g\n" % TET_POINTS[v]
            ascii_stl += "  endloop\n endfacet\n"
        self.check_tet(self.write("tet.stl", ascii_stl + "endsolid tet\n"))
        binary = bytearray(b"binary tet".ljust(80, b" ")) + struct.pack("<I", 4)
        for f in TET_FACES:
            binary += struct.pack("<3f", 0, 0, 0)
            for v in f:
                binary += struct.pack("<3f", *TET_POINTS[v])
            binary += b"\0\0"
        self.check_tet(self.write("tetb.stl", bytes(binary)))
        obj = "".join("v %g %g %g\n" % p for p in TET_POINTS)
        obj += "".join("f %d %d %d\n" % tuple(v + 1 for v in f) for f in TET_FACES)
        self.check_tet(self.write("tet.obj", obj))
        # Negative (relative) indices and v//n forms, as exporters write them; VTK's reader
        # gives each face corner with a normal a point of its own.
        obj2 = "".join("v %g %g %g\n" % p for p in TET_POINTS) + "vn 0 0 1\n"
        obj2 += "".join("f %d//1 %d//1 %d//1\n" % tuple(v - 4 for v in f) for f in TET_FACES)
        self.check_tet(self.write("tet2.obj", obj2), ["Normals[0]", "Normals[1]", "Normals[2]"], points=12)
        head = ("ply\nformat {}\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                "property float temperature\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n")
        body = "".join("%g %g %g %g\n" % (*p, 10 * i) for i, p in enumerate(TET_POINTS))
        body += "".join("3 %d %d %d\n" % f for f in TET_FACES)
        # PLY: every scalar vertex property besides x, y, z is a field.
        self.check_tet(self.write("tet.ply", head.format("ascii 1.0") + body), ["temperature"])
        b = head.format("binary_little_endian 1.0").encode()
        b += b"".join(struct.pack("<4f", *p, 10 * i) for i, p in enumerate(TET_POINTS))
        b += b"".join(struct.pack("<B3i", 3, *f) for f in TET_FACES)
        self.check_tet(self.write("tetb.ply", b), ["temperature"])
        t = [f for f in self.info(self.path("tetb.ply"))["fields"] if f["name"] == "temperature"][0]
        self.assertEqual((t["min"], t["max"]), (0, 30))
        bigend = head.format("binary_big_endian 1.0").encode()
        bigend += b"".join(struct.pack(">4f", *p, 10 * i) for i, p in enumerate(TET_POINTS))
        bigend += b"".join(struct.pack(">B3i", 3, *f) for f in TET_FACES)
        self.check_tet(self.write("tetbe.ply", bigend), ["temperature"])
        legacy = "# vtk DataFile Version 3.0\ntet\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
        legacy += "".join("%g %g %g\n" % p for p in TET_POINTS)
        legacy += "POLYGONS 4 16\n" + "".join("3 %d %d %d\n" % f for f in TET_FACES)
        legacy += "POINT_DATA 4\nSCALARS pressure float 1\nLOOKUP_TABLE default\n1 2 3 4\n"
        self.check_tet(self.write("tet.vtk", legacy), ["pressure"])
        # A quad becomes two triangles (a fan), noted.
        quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
        j = self.info(self.write("quad.obj", quad))
        self.assertEqual(j["triangles"], 2, j)
        self.assertTrue(any("fans" in n for n in j["notes"]), j)

    @unittest.skipUnless(vtk_available(), "python3-vtk9 is not installed")
    def test_files_written_by_vtk(self):
        script = textwrap.dedent("""
            import sys, vtk
            s = vtk.vtkSphereSource(); s.SetThetaResolution(24); s.SetPhiResolution(12)
            e = vtk.vtkElevationFilter(); e.SetInputConnection(s.GetOutputPort())
            e.SetLowPoint(0, 0, -0.5); e.SetHighPoint(0, 0, 0.5); e.Update()
            out = sys.argv[1]
            def write(w, name, data, *setup):
                w.SetInputData(data); w.SetFileName(out + "/" + name)
                for f in setup: getattr(w, f)()
                w.Write()
            pd = e.GetOutput()
            write(vtk.vtkSTLWriter(), "s.stl", pd, "SetFileTypeToBinary")
            write(vtk.vtkSTLWriter(), "sa.stl", pd, "SetFileTypeToASCII")
            write(vtk.vtkPLYWriter(), "s.ply", pd)
            write(vtk.vtkOBJWriter(), "s.obj", pd)
            write(vtk.vtkXMLPolyDataWriter(), "s.vtp", pd)
            write(vtk.vtkPolyDataWriter(), "s.vtk", pd)
            st = vtk.vtkStripper(); st.SetInputData(pd); st.Update()
            write(vtk.vtkXMLPolyDataWriter(), "strips.vtp", st.GetOutput())
        """)
        subprocess.run(["/usr/bin/python3", "-c", script, self.dir], check=True, capture_output=True)
        for name in ("s.stl", "sa.stl", "s.ply", "s.obj", "s.vtp", "s.vtk", "strips.vtp"):
            j = self.info(self.path(name))
            self.assertEqual(j["triangles"], 480, (name, j))
            self.assertEqual(j["points"], 242, (name, j))
            self.assertAlmostEqual(j["bounds"][1][2], 0.5, places=6)
        names = [f["name"] for f in self.info(self.path("s.vtp"))["fields"]]
        self.assertIn("Elevation", names)
        self.assertIn("Normals[2]", names)
        self.assertTrue(any("strips" in n for n in self.info(self.path("strips.vtp"))["notes"]))
        text = run("info", self.path("s.ply")).stdout
        self.assertIn("triangle surface", text)
        self.assertIn("triangles: 480", text)

    def test_bad_files_are_clear_errors(self):
        pts = "".join("v %g %g %g\n" % p for p in TET_POINTS)
        cases = {
            "trunc.stl": (b"x" * 84 + b"\0" * 40, "is not an STL file"),
            "count.stl": (bytes(80) + struct.pack("<I", 1000) + bytes(50), "is not an STL file"),
            "range.obj": (pts + "f 1 2 9\n", "face vertex 9 of 4"),
            "zero.obj": (pts + "f 0 1 2\n", "face vertex 0"),
            "short.obj": (pts + "f 1 2\n", "needs 3 or more vertices"),
            "noface.obj": (pts, "needs vertices and faces"),
            "head.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n",
                         "no vertex element with x, y and z"),
            "huge.ply": ("ply\nformat ascii 1.0\nelement vertex 999999999\nproperty float x\nproperty float y\n"
                         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
                         "more than its"),
            "index.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                          "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "references vertex 7 of 3"),
            "ids.vtk": ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                        "POLYGONS 1 4\n3 0 1 5\n", "point id 5 of 3 points"),
            "size.vtk": ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                         "POLYGONS 1 9\n3 0 1 2\n", "values, CELLS says"),
            "twice.vtk": ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                          "POLYGONS 1 4\n3 0 1 2\nPOLYGONS 1 4\n3 0 1 2\n", "a second POLYGONS section"),
            "lines.vtk": ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                          "LINES 1 3\n2 0 1\n", "has no triangles"),
            # fuzz_surface findings: each crashed VTK's readers before the checks
            "texture.obj": (pts + "f 1/1/1 2/1/1 3/1/1\n", "face texture coordinate 1 of 0"),
            "rows.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                         "0 0 1 0\n0 1 0\n1 0 0\n3 0 1 2\n", "more values than its properties"),
            "ctrl.vtk": ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\x0bPOINTS 3 float\n"
                         "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n", "byte 11 at"),
            "version.vtk": ("# vtk DataFile Version 5\xf1\xf1.1\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
                            "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n", "the first line must be"),
            "nul.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1 0\n3\0\0 0 1 2\n", "a control character"),
            "slash.obj": (pts + "f 1/ 2 3\n", "bad face vertex '1/'"),
            "twice.ply": ("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement vertex 3\n"
                          "property float x\nproperty float y\nproperty float z\nelement face 1\n"
                          "property list uchar int vertex_indices\nend_header\n", "a second element 'vertex'"),
            "binary.vtk": ("# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\nPOINTS 3 float\n" + "\0" * 36,
                           "binary legacy POLYDATA is not supported"),
            "binary.stl": (b"solid \xff\xfe" + bytes(200), "binary bytes after 'solid'"),
            "nan.obj": ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "a vertex needs 3 numbers"),
            "nan.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n", "not finite"),
            "empty.vtp": ("<VTKFile type='PolyData'", "cannot read"),
        }
        for name, (data, message) in cases.items():
            p = run("info", self.write(name, data), check=False)
            self.assertEqual(p.returncode, 1, (name, p.stdout, p.stderr))
            self.assertIn(message, p.stderr, name)
            self.assertNotIn("Traceback", p.stderr)

    def test_bench_and_render_surfaces(self):
        """`raystream bench --data FILE --mode opaque --reference --json` (issue 18's keys) on
        a VTK-made sphere with point fields, and `raystream render` of a scene with it."""
        mesh = self.path("ball.vtp")
        subprocess.run(["/usr/bin/python3", MAKE_SURFACE, mesh, "--shape", "sphere", "--res", "48"], check=True,
                       capture_output=True, text=True)
        p = run("bench", "--data", mesh, "--mode", "opaque", "--field", "wave", "--size", "96x96", "--frames", "4",
                "--reference", "--reference-frames", "2", "--shadows", "--json")
        j = json.loads(p.stdout)
        self.assertEqual((j["kind"], j["triangles"], j["accel"]), ("surface", 2 * 48 * (24 - 2), "embree-bvh"))
        for key in ("build_s", "fps", "ms_per_frame_median", "accel_bytes", "bvh"):
            self.assertIn(key, j)
        self.assertGreater(j["fps"], 0)
        self.assertEqual(j["depth_unit"], "scene diagonal")
        e = j["error"]
        self.assertLessEqual(e["hit_mismatch_frac"], 1e-3, e)
        self.assertLessEqual(e["depth_err_p999"], 1e-4, e)  # issue 18's target
        self.assertGreaterEqual(e["psnr_db"], 40, e)
        # Surfaces take opaque only; grid options are refused by name.
        p = run("bench", "--data", mesh, "--mode", "iso", "--frames", "1", check=False)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("surfaces take opaque", p.stderr)
        p = run("bench", "--data", mesh, "--mode", "opaque", "--upsample", "2", "--frames", "1", check=False)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("--upsample is for grids", p.stderr)
        scene = self.write("scene.json", json.dumps({"objects": [
            {"data": mesh, "mode": "opaque", "field": "distance", "clip_box": {"min": [-2, -2, -2], "max": [2, 2, 0.3]}},
            {"data": "gen:sphere:24", "mode": "iso", "iso": 0.3}]}))
        out = self.path("x.png")
        p = run("render", "--scene", scene, "--size", "64x64", "--out", out, "--compare-reference")
        r = json.loads(p.stdout)
        self.assertIn("surface-opaque", r["renderer"])
        self.assertGreater(r["hit_pixels"], 500)
        self.assertLessEqual(r["error"]["hit_mismatch_frac"], 2e-3, r["error"])
        self.assertTrue(os.path.getsize(out) > 0)


def write_rotation_vtk(path, n=17):
    """The rotation field (-y, x, 0) of tests/data/make_vector_field.py."""
    subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_vector_field.py"), path,
                    "--n", str(n)], check=True, capture_output=True)


class Advect(Temp):
    def test_rotation_tracks_keep_their_radius_and_are_written(self):
        grid = self.path("rotation.vtk")
        write_rotation_vtk(grid)
        out = self.path("tracks.csv")
        p = run("advect", "--data", grid, "--vector", "velocity", "--seeds", "50", "--steps", "300",
                "--seed-box", "-0.6,-0.6,-0.4,0.6,0.6,0.4", "--out", out, "--json")
        j = json.loads(p.stdout)
        self.assertEqual(j["vector"], ["velocity[0]", "velocity[1]", "velocity[2]"])
        self.assertEqual((j["tracers"], j["integrator"]), (50, "rk4"))
        self.assertEqual(j["ends"]["steps"], 50)  # radius <= 0.85: none leaves [-1, 1]^2
        self.assertAlmostEqual(j["dt"], 0.25 * 0.125 / j["max_speed"])
        self.assertGreater(j["tracer_steps_per_s"], 0)
        tracks = {}
        with open(out) as f:
            self.assertEqual(f.readline().strip(), "track,point,x,y,z")
            for line in f:
                t, k, x, y, z = line.split(",")
                tracks.setdefault(int(t), []).append((float(x), float(y), float(z)))
        self.assertEqual(len(tracks), 50)
        for pts in tracks.values():
            self.assertEqual(len(pts), 301)
            r0 = (pts[0][0] ** 2 + pts[0][1] ** 2) ** 0.5
            for x, y, z in pts:
                self.assertAlmostEqual((x * x + y * y) ** 0.5, r0, places=6)
                self.assertAlmostEqual(z, pts[0][2], places=9)

    def test_bad_arguments(self):
        grid = self.path("rotation.vtk")
        write_rotation_vtk(grid, 5)
        p = run("advect", "--data", grid, "--vector", "wind", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("'wind[0]'", p.stderr)
        self.assertIn("'velocity[0]'", p.stderr)  # the fields that exist
        p = run("advect", "--data", grid, "--vector", "velocity", "--seed-box", "1,2,3", check=False)
        self.assertIn("--seed-box '1,2,3'", p.stderr)
        p = run("advect", "--data", grid, "--vector", "velocity", "--step-cells", "-1", check=False)
        self.assertIn("step_cells", p.stderr)
        # A tet mesh's field: the rotation about the cube's centre line keeps its circles.
        mesh = os.path.join(self.dir, "spin.vtu")
        subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_vector_field.py"), mesh, "--n", "6"], check=True)
        tracks = os.path.join(self.dir, "tet_tracks.csv")
        info = json.loads(run("advect", "--data", mesh, "--vector", "velocity", "--seeds", "20", "--steps", "50",
                              "--seed-box", "0.3,0.3,0.1,0.7,0.7,0.9", "--out", tracks, "--json").stdout)
        self.assertEqual((info["ends"]["steps"], info["data"]), (20, mesh))
        rows = np.loadtxt(tracks, delimiter=",", skiprows=1)
        for t in range(20):
            r = np.hypot(rows[rows[:, 0] == t, 2] - 0.5, rows[rows[:, 0] == t, 3] - 0.5)
            np.testing.assert_allclose(r, r[0], rtol=1e-6)
        # A tet mesh without the field is refused for the field.
        p = run("advect", "--data", "gen:tetcube:1", "--vector", "v", check=False)
        self.assertEqual(p.returncode, 1)
        self.assertIn("has no field 'v[0]'", p.stderr)
        self.assertIn("'distance'", p.stderr)
        p = run("advect", "--data", grid, check=False)
        self.assertIn("--vector is required", p.stderr)

    def test_the_casting_demos_flow(self):
        """The casting demo's velocity (tests/data/make_casting.py, coarse): a vector field of
        the raw sidecar; tracers in the metal move, those in air stay."""
        demo = self.path("casting")
        subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_casting.py"), demo,
                        "--size", "2.5", "--cell", "3", "--steps", "4"], check=True, capture_output=True)
        out = self.path("flow.csv")
        j = json.loads(run("advect", "--data", os.path.join(demo, "sim.raw.json"), "--vector", "velocity",
                           "--time", "3", "--seeds", "400", "--steps", "50", "--out", out, "--json").stdout)
        self.assertEqual(j["time_steps"], 4)
        self.assertAlmostEqual(j["max_speed"], 500.0, delta=1.0)
        moved = still = 0
        first, last = {}, {}
        with open(out) as f:
            next(f)
            for line in f:
                t, k, x, y, z = line.split(",")
                p = (float(x), float(y), float(z))
                first.setdefault(t, p)
                last[t] = p
        for t, p in first.items():
            d = sum((a - b) ** 2 for a, b in zip(p, last[t])) ** 0.5
            if d > 3.0:
                moved += 1
            elif d == 0.0:
                still += 1
        self.assertGreater(moved, 10)   # seeds in the metal (about a sixth of the box)
        self.assertGreater(still, 200)  # seeds in air
