#!/usr/bin/env python3
"""Accuracy on real data (issue 23): the fast paths against the double reference renderer
on every real data set the project benchmarks, as markdown tables for RESULTS.md.

    /usr/bin/python3 tests/bench/accuracy_bench.py [--bin after=build/bin/raystream]
        [--bin before=OLD/raystream ...] [--work DIR] [--quick]

Makes the data sets first (tests/data/make_tet_mesh.py, make_graded_grid.py; the 1.88 M tet
aneurysm takes about 4 minutes, --quick leaves it out) into --work (default: a temporary
folder, kept with --work). Iso modes: 512x512, the first 3 frames of the thesis orbit, depth
error p50 / p99 / p99.9 / max (cells or mean tet edges), hit mismatch, colour max_abs, the
split by where the pixels lie and the five worst pixels. Volume rendering of tet meshes:
lost rays (cracks) and real exits at concave edges over 8 frames. References are cached in
the work folder, so several binaries compare against the same reference frames.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CH2 = "/usr/share/mricron/templates/ch2better.nii.gz"
PY = "/usr/bin/python3"


def make_data(work, quick):
    mesh = os.path.join(ROOT, "tests", "data", "make_tet_mesh.py")
    meshes = {"bracket06.vtu": ["--size", "0.06"],
              "cavity04.vtu": ["--shape", "shell", "--jitter", "0.4", "--size", "0.04", "--field", "laplace"],
              "cavity.vtu": ["--shape", "shell", "--jitter", "0.4", "--field", "laplace"],
              "aneurysm.vtu": ["--shape", "aneurysm", "--field", "laplace"]}
    if not quick:
        meshes["aneurysm0285.vtu"] = ["--shape", "aneurysm", "--field", "laplace", "--size", "0.285"]
    for name, args in meshes.items():
        out = os.path.join(work, name)
        if not os.path.exists(out):
            print(f"making {name} ...", file=sys.stderr, flush=True)
            subprocess.run([PY, mesh, out, *args], check=True, capture_output=True)
    graded = os.path.join(work, "graded.vtk")
    if not os.path.exists(graded):
        subprocess.run([PY, os.path.join(ROOT, "tests", "data", "make_graded_grid.py"), graded], check=True,
                       capture_output=True)


def cases(work, quick):
    d = lambda n: os.path.join(work, n)
    iso = [("ch2better 301x370x316 (grid), iso 40", f"--data {CH2} --mode iso --iso 40"),
           ("graded grid 97x81x61, iso 0.6", f"--data {d('graded.vtk')} --mode iso --iso 0.6"),
           ("gen:tetcube:6 1.31 M tets, iso 0.9", "--data gen:tetcube:6 --mode iso --iso 0.9"),
           ("gmsh bracket 247 k tets, wave 0.5", f"--data {d('bracket06.vtu')} --field wave --mode iso --iso 0.5"),
           ("gmsh bracket 247 k tets, distance 2.0",
            f"--data {d('bracket06.vtu')} --field distance --mode iso --iso 2.0")]
    for v in ("0.5", "0.3", "0.7"):
        iso.append((f"aneurysm 66 k tets, potential {v}",
                    f"--data {d('aneurysm.vtu')} --field potential --mode iso --iso {v}"))
    if not quick:
        iso.append(("aneurysm 1.88 M tets, potential 0.5",
                    f"--data {d('aneurysm0285.vtu')} --field potential --mode iso --iso 0.5"))
    vol = [("jittered cavity 255 k tets", f"--data {d('cavity04.vtu')} --field potential --mode volume"),
           ("jittered cavity 29 k tets", f"--data {d('cavity.vtu')} --field potential --mode volume"),
           ("gmsh bracket 247 k tets", f"--data {d('bracket06.vtu')} --field wave --mode volume"),
           ("aneurysm 66 k tets", f"--data {d('aneurysm.vtu')} --field potential --mode volume"),
           ("gen:tetcube:5 164 k tets", "--data gen:tetcube:5 --mode volume")]
    return iso, vol


def bench(binary, args):
    p = subprocess.run([binary, "bench", *args.split(), "--json"], capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def g(x):
    return "%.2g" % x if x else "0"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", action="append", default=[], help="NAME=PATH of a raystream binary (repeatable)")
    ap.add_argument("--work", help="folder for the data sets and reference frames (default: temporary)")
    ap.add_argument("--quick", action="store_true", help="leave out the 1.88 M tet aneurysm")
    a = ap.parse_args()
    bins = [tuple(b.split("=", 1)) for b in a.bin] or [("after", os.path.join(ROOT, "build", "bin", "raystream"))]
    work = a.work or tempfile.mkdtemp(prefix="rs-accuracy-")
    os.makedirs(work, exist_ok=True)
    make_data(work, a.quick)
    cache = os.path.join(work, "refcache")
    os.makedirs(cache, exist_ok=True)
    iso, vol = cases(work, a.quick)
    print("| data set | build | hit mismatch | p50 | p99 | p99.9 | max | colour max_abs | worst 5 pixels |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, args in iso:
        for tag, b in bins:
            s = bench(b, args + f" --size 512x512 --frames 3 --reference --reference-frames 3 --reference-cache {cache}")
            e = s["error"]
            wp = ", ".join(f"{w['where']} {g(w['err'])}" for w in e.get("worst_pixels", [])) or "(not reported)"
            print(f"| {name} | {tag} | {g(e['hit_mismatch_frac'])} | {g(e['depth_err_p50'])} | "
                  f"{g(e['depth_err_p99'])} | **{g(e['depth_err_p999'])}** | {g(e['depth_err_max'])} | "
                  f"{e['max_abs']:.0f} | {wp} |", flush=True)
            if "depth_err_by_class" in e:
                bc = "; ".join(f"{k} {v['pixels']} px: p99.9 {g(v['p999'])}, max {g(v['max'])}"
                               for k, v in e["depth_err_by_class"].items())
                print(f"|  | {tag}, by class | {bc} | | | | | | |", flush=True)
    print()
    print("| data set | build | lost rays | real exits at concave edges | ms/frame (all cores) |")
    print("| --- | --- | --- | --- | --- |")
    for name, args in vol:
        for tag, b in bins:
            s = bench(b, args + " --size 512x512 --frames 8")
            print(f"| {name} | {tag} | {s['lost_rays']} | {s.get('concave_exits', 'n/a')} | "
                  f"{s['ms_per_frame_median']:.0f} |", flush=True)
    print(f"\n(data and references in {work})", file=sys.stderr)


if __name__ == "__main__":
    main()
