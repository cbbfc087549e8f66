#!/usr/bin/env python3
"""Two raystream builds side by side on the same bench configurations, interleaved.

    /usr/bin/python3 tests/bench/ab.py --a OLD/bin/raystream --b build/bin/raystream \\
        [--rounds 3] [--frames 20] [--threads 2] [--config "NAME=bench args" ...] [--tets]

For regressions and for the price of a change: each round runs every configuration with A
then B (`raystream bench --json --threads T`, median frame time after a warm-up frame), so a
slow phase of a shared machine hits both (on 2 cores `--threads 1` is the steadier: one
core left for everything else); the table gives per build the median over the
rounds of the per-run medians, the ratio B / A, and the spread (max / min over rounds).
`--tets` adds the gen:tetcube:6 configurations of every tet mode. Also prints whether the
builds' rays and lost rays agree (they should unless the change meant to alter images).
"""
import argparse
import json
import shlex
import statistics
import subprocess
import sys

TETS = [("tet opaque", "--data gen:tetcube:6 --mode opaque"),
        ("tet opaque + mesh edges", "--data gen:tetcube:6 --mode opaque --mesh-edges"),
        ("tet iso 0.9", "--data gen:tetcube:6 --mode iso --iso 0.9"),
        ("tet semi-iso-above 0.9", "--data gen:tetcube:6 --mode semi-iso-above --iso 0.9"),
        ("tet volume", "--data gen:tetcube:6 --mode volume"),
        ("tet MIP", "--data gen:tetcube:6 --mode mip"),
        ("tet x-ray", "--data gen:tetcube:6 --mode xray")]


def bench(binary, args, frames, threads):
    cmd = [binary, "bench", "--json", "--threads", str(threads), "--frames", str(frames)] + shlex.split(args)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True, help="raystream binary A (the baseline)")
    ap.add_argument("--b", required=True, help="raystream binary B")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--config", action="append", default=[], help="NAME=bench arguments")
    ap.add_argument("--tets", action="store_true", help="the gen:tetcube:6 configurations of every tet mode")
    a = ap.parse_args()
    configs = [tuple(c.split("=", 1)) for c in a.config] + (TETS if a.tets else [])
    if not configs:
        ap.error("no configurations: give --config or --tets")
    times = {name: {"a": [], "b": []} for name, _ in configs}
    last = {}
    for r in range(a.rounds):
        for name, args in configs:
            for side, binary in (("a", a.a), ("b", a.b)):
                j = bench(binary, args, a.frames, a.threads)
                times[name][side].append(j["ms_per_frame_median"])
                last[(name, side)] = j
                print(f"  round {r + 1} {name} {side}: {j['ms_per_frame_median']:.1f} ms", file=sys.stderr)
    print("| configuration | A ms/frame | B ms/frame | B / A | spread A | spread B | rays equal | lost rays A / B |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, _ in configs:
        ta, tb = times[name]["a"], times[name]["b"]
        ma, mb = statistics.median(ta), statistics.median(tb)
        ja, jb = last[(name, "a")], last[(name, "b")]
        rays = ja.get("rays_per_frame") == jb.get("rays_per_frame") if "rays_per_frame" in ja else "n/a"
        print(f"| {name} | {ma:.1f} | {mb:.1f} | {mb / ma:.3f} | {max(ta) / min(ta):.2f} | {max(tb) / min(tb):.2f} "
              f"| {rays} | {ja.get('lost_rays', 'n/a')} / {jb.get('lost_rays', 'n/a')} |")


if __name__ == "__main__":
    main()
