#!/usr/bin/python3
"""Triangle surfaces and the casting mode (issue 18): speed against error, printed as the
tables of tests/bench/RESULTS.md ("Triangle surfaces and casting").

    /usr/bin/python3 tests/bench/surface_bench.py [--bin build/bin/raystream] [--work DIR] [--quick]

Makes its data in --work (default: a temporary folder) with tests/data/make_surface.py
(VTK's flying-edges surfaces of the ch2better MRI: about 1 M and 2.2 M triangles) and
tests/data/make_casting.py (the casting demo: a 235 k-triangle gmsh mold over a synthetic
filling simulation), then runs `raystream bench` on each case:

  surfaces  mode opaque at 512x512 (thesis protocol: 50 frames orbiting), with and without
            shadows, coloured by a point field; --reference on 3 frames: depth error in scene
            diagonals, hit mismatch, colour PSNR; build_s (corner normals + Embree's BVH)
  casting   mode casting, one time step and --play (the next step every frame), all regions
            and the hottest third switched off; the reference at 128x128 on 3 frames
  4D        thesis 5.6.5: --play with the camera standing (--still) and orbiting, each with
            the cached first pass and without it (--no-pass-cache); runs interleaved, three
            of each, medians of their per-frame medians; the ratio is the speed-up per step
            (the cached frames equal the recomputed ones bit for bit: render_tests
            SurfaceKernels.CastingCachedFirstPassEqualsRecomputing)

Medians of one run each; compare only numbers of one run (the machine is shared).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def bench(binary, *args):
    p = subprocess.run([binary, "bench", *args, "--json"], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("raystream bench %s failed:\n%s" % (" ".join(args), p.stderr))
    return json.loads(p.stdout)


def row(name, j):
    e = j.get("error", {})
    def f(k, fmt="%.2g"):
        return fmt % e[k] if k in e else ""
    return "| %s | %s | %.3f | %.1f | %.1f | %s | %s | %s | %s |" % (
        name, j.get("triangles", ""), j["build_s"], j["fps"], j["ms_per_frame_median"],
        f("depth_err_p999"), f("depth_err_max"), f("hit_mismatch_frac"), f("psnr_db", "%.1f"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin", "raystream"))
    ap.add_argument("--work")
    ap.add_argument("--quick", action="store_true", help="smaller data and fewer frames")
    args = ap.parse_args()
    work = args.work or tempfile.mkdtemp(prefix="raystream-surface-bench-")
    os.makedirs(work, exist_ok=True)
    py = "/usr/bin/python3"
    surfaces = [("brain", 0.68), ("brain2", 1.0)] if not args.quick else [("brain", 0.3)]
    for name, resample in surfaces:
        path = os.path.join(work, name + ".vtp")
        if not os.path.exists(path):
            subprocess.run([py, os.path.join(ROOT, "tests", "data", "make_surface.py"), path, "--resample",
                            str(resample)], check=True, capture_output=True)
    casting = os.path.join(work, "casting")
    if not os.path.exists(os.path.join(casting, "sim.raw.json")):
        subprocess.run([py, os.path.join(ROOT, "tests", "data", "make_casting.py"), casting] +
                       (["--size", "1.2"] if args.quick else []), check=True, capture_output=True)
    frames = "10" if args.quick else "50"
    print("| case | triangles | build_s | fps | ms median | depth p99.9 (diag) | depth max (diag) | hit mismatch | PSNR dB |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, _ in surfaces:
        path = os.path.join(work, name + ".vtp")
        ref = ["--reference", "--reference-frames", "3"]
        print(row(name + " opaque", bench(args.bin, "--data", path, "--mode", "opaque", "--frames", frames, *ref)))
        print(row(name + " opaque, field wave", bench(args.bin, "--data", path, "--mode", "opaque", "--field", "wave",
                                                      "--frames", frames)))
        print(row(name + " opaque + shadows", bench(args.bin, "--data", path, "--mode", "opaque", "--shadows",
                                                    "--frames", frames, *ref)))
        for packet in ("1", "4"):
            print(row(name + " opaque, packet " + packet, bench(args.bin, "--data", path, "--mode", "opaque",
                                                                "--packet", packet, "--frames", frames)))
    mold, sim = os.path.join(casting, "mold.stl"), os.path.join(casting, "sim.raw.json")
    cast = ["--data", mold, "--mode", "casting", "--color-data", sim, "--metal-field", "fill", "--metal-iso", "127.5",
            "--color-field", "temperature", "--window", "1000,1420"]
    print(row("casting step 16", bench(args.bin, *cast, "--time", "16", "--frames", frames)))
    print(row("casting step 16, hottest third off", bench(args.bin, *cast, "--time", "16", "--frames", frames,
                                                          "--value-regions", ",".join(str(b) for b in range(21)))))
    print(row("casting --play (24 steps)", bench(args.bin, *cast, "--play", "--frames", "48")))
    print(row("casting step 16, 128x128 vs reference", bench(args.bin, *cast, "--time", "16", "--size", "128x128",
                                                             "--frames", "12", "--reference", "--reference-frames", "3")))
    print("\n| 4D animation (24 steps, 48 frames) | ms per step, cached | ms per step, both passes | speed-up | cache MB | reused rays per frame |")
    print("| --- | --- | --- | --- | --- | --- |")
    for camera, extra in (("camera standing (--still)", ["--still"]), ("camera orbiting", [])):
        runs = {"cache": [], "none": []}
        last = None
        for _ in range(1 if args.quick else 3):
            for key, flags in (("cache", []), ("none", ["--no-pass-cache"])):
                j = bench(args.bin, *cast, "--play", "--frames", "48", *extra, *flags)
                runs[key].append(j["ms_per_frame_median"])
                if key == "cache":
                    last = j
        c, n = sorted(runs["cache"])[len(runs["cache"]) // 2], sorted(runs["none"])[len(runs["none"]) // 2]
        print("| %s | %.1f | %.1f | %.2f | %.1f | %.0f |" % (camera, c, n, n / c, last["pass_cache_bytes"] / 2**20,
                                                            last["pass_cache_reused_rays_per_frame"]))
    j = bench(args.bin, *cast, "--time", "16", "--frames", "1")
    print("\ncpu: %s, kernels %s, %s threads" % (j["cpu"], j["isa"], j["threads"]))


if __name__ == "__main__":
    main()
