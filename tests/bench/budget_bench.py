#!/usr/bin/env python3
"""Frames under a time budget (issue 16), measured on the server's side of the wire.

For each mode, one client opens the default scene (the MRI brain) at 512 x 512, asks for
`target_fps` and orbits for --seconds (a camera every 1/60 s, as a dragging browser sends
them, 1 turn per 4 s) reading frames as they come; then, at rest, it asks for each sampled
budget frame's camera again at full quality and compares: the budget frame as the web client
shows it (colour upsampled bilinearly, lossless colour) against the full frame of the same
camera (PSNR and the estimated-error metric), beside the error the server estimated.
Also: frames/s while moving, rungs chosen, full quality after the last camera, one small
move after a pause, and the pyramid levels built (time, memory vs the finest level).

Usage: /usr/bin/python3 tests/bench/budget_bench.py [--modes iso,mip,volume] [--seconds 10]
                                                    [--fps 30] [--json out.json]
Environment: RAYSTREAM_BIN (default build/bin/raystream). Asserts nothing.
"""
import argparse
import asyncio
import json
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
from server_fixture import RunningServer  # noqa: E402
from raystream import RaystreamClient, orbit_modelview  # noqa: E402

SIZE = (512, 512)


def shown_error(coarse, full):
    """(error, PSNR dB) of a budget frame upsampled by nearest neighbour against the full frame."""
    h, w = full.rgba.shape[:2]
    ch, cw = coarse.rgba.shape[:2]
    ys = np.minimum(ch - 1, ((2 * np.arange(h) + 1) * ch) // (2 * h))
    xs = np.minimum(cw - 1, ((2 * np.arange(w) + 1) * cw) // (2 * w))
    up = coarse.rgba[ys][:, xs, :3].astype(np.float64)
    hit = np.isfinite(coarse.depth[ys][:, xs]) | np.isfinite(full.depth)
    d = (up - full.rgba[..., :3].astype(np.float64))[hit]
    rms = math.sqrt(float(np.mean(d ** 2))) if d.size else 0.0
    psnr = 99.0 if rms == 0 else 20 * math.log10(255.0 / rms)
    return rms / 255.0, psnr


def bilinear_error(coarse, full):
    """(the estimated-error metric of protocol.md, PSNR dB): the budget frame upsampled
    bilinearly (premultiplied colour, texel centres), as the client's linear filter shows it."""
    h, w = full.rgba.shape[:2]
    ch, cw = coarse.rgba.shape[:2]
    def axis(n, m):
        x = (np.arange(n) + 0.5) * m / n - 0.5
        i0 = np.clip(np.floor(x).astype(int), 0, m - 1)
        i1 = np.clip(i0 + 1, 0, m - 1)
        return i0, i1, np.clip(x - np.floor(x), 0, 1)
    y0, y1, fy = axis(h, ch)
    x0, x1, fx = axis(w, cw)
    c = coarse.rgba[..., :3].astype(np.float64)
    top = c[y0][:, x0] * (1 - fx)[None, :, None] + c[y0][:, x1] * fx[None, :, None]
    bot = c[y1][:, x0] * (1 - fx)[None, :, None] + c[y1][:, x1] * fx[None, :, None]
    up = top * (1 - fy)[:, None, None] + bot * fy[:, None, None]
    hit = np.isfinite(coarse.depth[np.minimum(ch - 1, ((2 * np.arange(h) + 1) * ch) // (2 * h))]
                      [:, np.minimum(cw - 1, ((2 * np.arange(w) + 1) * cw) // (2 * w))]) | np.isfinite(full.depth)
    d = (up - full.rgba[..., :3].astype(np.float64))[hit]
    rms = math.sqrt(float(np.mean(d ** 2))) if d.size else 0.0
    return rms / 255.0, (99.0 if rms == 0 else 20 * math.log10(255.0 / rms))


def camera_at(opened, t):
    """The thesis orbit about (1, 1, 0), one turn per 4 s."""
    return orbit_modelview(opened, (t / 4.0) % 1.0)


async def run_mode(url, mode, seconds, fps, samples):
    out = {"mode": mode}
    async with RaystreamClient(url) as c:
        await c.hello()
        opened = await c.open("default", SIZE)
        pr = opened["camera"]["projection"]
        if mode != "iso":
            await c.send({"type": "set_params", "mode": mode})
            await c.recv_json({"params"})
        await c.send({"type": "set_stream", "color": "raw", "depth": "f32", "target_fps": fps})
        await c.recv_json({"stream"})
        await c.set_camera(camera_at(opened, 0.0), pr, SIZE, 1)
        while (await c.read_frame()).header["quality"] != "full":
            pass
        frames, cams = [], {}
        done = asyncio.Event()

        async def reader():
            while not done.is_set() or not frames or frames[-1][1].header["quality"] != "full":
                f = await c.read_frame()
                frames.append((time.monotonic(), f))

        task = asyncio.create_task(reader())
        t0 = time.monotonic()
        seq = 1
        while time.monotonic() - t0 < seconds:
            seq += 1
            cams[seq] = camera_at(opened, time.monotonic() - t0)
            await c.set_camera(cams[seq], pr, SIZE, seq)
            await asyncio.sleep(1 / 60)
        t_last = time.monotonic()
        last_seq = seq
        done.set()
        await task
        moving = [f for t, f in frames if t <= t_last]
        out["frames_per_s_moving"] = len(moving) / (t_last - t0)
        out["cameras_sent"] = seq - 1
        out["render_ms_p50"] = statistics.median(f.header["render_ms"] for f in moving)
        rungs = {}
        for f in moving:
            rungs[f.header["scale"]] = rungs.get(f.header["scale"], 0) + 1
        out["scales"] = dict(sorted(rungs.items()))
        out["pyramid_levels"] = sorted({f.header["chosen"]["pyramid_level"] for f in moving})
        fulls = [t for t, f in frames if f.header["seq"] == last_seq and f.header["quality"] == "full"]
        out["full_after_last_camera_ms"] = 1000 * (fulls[0] - t_last) if fulls else None
        # Sampled budget frames against the full frame of the same camera.
        coarse = [f for f in moving if f.header["quality"] == "coarse" and f.header["seq"] in cams]
        step = max(1, len(coarse) // samples)
        picked = coarse[::step][:samples]
        await c.send({"type": "set_stream", "target_fps": 0})
        await c.recv_json({"stream"})
        rows = []
        for i, f in enumerate(picked):
            await c.set_camera(cams[f.header["seq"]], pr, SIZE, 100000 + i)
            full = await c.read_frame()
            err, psnr = bilinear_error(f, full)
            _, psnr_nearest = shown_error(f, full)
            rows.append({"scale": f.header["scale"], "estimated": f.header["estimated_error"],
                         "source": f.header["chosen"].get("error_source"), "measured": err, "psnr": psnr,
                         "psnr_nearest": psnr_nearest})
        out["samples"] = rows
        out["psnr_p50"] = statistics.median(r["psnr"] for r in rows) if rows else None
        out["psnr_min"] = min(r["psnr"] for r in rows) if rows else None
        out["psnr_nearest_p50"] = statistics.median(r["psnr_nearest"] for r in rows) if rows else None
        ratios = [r["estimated"] / r["measured"] for r in rows if r["measured"] > 0]
        out["estimated_over_measured_p50"] = statistics.median(ratios) if ratios else None
        out["estimated_over_measured_range"] = [min(ratios), max(ratios)] if ratios else None
        # One small move after a pause: to the first frame of the new camera, and to full.
        await c.send({"type": "set_stream", "target_fps": fps})
        await c.recv_json({"stream"})
        small, small_full = [], []
        base = 0.3
        for k in range(6):
            s0 = 200000 + 2 * k
            await c.set_camera(camera_at(opened, base), pr, SIZE, s0)
            while True:
                f = await c.read_frame()
                if f.header["seq"] == s0 and f.header["quality"] == "full":
                    break
            await asyncio.sleep(0.5)
            t = time.monotonic()
            await c.set_camera(camera_at(opened, base + 0.01), pr, SIZE, s0 + 1)
            first = None
            while True:
                f = await c.read_frame()
                if f.header["seq"] == s0 + 1:
                    first = first or time.monotonic()
                    if f.header["quality"] == "full":
                        break
            small.append(1000 * (first - t))
            small_full.append(1000 * (time.monotonic() - t))
            base += 0.02
        out["small_move_first_frame_ms_p50"] = statistics.median(small)
        out["small_move_full_ms_p50"] = statistics.median(small_full)
        await c.send({"type": "get_stats"})
        stats = await c.recv_json({"stats"})
        out["structures"] = stats["structures"]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--modes", default="iso,mip,volume")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--samples", type=int, default=12)
    ap.add_argument("--json")
    args = ap.parse_args()
    # The default config's stream settings (refine_after_ms, ...); target_fps from --fps.
    with open(os.path.join(HERE, "..", "..", "configs", "server.json")) as f:
        stream = json.load(f).get("stream", {})
    server = RunningServer({"data_root": "/usr/share/mricron/templates", "stream": stream})
    results = []
    try:
        for mode in args.modes.split(","):
            r = asyncio.run(run_mode(server.url, mode, args.seconds, args.fps, args.samples))
            results.append(r)
            print(f"\n== {mode}: target {args.fps:g} fps, 512x512, {args.seconds:g} s orbit (a camera every 1/60 s)")
            print(f"  frames/s while moving {r['frames_per_s_moving']:.1f} (render p50 {r['render_ms_p50']:.1f} ms), "
                  f"scales {r['scales']}, pyramid levels {r['pyramid_levels']}")
            print(f"  full quality {r['full_after_last_camera_ms']:.0f} ms after the last camera; small move: "
                  f"first frame {r['small_move_first_frame_ms_p50']:.0f} ms, full {r['small_move_full_ms_p50']:.0f} ms (p50)")
            print(f"  budget frames vs full frame of the same camera: PSNR p50 {r['psnr_p50']:.1f} dB, min "
                  f"{r['psnr_min']:.1f} dB (nearest-neighbour upsampling: p50 {r['psnr_nearest_p50']:.1f} dB); estimated / measured error p50 {r['estimated_over_measured_p50']:.2f} "
                  f"(range {r['estimated_over_measured_range'][0]:.2f}..{r['estimated_over_measured_range'][1]:.2f})")
        print("\n== pyramid levels and trees in the cache (shared by all sessions)")
        seen = {}
        for r in results:
            for s in r["structures"]:
                seen[s["name"]] = s
        for s in seen.values():
            print(f"  {s['bytes'] / 2**20:8.1f} MiB  {1000 * s['build_seconds']:7.1f} ms  {s['name']}")
    finally:
        server.stop()
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next((line.split(":", 1)[1].strip() for line in lscpu.splitlines() if line.startswith("Model name")), "?")
    print(f"\nmachine: {model}, {os.cpu_count()} cores")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": model, "cores": os.cpu_count(), "fps": args.fps, "results": results}, f, indent=1)


if __name__ == "__main__":
    main()
