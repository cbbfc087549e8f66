#!/usr/bin/env python3
"""Streaming benchmarks of `raystream serve` over real WebSockets on localhost.

  latency   one client, progressive frames off, a new camera of the orbit per frame:
            time from sending set_camera to receiving the frame's last tile, against the
            server's render and encode time of that frame (p50/p95/p99).
  clients   N clients orbiting concurrently, each sending a camera every 1/rate s (as a
            browser does while the user drags), reading frames as they come: aggregate
            frame rate, per-client p95 latency, errors, server RSS from /metrics.

Tiles are received but not decoded (decoding is the client's cost, not the server's).
Usage: /usr/bin/python3 tests/bench/stream_bench.py [latency|clients|all] [--frames 120] [--clients 8]
                                                   [--seconds 20] [--rate 30] [--full]
Environment: RAYSTREAM_BIN (default build/bin/raystream).
"""
import argparse
import asyncio
import json
import math
import os
import statistics
import sys
import threading
import time

import numpy as np
import websockets

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
from server_fixture import RunningServer  # noqa: E402
from raystream import orbit_modelview, percentile as pct  # noqa: E402


class Client:
    def __init__(self, url, viewport):
        self.url, self.viewport = url, viewport
        self.sent = {}  # seq -> send time
        self.latency, self.render_ms, self.encode_ms, self.bytes = [], [], [], []
        self.frames = 0
        self.errors = []

    async def connect(self, stream):
        self.ws = await websockets.connect(self.url, max_size=None, compression=None)
        await self.ws.send(json.dumps({"type": "hello", "protocol": 1, "client": "stream_bench"}))
        await self.expect("welcome")
        await self.ws.send(json.dumps({"type": "set_stream", **stream}))
        await self.expect("stream")
        await self.ws.send(json.dumps({"type": "open", "scene": "default", "viewport": list(self.viewport)}))
        self.opened = await self.expect("opened")

    async def expect(self, kind):
        while True:
            m = json.loads(await asyncio.wait_for(self.ws.recv(), 600))
            if m["type"] == "error":
                raise RuntimeError(m)
            if m["type"] == kind:
                return m

    async def send_camera(self, seq, angle):
        self.sent[seq] = time.perf_counter()
        await self.ws.send(json.dumps({"type": "set_camera", "seq": seq, "viewport": list(self.viewport),
                                       "modelview": orbit_modelview(self.opened, angle),
                                       "projection": self.opened["camera"]["projection"]}))

    async def read_frame(self):
        """Reads one frame (header and tiles); returns its header, records its latency."""
        while True:
            m = await asyncio.wait_for(self.ws.recv(), 120)
            if isinstance(m, bytes):
                raise RuntimeError("tile outside a frame")
            m = json.loads(m)
            if m["type"] == "error":
                self.errors.append(m)
                continue
            if m["type"] == "frame":
                break
        size = 0
        for _ in range(m["tiles"]):
            t = await asyncio.wait_for(self.ws.recv(), 120)
            if not isinstance(t, bytes) or t[:4] != b"RSTL":
                raise RuntimeError("bad tile")
            size += len(t)
        done = time.perf_counter()
        self.frames += 1
        if m["seq"] in self.sent:
            self.latency.append(1000 * (done - self.sent[m["seq"]]))
            self.render_ms.append(m["render_ms"])
            self.encode_ms.append(m.get("encode_ms", 0))
            self.bytes.append(size)
        return m


def sample_rss(server, stop, out):
    while not stop.is_set():
        try:
            out.append(server.metrics()["raystream_process_resident_bytes"])
        except Exception:  # noqa: BLE001 - a busy server may miss one sample
            pass
        stop.wait(0.5)


async def bench_latency(url, frames, viewport):
    c = Client(url, viewport)
    await c.connect({"progressive": False})
    for i in range(frames + 5):
        await c.send_camera(i + 1, 2 * math.pi * i / frames)
        await c.read_frame()
    await c.ws.close()
    lat, ren, enc = c.latency[5:], c.render_ms[5:], c.encode_ms[5:]  # skip warm-up frames
    over = [l - r for l, r in zip(lat, ren)]
    return {
        "frames": len(lat), "viewport": list(viewport),
        "latency_ms": {"p50": pct(lat, 50), "p95": pct(lat, 95), "p99": pct(lat, 99)},
        "render_ms": {"p50": pct(ren, 50), "p95": pct(ren, 95)},
        "encode_ms_p50": pct(enc, 50),
        "latency_minus_render_ms": {"p50": pct(over, 50), "p95": pct(over, 95), "p99": pct(over, 99)},
        "kbytes_per_frame_p50": pct(c.bytes[5:], 50) / 1000,
        "target_met": statistics.median(lat) <= statistics.median(ren) + 15,
    }


async def bench_clients(url, n, seconds, rate, viewport, progressive):
    clients = [Client(url, viewport) for _ in range(n)]
    for c in clients:
        await c.connect({"progressive": progressive})

    async def drive(k, c):
        stop = time.perf_counter() + seconds
        seq = 0

        async def sender():
            nonlocal seq
            while time.perf_counter() < stop:
                seq += 1
                await c.send_camera(seq, 2 * math.pi * (k / n + seq / (rate * 10)))
                await asyncio.sleep(1 / rate)

        async def reader():
            while time.perf_counter() < stop + 1:
                try:
                    await asyncio.wait_for(c.read_frame(), max(0.1, stop + 1 - time.perf_counter()))
                except asyncio.TimeoutError:
                    return

        await asyncio.gather(sender(), reader())

    t0 = time.perf_counter()
    await asyncio.gather(*(drive(k, c) for k, c in enumerate(clients)))
    elapsed = time.perf_counter() - t0
    for c in clients:
        await c.ws.close()
    p95 = [pct(c.latency, 95) for c in clients]
    return {
        "clients": n, "seconds": seconds, "progressive": progressive, "camera_rate_hz": rate, "viewport": list(viewport),
        "aggregate_fps": sum(c.frames for c in clients) / elapsed,
        "frames_per_client": [c.frames for c in clients],
        "per_client_p95_ms": p95,
        "latency_p50_ms": pct([x for c in clients for x in c.latency], 50),
        "errors": sum(len(c.errors) for c in clients),
        "every_client_got_frames": all(c.frames > 0 for c in clients),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", nargs="?", default="all", choices=["latency", "clients", "all"])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=20)
    ap.add_argument("--rate", type=float, default=30, help="camera messages per second per client")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--full", action="store_true", help="clients: progressive frames off (every frame full quality)")
    args = ap.parse_args()
    viewport = tuple(int(v) for v in args.size.split("x"))
    server = RunningServer({"data_root": "/usr/share/mricron/templates"})
    out = {}
    try:
        if args.what in ("latency", "all"):
            out["latency"] = asyncio.run(bench_latency(server.url, args.frames, viewport))
        if args.what in ("clients", "all"):
            rss, stop = [], threading.Event()
            rss_before = server.metrics()["raystream_process_resident_bytes"]
            t = threading.Thread(target=sample_rss, args=(server, stop, rss))
            t.start()
            try:
                out["clients"] = asyncio.run(bench_clients(server.url, args.clients, args.seconds, args.rate,
                                                           viewport, not args.full))
            finally:
                stop.set()
                t.join()
            time.sleep(1)
            out["clients"]["rss_mb"] = {"before": rss_before / 2**20, "max": max(rss, default=0) / 2**20,
                                        "after": server.metrics()["raystream_process_resident_bytes"] / 2**20}
        out["server_alive"] = server.alive()
    finally:
        server.stop()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
