"""proto/vectors against the Python decoder, the schemas and a running server.

- Tile vectors decode (tests/client/raystream_client.py) to their stated pixels.
- Client message vectors: the schema accepts the valid ones; a live server answers each
  with the stated message type or error code / field; every JSON message it sends
  validates against server_messages.schema.json.
"""
import asyncio
import glob
import json
import os
import sys
import unittest

import jsonschema
import numpy as np

HERE = os.path.dirname(__file__)
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(HERE, "..", "client"))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))

from raystream_client import RaystreamClient, decode_tile  # noqa: E402
from server_fixture import RunningServer  # noqa: E402

PROTO = os.path.join(ROOT, "proto")
BASE = "https://raystream.dev/proto/"


def load(path):
    with open(path) as f:
        return json.load(f)


STORE = {s["$id"]: s for s in (load(p) for p in glob.glob(os.path.join(PROTO, "*.schema.json")))}


def validator(name):
    return jsonschema.Draft202012Validator(STORE[BASE + name], resolver=jsonschema.RefResolver(BASE, None, store=STORE))


CLIENT = validator("client_messages.schema.json")
SERVER = validator("server_messages.schema.json")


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
