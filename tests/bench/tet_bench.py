#!/usr/bin/env python3
"""The tet mesh benchmark set of the tet issue (thesis 4.8 protocol: 512x512, 50 frames orbiting).

    /usr/bin/python3 tests/bench/tet_bench.py [--bin build/bin/raystream] [--frames 50]
        [--max-q 7] [--mesh-size 0.05] [--plot tests/bench/plots/tet_scaling.png] [--quick]

Runs `raystream bench --json` for
  1. scaling: gen:tetcube:Q for Q = 1..max-q, modes opaque, iso (accelerated), volume (no
     early termination: every ray through the whole mesh), with the lost rays of volume;
  2. at Q = 6 (1.31 M tets): every mode, viewport sizes, SIMD (8, 4 wide) vs single rays,
     1 vs 2 threads, deformation (update time, speed after a twist), reference errors;
  3. a real mesh made with gmsh (tests/data/make_tet_mesh.py, the bracket with regions).
Prints markdown tables and draws the scaling plot (log-log, PIL). Results are recorded
with the machine in tests/bench/RESULTS.md.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def bench(binary, data, mode, frames, *extra):
    cmd = [binary, "bench", "--data", data, "--mode", mode, "--frames", str(frames), "--json", *extra]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"tet_bench: {' '.join(cmd)} failed: {p.stderr}")
    b = json.loads(p.stdout)
    b["cmd"] = " ".join(["raystream"] + [a for a in cmd[1:] if a != "--json"])
    return b


def err_text(b):
    e = b.get("error")
    if not e:
        return ""
    return f"mismatch {e['hit_mismatch_frac']:.4f}, depth p99.9 {e['depth_err_p999']:.1e}, PSNR {e['psnr_db']:.1f} dB"


def plot(points, path, title):
    """points: {label: [(tets, ms)]}; log-log with O(log n) and O(n^1/3) guides."""
    from PIL import Image, ImageDraw
    w, h, m = 900, 560, 70
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    xs = [x for v in points.values() for x, _ in v]
    ys = [y for v in points.values() for _, y in v]
    x0, x1 = math.log10(min(xs)) - 0.1, math.log10(max(xs)) + 0.1
    y0, y1 = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))

    def px(x, y):
        return (m + (math.log10(x) - x0) / (x1 - x0) * (w - 2 * m),
                h - m - (math.log10(y) - y0) / (y1 - y0) * (h - 2 * m))

    d.rectangle([m, m, w - m, h - m], outline="black")
    for e in range(int(math.floor(x0)), int(math.ceil(x1)) + 1):
        if x0 <= e <= x1:
            X, _ = px(10 ** e, 10 ** y0)
            d.line([X, m, X, h - m], fill=(220, 220, 220))
            d.text((X - 12, h - m + 6), f"1e{e}", fill="black")
    for e in range(y0, y1 + 1):
        _, Y = px(10 ** x0, 10 ** e)
        d.line([m, Y, w - m, Y], fill=(220, 220, 220))
        d.text((10, Y - 6), f"{10 ** e:g} ms", fill="black")
    colors = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189)]
    for i, (label, v) in enumerate(points.items()):
        c = colors[i % len(colors)]
        pts = [px(x, y) for x, y in sorted(v)]
        d.line(pts, fill=c, width=3)
        for X, Y in pts:
            d.ellipse([X - 4, Y - 4, X + 4, Y + 4], fill=c)
        d.text((m + 10, m + 10 + 16 * i), label, fill=c)
    # Guides through the Q = 4 point of a series: O(n^(1/3)) (volume) and O(log n) (surfaces).
    for label, kind in (("volume (no early termination)", "cbrt"), ("opaque", "log")):
        v = sorted(points.get(label, []))
        if len(v) < 4:
            continue
        x4, y4 = v[3]
        f = (lambda x: y4 * (x / x4) ** (1 / 3)) if kind == "cbrt" else (lambda x: y4 * math.log(x) / math.log(x4))
        gx = [10 ** (x0 + (x1 - x0) * k / 60) for k in range(61)]
        gp = [px(x, f(x)) for x in gx if f(x) > 0 and y0 <= math.log10(f(x)) <= y1]
        for k in range(0, len(gp) - 1, 2):
            d.line([gp[k], gp[k + 1]], fill=(120, 120, 120), width=1)
        if gp:
            d.text((gp[-1][0] - 90, gp[-1][1] - 14), "O(n^1/3)" if kind == "cbrt" else "O(log n)", fill=(90, 90, 90))
    d.text((w // 2 - 120, h - 30), "tets (log)   |   " + title, fill="black")
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    img.save(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="build/bin/raystream")
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--max-q", type=int, default=7)
    ap.add_argument("--mesh-size", default="0.05", help="gmsh target edge length of the bracket")
    ap.add_argument("--plot", default=os.path.join(HERE, "plots", "tet_scaling.png"))
    ap.add_argument("--quick", action="store_true", help="10 frames, Q <= 5, smaller mesh")
    ap.add_argument("--replot", metavar="JSON", help="only redraw the plot from a saved series")
    args = ap.parse_args()
    if args.replot:
        with open(args.replot) as f:
            plot({k: [tuple(p) for p in v] for k, v in json.load(f).items()}, args.plot,
                 "ms per 512x512 frame, gen:tetcube:Q")
        return
    frames = 10 if args.quick else args.frames
    max_q = min(args.max_q, 5) if args.quick else args.max_q
    b = args.bin

    print("## Scaling with mesh size (512x512, 2 threads, 8-wide packets)\n")
    print("| Q | tets | opaque ms | iso ms | volume ms (no early termination) | volume lost rays | build s | accel B/tet |")
    print("|---|---|---|---|---|---|---|---|")
    series = {"opaque": [], "iso": [], "volume (no early termination)": []}
    for q in range(1, max_q + 1):
        data = f"gen:tetcube:{q}"
        fq = frames if q < 7 else max(5, frames // 5)
        o = bench(b, data, "opaque", fq)
        i = bench(b, data, "iso", fq, "--iso", "0.9")
        v = bench(b, data, "volume", fq, "--no-early-termination")
        series["opaque"].append((o["tets"], o["ms_per_frame_median"]))
        series["iso"].append((i["tets"], i["ms_per_frame_median"]))
        series["volume (no early termination)"].append((v["tets"], v["ms_per_frame_median"]))
        print(f"| {q} | {o['tets']} | {o['ms_per_frame_median']:.1f} | {i['ms_per_frame_median']:.1f} | "
              f"{v['ms_per_frame_median']:.1f} | {v['lost_rays']} | {o['build_s']:.2f} | {o['accel_bytes_per_tet']:.1f} |")
        sys.stdout.flush()
    with open(os.path.splitext(args.plot)[0] + ".json", "w") as f:
        json.dump(series, f, indent=1)
    plot(series, args.plot, "ms per 512x512 frame, gen:tetcube:Q")
    print(f"\nplot: {os.path.relpath(args.plot)}\n")

    q6 = f"gen:tetcube:{min(6, max_q)}"
    print(f"## Every mode on {q6} (512x512, 2 threads)\n")
    print("| mode | renderer | ms/frame | fps | Mrays/s | error vs reference | command |")
    print("|---|---|---|---|---|---|---|")
    modes = [("opaque", []), ("iso", ["--iso", "0.9"]), ("semi-iso-above", ["--iso", "1.2"]),
             ("semi-iso-below", ["--iso", "0.6"]), ("volume", []), ("volume", ["--no-early-termination"]),
             ("mip", []), ("xray", []), ("opaque", ["--mesh-edges"]), ("iso", ["--iso", "0.9", "--shadows"])]
    for mode, extra in modes:
        r = bench(b, q6, mode, frames, "--reference", "--reference-frames", "2", *extra)
        label = mode + (" " + " ".join(extra) if extra else "")
        print(f"| {label} | {r['renderer']} | {r['ms_per_frame_median']:.1f} | {r['fps']:.2f} | "
              f"{r['mrays_per_s']:.2f} | {err_text(r)} | `{r['cmd']}` |")
        sys.stdout.flush()

    print(f"\n## Viewport, SIMD width and threads on {q6}\n")
    print("| mode | size | packet | threads | ms/frame | fps | speed-up |")
    print("|---|---|---|---|---|---|---|")
    for mode, extra in [("opaque", []), ("iso", ["--iso", "0.9"]), ("volume", ["--no-early-termination"])]:
        single = None
        for size, packet, threads in [("512x512", 1, 2), ("512x512", 4, 2), ("512x512", 8, 2), ("512x512", 8, 1),
                                      ("256x256", 8, 2), ("1024x1024", 8, 2)]:
            fr = frames if size != "1024x1024" else max(5, frames // 5)
            r = bench(b, q6, mode, fr, "--size", size, "--packet", str(packet), "--threads", str(threads), *extra)
            ms = r["ms_per_frame_median"]
            if size == "512x512" and packet == 1:
                single = ms
            note = ""
            if size == "512x512" and threads == 2 and packet > 1 and single:
                note = f"{single / ms:.2f}x over single rays"
            if size == "512x512" and threads == 1:
                note = "1 thread"
            print(f"| {mode} | {size} | {packet} | {threads} | {ms:.1f} | {r['fps']:.2f} | {note} |")
            sys.stdout.flush()

    print(f"\n## Deformation on {q6} (a quarter twist and a bend, O(n) update, no rebuild)\n")
    print("| mode | update ms | ns/tet | rebuild s | ms/frame before | after | slowdown |")
    print("|---|---|---|---|---|---|---|")
    for mode, extra in [("opaque", []), ("iso", ["--iso", "0.9"]), ("volume", ["--no-early-termination"])]:
        r = bench(b, q6, mode, frames, "--deform", *extra)
        d = r["deform"]
        print(f"| {mode} | {1e3 * d['update_s']:.1f} | {d['update_ns_per_tet']:.0f} | {d['rebuild_s']:.2f} | "
              f"{r['ms_per_frame_median']:.1f} | {d['ms_per_frame_median']:.1f} | {d['slowdown']:.2f}x |")
        sys.stdout.flush()

    size = "0.09" if args.quick else args.mesh_size
    with tempfile.TemporaryDirectory(prefix="raystream-tet-bench-") as tmp:
        mesh = os.path.join(tmp, "bracket.vtu")
        subprocess.run(["/usr/bin/python3", os.path.join(HERE, "..", "data", "make_tet_mesh.py"), mesh,
                        "--size", size], check=True, capture_output=True)
        print(f"\n## Real mesh: gmsh bracket (make_tet_mesh.py --size {size})\n")
        print("| mode | tets | ms/frame | fps | accel B/tet | rendering B/tet | total B/tet | lost rays | error vs reference |")
        print("|---|---|---|---|---|---|---|---|---|")
        for mode, extra in [("opaque", []), ("iso", ["--iso", "2.0"]), ("volume", ["--no-early-termination"]),
                            ("mip", []), ("opaque", ["--labels", "1"])]:
            r = bench(b, mesh, mode, frames, "--reference", "--reference-frames", "1", *extra)
            label = mode + (" " + " ".join(extra) if extra else "")
            print(f"| {label} | {r['tets']} | {r['ms_per_frame_median']:.1f} | {r['fps']:.2f} | "
                  f"{r['accel_bytes_per_tet']:.1f} | {r['render_bytes_per_tet']:.1f} | {r['total_bytes_per_tet']:.1f} | "
                  f"{r.get('lost_rays', '')} | {err_text(r)} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
