"""The render server over real sockets: sessions, frames against `raystream render`,
camera paths, progressive frames, invalid messages, disconnects, auth, limits, budget.

Run by ctest (tests/CMakeLists.txt) with RAYSTREAM_BIN and RAYSTREAM_ROOT set.
"""
import asyncio
import json
import math
import os
import signal
import socket
import struct
import subprocess
import tempfile
import time
import unittest

import numpy as np
import websockets
from PIL import Image

from raw_ws import RawWebSocket
from server_fixture import BIN, ROOT, RunningServer
from raystream import RaystreamClient, ServerError, decode_tile, orbit_modelview

CH2BETTER = "/usr/share/mricron/templates/ch2better.nii.gz"
HAVE_DATA = os.path.exists(CH2BETTER)


def server_message_validator():
    """A validator of server messages against proto/server_messages.schema.json (with the
    schemas it refers to)."""
    import glob
    import jsonschema
    store = {}
    for path in glob.glob(os.path.join(ROOT, "proto", "*.schema.json")):
        with open(path) as fh:
            sch = json.load(fh)
        store[sch["$id"]] = sch
    base = "https://raystream.dev/proto/"
    return jsonschema.Draft202012Validator(store[base + "server_messages.schema.json"],
                                           resolver=jsonschema.RefResolver(base, None, store=store))


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 90))


def psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def shown_error(coarse, full):
    """protocol.md's estimated-error metric, measured: the coarse frame's colour upsampled
    bilinearly between texel centres (hit or miss from the nearest texel) against the full
    frame, RMS over pixels hit in either, as a fraction of 255."""
    h, w = full.rgba.shape[:2]
    ch, cw = coarse.rgba.shape[:2]

    def taps(n, m):
        u = (np.arange(n) + 0.5) * m / n - 0.5
        i0 = np.floor(u).astype(int)
        return np.clip(i0, 0, m - 1), np.clip(i0 + 1, 0, m - 1), (u - np.floor(u))

    y0, y1, fy = taps(h, ch)
    x0, x1, fx = taps(w, cw)
    c = coarse.rgba[..., :3].astype(np.float64)
    top = c[y0][:, x0] + (c[y0][:, x1] - c[y0][:, x0]) * fx[None, :, None]
    bottom = c[y1][:, x0] + (c[y1][:, x1] - c[y1][:, x0]) * fx[None, :, None]
    up = top + (bottom - top) * fy[:, None, None]
    ys = np.minimum(ch - 1, ((2 * np.arange(h) + 1) * ch) // (2 * h))
    xs = np.minimum(cw - 1, ((2 * np.arange(w) + 1) * cw) // (2 * w))
    hit = np.isfinite(coarse.depth[ys][:, xs]) | np.isfinite(full.depth)
    diff = (up - full.rgba[..., :3].astype(np.float64))[hit]
    return math.sqrt(float(np.mean(diff ** 2))) / 255.0 if diff.size else 0.0


async def open_budget_mip(c, size):
    """hello, the default scene in MIP with frames under a 30 frames/s budget (the budget
    first: set_params then renders a budget frame); returns `opened`."""
    await c.hello()
    opened = await c.open("default", size)
    await c.send({"type": "set_stream", "target_fps": 30})
    await c.recv_json({"stream"})
    await c.send({"type": "set_params", "mode": "mip"})
    await c.recv_json({"params"})
    return opened


def render_reference_cli(scene, modelview, projection, size, tmp):
    """`raystream render` of scene with an explicit camera: (rgb uint8, depth float32)."""
    scene = dict(scene)
    scene["camera"] = {"modelview": modelview, "projection": projection}
    path = os.path.join(tmp, "scene.json")
    with open(path, "w") as f:
        json.dump(scene, f)
    out, depth = os.path.join(tmp, "x.png"), os.path.join(tmp, "x.exr")
    subprocess.run([BIN, "render", "--scene", path, "--size", f"{size[0]}x{size[1]}", "--out", out,
                    "--depth-out", depth], check=True, capture_output=True)
    rgb = np.asarray(Image.open(out).convert("RGB"))
    # The EXR depth: read through raystream itself would need OIIO in Python; use the
    # server's lossless stream instead where exact depth matters (see test_lossless_stream).
    return rgb


@unittest.skipUnless(HAVE_DATA, "mricron-data is not installed")
class DefaultServer(unittest.TestCase):
    """One server on the mricron data root with the repo's scenes."""

    @classmethod
    def setUpClass(cls):
        cls.server = RunningServer({"data_root": "/usr/share/mricron/templates",
                                    "limits": {"max_message_bytes": 65536, "max_width": 2048, "max_height": 2048}})

    @classmethod
    def tearDownClass(cls):
        code, out = cls.server.stop()
        assert code == 0, f"server exited with {code}"
        assert "stopped" in out

    def client(self):
        return RaystreamClient(self.server.url)

    def test_health_metrics_and_http_paths(self):
        status, body = self.server.get("/healthz")
        self.assertEqual(status, 200)
        self.assertEqual(json.loads(body)["status"], "ok")
        m = self.server.metrics()
        for key in ["raystream_sessions", "raystream_bytes_sent_total", "raystream_frame_render_seconds_count",
                    "raystream_data_bytes", "raystream_accel_bytes", "raystream_process_resident_bytes"]:
            self.assertIn(key, m)
        self.assertEqual(self.server.get("/no/such/file")[0], 404)

    def test_default_scene_matches_raystream_render(self):
        async def go():
            async with self.client() as c:
                welcome = await c.hello()
                self.assertIn("default", welcome["scenes"])
                self.assertIn("ch2better.nii.gz", welcome["datasets"])
                opened = await c.open("default", (256, 256))
                self.assertEqual(opened["objects"][0]["dims"], [301, 370, 316])
                cam = opened["camera"]
                f = await c.render(cam["modelview"], cam["projection"], (256, 256))
                return opened, f
        opened, f = run(go())
        with open(os.path.join(ROOT, "configs", "scenes", "default.json")) as fh:
            scene = json.load(fh)
        with tempfile.TemporaryDirectory() as tmp:
            ref = render_reference_cli(scene, opened["camera"]["modelview"], opened["camera"]["projection"],
                                       (256, 256), tmp)
        got = f.image()
        # JPEG colour (quality 85): stated error PSNR >= 30 dB against the lossless render.
        self.assertGreaterEqual(psnr(got, ref), 30.0)
        hits = np.isfinite(f.depth)
        self.assertGreater(hits.mean(), 0.2)
        self.assertEqual(f.header["quality"], "full")
        self.assertEqual(f.header["scale"], 1)

    def test_lossless_stream_is_exact(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:marschner-lobb:48", "iso": 0.5}]}, (96, 80))
                await c.send({"type": "set_stream", "color": "raw", "depth": "f32", "depth_compression": "zstd",
                              "tile_size": 32})
                await c.recv_json({"stream"})
                cam = opened["camera"]
                f = await c.render(cam["modelview"], cam["projection"], (96, 80))
                await c.send({"type": "set_stream", "color": "png", "depth": "u24", "depth_compression": "deflate"})
                await c.recv_json({"stream"})
                await c.send({"type": "request_frame", "all": True})
                g = await c.read_frame()
                return opened, f, g
        opened, f, g = run(go())
        with tempfile.TemporaryDirectory() as tmp:
            ref = render_reference_cli({"objects": [{"data": "gen:marschner-lobb:48", "iso": 0.5}]},
                                       opened["camera"]["modelview"], opened["camera"]["projection"], (96, 80), tmp)
        np.testing.assert_array_equal(f.image(), ref)  # raw colour: identical pixels
        np.testing.assert_array_equal(g.rgba, f.rgba)  # PNG: lossless too
        finite = np.isfinite(f.depth)
        np.testing.assert_array_equal(np.isfinite(g.depth), finite)
        # uint24 within half a step of the tile's depth range.
        self.assertLess(np.max(np.abs(g.depth[finite] - f.depth[finite])), 1e-5 * np.max(f.depth[finite]))

    def test_screen_interpolation_from_scene_and_set_stream(self):
        # The scene's threshold reaches the session's frames (same pixels as `raystream render`
        # of that scene), set_stream changes it (0 = every pixel cast), and bad values are errors.
        scene = {"objects": [{"data": "gen:sphere:33", "iso": 0.5}], "screen_interpolation": 16}
        plain = {"objects": scene["objects"]}

        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open(scene, (96, 80))
                await c.send({"type": "set_stream", "color": "raw", "depth": "f32"})
                stream = await c.recv_json({"stream"})
                cam = opened["camera"]
                f = await c.render(cam["modelview"], cam["projection"], (96, 80))
                await c.send({"type": "set_stream", "screen_interpolation": 0})
                off = await c.recv_json({"stream"})
                g = await c.read_frame()  # a new image of the current camera
                await c.send({"type": "set_stream", "screen_interpolation": 256})
                err = await c.recv_json({"error"})
                return opened, stream, f, off, g, err
        opened, stream, f, off, g, err = run(go())
        self.assertEqual(opened["screen_interpolation"], 16)
        self.assertEqual(stream["screen_interpolation"], 16)
        self.assertEqual(off["screen_interpolation"], 0)
        self.assertEqual((err["code"], err["field"]), ("invalid_field", "screen_interpolation"))
        self.assertGreater(f.header["interpolated"], 0)
        self.assertLess(f.header["rays"], g.header["rays"])
        self.assertEqual(g.header["interpolated"], 0)
        with tempfile.TemporaryDirectory() as tmp:
            ref_on = render_reference_cli(scene, opened["camera"]["modelview"], opened["camera"]["projection"],
                                          (96, 80), tmp)
            ref_off = render_reference_cli(plain, opened["camera"]["modelview"], opened["camera"]["projection"],
                                           (96, 80), tmp)
        np.testing.assert_array_equal(f.image(), ref_on)
        np.testing.assert_array_equal(g.image(), ref_off)
        # A smooth sphere: the interpolated frame stays within 35 dB of the full one.
        self.assertGreaterEqual(psnr(f.image(), g.image()), 35.0)

    def test_camera_path_returns_every_frame(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                await c.open({"objects": [{"data": "gen:sphere:32", "iso": 0.6}]}, (64, 48))
                frames = await c.render_path({"preset": "orbit", "frames": 6, "axis": [1, 1, 0]}, (64, 48), "p1")
                return frames
        frames = run(go())
        self.assertEqual([f.header["path"]["index"] for f in frames], list(range(6)))
        self.assertTrue(all(f.header["path"]["count"] == 6 for f in frames))
        self.assertTrue(all(np.isfinite(f.depth).sum() > 100 for f in frames))
        self.assertFalse(np.array_equal(frames[0].rgba, frames[2].rgba))

    def test_unchanged_tiles_are_not_resent_and_params_change_the_image(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:marschner-lobb:40", "iso": 0.5}]}, (128, 128))
                cam = opened["camera"]
                first = await c.render(cam["modelview"], cam["projection"], (128, 128))
                await c.send({"type": "request_frame"})
                again = await c.read_frame()
                await c.send({"type": "set_params", "iso": 0.3})
                await c.recv_json({"params"})
                changed = await c.read_frame()
                return first, again, changed
        first, again, changed = run(go())
        self.assertGreater(first.header["tiles"], 0)
        self.assertEqual(again.header["tiles"], 0)  # the same picture: nothing sent
        np.testing.assert_array_equal(again.rgba, first.rgba)
        self.assertGreater(changed.header["tiles"], 0)
        self.assertFalse(np.array_equal(changed.depth, first.depth))

    def test_progressive_frames_while_moving(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:marschner-lobb:48", "iso": 0.5}]}, (128, 128))
                mv = list(opened["camera"]["modelview"])
                pr = opened["camera"]["projection"]
                for seq in range(1, 8):  # the camera moves (translation along x) every 20 ms
                    mv[12] = 0.02 * seq
                    await c.set_camera(mv, pr, (128, 128), seq)
                    await asyncio.sleep(0.02)
                frames = []
                while True:
                    f = await c.read_frame()
                    frames.append(f)
                    if f.header["seq"] == 7 and f.header["quality"] == "full":
                        return frames
        frames = run(go())
        coarse = [f for f in frames if f.header["quality"] == "coarse"]
        self.assertTrue(coarse, "no coarse frame while the camera moved")
        self.assertTrue(all(f.header["scale"] == 2 and f.header["width"] == 64 for f in coarse))
        # Latest camera wins: fewer frames than cameras, never an older camera after a newer one.
        seqs = [f.header["seq"] for f in frames]
        self.assertEqual(seqs, sorted(seqs))

    def test_frames_under_a_time_budget(self):
        """set_stream target_fps / max_error: budget frames while moving (any scale, every
        header saying what was chosen and its estimated error), refinement at rest up to
        full quality, the error measured once a camera was refined, bad values refused."""
        size = (128, 128)
        scene = {"objects": [{"data": "gen:marschner-lobb:64", "iso": 0.5}]}

        async def move(c, opened, first_seq, count, until_full=True):
            mv = list(opened["camera"]["modelview"])
            pr = opened["camera"]["projection"]
            for seq in range(first_seq, first_seq + count):
                mv[12] = 0.01 * seq
                await c.set_camera(mv, pr, size, seq)
                await asyncio.sleep(0.01)
            last = first_seq + count - 1
            frames = []
            while True:
                f = await c.read_frame()
                frames.append(f)
                if f.header["seq"] == last and (f.header["quality"] == "full" or not until_full):
                    return frames

        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open(scene, size)
                # Lossless colour: the test measures the error the server estimates.
                await c.send({"type": "set_stream", "color": "raw", "target_fps": 1000})
                stream = await c.recv_json({"stream"})
                self.assertEqual(stream["target_fps"], 1000)
                self.assertEqual(stream["max_error"], 0)
                first = await move(c, opened, 1, 12)
                second = await move(c, opened, 20, 12)
                # max_error below every budget rung: full quality only.
                await c.send({"type": "set_stream", "max_error": 1e-9})
                await c.recv_json({"stream"})
                third = await move(c, opened, 40, 6)
                errors = []
                for bad in [{"target_fps": -1}, {"target_fps": 1001}, {"target_fps": "fast"}, {"max_error": 1.5},
                            {"max_error": None}]:
                    await c.send({"type": "set_stream", **bad})
                    e = await c.recv_json({"error"})
                    errors.append((e["code"], e.get("field"), e["message"]))
                await c.send({"type": "ping"})
                await c.recv_json({"pong"})
                return first, second, third, errors
        first, second, third, errors = run(go())
        for f in first + second:
            h = f.header
            self.assertEqual(h["viewport"], list(size))
            self.assertEqual(h["width"], math.ceil(size[0] / h["scale"]))
            self.assertEqual(h["chosen"]["scale"], h["scale"])
            self.assertEqual(h["quality"] == "full", h["chosen"]["rung"] == 0)
            if h["quality"] == "full":
                self.assertEqual(h["estimated_error"], 0)
            elif h["scale"] > 1:
                self.assertGreater(h["estimated_error"], 0)
            self.assertEqual(h["chosen"]["budget_ms"], 1.0)
        # The first frame of each new camera: what the budget chose for it (later frames of
        # a camera are refinement steps while no newer camera waits).
        moving, seen = [], set()
        for f in first:
            if f.header["seq"] not in seen:
                seen.add(f.header["seq"])
                moving.append(f)
        self.assertTrue(all(f.header["quality"] == "coarse" for f in moving[1:]), "a new camera at full quality")
        # Nothing near full quality fits 1 ms (once the costs were measured).
        self.assertTrue(all(f.header["scale"] > 1.5 for f in moving[2:]), [f.header["scale"] for f in moving])
        # The first camera after a pause is a budget frame too (the second drag's first).
        self.assertEqual(second[0].header["quality"], "coarse")
        # Refinement: the last camera's frames never get coarser and end at full quality.
        refined = [f for f in first if f.header["seq"] == 12]
        scales = [f.header["scale"] for f in refined]
        self.assertEqual(scales, sorted(scales, reverse=True))
        self.assertEqual(scales[-1], 1)
        # The rest measured the error of the last camera's budget rungs (as the client shows
        # them: nearest-neighbour upsampled, object pixels, RGB); the second drag reports it.
        full12 = refined[-1]
        h, w = full12.rgba.shape[:2]
        measured = {}
        for f in refined[:-1]:
            measured.setdefault(f.header["chosen"]["rung"], shown_error(f, full12))
        self.assertTrue(all(e > 0 for e in measured.values()), measured)
        # The second drag reports the measured error for a rung measured before. Which rungs the
        # budget picks depends on the costs it measured, so on a loaded machine (the suite runs
        # two tests at once) the second drag may pick only rungs the last camera's refinement
        # did not pass through (seen in CI: refined through 8, then 7 or 9 chosen); then there
        # is nothing to compare.
        later = [f for f in second if f.header["chosen"]["rung"] in measured]
        if later:
            self.assertEqual(later[0].header["chosen"]["error_source"], "measured")
            rung = later[0].header["chosen"]["rung"]
            self.assertAlmostEqual(later[0].header["estimated_error"], measured[rung], delta=0.02 * measured[rung])
        self.assertTrue(all(f.header["quality"] == "full" for f in third), [f.header["scale"] for f in third])
        self.assertEqual([(code, field) for code, field, _ in errors],
                         [("invalid_field", "target_fps")] * 3 + [("invalid_field", "max_error")] * 2)
        for _, _, message in errors:
            self.assertTrue("target_fps" in message or "max_error" in message, message)

    def test_a_new_camera_cancels_the_refinement_of_the_last(self):
        """A full-quality refinement in progress (MIP of the brain at 1024^2: about 2 s here)
        is dropped when the next camera arrives: that camera's frame comes next, the dropped
        one never, and /metrics counts it."""
        size = (1024, 1024)

        async def go():
            async with self.client() as c:
                opened = await open_budget_mip(c, size)
                mv = list(opened["camera"]["modelview"])
                pr = opened["camera"]["projection"]
                await c.set_camera(mv, pr, size, 1)
                first = await c.read_frame()
                before = self.server.metrics().get("raystream_frames_cancelled_total", 0)
                # The budget frame of camera 1 is there; at rest its refinement starts.
                await asyncio.sleep(0.4)
                mv[12] += 0.01
                await c.set_camera(mv, pr, size, 2)
                frames = []
                while True:
                    f = await c.read_frame()
                    frames.append(f.header)
                    if f.header["seq"] == 2:
                        break
                after = self.server.metrics()["raystream_frames_cancelled_total"]
                return first.header, frames, before, after
        first, frames, before, after = run(go())
        self.assertEqual(first["quality"], "coarse")
        self.assertFalse([f for f in frames if f["seq"] == 1 and f["quality"] == "full"],
                         [(f["seq"], f["scale"]) for f in frames])
        self.assertGreater(after, before)
        seqs = [f["seq"] for f in frames]
        self.assertEqual(seqs, sorted(seqs))

    def test_bounds_during_a_drag_do_not_force_full_frames(self):
        """A drag in MIP with each camera's depth bound arriving after the refinement of that
        camera began (the web client reads bounds back asynchronously): the drag gets
        budget frames, not a full frame per camera."""
        size = (512, 512)

        async def go():
            async with self.client() as c:
                opened = await open_budget_mip(c, size)
                pr = opened["camera"]["projection"]
                frames = []

                async def reader():
                    while True:
                        f = await c.read_frame()
                        frames.append(f.header)

                task = asyncio.create_task(reader())
                no_bound = np.full((size[1], size[0]), np.inf, np.float32)
                for seq in range(1, 19):
                    await c.set_camera(orbit_modelview(opened, 0.005 * seq), pr, size, seq)
                    await asyncio.sleep(0.2)  # past refine_after_ms (150 here): the refinement runs
                    await c.send_depth_bound(seq, no_bound)
                    await asyncio.sleep(0.03)
                await asyncio.sleep(0.2)
                task.cancel()
                return frames
        frames = run(go())
        mid = [f for f in frames if 2 <= f["seq"] <= 17]
        self.assertTrue(mid)
        full = [f["seq"] for f in mid if f["quality"] == "full"]
        self.assertLessEqual(len(full), 2, full)

    def test_invalid_messages_get_errors_and_the_session_keeps_working(self):
        ident = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -3, 1]
        proj = [1.8, 0, 0, 0, 0, 1.8, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.2, 0]
        cases = [
            ("{not json", "bad_json", None),
            ({"type": 5}, "invalid_field", "type"),
            ({"type": "warp"}, "unknown_type", "type"),
            ({"type": "set_camera", "seq": 1, "modelview": ident, "viewport": [64, 64]}, "invalid_field", "projection"),
            ({"type": "set_camera", "seq": 1, "modelview": ["a"] * 16, "projection": proj, "viewport": [64, 64]},
             "invalid_field", "modelview"),
            ('{"type": "set_camera", "seq": 1, "modelview": [1e999,0,0,0,0,1,0,0,0,0,1,0,0,0,-3,1], '
             '"projection": [1.8,0,0,0,0,1.8,0,0,0,0,-1.02,-1,0,0,-0.2,0], "viewport": [64, 64]}',
             "bad_json", None),  # a number beyond double range is rejected by the JSON parser
            ({"type": "set_camera", "seq": 1, "modelview": [0] * 16, "projection": proj, "viewport": [64, 64]},
             "invalid_camera", "modelview"),
            ({"type": "set_camera", "seq": 1, "modelview": ident, "projection": [0] * 16, "viewport": [64, 64]},
             "invalid_camera", "projection"),
            ({"type": "set_camera", "seq": 1, "modelview": ident, "projection": proj, "viewport": [100000, 64]},
             "invalid_field", "viewport"),
            ({"type": "set_camera", "seq": 1, "modelview": ident, "projection": proj, "viewport": [4000, 64]},
             "limit", "viewport"),
            ({"type": "set_camera", "seq": -1, "modelview": ident, "projection": proj, "viewport": [64, 64]},
             "invalid_field", "seq"),
            ({"type": "open", "scene": {"objects": [{"data": "../../../etc/passwd"}]}}, "invalid_path", None),
            ({"type": "open", "scene": {"objects": [{"data": "/etc/passwd"}]}}, "invalid_path", None),
            ({"type": "open", "scene": {"objects": [{"data": "no-such-file.nii"}]}}, "not_found", None),
            ({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8", "mode": "hologram"}]}}, "invalid_field",
             "scene.objects[0].mode"),
            ({"type": "open", "scene": "no-such-scene"}, "not_found", "scene"),
            ({"type": "open", "scene": 42}, "invalid_field", "scene"),
            ({"type": "set_params", "iso": "high"}, "invalid_field", "iso"),
            ({"type": "set_params", "isovalue": 3}, "invalid_field", "isovalue"),
            ({"type": "set_stream", "color": "gif"}, "invalid_field", "color"),
            ({"type": "render_path", "id": "x", "path": {"preset": "spiral"}, "viewport": [32, 32]}, "invalid_field",
             "path.preset"),
            ({"type": "hello", "protocol": 99}, "unsupported_protocol", "protocol"),
            ("x" * 70000, "too_large", None),
        ]

        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:sphere:24", "iso": 0.6}]}, (64, 64))
                for message, code, field in cases:
                    await c.send(message)
                    e = await c.recv_json({"error"})
                    self.assertEqual(e["code"], code, (message if isinstance(message, dict) else message[:80], e))
                    if field:
                        self.assertEqual(e.get("field"), field, e)
                    self.assertTrue(e["message"])
                await c.ws.send(b"\x00\x01binary")
                e = await c.recv_json({"error"})
                self.assertEqual(e["code"], "bad_message")
                # Still working after all of that.
                f = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (64, 64), seq=5)
                self.assertGreater(np.isfinite(f.depth).sum(), 100)
                await c.send({"type": "ping", "t": 1.5})
                self.assertEqual((await c.recv_json({"pong"}))["t"], 1.5)

        run(go())
        self.assertTrue(self.server.alive())

    def test_summary_histogram_labels_and_preview(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                with self.assertRaises(ServerError) as e:
                    await c.summary()
                self.assertEqual(e.exception.message["code"], "no_scene")
                await c.open("default", (64, 64))
                brain = await c.summary(0, 64)
                for bad, field in [({"preview": 1}, "preview"), ({"preview": 500}, "preview"),
                                   ({"object": 3}, "object"), ({"object": "x"}, "object"), ({"bins": 9}, "bins")]:
                    await c.send({"type": "get_summary", **bad})
                    err = await c.recv_json({"error"})
                    self.assertEqual((err["code"], err.get("field")), ("invalid_field", field), err)
                await c.open({"objects": [{"data": "gen:labels:24:count=5", "mode": "iso", "labels": [1]}]}, (64, 64))
                labels = await c.summary(0, 0)
                return brain, labels
        brain, labels = run(go())
        self.assertEqual((brain["kind"], brain["scalar_type"]), ("grid", "uint8"))
        counts = brain["histogram"]["counts"]
        self.assertEqual(len(counts), 256)
        self.assertEqual(sum(counts), 301 * 370 * 316)
        self.assertEqual(brain["preview"]["dims"], [61, 62, 64])  # ceil(n / ceil(n / 64))
        data = np.frombuffer(__import__("base64").b64decode(brain["preview"]["data"]), np.uint8)
        self.assertEqual(data.size, 61 * 62 * 64)
        vol = data.reshape(64, 62, 61)
        self.assertGreater(vol[32, 31, 30], vol[0, 0, 0])  # brain inside, dark outside
        self.assertEqual(labels["labels"], [0, 1, 2, 3, 4, 5][:len(labels["labels"])])
        self.assertNotIn("preview", labels)

    def test_tet_mesh_modes_regions_and_transfer_function(self):
        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:tetcube:3", "mode": "volume"}]}, (96, 96))
                cam = opened["camera"]
                vol = await c.render(cam["modelview"], cam["projection"], (96, 96))
                summary = await c.summary(0, 0)
                await c.send({"type": "set_params", "transfer_function": {"preset": "bone", "unit_distance": 0.2},
                              "early_termination": False})
                await c.recv_json({"params"})
                tf = await c.read_frame()
                await c.send({"type": "set_params", "mode": "opaque", "mesh_edges": True, "iso_lines": 5})
                await c.recv_json({"params"})
                opaque = await c.read_frame()
                # Regions on a mesh without a region field: a clear error, the session goes on.
                await c.send({"type": "set_params", "labels": [1]})
                err = await c.recv_json({"error"})
                await c.send({"type": "set_params", "transfer_function": {"points": [[0.5, 1, 1]]}})
                bad_tf = await c.recv_json({"error"})
                await c.send({"type": "set_params", "mode": "xray", "labels": []})
                await c.recv_json({"params"})
                xray = await c.read_frame()
                return vol, summary, tf, opaque, err, bad_tf, xray
        vol, summary, tf, opaque, err, bad_tf, xray = run(go())
        self.assertEqual((summary["kind"], summary["fields"], summary["field"]), ("tetmesh", ["distance"], "distance"))
        self.assertNotIn("regions", summary)
        for f in (vol, tf, opaque, xray):
            self.assertGreater(f.header["tiles"], 0)
            self.assertGreater(int((f.rgba[..., 3] > 0).sum()), 1000)
        self.assertFalse(np.array_equal(vol.rgba, tf.rgba))
        self.assertIn("region", err["message"])
        self.assertEqual(bad_tf["code"], "invalid_field")
        self.assertIn("transfer_function", bad_tf.get("field", "") + bad_tf["message"])

    def test_time_series_playback(self):
        """play: every step's tree built first, frames keyed by time step in order (every
        step, no loop), each equal to the frame of that step set by hand; real-time looping
        playback advances and wraps; rate 0 and set_params 'time' stop it; bad requests get
        clear errors."""
        scene = {"objects": [{"data": "gen:marschner-lobb:24:steps=4", "mode": "volume"}]}
        size = (64, 64)

        async def go():
            async with self.client() as c:
                await c.hello()
                await c.send({"type": "set_stream", "color": "png"})
                await c.recv_json({"stream"})
                opened = await c.open(scene, size)
                cam = opened["camera"]
                first = await c.render(cam["modelview"], cam["projection"], size)
                by_hand = {}
                for k in range(4):
                    await c.send({"type": "set_params", "time": k})
                    await c.recv_json({"params"})
                    by_hand[k] = await c.read_frame()
                await c.send({"type": "set_params", "time": 1})
                await c.recv_json({"params"})
                await c.read_frame()
                await c.send({"type": "play", "rate": 40, "loop": False, "skip": False})
                started = await c.recv_json({"playing"})
                played = []
                while True:
                    m = await c.recv_json({"frame", "playing"})
                    if m["type"] == "playing":
                        stopped = m
                        break
                    played.append(await c.read_frame(header=m))
                # Looping real-time playback of steps 1..3, then rate 0.
                await c.send({"type": "play", "rate": 25, "from": 1, "to": 3})
                loop_start = await c.recv_json({"playing"})
                seen = []
                while len(seen) < 12:
                    seen.append((await c.read_frame()).header["time"][0])
                await c.send({"type": "play", "rate": 0})
                loop_stop = await c.recv_json({"playing"})
                # set_params time stops a playback too.
                await c.send({"type": "play", "rate": 5})
                await c.recv_json({"playing"})
                await c.send({"type": "set_params", "time": 2})
                by_params = await c.recv_json({"playing"})
                errors = []
                for bad in ({"type": "play", "rate": 5, "from": 2, "to": 1},
                            {"type": "play", "rate": 5, "to": 4},
                            {"type": "play", "rate": 5, "object": 3},
                            {"type": "play", "rate": 2000}):
                    await c.send(bad)
                    errors.append(await c.recv_json({"error"}))
                summary = await c.summary(0, 0)
                return (first, by_hand, started, played, stopped, loop_start, seen, loop_stop, by_params,
                        errors, summary)

        (first, by_hand, started, played, stopped, loop_start, seen, loop_stop, by_params, errors,
         summary) = run(go())
        self.assertEqual(first.header["time"], [0])
        self.assertEqual((started["playing"], started["step"], started["steps"], started["from"], started["to"]),
                         (True, 1, 4, 0, 3))
        self.assertEqual(started["data_bytes_per_step"], 24 ** 3 * 4)
        self.assertGreater(started["accel_bytes_per_step"], 0)
        # Every step from the start step to the last, in order, then the end.
        self.assertEqual([f.header["time"][0] for f in played], [1, 2, 3])
        for f in played:
            k = f.header["time"][0]
            np.testing.assert_array_equal(f.rgba, by_hand[k].rgba, f"step {k}")
        self.assertFalse(np.array_equal(by_hand[0].rgba, by_hand[3].rgba))
        self.assertEqual((stopped["playing"], stopped["step"]), (False, 3))
        # Real time: within 1..3, advancing (mod 3) and wrapping at least once in 12 frames.
        self.assertEqual((loop_start["from"], loop_start["to"], loop_start["step"]), (1, 3, 3))
        self.assertTrue(all(1 <= t <= 3 for t in seen), seen)
        self.assertGreaterEqual(len(set(seen)), 2, seen)
        for a, b in zip(seen, seen[1:]):
            self.assertNotEqual(a, b, f"a frame without a new step: {seen}")
        self.assertTrue(any(b < a for a, b in zip(seen, seen[1:])), f"never wrapped: {seen}")
        self.assertFalse(loop_stop["playing"])
        self.assertEqual((by_params["playing"], by_params["step"]), (False, 2))
        self.assertEqual([(e["code"], e.get("field")) for e in errors],
                         [("invalid_field", "from"), ("invalid_field", "to"), ("invalid_field", "object"),
                          ("invalid_field", "rate")])
        self.assertIn("4 time steps", errors[1]["message"])
        self.assertEqual(summary["kind"], "grid")

    def test_label_volume_with_intensity(self):
        """Label + intensity (AAL atlas colours, ch2 opacity): opened and summary name the
        label data and its labels; toggling labels re-renders without a rebuild; label_data
        is confined to the data root like data."""
        scene = {"objects": [{"data": "ch2.nii.gz", "label_data": "aal.nii.gz", "mode": "volume",
                              "labels": list(range(1, 40))}]}
        size = (96, 96)

        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open(scene, size)
                cam = opened["camera"]
                some = await c.render(cam["modelview"], cam["projection"], size)
                summary = await c.summary(0, 0)
                await c.send({"type": "set_params", "labels": list(range(1, 117))})
                await c.recv_json({"params"})
                progress = [m for m in c.messages if m["type"] == "progress" and m.get("stage") == "build"]
                built = progress[-1]["message"] if progress else ""
                every = await c.read_frame()
                await c.send({"type": "set_params", "label_data": "ch2.nii.gz"})
                not_settable = await c.recv_json({"error"})
                errors = []
                for bad in ("../ch2.nii.gz", "/etc/passwd", "nothing.nii.gz"):
                    await c.send({"type": "open", "scene": {"objects": [
                        {"data": "ch2.nii.gz", "label_data": bad, "mode": "volume", "labels": [1]}]}})
                    errors.append(await c.recv_json({"error"}))
                await c.send({"type": "open", "scene": {"objects": [
                    {"data": "ch2better.nii.gz", "label_data": "aal.nii.gz", "mode": "volume", "labels": [1]}]}})
                errors.append(await c.recv_json({"error"}))
                return opened, some, summary, built, every, not_settable, errors

        opened, some, summary, built, every, not_settable, errors = run(go())
        self.assertEqual(opened["objects"][0]["label_data"], "aal.nii.gz")
        self.assertIn("labels+intensity", opened["objects"][0]["renderer"])
        self.assertTrue(summary["label_data"])
        self.assertEqual(summary["labels"], list(range(0, 117)))
        self.assertEqual(built, "0 structures built")
        a, b = (int((f.rgba[..., 3] > 0).sum()) for f in (some, every))
        self.assertGreater(a, 300)
        self.assertGreater(b, a)
        self.assertEqual((not_settable["code"], not_settable["field"]), ("invalid_field", "label_data"))
        self.assertEqual([e["code"] for e in errors], ["invalid_path", "invalid_path", "not_found", "load_failed"])
        self.assertIn("same grid", errors[3]["message"])

    def test_depth_bound_cuts_the_rays(self):
        """The implicit merge across the network (RSDB): a MIP frame with the client's depth
        as the rays' far bound holds only what is in front of it."""
        scene = {"objects": [{"data": "gen:marschner-lobb:48", "mode": "mip"}]}
        vp = (96, 96)

        async def go():
            async with self.client() as c:
                await c.hello()
                opened = await c.open(scene, vp)
                await c.send({"type": "set_stream", "color": "raw", "depth": "f32", "progressive": False})
                await c.recv_json({"stream"})
                cam = opened["camera"]
                free = await c.render(cam["modelview"], cam["projection"], vp, seq=1)
                # A wall at the median MIP depth over the left half of the image.
                d = np.median(free.depth[np.isfinite(free.depth)])
                wall = np.full((vp[1], vp[0]), np.inf, np.float32)
                wall[:, :vp[0] // 2] = d
                await c.send_depth_bound(2, wall)
                cut = await c.render(cam["modelview"], cam["projection"], vp, seq=2)
                # A new bound for the camera on screen: the server renders it again.
                await c.send_depth_bound(2, np.where(np.isfinite(wall), d * 0.5, np.inf))
                again = await c.read_frame()
                # Bad bounds: errors naming the header field, the session goes on.
                await c.ws.send(b"RSDB" + b"\x02\x00" + bytes(26))
                e1 = await c.recv_json({"error"})
                await c.ws.send(struct.pack("<IHHIHHBBHffI", 0x42445352, 1, 32, 2, 8, 0, 2, 0, 0, 0, 0, 0))
                e2 = await c.recv_json({"error"})
                await c.send_depth_bound(3, None)
                clear = await c.render(cam["modelview"], cam["projection"], vp, seq=3)
                return free, cut, again, e1, e2, clear
        free, cut, again, e1, e2, clear = run(go())
        self.assertFalse(free.header["depth_bound"])
        self.assertTrue(cut.header["depth_bound"])
        left, right = np.s_[:, :48], np.s_[:, 48:]
        np.testing.assert_array_equal(cut.rgba[right], free.rgba[right])  # no bound: unchanged
        d = np.median(free.depth[np.isfinite(free.depth)])
        self.assertTrue(np.all(cut.depth[left][np.isfinite(cut.depth[left])] <= d * 1.0001))
        self.assertLess(cut.rgba[left][..., 0].astype(int).sum(), free.rgba[left][..., 0].astype(int).sum())
        self.assertEqual(again.header["seq"], 2)
        self.assertTrue(np.all(again.depth[left][np.isfinite(again.depth[left])] <= d * 0.5001))
        self.assertEqual((e1["code"], e1["field"], e1["request"]), ("invalid_field", "version", "depth_bound"))
        self.assertEqual((e2["code"], e2["field"]), ("invalid_field", "width"))
        self.assertFalse(clear.header["depth_bound"])
        np.testing.assert_array_equal(clear.rgba, free.rgba)

    def test_messages_before_hello_are_refused(self):
        async def go():
            async with self.client() as c:
                await c.send({"type": "open", "scene": "default"})
                e = await c.recv_json({"error"})
                self.assertEqual(e["code"], "not_authenticated")
                await c.hello()  # and then it works
        run(go())

    def test_client_disconnecting_mid_frame_leaves_the_server_healthy(self):
        async def go():
            for _ in range(3):
                ws = await websockets.connect(self.server.url, subprotocols=["raystream"], max_size=None)
                await ws.send(json.dumps({"type": "hello", "protocol": 1}))
                await ws.recv()
                await ws.send(json.dumps({"type": "open", "scene": {"objects": [{"data": "gen:marschner-lobb:64"}]},
                                          "viewport": [256, 256]}))
                while json.loads(await ws.recv())["type"] != "opened":
                    pass
                await ws.send(json.dumps({"type": "render_path", "id": 1, "viewport": [256, 256],
                                          "path": {"preset": "orbit", "frames": 20}}))
                m = await ws.recv()
                while isinstance(m, str) and json.loads(m)["type"] != "frame":
                    m = await ws.recv()
                ws.transport.abort()  # vanish without a close handshake, mid-frame
            async with self.client() as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "gen:sphere:24"}]}, (64, 64))
                await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (64, 64))
        run(go())
        self.assertTrue(self.server.alive())
        self.assertEqual(self.server.get("/healthz")[0], 200)
        for _ in range(50):
            if self.server.metrics()["raystream_sessions"] == 0:
                break
            time.sleep(0.1)
        self.assertEqual(self.server.metrics()["raystream_sessions"], 0)

    def test_origin_check(self):
        async def connect(origin):
            async with websockets.connect(self.server.url, subprotocols=["raystream"], origin=origin) as ws:
                await ws.send(json.dumps({"type": "hello", "protocol": 1}))
                return json.loads(await ws.recv())["type"]
        self.assertEqual(run(connect(f"http://localhost:{self.server.port}")), "welcome")
        # Refused upgrades are answered with an HTTP status (protocol.md, "A session").
        with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
            run(connect("http://evil.example"))
        self.assertEqual(e.exception.status_code, 403)
        async def other_path():
            async with websockets.connect(f"ws://127.0.0.1:{self.server.port}/other", subprotocols=["raystream"]):
                pass
        with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:  # only /ws carries sessions
            run(other_path())
        self.assertEqual(e.exception.status_code, 404)


class RestrictedServer(unittest.TestCase):
    """A server with tokens, a tiny memory budget, two sessions at most, and a data root
    holding a small raw volume and a symlink that leads out of it."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="raystream-root-")
        root = cls.tmp.name
        os.makedirs(os.path.join(root, "public"))
        vol = np.arange(32 * 32 * 32, dtype=np.uint16).reshape(32, 32, 32)
        vol.tofile(os.path.join(root, "public", "ramp.raw"))
        with open(os.path.join(root, "public", "ramp.raw.json"), "w") as f:
            json.dump({"dims": [32, 32, 32], "type": "uint16"}, f)
        big = np.zeros(160 * 160 * 160, np.uint8)
        big.tofile(os.path.join(root, "big.raw"))
        with open(os.path.join(root, "big.raw.json"), "w") as f:
            json.dump({"dims": [160, 160, 160], "type": "uint8"}, f)
        os.symlink("/etc/hostname", os.path.join(root, "public", "escape.raw"))
        cls.server = RunningServer({
            "data_root": root, "auth_required": "always", "memory_budget_mb": 3, "allow_generators": False,
            "tokens": [{"token": "public-token", "datasets": ["public/*"]},
                       {"token": "admin-token-123", "datasets": ["*"]}],
            "limits": {"max_sessions": 2}})

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()
        cls.tmp.cleanup()

    def test_tokens(self):
        async def go():
            async with RaystreamClient(self.server.url) as c:
                with self.assertRaises(ServerError) as e:
                    await c.hello()
                self.assertEqual(e.exception.code, "not_authenticated")
            async with RaystreamClient(self.server.url, token="wrong-token") as c:
                with self.assertRaises(ServerError) as e:
                    await c.hello()
                self.assertEqual(e.exception.code, "not_authenticated")
            async with RaystreamClient(self.server.url, token="public-token") as c:
                w = await c.hello()
                self.assertEqual(w["datasets"], ["public/ramp.raw.json"])
                with self.assertRaises(ServerError) as e:
                    await c.open({"objects": [{"data": "big.raw"}]})
                self.assertEqual(e.exception.code, "forbidden")
                with self.assertRaises(ServerError) as e:
                    await c.open({"objects": [{"data": "public/escape.raw"}]})
                self.assertEqual(e.exception.code, "invalid_path")
                with self.assertRaises(ServerError) as e:
                    await c.open({"objects": [{"data": "gen:sphere:8"}]})
                self.assertEqual(e.exception.code, "forbidden")
                opened = await c.open({"objects": [{"data": "public/ramp.raw", "iso": 15000}]}, (48, 48))
                f = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (48, 48))
                self.assertGreater(np.isfinite(f.depth).sum(), 100)
        run(go())

    def test_memory_budget(self):
        async def go():
            async with RaystreamClient(self.server.url, token="admin-token-123") as c:
                await c.hello()
                with self.assertRaises(ServerError) as e:
                    await c.open({"objects": [{"data": "big.raw"}]})  # 4 MB of data, 3 MB budget
                self.assertEqual(e.exception.code, "over_budget")
                self.assertIn("budget", str(e.exception))
                await c.open({"objects": [{"data": "public/ramp.raw"}]}, (32, 32))  # 64 kB: fine
        run(go())

    def test_session_limit(self):
        async def go():
            a = await websockets.connect(self.server.url, subprotocols=["raystream"])
            b = await websockets.connect(self.server.url, subprotocols=["raystream"])
            try:
                with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                    c = await websockets.connect(self.server.url, subprotocols=["raystream"])
                    await c.close()
                self.assertEqual(e.exception.status_code, 503)  # max_sessions open
            finally:
                await a.close()
                await b.close()
        run(go())


class Faults(unittest.TestCase):
    """Faults beside a working session: a data set that fails to load (a truncated NIfTI in
    the data root) and a client reconnecting in a loop, while another client keeps
    orbiting; that client's frames never stop, nothing of it breaks."""

    def test_failing_load_and_reconnect_loop_beside_a_working_session(self):
        import gzip
        with tempfile.TemporaryDirectory(prefix="raystream-faults-") as root:
            whole = gzip.decompress(open("/usr/share/mricron/templates/ch2.nii.gz", "rb").read()) \
                if HAVE_DATA else None
            with open(os.path.join(root, "truncated.nii"), "wb") as f:
                f.write(whole[:100000] if whole else b"\x5c\x01" + b"\0" * 400)
            server = RunningServer({"data_root": root})
            try:
                async def orbit(c, opened, stop, frames):
                    seq = 0
                    while not stop.is_set():
                        seq += 1
                        angle = 0.05 * seq
                        mv = list(opened["camera"]["modelview"])
                        mv[12] = 0.01 * math.sin(angle)  # a slightly different camera every time
                        f = await c.render(mv, opened["camera"]["projection"], (64, 64), seq=seq, full=False)
                        frames.append((time.perf_counter(), f.header["seq"]))

                async def go():
                    stop = asyncio.Event()
                    frames = []
                    async with RaystreamClient(server.url) as a:
                        await a.hello()
                        opened = await a.open({"objects": [{"data": "gen:sphere:32", "iso": 0.6}]}, (64, 64))
                        task = asyncio.create_task(orbit(a, opened, stop, frames))
                        await asyncio.sleep(0.5)
                        async with RaystreamClient(server.url) as b:
                            await b.hello()
                            errors = []
                            for _ in range(3):
                                await b.send({"type": "open", "scene": {"objects": [{"data": "truncated.nii"}]}})
                                errors.append(await b.recv_json({"error"}))
                            ok = await b.open({"objects": [{"data": "gen:sphere:16"}]}, (32, 32))
                        for _ in range(20):  # reconnect in a loop, some vanishing mid-handshake
                            ws = await websockets.connect(server.url, subprotocols=["raystream"])
                            await ws.send(json.dumps({"type": "hello", "protocol": 1}))
                            if _ % 2:
                                ws.transport.abort()
                            else:
                                await ws.recv()
                                await ws.close()
                        await asyncio.sleep(0.5)
                        stop.set()
                        await task
                    return frames, errors, ok

                frames, errors, ok = run(go())
            finally:
                code, _ = server.stop()
        self.assertEqual(code, 0)
        self.assertEqual([e["code"] for e in errors], ["load_failed"] * 3)
        self.assertIn("truncated.nii", errors[0]["message"])
        self.assertEqual(ok["type"], "opened")
        self.assertGreater(len(frames), 10)
        gaps = [b[0] - a[0] for a, b in zip(frames, frames[1:])]
        self.assertLess(max(gaps), 10.0, "the orbiting client was starved")
        self.assertEqual([s for _, s in frames], sorted(s for _, s in frames))


def orbit_frames(opened, size=(64, 64)):
    """An orbiting client's loop: a slightly different camera each time, (time, seq) kept."""
    async def orbit(c, stop, frames):
        seq = 0
        while not stop.is_set():
            seq += 1
            mv = list(opened["camera"]["modelview"])
            mv[12] = 0.01 * math.sin(0.05 * seq)
            f = await c.render(mv, opened["camera"]["projection"], size, seq=seq, full=False)
            frames.append((time.perf_counter(), f.header["seq"]))
    return orbit


class Overload(unittest.TestCase):
    """A client sending as fast as it can (valid cameras, pings it never reads the answers
    of, invalid JSON, near-limit messages) and a render pool saturated by clients asking
    for big expensive frames: another session keeps being served, the flooder's answers
    and the server's memory stay bounded, and the flooder still gets its latest camera."""

    @classmethod
    def setUpClass(cls):
        cls.server = RunningServer({"data_root": "/tmp", "limits": {"max_message_bytes": 262144,
                                                                    "max_width": 2048, "max_height": 2048}})

    @classmethod
    def tearDownClass(cls):
        code, _ = cls.server.stop()
        assert code == 0, f"server exited with {code}"

    def test_high_rate_sender(self):
        """The flooder writes without reading (mostly invalid JSON, whose errors it never
        reads, plus pings, cameras and 200 kB messages) until TCP pushes back, i.e. the
        server stopped reading it because its answers piled up; then it reads: every ping
        answered in order, the latest camera's frame arrives."""
        rss0 = self.server.metrics()["raystream_process_resident_bytes"]

        def flood():
            f = RawWebSocket("127.0.0.1", self.server.port)
            f.send_json({"type": "hello", "protocol": 1})
            f.send_json({"type": "open", "scene": {"objects": [{"data": "gen:sphere:16"}]}, "viewport": [48, 48]})
            while (m := f.recv_json())["type"] != "opened":
                pass
            cam = {"type": "set_camera", "modelview": m["camera"]["modelview"],
                   "projection": m["camera"]["projection"], "viewport": [48, 48]}
            big = RawWebSocket.frame(json.dumps({"type": "ping", "t": -1, "pad": "x" * 200000}).encode())
            bad = RawWebSocket.frame(b"{not json")
            t0 = time.perf_counter()
            sent, pings, pushed_back = 0, [], False
            while time.perf_counter() - t0 < 20.0 and not pushed_back:
                batch = []
                for k in range(100):
                    sent += 1
                    if k % 10 < 7:
                        batch.append(bad)
                    elif k % 10 == 7:
                        pings.append(sent)
                        batch.append(RawWebSocket.frame(json.dumps({"type": "ping", "t": sent}).encode()))
                    else:
                        batch.append(RawWebSocket.frame(json.dumps(dict(cam, seq=sent)).encode()))
                if sent % 1000 == 0:
                    batch.append(big)
                pushed_back = not f.try_send(b"".join(batch), 2.0)
            flood_s = time.perf_counter() - t0
            mid_rss = self.server.metrics()["raystream_process_resident_bytes"]
            pauses = self.server.metrics()["raystream_rx_pauses_total"]
            # Now read: the server resumes reading once its answers drain; a last camera.
            pongs, last, final_sent = [], None, not pushed_back
            if not final_sent:
                pending = RawWebSocket.frame(json.dumps(dict(cam, seq=sent + 1)).encode())
            else:
                f.send_json(dict(cam, seq=sent + 1))
            f.sock.setblocking(True)
            while last != sent + 1:
                m = f.recv_json()
                if m["type"] == "pong" and m["t"] != -1:
                    pongs.append(m["t"])
                elif m["type"] == "frame":
                    last = m["seq"]
                if not final_sent and len(pongs) > len(pings) // 2:
                    f.sock.sendall(pending)  # the tail of the cut-off batch is on its way too
                    final_sent = True
            f.close()
            return sent, flood_s, pushed_back, pings, pongs, last, mid_rss, pauses

        async def go():
            stop, frames = asyncio.Event(), []
            async with RaystreamClient(self.server.url) as a:
                await a.hello()
                opened = await a.open({"objects": [{"data": "gen:sphere:32", "iso": 0.6}]}, (64, 64))
                task = asyncio.create_task(orbit_frames(opened)(a, stop, frames))
                await asyncio.sleep(0.5)
                result = await asyncio.to_thread(flood)
                await asyncio.sleep(0.5)
                stop.set()
                await task
            return frames, result

        frames, (sent, flood_s, pushed_back, pings, pongs, last, mid_rss, pauses) = run(go())
        self.assertTrue(self.server.alive())
        self.assertTrue(pushed_back, f"the server read {sent} messages in {flood_s:.1f} s without pushing back")
        self.assertGreater(pauses, 0)
        self.assertEqual(last, sent + 1)
        # Every ping of the complete batches answered, in order (the cut-off batch's tail
        # was never written).
        self.assertEqual(pongs, sorted(pongs))
        self.assertGreaterEqual(len(pongs), len(pings) - 10)
        self.assertEqual(pongs, pings[:len(pongs)])
        self.assertGreater(len(frames), 10)
        gaps = [b[0] - a[0] for a, b in zip(frames, frames[1:])]
        self.assertLess(max(gaps), 5.0, f"the orbiting client was starved during the flood ({sent} messages)")
        self.assertEqual([q for _, q in frames], sorted(q for _, q in frames))
        # Sanitizer builds hold freed memory in quarantine (ASan: 256 MB): a looser bound there.
        bound = 400e6 if os.environ.get("RAYSTREAM_SANITIZED") else 100e6
        self.assertLess(mid_rss - rss0, bound, "the flood's answers were buffered without bound")
        print(f"flood: {sent} messages in {flood_s:.1f} s ({sent / flood_s:.0f}/s) until pushed back, orbiting "
              f"client {len(frames)} frames, longest gap {max(gaps) * 1000:.0f} ms, RSS +{(mid_rss - rss0) / 1e6:.1f} MB")

    def test_render_pool_saturated(self):
        """Six clients asking for 1024 x 1024 DVR frames of a 128^3 volume as fast as they are
        served saturate the two render workers; a seventh client with a small scene still
        gets frames regularly (round-robin), and /healthz answers at once."""
        async def heavy(url, stop, counts, i):
            async with RaystreamClient(url) as c:
                await c.hello()
                o = await c.open({"objects": [{"data": "gen:marschner-lobb:128", "mode": "volume"}]}, (1024, 1024))
                seq = 0
                while not stop.is_set():
                    seq += 1
                    mv = list(o["camera"]["modelview"])
                    mv[13] = 0.01 * seq
                    await c.render(mv, o["camera"]["projection"], (1024, 1024), seq=seq, full=False)
                    counts[i] += 1

        async def go():
            stop, frames, counts = asyncio.Event(), [], [0] * 6
            heavies = [asyncio.create_task(heavy(self.server.url, stop, counts, i)) for i in range(6)]
            await asyncio.sleep(3.0)  # everyone busy
            async with RaystreamClient(self.server.url) as a:
                await a.hello()
                opened = await a.open({"objects": [{"data": "gen:sphere:32", "iso": 0.6}]}, (64, 64))
                task = asyncio.create_task(orbit_frames(opened)(a, stop, frames))
                before = list(counts)
                health = []
                for _ in range(10):
                    t0 = time.perf_counter()
                    status, _ = await asyncio.to_thread(self.server.get, "/healthz")
                    health.append((status, time.perf_counter() - t0))
                    await asyncio.sleep(0.8)
                during = [c - b for c, b in zip(counts, before)]  # heavy frames while the light one ran
                stop.set()
                await task
            await asyncio.gather(*heavies)
            return frames, counts, during, health

        frames, counts, during, health = run(go())
        self.assertTrue(self.server.alive())
        self.assertGreater(min(counts), 0, f"a heavy client got no frame: {counts}")
        # Relative, so that it holds on slow builds (sanitizers) too: sharing by render time
        # gives the light client several times a heavy client's frames; sharing by turns
        # gave it about as many (2 against 2-3 in the same window before the change).
        self.assertGreaterEqual(len(frames), 3, "the light client was starved")
        self.assertGreaterEqual(len(frames), 2 * sorted(during)[len(during) // 2],
                                f"the light client got {len(frames)} frames, heavy clients {during}")
        gaps = [b[0] - a[0] for a, b in zip(frames, frames[1:])]
        self.assertTrue(all(s == 200 for s, _ in health))
        self.assertLess(max(t for _, t in health), 2.0, "/healthz waited for the render pool")
        print(f"saturated: heavy frames {counts}, light client {len(frames)} frames, longest gap "
              f"{max(gaps) * 1000:.0f} ms, /healthz worst {max(t for _, t in health) * 1000:.0f} ms")


class Lifecycle(unittest.TestCase):
    def test_sigint_stops_cleanly_and_bad_configs_are_refused(self):
        s = RunningServer({"data_root": "/tmp"})
        code, out = s.stop(signal.SIGINT)
        self.assertEqual(code, 0)
        self.assertIn("stopped", out)
        with tempfile.TemporaryDirectory() as tmp:
            bad = os.path.join(tmp, "bad.json")
            with open(bad, "w") as f:
                f.write('{"port": "eighty"}')
            p = subprocess.run([BIN, "serve", "--config", bad], capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 1)
            self.assertIn("port", p.stderr)
            p = subprocess.run([BIN, "serve", "--bind", "0.0.0.0", "--port", "0", "--data-root", "/tmp"],
                               capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 1)
            self.assertIn("requires tokens", p.stderr)


def write_ply_sphere(path, n=48):
    """An ASCII PLY UV sphere of radius 0.5 about the origin with a point field "height"."""
    pts, tris = [(0.0, 0.0, 0.5)], []
    for j in range(1, n // 2):
        th = math.pi * j / (n // 2)
        for i in range(n):
            ph = 2 * math.pi * i / n
            pts.append((0.5 * math.sin(th) * math.cos(ph), 0.5 * math.sin(th) * math.sin(ph), 0.5 * math.cos(th)))
    pts.append((0.0, 0.0, -0.5))
    ring = lambda j, i: 1 + (j - 1) * n + i % n
    for i in range(n):
        tris.append((0, ring(1, i), ring(1, i + 1)))
        tris.append((ring(n // 2 - 1, i), len(pts) - 1, ring(n // 2 - 1, i + 1)))
    for j in range(1, n // 2 - 1):
        for i in range(n):
            tris.append((ring(j, i), ring(j + 1, i), ring(j + 1, i + 1)))
            tris.append((ring(j, i), ring(j + 1, i + 1), ring(j, i + 1)))
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                "property float height\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n"
                % (len(pts), len(tris)))
        for p in pts:
            f.write("%r %r %r %r\n" % (p[0], p[1], p[2], p[2]))
        for t in tris:
            f.write("3 %d %d %d\n" % t)
    return len(tris)


class SurfaceScenes(unittest.TestCase):
    """Triangle surfaces in sessions (issue 18): a PLY surface with a point field merged by
    depth with a grid, against `raystream render`; a field-less STL; bad parameters for a
    surface are errors that leave the session working."""

    def test_surface_with_a_grid_and_bad_parameters(self):
        with tempfile.TemporaryDirectory(prefix="raystream-surfaces-") as root:
            triangles = write_ply_sphere(os.path.join(root, "ball.ply"))
            with open(os.path.join(root, "flat.stl"), "wb") as f:  # one triangle behind the ball, binary STL
                f.write(b"tri".ljust(80, b" ") + struct.pack("<I", 1) + struct.pack("<12f", 0, 0, 1, -1, -1, -0.8,
                                                                                    1, -1, -0.8, 0, 1, -0.8) + b"\0\0")
            scene = {"objects": [{"data": "ball.ply", "mode": "opaque", "field": "height", "colormap": "coolwarm"},
                                 {"data": "gen:sphere:32", "mode": "iso", "iso": 0.35,
                                  "clip_box": {"min": [0, -1, -1], "max": [1, 1, 1]}},
                                 {"data": "flat.stl", "mode": "opaque"}]}
            server = RunningServer({"data_root": root})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        opened = await c.open(scene, (128, 128))
                        cam = opened["camera"]
                        first = await c.render(cam["modelview"], cam["projection"], (128, 128))
                        summary = await c.summary(0, 0)
                        bare = await c.summary(2, 0)
                        await c.send({"type": "set_params", "object": 0, "mode": "iso"})
                        bad_mode = await c.recv_json({"error"})
                        await c.send({"type": "set_params", "object": 0, "field": "nope"})
                        bad_field = await c.recv_json({"error"})
                        await c.send({"type": "set_params", "object": 0, "colormap": "bone"})
                        await c.recv_json({"params"})
                        bone = await c.read_frame()
                        return opened, first, summary, bare, bad_mode, bad_field, bone
                opened, first, summary, bare, bad_mode, bad_field, bone = run(go())
                ref = render_reference_cli(
                    {"objects": [dict(o, data=o["data"] if o["data"].startswith("gen:") else os.path.join(root, o["data"]))
                                 for o in scene["objects"]]},
                    opened["camera"]["modelview"], opened["camera"]["projection"], (128, 128), root)
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        ball, grid, flat = opened["objects"]
        self.assertEqual((ball["kind"], ball["triangles"], ball["mode"]), ("surface", triangles, "opaque"))
        self.assertEqual(ball["range"], [-0.5, 0.5])
        self.assertIn("embree", ball["renderer"])
        self.assertEqual(grid["kind"], "grid")
        self.assertEqual((flat["kind"], flat["triangles"]), ("surface", 1))
        self.assertNotIn("range", flat)
        self.assertEqual((summary["kind"], summary["fields"], summary["field"]), ("surface", ["height"], "height"))
        self.assertEqual((bare["fields"], bare["field"], bare["range"]), ([], "", [0, 0]))
        self.assertIn("surfaces take opaque", bad_mode["message"])
        self.assertIn("nope", bad_field["message"])
        self.assertIn("height", bad_field["message"])
        # The merged picture as `raystream render` draws it (JPEG colour: PSNR >= 30 dB).
        self.assertGreaterEqual(psnr(first.image(), ref), 30.0)
        self.assertGreater(int(np.isfinite(first.depth).sum()), 2000)
        self.assertGreater(float(np.abs(first.image().astype(int) - bone.image().astype(int)).mean()), 1.0)

    def test_surface_coloured_by_a_tet_mesh(self):
        """color_data a tet mesh (gen:tetcube, field "distance"): opened names it with its range,
        the picture is `raystream render`'s, nearest differs from linear, mode casting (grids
        only) is a clear error that leaves the session working."""
        with tempfile.TemporaryDirectory(prefix="raystream-surface-tets-") as root:
            write_ply_sphere(os.path.join(root, "ball.ply"))
            scene = {"objects": [{"data": "ball.ply", "mode": "opaque", "color_data": "gen:tetcube:3:origin=-0.45",
                                  "color_field": "distance", "colormap": "viridis"}]}
            server = RunningServer({"data_root": root})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        opened = await c.open(scene, (96, 96))
                        cam = opened["camera"]
                        first = await c.render(cam["modelview"], cam["projection"], (96, 96))
                        await c.send({"type": "set_params", "object": 0, "mode": "casting"})
                        casting = await c.recv_json({"error"})
                        await c.send({"type": "set_params", "object": 0, "color_interpolation": "nearest"})
                        await c.recv_json({"params"})
                        nearest = await c.read_frame()
                        return opened, first, casting, nearest
                opened, first, casting, nearest = run(go())
                ref = render_reference_cli({"objects": [dict(scene["objects"][0], data=os.path.join(root, "ball.ply"))]},
                                           opened["camera"]["modelview"], opened["camera"]["projection"], (96, 96), root)
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        ball = opened["objects"][0]
        self.assertEqual((ball["kind"], ball["color_data"], ball["time_steps"]), ("surface", "gen:tetcube:3:origin=-0.45", 1))
        self.assertAlmostEqual(ball["range"][0], 0.0)
        self.assertAlmostEqual(ball["range"][1], math.sqrt(3), places=5)
        self.assertEqual(ball["color_interpolation"], "linear")
        self.assertIn("needs a grid", casting["message"])
        self.assertGreaterEqual(psnr(first.image(), ref), 30.0)
        self.assertGreater(float(np.abs(first.image().astype(int) - nearest.image().astype(int)).mean()), 0.5)

    def test_casting_scene_beside_its_data_plays_and_toggles_regions(self):
        """configs/scenes/casting.json with the casting demo beside it (tests/data/make_casting.py,
        coarse): listed, opened, each time step shows more metal, regions toggle in the next
        frame, and the protocol's play plays the simulation's steps."""
        with tempfile.TemporaryDirectory(prefix="raystream-casting-") as tmp:
            scenes, root = os.path.join(tmp, "scenes"), os.path.join(tmp, "data")
            os.makedirs(scenes)
            os.makedirs(root)
            subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_casting.py"),
                            os.path.join(scenes, "casting"), "--size", "2.5", "--cell", "3", "--steps", "4"],
                           check=True, capture_output=True)
            with open(os.path.join(ROOT, "configs", "scenes", "casting.json")) as f:
                scene = json.load(f)
            scene["objects"][0]["time"] = 0
            with open(os.path.join(scenes, "casting.json"), "w") as f:
                json.dump(scene, f)
            server = RunningServer({"data_root": root, "scenes_dir": scenes})
            size = (96, 96)
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        welcome = await c.hello()
                        await c.send({"type": "set_stream", "color": "png"})
                        await c.recv_json({"stream"})
                        opened = await c.open("casting", size)
                        cam = opened["camera"]
                        steps = [await c.render(cam["modelview"], cam["projection"], size)]
                        for k in range(1, 4):
                            await c.send({"type": "set_params", "time": k})
                            await c.recv_json({"params"})
                            steps.append(await c.read_frame())
                        await c.send({"type": "set_params", "value_regions": []})
                        await c.recv_json({"params"})
                        none = await c.read_frame()
                        await c.send({"type": "set_params", "value_regions": None, "time": 0})
                        await c.recv_json({"params"})
                        await c.read_frame()
                        await c.send({"type": "play", "rate": 40, "loop": False, "skip": False})
                        started = await c.recv_json({"playing"})
                        played = []
                        while True:
                            m = await c.recv_json({"frame", "playing"})
                            if m["type"] == "playing":
                                break
                            played.append((await c.read_frame(header=m)).header["time"][0])
                        return welcome, opened, steps, none, started, played
                welcome, opened, steps, none, started, played = run(go())
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        self.assertIn("casting", welcome["scenes"])
        obj = opened["objects"][0]
        self.assertEqual((obj["kind"], obj["mode"], obj["time_steps"]), ("surface", "casting", 4))
        self.assertNotIn(tmp, json.dumps(opened))  # no absolute paths of the server's machine
        # Opaque pixels: metal (mapped onto the mold or seen through it); the rest is mold only.
        metal = [int((f.rgba[..., 3] == 255).sum()) for f in steps]
        self.assertEqual(metal, sorted(metal), metal)
        self.assertGreater(metal[-1], metal[0] + 200, metal)
        self.assertGreater(int((steps[-1].rgba[..., 3] > 0).sum()), 1000)
        self.assertEqual(int((none.rgba[..., 3] == 255).sum()), 0)  # no region shown: no metal
        self.assertEqual(started["steps"], 4)
        self.assertEqual(played, [0, 1, 2, 3])  # from the step shown on


if __name__ == "__main__":
    unittest.main()


class Tracers(unittest.TestCase):
    """`trace` (issue 25): tracers through a grid's vector field over the protocol. The rotation
    field's tracks keep their radius (to float32), random seeds fill the box asked for, bad
    requests are clear errors that leave the session working."""

    def test_trace_rotation_field(self):
        with tempfile.TemporaryDirectory(prefix="raystream-tracers-") as root:
            subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_vector_field.py"),
                            os.path.join(root, "rotation.vtk"), "--n", "17"], check=True, capture_output=True)
            write_ply_sphere(os.path.join(root, "ball.ply"))
            scene = {"objects": [{"data": "rotation.vtk", "mode": "mip"}, {"data": "ball.ply", "mode": "opaque"}]}
            server = RunningServer({"data_root": root})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        opened = await c.open(scene, (64, 64))
                        seeds = [0.5, 0.0, 0.1, 0.0, -0.3, -0.2, 0.6, 0.6, 0.0]
                        given = await c.trace("velocity", {"points": seeds}, steps=300, keep_every=3, id="t1")
                        box = {"min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]}
                        spread = await c.trace("velocity", {"count": 500, "box": box, "random_seed": 7}, steps=10)
                        plane = await c.trace("velocity", {"count": 64, "plane": {"origin": [0, 0, 0.25], "normal": [0, 0, 1]}}, steps=5)
                        fastest = await c.trace("velocity", {"count": 20, "largest": "speed"}, steps=0)
                        errors = []
                        for bad in ({"vector": "wind", "seeds": {"count": 1}},
                                    {"vector": "velocity", "object": 1, "seeds": {"count": 1}},
                                    {"vector": "velocity", "seeds": {"count": 1000000}, "steps": 100000},
                                    {"vector": "velocity", "seeds": {"points": [1, 2]}},
                                    {"vector": "velocity", "seeds": {"count": 3, "box": {"min": [1, 1, 1], "max": [0, 0, 0]}}},
                                    {"vector": "velocity", "seeds": {"count": 3, "largest": "pressure"}},
                                    {"vector": "velocity", "seeds": {"count": 3, "plane": {"origin": [0, 0, 5], "normal": [0, 0, 1]}}},
                                    {"vector": "velocity", "seeds": {"count": 3, "plane": {"origin": [0, 0, 0], "normal": [0, 0, 0]}}}):
                            await c.send({"type": "trace", **bad})
                            errors.append(await c.recv_json({"error"}))
                        cam = opened["camera"]
                        after = await c.render(cam["modelview"], cam["projection"], (64, 64))
                        return given, spread, plane, fastest, errors, after
                given, spread, plane, fastest, errors, after = run(go())
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        import jsonschema
        with open(os.path.join(ROOT, "proto", "server_messages.schema.json")) as f:
            schema = json.load(f)
        for t in (given[0], spread[0]):
            jsonschema.validate(t, schema, cls=jsonschema.Draft202012Validator)
        traced, tracks = given
        self.assertEqual((traced["id"], traced["tracers"], traced["integrator"]), ("t1", 3, "rk4"))
        self.assertEqual(traced["vector"], ["velocity[0]", "velocity[1]", "velocity[2]"])
        self.assertEqual(traced["ends"]["steps"], 3)
        self.assertEqual(traced["points"], sum(len(p) for p, _ in tracks))
        self.assertAlmostEqual(traced["dt"], 0.25 * 0.125 / traced["max_speed"])
        seeds = ((0.5, 0.0, 0.1), (0.0, -0.3, -0.2), (0.6, 0.6, 0.0))
        for i, (pts, speed) in enumerate(tracks):
            self.assertEqual(len(pts), 101)  # the seed and every 3rd of 300 steps
            s = seeds[i]
            np.testing.assert_allclose(pts[0], s, atol=1e-7)
            r0 = math.hypot(s[0], s[1])
            np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), r0, rtol=2e-6)  # float32 positions
            np.testing.assert_allclose(pts[:, 2], s[2], atol=1e-7)
            np.testing.assert_allclose(speed, r0, rtol=2e-6)  # |(-y, x, 0)| = r
            # 300 steps of dt: the angle travelled.
            a = math.atan2(pts[-1, 1], pts[-1, 0]) - math.atan2(s[1], s[0])
            self.assertAlmostEqual(math.remainder(a - 300 * traced["dt"], 2 * math.pi), 0.0, places=5)
        traced, tracks = spread
        self.assertEqual((traced["tracers"], traced["ends"]["steps"]), (500, 500))
        starts = np.array([p[0] for p, _ in tracks])
        self.assertTrue(np.all(np.abs(starts) <= 0.5 + 1e-6))
        self.assertGreater(float(starts.std(axis=0).min()), 0.2)  # spread over the box
        self.assertIn("'wind[0]'", errors[0]["message"])
        self.assertIn("'velocity[0]'", errors[0]["message"])
        self.assertIn("triangle surface", errors[1]["message"])
        self.assertEqual(errors[2]["code"], "limit")
        self.assertIn("seeds.points", errors[3]["message"])
        self.assertIn("min must not exceed max", errors[4]["message"])
        self.assertIn("pressure", errors[5]["message"])
        self.assertEqual(errors[5]["field"], "seeds.largest")
        self.assertIn("does not cross the box", errors[6]["message"])
        self.assertEqual(errors[7]["field"], "seeds.plane.normal")
        # Plane seeds: on z = 0.25, spread over the grid's box.
        starts = np.array([p[0] for p, _ in plane[1]])
        self.assertEqual(len(starts), 64)
        np.testing.assert_allclose(starts[:, 2], 0.25, atol=1e-6)
        self.assertGreater(float(starts[:, 0].max() - starts[:, 0].min()), 1.5)
        # The fastest grid points of the rotation: its four vertical edges, |x| = |y| = 1.
        starts = np.array([p[0] for p, _ in fastest[1]])
        np.testing.assert_allclose(np.hypot(starts[:, 0], starts[:, 1]), math.sqrt(2), atol=1e-6)
        self.assertGreater(int(np.isfinite(after.depth).sum()), 100)  # the session still renders


class TetTracers(unittest.TestCase):
    """`trace` through a tet mesh's vector field (P1 in each tet): a rotation's circles."""

    def test_trace_in_a_tet_mesh(self):
        with tempfile.TemporaryDirectory(prefix="raystream-tet-tracers-") as root:
            subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tests", "data", "make_vector_field.py"),
                            os.path.join(root, "spin.vtu"), "--n", "6"], check=True, capture_output=True)
            scene = {"objects": [{"data": "spin.vtu", "field": "velocity[0]", "mode": "opaque"}]}
            server = RunningServer({"data_root": root})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        await c.open(scene, (64, 64))
                        given = await c.trace("velocity", {"points": [0.8, 0.5, 0.3, 0.5, 0.2, 0.7]}, steps=400)
                        fastest = await c.trace("velocity", {"count": 4, "largest": "speed"}, steps=0)
                        await c.send({"type": "trace", "vector": "wind", "seeds": {"count": 1}})
                        err = await c.recv_json({"error"})
                        return given, fastest, err
                given, fastest, err = run(go())
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        traced, tracks = given
        self.assertEqual(traced["ends"]["steps"], 2)
        for (pts, speed), seed in zip(tracks, ((0.8, 0.5, 0.3), (0.5, 0.2, 0.7))):
            r0 = math.hypot(seed[0] - 0.5, seed[1] - 0.5)
            np.testing.assert_allclose(np.hypot(pts[:, 0] - 0.5, pts[:, 1] - 0.5), r0, rtol=2e-5)
            np.testing.assert_allclose(speed, r0, rtol=2e-5)
        starts = np.array([p[0] for p, _ in fastest[1]])
        np.testing.assert_allclose(np.hypot(starts[:, 0] - 0.5, starts[:, 1] - 0.5), math.sqrt(0.5), atol=1e-6)
        self.assertIn("'wind[0]'", err["message"])


class Particles(unittest.TestCase):
    """Point sets (issue 25): a scene's particles from a CSV (with ids and times) and a VTK file
    series over the protocol. `opened` lists them; `get_particles` sends each step's positions
    (16-bit within the stated error, or float32 exactly) and colour values; particles keep
    their index across steps; bad requests and bad files are clear errors that leave the
    session working."""

    def test_particles_over_the_protocol(self):
        gen = os.path.join(ROOT, "tests", "data", "make_particles.py")
        with tempfile.TemporaryDirectory(prefix="raystream-particles-") as root:
            subprocess.run(["/usr/bin/python3", gen, os.path.join(root, "swirl.csv"), "--count", "3000", "--steps", "5",
                            "--missing", "0.1"], check=True, capture_output=True)
            subprocess.run(["/usr/bin/python3", gen, os.path.join(root, "s.vtp.series"), "--count", "500", "--steps", "3"],
                           check=True, capture_output=True)
            write_ply_sphere(os.path.join(root, "ball.ply"))
            with open(os.path.join(root, "broken.csv"), "w") as f:
                f.write("x,y,z\n1,2,3\n4,five,6\n")
            scene = {"objects": [{"data": "ball.ply", "mode": "opaque"}],
                     "particles": [{"data": "swirl.csv", "color_by": "speed", "radius": 0.02},
                                   {"data": "s.vtp.series", "colormap": "coolwarm", "color_by": "velocity[2]"}]}
            server = RunningServer({"data_root": root})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        opened = await c.open(scene, (64, 64))
                        q = await c.particles(0, [0, 1, 4], id="p1")
                        f = await c.particles(0, [1], encoding="float32", color_by="height")
                        sub = await c.particles(0, [2], max_count=100, color_by="")
                        series = await c.particles(1, [0, 2])
                        only = await c.particles(0, [1], color_by="height", positions=False)
                        errors = []
                        for bad in ({"set": 2}, {"steps": [5]}, {"color_by": "pressure"}, {"encoding": "png"},
                                    {"steps": []}, {"max_count": -1}, {"colour_by": "speed"},
                                    {"positions": False, "color_by": ""}):
                            await c.send({"type": "get_particles", **bad})
                            errors.append(await c.recv_json({"error"}))
                        cam = opened["camera"]
                        after = await c.render(cam["modelview"], cam["projection"], (64, 64))
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        await c.send({"type": "open", "scene": {"objects": [{"data": "ball.ply", "mode": "opaque"}],
                                                                "particles": [{"data": "broken.csv"}]}})
                        bad_open = await c.recv_json({"error"})
                    return opened, q, f, sub, series, only, errors, after, bad_open
                opened, q, f, sub, series, only, errors, after, bad_open = run(go())
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
            # The file as written, by id and time, to compare with.
            rows = np.loadtxt(os.path.join(root, "swirl.csv"), delimiter=",", skiprows=1)
        check = server_message_validator()
        check.validate(opened)
        for m in [x[0] for x in q + f + sub + series + only]:
            check.validate(m)
        p0, p1 = opened["particles"]
        self.assertEqual((p0["count"], p0["steps"], p0["matched_by_id"]), (3000, 5, True))
        np.testing.assert_allclose(p0["times"], [0.0, 0.1, 0.2, 0.3, 0.4])
        self.assertEqual([a["name"] for a in p0["attributes"]], ["speed", "velocity", "height"])
        self.assertEqual(p0["radius"], 0.02)
        self.assertEqual((p1["steps"], p1["color_by"], p1["colormap"]), (3, "velocity[2]", "coolwarm"))
        # The scene's bounds hold the particles.
        lo, hi = np.array(opened["bounds"]["min"]), np.array(opened["bounds"]["max"])
        self.assertTrue(np.all(lo <= np.array(p0["bounds"]["min"]) + 1e-9) and np.all(hi >= np.array(p0["bounds"]["max"]) - 1e-9))

        msg, hd, xyz, speed = q[0]
        self.assertEqual((msg["id"], msg["step"], msg["count"], msg["encoding"], hd["count"]), ("p1", 0, 3000, "uint16", 3000))
        err = np.array(msg["max_error"])
        extent = np.array(p0["bounds"]["max"]) - np.array(p0["bounds"]["min"])
        self.assertTrue(np.all(err <= extent / 65534 / 2 * 1.001 + 1e-12), err)
        # Every present particle of step 0 is a row of the file at time 0 within the error,
        # and its speed within the value error.
        rows0 = rows[rows[:, 1] == 0.0]
        present = ~np.isnan(xyz[:, 0])
        self.assertEqual(int(present.sum()), len(rows0))
        from scipy.spatial import cKDTree
        d, idx = cKDTree(rows0[:, 2:5]).query(xyz[present])
        self.assertLessEqual(float(d.max()), float(np.linalg.norm(err)) * 1.01 + 1e-9)
        self.assertLessEqual(float(np.abs(speed[present] - rows0[idx, 5]).max()), msg["value_max_error"] * 1.01 + 1e-9)
        # Index k is the same particle in every step: its id is the same row id.
        ids0 = rows0[idx, 0]
        _, _, xyz1, _ = q[1]
        rows1 = rows[rows[:, 1] == rows[:, 1][rows[:, 1] > 0].min()]
        both = present & ~np.isnan(xyz1[:, 0])
        d1, idx1 = cKDTree(rows1[:, 2:5]).query(xyz1[both])
        self.assertLessEqual(float(d1.max()), float(np.linalg.norm(err)) * 1.01 + 1e-9)
        ids_both = np.full(3000, -1.0)
        ids_both[present] = ids0
        np.testing.assert_array_equal(ids_both[both], rows1[idx1, 0])
        # float32: exact; the heights asked for instead of the speeds.
        fm, fh, fxyz, height = f[0]
        self.assertEqual((fm["encoding"], fm["color_by"], fm["max_error"]), ("float32", "height", [0.0, 0.0, 0.0]))
        np.testing.assert_allclose(fxyz[both], xyz1[both], atol=float(np.linalg.norm(err)) * 1.01)
        fp = ~np.isnan(fxyz[:, 0])
        np.testing.assert_allclose(height[fp], fxyz[fp, 2] - (-1.0), atol=1e-5)  # height = z - box lo
        # max_count: the first 100 of the set's order, without values.
        sm, sh, sxyz, svals = sub[0]
        self.assertEqual((sm["count"], sh["count"], sh["total"], svals), (100, 100, 3000, None))
        # The file series: no missing particles, both steps of 500.
        self.assertEqual([s[1]["count"] for s in series], [500, 500])
        self.assertFalse(np.isnan(series[1][2]).any())
        self.assertEqual(series[0][0]["color_by"], "velocity[2]")
        # Errors: clear, each naming its field; the session still renders.
        # Values only: the same heights as with the positions, 64 + 2 bytes a particle.
        om, oh, oxyz, oheight = only[0]
        self.assertEqual((om["positions"], om["bytes"], oxyz), (False, 64 + 2 * 3000, None))
        fq = ~np.isnan(oheight)
        np.testing.assert_allclose(oheight[fq], height[fq], atol=om["value_max_error"] * 1.01 + 1e-9)
        self.assertEqual([e["field"] for e in errors],
                         ["set", "steps", "color_by", "encoding", "steps", "max_count", "colour_by", "positions"])
        self.assertIn("2 particle sets", errors[0]["message"])
        self.assertIn("step 5 does not exist (5 steps)", errors[1]["message"])
        self.assertIn("speed, velocity (vector), height", errors[2]["message"])
        self.assertGreater(int(np.isfinite(after.depth).sum()), 100)
        self.assertEqual(bad_open["code"], "load_failed")
        self.assertIn("line 3, column 'y': 'five' is not a number", bad_open["message"])
        self.assertIn("particles[0]", bad_open["message"])


@unittest.skipUnless(HAVE_DATA, "mricron-data is not installed")
class ColorsAndLights(unittest.TestCase):
    """Colour maps, label tables and lights (issue 20): welcome lists the server's maps (built in
    and the colormaps_dir's .lut tables) as the samples the page draws with; the AAL atlas takes
    its colours and names from aal.nii.lut / aal.nii.txt beside it (slices coloured exactly so,
    picks named); a scene's own stops colour what it shows; set_lights changes the shading; bad
    names, stops and lights are clear errors and the session goes on."""

    def test_maps_labels_and_lights(self):
        root = "/usr/share/mricron/templates"
        lut = open(os.path.join(root, "aal.nii.lut"), "rb").read()
        names = {int(l.split()[0]): l.split()[1] for l in open(os.path.join(root, "aal.nii.txt")) if l.strip()}
        server = RunningServer({"data_root": root, "colormaps_dir": "/usr/share/mricron/lut"})
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    welcome = await c.hello()
                    atlas = {"objects": [{"data": "aal.nii.gz", "mode": "slice", "labels": list(range(1, 117))}],
                             "camera": {"view_direction": [0, 0, 1], "up": [0, 1, 0]}}
                    opened = await c.open(atlas, (64, 64))
                    axial = await c.slice({"axis": "z", "position": 10}, (48, 48))  # RAS mm (the sform)
                    await c.send({"type": "set_stream", "color": "png"})
                    await c.recv_json({"stream"})
                    cam = opened["camera"]
                    await c.render(cam["modelview"], cam["projection"], (64, 64))
                    pick = None
                    for y in range(12, 56, 6):  # AAL labels grey matter only: look for a labelled pixel
                        for x in range(12, 56, 6):
                            await c.send({"type": "pick", "x": x + 0.5, "y": y + 0.5})
                            p = await c.recv_json({"picked"})
                            if p["hit"] and p.get("label"):
                                pick = pick or p
                    errors = []
                    for bad in ({"colormap": "nonsense"}, {"colormap": {"stops": [[0, 0, 0, 0]]}},
                                {"colormap": {"stops": [[0, 0, 0, 0], [1, 1, 1, 2]]}}):
                        await c.send({"type": "set_params", **bad})
                        errors.append(await c.recv_json({"error"}))
                    mri = {"objects": [{"data": "ch2better.nii.gz", "mode": "slice", "window": [0, 100],
                                        "colormap": {"stops": [[0, 0, 0, 1], [0.5, 1, 0, 0], [1, 1, 1, 0]]}}]}
                    opened2 = await c.open(mri, (64, 64))
                    custom = await c.slice({"axis": "z", "position": 10}, (48, 48))
                    await c.send({"type": "set_params", "colormap": "NIH_fire"})
                    await c.recv_json({"params"})
                    fire = await c.slice({"axis": "z", "position": 10}, (48, 48))
                    return welcome, opened, axial, pick, errors, opened2, custom, fire
            welcome, opened, axial, pick, errors, opened2, custom, fire = run(go())

            async def lights():
                async with RaystreamClient(server.url) as c:
                    await c.hello()
                    opened = await c.open({"objects": [{"data": "ch2better.nii.gz", "mode": "iso", "iso": 50}],
                                           "lights": [{"type": "headlight"}]}, (64, 64))
                    cam = opened["camera"]
                    before = await c.render(cam["modelview"], cam["projection"], (64, 64), seq=1)
                    await c.send({"type": "set_lights", "lights": [{"type": "headlight", "intensity": 0.3},
                                                                   {"type": "directional", "direction": [1, 0, 0],
                                                                    "intensity": 1.2}]})
                    answer = await c.recv_json({"lights"})
                    after = await c.render(cam["modelview"], cam["projection"], (64, 64), seq=2)
                    bad = []
                    for ls in ([{"type": "spot"}], [{"type": "headlight"}] * 9,
                               [{"type": "directional", "direction": [0, 0, 0]}]):
                        await c.send({"type": "set_lights", "lights": ls})
                        bad.append(await c.recv_json({"error"}))
                    again = await c.render(cam["modelview"], cam["projection"], (64, 64), seq=3)
                    return opened, before, answer, after, bad, again
            lopened, before, answer, after, bad, again = run(lights())
        finally:
            code, _ = server.stop()
        self.assertEqual(code, 0)
        maps = {m["name"]: m["colors"] for m in welcome["colormaps"]}
        for n in ("grayscale", "viridis", "magma", "inferno", "plasma", "cubehelix", "turbo", "coolwarm", "bone", "hot",
                  "jet", "NIH_fire", "bone-lut", "blue_otto"):
            self.assertIn(n, maps)
            self.assertEqual(len(maps[n]), 256 * 6)
        self.assertEqual(maps["grayscale"][:6] + maps["grayscale"][-6:], "000000ffffff")
        o = opened["objects"][0]
        self.assertEqual(o["label_names"]["1"], "Precentral_L")
        self.assertEqual(o["label_table"]["colors"], "aal.nii.lut")
        self.assertEqual(len(o["label_colors"]), 256 * 6)
        # Each labelled pixel of the slice has the table's colour of its label.
        msg, rgba, values = axial
        seen = set()
        for j in range(48):
            for i in range(48):
                v = values[j, i]
                if np.isnan(v) or v == 0:
                    continue
                k = int(v) % 256
                np.testing.assert_array_equal(rgba[j, i, :3], [lut[k], lut[256 + k], lut[512 + k]])
                seen.add(int(v))
        self.assertGreater(len(seen), 10)
        self.assertTrue(msg["labels"])
        self.assertIsNotNone(pick, "a pick on a labelled pixel")
        self.assertEqual(pick["label_name"], names[pick["label"]])
        self.assertEqual([e["field"] for e in errors], ["colormap", "colormap.stops", "colormap.stops"])
        self.assertIn("NIH_fire", errors[0]["message"])  # the names that exist
        # The scene's own stops: value v in the window [0, 100] -> blue, red, yellow.
        self.assertEqual(opened2["objects"][0]["colormap"], "custom")
        self.assertEqual(len(opened2["objects"][0]["colormap_colors"]), 256 * 6)
        cmsg, crgba, cvalues = custom

        def stops(x):
            pts = [(0, (0, 0, 1)), (0.5, (1, 0, 0)), (1, (1, 1, 0))]
            x = min(1, max(0, x))
            for (x0, c0), (x1, c1) in zip(pts, pts[1:]):
                if x <= x1:
                    f = (x - x0) / (x1 - x0)
                    return [round(255 * (a + (b - a) * f)) for a, b in zip(c0, c1)]
        checked = 0
        for j in range(0, 48, 3):
            for i in range(0, 48, 3):
                if np.isnan(cvalues[j, i]):
                    continue
                want = stops(float(cvalues[j, i]) / 100)
                self.assertLessEqual(np.abs(crgba[j, i, :3].astype(int) - want).max(), 1)
                checked += 1
        self.assertGreater(checked, 50)
        fmsg, frgba, fvalues = fire
        fire_hex = maps["NIH_fire"]
        j, i = np.argwhere(np.isfinite(fvalues) & (fvalues > 30))[0]
        x = min(1.0, float(fvalues[j, i]) / 100)
        k = x * 255
        lo, hi = int(np.floor(k)), min(255, int(np.floor(k)) + 1)
        c_lo = np.array([int(fire_hex[lo * 6 + 2 * q:lo * 6 + 2 * q + 2], 16) for q in range(3)])
        c_hi = np.array([int(fire_hex[hi * 6 + 2 * q:hi * 6 + 2 * q + 2], 16) for q in range(3)])
        self.assertLessEqual(np.abs(frgba[j, i, :3].astype(int) - (c_lo + (c_hi - c_lo) * (k - lo))).max(), 1.5)
        # Lights.
        self.assertEqual(lopened["lights"], [{"type": "headlight", "color": [1, 1, 1], "intensity": 1}])
        self.assertEqual([l["type"] for l in answer["lights"]], ["headlight", "directional"])
        self.assertEqual(answer["lights"][1]["direction"], [1, 0, 0])
        hit = np.isfinite(before.depth)
        self.assertGreater(float(np.abs(before.image().astype(int) - after.image().astype(int))[hit].mean()), 5)
        self.assertEqual([e["field"] for e in bad], ["lights[0].type", "lights", "lights[0].direction"])
        self.assertEqual([e["request"] for e in bad], ["set_lights"] * 3)
        np.testing.assert_array_equal(again.image(), after.image())  # the bad ones changed nothing


class Slices(unittest.TestCase):
    """Slices (issue 20): the `slices` key drawn in the 3D view with the object's mode (a pick on
    a slice says so), and `get_slice` as 2D images whose values are the field at each pixel's
    centre (trilinear is exact on a ramp; tets: P1 of |p|), with the geometry the reply states;
    bad requests are clear errors and the session goes on."""

    def test_slices_in_3d_and_as_images(self):
        scene = {"objects": [{"data": "gen:ramp:17x9x5:dir=y", "mode": "iso", "iso": 0.9,
                              "slices": [{"axis": "z", "position": 0.3}]}],
                 "camera": {"view_direction": [0.2, -0.3, 1], "up": [0, 1, 0]}}
        server = RunningServer({})
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    await c.hello()
                    opened = await c.open(scene, (64, 64))
                    cam = opened["camera"]
                    await c.render(cam["modelview"], cam["projection"], (64, 64))
                    await c.send({"type": "pick", "x": 32.5, "y": 32.5})
                    pick = await c.recv_json({"picked"})
                    axial = await c.slice({"axis": "z", "position": 0.3}, (40, 20), id="a")
                    oblique = await c.slice({"point": [0, 0, 0], "normal": [1, 1, 0]}, (16, 16),
                                            rect=[-0.5, -0.5, 0.5, 0.5], up=[0, 0, 1], values=False)
                    errors = []
                    for bad in ({"viewport": [8, 8]},
                                {"plane": {"axis": "w", "position": 0}, "viewport": [8, 8]},
                                {"plane": {"axis": "x", "position": 0}, "viewport": [99999, 8]},
                                {"plane": {"axis": "x", "position": 0}, "viewport": [8, 8], "rect": [1, 0, 0, 1]},
                                {"plane": {"axis": "z", "position": 0}, "viewport": [8, 8], "up": [0, 0, 1]},
                                {"plane": {"axis": "x", "position": 0}, "viewport": [8, 8], "object": 3},
                                {"plane": {"axis": "x", "position": 0}, "viewport": [8, 8], "time": 5}):
                        await c.send({"type": "get_slice", **bad})
                        errors.append(await c.recv_json({"error"}))
                    after = await c.slice({"axis": "x", "position": 0.0}, (8, 8))
                    await c.open({"objects": [{"data": "gen:tetcube:2", "mode": "slice",
                                               "slices": [{"axis": "x", "position": 0.5}]}]}, (64, 64))
                    tet = await c.slice({"axis": "x", "position": 0.5}, (32, 32))
                    return opened, pick, axial, oblique, errors, after, tet
            opened, pick, axial, oblique, errors, after, tet = run(go())
        finally:
            code, _ = server.stop()
        self.assertEqual(code, 0)
        self.assertEqual(opened["objects"][0]["slices"], [{"axis": "z", "position": 0.3}])
        # The camera looks down z onto the slice at z = 0.3 (in front of the iso plane y = 0.8).
        self.assertTrue(pick["hit"] and pick["slice"], pick)
        self.assertAlmostEqual(pick["world"][2], 0.3, places=9)
        self.assertAlmostEqual(pick["value"], (pick["world"][1] + 1) / 2, places=6)
        msg, rgba, values = axial
        self.assertEqual((msg["viewport"], msg["id"], msg["plane"]["axis"]), ([40, 20], "a", "z"))
        self.assertEqual((msg["u"], msg["v"]), ([1, 0, 0], [0, 1, 0]))
        self.assertEqual(rgba.shape, (20, 40, 4))
        s0, t0, s1, t1 = msg["rect"]
        inside = 0
        for j in range(20):
            for i in range(40):
                s = s0 + (i + 0.5) * (s1 - s0) / 40
                t = t1 - (j + 0.5) * (t1 - t0) / 20
                if abs(s) > 1:
                    self.assertTrue(np.isnan(values[j, i]))
                    self.assertEqual(rgba[j, i, 3], 0)
                else:
                    self.assertAlmostEqual(float(values[j, i]), (t + 1) / 2, places=6)
                    self.assertEqual(rgba[j, i, 3], 255)
                    inside += 1
        self.assertEqual(inside, msg["samples"])
        self.assertGreater(inside, 300)
        np.testing.assert_allclose(msg["range"], [float(np.nanmin(values)), float(np.nanmax(values))], rtol=1e-6)
        self.assertEqual(msg["window"], [0.0, 1.0])
        omsg, orgba, ovalues = oblique
        self.assertIsNone(ovalues)
        self.assertEqual(omsg["rect"], [-0.5, -0.5, 0.5, 0.5])
        np.testing.assert_allclose(omsg["v"], [0, 0, 1], atol=1e-12)
        self.assertTrue((orgba[..., 3] == 255).all())  # the square lies inside the grid
        self.assertEqual([e["field"] for e in errors],
                         ["plane", "plane.axis", "viewport", "rect", "up", "object", "time"])
        self.assertTrue(all(e["request"] == "get_slice" for e in errors[4:]), errors)
        self.assertEqual(after[0]["samples"], 64)
        tmsg, _, tvalues = tet
        s0, t0, s1, t1 = tmsg["rect"]
        checked = 0
        for j in range(32):
            for i in range(32):
                if np.isnan(tvalues[j, i]):
                    continue
                p = np.array(tmsg["origin"]) + (s0 + (i + 0.5) * (s1 - s0) / 32) * np.array(tmsg["u"]) + \
                    (t1 - (j + 0.5) * (t1 - t0) / 32) * np.array(tmsg["v"])
                self.assertLess(abs(float(tvalues[j, i]) - np.linalg.norm(p)), 0.05)  # P1 of |p| on 1/4 cells
                checked += 1
        self.assertGreater(checked, 400)


class Pick(unittest.TestCase):
    """`pick` (issue 20): what lies at a pixel, by the reference renderer. On the ramp's iso plane
    x = 0 the point is on the plane, projects back to the pixel, and its value is the iso value
    (trilinear interpolation is exact on a ramp); the fast frame's depth agrees; the background
    is no hit; bad requests are clear errors."""

    def test_pick_on_a_plane_and_a_mesh(self):
        scene = {"objects": [{"data": "gen:ramp:33:dir=x", "mode": "iso", "iso": 0.5}],
                 "camera": {"view_direction": [1, 0.4, 0.3], "up": [0, 0, 1]}}
        server = RunningServer({})
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    await c.hello()
                    await c.send({"type": "pick", "x": 10, "y": 10})
                    no_camera = await c.recv_json({"error"})
                    opened = await c.open(scene, (64, 64))
                    cam = opened["camera"]
                    await c.send({"type": "pick", "x": 10, "y": 10})
                    no_cam = await c.recv_json({"error"})  # opened, no set_camera yet
                    await c.send({"type": "set_stream", "depth": "f32", "color": "png"})
                    await c.recv_json({"stream"})
                    frame = await c.render(cam["modelview"], cam["projection"], (64, 64))
                    picks = []
                    for x, y in ((32.5, 32.5), (20.25, 40.75), (0.5, 0.5)):
                        await c.send({"type": "pick", "x": x, "y": y, "id": f"p{x}"})
                        picks.append(await c.recv_json({"picked"}))
                    # The camera given with the pick (another viewport: the same point at twice the pixel).
                    await c.send({"type": "pick", "x": 65.0, "y": 65.0, "modelview": cam["modelview"],
                                  "projection": cam["projection"], "viewport": [128, 128]})
                    given = await c.recv_json({"picked"})
                    # A new iso value moves the plane to x = 0.5: the next pick sees it.
                    await c.send({"type": "set_params", "iso": 0.75})
                    await c.recv_json({"params"})
                    await c.send({"type": "pick", "x": 32.5, "y": 32.5})
                    moved = await c.recv_json({"picked"})
                    errors = []
                    for bad in ({"x": 100, "y": 1}, {"x": 1}, {"x": 1, "y": 1, "modelview": cam["modelview"]}):
                        await c.send({"type": "pick", **bad})
                        errors.append(await c.recv_json({"error"}))
                    await c.open({"objects": [{"data": "gen:tetcube:2", "mode": "opaque"}]}, (64, 64))
                    await c.render(cam["modelview"], cam["projection"], (64, 64))
                    await c.send({"type": "pick", "x": 32.5, "y": 32.5, "modelview": opened["camera"]["modelview"],
                                  "projection": opened["camera"]["projection"], "viewport": [64, 64]})
                    tet = await c.recv_json({"picked", "error"})
                    return no_camera, no_cam, opened, frame, picks, given, moved, errors, tet
            no_camera, no_cam, opened, frame, picks, given, moved, errors, tet = run(go())
        finally:
            code, _ = server.stop()
        self.assertEqual(code, 0)
        self.assertEqual((no_camera["code"], no_camera["request"]), ("no_scene", "pick"))  # before open
        self.assertEqual((no_cam["code"], no_cam["field"]), ("no_camera", "modelview"))
        mv = np.array(opened["camera"]["modelview"], float).reshape(4, 4).T
        pr = np.array(opened["camera"]["projection"], float).reshape(4, 4).T
        for p in picks[:2]:
            self.assertTrue(p["hit"], p)
            w = np.array(p["world"])
            self.assertAlmostEqual(w[0], 0.0, places=9)               # on the plane x = 0
            self.assertAlmostEqual(p["values"]["value"], 0.5, places=9)  # the ramp's value there
            clip = pr @ mv @ np.array([*w, 1.0])
            ndc = clip[:3] / clip[3]
            px = ((ndc[0] + 1) / 2 * 64, (1 - ndc[1]) / 2 * 64)
            np.testing.assert_allclose(px, (p["x"], p["y"]), atol=1e-6)  # projects back to the pixel
            self.assertAlmostEqual(-(mv @ np.array([*w, 1.0]))[2], p["depth"], places=9)
            # The fast frame's depth at that pixel (its centre; float32 depth), within its own error.
            if p["x"] % 1 == 0.5 and p["y"] % 1 == 0.5:
                fd = frame.depth[int(p["y"]), int(p["x"])]
                self.assertLess(abs(fd - p["depth"]) / p["depth"], 1e-5)
        self.assertEqual(picks[0]["id"], "p32.5")
        self.assertFalse(picks[2]["hit"])
        self.assertTrue(given["hit"])
        np.testing.assert_allclose(given["world"], picks[0]["world"], atol=1e-9)
        self.assertEqual([e["field"] for e in errors], ["x", "y", "projection"])
        self.assertAlmostEqual(moved["world"][0], 0.5, places=9)
        self.assertAlmostEqual(moved["values"]["value"], 0.75, places=9)
        self.assertEqual((tet["type"], tet["kind"], tet["hit"]), ("picked", "tetmesh", True))
        w = np.array(tet["world"])
        self.assertLess(abs(tet["values"]["distance"] - np.linalg.norm(w)), 0.05)  # P1 of |p| on 1/4 cells


class BuildProgress(unittest.TestCase):
    """Trees being built are reported (issue 19): `progress` every 250 ms with the running tree's
    fraction, an estimate of the time left and its name; the closing message counts trees built
    and trees mapped. A converted volume (`raystream convert`) maps its stored trees: none is
    built, and its picture equals the one from the original file."""

    def test_fractions_while_building_and_mapped_trees_after_convert(self):
        root = tempfile.TemporaryDirectory(prefix="raystream-root-")
        try:
            src = os.path.join(root.name, "brain.nii.gz")
            if not os.path.exists(CH2BETTER):
                self.skipTest("mricron-data is not installed")
            import shutil
            shutil.copy(CH2BETTER, src)
            p = subprocess.run([BIN, "convert", src, os.path.join(root.name, "brain.json")], capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            server = RunningServer({"data_root": root.name})
            try:
                async def go():
                    async with RaystreamClient(server.url) as c:
                        await c.hello()
                        # 768^3 points: a tree of 450 M cells, over a second on this machine
                        start = len(c.messages)
                        await c.open({"objects": [{"data": "gen:marschner-lobb:768", "mode": "iso", "iso": 0.5}]}, (64, 64))
                        big = [m for m in c.messages[start:] if m.get("type") == "progress" and m.get("stage") == "build"]
                        frames = []
                        counts = []
                        for data in ("brain.nii.gz", "brain.json"):
                            start = len(c.messages)
                            opened = await c.open({"objects": [{"data": data, "mode": "iso", "iso": 50}]}, (96, 96))
                            counts.append([m for m in c.messages[start:] if m.get("type") == "progress" and m.get("fraction") == 1
                                           and m.get("stage") == "build"][-1])
                            cam = opened["camera"]
                            frames.append(await c.render(cam["modelview"], cam["projection"], (96, 96)))
                        return big, counts, frames
                big, counts, frames = run(go())
            finally:
                code, _ = server.stop()
            self.assertEqual(code, 0)
        finally:
            root.cleanup()
        check = server_message_validator()
        for m in big + counts:
            self.assertEqual(list(check.iter_errors(m)), [], m)
        running = [m for m in big if 0 < m["fraction"] < 1]
        self.assertGreater(len(running), 0, big)
        for m in running:
            self.assertLessEqual(m["fraction"], 0.99)
            self.assertGreaterEqual(m["eta_ms"], 0)
            self.assertIn("minmax-opt tree of", m["message"])
            self.assertIn("s left", m["message"])
        fractions = [m["fraction"] for m in running]
        self.assertEqual(fractions, sorted(fractions))
        self.assertEqual(big[-1]["fraction"], 1)
        self.assertGreaterEqual(big[-1]["trees_built"], 1)
        self.assertEqual(big[-1]["trees_mapped"], 0)
        nii, conv = counts
        self.assertGreaterEqual(nii["trees_built"], 1)
        self.assertEqual(nii["trees_mapped"], 0)
        self.assertEqual(conv["trees_built"], 0, conv)
        self.assertGreaterEqual(conv["trees_mapped"], 1, conv)
        self.assertIn("mapped from their stored files", conv["message"])
        a, b = frames
        np.testing.assert_array_equal(a.rgba, b.rgba)


class OutOfCore(unittest.TestCase):
    """Out-of-core volumes (issue 19): a volume converted to bricks (`raystream convert
    --bricked`) is drawn at once from its top level, then refined as bricks arrive (the server
    renders the resting camera again on its own); with the cache large enough the picture ends
    equal to `raystream render` of it (which waits for every brick); with a cache too small the
    resident bytes stay within it, the session settles instead of trading bricks, and still
    answers new cameras; a damaged brick file costs its region's detail, not the session."""

    @classmethod
    def setUpClass(cls):
        if not HAVE_DATA:
            raise unittest.SkipTest("mricron-data is not installed")
        cls.root = tempfile.TemporaryDirectory(prefix="raystream-root-")
        import shutil
        shutil.copy(CH2BETTER, os.path.join(cls.root.name, "brain.nii.gz"))
        side = os.path.join(cls.root.name, "brain.json")
        p = subprocess.run([BIN, "convert", os.path.join(cls.root.name, "brain.nii.gz"), side, "--bricked", "--brick", "64"],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        # A copy whose level-0 bricks are damaged past their index (zstd's checksums fail).
        os.makedirs(os.path.join(cls.root.name, "bad"))
        shutil.copytree(os.path.join(cls.root.name, "brain.bricks"), os.path.join(cls.root.name, "bad", "brain.bricks"))
        shutil.copy(side, os.path.join(cls.root.name, "bad", "brain.json"))
        level0 = os.path.join(cls.root.name, "bad", "brain.bricks", "level-0.bricks")
        with open(level0, "rb") as fh:
            data = bytearray(fh.read())
        for i in range(len(data) // 2, len(data) - 16, 997):
            data[i] ^= 0x5A
        with open(level0, "wb") as fh:
            fh.write(bytes(data))
        cls.check = server_message_validator()

    @classmethod
    def tearDownClass(cls):
        cls.root.cleanup()

    def scene(self, data="brain.json", mode="iso", **extra):
        return {"objects": [{"data": data, "mode": mode, "iso": 50, **extra}], "size": [192, 192]}

    def test_refined_as_bricks_arrive_until_equal_to_the_render_command(self):
        server = RunningServer({"data_root": self.root.name, "brick_cache_mb": 256})
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    await c.hello()
                    # brick_pixels 0: level 0 everywhere at rest (by default levels whose cells
                    # stay under a pixel, coarser here).
                    opened = await c.open(self.scene(brick_pixels=0), (192, 192))
                    cam = opened["camera"]
                    await c.send({"type": "set_stream", "color": "png"})  # lossless: compared exactly
                    await c.recv_json({"stream"})
                    await c.set_camera(cam["modelview"], cam["projection"], (192, 192), 1)
                    frames = []
                    while True:
                        f = await c.read_frame(timeout=60)
                        frames.append(f)
                        if f.header["quality"] == "full" and f.header["bricks"]["missing"] == 0:
                            break
                    # render_path waits for every brick of each frame.
                    path = {"cameras": [{"modelview": cam["modelview"], "projection": cam["projection"]}]}
                    pf = await c.render_path(path, (192, 192))
                    await c.open(self.scene(), (192, 192))
                    lod = await c.render(cam["modelview"], cam["projection"], (192, 192), seq=5)
                    return cam, frames, pf, lod
            cam, frames, pf, lod = run(go())
            metrics = server.metrics()
        finally:
            code, _ = server.stop()
        self.assertEqual(code, 0)
        for f in frames + pf:
            self.assertEqual(list(self.check.iter_errors(f.header)), [], f.header)
        first, last = frames[0].header["bricks"], frames[-1].header["bricks"]
        self.assertGreater(first["missing"], 0)  # drawn at once from what was resident
        self.assertGreater(len(frames), 1)
        self.assertEqual(last["finest_level"], 0)
        self.assertLessEqual(last["cache_bytes"], last["cache_budget"])
        self.assertEqual(pf[0].header["bricks"]["missing"], 0)
        self.assertGreater(metrics["raystream_brick_loads_total"], 0)
        self.assertEqual(metrics["raystream_bricked_volumes"], 1)
        # The same picture as the render command of the same camera (it waits for bricks).
        self.assertGreater(lod.header["bricks"]["coarsest_level"], 0)  # 192^2: far cells of level 1 are under a pixel
        with tempfile.TemporaryDirectory() as tmp:
            ref = render_reference_cli(dict(self.scene(), objects=[dict(self.scene(brick_pixels=0)["objects"][0],
                                       data=os.path.join(self.root.name, "brain.json"))]),
                                       cam["modelview"], cam["projection"], (192, 192), tmp)
        got = frames[-1].image().astype(int)
        self.assertLessEqual(np.abs(got - ref.astype(int)).max(), 1)
        # And close to the volume it was converted from (brick faces, float rounding).
        with tempfile.TemporaryDirectory() as tmp:
            flat = render_reference_cli(dict(self.scene(), objects=[dict(self.scene()["objects"][0], data=CH2BETTER)]),
                                        cam["modelview"], cam["projection"], (192, 192), tmp)
        self.assertGreater(psnr(got, flat), 45.0)

    def test_a_small_cache_is_kept_and_the_session_settles(self):
        server = RunningServer({"data_root": self.root.name, "brick_cache_mb": 4})
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    await c.hello()
                    opened = await c.open(self.scene(), (192, 192))
                    cam = opened["camera"]
                    await c.set_camera(cam["modelview"], cam["projection"], (192, 192), 1)
                    first = []
                    t0 = time.monotonic()
                    while True:  # until the server stops sending (no brick fits any more)
                        try:
                            first.append(await c.read_frame(timeout=2.0))
                        except asyncio.TimeoutError:
                            break
                        self.assertLess(time.monotonic() - t0, 30, "the server kept refining")
                    # A new camera still gets its frames.
                    mv = orbit_modelview(opened, 30.0)
                    moved = await c.render(mv, cam["projection"], (192, 192), seq=2)
                    # A damaged copy: frames come, from coarser levels where bricks fail.
                    opened = await c.open(self.scene("bad/brain.json"), (192, 192))
                    bad = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (192, 192), seq=3)
                    return first, moved, bad
            first, moved, bad = run(go())
            metrics = server.metrics()
            alive = server.alive()
        finally:
            code, _ = server.stop()
        self.assertTrue(alive)
        self.assertEqual(code, 0)
        for f in first + [moved, bad]:
            b = f.header["bricks"]
            self.assertLessEqual(b["cache_bytes"], b["cache_budget"])
            self.assertEqual(b["cache_budget"], 4 << 20)
        self.assertGreater(first[-1].header["bricks"]["missing"], 0)
        self.assertGreater(first[-1].header["bricks"]["refused"], 0)
        self.assertGreater((moved.image() != 0).any(axis=2).sum(), 1000)
        self.assertGreater((bad.image() != 0).any(axis=2).sum(), 1000)
        self.assertLessEqual(metrics["raystream_brick_cache_bytes"], metrics["raystream_brick_cache_budget_bytes"])
