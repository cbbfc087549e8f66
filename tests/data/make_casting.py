#!/usr/bin/python3
"""Writes the casting demo (issue 18, thesis ch. 5): a casting's mold surface meshed by gmsh and
a SYNTHETIC filling simulation on a rectilinear grid inside it. No public casting data set
exists (the thesis used MAGMASOFT results of industrial parts), so this stands in for one;
it is made to exercise what the casting framework shows, not to be physically right.

    /usr/bin/python3 tests/data/make_casting.py OUT_DIR [--size H] [--cell C] [--steps T]

Needs Debian's python3-gmsh and python3-numpy (run it with /usr/bin/python3). Writes:

  OUT_DIR/mold.stl   the part's boundary: gmsh's OpenCASCADE solid (a base plate with two
                     through holes, a hollow cylindrical boss, a rib, and a sprue on the
                     rib through which the metal is poured), its surface meshed with
                     target edge H (default 0.6 mm: about 235 k triangles in 7 s; 1.2 gives
                     60 k), binary STL, triangles oriented outwards
  OUT_DIR/sim.raw + OUT_DIR/sim.raw.json   the grid (raw volume with a JSON sidecar, the
                     format server/src/data/loaders/raw_loader.h reads) over the part's box
                     with spacing C (default 1.5 mm), T time steps (default 24), fields
                       fill         uint8, 255 = metal, 0 = air: the metal volume fraction
                                    of each grid point, advancing from the sprue
                       temperature  float32 (degrees C): 1420 at the front when the metal
                                    arrives, cooling with the time since it arrived and
                                    faster near the mold wall; 20 where there is no metal
                       velocity[0], velocity[1], velocity[2]
                                    float32 (mm/s): the flow, a vector field (the layout
                                    of a VTK vector array "velocity"): along the direction
                                    the front advances (the arrival time's gradient), 500
                                    mm/s at the front, slowing behind it; 0 in air

The filling: the metal reaches each point of the part at a time proportional to the
point's distance from the sprue's top through the part (a breadth-first search over the
grid's points inside the part), so the front runs down the sprue, along the rib and over
the plate. Three spherical air pockets in the thick parts of the plate and the boss are
never filled (trapped air: the inclusions the thesis' two-pass scheme shows correctly).
Step k shows the front at the fraction (k + 1) / T of the last arrival time; the fill of
points near the front ramps over one cell.
"""
import argparse
import collections
import json
import math
import os
import struct
import sys

import numpy as np

# The part, in mm: boxes (x0, y0, z0, dx, dy, dz) and z-aligned cylinders (cx, cy, z0, h, r).
BASE = (0.0, 0.0, 0.0, 120.0, 80.0, 16.0)
HOLES = [(96.0, 18.0, -1.0, 18.0, 7.0), (96.0, 62.0, -1.0, 18.0, 7.0)]
BOSS = (34.0, 40.0, 0.0, 46.0, 22.0)
BOSS_BORE = (34.0, 40.0, 8.0, 40.0, 11.0)
RIB = (56.0, 35.0, 16.0, 40.0, 10.0, 18.0)
SPRUE = (76.0, 40.0, 34.0, 22.0, 6.0)
POCKETS = [((100.0, 40.0, 8.0), 4.5), ((20.0, 62.0, 8.0), 4.0), ((34.0, 40.0, 4.0), 3.0)]


def in_box(p, b):
    x0, y0, z0, dx, dy, dz = b
    return (p[..., 0] >= x0) & (p[..., 0] <= x0 + dx) & (p[..., 1] >= y0) & (p[..., 1] <= y0 + dy) & \
        (p[..., 2] >= z0) & (p[..., 2] <= z0 + dz)


def in_cyl(p, c):
    cx, cy, z0, h, r = c
    return ((p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2 <= r * r) & (p[..., 2] >= z0) & (p[..., 2] <= z0 + h)


def inside(p):
    solid = in_box(p, BASE) | in_cyl(p, BOSS) | in_box(p, RIB) | in_cyl(p, SPRUE)
    for h in HOLES:
        solid &= ~in_cyl(p, h)
    solid &= ~in_cyl(p, BOSS_BORE)
    return solid


def mold(path, size):
    import gmsh
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("casting")
    occ = gmsh.model.occ
    part = [(3, occ.addBox(*BASE))]
    for c in (BOSS,):
        part = occ.fuse(part, [(3, occ.addCylinder(c[0], c[1], c[2], 0, 0, c[3], c[4]))])[0]
    part = occ.fuse(part, [(3, occ.addBox(*RIB))])[0]
    part = occ.fuse(part, [(3, occ.addCylinder(SPRUE[0], SPRUE[1], SPRUE[2], 0, 0, SPRUE[3], SPRUE[4]))])[0]
    for c in HOLES + [BOSS_BORE]:
        part = occ.cut(part, [(3, occ.addCylinder(c[0], c[1], c[2], 0, 0, c[3], c[4]))])[0]
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", size / 3)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 24)
    gmsh.model.mesh.generate(2)
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    pts = coords.reshape(-1, 3)
    index = {int(t): i for i, t in enumerate(node_tags)}
    tris = []
    for dim, tag in gmsh.model.getEntities(2):
        types, _, nodes = gmsh.model.mesh.getElements(dim, tag)
        for t, n in zip(types, nodes):
            if t == 2:  # 3-node triangle
                tris.append(np.array([index[int(v)] for v in n], dtype=np.int64).reshape(-1, 3))
    gmsh.finalize()
    tris = np.concatenate(tris)
    # Orient every triangle outwards: its normal points to where the part is not (a probe
    # a little off its centroid), as the renderer's enter / exit classification expects.
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    n = n / np.maximum(ln, 1e-30)[:, None]
    centre = (a + b + c) / 3.0
    probe_out = inside(centre + 0.05 * n)
    probe_in = inside(centre - 0.05 * n)
    flip = probe_out & ~probe_in
    tris[flip] = tris[flip][:, [0, 2, 1]]
    n[flip] = -n[flip]
    with open(path, "wb") as f:
        f.write(b"raystream casting demo mold (gmsh, synthetic)".ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        rec = np.zeros(len(tris), dtype=[("n", "<f4", 3), ("v", "<f4", 9), ("a", "<u2")])
        rec["n"] = n
        rec["v"] = np.concatenate([pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]], axis=1)
        f.write(rec.tobytes())
    return len(tris), int(flip.sum())


def simulation(out_dir, cell, steps):
    lo = np.array([-cell, -cell, -cell])
    hi = np.array([BASE[3] + cell, BASE[4] + cell, SPRUE[2] + SPRUE[3] + cell])
    dims = np.ceil((hi - lo) / cell).astype(int) + 1
    axes = [lo[a] + cell * np.arange(dims[a]) for a in range(3)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # arrays [z][y][x]: x fastest
    p = np.stack([x, y, z], axis=-1)
    solid = inside(p)
    for centre, r in POCKETS:
        solid &= np.linalg.norm(p - np.array(centre), axis=-1) > r
    # Arrival time: breadth-first distance (in cells) from the sprue's top through the part.
    dist = np.full(solid.shape, -1, dtype=np.int32)
    top = solid & (p[..., 2] >= SPRUE[2] + SPRUE[3] - 1.5 * cell)
    queue = collections.deque(map(tuple, np.argwhere(top)))
    dist[top] = 0
    nz, ny, nx = solid.shape
    while queue:
        k, j, i = queue.popleft()
        d = dist[k, j, i] + 1
        for dk, dj, di in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
            a, b, c = k + dk, j + dj, i + di
            if 0 <= a < nz and 0 <= b < ny and 0 <= c < nx and solid[a, b, c] and dist[a, b, c] < 0:
                dist[a, b, c] = d
                queue.append((a, b, c))
    reach = solid & (dist >= 0)
    last = float(dist[reach].max())
    # Distance to the mold wall (in cells, capped): the metal there cools first.
    wall = np.zeros(solid.shape, dtype=np.float32)
    layer = reach.copy()
    for w in range(1, 6):
        shrunk = layer.copy()
        shrunk[1:] &= layer[:-1]; shrunk[:-1] &= layer[1:]
        shrunk[:, 1:] &= layer[:, :-1]; shrunk[:, :-1] &= layer[:, 1:]
        shrunk[:, :, 1:] &= layer[:, :, :-1]; shrunk[:, :, :-1] &= layer[:, :, 1:]
        wall[shrunk] = w
        layer = shrunk
    # The direction the front advances: the arrival time's gradient through the part (central
    # differences where both neighbours are metal, one-sided at walls), unit length.
    distf = dist.astype(np.float64)
    grad = []
    for axis in range(3):
        ax = 2 - axis  # arrays are [z][y][x]
        fwd = np.roll(distf, -1, axis=ax) - distf
        bwd = distf - np.roll(distf, 1, axis=ax)
        fv = reach & np.roll(reach, -1, axis=ax)
        bv = reach & np.roll(reach, 1, axis=ax)
        g = np.where(fv & bv, 0.5 * (fwd + bwd), np.where(fv, fwd, np.where(bv, bwd, 0.0)))
        grad.append(g)
    grad = np.stack(grad, axis=-1)
    norm = np.linalg.norm(grad, axis=-1, keepdims=True)
    direction = np.where(norm > 0, grad / np.maximum(norm, 1e-30), 0.0)
    fills, temps, vels = [], [], []
    for k in range(steps):
        front = last * (k + 1) / steps
        frac = np.clip(front - dist + 0.5, 0.0, 1.0) * reach
        age = np.maximum(front - dist, 0.0) / max(last, 1.0)  # time since arrival, in fill times
        temp = 1420.0 - 260.0 * age * (1.0 + 0.6 * (5.0 - wall) / 5.0)
        fills.append(np.round(255.0 * frac).astype(np.uint8))
        temps.append(np.where(frac > 0.0, temp, 20.0).astype(np.float32))
        speed = np.where(frac > 0.0, 500.0 * np.exp(-3.0 * age), 0.0)
        vels.append((direction * speed[..., None]).astype(np.float32))
    raw = os.path.join(out_dir, "sim.raw")
    with open(raw, "wb") as f:
        for a in fills:
            f.write(a.tobytes())
        for a in temps:
            f.write(a.astype("<f4").tobytes())
        for c in range(3):
            for a in vels:
                f.write(np.ascontiguousarray(a[..., c]).astype("<f4").tobytes())
    npts = int(np.prod(dims))
    sidecar = {
        "file": "sim.raw",
        "dims": [int(d) for d in dims],
        "spacing": [cell, cell, cell],
        "origin": [float(v) for v in lo],
        "unit": "mm",
        "fields": [
            {"name": "fill", "type": "uint8", "offset": 0, "time_steps": steps},
            {"name": "temperature", "type": "float32", "offset": npts * steps, "time_steps": steps},
        ] + [
            {"name": "velocity[%d]" % c, "type": "float32", "offset": npts * steps * (5 + 4 * c), "time_steps": steps}
            for c in range(3)
        ],
    }
    with open(os.path.join(out_dir, "sim.raw.json"), "w") as f:
        json.dump(sidecar, f, indent=1)
    return dims, int(reach.sum()), steps


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir")
    ap.add_argument("--size", type=float, default=0.6)
    ap.add_argument("--cell", type=float, default=1.5)
    ap.add_argument("--steps", type=int, default=24)
    args = ap.parse_args()
    if not (args.size > 0 and args.cell > 0 and args.steps >= 1):
        sys.exit("make_casting.py: --size and --cell must be > 0, --steps >= 1")
    os.makedirs(args.out_dir, exist_ok=True)
    tris, flipped = mold(os.path.join(args.out_dir, "mold.stl"), args.size)
    dims, metal, steps = simulation(args.out_dir, args.cell, args.steps)
    print("%s: mold %d triangles (%d turned outwards); grid %d x %d x %d, %d metal points, %d steps"
          % (args.out_dir, tris, flipped, dims[0], dims[1], dims[2], metal, steps))


if __name__ == "__main__":
    main()
