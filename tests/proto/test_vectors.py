"""proto/vectors against the Python decoder, the schemas and a running server.

- Tile vectors decode (the raystream package, proto/python) to their stated pixels.
- Depth bound vectors decode to their depth; the Python encoder's messages decode the same.
- Camera vectors: rays and depth conversions from the matrices (numpy) match the server's.
- Client message vectors: the schema accepts the valid ones; a live server answers each
  with the stated message type or error code / field; every JSON message it sends
  validates against server_messages.schema.json.
- Server message vectors: the schema accepts the valid ones and refuses the others.
"""
import asyncio
import json
import os
import sys
import unittest

import numpy as np

HERE = os.path.dirname(__file__)
sys.path.insert(0, os.path.join(HERE, "..", "integration"))

from server_fixture import RunningServer  # noqa: E402  (first: it finds the raystream package)
from raystream import RaystreamClient, decode_particles, decode_slice, decode_tile  # noqa: E402
from test_schemas import PROTO, load, validator  # noqa: E402  (the schema store, shared)

CLIENT = validator("client_messages")
SERVER = validator("server_messages")


def decode_depth_bound(data):
    """The RSDB client message (protocol.md): (seq, width, height, depth array)."""
    import struct
    import zlib
    magic, version, hbytes, seq, w, h, enc, comp, _, lo, hi, n = struct.unpack_from("<IHHIHHBBHffI", data)
    assert (magic, version, hbytes) == (0x42445352, 1, 32) and n == len(data) - 32
    raw = data[32:]
    if comp == 1:
        raw = zlib.decompress(raw)
    if enc == 1:
        depth = np.frombuffer(raw, "<f4").astype(np.float32)
    else:
        q = np.frombuffer(raw, "<u2").astype(np.float64)
        depth = np.where(q == 0, np.inf, lo + (q - 1) / 65534 * (hi - lo)).astype(np.float32)
    return seq, w, h, depth.reshape(h, w)


class DepthBoundVectors(unittest.TestCase):
    def test_vectors_decode_and_the_python_encoder_agrees(self):
        d = os.path.join(PROTO, "vectors", "depth_bound")
        index = load(os.path.join(d, "index.json"))
        self.assertGreaterEqual(len(index), 4)
        for v in index:
            with self.subTest(v["name"]):
                with open(os.path.join(d, v["file"]), "rb") as f:
                    seq, w, h, depth = decode_depth_bound(f.read())
                self.assertEqual((seq, w, h), (v["seq"], v["width"], v["height"]))
                want = np.fromfile(os.path.join(d, v["depth"]), "<f4").reshape(h, w)
                np.testing.assert_allclose(depth, want, rtol=1e-6)
        # The scripted client's encoder: what it sends decodes to the bound, never behind it.
        sent = []

        class Sink:
            async def send(self, m):
                sent.append(m)
        c = RaystreamClient("ws://unused")
        c.ws = Sink()
        want = np.fromfile(os.path.join(d, "f32_none.depth"), "<f4").reshape(12, 20)
        asyncio.run(c.send_depth_bound(9, want))
        _, w, h, got = decode_depth_bound(sent[0])
        finite = np.isfinite(want)
        np.testing.assert_array_equal(np.isfinite(got), finite)
        self.assertTrue(np.all(got[finite] <= want[finite] + 1e-6))
        self.assertLess(np.max(want[finite] - got[finite]), (want[finite].max() - want[finite].min()) / 65534 * 1.01)


def mat(a):
    return np.array(a, float).reshape(4, 4).T  # column-major on the wire


class CameraVectors(unittest.TestCase):
    """An independent implementation of the conventions (proto/README.md) in numpy."""

    def test_rays_projections_and_depths(self):
        cams = load(os.path.join(PROTO, "vectors", "camera", "cameras.json"))
        self.assertEqual({c["name"] for c in cams}, {"perspective", "off_axis", "parallel"})
        for c in cams:
            with self.subTest(c["name"]):
                mv, pr = mat(c["modelview"]), mat(c["projection"])
                w, h = c["viewport"]
                inv = np.linalg.inv(pr @ mv)
                a, b = pr[2, 2], pr[2, 3]
                persp = c["projection_kind"] == "perspective"
                for d in c["depths"]:
                    L = d["linear"]
                    want = b / (2 * L) + (1 - a) / 2 if persp else (-a * L + b + 1) / 2
                    self.assertAlmostEqual(want, d["window"], places=12)
                for r in c["rays"]:
                    x, y = r["pixel"]
                    ndc = np.array([2 * (x + 0.5) / w - 1, 1 - 2 * (y + 0.5) / h, 0, 1])
                    L = r["depth"]
                    ndc[2] = 2 * ((b / (2 * L) + (1 - a) / 2) if persp else (-a * L + b + 1) / 2) - 1
                    p = inv @ ndc
                    np.testing.assert_allclose(p[:3] / p[3], r["world"], atol=1e-7 * max(1, L))
                for p in c["projections"]:
                    clip = pr @ mv @ np.array([*p["world"], 1.0])
                    ndc = clip[:3] / clip[3]
                    got = [(ndc[0] + 1) / 2 * w, (1 - ndc[1]) / 2 * h, (ndc[2] + 1) / 2]
                    np.testing.assert_allclose(got, p["window"], atol=1e-9)
                    self.assertAlmostEqual(-(mv @ np.array([*p["world"], 1.0]))[2], p["linear"], places=9)


class TileVectors(unittest.TestCase):
    def test_tiles_decode_to_their_pixels(self):
        d = os.path.join(PROTO, "vectors", "tiles")
        index = load(os.path.join(d, "index.json"))
        self.assertGreaterEqual(len(index), 5)
        for v in index:
            with self.subTest(v["name"]):
                with open(os.path.join(d, v["file"]), "rb") as f:
                    hd, rgba, depth = decode_tile(f.read())
                self.assertEqual((hd["frame"], hd["seq"], hd["width"], hd["height"]),
                                 (v["frame"], v["seq"], v["width"], v["height"]))
                self.assertEqual(bool(hd["flags"] & 1), v["empty"])
                want_rgba = np.fromfile(os.path.join(d, v["rgba"]), np.uint8).reshape(v["height"], v["width"], 4)
                want_depth = np.fromfile(os.path.join(d, v["depth"]), "<f4").reshape(v["height"], v["width"])
                self.assertLessEqual(int(np.max(np.abs(rgba.astype(int) - want_rgba.astype(int)))), v["rgba_tolerance"])
                finite = np.isfinite(want_depth)
                np.testing.assert_array_equal(np.isfinite(depth), finite)
                if finite.any():
                    err = np.max(np.abs(depth[finite] - want_depth[finite]) / np.abs(want_depth[finite]))
                    self.assertLessEqual(err, max(v["depth_tolerance"], 1e-7))


class ParticleVectors(unittest.TestCase):
    def test_particles_decode_to_their_positions_and_values(self):
        d = os.path.join(PROTO, "vectors", "particles")
        index = load(os.path.join(d, "index.json"))
        self.assertEqual(len(index), 4)
        for v in index:
            with self.subTest(v["name"]):
                with open(os.path.join(d, v["file"]), "rb") as f:
                    hd, xyz, values = decode_particles(f.read())
                self.assertEqual((hd["set"], hd["step"], hd["count"], hd["total"]), (v["set"], v["step"], v["count"], v["total"]))
                self.assertAlmostEqual(hd["time"], v["time"], places=6)
                if v["positions"] is None:
                    self.assertIsNone(xyz)
                else:
                    want = np.array([[np.nan if c is None else c for c in p] for p in v["positions"]], float)
                    np.testing.assert_array_equal(np.isnan(xyz), np.isnan(want))
                    np.testing.assert_allclose(xyz[~np.isnan(want)], want[~np.isnan(want)], rtol=0, atol=1e-12)
                if v["values"] is None:
                    self.assertIsNone(values)
                else:
                    want = np.array([np.nan if x is None else x for x in v["values"]], float)
                    np.testing.assert_array_equal(np.isnan(values), np.isnan(want))
                    np.testing.assert_allclose(values[~np.isnan(want)], want[~np.isnan(want)], rtol=0, atol=1e-12)


class SliceVectors(unittest.TestCase):
    def test_slices_decode_to_their_colours_and_values(self):
        d = os.path.join(PROTO, "vectors", "slices")
        index = load(os.path.join(d, "index.json"))
        self.assertEqual(sorted(v["has_values"] for v in index), [False, True])
        for v in index:
            with self.subTest(v["name"]):
                with open(os.path.join(d, v["file"]), "rb") as f:
                    hd, rgba, values = decode_slice(f.read())
                self.assertEqual((hd["width"], hd["height"], hd["object"]), (v["width"], v["height"], v["object"]))
                np.testing.assert_array_equal(rgba.reshape(-1), np.array(v["rgba"], np.uint8))
                if v["values"] is None:
                    self.assertIsNone(values)
                else:
                    want = np.array([np.nan if x is None else x for x in v["values"]], np.float32)
                    np.testing.assert_array_equal(values.reshape(-1), want)  # NaN where NaN, exact elsewhere


class ServerMessageVectors(unittest.TestCase):
    """proto/vectors/messages/server.json: server messages as the schema takes them (the page's
    test, web/test/messages.test.ts, reads the same file)."""

    def test_schema_agrees_with_the_vectors(self):
        vectors = json.load(open(os.path.join(PROTO, "vectors", "messages", "server.json")))
        self.assertGreaterEqual(len(vectors), 6)
        for v in vectors:
            ok = not list(SERVER.iter_errors(v["message"]))
            self.assertEqual(ok, v["valid"], v["note"])


class MessageVectors(unittest.TestCase):
    def test_schema_agrees_with_the_vectors(self):
        for v in load(os.path.join(PROTO, "vectors", "messages", "client.json")):
            with self.subTest(v["message"]):
                self.assertEqual(CLIENT.is_valid(v["message"]), v["valid"] is not False)

    def test_a_live_server_answers_as_the_vectors_say(self):
        server = RunningServer({"data_root": "/tmp"})
        received = []
        try:
            async def go():
                async with RaystreamClient(server.url) as c:
                    for v in load(os.path.join(PROTO, "vectors", "messages", "client.json")):
                        await c.send(v["message"])
                        if v["valid"] is True:
                            m = await c.recv_json({v["answer"]}, timeout=60)
                            if m["type"] == "frame":
                                for _ in range(m["tiles"]):
                                    await c.ws.recv()
                            elif m["type"] in ("slice", "particles", "traced"):
                                await c.ws.recv()  # its binary message
                        else:
                            e = await c.recv_json({"error"}, timeout=60)
                            self.assertEqual(e["code"], v["code"], (v["message"], e))
                            if "field" in v:
                                self.assertEqual(e.get("field"), v["field"], e)
                    received.extend(c.messages)
            asyncio.run(asyncio.wait_for(go(), 120))
        finally:
            server.stop()
        self.assertGreater(len(received), 10)
        for m in received:
            errors = list(SERVER.iter_errors(m))
            self.assertEqual(errors, [], (m["type"], [e.message for e in errors]))


if __name__ == "__main__":
    unittest.main()
