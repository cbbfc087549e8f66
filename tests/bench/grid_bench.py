#!/usr/bin/env python3
"""The grid kd-tree benchmark set of the implicit kd-tree issue (thesis 3.15 protocol).

Runs `raystream bench --json` for every measured configuration on ch2better (and the aal
atlas for labels) and prints one markdown table: speed, build time, memory and, where
asked, the error against the reference renderer.

    python3 tests/bench/grid_bench.py [--bin build/bin/raystream] [--frames 50] [--quick]

Results are recorded by hand, with the machine, in tests/bench/RESULTS.md.
"""
import argparse
import json
import subprocess

CH2 = "/usr/share/mricron/templates/ch2better.nii.gz"
AAL = "/usr/share/mricron/templates/aal.nii.gz"

RUNS = [
    # (label, data, extra args, compare with reference)
    ("iso none (DDA)", CH2, ["--mode", "iso", "--iso", "50", "--accel", "none"], False),
    ("iso minmax-opt 4x2 packets", CH2, ["--mode", "iso", "--iso", "50"], True),
    ("iso minmax-opt 2x2 packets", CH2, ["--mode", "iso", "--iso", "50", "--packet", "4"], False),
    ("iso minmax-opt single rays", CH2, ["--mode", "iso", "--iso", "50", "--packet", "1"], False),
    ("iso minmax (2x memory)", CH2, ["--mode", "iso", "--iso", "50", "--accel", "minmax"], False),
    ("iso minmax-opt + shadows", CH2, ["--mode", "iso", "--iso", "50", "--shadows"], True),
    ("semi-iso-above none (DDA)", CH2, ["--mode", "semi-iso-above", "--iso", "50", "--accel", "none"], False),
    ("semi-iso-above max-opt", CH2, ["--mode", "semi-iso-above", "--iso", "50"], True),
    ("semi-iso-below minmax-opt", CH2, ["--mode", "semi-iso-below", "--iso", "50"], False),
    ("mip none (DDA)", CH2, ["--mode", "mip", "--accel", "none"], False),
    ("mip max-opt exact", CH2, ["--mode", "mip"], True),
    ("mip max-opt 256 levels", CH2, ["--mode", "mip", "--mip-levels", "256"], True),
    ("mip max-opt 128 levels", CH2, ["--mode", "mip", "--mip-levels", "128"], True),
    ("mip max-opt 32 levels", CH2, ["--mode", "mip", "--mip-levels", "32"], True),
    ("mip max-opt 32 levels, threshold 50", CH2, ["--mode", "mip", "--mip-levels", "32", "--mip-threshold", "50"], False),
    ("iso minmax-opt, upsampled 2x", CH2, ["--mode", "iso", "--iso", "50", "--upsample", "2"], False),
    ("mip max-opt 32 levels, upsampled 2x", CH2, ["--mode", "mip", "--mip-levels", "32", "--upsample", "2"], False),
    ("aal labels 37,38,41,42 bitmask", AAL, ["--mode", "iso", "--labels", "37,38,41,42"], False),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="build/bin/raystream")
    ap.add_argument("--frames", default="50")
    ap.add_argument("--reference-frames", default="5")
    ap.add_argument("--quick", action="store_true", help="10 frames, no reference")
    args = ap.parse_args()
    frames = "10" if args.quick else args.frames
    print("| run | renderer | ms/frame (median) | fps | Mrays/s | build s | accel / data | error vs reference (worst of compared frames) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, data, extra, reference in RUNS:
        cmd = [args.bin, "bench", "--data", data, "--frames", frames, "--json", *extra]
        if reference and not args.quick:
            cmd += ["--reference", "--reference-frames", args.reference_frames]
        b = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
        err = ""
        if "error" in b:
            e = b["error"]
            if b["mode"] == "mip":
                err = (f"mismatch {e['hit_mismatch_frac']:.2%}, value max {e['max_abs']:.2%} "
                       f"mean {e['value_mean_abs']:.3%} of range, PSNR {e['psnr_db']:.1f} dB")
            else:
                err = (f"mismatch {e['hit_mismatch_frac']:.3%}, depth p50 {e['depth_err_p50']:.1e} "
                       f"p99.9 {e['depth_err_p999']:.1e} cell, PSNR {e['psnr_db']:.1f} dB")
        print(f"| {label} | {b['renderer']} | {b['ms_per_frame_median']:.1f} | {b['fps']:.2f} | "
              f"{b['mrays_per_s']:.2f} | {b['build_s']:.3f} | {b['accel_to_data']:.2f} | {err} |", flush=True)


if __name__ == "__main__":
    main()
