#!/usr/bin/env python3
"""Grid volume rendering benchmarks of the DVR issue (thesis 3.15 protocol: 512x512, orbit).

    /usr/bin/python3 tests/bench/dvr_bench.py [--bin build/bin/raystream] [--frames 20]
        [--plot tests/bench/plots/dvr_step_sweep.png] [--quick]

Runs `raystream bench --json` on ch2better (and the AAL atlas with ch2 for labels) for
  1. DVR with the default (histogram) and the brain transfer function, skipping by the
     max / min-max trees against the flat march without a tree (accel none);
  2. the speed-against-error sweep over the sampling step (0.25 .. 2 cells) for the brain
     TF and a sharp one (a narrow opacity peak: where the step matters);
  3. x-ray and average intensity with and without skipping;
  4. label volumes: the atlas alone (label colours) and label + intensity (ch2 opacity);
  5. time-series playback: one step vs the next step every frame.
Errors are against the double-precision reference at an 8x finer step (frame 0). Prints
markdown tables, writes the sweep as JSON and a PNG (PIL) next to the plot path. Results
are recorded with the machine in tests/bench/RESULTS.md.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)  # plot_util
MRICRON = "/usr/share/mricron/templates"
CH2BETTER = os.path.join(MRICRON, "ch2better.nii.gz")
BRAIN_TF = os.path.join(HERE, "brain_tf.json")
SHARP_TF = os.path.join(HERE, "sharp_tf.json")


def bench(binary, frames, *args, reference=True):
    cmd = [binary, "bench", "--frames", str(frames), "--json", *args]
    if reference:
        cmd += ["--reference", "--reference-frames", "1"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"dvr_bench: {' '.join(cmd)} failed: {p.stderr}")
    b = json.loads(p.stdout)
    b["cmd"] = " ".join(["raystream"] + [a for a in cmd[1:] if a != "--json"])
    return b


def ms(b):
    return b["ms_per_frame_median"]


def err(b, key, fmt):
    e = b.get("error")
    return format(e[key], fmt) if e else ""


STEPS = (0.25, 0.5, 1.0, 2.0)


def step_sweep(run, brain, steps=STEPS, tfs=None):
    """The sampling-step sweep: run(*args) -> bench JSON (with the reference error).
    Returns rows (tf name, integration, step, bench JSON) and the plot series
    {"TF integration": [(ms, psnr, step)]}. sweeps.py runs it too."""
    rows, series = [], {}
    for tf_name, tf in tfs or (("brain_tf.json", BRAIN_TF), ("sharp_tf.json", SHARP_TF)):
        for integration in ("sampled", "preintegrated"):
            for step in steps:
                extra = ["--preintegrated"] if integration == "preintegrated" else []
                b = run(*brain, "--tf", tf, "--step", str(step), *extra)
                series.setdefault(f"{tf_name} {integration}", []).append((ms(b), b["error"]["psnr_db"], step))
                rows.append((tf_name, integration, step, b))
    return rows, series


def step_panel(series, title):
    """PSNR over ms/frame, one line per TF x integration, points labelled by step."""
    from plot_util import Panel, Series
    p = Panel(title, "ms / frame", "PSNR dB vs 8x finer reference")
    for label, v in series.items():
        p.add(Series(label, [(x, y, f"{s:g}") for x, y, s in v], sort=True, dashed="preintegrated" in label))
    p.hline(40, "target 40 dB")
    return p


def plot(series, path):
    from plot_util import save
    save(path, [step_panel(series, "DVR on ch2better: sampling step (labels: step in cells)")],
         "Grid volume rendering: speed against error over the sampling step",
         "512x512, 2 threads, thesis 3.15 orbit; PSNR of the 8-bit colour vs the double reference at an 8x finer step",
         panel_size=(900, 560))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(HERE, "..", "..", "build", "bin", "raystream"))
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--plot", default=os.path.join(HERE, "plots", "dvr_step_sweep.png"))
    ap.add_argument("--quick", action="store_true", help="small viewport and few frames (a smoke run)")
    a = ap.parse_args()
    if not os.path.exists(CH2BETTER):
        sys.exit("dvr_bench: needs mricron-data (apt-get install mricron-data)")
    frames = 3 if a.quick else a.frames
    size = ["--size", "128x128"] if a.quick else []
    brain = ["--data", CH2BETTER, "--mode", "dvr", *size]

    print("## DVR: skipping vs the flat march\n")
    print("| TF | accel | ms/frame | fps | PSNR dB | RMSE | reference ms |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for tf_name, tf in (("default (histogram)", []), ("brain_tf.json", ["--tf", BRAIN_TF])):
        for accel in ("max-opt", "minmax-opt", "none"):
            b = bench(a.bin, frames, *brain, *tf, "--accel", accel, reference=accel != "minmax-opt")
            print(f"| {tf_name} | {accel} | {ms(b):.1f} | {1000 / ms(b):.2f} | {err(b, 'psnr_db', '.1f')} "
                  f"| {err(b, 'rmse', '.3f')} | {err(b, 'reference_ms_per_frame', '.0f')} |")
            sys.stdout.flush()

    print("\n## Speed against error over the sampling step\n")
    print("| TF | integration | step (cells) | ms/frame | PSNR dB | RMSE | max abs |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    rows, series = step_sweep(lambda *args: bench(a.bin, frames, *args), brain)
    for tf_name, integration, step, b in rows:
        e = b["error"]
        print(f"| {tf_name} | {integration} | {step:g} | {ms(b):.1f} | {e['psnr_db']:.1f} | {e['rmse']:.3f} "
              f"| {e['max_abs']:g} |")
    sys.stdout.flush()
    base = os.path.splitext(a.plot)[0]
    with open(base + ".json", "w") as f:
        json.dump(series, f, indent=1)
    plot(series, a.plot)

    print("\n## X-ray and average intensity\n")
    print("| mode | accel | ms/frame | PSNR dB |")
    print("| --- | --- | --- | --- |")
    for mode in ("xray", "average"):
        for accel in ("max-opt", "none"):
            b = bench(a.bin, frames, "--data", CH2BETTER, "--mode", mode, "--accel", accel, *size,
                      reference=accel == "max-opt")
            print(f"| {mode} | {accel} | {ms(b):.1f} | {err(b, 'psnr_db', '.1f')} |")

    print("\n## Label volumes (AAL atlas, 116 regions; with ch2 intensity)\n")
    print("| data | labels | accel | ms/frame | PSNR dB | tree |")
    print("| --- | --- | --- | --- | --- | --- |")
    every = ",".join(str(i) for i in range(1, 117))
    half = ",".join(str(i) for i in range(1, 117, 2))
    for name, args in (("aal (label_opacity 0.3)", ["--data", os.path.join(MRICRON, "aal.nii.gz"), "--label-opacity", "0.3"]),
                       ("ch2 + aal (label + intensity)", ["--data", os.path.join(MRICRON, "ch2.nii.gz"), "--label-data",
                                                          os.path.join(MRICRON, "aal.nii.gz")])):
        for labels, lname in ((every, "1..116"), (half, "odd (left hemisphere)")):
            for accel in ("bitmask", "none"):
                b = bench(a.bin, frames, *args, "--mode", "dvr", "--labels", labels, "--accel", accel, *size,
                          reference=accel == "bitmask")
                print(f"| {name} | {lname} | {accel} | {ms(b):.1f} | {err(b, 'psnr_db', '.1f')} "
                      f"| {b.get('accel_bytes', 0) / 1e6:.1f} MB |")

    print("\n## Time-series playback (gen:marschner-lobb:128:steps=8, next step every frame)\n")
    print("| mode | one step ms/frame | --play ms/frame | accel bytes per step |")
    print("| --- | --- | --- | --- |")
    for mode, extra in (("dvr", []), ("iso", ["--iso", "0.5"])):
        one = bench(a.bin, 24 if not a.quick else 3, "--data", "gen:marschner-lobb:128:steps=8", "--mode", mode, *extra,
                    *size, reference=False)
        play = bench(a.bin, 24 if not a.quick else 3, "--data", "gen:marschner-lobb:128:steps=8", "--mode", mode, *extra,
                     *size, "--play", reference=False)
        print(f"| {mode} | {ms(one):.1f} | {ms(play):.1f} | {play.get('accel_bytes_per_step', 0) / 1e6:.1f} MB |")


if __name__ == "__main__":
    main()
