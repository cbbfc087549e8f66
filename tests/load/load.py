#!/usr/bin/env python3
"""Load generator for `raystream serve`: scripted orbiting clients, idle connections and
slow readers over real WebSockets, with the server's memory and CPU over time.

    /usr/bin/python3 tests/load/load.py [--url ws://HOST:PORT/ws] [--clients 16] [--idle 0]
        [--slow 0] [--seconds 60] [--rate 20] [--size 256x256] [--scene default]
        [--token T] [--out DIR]

Without --url it starts its own `raystream serve` (RAYSTREAM_BIN, default build/bin/raystream)
on the mricron data root with the repository's scenes. Each orbiting client opens the scene
and sends a camera of a full orbit every 1 / rate s while reading frames as they come (as a
browser does while the user drags); slow readers do the same but read one message per 0.2 s
(their TCP window fills: the server must stop rendering for them, not buffer); idle
connections say hello and hold. /metrics is sampled every 0.5 s (resident memory, CPU
seconds, sessions). Prints a table, writes load.json and load.png (memory and CPU over time,
frames per client) into --out (default: a temporary folder, printed).

Reported per orbiting client: frames, fps, latency p50 / p95 / p99 (camera sent to last
tile received, for cameras that got a frame), errors, bytes; overall: fairness (slowest
client's fps / median fps), RSS at start / peak / end and growth from the first quarter to
the end, CPU use (cores), server alive, every idle connection still open.
"""
import argparse
import asyncio
import json
import math
import os
import statistics
import sys
import tempfile
import threading
import time
import urllib.request

import numpy as np
import websockets

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
from server_fixture import RunningServer  # noqa: E402
from raystream import orbit_modelview, percentile as pct  # noqa: E402

MRICRON = "/usr/share/mricron/templates"


class Client:
    def __init__(self, args, index, slow=False):
        self.args, self.index, self.slow = args, index, slow
        self.sent = {}
        self.latency, self.bytes = [], 0
        self.frames = 0
        self.errors = []
        self.closed_early = None

    async def connect(self):
        self.ws = await websockets.connect(self.args.url, max_size=None, compression=None, open_timeout=60,
                                           ping_interval=None, close_timeout=2)
        hello = {"type": "hello", "protocol": 1, "client": "load.py"}
        if self.args.token:
            hello["token"] = self.args.token
        await self.ws.send(json.dumps(hello))
        await self.expect("welcome")
        await self.ws.send(json.dumps({"type": "open", "scene": self.args.scene, "viewport": list(self.args.viewport)}))
        self.opened = await self.expect("opened")

    async def expect(self, kind):
        while True:
            m = json.loads(await asyncio.wait_for(self.ws.recv(), 600))
            if m["type"] == "error":
                self.errors.append(m)
                raise RuntimeError(f"client {self.index}: {m}")
            if m["type"] == kind:
                return m

    async def run(self, stop_at):
        seq = 0

        async def sender():
            nonlocal seq
            while time.perf_counter() < stop_at:
                seq += 1
                self.sent[seq] = time.perf_counter()
                angle = 2 * math.pi * (self.index / 7 + seq / (self.args.rate * 10))
                await self.ws.send(json.dumps({"type": "set_camera", "seq": seq, "viewport": list(self.args.viewport),
                                               "modelview": orbit_modelview(self.opened, angle),
                                               "projection": self.opened["camera"]["projection"]}))
                await asyncio.sleep(1 / self.args.rate)

        async def reader():
            tiles_left, header = 0, None
            while time.perf_counter() < stop_at + 2:
                try:
                    m = await asyncio.wait_for(self.ws.recv(), max(0.1, stop_at + 2 - time.perf_counter()))
                except asyncio.TimeoutError:
                    return
                if self.slow:
                    await asyncio.sleep(0.2)
                if isinstance(m, bytes):
                    self.bytes += len(m)
                    tiles_left -= 1
                    if tiles_left == 0 and header is not None:
                        self.done(header)
                    continue
                m = json.loads(m)
                if m["type"] == "error":
                    self.errors.append(m)
                elif m["type"] == "frame":
                    header, tiles_left = m, m["tiles"]
                    if tiles_left == 0:
                        self.done(m)

        try:
            await asyncio.gather(sender(), reader())
        except websockets.ConnectionClosed as e:
            self.closed_early = str(e)

    def done(self, header):
        self.frames += 1
        t = self.sent.pop(header["seq"], None)  # the first frame of each camera
        if t is not None:
            self.latency.append(1000 * (time.perf_counter() - t))


async def idle_connection(url, token, hold_until, results):
    try:
        ws = await websockets.connect(url, open_timeout=60, ping_interval=None)
        hello = {"type": "hello", "protocol": 1, "client": "load.py idle"}
        if token:
            hello["token"] = token
        await ws.send(json.dumps(hello))
        json.loads(await asyncio.wait_for(ws.recv(), 60))
        while time.perf_counter() < hold_until:
            await asyncio.sleep(1.0)
        await ws.send(json.dumps({"type": "ping", "t": 1}))  # still served after the hold
        pong = json.loads(await asyncio.wait_for(ws.recv(), 60))
        results.append(pong.get("type") == "pong")
        await ws.close()
    except Exception as e:  # noqa: BLE001 - reported, not raised
        results.append(f"{type(e).__name__}: {e}")


def sample_metrics(http, stop, out):
    while not stop.is_set():
        try:
            with urllib.request.urlopen(http + "/metrics", timeout=5) as r:
                text = r.read().decode()
            vals = {}
            for line in text.splitlines():
                if line and not line.startswith("#"):
                    k, v = line.rsplit(" ", 1)
                    vals[k] = float(v)
            out.append((time.perf_counter(), vals.get("raystream_process_resident_bytes", float("nan")),
                        vals.get("raystream_process_cpu_seconds_total", float("nan")),
                        vals.get("raystream_sessions", float("nan"))))
        except Exception:  # noqa: BLE001 - a busy server may miss one sample
            pass
        stop.wait(0.5)


async def run_load(args):
    clients = [Client(args, k) for k in range(args.clients)] + \
              [Client(args, args.clients + k, slow=True) for k in range(args.slow)]
    # Connect in small groups: a burst of opens is a test of its own (the session limit).
    for i in range(0, len(clients), 8):
        await asyncio.gather(*(c.connect() for c in clients[i:i + 8]))
    t0 = time.perf_counter()
    stop_at = t0 + args.seconds
    idle = []
    await asyncio.gather(*(c.run(stop_at) for c in clients),
                         *(idle_connection(args.url, args.token, stop_at, idle) for _ in range(args.idle)))
    elapsed = time.perf_counter() - t0
    await asyncio.gather(*(c.ws.close() for c in clients))
    return clients, idle, elapsed, (t0, t0 + elapsed)


def plot(samples, clients, elapsed, path):
    from PIL import Image, ImageDraw
    w, h, m = 900, 620, 60
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    if len(samples) >= 2:
        t0 = samples[0][0]
        ts = [s[0] - t0 for s in samples]
        rss = [s[1] / 1e6 for s in samples]
        cpu = [0.0] + [(samples[i][2] - samples[i - 1][2]) / max(1e-9, samples[i][0] - samples[i - 1][0])
                       for i in range(1, len(samples))]
        top, bottom = m, h // 2 - 20
        tmax = max(ts) or 1.0
        rmax = max(rss) * 1.1 or 1.0
        cmax = max(2.0, max(cpu) * 1.1)
        d.rectangle([m, top, w - m, bottom], outline="black")
        d.text((m, top - 16), f"server RSS (MB, blue, 0..{rmax:.0f}) and CPU (cores, red, 0..{cmax:.1f}) over {tmax:.0f} s",
               fill="black")

        def line(values, vmax, color):
            pts = [(m + t / tmax * (w - 2 * m), bottom - v / vmax * (bottom - top)) for t, v in zip(ts, values)]
            d.line(pts, fill=color, width=2)
        line(rss, rmax, (31, 119, 180))
        line(cpu, cmax, (214, 39, 40))
    fps = [c.frames / elapsed for c in clients] or [0.0]
    top, bottom = h // 2 + 30, h - m
    d.rectangle([m, top, w - m, bottom], outline="black")
    fmax = max(fps + [1.0]) * 1.1
    d.text((m, top - 16), f"frames per second per client (grey: slow readers), 0..{fmax:.1f}", fill="black")
    bw = (w - 2 * m) / max(1, len(fps))
    for i, (c, f) in enumerate(zip(clients, fps)):
        x = m + i * bw
        y = bottom - f / fmax * (bottom - top)
        d.rectangle([x + 1, y, x + bw - 2, bottom], fill=(150, 150, 150) if c.slow else (44, 160, 44))
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    img.save(path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url")
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--idle", type=int, default=0)
    ap.add_argument("--slow", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--rate", type=float, default=20, help="camera updates per second per client")
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--scene", default="default")
    ap.add_argument("--token")
    ap.add_argument("--out")
    ap.add_argument("--max-sessions", type=int, default=1200, help="session limit of a server this script starts")
    args = ap.parse_args(argv)
    args.viewport = tuple(int(x) for x in args.size.split("x"))
    server = None
    if not args.url:
        server = RunningServer({"data_root": MRICRON, "limits": {"max_sessions": args.max_sessions}})
        args.url, http = server.url, server.http
    else:
        http = args.url.replace("ws://", "http://").replace("wss://", "https://").rsplit("/ws", 1)[0]
    out_dir = args.out or tempfile.mkdtemp(prefix="raystream-load-")
    os.makedirs(out_dir, exist_ok=True)
    samples, stop = [], threading.Event()
    sampler = threading.Thread(target=sample_metrics, args=(http, stop, samples), daemon=True)
    sampler.start()
    try:
        clients, idle, elapsed, window = asyncio.run(run_load(args))
    finally:
        stop.set()
        sampler.join()
        alive = server.alive() if server else True
        code = server.stop()[0] if server else 0
    orbit = [c for c in clients if not c.slow]
    fps = [c.frames / elapsed for c in orbit]
    lat = [x for c in orbit for x in c.latency]
    # Memory and CPU while the load runs (not the connect phase, not after the clients left).
    samples = [s for s in samples if window[0] <= s[0] <= window[1]] or samples
    rss = [s[1] for s in samples]
    # Growth: the end against the steady state of the second quarter (the first holds the
    # scene load and tree builds).
    quarter = rss[len(rss) // 4:max(len(rss) // 4 + 1, len(rss) // 2)]
    cpu_cores = ((samples[-1][2] - samples[0][2]) / (samples[-1][0] - samples[0][0])) if len(samples) > 1 else float("nan")
    report = {
        "clients": args.clients, "slow_readers": args.slow, "idle": args.idle, "seconds": round(elapsed, 1),
        "viewport": list(args.viewport), "camera_rate_hz": args.rate, "scene": args.scene,
        "per_client": [{"client": c.index, "slow": c.slow, "frames": c.frames, "fps": round(c.frames / elapsed, 2),
                        "latency_p50_ms": pct(c.latency, 50), "latency_p95_ms": pct(c.latency, 95),
                        "latency_p99_ms": pct(c.latency, 99), "errors": len(c.errors), "bytes": c.bytes,
                        "closed_early": c.closed_early} for c in clients],
        "fps_median": statistics.median(fps) if fps else 0.0,
        "fps_min": min(fps) if fps else 0.0,
        "fairness": (min(fps) / statistics.median(fps)) if fps and statistics.median(fps) > 0 else 0.0,
        "latency_ms": {"p50": pct(lat, 50), "p95": pct(lat, 95), "p99": pct(lat, 99)},
        "errors": sum(len(c.errors) for c in clients),
        "closed_early": sum(1 for c in clients if c.closed_early),
        "idle_ok": sum(1 for r in idle if r is True), "idle_failed": [r for r in idle if r is not True][:5],
        "rss_mb": {"start": rss[0] / 1e6 if rss else None, "peak": max(rss) / 1e6 if rss else None,
                   "end": rss[-1] / 1e6 if rss else None},
        "rss_growth": (rss[-1] / statistics.median(quarter) - 1.0) if quarter else None,
        "cpu_cores": cpu_cores,
        # Idle connections alone (--clients 0 --slow 0): resident bytes each, from the rise
        # over the first sample while they are held.
        "bytes_per_idle_connection": ((statistics.median(rss[len(rss) // 2:]) - rss[0]) / args.idle)
        if args.idle and not clients and len(rss) > 2 else None,
        "server_alive": alive, "server_exit": code,
        "out": out_dir,
    }
    with open(os.path.join(out_dir, "load.json"), "w") as f:
        json.dump(report, f, indent=1)
    plot(samples, clients, elapsed, os.path.join(out_dir, "load.png"))
    print(f"| clients | slow | idle | s | fps median | fps min | fairness | latency p50/p95/p99 ms | errors | "
          f"RSS start/peak/end MB | RSS growth | CPU cores |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    r = report
    print(f"| {r['clients']} | {r['slow_readers']} | {r['idle']} ({r['idle_ok']} ok) | {r['seconds']} | "
          f"{r['fps_median']:.2f} | {r['fps_min']:.2f} | {r['fairness']:.2f} | "
          f"{r['latency_ms']['p50']:.0f} / {r['latency_ms']['p95']:.0f} / {r['latency_ms']['p99']:.0f} | {r['errors']} | "
          f"{r['rss_mb']['start']:.0f} / {r['rss_mb']['peak']:.0f} / {r['rss_mb']['end']:.0f} | "
          f"{100 * r['rss_growth']:.1f} % | {r['cpu_cores']:.2f} |")
    print(f"load: results in {out_dir} (load.json, load.png)")
    return report


if __name__ == "__main__":
    main()
