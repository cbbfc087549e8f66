#!/usr/bin/env python3
"""A strongly graded rectilinear grid as legacy binary VTK (RECTILINEAR_GRID), the hard case
of issue 23: planes geometric along x (ratio R), a sinusoidal perturbation along y, uniform
along z; point field "distance" = the distance to a point off the centre (iso d: a sphere
that crosses cells of every size).

  /usr/bin/python3 tests/data/make_graded_grid.py OUT.vtk [--dims 97x81x61] [--ratio 1.03]
"""
import argparse

import numpy as np


def planes(dims, ratio):
    nx, ny, nz = dims
    gx = np.cumsum(np.concatenate([[0.0], ratio ** np.arange(nx - 1)]))
    x = -1.0 + 2.0 * gx / gx[-1]
    u = np.linspace(-1.0, 1.0, ny)
    h = 2.0 / (ny - 1)
    y = u + 0.35 * h * np.sin(3.0 * np.pi * u)  # stays monotonic: |dy/du| >= 1 - 0.35 * 3 * pi * h / 2 > 0
    z = np.linspace(-1.0, 1.0, nz)
    return x, y, z


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out")
    ap.add_argument("--dims", default="97x81x61")
    ap.add_argument("--ratio", type=float, default=1.03)
    args = ap.parse_args()
    dims = [int(v) for v in args.dims.split("x")]
    x, y, z = planes(dims, args.ratio)
    assert np.all(np.diff(y) > 0)
    zz, yy, xx = np.meshgrid(z, y, x, indexing="ij")  # x fastest, as VTK stores points
    d = np.sqrt((xx - 0.13) ** 2 + (yy + 0.07) ** 2 + (zz - 0.05) ** 2).astype(">f4")
    with open(args.out, "wb") as f:
        f.write(b"# vtk DataFile Version 3.0\ngraded rectilinear grid (raystream issue 23)\nBINARY\n")
        f.write(f"DATASET RECTILINEAR_GRID\nDIMENSIONS {dims[0]} {dims[1]} {dims[2]}\n".encode())
        for axis, c in zip("XYZ", (x, y, z)):
            f.write(f"{axis}_COORDINATES {len(c)} double\n".encode())
            f.write(np.asarray(c, dtype=">f8").tobytes())
            f.write(b"\n")
        f.write(f"POINT_DATA {d.size}\nSCALARS distance float 1\nLOOKUP_TABLE default\n".encode())
        f.write(d.tobytes())
        f.write(b"\n")


if __name__ == "__main__":
    main()
