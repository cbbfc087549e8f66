#!/usr/bin/python3
"""Generates a real unstructured tetrahedral mesh with gmsh, for the mesh ray tracer.

    /usr/bin/python3 tests/data/make_tet_mesh.py OUT.vtu [--shape bracket] [--size H] [--seed N]

Needs Debian's python3-gmsh (and python3-numpy); run it with /usr/bin/python3, whose
modules those are.

The solid is built with gmsh's OpenCASCADE kernel from TWO volumes that share their
interface faces (occ.fragment), so the mesh is conforming across the interface:

  bracket     an L-shaped bracket: a base plate with a vertical hole (region 0) and an
              upright block with a horizontal hole standing on it (region 1)
  torus-knot  a tube along a (2,3) torus knot, lofted through circles in two halves
              (regions 0 and 1) that meet at two cross-section disks
  shell       a hollow ball with an off-centre spherical cavity, cut by the plane z = 0.2
              into a lower (region 0) and an upper part (region 1)

Every shape is non-convex. The mesh is linear tetrahedra with target edge length H
(Mesh.MeshSizeMax = H, Mesh.MeshSizeMin = H / 2). The default H gives roughly 25-35 k
tets; the count grows as 1 / H^3: --size 0.034 (bracket) gives about 1.3 M tets (with
--algo hxt about 12 % fewer).

The .vtu (VTK XML UnstructuredGrid, version 1.0, little endian, UInt64 headers; binary
appended raw data, or inline ASCII with --ascii) holds:
  Points      Float64, only the points that tets use
  Cells       tetrahedra only (VTK_TETRA = 10); gmsh's triangles, lines and points dropped
  PointData   "distance" (Float32): distance of each point to ORIGIN, by default the point
              at fractions (0.25, 0.5, 0.75) of the bounding box
              "wave" (Float32): sin(a x) cos(b y) + (z - zmin) / dz, with
              a = 4 pi / dx and b = 3 pi / dy (dx, dy, dz: the box's extents), so two
              periods along x and one and a half along y
  CellData    "region" (Int32): the volume (physical group "region0" or "region1") of each
              tet, 0 or 1

gmsh gives positively oriented tets (det[b-a, c-a, d-a] > 0); any it does not are turned
so before --flip-fraction F swaps the last two vertices of round(F * tets) tets, chosen
with --seed, so tests can check negatively oriented input.

--slivers adds a thin slab (thickness H / 100, or --sliver-thickness T) across the
solid at 40 % of its x extent, split off as extra volumes of the regions it crosses;
with surface points H apart on both sides of it, its tets are flat slivers, caps and
wedges.

The output is deterministic for a given command line (--seed also goes to gmsh's
Mesh.RandomSeed, so another seed gives another mesh) with the default 3D algorithm and
one thread. --algo hxt (and --threads N) is several times faster for big meshes, but
gmsh's HXT mesher does not give the same mesh twice, even on one thread.

Prints one summary line: tets, points, bounds, fields, orientation and times.
"""

import argparse
import math
import sys
import time

try:
    import gmsh
    import numpy as np
except ImportError as e:
    sys.exit("make_tet_mesh: %s; install Debian's python3-gmsh and python3-numpy and run "
             "with /usr/bin/python3" % e)

SHAPES = ("bracket", "torus-knot", "shell")
DEFAULT_SIZE = {"bracket": 0.12, "torus-knot": 0.14, "shell": 0.085}
VTK_TETRA = 10


# ---------------------------------------------------------------- geometry


def build_bracket(occ):
    """Two volumes: base plate minus a vertical hole; upright block minus a horizontal one."""
    plate = occ.addBox(0, 0, 0, 4, 2, 1)
    hole = occ.addCylinder(3, 1, -0.5, 0, 0, 2, 0.5)
    plate = occ.cut([(3, plate)], [(3, hole)])[0]
    upright = occ.addBox(0, 0, 1, 1.2, 2, 2)
    hole = occ.addCylinder(-0.5, 1, 2.2, 2.2, 0, 0, 0.45)
    upright = occ.cut([(3, upright)], [(3, hole)])[0]
    return [plate, upright]


def knot_point(t, p=2, q=3, big=2.0, small=0.8):
    rr = big + small * math.cos(q * t)
    return np.array([rr * math.cos(p * t), rr * math.sin(p * t), small * math.sin(q * t)])


def build_torus_knot(occ, sections=48, radius=0.4):
    """A tube along a (2,3) torus knot as two lofts sharing their end circles."""
    p = 2
    wires = []
    for i in range(sections):
        t = 2 * math.pi * i / sections
        centre = knot_point(t)
        tangent = knot_point(t + 1e-5) - knot_point(t - 1e-5)
        tangent /= np.linalg.norm(tangent)
        # a periodic frame: the radial direction, made normal to the tangent
        radial = np.array([math.cos(p * t), math.sin(p * t), 0.0])
        nx = radial - radial.dot(tangent) * tangent
        nx /= np.linalg.norm(nx)
        ny = np.cross(tangent, nx)
        circle = occ.addCircle(0, 0, 0, radius)
        occ.affineTransform([(1, circle)], [
            nx[0], ny[0], tangent[0], centre[0],
            nx[1], ny[1], tangent[1], centre[1],
            nx[2], ny[2], tangent[2], centre[2]])
        wires.append(occ.addWire([circle]))
    half = sections // 2
    first = occ.addThruSections(wires[:half + 1])
    second = occ.addThruSections(wires[half:] + [wires[0]])
    return [first, second]


def build_shell(occ):
    """A hollow ball (off-centre cavity) cut by z = 0.2 into a lower and an upper part."""
    ball = occ.addSphere(0, 0, 0, 1.0)
    cavity = occ.addSphere(0.15, -0.1, 0.1, 0.55)
    shell = occ.cut([(3, ball)], [(3, cavity)])[0]
    below = occ.addBox(-2, -2, -2, 4, 4, 2.2)
    lower = occ.intersect(shell, [(3, below)], removeObject=False, removeTool=False)[0]
    upper = occ.cut(shell, [(3, below)])[0]
    return [lower, upper]


def add_slab(occ, regions, thickness):
    """Splits off a slab of the given thickness from every region volume it crosses."""
    occ.synchronize()
    x0, y0, z0, x1, y1, z1 = bounds_of(occ, [dt for r in regions for dt in r])
    xs = x0 + 0.4 * (x1 - x0)
    slab = occ.addBox(xs, y0 - 1, z0 - 1, thickness, y1 - y0 + 2, z1 - z0 + 2)
    objects = [dt for r in regions for dt in r]
    _, children = occ.fragment(objects, [(3, slab)])
    kept = set()
    split = []
    start = 0
    for r in regions:
        pieces = []
        for k in range(start, start + len(r)):
            pieces.extend(children[k])
        start += len(r)
        split.append(sorted(set(pieces)))
        kept.update(pieces)
    outside = [dt for dt in children[-1] if dt not in kept]
    if outside:
        occ.remove(outside, recursive=True)
    return split


def bounds_of(occ, dimtags):
    box = [math.inf, math.inf, math.inf, -math.inf, -math.inf, -math.inf]
    for dim, tag in dimtags:
        b = occ.getBoundingBox(dim, tag)
        box = [min(box[i], b[i]) for i in range(3)] + [max(box[i + 3], b[i + 3])
                                                       for i in range(3)]
    return box


def build(shape, slivers):
    occ = gmsh.model.occ
    if shape == "bracket":
        parts = build_bracket(occ)
    elif shape == "torus-knot":
        parts = build_torus_knot(occ)
    else:
        parts = build_shell(occ)
    objects = [dt for part in parts[:-1] for dt in part]
    _, children = occ.fragment(objects, parts[-1])
    regions = []
    start = 0
    for part in parts:
        pieces = []
        for k in range(start, start + len(part)):
            pieces.extend(children[k])
        start += len(part)
        regions.append(sorted(set(pieces)))
    if slivers:
        regions = add_slab(occ, regions, slivers)
    occ.synchronize()
    for r, dimtags in enumerate(regions):
        tag = gmsh.model.addPhysicalGroup(3, [t for _, t in dimtags], r + 1)
        gmsh.model.setPhysicalName(3, tag, "region%d" % r)
    return regions


# ---------------------------------------------------------------- mesh


def mesh(size, algo, threads, seed):
    opt = gmsh.option.setNumber
    opt("Mesh.MeshSizeMax", size)
    opt("Mesh.MeshSizeMin", size / 2)
    opt("Mesh.Algorithm3D", {"delaunay": 1, "hxt": 10}[algo])
    opt("Mesh.RandomSeed", seed)
    opt("General.NumThreads", threads)
    for d in (1, 2, 3):
        opt("Mesh.MaxNumThreads%dD" % d, threads)
    opt("Mesh.ElementOrder", 1)
    gmsh.model.mesh.generate(3)


def extract(regions):
    """(points float64 [n,3], tets int64 [m,4], region int32 [m]) from gmsh's model."""
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    tet_blocks, region_blocks = [], []
    for r, dimtags in enumerate(regions):
        for _, tag in dimtags:
            types, _, nodes = gmsh.model.mesh.getElements(3, tag)
            for etype, enodes in zip(types, nodes):
                if etype != 4:  # 4-node tetrahedron
                    name = gmsh.model.mesh.getElementProperties(etype)[0]
                    raise RuntimeError("volume %d has %s elements" % (tag, name))
                tet_blocks.append(np.asarray(enodes, dtype=np.int64).reshape(-1, 4))
                region_blocks.append(np.full(len(tet_blocks[-1]), r, dtype=np.int32))
    if not tet_blocks:
        raise RuntimeError("gmsh made no tetrahedra")
    tets = np.concatenate(tet_blocks)
    region = np.concatenate(region_blocks)
    # node tag -> index among the points that tets use, in tag order
    lookup = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    lookup[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    tets = lookup[tets]
    if (tets < 0).any():
        raise RuntimeError("a tet references a node gmsh did not list")
    used = np.zeros(len(node_tags), dtype=bool)
    used[tets.ravel()] = True
    order = np.argsort(node_tags, kind="stable")
    order = order[used[order]]
    renumber = np.full(len(node_tags), -1, dtype=np.int64)
    renumber[order] = np.arange(len(order))
    return coords[order].astype(np.float64), renumber[tets], region


def signed_volumes(points, tets):
    a, b, c, d = (points[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


# ---------------------------------------------------------------- .vtu


def write_vtu(path, points, tets, point_fields, cell_fields, ascii_format):
    n, m = len(points), len(tets)
    conn = tets.astype(np.int32 if n < 2**31 else np.int64).ravel()
    offsets = (np.arange(1, m + 1, dtype=np.int64) * 4).astype(conn.dtype)
    types = np.full(m, VTK_TETRA, dtype=np.uint8)
    vtk_type = {np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64",
                np.dtype(np.int32): "Int32", np.dtype(np.int64): "Int64",
                np.dtype(np.uint8): "UInt8"}
    blobs = []

    def array(name, data, comps=1):
        data = np.ascontiguousarray(data)
        attrs = 'type="%s"%s NumberOfComponents="%d"' % (
            vtk_type[data.dtype], ' Name="%s"' % name if name else "", comps)
        if data.dtype.kind == "f" and data.size:
            attrs += ' RangeMin="%.9g" RangeMax="%.9g"' % (data.min(), data.max()) \
                if comps == 1 else ""
        if ascii_format:
            fmt = "%.17g" if data.dtype == np.float64 else \
                  "%.9g" if data.dtype == np.float32 else "%d"
            flat = data.ravel()
            lines = []
            step = 4 * comps if comps > 1 else 12
            for i in range(0, len(flat), step):
                lines.append(" ".join(fmt % v for v in flat[i:i + step]))
            return '<DataArray %s format="ascii">\n%s\n</DataArray>\n' % (attrs, "\n".join(lines))
        offset = sum(8 + len(b) for b in blobs)
        blobs.append(data.astype(data.dtype.newbyteorder("<"), copy=False).tobytes())
        return '<DataArray %s format="appended" offset="%d"/>\n' % (attrs, offset)

    xml = ['<?xml version="1.0"?>\n',
           '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
           'header_type="UInt64">\n<UnstructuredGrid>\n',
           '<Piece NumberOfPoints="%d" NumberOfCells="%d">\n' % (n, m)]
    first = next(iter(point_fields), None)
    xml.append('<PointData%s>\n' % (' Scalars="%s"' % first if first else ""))
    for name, values in point_fields.items():
        xml.append(array(name, values))
    xml.append('</PointData>\n')
    first = next(iter(cell_fields), None)
    xml.append('<CellData%s>\n' % (' Scalars="%s"' % first if first else ""))
    for name, values in cell_fields.items():
        xml.append(array(name, values))
    xml.append('</CellData>\n<Points>\n')
    xml.append(array("", points, 3))
    xml.append('</Points>\n<Cells>\n')
    xml.append(array("connectivity", conn))
    xml.append(array("offsets", offsets))
    xml.append(array("types", types))
    xml.append('</Cells>\n</Piece>\n</UnstructuredGrid>\n')
    with open(path, "wb") as out:
        out.write("".join(xml).encode())
        if not ascii_format:
            out.write(b'<AppendedData encoding="raw">\n_')
            for blob in blobs:
                out.write(np.uint64(len(blob)).astype("<u8").tobytes())
                out.write(blob)
            out.write(b'\n</AppendedData>\n')
        out.write(b'</VTKFile>\n')


# ---------------------------------------------------------------- main


def parse_args(argv):
    ap = argparse.ArgumentParser(
        description="Generate a two-region, non-convex tetrahedral mesh (.vtu) with gmsh.")
    ap.add_argument("out", metavar="OUT.vtu", help="output VTK XML unstructured grid")
    ap.add_argument("--shape", choices=SHAPES, default="bracket",
                    help="solid to mesh (default: bracket)")
    ap.add_argument("--size", type=float, metavar="H",
                    help="target tet edge length (default: %s)" % ", ".join(
                        "%s %g" % kv for kv in DEFAULT_SIZE.items()))
    ap.add_argument("--seed", type=int, default=1,
                    help="seed for gmsh (Mesh.RandomSeed) and for --flip-fraction "
                         "(default: 1)")
    ap.add_argument("--flip-fraction", type=float, default=0.0, metavar="F",
                    help="swap two vertices of this fraction of the tets, making them "
                         "negatively oriented (default: 0)")
    ap.add_argument("--slivers", action="store_true",
                    help="add a thin slab of sliver-rich tets across the solid")
    ap.add_argument("--sliver-thickness", type=float, metavar="T",
                    help="thickness of the --slivers slab (default: H / 100)")
    ap.add_argument("--origin", metavar="X,Y,Z",
                    help="the point 'distance' is measured from (default: the point at "
                         "fractions 0.25,0.5,0.75 of the bounding box)")
    ap.add_argument("--algo", choices=("delaunay", "hxt"), default="delaunay",
                    help="gmsh 3D algorithm; hxt is faster but not reproducible "
                         "(default: delaunay)")
    ap.add_argument("--threads", type=int, default=1,
                    help="gmsh threads; more than 1 is not reproducible (default: 1)")
    ap.add_argument("--ascii", action="store_true",
                    help="write inline ASCII arrays instead of binary appended data")
    ap.add_argument("--verbose", action="store_true", help="show gmsh's messages")
    args = ap.parse_args(argv)
    if args.size is None:
        args.size = DEFAULT_SIZE[args.shape]
    if not (args.size > 0 and math.isfinite(args.size)):
        ap.error("--size must be positive")
    if args.sliver_thickness is None:
        args.sliver_thickness = args.size / 100
    if not args.sliver_thickness > 0:
        ap.error("--sliver-thickness must be positive")
    if not 0.0 <= args.flip_fraction <= 1.0:
        ap.error("--flip-fraction must be in [0, 1]")
    if args.threads < 1:
        ap.error("--threads must be at least 1")
    if args.origin is not None:
        try:
            args.origin = np.array([float(v) for v in args.origin.split(",")])
            assert args.origin.shape == (3,)
        except (ValueError, AssertionError):
            ap.error("--origin takes three numbers: X,Y,Z")
    return args


def main(argv):
    args = parse_args(argv)
    start = time.perf_counter()
    gmsh.initialize(["make_tet_mesh"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if args.verbose else 0)
        gmsh.model.add(args.shape)
        regions = build(args.shape, args.sliver_thickness if args.slivers else 0.0)
        mesh_start = time.perf_counter()
        mesh(args.size, args.algo, args.threads, args.seed)
        mesh_time = time.perf_counter() - mesh_start
        points, tets, region = extract(regions)
    except Exception as e:  # gmsh reports failures as plain Exceptions
        sys.exit("make_tet_mesh: gmsh failed: %s" % e)
    finally:
        gmsh.finalize()

    vol = signed_volumes(points, tets)
    wrong = vol < 0
    tets[wrong] = tets[wrong][:, [0, 1, 3, 2]]  # make every tet positive first
    flipped = int(round(args.flip_fraction * len(tets)))
    if flipped:
        rng = np.random.default_rng(args.seed)
        pick = np.sort(rng.choice(len(tets), size=flipped, replace=False))
        tets[pick] = tets[pick][:, [0, 1, 3, 2]]
    vol = signed_volumes(points, tets)

    lo, hi = points.min(axis=0), points.max(axis=0)
    ext = hi - lo
    origin = args.origin if args.origin is not None else lo + ext * [0.25, 0.5, 0.75]
    distance = np.linalg.norm(points - origin, axis=1).astype(np.float32)
    a, b = 4 * math.pi / ext[0], 3 * math.pi / ext[1]
    wave = (np.sin(a * points[:, 0]) * np.cos(b * points[:, 1]) +
            (points[:, 2] - lo[2]) / ext[2]).astype(np.float32)

    try:
        write_vtu(args.out, points, tets, {"distance": distance, "wave": wave},
                  {"region": region}, args.ascii)
    except OSError as e:
        sys.exit("make_tet_mesh: cannot write '%s': %s" % (args.out, e.strerror))

    counts = np.bincount(region, minlength=len(regions))
    print("make_tet_mesh: %s: %s size %g seed %d%s: %d tets (%s), %d points, "
          "bounds [%.4g, %.4g] x [%.4g, %.4g] x [%.4g, %.4g], point fields distance "
          "[%.4g, %.4g] wave [%.4g, %.4g], cell field region [0, %d], %d negative "
          "(%d turned, %d flipped), %d degenerate, mesh %.1f s, total %.1f s" % (
              args.out, args.shape, args.size, args.seed, " slivers" if args.slivers else "",
              len(tets), ", ".join("region %d: %d" % (r, c) for r, c in enumerate(counts)),
              len(points), lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], distance.min(),
              distance.max(), wave.min(), wave.max(), len(regions) - 1, int((vol < 0).sum()),
              int(wrong.sum()), flipped, int((np.abs(vol) <= 0).sum()), mesh_time,
              time.perf_counter() - start))


if __name__ == "__main__":
    main(sys.argv[1:])
