"""The server against the letter of proto/protocol.md, where an independent client written
only from the documents found the two disagreeing (issue 21): each case is a sentence of
the document, checked over a real WebSocket.

Run by ctest (tests/CMakeLists.txt, server.Conformance) with RAYSTREAM_BIN and RAYSTREAM_ROOT.
"""
import asyncio
import gzip
import json
import os
import struct
import tempfile
import time
import unittest

import jsonschema
import numpy as np

from raw_ws import RawWebSocket, UpgradeRefused
from server_fixture import ROOT, RunningServer
from raystream import RaystreamClient, ServerError, decode_tile

IDENT = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -3, 1]
PROJ = [1.8, 0, 0, 0, 0, 1.8, 0, 0, 0, 0, -1.2, -1, 0, 0, -2.2, 0]


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))


def server_schema():
    with open(os.path.join(ROOT, "proto", "server_messages.schema.json")) as f:
        return json.load(f)


async def sphere_in_16_tiles(c):
    """hello, a sphere at 64x64 in 16-pixel tiles (the corner tiles empty), full frames only;
    returns the first frame."""
    await c.hello()
    await c.open({"objects": [{"data": "gen:sphere:16", "iso": 0.9}]}, (64, 64))
    await c.send({"type": "set_stream", "tile_size": 16, "progressive": False, "target_fps": 0})
    await c.recv_json({"stream"})
    return await c.render(IDENT, PROJ, (64, 64), seq=1)


class Conformance(unittest.TestCase):
    MAX_FPS = 20

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="raystream-conformance-")
        root = cls.tmp.name
        # A NIfTI file that fails to load (truncated), to see what a load_failed error says.
        with gzip.open(os.path.join(root, "broken.nii.gz"), "wb") as f:
            f.write(b"\x5c\x01\x00\x00" + b"\x00" * 100)
        cls.root = os.path.realpath(root)
        cls.server = RunningServer({"data_root": root, "limits": {"max_fps": cls.MAX_FPS, "max_sessions": 4}})

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()
        cls.tmp.cleanup()

    def client(self):
        return RaystreamClient(self.server.url)

    def test_welcome_lists_every_limit(self):
        """welcome.limits: every limit of the server config, max_sessions and max_objects too,
        valid against the schema (which requires them)."""
        async def go():
            async with self.client() as c:
                return await c.hello()
        welcome = run(go())
        jsonschema.validate(welcome, server_schema(), cls=jsonschema.Draft202012Validator)
        self.assertEqual(welcome["limits"]["max_sessions"], 4)
        self.assertEqual(welcome["limits"]["max_fps"], self.MAX_FPS)
        self.assertIn("max_objects", welcome["limits"])

    def test_request_frame_all_sends_every_tile(self):
        """`request_frame` `all`: every tile, the empty ones (flag bit 0) included."""
        async def go():
            async with self.client() as c:
                first = await sphere_in_16_tiles(c)
                await c.send({"type": "request_frame", "all": True})
                header = await c.recv_json({"frame"})
                flags = []
                for _ in range(header["tiles"]):
                    data = await c.ws.recv()
                    flags.append(struct.unpack_from("<I", data, 44)[0])
                await c.send({"type": "request_frame"})
                again = await c.recv_json({"frame"})
                for _ in range(again["tiles"]):
                    await c.ws.recv()
                return first, header, flags, again
        first, header, flags, again = run(go())
        self.assertEqual(header["tiles_total"], 16)
        self.assertEqual(header["tiles"], header["tiles_total"])
        self.assertTrue(any(f & 1 for f in flags), "the sphere leaves the corner tiles empty")
        self.assertTrue(any(not f & 1 for f in flags))
        self.assertLess(first.header["tiles"], first.header["tiles_total"], "a first frame skips empty tiles")
        self.assertEqual(again["tiles"], 0, "without all: only changed tiles (none)")

    def test_set_stream(self):
        """JPEG colour with depth `none` is refused (JPEG has no alpha: coverage comes from the
        depth); any `set_stream`, an empty one too, makes the next frame start from an empty
        picture (every non-empty tile again)."""
        async def go():
            async with self.client() as c:
                first = await sphere_in_16_tiles(c)
                await c.send({"type": "set_stream", "depth": "none"})
                refused = await c.recv_json({"error"})
                await c.send({"type": "set_stream"})
                stream = await c.recv_json({"stream"})
                await c.send({"type": "request_frame"})
                again = await c.read_frame()
                return first, refused, stream, again
        first, refused, stream, again = run(go())
        self.assertEqual((refused["code"], refused["field"]), ("invalid_field", "depth"))
        self.assertIn("JPEG", refused["message"])
        self.assertEqual((stream["color"], stream["depth"]), ("jpeg", "u16"), "the refused change left the settings")
        self.assertEqual(again.header["tiles"], first.header["tiles"])
        self.assertLess(again.header["tiles"], again.header["tiles_total"])

    def test_binary_messages(self):
        """Not starting with RSDB: `bad_message`, no field; a depth bound with a bad header:
        `invalid_field` naming the header field, `request: depth_bound`."""
        async def go():
            async with self.client() as c:
                await c.hello()
                await c.ws.send(b"\x00\x01\x02\x03 not a depth bound")
                junk = await c.recv_json({"error"})
                await c.ws.send(struct.pack("<IHHIHHBBHffI", 0x42445352, 9, 32, 1, 4, 4, 2, 0, 0, 0, 1, 32))
                version = await c.recv_json({"error"})
                await c.ws.send(b"RSDB")
                short = await c.recv_json({"error"})
                await c.send({"type": "ping", "t": 1})
                pong = await c.recv_json({"pong"})
                return junk, version, short, pong
        junk, version, short, pong = run(go())
        self.assertEqual(junk["code"], "bad_message")
        self.assertNotIn("field", junk)
        self.assertEqual((version["code"], version["field"], version["request"]), ("invalid_field", "version", "depth_bound"))
        self.assertEqual((short["code"], short["field"], short["request"]), ("invalid_field", "magic", "depth_bound"))
        self.assertEqual(pong["t"], 1)

    def test_errors_name_the_full_field_path(self):
        """Errors inside an inline scene or a camera path name the field's full path, as the
        document's example `scene.objects[0].mode`."""
        cases = [
            ({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8", "mode": "hologram"}]}},
             "scene.objects[0].mode"),
            ({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8"}, {"data": "gen:sphere:8", "iso": "x"}]}},
             "scene.objects[1].iso"),
            ({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8"}], "colour": 1}}, "scene.colour"),
            ({"type": "render_path", "id": 1, "viewport": [32, 32],
              "path": {"frames": 2, "keyframes": [{"frame": 0, "view_direction": "up"}]}}, "path.keyframes[0].view_direction"),
            ({"type": "render_path", "id": 1, "viewport": [32, 32]}, "path"),
        ]

        async def go():
            out = []
            async with self.client() as c:
                await c.hello()
                await c.open({"objects": [{"data": "gen:sphere:8"}]}, (32, 32))
                for msg, _ in cases:
                    await c.send(msg)
                    out.append(await c.recv_json({"error"}))
            return out
        for (msg, field), e in zip(cases, run(go())):
            self.assertEqual((e["code"], e.get("field")), ("invalid_field", field), (msg, e))
            self.assertTrue(e["message"].startswith(field), e["message"])

    def test_render_path_id_echoed_as_sent_and_frames_paced(self):
        """An integer `render_path` id comes back as that integer; path frames too are at
        most `limits.max_fps`."""
        frames = 6

        async def go():
            async with self.client() as c:
                await c.hello()
                await c.open({"objects": [{"data": "gen:sphere:8"}]}, (16, 16))
                await c.send({"type": "render_path", "id": 7, "viewport": [16, 16],
                              "path": {"preset": "orbit", "frames": frames}})
                arrivals, ids = [], []
                while len(arrivals) < frames:
                    h = await c.recv_json({"frame"})
                    for _ in range(h["tiles"]):
                        await c.ws.recv()
                    if "path" in h:
                        arrivals.append(time.monotonic())
                        ids.append(h["path"]["id"])
                done = await c.recv_json({"path_done"})
                return arrivals, ids, done
        arrivals, ids, done = run(go())
        self.assertEqual(ids, [7] * frames)
        self.assertEqual(done["id"], 7)
        self.assertIsInstance(done["id"], int)
        # A rate limit, not a speed test: the frames cannot come faster than max_fps.
        self.assertGreaterEqual(arrivals[-1] - arrivals[0], (frames - 1) / self.MAX_FPS * 0.9)

    def test_refused_connections_get_an_http_status(self):
        """Another path: 404; more than max_sessions: 503 (not a silent hang-up)."""
        def status(path):
            try:
                RawWebSocket("127.0.0.1", self.server.port, path=path, timeout=10).close()
                return 101
            except UpgradeRefused as e:
                return e.status
        self.assertEqual(status("/other"), 404)
        self.assertEqual(status("/ws"), 101)
        held = [RawWebSocket("127.0.0.1", self.server.port) for _ in range(4)]
        try:
            self.assertEqual(status("/ws"), 503)
        finally:
            for ws in held:
                ws.close()

    def test_errors_do_not_reveal_server_paths(self):
        """`load_failed` and the other errors name data relative to the data root."""
        async def go():
            async with self.client() as c:
                await c.hello()
                await c.send({"type": "open", "scene": {"objects": [{"data": "broken.nii.gz"}]}})
                return await c.recv_json({"error"})
        e = run(go())
        self.assertEqual(e["code"], "load_failed")
        self.assertIn("broken.nii.gz", e["message"])
        self.assertNotIn(self.root, e["message"])
        self.assertNotIn(self.tmp.name, e["message"])


if __name__ == "__main__":
    unittest.main()
