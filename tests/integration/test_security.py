"""Access control (issue 9): TLS from the config (libwebsockets + OpenSSL), session
isolation (opaque random session ids, no message reaches another session), tokens on
every message, origin checks under TLS.

TLS uses a self-signed certificate made by the openssl CLI in a temporary folder.
"""
import asyncio
import json
import os
import socket
import ssl
import subprocess
import tempfile
import unittest
import urllib.request

import numpy as np
import websockets

from server_fixture import BIN, RunningServer
from raystream import RaystreamClient, ServerError


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))


def make_certificate(folder, name="localhost"):
    cert, key = os.path.join(folder, f"{name}.crt"), os.path.join(folder, f"{name}.key")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", cert,
                    "-days", "2", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"],
                   check=True, capture_output=True)
    return cert, key


class Tls(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="raystream-tls-")
        cls.cert, cls.key = make_certificate(cls.tmp.name)
        cls.ctx = ssl.create_default_context(cafile=cls.cert)
        cls.server = RunningServer({"data_root": "/tmp", "auth_required": "always",
                                    "tokens": [{"token": "secret-token-1", "datasets": ["gen:*"]}],
                                    "tls": {"cert": cls.cert, "key": cls.key}}, ssl_context=cls.ctx)

    @classmethod
    def tearDownClass(cls):
        code, _ = cls.server.stop()
        cls.tmp.cleanup()
        assert code == 0

    def test_wss_session_renders(self):
        self.assertTrue(self.server.url.startswith("wss://"))

        async def go():
            async with RaystreamClient(self.server.url, token="secret-token-1", ssl=self.ctx) as c:
                w = await c.hello()
                self.assertGreaterEqual(w["session"], 1)
                opened = await c.open({"objects": [{"data": "gen:sphere:24", "iso": 0.6}]}, (64, 64))
                f = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (64, 64))
                return int(np.isfinite(f.depth).sum())
        self.assertGreater(run(go()), 100)

    def test_https_health_and_plain_http_refused(self):
        status, body = self.server.get("/healthz")
        self.assertEqual(status, 200)
        self.assertEqual(json.loads(body)["status"], "ok")
        with self.assertRaises(Exception):  # plain HTTP to a TLS port gets no answer
            urllib.request.urlopen(f"http://127.0.0.1:{self.server.port}/healthz", timeout=5).read()

    def test_plain_ws_and_untrusted_certificates_are_refused(self):
        async def plain():
            async with websockets.connect(f"ws://127.0.0.1:{self.server.port}/ws", subprotocols=["raystream"],
                                          open_timeout=5):
                pass
        with self.assertRaises(Exception):
            run(plain())

        async def untrusted():  # a client verifying against the system CAs refuses the server
            async with websockets.connect(self.server.url, subprotocols=["raystream"], ssl=ssl.create_default_context(),
                                          open_timeout=5):
                pass
        with self.assertRaises(ssl.SSLError):
            run(untrusted())
        self.assertTrue(self.server.alive())

    def test_token_still_required_and_origin_scheme(self):
        async def go():
            async with RaystreamClient(self.server.url, ssl=self.ctx) as c:
                with self.assertRaises(ServerError) as e:
                    await c.hello()
                self.assertEqual(e.exception.code, "not_authenticated")

            async def connect(origin):
                async with websockets.connect(self.server.url, subprotocols=["raystream"], ssl=self.ctx,
                                              origin=origin, open_timeout=5) as ws:
                    await ws.send(json.dumps({"type": "hello", "protocol": 1, "token": "secret-token-1"}))
                    return json.loads(await ws.recv())["type"]
            self.assertEqual(await connect(f"https://localhost:{self.server.port}"), "welcome")
            with self.assertRaises(Exception):  # the http:// origin of the same host is another origin
                await connect(f"http://localhost:{self.server.port}")
        run(go())

    def test_bad_tls_configs_are_clear_errors(self):
        other_cert, other_key = make_certificate(self.tmp.name, "other")
        cases = [
            ({"tls": {"cert": os.path.join(self.tmp.name, "missing.crt"), "key": self.key}}, "cannot read"),
            ({"tls": {"cert": self.cert, "key": other_key}}, "matching PEM pair"),
            ({"tls": {"cert": self.cert}}, "tls.key"),
            ({"tls": {"cert": self.cert, "key": self.key, "ca": "x"}}, "unknown key"),
        ]
        for extra, expect in cases:
            path = os.path.join(self.tmp.name, "bad.json")
            with open(path, "w") as f:
                json.dump({"port": 0, "data_root": "/tmp", **extra}, f)
            p = subprocess.run([BIN, "serve", "--config", path], capture_output=True, text=True, timeout=30)
            self.assertNotEqual(p.returncode, 0, extra)
            self.assertIn(expect, p.stderr, (extra, p.stderr))
        p = subprocess.run([BIN, "serve", "--port", "0", "--tls-cert", self.cert], capture_output=True, text=True,
                           timeout=30)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("both a certificate and a key", p.stderr)


class Isolation(unittest.TestCase):
    """Two sessions on one server: nothing one sends reaches or changes the other."""

    @classmethod
    def setUpClass(cls):
        cls.server = RunningServer({"data_root": "/tmp"})

    @classmethod
    def tearDownClass(cls):
        code, _ = cls.server.stop()
        assert code == 0

    def test_session_ids_are_opaque_and_unique(self):
        async def go():
            ids = []
            for _ in range(20):
                async with RaystreamClient(self.server.url) as c:
                    ids.append((await c.hello())["session"])
            return ids
        ids = run(go())
        self.assertEqual(len(set(ids)), len(ids))
        self.assertTrue(all(1 <= i < 2 ** 53 for i in ids))
        steps = {b - a for a, b in zip(ids, ids[1:])}
        self.assertNotEqual(steps, {1}, "sequential session ids")
        self.assertGreater(min(ids), 1 << 20, "ids look like counters")  # chance 20 * 2^-33

    def test_another_sessions_id_gives_nothing(self):
        async def go():
            async with RaystreamClient(self.server.url) as a, RaystreamClient(self.server.url) as b:
                wa = await a.hello()
                await b.hello()
                oa = await a.open({"objects": [{"data": "gen:sphere:32", "iso": 0.6}]}, (64, 64))
                ob = await b.open({"objects": [{"data": "gen:tetcube:2", "mode": "volume"}]}, (48, 48))
                fa = await a.render(oa["camera"]["modelview"], oa["camera"]["projection"], (64, 64), seq=11)
                # B names A's session in every way a message could carry it: refused.
                for msg in [{"type": "hello", "protocol": 1, "session": wa["session"]},
                            {"type": "request_frame", "session": wa["session"]},
                            {"type": "set_params", "session": wa["session"], "iso": 0.1},
                            {"type": "get_summary", "object": 0, "session": wa["session"]}]:
                    await b.send(msg)
                    e = await b.recv_json({"error"})
                    self.assertEqual(e["code"], "invalid_field", msg)
                    self.assertEqual(e["field"], "session", msg)
                # B changes its own scene hard and renders; A's next frame is unchanged.
                await b.send({"type": "set_params", "mode": "mip"})
                await b.recv_json({"params"})
                await b.send({"type": "set_stream", "color": "png", "depth": "f32"})
                await b.recv_json({"stream"})
                fb = await b.render(ob["camera"]["modelview"], ob["camera"]["projection"], (48, 48), seq=11)
                await a.send({"type": "request_frame", "all": True})
                fa2 = await a.read_frame()
                # A's frames are its own size and camera; B's are B's.
                self.assertEqual((fa.header["width"], fa.header["height"]), (64, 64))
                self.assertEqual((fb.header["width"], fb.header["height"]), (48, 48))
                return fa, fa2
        fa, fa2 = run(go())
        np.testing.assert_array_equal(fa.depth, fa2.depth)
        np.testing.assert_array_equal(fa.image(), fa2.image())

    def test_no_frames_for_others(self):
        """A session that asks for nothing receives nothing while another renders a path."""
        async def go():
            async with RaystreamClient(self.server.url) as a, RaystreamClient(self.server.url) as quiet:
                await a.hello()
                await quiet.hello()
                await a.open({"objects": [{"data": "gen:sphere:24"}]}, (32, 32))
                frames = await a.render_path({"preset": "orbit", "frames": 6}, (32, 32), path_id="mine")
                try:
                    m = await asyncio.wait_for(quiet.ws.recv(), 1.0)
                except asyncio.TimeoutError:
                    m = None
                return len(frames), m
        n, m = run(go())
        self.assertEqual(n, 6)
        self.assertIsNone(m, f"a quiet session received {m!r}")


if __name__ == "__main__":
    unittest.main()
