#!/usr/bin/env python3
"""An out-of-core volume (issue 19) as a user of the server sees it: open, first image,
an orbit under a frame budget, refinement at rest, memory. Starts `raystream serve` on the
bricked sidecar's folder with a brick cache of --budget-mb, connects over WebSocket and:

  open     the scene (iso at --iso, or --mode): time to `opened`, trees built (0: stored)
  first    set_camera: time to the first frame (drawn from what is resident)
  orbit    --frames cameras around the volume sent at --rate Hz, the server's stream budget
           at --target-fps: frames received per second while moving, their render_ms and the
           brick levels they drew
  rest     the last camera kept: time until a full frame lacks no brick (or until the server
           stops refining: nothing more fits), bricks read, bytes read
  memory   the server's peak RSS (/metrics, polled every 0.25 s) against the cache budget

    tests/bench/out_of_core_bench.py --bin build/bin/raystream --data /big/huge.json --budget-mb 4096
    tests/bench/out_of_core_bench.py ... --drop-caches   # cold: sync; echo 3 > /proc/sys/vm/drop_caches first (root)

Prints one JSON object. Needs the raystream Python package (build/pyenv).
"""
import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="build/bin/raystream")
    ap.add_argument("--data", required=True, help="a bricked sidecar (raystream convert --bricked)")
    ap.add_argument("--budget-mb", type=int, default=4096)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--mode", default="iso")
    ap.add_argument("--iso", type=float, default=50.0)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rate", type=float, default=20.0, help="cameras per second during the orbit")
    ap.add_argument("--target-fps", type=float, default=15.0)
    ap.add_argument("--brick-pixels", type=float, default=1.0)
    ap.add_argument("--rest-limit", type=float, default=300.0, help="seconds to wait for the refinement")
    ap.add_argument("--distance", type=float, default=None,
                    help="camera distance in bounding-box diagonals (default: the server's view of the whole volume)")
    ap.add_argument("--drop-caches", action="store_true")
    a = ap.parse_args()
    os.environ["RAYSTREAM_BIN"] = os.path.abspath(a.bin)
    from server_fixture import RunningServer
    from raystream import RaystreamClient, orbit_modelview

    if a.drop_caches:
        subprocess.run(["sync"], check=True)
        with open("/proc/sys/vm/drop_caches", "w") as f:
            f.write("3\n")
    root, name = os.path.split(os.path.abspath(a.data))
    t_start = time.monotonic()
    server = RunningServer({"data_root": root, "brick_cache_mb": a.budget_mb,
                            "stream": {"target_fps": a.target_fps}})
    t_server = time.monotonic() - t_start
    peak = {"rss": 0.0, "cache": 0.0}
    stop = threading.Event()

    def poll():
        while not stop.is_set():
            try:
                m = server.metrics()
                peak["rss"] = max(peak["rss"], m.get("raystream_process_resident_bytes", 0.0))
                peak["cache"] = max(peak["cache"], m.get("raystream_brick_cache_bytes", 0.0))
            except Exception:
                pass
            time.sleep(0.25)

    poller = threading.Thread(target=poll, daemon=True)
    poller.start()
    out = {"data": a.data, "budget_mb": a.budget_mb, "size": a.size, "mode": a.mode, "brick_pixels": a.brick_pixels,
           "distance": a.distance, "server_start_s": t_server}

    async def go():
        async with RaystreamClient(server.url, max_size=1 << 28) as c:
            await c.hello()
            obj = {"data": name, "mode": a.mode, "brick_pixels": a.brick_pixels}
            if a.mode in ("iso", "semi-iso-below", "semi-iso-above"):
                obj["iso"] = a.iso
            t0 = time.monotonic()
            start = len(c.messages)
            scene = {"objects": [obj]}
            if a.distance is not None:
                scene["camera"] = {"view_direction": [-1.0, 0.35, 0.3], "up": [0, 0, 1], "fov_y_deg": 45,
                                   "distance": a.distance}
            opened = await c.open(scene, (a.size, a.size))
            out["open_s"] = time.monotonic() - t0
            built = [m for m in c.messages[start:] if m.get("type") == "progress" and m.get("fraction") == 1
                     and m.get("stage") == "build"]
            out["trees_built_at_open"] = built[-1].get("trees_built") if built else None
            cam = opened["camera"]
            t0 = time.monotonic()
            await c.set_camera(cam["modelview"], cam["projection"], (a.size, a.size), 1)
            f = await c.read_frame(timeout=120)
            out["first_frame_s"] = time.monotonic() - t0
            out["open_and_first_frame_s"] = out["open_s"] + out["first_frame_s"]
            out["first_frame"] = {"render_ms": f.header["render_ms"], "quality": f.header["quality"],
                                  "bricks": f.header.get("bricks")}
            # The orbit: cameras at a fixed rate, frames read as they come.
            frames = []
            seq = 1
            t0 = time.monotonic()
            period = 1.0 / a.rate

            async def reader():
                while True:
                    fr = await c.read_frame(timeout=120)
                    frames.append((time.monotonic(), fr.header))
                    if fr.header["seq"] == a.frames + 1 and fr.header["quality"] == "full":
                        return

            task = asyncio.create_task(reader())
            for i in range(a.frames):
                seq += 1
                mv = orbit_modelview(opened, 360.0 * (i + 1) / a.frames)
                await c.set_camera(mv, cam["projection"], (a.size, a.size), seq)
                await asyncio.sleep(max(0.0, t0 + (i + 1) * period - time.monotonic()))
            t_moved = time.monotonic()
            moving = [h for (t, h) in frames if t <= t_moved]
            out["orbit"] = {"seconds": t_moved - t0, "cameras": a.frames, "frames": len(moving),
                            "fps": len(moving) / (t_moved - t0),
                            "render_ms_median": statistics.median([h["render_ms"] for h in moving]) if moving else None,
                            "scale_median": statistics.median([h["scale"] for h in moving]) if moving else None,
                            "levels": sorted({(h["bricks"]["finest_level"], h["bricks"]["coarsest_level"]) for h in moving}),
                            "missing_median": statistics.median([h["bricks"]["missing"] for h in moving]) if moving else None,
                            # the server's estimate of each frame's error against full quality (RMS, fraction of 255)
                            "estimated_error_median": statistics.median([h["estimated_error"] for h in moving]) if moving else None}
            # At rest: until a full frame lacks nothing, or nothing came for 5 s (settled).
            t_rest = time.monotonic()
            last = None
            while time.monotonic() - t_rest < a.rest_limit:
                if frames and frames[-1][1]["seq"] == seq and frames[-1][1]["quality"] == "full":
                    last = frames[-1][1]
                    if last["bricks"]["missing"] == 0:
                        break
                if task.done():
                    try:
                        fr = await c.read_frame(timeout=5.0)
                        frames.append((time.monotonic(), fr.header))
                        continue
                    except asyncio.TimeoutError:
                        break
                await asyncio.sleep(0.05)
            if not task.done():
                task.cancel()
            out["rest"] = {"seconds": (frames[-1][0] if frames else time.monotonic()) - t_rest,
                           "frames": sum(1 for (t, h) in frames if t > t_rest),
                           "last": {k: last[k] for k in ("quality", "render_ms", "scale", "bricks")} if last else None}

    try:
        asyncio.run(go())
    finally:
        time.sleep(0.5)
        stop.set()
        poller.join()
        out["peak_rss_bytes"] = peak["rss"]
        out["peak_cache_bytes"] = peak["cache"]
        out["budget_bytes"] = a.budget_mb << 20
        server.stop()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
