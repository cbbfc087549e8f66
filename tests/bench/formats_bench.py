#!/usr/bin/env python3
"""How fast the readers of issue 19 read a volume: one smooth uint16 field of N^3 points
written by each format's own writer (zarr: blosc-lz4 with shuffle and zstd, 64^3 chunks;
h5py: chunked gzip + shuffle and contiguous; tifffile: a multi-page TIFF; a raw file), then
read by `raystream convert IN OUT.json --no-trees --json` (its read_s: open + decode into
memory, median of --repeat runs). Every read is also checked against the array written.

    tests/bench/formats_bench.py --bin build/bin/raystream --size 512 --repeat 3

Prints one JSON line per format and a Markdown table. Needs python3-zarr, python3-h5py,
python3-tifffile (the test group of docker/packages.txt); uses a temporary folder.
"""
import argparse
import json
import os
import statistics
import subprocess
import tempfile

import numpy as np


def volume(n):
    z, y, x = np.meshgrid(*(np.linspace(0, 1, n, dtype=np.float32),) * 3, indexing="ij")
    v = 30000 + 20000 * np.sin(7 * x) * np.cos(5 * y) * np.sin(3 * z + x)
    return v.astype(np.uint16)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="build/bin/raystream")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    import h5py
    import tifffile
    import zarr
    from numcodecs import Blosc, Zstd

    v = volume(a.size)
    rows = []
    with tempfile.TemporaryDirectory(prefix="raystream-formats-bench-") as d:
        files = {}
        files["zarr blosc-lz4 shuffle"] = os.path.join(d, "lz4.zarr")
        zarr.array(v, chunks=(64, 64, 64), compressor=Blosc(cname="lz4", clevel=5, shuffle=Blosc.SHUFFLE),
                   store=files["zarr blosc-lz4 shuffle"])
        files["zarr zstd"] = os.path.join(d, "zstd.zarr")
        zarr.array(v, chunks=(64, 64, 64), compressor=Zstd(level=3), store=files["zarr zstd"])
        files["hdf5 chunked gzip+shuffle"] = os.path.join(d, "gzip.h5")
        with h5py.File(files["hdf5 chunked gzip+shuffle"], "w") as f:
            f.create_dataset("v", data=v, chunks=(64, 64, 64), compression="gzip", compression_opts=4, shuffle=True)
        files["hdf5 contiguous (mapped)"] = os.path.join(d, "plain.h5")
        with h5py.File(files["hdf5 contiguous (mapped)"], "w") as f:
            f.create_dataset("v", data=v)
        files["tiff multi-page"] = os.path.join(d, "stack.tif")
        tifffile.imwrite(files["tiff multi-page"], v)
        files["raw + sidecar (mapped)"] = os.path.join(d, "raw.json")
        v.tofile(os.path.join(d, "raw"))
        json.dump({"file": "raw", "dims": [a.size] * 3, "type": "uint16"}, open(files["raw + sidecar (mapped)"], "w"))
        for name, path in files.items():
            size = sum(os.path.getsize(os.path.join(r, f)) for r, _, fs in os.walk(path) for f in fs) \
                if os.path.isdir(path) else os.path.getsize(path)
            if path.endswith("raw.json"):
                size += os.path.getsize(os.path.join(d, "raw"))
            times = []
            for i in range(a.repeat):
                out = os.path.join(d, "out.json")
                p = subprocess.run([a.bin, "convert", path, out, "--no-trees", "--json"], capture_output=True, text=True, check=True)
                times.append(json.loads(p.stdout)["read_s"])
            got = np.fromfile(os.path.join(d, "out.raw"), np.uint16).reshape(v.shape)
            assert np.array_equal(got, v), name
            t = statistics.median(times)
            row = {"format": name, "file_mb": size / 1e6, "read_s": t, "mpoints_per_s": v.size / t / 1e6,
                   "runs": times}
            rows.append(row)
            print(json.dumps(row))
    print(f"\n| {a.size}^3 uint16 | file | read (median of {a.repeat}) | M points/s |\n| --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['format']} | {r['file_mb']:.0f} MB | {r['read_s']:.2f} s | {r['mpoints_per_s']:.0f} |")


if __name__ == "__main__":
    main()
