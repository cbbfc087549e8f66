"""The bad-input catalogue (issue 9): every kind of bad input a client or an operator can
hand the server, each with its expected error code (proto/protocol.md "Errors") and a
clear message, against one real server over real WebSockets and HTTP. After every case
the same session answers a ping; at the end it still renders, and the server is alive.

Kinds: malformed JSON, wrong types, unknown messages, missing fields, huge strings and
arrays, deep nesting, oversized frames, binary where text is expected, invalid UTF-8,
NaN / Inf / singular matrices, zero or gigantic viewports, iso values outside the range,
unknown data sets and scenes, paths with "..", absolute paths, symlinks leaving the data
root, NUL bytes in names; files that are truncated, lie about their dims or would exceed
the memory budget; HTTP requests for paths outside the web root.
"""
import asyncio
import http.client
import json
import os
import struct
import tempfile
import unittest

import numpy as np
import websockets

from server_fixture import RunningServer
from raystream import RaystreamClient

IDENT = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -3, 1]
PROJ = [1.8, 0, 0, 0, 0, 1.8, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.2, 0]
MAX_MESSAGE = 1 << 20


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))


def camera(**over):
    m = {"type": "set_camera", "seq": 1, "modelview": IDENT, "projection": PROJ, "viewport": [64, 64]}
    m.update(over)
    return m


def nifti_header(dims, datatype=2, bitpix=8):
    """A NIfTI-1 single-file header (352 bytes) without data."""
    h = bytearray(352)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 3, *dims, 1, 1, 1, 1)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1, 1, 1, 1, 1, 0, 0, 0)
    struct.pack_into("<ff", h, 108, 352.0, 1.0)
    h[344:348] = b"n+1\0"
    return bytes(h)


def open_data(name, **extra):
    obj = {"data": name}
    obj.update(extra)
    return {"type": "open", "scene": {"objects": [obj]}, "viewport": [32, 32]}


# (kind, message (dict = JSON text, str = sent as is), expected code, expected field or None)
CASES = [
    # Malformed JSON.
    ("malformed JSON", "{not json", "bad_json", None),
    ("malformed JSON", "", "bad_json", None),
    ("malformed JSON", '{"type": "ping"', "bad_json", None),
    ("malformed JSON", '{"type": "ping"} trailing', "bad_json", None),
    ("malformed JSON", '{"type": "ping", "t": NaN}', "bad_json", None),
    ("malformed JSON", '{"type": "ping", "t": Infinity}', "bad_json", None),
    ("malformed JSON", '{"type": "ping", "t": 1e999}', "bad_json", None),
    ("malformed JSON", '{"type": "ping", "type": "hello"}', "invalid_field", None),  # duplicate keys: last wins -> hello w/o protocol
    # Not an object / unknown messages.
    ("unknown message", "[1, 2, 3]", "invalid_field", None),
    ("unknown message", "null", "invalid_field", None),
    ("unknown message", '"ping"', "invalid_field", None),
    ("unknown message", {}, "invalid_field", "type"),
    ("unknown message", {"type": "warp"}, "unknown_type", "type"),
    ("unknown message", {"type": "PING"}, "unknown_type", "type"),
    ("unknown message", {"type": ""}, "unknown_type", "type"),
    # Wrong types.
    ("wrong type", {"type": 5}, "invalid_field", "type"),
    ("wrong type", {"type": "ping", "t": "soon"}, "invalid_field", "t"),
    ("wrong type", camera(seq=1.5), "invalid_field", "seq"),
    ("wrong type", camera(seq="1"), "invalid_field", "seq"),
    ("wrong type", camera(viewport="big"), "invalid_field", "viewport"),
    ("wrong type", camera(modelview=["a"] * 16), "invalid_field", "modelview"),
    ("wrong type", camera(modelview={"m": 1}), "invalid_field", "modelview"),
    ("wrong type", {"type": "set_params", "iso": "high"}, "invalid_field", "iso"),
    ("wrong type", {"type": "set_params", "labels": "1,2"}, "invalid_field", "labels"),
    ("wrong type", {"type": "set_params", "clip_box": 3}, "invalid_field", "clip_box"),
    ("wrong type", {"type": "set_params", "shadows": "yes"}, "invalid_field", "shadows"),
    ("wrong type", {"type": "set_params", "object": "first"}, "invalid_field", "object"),
    ("wrong type", {"type": "set_stream", "tile_size": True}, "invalid_field", "tile_size"),
    ("wrong type", {"type": "open", "scene": 42}, "invalid_field", "scene"),
    ("wrong type", {"type": "hello", "protocol": "1"}, "invalid_field", "protocol"),
    # Missing fields and unknown keys.
    ("missing field", camera(projection=None) | {"projection": None}, "invalid_field", "projection"),
    ("missing field", {"type": "set_camera", "seq": 1, "modelview": IDENT, "viewport": [64, 64]},
     "invalid_field", "projection"),
    ("missing field", {"type": "render_path", "id": "x", "viewport": [32, 32]}, "invalid_field", "path"),
    ("missing field", {"type": "open"}, "invalid_field", "scene"),
    ("missing field", {"type": "play"}, "invalid_field", "rate"),
    ("missing field", {"type": "hello"}, "invalid_field", "protocol"),
    ("unknown key", {"type": "ping", "extra": 1}, "invalid_field", "extra"),
    ("unknown key", {"type": "set_params", "isovalue": 3}, "invalid_field", "isovalue"),
    ("unknown key", {"type": "open", "scene": {"objects": [{"data": "ok.raw", "colour": [1, 0, 0]}]}},
     "invalid_field", None),
    # Huge strings, arrays, nesting (all below the message limit).
    ("huge string", {"type": "x" * 500000}, "invalid_field", "type"),
    ("huge string", {"type": "render_path", "id": "i" * 200000, "viewport": [32, 32],
                     "path": {"preset": "orbit", "frames": 2}}, "invalid_field", "id"),
    ("huge string", open_data("a" * 100000), "invalid_field", "scene.objects[0].data"),
    ("huge array", {"type": "set_params", "labels": list(range(100000))}, "invalid_field", "labels"),
    ("huge array", camera(modelview=IDENT * 1000), "invalid_field", "modelview"),
    ("huge array", {"type": "render_path", "id": "k", "viewport": [32, 32],
                    "path": {"frames": 2, "keyframes": [{"view_direction": [0, 0, 1]}] * 20000}}, "invalid_field", "path.keyframes"),
    ("huge array", {"type": "render_path", "id": "f", "viewport": [32, 32],
                    "path": {"preset": "orbit", "frames": 5000}}, "limit", None),
    ("huge array", {"type": "open", "scene": {"objects": [{"data": "ok.raw"}] * 100}}, "invalid_field", "scene.objects"),
    ("huge array", {"type": "open", "scene": {"objects": [{"data": "ok.raw"}] * 5}}, "limit", None),
    ("deep nesting", "[" * 300000 + "]" * 300000, "bad_json", None),  # crashed the server before the check
    ("deep nesting", '{"type": "ping", "t": ' + "[" * 200000 + "]" * 200000 + "}", "bad_json", None),
    ("deep nesting", "{\"a\":" * 100000 + "1" + "}" * 100000, "bad_json", None),
    ("deep nesting", '{"type": "ping", "t": "' + "[" * 100000 + '"}', "invalid_field", "t"),  # in a string: fine
    # Oversized frames (the limit is MAX_MESSAGE bytes).
    ("oversized", "x" * (MAX_MESSAGE + 1), "too_large", None),
    ("oversized", json.dumps({"type": "ping", "pad": "p" * (MAX_MESSAGE * 3)}), "too_large", None),
    # NaN / Inf / singular / unsupported matrices.
    ("matrix", camera(modelview=[0] * 16), "invalid_camera", "modelview"),
    ("matrix", camera(projection=[0] * 16), "invalid_camera", "projection"),
    ("matrix", camera(modelview=[1e308] * 16), "invalid_field", "modelview"),
    ("matrix", camera(modelview=[1e29] * 16), "invalid_camera", "modelview"),
    ("matrix", camera(modelview=[1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, -3, 1]), "invalid_camera", "modelview"),
    ("matrix", camera(projection=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -0.2, 0, 0, 0, -1, 1]), None, None),  # orthographic
    ("matrix", camera(projection=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]), "invalid_camera", "projection"),
    ("matrix", camera(projection=[1.8, 0, 0, 0, 0, 1.8, 0, 0, 0, 0, -1.02, -1, 0, 0, 0, 0]), "invalid_camera",
     "projection"),
    ("matrix", camera(modelview=IDENT[:15]), "invalid_field", "modelview"),
    # Viewports.
    ("viewport", camera(viewport=[0, 0]), "invalid_field", "viewport"),
    ("viewport", camera(viewport=[-1, 64]), "invalid_field", "viewport"),
    ("viewport", camera(viewport=[64]), "invalid_field", "viewport"),
    ("viewport", camera(viewport=[2 ** 31, 64]), "invalid_field", "viewport"),
    ("viewport", camera(viewport=[100000, 100000]), "invalid_field", "viewport"),
    ("viewport", camera(viewport=[4000, 64]), "limit", "viewport"),
    ("viewport", {"type": "render_path", "id": "v", "viewport": [0, 32], "path": {"preset": "orbit", "frames": 2}},
     "invalid_field", "viewport"),
    # Parameter values out of range.
    ("out of range", camera(seq=-1), "invalid_field", "seq"),
    ("out of range", camera(seq=2 ** 32), "invalid_field", "seq"),
    ("out of range", {"type": "set_params", "object": 7}, "invalid_field", "object"),
    ("out of range", {"type": "set_params", "mip_levels": -3}, "invalid_field", "mip_levels"),
    ("out of range", {"type": "set_params", "sample_step": 0}, "invalid_field", "sample_step"),
    ("out of range", {"type": "set_stream", "jpeg_quality": 1000}, "invalid_field", "jpeg_quality"),
    ("out of range", {"type": "set_stream", "tile_size": 3}, "invalid_field", "tile_size"),
    ("out of range", {"type": "get_summary", "preview": 100000}, "invalid_field", "preview"),
    ("out of range", {"type": "play", "rate": 1e9}, "invalid_field", "rate"),
    # Iso values outside the data range are accepted: the surface is simply not there.
    ("iso outside range", {"type": "set_params", "iso": 1e30}, None, None),
    ("iso outside range", {"type": "set_params", "iso": -1e30}, None, None),
    ("iso outside range", {"type": "set_params", "iso": 1e309}, "bad_json", None),
    # Data set names.
    ("unknown data set", open_data("no-such-file.nii"), "not_found", None),
    ("unknown data set", open_data("gen:no-such-generator:8"), "load_failed", None),
    ("unknown data set", open_data("gen:sphere:100000"), "load_failed", None),
    ("unknown data set", open_data("gen:sphere:1000"), "over_budget", None),
    ("unknown data set", {"type": "open", "scene": "no-such-scene"}, "not_found", "scene"),
    ("unknown data set", {"type": "open", "scene": "../configs/server"}, "invalid_field", "scene"),
    # Paths.
    ("path", open_data("../outside.raw"), "invalid_path", None),
    ("path", open_data("sub/../../outside.raw"), "invalid_path", None),
    ("path", open_data("/etc/passwd"), "invalid_path", None),
    ("path", open_data("//etc/passwd"), "invalid_path", None),
    ("path", open_data("escape/passwd"), "invalid_path", None),
    ("path", open_data("escape.raw.json"), "invalid_path", None),
    ("path", open_data("ok.raw\u0000.json"), "invalid_path", None),
    ("path", open_data(""), "invalid_field", None),
    ("path", {"type": "open", "scene": {"objects": [{"data": "ok.raw", "label_data": "/etc/passwd"}]}},
     "invalid_path", None),
    # Files.
    ("file", open_data("truncated.nii"), "load_failed", None),
    ("file", open_data("lying.raw.json"), "load_failed", None),
    ("file", open_data("lying_dims.nii"), "load_failed", None),
    ("file", open_data("bad_datatype.nii"), "load_failed", None),
    ("file", open_data("huge.nii"), "over_budget", None),
    ("file", open_data("huge.raw.json"), "over_budget", None),
    ("file", open_data("garbage.vtk"), "load_failed", None),
    ("file", open_data("empty.vti"), "load_failed", None),
]


class BadInput(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="raystream-badinput-")
        base = cls.tmp.name
        root, web = os.path.join(base, "data"), os.path.join(base, "web")
        os.makedirs(os.path.join(root, "sub"))
        os.makedirs(web)
        cls.index = b"<!doctype html><title>raystream</title>"
        with open(os.path.join(web, "index.html"), "wb") as f:
            f.write(cls.index)
        with open(os.path.join(base, "secret.txt"), "w") as f:
            f.write("TOP-SECRET outside the web root")
        os.symlink(os.path.join(base, "secret.txt"), os.path.join(web, "leak.txt"))
        np.arange(512, dtype=np.uint8).tofile(os.path.join(root, "ok.raw"))
        cls.write(root, "ok.raw.json", json.dumps({"dims": [8, 8, 8], "type": "uint8"}))
        cls.write(root, "truncated.nii", nifti_header((64, 64, 64)) + b"\1" * 1000)
        cls.write(root, "lying_dims.nii", nifti_header((30000, 2, 2)) + b"\1" * 1000)
        cls.write(root, "bad_datatype.nii", nifti_header((4, 4, 4), datatype=4098) + b"\1" * 64)
        cls.write(root, "huge.nii", nifti_header((30000, 30000, 30000)) + b"\1" * 100)
        cls.write(root, "lying.raw", b"\0" * 100)
        cls.write(root, "lying.raw.json", json.dumps({"dims": [64, 64, 64], "type": "float32"}))
        cls.write(root, "huge.raw", b"\0" * 100)
        cls.write(root, "huge.raw.json", json.dumps({"dims": [4000, 4000, 4000], "type": "uint16"}))
        cls.write(root, "garbage.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS x\n")
        cls.write(root, "empty.vti", "")
        os.symlink("/etc", os.path.join(root, "escape"))
        os.symlink("/etc/hostname", os.path.join(root, "escape.raw.json"))
        cls.server = RunningServer({"data_root": root, "web_root": web, "memory_budget_mb": 64,
                                    "limits": {"max_message_bytes": MAX_MESSAGE, "max_width": 2048,
                                               "max_height": 2048, "max_path_frames": 1000, "max_objects": 4}})

    @classmethod
    def write(cls, root, name, content):
        with open(os.path.join(root, name), "wb") as f:
            f.write(content.encode() if isinstance(content, str) else content)

    @classmethod
    def tearDownClass(cls):
        code, out = cls.server.stop()
        cls.tmp.cleanup()
        assert code == 0, f"server exited with {code}"

    def test_catalogue(self):
        """Every case of CASES: its error code (and field), a message, the session alive."""
        failures = []

        async def go():
            async with RaystreamClient(self.server.url, max_size=None) as c:
                await c.hello()
                opened = await c.open({"objects": [{"data": "ok.raw", "iso": 100}]}, (64, 64))
                for i, (kind, message, code, field) in enumerate(CASES):
                    text = message if isinstance(message, str) else json.dumps(message)
                    if os.environ.get("BADINPUT_TRACE"): print(i, kind, text[:60], flush=True)
                    await c.ws.send(text)
                    await c.ws.send(json.dumps({"type": "ping", "t": i}))
                    # Requests answered by the render worker (open, set_params, a valid
                    # camera) answer after the pong: wait for their answer too.
                    mtype = message.get("type") if isinstance(message, dict) else None
                    answer = {"open": "opened", "set_params": "params", "set_camera": "frame"}.get(mtype)
                    got, ponged = None, False
                    while not (ponged and (got is not None or answer is None)):
                        raw = await asyncio.wait_for(c.ws.recv(), 60)
                        if isinstance(raw, bytes):
                            continue  # tiles of frames some cases render
                        m = json.loads(raw)
                        if m["type"] == "pong" and m["t"] == i:
                            ponged = True
                        elif m["type"] == "error" and got is None:
                            got = m
                        elif answer and m["type"] == answer and got is None:
                            got = {"type": answer}  # answered without an error
                    label = f"{kind}: {text[:70]!r}"
                    if got is not None and got["type"] != "error":
                        got = None
                    if code is None:
                        if got is not None:
                            failures.append(f"{label}: expected no error, got {got}")
                        continue
                    if got is None:
                        failures.append(f"{label}: expected {code}, got no error")
                    elif got["code"] != code or (field and got.get("field") != field) or not got.get("message"):
                        failures.append(f"{label}: expected {code}/{field}, got {got['code']}/{got.get('field')}: "
                                        f"{got.get('message', '')[:120]}")
                # Binary where text is expected, and a malformed depth bound.
                for payload, code in [(b"\x00\x01binary", "bad_message"), (b"RSDB", "invalid_field"),
                                      (b"RSDB" + b"\xff" * 40, "invalid_field")]:
                    await c.ws.send(payload)
                    e = await c.recv_json({"error"})
                    if e["code"] != code:
                        failures.append(f"binary {payload[:8]!r}: expected {code}, got {e}")
                # Still rendering after all of that.
                await c.open({"objects": [{"data": "ok.raw", "iso": 100}]}, (64, 64))
                f = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (64, 64), seq=9)
                self.assertGreater(np.isfinite(f.depth).sum(), 50)

        run(go())
        self.assertEqual(failures, [], "\n".join(failures))
        self.assertTrue(self.server.alive())

    def test_invalid_utf8_closes_only_that_connection(self):
        """Text frames must be UTF-8 (RFC 6455): the server closes that connection with
        1007; another session is untouched."""
        async def go():
            async with RaystreamClient(self.server.url) as other:
                await other.hello()
                async with websockets.connect(self.server.url, subprotocols=["raystream"]) as ws:
                    await ws.send(json.dumps({"type": "hello", "protocol": 1}))
                    await ws.recv()
                    # websockets refuses to send invalid UTF-8 as text: write the frame by hand.
                    frame = bytes([0x81, 0x80 | 4]) + b"\0\0\0\0" + b"\xff\xfe\xfd\xfc"
                    ws.transport.write(frame)
                    with self.assertRaises(websockets.ConnectionClosed) as e:
                        await asyncio.wait_for(ws.recv(), 10)
                    code = e.exception.rcvd.code if e.exception.rcvd else None
                await other.send({"type": "ping", "t": 2})
                self.assertEqual((await other.recv_json({"pong"}))["t"], 2)
                return code
        self.assertIn(run(go()), (1002, 1007))

    def test_http_paths_outside_the_web_root(self):
        """Traversal in every spelling gets 403 / 404 and never the file outside the root."""
        paths = ["/../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt", "/%2e%2e%2fsecret.txt",
                 "//../secret.txt", "/./../secret.txt", "/....//secret.txt", "/leak.txt",
                 "/index.html/../../secret.txt", "/%00../secret.txt", "/\\..\\secret.txt",
                 "/../../../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd"]
        for path in paths:
            conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=10)
            try:
                conn.putrequest("GET", path, skip_host=False, skip_accept_encoding=True)
                conn.endheaders()
                r = conn.getresponse()
                body = r.read()
                status = r.status
            except (http.client.HTTPException, ConnectionError):
                status, body = None, b""  # the server dropped a malformed request: fine
            finally:
                conn.close()
            self.assertNotIn(b"TOP-SECRET", body, path)
            self.assertNotIn(b"root:", body, path)
            if status is not None and body != self.index:  # "/%00.." is "/": the index page
                self.assertIn(status, (400, 403, 404), f"{path}: {status}")
        self.assertEqual(self.server.get("/index.html")[0], 200)
        self.assertTrue(self.server.alive())


if __name__ == "__main__":
    unittest.main()
