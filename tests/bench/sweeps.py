#!/usr/bin/env python3
"""Speed-against-error sweeps (issue 8): one command, a markdown table and a PNG per sweep.

    /usr/bin/python3 tests/bench/sweeps.py [--bin build/bin/raystream] [--quick] [--only NAME,...]
        [--repeat N]

Sweeps (NAME): each point is `raystream bench --json` (thesis 3.15 orbit, 2 threads; medians
after a warm-up frame) or `raystream bench-encode --json`, with the error against the
double-precision reference renderer (worst of the compared frames):
  mip        MIP grey levels: exact, 256, 128, 32 (thesis 3.17) on ch2better
  screen     thresholded screen interpolation (thesis 5.7.4.2): thresholds 0 (off) .. 64 on
             ch2better iso 50 and gen:tetcube:6 opaque / iso 0.9; rays per frame, error vs the
             full render and vs the reference
  scale      progressive resolution scale K = 1..4 (the server's coarse frames use 2):
             render at (W/K)x(H/K), enlarge by pixel replication, error at full size
  packet     single rays vs 2x2 vs 4x2 packets (speed; the error must not change)
  encode     colour encodings and JPEG quality, depth quantization and compression: bytes,
             encode ms, PSNR, depth error and wrong depth merges (default scene, tet mesh)
  precision  the float fast paths vs the double reference with the data moved to origin
             0, 1e3, 1e5, 1e6, 1e8 (grids: gen:marschner-lobb:64, tets: gen:tetcube:6:origin=)
  volume     grid DVR sampling step x integration (tests/bench/dvr_bench.py's sweep, at
             256x256), early ray termination on/off for grid and tet volume rendering (tets
             also with tests/bench/opaque_tet_tf.json, dense enough for termination to trigger;
             tets integrate exactly per tet: there is no step to sweep)
The default scene's data and iso (configs/scenes/default.json: ch2better, iso 50) with the
bench protocol's camera and headlight. Writes tests/bench/plots/sweep_<name>.{png,json}.
About 13-15 minutes on 2 cores with --repeat 3; --quick (128x128, 3 frames, fewer points, tetcube:5) a few.
--repeat N runs every timed orbit N times (the first with the reference) and keeps the
fastest median: on a shared machine other jobs only ever slow a run down (about N times
the timing part). Reference frames are cached for the run (bench --reference-cache), so
points that differ only in what the reference ignores share them.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import plot_util as pu  # noqa: E402
import dvr_bench  # noqa: E402

CH2 = "/usr/share/mricron/templates/ch2better.nii.gz"
SWEEPS = ("mip", "screen", "scale", "packet", "encode", "precision", "volume")


def machine():
    model, cores = "unknown", "?"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "Model name":
                model = value.strip()
            elif key.strip() == "CPU(s)":
                cores = value.strip()
    except OSError:
        pass
    return f"{model}, {cores} cores"


class Ctx:
    def __init__(self, a):
        self.bin = a.bin
        self.quick = a.quick
        self.size = (128, 128) if a.quick else (512, 512)
        self.frames = 3 if a.quick else 20
        self.refs = 1 if a.quick else 2
        self.tet = "gen:tetcube:5" if a.quick else "gen:tetcube:6"
        self.repeat = a.repeat
        self.machine = machine()
        self.plots = os.path.join(HERE, "plots")
        self.commands = []
        # Reference frames are rendered once per data set, mode and camera set, and reused by
        # the points that differ only in what the reference ignores (bench --reference-cache).
        self.cache = tempfile.mkdtemp(prefix="raystream-sweeps-")

    def size_arg(self, size=None):
        w, h = size or self.size
        return f"{w}x{h}"

    def bench(self, *args, frames=None, refs=None, size=None, reference=True):
        cmd = [self.bin, "bench", "--threads", "2", "--frames", str(frames or self.frames), "--size",
               self.size_arg(size), "--json", *args]
        plain = list(cmd)
        if reference:
            cmd += ["--reference", "--reference-frames", str(refs or self.refs), "--reference-cache", self.cache]
        b = self.run(cmd)
        # --repeat: the orbit again without the reference; the fastest run's median counts
        # (on a shared machine the others' load only ever slows a run down).
        runs = [b]
        for _ in range(self.repeat - 1):
            runs.append(self.run(plain, record=False))
        if len(runs) > 1:
            best = min(runs, key=ms)
            b["ms_runs"] = [ms(r) for r in runs]
            for key in ("ms_per_frame_median", "ms_per_frame_max", "fps", "mrays_per_s"):
                b[key] = best[key]
            b["ms_per_frame_min"] = min(r["ms_per_frame_min"] for r in runs)
        return b

    def run(self, cmd, record=True):
        t = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr.strip()}")
        b = json.loads(p.stdout)
        shown = "raystream " + " ".join(a for a in cmd[1:] if a != "--json").replace(" --reference-cache " + self.cache, "")
        if record:
            self.commands.append(shown)
        if isinstance(b, dict):
            b["cmd"] = shown
        print(f"  [{time.time() - t:5.1f} s] {shown}", file=sys.stderr, flush=True)
        return b

    def subtitle(self, extra=""):
        w, h = self.size
        s = f"{w}x{h}, 2 threads, thesis 3.15 orbit ({self.frames} frames, medians), {self.machine}"
        return s + ("; " + extra if extra else "")

    def save(self, name, panels, title, subtitle, data, **kw):
        path = os.path.join(self.plots, f"sweep_{name}.png")
        pu.save(path, panels, title, subtitle, **kw)
        with open(os.path.join(self.plots, f"sweep_{name}.json"), "w") as f:
            json.dump(data, f, indent=1)
        print(f"\nPlot: tests/bench/plots/sweep_{name}.png (points: sweep_{name}.json)")


def table(headers, rows):
    print("| " + " | ".join(headers) + " |")
    print("| " + " | ".join("---" for _ in headers) + " |")
    for r in rows:
        print("| " + " | ".join(str(c) for c in r) + " |")
    sys.stdout.flush()


def ms(b):
    return b["ms_per_frame_median"]


def ms_min(b):
    return f"{b['ms_per_frame_min']:.1f}"


def psnr(e):
    return "identical" if e["psnr_db"] >= 99 else f"{e['psnr_db']:.1f}"


def f3(v):
    return f"{v:.3g}"


def grid_iso():
    return ("grid iso 50 (ch2better)", ["--data", CH2, "--mode", "iso", "--iso", "50"])


def tet_configs(ctx):
    q = ctx.tet.split(":")[-1]
    return [(f"tet opaque (tetcube:{q})", ["--data", ctx.tet, "--mode", "opaque"]),
            (f"tet iso 0.9 (tetcube:{q})", ["--data", ctx.tet, "--mode", "iso", "--iso", "0.9"])]


# ---------------------------------------------------------------------------------------
def sweep_mip(ctx):
    print("\n### MIP grey levels (thesis 3.17): ch2better\n")
    levels = (0, 32) if ctx.quick else (0, 256, 128, 32)
    rows, pts = [], []
    for n in levels:
        b = ctx.bench("--data", CH2, "--mode", "mip", "--mip-levels", str(n))
        e = b["error"]
        name = "exact" if n == 0 else str(n)
        rows.append((name, b["renderer"], f"{ms(b):.1f}", ms_min(b), f"{100 * e['value_mean_abs']:.3f}",
                     f"{100 * e['rmse']:.3f}", f"{100 * e['max_abs']:.2f}", psnr(e), f"{e['hit_mismatch_frac']:.4f}",
                     f"{e['reference_ms_per_frame']:.0f}"))
        pts.append((ms(b), 100 * e["rmse"], 100 * e["max_abs"], e["psnr_db"], name))
    table(["grey levels", "renderer", "ms/frame", "min ms", "value mean abs % of range", "value RMSE %", "value max abs %",
           "colour PSNR dB", "hit mismatch", "reference ms"], rows)
    a = pu.Panel("value error vs reference (% of the value range)", "ms / frame", "value error %", ylog=True)
    a.add(pu.Series("RMSE", [(x, r, n) for x, r, _, _, n in pts], sort=True))
    a.add(pu.Series("max abs", [(x, m, n) for x, _, m, _, n in pts], sort=True, dashed=True))
    b = pu.Panel("colour (8-bit grey) vs reference", "ms / frame", "PSNR dB")
    b.add(pu.Series("MIP, ch2better", [(x, p, n) for x, _, _, p, n in pts], sort=True))
    ctx.save("mip", [a, b], "MIP grey levels: speed against error (labels: grey levels)", ctx.subtitle(), pts)


def sweep_screen(ctx):
    print("\n### Thresholded screen interpolation (thesis 5.7.4.2)\n")
    thresholds = (0, 8, 64) if ctx.quick else (0, 2, 4, 8, 16, 32, 64)
    w, h = ctx.size
    rows, data = [], {}
    single = ("grid iso 50, single rays (--packet 1)", grid_iso()[1] + ["--packet", "1"])
    for label, args in [grid_iso(), single] + tet_configs(ctx):
        base = None
        for t in thresholds:
            b = ctx.bench(*args, "--screen-interpolation", str(t))
            e = b["error"]
            f = b.get("error_vs_full")
            base = base or b
            rays = b["rays_per_frame"]
            interp = b.get("interpolated_pixels_per_frame", 0.0)
            rows.append((label, "off" if t == 0 else t, f"{ms(b):.1f}", ms_min(b),
                         f"{ms(base) / ms(b):.2f}x", f"{rays / 1e3:.1f}k ({100 * rays / base['rays_per_frame']:.0f} %)",
                         f"{100 * interp / (w * h):.1f} %", psnr(f) if f else "identical", f"{f['max_abs']:g}" if f else "0",
                         f"{f['hit_mismatch_frac']:.4f}" if f else "0", psnr(e), f"{e['max_abs']:g}",
                         f"{e['hit_mismatch_frac']:.4f}"))
            data.setdefault(label, []).append({"threshold": t, "ms": ms(b), "rays_per_frame": rays,
                                               "rays_frac": rays / base["rays_per_frame"],
                                               "interpolated_frac": interp / (w * h),
                                               "psnr_vs_full": f["psnr_db"] if f else 99.0,
                                               "max_abs_vs_full": f["max_abs"] if f else 0.0,
                                               "psnr_vs_reference": e["psnr_db"], "max_abs_vs_reference": e["max_abs"]})
    table(["scene", "threshold", "ms/frame", "min ms", "speed-up", "rays/frame (of off)", "pixels interpolated",
           "PSNR vs full dB", "max abs vs full", "hit mismatch vs full", "PSNR vs reference dB", "max abs vs ref",
           "hit mismatch vs ref"], rows)
    a = pu.Panel("error vs the reference renderer", "ms / frame", "PSNR dB vs reference", xlog=True)
    b = pu.Panel("error vs the full render (no interpolation)", "rays per frame (% of full)", "PSNR dB vs full render",
                 note="off: identical to the full render (not drawn)")
    for label, v in data.items():
        lab = lambda p: "off" if p["threshold"] == 0 else str(p["threshold"])  # noqa: E731
        a.add(pu.Series(label, [(p["ms"], p["psnr_vs_reference"], lab(p)) for p in v]))
        b.add(pu.Series(label, [(100 * p["rays_frac"], p["psnr_vs_full"], lab(p)) for p in v if p["threshold"] > 0]))
    b.hline(40, "40 dB")
    ctx.save("screen", [a, b], "Screen interpolation: speed against error (labels: threshold, 8-bit units)",
             ctx.subtitle("4x4 blocks, corners cast first; blocks that fail the test are cast whole"), data)


def sweep_scale(ctx):
    print("\n### Progressive resolution scale (coarse frames: K = 2 while the camera moves)\n")
    scales = (1, 2) if ctx.quick else (1, 2, 3, 4)
    rows, data = [], {}
    for label, args in [grid_iso(), tet_configs(ctx)[0]]:
        base = None
        for k in scales:
            b = ctx.bench(*args, "--scale", str(k))
            base = base or b
            e, f = b["error"], b.get("error_vs_full")
            size = b.get("render_size", [b["width"], b["height"]])
            rows.append((label, k, f"{size[0]}x{size[1]}", f"{ms(b):.2f}", ms_min(b),
                         f"{ms(base) / ms(b):.2f}x", f"{b['rays_per_frame'] / 1e3:.1f}k",
                         psnr(f) if f else "identical", f"{f['hit_mismatch_frac']:.4f}" if f else "0", psnr(e),
                         f"{e['max_abs']:g}", f"{e['hit_mismatch_frac']:.4f}", f"{e['depth_err_p50']:.3g}"))
            data.setdefault(label, []).append({"scale": k, "ms": ms(b), "rays_per_frame": b["rays_per_frame"],
                                               "psnr_vs_full": f["psnr_db"] if f else 99.0,
                                               "psnr_vs_reference": e["psnr_db"],
                                               "hit_mismatch_vs_reference": e["hit_mismatch_frac"]})
    table(["scene", "K", "rendered", "ms/frame", "min ms", "speed-up", "rays/frame", "PSNR vs full dB",
           "hit mismatch vs full", "PSNR vs reference dB", "max abs vs ref", "hit mismatch vs ref",
           "depth err p50 vs ref (cells / edges)"], rows)
    a = pu.Panel("error vs the reference at full size", "ms / frame", "PSNR dB vs reference", xlog=True)
    b = pu.Panel("silhouette error: pixels hit in one, not the other", "ms / frame", "hit mismatch vs reference (%)",
                 xlog=True, ylog=True)
    for label, v in data.items():
        a.add(pu.Series(label, [(p["ms"], p["psnr_vs_reference"], f"K={p['scale']}") for p in v]))
        b.add(pu.Series(label, [(p["ms"], 100 * p["hit_mismatch_vs_reference"], f"K={p['scale']}") for p in v]))
    ctx.save("scale", [a, b], "Resolution scale: speed against error (render at 1/K, enlarge by pixel replication)",
             ctx.subtitle("errors at full size"), data)


def sweep_packet(ctx):
    print("\n### Packets: single rays vs 2x2 vs 4x2\n")
    packets = (1, 8) if ctx.quick else (1, 4, 8)
    rows, data = [], {}
    keys = ("hit_mismatch_frac", "depth_err_p50", "depth_err_p999", "rmse", "psnr_db", "max_abs", "value_mean_abs")
    for label, args in [grid_iso()] + tet_configs(ctx):
        base = None
        for n in packets:
            b = ctx.bench(*args, "--packet", str(n))
            base = base or b
            e = b["error"]
            same = all(e[k] == base["error"][k] for k in keys)
            rows.append((label, n, b["renderer"], f"{ms(b):.1f}", ms_min(b), f"{ms(base) / ms(b):.2f}x",
                         f"{e['hit_mismatch_frac']:.5f}", f"{e['depth_err_p999']:.3g}", f"{e['psnr_db']:.2f}",
                         f"{e['max_abs']:g}", "yes" if same else "NO"))
            data.setdefault(label, []).append({"packet": n, "ms": ms(b), "speedup": ms(base) / ms(b),
                                               "error": {k: e[k] for k in keys}, "error_same_as_single": same})
    table(["scene", "packet", "renderer", "ms/frame", "min ms", "speed-up over single rays", "hit mismatch",
           "depth err p99.9", "PSNR dB", "max abs", "error identical to single rays"], rows)
    a = pu.Panel("time per frame (the error vs the reference is in the table)", "rays per packet", "ms / frame",
                 xticks=[(n, f"{n}") for n in packets], xlim=(0, 9))
    for label, v in data.items():
        a.add(pu.Series(label, [(p["packet"], p["ms"], f"{p['speedup']:.2f}x") for p in v]))
    same = all(p["error_same_as_single"] for v in data.values() for p in v)
    ctx.save("packet", [a], "Packets: speed (labels: speed-up over single rays)",
             ctx.subtitle("errors vs reference " + ("identical for every width" if same else "DIFFER (see table)")),
             data, panel_size=(900, 520))


def encode_run(ctx, scene):
    w, h = (128, 128) if ctx.quick else (512, 512)
    return ctx.run([ctx.bin, "bench-encode", "--scene", scene, "--size", f"{w}x{h}", "--frames",
                    "2" if ctx.quick else "10", "--jpeg-qualities", "50,85" if ctx.quick else "30,50,70,85,95,100",
                    "--json"])


def sweep_encode(ctx):
    print("\n### Tile encodings: bytes, encode time, colour error, depth quantization and merges\n")
    tmp = tempfile.NamedTemporaryFile("w", suffix=".json", delete=False)
    json.dump({"objects": [{"data": ctx.tet, "mode": "opaque"}], "camera": {"view_direction": [-1.0, 0.35, 0.3],
                                                                              "up": [0, 0, 1]}}, tmp)
    tmp.close()
    scenes = [("default scene (ch2better iso 50)", "configs/scenes/default.json"),
              (f"{ctx.tet} opaque", tmp.name)]
    data = {}
    try:
        for label, scene in scenes:
            data[label] = encode_run(ctx, scene)
    finally:
        os.unlink(tmp.name)
    rows = []
    for label, r in data.items():
        for j in r["results"]:
            near = j.get("wrong_merge_near_frac")
            rows.append((label, j["encoding"], f"{j['bytes_per_frame'] / 1e3:.1f}", f"{j['encode_ms']:.2f}",
                         ("lossless" if j["psnr_db"] >= 99 else f"{j['psnr_db']:.2f}") if "psnr_db" in j else "",
                         f"{j['depth_err_p99_cells']:.2g} / {j['depth_err_max_cells']:.2g}" if near else "",
                         f"{100 * j['wrong_merge_frac']:.4f} %" if near else "",
                         ", ".join(f"{100 * near[k]:.3g} %" for k in ("1/1024", "1/256", "1/64")) if near else ""))
    table(["scene", "encoding", "kB/frame", "encode ms/frame (1 core)", "colour PSNR dB",
           "depth err p99 / max (cells)", "wrong merge (16 planes)", "wrong merge, surface 1/1024, 1/256, 1/64 cell away"],
          rows)
    lossy = [j["psnr_db"] for r in data.values() for j in r["results"] if "psnr_db" in j and j["psnr_db"] < 99]
    top = max(lossy) + 4 if lossy else 50  # lossless encodings are drawn here, labelled
    a = pu.Panel("colour: bytes against PSNR", "kB / frame", "colour PSNR dB", xlog=True,
                 ylim=(min(lossy) - 2 if lossy else 20, top + 3),
                 note=f"png and raw are lossless (drawn at {top:.0f} dB)")
    b = pu.Panel("depth: bytes against merge errors (surface 1/1024 cell away)", "kB / frame",
                 "wrong merges (% of tests)", xlog=True, ylog=True,
                 note="per depth encoding: none, zstd, deflate compression (bytes differ, errors do not)")
    for k, (label, r) in enumerate(data.items()):
        color = pu.COLORS[k]
        col = [j for j in r["results"] if "psnr_db" in j and j["encoding"].startswith(("jpeg", "png", "raw"))
               and "+" not in j["encoding"]]
        jpeg = [j for j in col if j["encoding"].startswith("jpeg")]
        a.add(pu.Series(label + " JPEG", [(j["bytes_per_frame"] / 1e3, j["psnr_db"], j["encoding"][4:]) for j in jpeg],
                        color=color, sort=True))
        a.add(pu.Series("", [(j["bytes_per_frame"] / 1e3, top if j["psnr_db"] >= 99 else j["psnr_db"], j["encoding"])
                             for j in col if not j["encoding"].startswith("jpeg")], color=color, line=False))
        for depth, dashed, line in (("u16", False, True), ("u24", True, True), ("f32", False, False)):
            # Labels (the compression) where the merge error is not 0; at 0 the legend tells.
            pts = [(j["bytes_per_frame"] / 1e3, 100 * j["wrong_merge_near_frac"]["1/1024"],
                    j["encoding"].split()[-1] if j["wrong_merge_near_frac"]["1/1024"] > 0 else "")
                   for j in r["results"] if j["encoding"].startswith(f"depth {depth}")]
            name = f"{label}: {depth}"
            b.add(pu.Series(name, pts, color=color, sort=True, dashed=dashed, line=line))
    w, h = (128, 128) if ctx.quick else (512, 512)
    ctx.save("encode", [a, b], "Tile encodings: bytes against error (labels: JPEG quality / compression)",
             f"{w}x{h}, 64-pixel tiles, every tile sent, encode on 1 core; each scene's own orbit; {ctx.machine}",
             data)


def sweep_precision(ctx):
    print("\n### Float fast paths vs the double reference, data moved away from the origin\n")
    origins = (0, 1e6) if ctx.quick else (0, 1e3, 1e5, 1e6, 1e8)
    q = ctx.tet.split(":")[-1]  # gen:tetcube:6 (quick: 5), as every other sweep
    configs = [("grid iso 0.5 (marschner-lobb:64)", "gen:marschner-lobb:64", ["--mode", "iso", "--iso", "0.5"]),
               (f"tet iso 0.9 (tetcube:{q})", f"gen:tetcube:{q}", ["--mode", "iso", "--iso", "0.9"]),
               (f"tet opaque (tetcube:{q})", f"gen:tetcube:{q}", ["--mode", "opaque"])]
    rows, data = [], {}
    for label, spec, args in configs:
        for o in origins:
            data_arg = spec if o == 0 else f"{spec}:origin={o:g}"
            b = ctx.bench("--data", data_arg, *args)
            e = b["error"]
            rows.append((label, f"{o:g}", b["renderer"], f"{ms(b):.1f}", f"{e['hit_mismatch_frac']:.5f}",
                         f"{e['depth_err_p50']:.3g}", f"{e['depth_err_p999']:.3g}", psnr(e), f"{e['max_abs']:g}"))
            data.setdefault(label, []).append({"origin": o, "ms": ms(b), "error": e})
    table(["data", "origin", "renderer", "ms/frame", "hit mismatch", "depth err p50", "depth err p99.9",
           "PSNR dB", "max abs"], rows)
    ticks = [(k, "0" if o == 0 else f"1e{round(math.log10(o))}") for k, o in enumerate(origins)]
    a = pu.Panel("depth error vs reference (grid: cells, tets: mean edges)", "data origin offset (every axis)",
                 "depth error p99.9", ylog=True, xticks=ticks, xlim=(-0.3, len(origins) - 0.7))
    psnrs = [p["error"]["psnr_db"] for v in data.values() for p in v]
    b = pu.Panel("colour vs reference", "data origin offset (every axis)", "PSNR dB", xticks=ticks,
                 xlim=(-0.3, len(origins) - 0.7), ylim=(min(psnrs) - 15, max(psnrs) + 3))  # room for the legend
    for label, v in data.items():
        a.add(pu.Series(label, [(k, p["error"]["depth_err_p999"]) for k, p in enumerate(v)]))
        b.add(pu.Series(label, [(k, p["error"]["psnr_db"]) for k, p in enumerate(v)]))
    ctx.save("precision", [a, b], "Float fast paths vs double reference with the data far from the origin",
             ctx.subtitle("no double fast path exists: the error growth only"), data)


def sweep_volume(ctx):
    print("\n### Volume rendering: sampling step and integration (grids), early termination (grids, tets)\n")
    dsize = (128, 128) if ctx.quick else (256, 256)
    dframes = 3 if ctx.quick else 10
    brain = ["--data", CH2, "--mode", "dvr"]
    steps = (0.5, 2.0) if ctx.quick else dvr_bench.STEPS
    tfs = (("brain_tf.json", dvr_bench.BRAIN_TF),) if ctx.quick else None
    rows, series = dvr_bench.step_sweep(lambda *args: ctx.bench(*args, frames=dframes, refs=1, size=dsize), brain,
                                        steps=steps, tfs=tfs)
    table(["TF", "integration", "step (cells)", "ms/frame", "PSNR dB", "RMSE", "max abs"],
          [(t, i, f"{s:g}", f"{ms(b):.1f}", f"{b['error']['psnr_db']:.1f}", f"{b['error']['rmse']:.3f}",
            f"{b['error']['max_abs']:g}") for t, i, s, b in rows])
    print()
    et_rows, et = [], {}
    for label, args, size in (("grid DVR brain_tf.json (ch2better)", brain + ["--tf", dvr_bench.BRAIN_TF], dsize),
                              (f"tet volume ({ctx.tet})", ["--data", ctx.tet, "--mode", "volume"], dsize),
                              (f"tet volume, opaque TF ({ctx.tet})",
                               ["--data", ctx.tet, "--mode", "volume", "--tf", os.path.join(HERE, "opaque_tet_tf.json")],
                               dsize)):
        for early in (True, False):
            b = ctx.bench(*args, *([] if early else ["--no-early-termination"]), frames=dframes, refs=1, size=size)
            e = b["error"]
            et_rows.append((label, "on" if early else "off", f"{ms(b):.1f}", psnr(e), f"{e['rmse']:.3f}",
                            f"{e['max_abs']:g}"))
            et.setdefault(label, []).append((ms(b), e["psnr_db"], "early term." if early else "to the end"))
    table(["volume", "early termination (opacity 0.995)", "ms/frame", "PSNR dB", "RMSE", "max abs"], et_rows)
    a = dvr_bench.step_panel(series, "grid DVR on ch2better: sampling step (labels: step in cells)")
    b = pu.Panel("early ray termination at opacity 0.995", "ms / frame", "PSNR dB vs reference", xlog=True)
    for label, v in et.items():
        b.add(pu.Series(label, v))
    w, h = dsize
    ctx.save("volume", [a, b], "Volume rendering: speed against error",
             f"{w}x{h}, 2 threads, {dframes} frames of the thesis orbit; grids vs the reference at an 8x finer step, "
             f"tets vs the double reference (exact per tet: no step to sweep); {ctx.machine}",
             {"step": series, "early_termination": et}, panel_size=(680, 480))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin", "raystream"))
    ap.add_argument("--quick", action="store_true", help="128x128, 3 frames, fewer points: a smoke run")
    ap.add_argument("--only", default="", help="comma-separated sweeps: " + ", ".join(SWEEPS))
    ap.add_argument("--repeat", type=int, default=1,
                    help="bench timings: run each point's orbit N times, keep the fastest median (shared machines)")
    a = ap.parse_args()
    a.bin = os.path.abspath(a.bin)
    only = [s for s in a.only.split(",") if s] or list(SWEEPS)
    bad = [s for s in only if s not in SWEEPS]
    if bad:
        sys.exit(f"sweeps: unknown sweep {', '.join(bad)} (one of {', '.join(SWEEPS)})")
    if not os.path.exists(CH2):
        sys.exit("sweeps: needs mricron-data (apt-get install mricron-data)")
    ctx = Ctx(a)
    start = time.time()
    print(f"## Speed against error sweeps{' (quick)' if a.quick else ''}\n")
    print(f"Machine: {ctx.machine}. Binary: {a.bin}. Timings: "
          + ("one run per point." if a.repeat == 1 else f"the fastest median of {a.repeat} runs per point."))
    failed = []
    for name in only:
        t = time.time()
        try:
            globals()["sweep_" + name](ctx)
        except RuntimeError as e:
            failed.append(name)
            print(f"\nsweep {name} FAILED: {e}")
        print(f"\n({name}: {time.time() - t:.0f} s)")
    print(f"\nTotal {time.time() - start:.0f} s.")
    shutil.rmtree(ctx.cache, ignore_errors=True)
    if failed:
        sys.exit(f"sweeps: failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
