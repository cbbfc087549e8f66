#!/usr/bin/python3
"""Generates a real unstructured tetrahedral mesh with gmsh, for the mesh ray tracer.

    /usr/bin/python3 tests/data/make_tet_mesh.py OUT.vtu [--shape bracket] [--size H] [--seed N]
        [--field laplace] [--jitter F] [--stl PATH]

Needs Debian's python3-gmsh (and python3-numpy); run it with /usr/bin/python3, whose
modules those are. --field laplace also needs python3-scipy, --shape aneurysm gmsh-doc
(for its STL; or give one with --stl).

The first three solids are built with gmsh's OpenCASCADE kernel from TWO volumes that
share their interface faces (occ.fragment), so the mesh is conforming across the interface:

  bracket     an L-shaped bracket: a base plate with a vertical hole (region 0) and an
              upright block with a horizontal hole standing on it (region 1)
  torus-knot  a tube along a (2,3) torus knot, lofted through circles in two halves
              (regions 0 and 1) that meet at two cross-section disks
  shell       a hollow ball with an off-centre spherical cavity, cut by the plane z = 0.2
              into a lower (region 0) and an upper part (region 1)
  aneurysm    a blood vessel with an aneurysm (one volume, region 0), from the triangulated
              surface of gmsh's API demo (demos/api/aneurysm_data.stl.gz of Debian's
              gmsh-doc, about 60 x 50 x 60 units, vessel radius 3-4; --stl PATH takes
              another STL, .stl or .stl.gz). gmsh classifies the triangles into surface
              patches it can reparametrize (classifySurfaces with angle pi, as the demo
              does) and remeshes them with MeshAdapt; the vessel's open ends (the
              boundary loops of those patches) are closed with plane caps, and the walls
              and caps bound the volume. Physical groups: surfaces "inlet" (the largest
              cap), "outlet1", "outlet2", ... (the other caps, by decreasing area) and
              "wall", volume "region0".

Every shape is non-convex. The mesh is linear tetrahedra with target edge length H
(Mesh.MeshSizeMax = H, Mesh.MeshSizeMin = H / 2). The default H gives roughly 25-35 k
tets (aneurysm: 66 k tets at H = 0.9, in 15-25 s on one core, most of it the STL's
classification and the surface mesh); the count grows as about 1 / H^3: --size 0.034
(bracket) gives about 1.3 M tets (with --algo hxt about 12 % fewer), --size 0.04 (shell)
255 k tets, and --size 0.285 (aneurysm) 1.88 M tets, the big bench case: 5.5 min of
meshing, 7 min and 2.2 GB with --field laplace (1.6 M tets at --size 0.3).

The .vtu (VTK XML UnstructuredGrid, version 1.0, little endian, UInt64 headers; binary
appended raw data, or inline ASCII with --ascii) holds:
  Points      Float64, only the points that tets use
  Cells       tetrahedra only (VTK_TETRA = 10); gmsh's triangles, lines and points dropped
  PointData   "distance" (Float32): distance of each point to ORIGIN, by default the point
              at fractions (0.25, 0.5, 0.75) of the bounding box
              "wave" (Float32): sin(a x) cos(b y) + (z - zmin) / dz, with
              a = 4 pi / dx and b = 3 pi / dy (dx, dy, dz: the box's extents), so two
              periods along x and one and a half along y
              "potential" (Float32, only with --field laplace): see below
  CellData    "region" (Int32): the volume (physical group "region0" or "region1") of each
              tet, 0 or 1 (aneurysm: 0)

gmsh gives positively oriented tets (det[b-a, c-a, d-a] > 0); any it does not are turned
so before --flip-fraction F swaps the last two vertices of round(F * tets) tets, chosen
with --seed, so tests can check negatively oriented input.

--slivers adds a thin slab (thickness H / 100, or --sliver-thickness T) across the
solid at 40 % of its x extent, split off as extra volumes of the regions it crosses;
with surface points H apart on both sides of it, its tets are flat slivers, caps and
wedges. (Not for the aneurysm, which is no OpenCASCADE solid.)

--jitter F (default 0: off) moves every interior point (every point not on a boundary
face, i.e. a face of only one tet; points on the interfaces between regions move too) by
a random vector uniform in the ball of radius F times the point's shortest edge in the
mesh gmsh made. A move is rejected when it leaves an incident tet with a signed volume of
at most 1e-3 of its volume before jittering; the point then draws again, at most 5 times,
and otherwise stays. Points move in rounds of independent sets (no two in one tet:
points whose random priority is the highest among their unfinished neighbours), all
drawn from numpy's default_rng(--seed). No tet inverts, but many become slivers (gmsh's
own meshes have none with a dihedral angle below 5 degrees): --shape shell --size 0.04
--jitter 0.4 --field laplace, the sliver-rich non-convex cavity case, has 255 k tets,
about 1700 of them below 5 and 270 below 1 degree, and a harmonic field (with the
default size: 29 k tets, about 200 and 20; --jitter 0.8 makes about four times as many).
The jitter comes before --flip-fraction and before the fields, which are computed at the
final positions.

--field laplace adds "potential": the P1 (linear-tet) finite-element solution of the
Laplace equation, assembled from the element stiffness matrices |T| grad(l_i).grad(l_j)
and solved with scipy's conjugate gradients (Jacobi preconditioner, relative tolerance
1e-12) for the points without a Dirichlet value. Dirichlet values (every shape has one
set at 0 and one at 1; the field is smooth in between, and in [0, 1] up to the small
overshoot P1 allows on obtuse and sliver tets):
  bracket     0 on the boundary points within 1e-9 (times the largest box extent) of the
              box's min-x plane (x = 0: the back of the plate and the upright), 1 on
              those of the max-x plane (x = 4: the plate's end face)
  torus-knot  0 on the points of the interface disk between the regions at t = 0 of the
              knot (near (2.8, 0, 0)), 1 on those of the other one (near (1.2, 0, 0)): the
              potential runs from 0 to 1 along each half of the tube
  shell       0 on the inner cavity's surface, 1 on the outer sphere (boundary points
              nearer the cavity's centre than 0.67, halfway between the two spheres)
  aneurysm    0 on the cap "inlet" (the largest), 1 on the other caps: about linear
              along the vessels (steepest in the narrow ones), nearly flat at about
              0.45 in the aneurysm's sac (some 45 % of the volume)
It is the gmsh node set of the physical groups for the aneurysm and a set of boundary
(torus-knot: interface) points of the mesh for the other shapes. The summary reports the
CG iterations and the relative residual |b - A x| / |b| of the reduced system.

The output is deterministic for a given command line (--seed also goes to gmsh's
Mesh.RandomSeed, so another seed gives another mesh) with the default 3D algorithm and
one thread. --algo hxt (and --threads N) is several times faster for big meshes, but
gmsh's HXT mesher does not give the same mesh twice, even on one thread.

Prints one summary line: tets, points, bounds, fields, orientation, the number of tets
whose smallest dihedral angle is below 5 and below 1 degree, the jitter's moves, the
Laplace solve, and times.
"""

import argparse
import gzip
import inspect
import math
import os
import shutil
import sys
import tempfile
import time

try:
    import gmsh
    import numpy as np
except ImportError as e:
    sys.exit("make_tet_mesh: %s; install Debian's python3-gmsh and python3-numpy and run "
             "with /usr/bin/python3" % e)

SHAPES = ("bracket", "torus-knot", "shell", "aneurysm")
DEFAULT_SIZE = {"bracket": 0.12, "torus-knot": 0.14, "shell": 0.085, "aneurysm": 0.9}
DEFAULT_STL = "/usr/share/doc/gmsh-doc/doc/gmsh/demos/api/aneurysm_data.stl.gz"
VTK_TETRA = 10
SHELL_CAVITY = ((0.15, -0.1, 0.1), 0.55)  # centre and radius of the shell's cavity
# the faces of a tet (a, b, c, d), each opposite one vertex, all with outward normals
# (b - a) x (c - a) when the tet is positively oriented
FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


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
    (cx, cy, cz), cr = SHELL_CAVITY
    cavity = occ.addSphere(cx, cy, cz, cr)
    shell = occ.cut([(3, ball)], [(3, cavity)])[0]
    below = occ.addBox(-2, -2, -2, 4, 4, 2.2)
    lower = occ.intersect(shell, [(3, below)], removeObject=False, removeTool=False)[0]
    upper = occ.cut(shell, [(3, below)])[0]
    return [lower, upper]


def build_aneurysm(stl):
    """One volume inside an STL vessel surface whose open ends are closed by plane caps."""
    gmsh.merge(stl)
    # one patch per surface the classifier can reparametrize (angle pi: no splitting at
    # sharp edges, the surface is smooth), then a geometry from them, so they are remeshed
    gmsh.model.mesh.classifySurfaces(math.pi, True, True)
    gmsh.model.mesh.createGeometry()
    walls = [tag for _, tag in gmsh.model.getEntities(2)]
    if not walls:
        raise RuntimeError("no triangles in '%s'" % stl)
    holes = [tag for _, tag in gmsh.model.getBoundary([(2, w) for w in walls])]
    geo = gmsh.model.geo
    caps = [geo.addPlaneSurface([loop]) for loop in geo.addCurveLoops(holes)] if holes else []
    volume = geo.addVolume([geo.addSurfaceLoop(walls + caps)])
    geo.synchronize()
    # the area of each cap's boundary polygon (the classified STL's edges), for the names
    area = []
    for cap in caps:
        total = np.zeros(3)
        for _, curve in gmsh.model.getBoundary([(2, cap)], oriented=True):
            tags, coords, _ = gmsh.model.mesh.getNodes(1, abs(curve), includeBoundary=True)
            where = dict(zip(tags.tolist(), coords.reshape(-1, 3)))
            types, _, nodes = gmsh.model.mesh.getElements(1, abs(curve))
            for etype, enodes in zip(types, nodes):
                seg = np.asarray(enodes).reshape(-1, 2)
                if curve < 0:
                    seg = seg[:, ::-1]
                a = np.array([where[t] for t in seg[:, 0].tolist()])
                b = np.array([where[t] for t in seg[:, 1].tolist()])
                total += np.cross(a, b).sum(axis=0)
        area.append(0.5 * np.linalg.norm(total))
    ranked = sorted(range(len(caps)), key=lambda k: (-area[k], caps[k]))
    for rank, k in enumerate(ranked):
        tag = gmsh.model.addPhysicalGroup(2, [caps[k]], rank + 1)
        gmsh.model.setPhysicalName(2, tag, "inlet" if rank == 0 else "outlet%d" % rank)
    tag = gmsh.model.addPhysicalGroup(2, walls, len(caps) + 1)
    gmsh.model.setPhysicalName(2, tag, "wall")
    tag = gmsh.model.addPhysicalGroup(3, [volume], 1)
    gmsh.model.setPhysicalName(3, tag, "region0")
    # MeshAdapt, as in gmsh's demo: robust on the patches' not-so-smooth parametrizations
    gmsh.option.setNumber("Mesh.Algorithm", 1)
    return [[(3, volume)]]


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


def build(shape, slivers, stl=None):
    if shape == "aneurysm":
        return build_aneurysm(stl)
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
    """(points float64 [n,3], tets int64 [m,4], region int32 [m], index int64 [max tag + 1])
    from gmsh's model; index maps a gmsh node tag to its point (-1: no tet uses it)."""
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
    index = np.where(lookup >= 0, renumber[lookup], -1)
    return coords[order].astype(np.float64), renumber[tets], region, index


def physical_points(index, dim, name):
    """The points of the gmsh nodes of the physical group of dimension dim called name."""
    for d, tag in gmsh.model.getPhysicalGroups(dim):
        if gmsh.model.getPhysicalName(d, tag) == name:
            nodes = gmsh.model.mesh.getNodesForPhysicalGroup(d, tag)[0].astype(np.int64)
            points = index[nodes]
            return np.unique(points[points >= 0])
    raise RuntimeError("no physical group '%s'" % name)


def signed_volumes(points, tets):
    a, b, c, d = (points[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


# ---------------------------------------------------------------- mesh analysis


def faces_of(tets):
    """Every face of every tet, sorted so equal faces are adjacent: (faces [4m,3] with sorted
    vertices, the tet of each, the first row of each distinct face, its number of tets)."""
    faces = np.sort(tets[:, FACES].reshape(-1, 3), axis=1)
    order = np.lexsort((faces[:, 2], faces[:, 1], faces[:, 0]))
    faces = faces[order]
    first = np.flatnonzero(np.r_[True, (faces[1:] != faces[:-1]).any(axis=1)])
    count = np.diff(np.r_[first, len(faces)])
    return faces, order // 4, first, count


def boundary_mask(n, tets, faces=None):
    """True for the points on a boundary face (a face of only one tet)."""
    faces, _, first, count = faces if faces is not None else faces_of(tets)
    mask = np.zeros(n, dtype=bool)
    mask[faces[first[count == 1]].ravel()] = True
    return mask


def unique_edges(n, tets):
    """The distinct edges [k,2] (lower point first), in order of (lower, upper)."""
    pairs = np.sort(tets[:, EDGES].reshape(-1, 2), axis=1)
    keys = np.unique(pairs[:, 0] * np.int64(n) + pairs[:, 1])
    return np.stack([keys // n, keys % n], axis=1)


def min_dihedral_degrees(points, tets):
    """The smallest of the six dihedral angles of each tet, in degrees (0 if degenerate)."""
    p = points[tets]
    normals = np.stack([np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a]) for a, b, c in FACES],
                       axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals /= np.linalg.norm(normals, axis=2, keepdims=True)
        # two faces meet at the edge both contain; with outward normals the dihedral angle
        # there is pi minus the angle between the normals (the same for inward ones)
        cosines = np.stack([-np.einsum("ij,ij->i", normals[:, f], normals[:, g])
                            for f, g in EDGES], axis=1)  # the six pairs of faces
        angles = np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))
    return np.nan_to_num(angles.min(axis=1), nan=0.0)


def jitter(points, tets, factor, seed, tries=5, keep=1e-3):
    """Moves the interior points randomly without inverting a tet (see the docstring).
    Returns (new points, interior points, points moved, points left where they were)."""
    n = len(points)
    rng = np.random.default_rng(seed)
    active = ~boundary_mask(n, tets)
    interior = int(active.sum())
    edges = unique_edges(n, tets)
    lengths = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    # the shortest edge at each point: sort the edge ends by point, reduce each run
    ends = edges.T.ravel()
    order = np.argsort(ends, kind="stable")
    run = np.flatnonzero(np.r_[True, ends[order][1:] != ends[order][:-1]])
    shortest = np.full(n, np.inf)
    shortest[ends[order][run]] = np.minimum.reduceat(np.tile(lengths, 2)[order], run)
    radius = factor * shortest
    # the tets of each point, as runs of incident[start[v]:start[v] + degree[v]]
    incident = np.argsort(tets.ravel(), kind="stable") // 4
    degree = np.bincount(tets.ravel(), minlength=n)
    start = np.r_[0, np.cumsum(degree)[:-1]]
    before = signed_volumes(points, tets)
    priority = rng.random(n)
    points = points.copy()
    moved = 0
    while active.any():
        # the active points whose priority beats every active neighbour's: no two share a tet
        both = active[edges[:, 0]] & active[edges[:, 1]]
        lower, upper = edges[both, 0], edges[both, 1]
        loses = np.zeros(n, dtype=bool)
        loses[np.where(priority[lower] < priority[upper], lower, upper)] = True
        chosen = np.flatnonzero(active & ~loses)
        active[chosen] = False
        pending = chosen
        for _ in range(tries):
            if not len(pending):
                break
            k = len(pending)
            direction = rng.standard_normal((k, 3))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            step = direction * (radius[pending] * np.cbrt(rng.random(k)))[:, None]
            owner = np.repeat(np.arange(k), degree[pending])
            offset = np.arange(len(owner)) - np.repeat(np.cumsum(degree[pending]) -
                                                       degree[pending], degree[pending])
            tet = incident[np.repeat(start[pending], degree[pending]) + offset]
            corners = points[tets[tet]]
            corners[tets[tet] == pending[owner][:, None]] += step[owner]
            p0, p1, p2, p3 = (corners[:, i] for i in range(4))
            volume = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), p3 - p0) / 6.0
            bad = np.zeros(k, dtype=bool)
            bad[owner[volume <= keep * before[tet]]] = True
            points[pending[~bad]] += step[~bad]
            moved += int((~bad).sum())
            pending = pending[bad]
    return points, interior, moved, interior - moved


# ---------------------------------------------------------------- Laplace


def dirichlet_sets(shape, points, tets, region, aneurysm_caps):
    """(points with potential 0, points with potential 1) for --field laplace."""
    n = len(points)
    if shape == "aneurysm":
        if len(aneurysm_caps) < 2:
            raise RuntimeError("the aneurysm needs at least two caps (open ends) for the "
                               "Laplace field, it has %d" % len(aneurysm_caps))
        return aneurysm_caps[0], np.unique(np.concatenate(aneurysm_caps[1:]))
    faces = faces_of(tets)
    if shape == "torus-knot":
        faces, tet, first, count = faces
        pair = first[count == 2]
        across = pair[region[tet[pair]] != region[tet[pair + 1]]]
        disk = np.unique(faces[across].ravel())
        near0 = np.linalg.norm(points[disk] - knot_point(0.0), axis=1)
        near1 = np.linalg.norm(points[disk] - knot_point(math.pi), axis=1)
        return disk[near0 < near1], disk[near0 >= near1]
    on = np.flatnonzero(boundary_mask(n, tets, faces))
    if shape == "shell":
        centre, radius = SHELL_CAVITY
        # cavity points are radius from its centre, outer sphere points at least 1 - |centre|
        split = 0.5 * (radius + 1.0 - np.linalg.norm(centre))
        inner = np.linalg.norm(points[on] - centre, axis=1) < split
        return on[inner], on[~inner]
    lo, hi = points.min(axis=0), points.max(axis=0)
    tol = 1e-9 * (hi - lo).max()
    x = points[on, 0]
    return on[x <= lo[0] + tol], on[x >= hi[0] - tol]


def laplace(points, tets, zero, one, rtol=1e-12):
    """The P1 solution of the Laplace equation with potential 0 on zero and 1 on one.
    Returns (potential float64 [n], CG iterations, relative residual, converged)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n, m = len(points), len(tets)
    if not len(zero) or not len(one):
        raise RuntimeError("the Laplace field needs points with potential 0 and 1 "
                           "(%d and %d found)" % (len(zero), len(one)))
    if np.intersect1d(zero, one).size:
        raise RuntimeError("points with potential 0 and 1 overlap")
    # gradients of the barycentric coordinates: p - a = E xi with E's columns the edges
    # b - a, c - a, d - a, so grad xi_k is row k of E^-1, and grad l_a = -sum of the others
    p = points[tets]
    e = np.swapaxes(p[:, 1:] - p[:, :1], 1, 2)
    grads = np.empty((m, 4, 3))
    grads[:, 1:] = np.linalg.inv(e)
    grads[:, 0] = -grads[:, 1:].sum(axis=1)
    volume = np.abs(np.linalg.det(e)) / 6.0
    local = np.einsum("tik,tjk->tij", grads, grads) * volume[:, None, None]
    index = tets.astype(np.int64)
    stiffness = sp.coo_matrix((local.ravel(), (np.repeat(index, 4, axis=1).ravel(),
                                               np.tile(index, (1, 4)).ravel())),
                              shape=(n, n)).tocsr()
    value = np.zeros(n)
    value[one] = 1.0
    fixed = np.zeros(n, dtype=bool)
    fixed[zero] = fixed[one] = True
    free = np.flatnonzero(~fixed)
    rows = stiffness[free]
    a = rows[:, free].tocsr()
    b = -(rows[:, np.flatnonzero(fixed)] @ value[fixed])
    jacobi = sp.diags(1.0 / a.diagonal())
    iterations = [0]

    def count(_):
        iterations[0] += 1

    tolerance = "rtol" if "rtol" in inspect.signature(spla.cg).parameters else "tol"
    x, info = spla.cg(a, b, M=jacobi, maxiter=max(1000, 20 * len(free)), atol=0.0,
                      callback=count, **{tolerance: rtol})
    value[free] = x
    residual = float(np.linalg.norm(b - a @ x) / np.linalg.norm(b))
    return value, iterations[0], residual, info == 0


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
    ap.add_argument("--stl", metavar="PATH",
                    help="the vessel surface for --shape aneurysm, .stl or .stl.gz "
                         "(default: %s)" % DEFAULT_STL)
    ap.add_argument("--size", type=float, metavar="H",
                    help="target tet edge length (default: %s)" % ", ".join(
                        "%s %g" % kv for kv in DEFAULT_SIZE.items()))
    ap.add_argument("--seed", type=int, default=1,
                    help="seed for gmsh (Mesh.RandomSeed), --flip-fraction and --jitter "
                         "(default: 1)")
    ap.add_argument("--flip-fraction", type=float, default=0.0, metavar="F",
                    help="swap two vertices of this fraction of the tets, making them "
                         "negatively oriented (default: 0)")
    ap.add_argument("--slivers", action="store_true",
                    help="add a thin slab of sliver-rich tets across the solid")
    ap.add_argument("--sliver-thickness", type=float, metavar="T",
                    help="thickness of the --slivers slab (default: H / 100)")
    ap.add_argument("--jitter", type=float, default=0.0, metavar="F",
                    help="move each interior point randomly by up to F times its shortest "
                         "edge, inverting no tet (default: 0, off)")
    ap.add_argument("--field", action="append", choices=("laplace",), default=[],
                    help="add a point field: laplace adds 'potential', the P1 solution of "
                         "the Laplace equation (needs python3-scipy)")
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
    if not (args.jitter >= 0 and math.isfinite(args.jitter)):
        ap.error("--jitter must be 0 or positive")
    if args.stl is not None and args.shape != "aneurysm":
        ap.error("--stl is only for --shape aneurysm")
    if args.shape == "aneurysm" and args.slivers:
        ap.error("--slivers needs an OpenCASCADE solid, not --shape aneurysm")
    if args.shape == "aneurysm" and args.stl is None:
        args.stl = DEFAULT_STL
    if args.stl is not None and not os.path.isfile(args.stl):
        ap.error("no STL '%s'%s" % (args.stl, " (install Debian's gmsh-doc)"
                                    if args.stl == DEFAULT_STL else ""))
    if args.origin is not None:
        try:
            args.origin = np.array([float(v) for v in args.origin.split(",")])
            assert args.origin.shape == (3,)
        except (ValueError, AssertionError):
            ap.error("--origin takes three numbers: X,Y,Z")
    return args


def open_stl(path, folder):
    """The STL gmsh can merge: path itself, or path decompressed into folder if .gz."""
    if not path.endswith(".gz"):
        return path
    plain = os.path.join(folder, os.path.basename(path)[:-3] or "surface.stl")
    if not plain.lower().endswith(".stl"):
        plain += ".stl"
    with gzip.open(path, "rb") as packed, open(plain, "wb") as out:
        shutil.copyfileobj(packed, out)
    return plain


def main(argv):
    args = parse_args(argv)
    laplace_field = "laplace" in args.field
    start = time.perf_counter()
    caps = []
    gmsh.initialize(["make_tet_mesh"], readConfigFiles=False)
    try:
        with tempfile.TemporaryDirectory(prefix="make_tet_mesh-") as folder:
            gmsh.option.setNumber("General.Terminal", 1 if args.verbose else 0)
            gmsh.model.add(args.shape)
            stl = open_stl(args.stl, folder) if args.shape == "aneurysm" else None
            regions = build(args.shape, args.sliver_thickness if args.slivers else 0.0, stl)
        mesh_start = time.perf_counter()
        mesh(args.size, args.algo, args.threads, args.seed)
        mesh_time = time.perf_counter() - mesh_start
        points, tets, region, index = extract(regions)
        if args.shape == "aneurysm":
            names = [gmsh.model.getPhysicalName(2, tag)
                     for _, tag in sorted(gmsh.model.getPhysicalGroups(2))]
            caps = [physical_points(index, 2, name) for name in names if name != "wall"]
    except Exception as e:  # gmsh reports failures as plain Exceptions
        sys.exit("make_tet_mesh: gmsh failed: %s" % e)
    finally:
        gmsh.finalize()

    vol = signed_volumes(points, tets)
    wrong = vol < 0
    tets[wrong] = tets[wrong][:, [0, 1, 3, 2]]  # make every tet positive first
    jitter_note, jitter_time = "", ""
    if args.jitter > 0:
        jitter_start = time.perf_counter()
        points, interior, moved, stayed = jitter(points, tets, args.jitter, args.seed)
        jitter_note = ", jitter moved %d of %d interior points (%d stayed)" % (
            moved, interior, stayed)
        jitter_time = ", jitter %.1f s" % (time.perf_counter() - jitter_start)
    flipped = int(round(args.flip_fraction * len(tets)))
    if flipped:
        rng = np.random.default_rng(args.seed)
        pick = np.sort(rng.choice(len(tets), size=flipped, replace=False))
        tets[pick] = tets[pick][:, [0, 1, 3, 2]]
    vol = signed_volumes(points, tets)
    dihedral = min_dihedral_degrees(points, tets)

    lo, hi = points.min(axis=0), points.max(axis=0)
    ext = hi - lo
    origin = args.origin if args.origin is not None else lo + ext * [0.25, 0.5, 0.75]
    distance = np.linalg.norm(points - origin, axis=1).astype(np.float32)
    a, b = 4 * math.pi / ext[0], 3 * math.pi / ext[1]
    wave = (np.sin(a * points[:, 0]) * np.cos(b * points[:, 1]) +
            (points[:, 2] - lo[2]) / ext[2]).astype(np.float32)
    point_fields = {"distance": distance, "wave": wave}
    laplace_note, laplace_time, potential_note = "", "", ""
    if laplace_field:
        laplace_start = time.perf_counter()
        try:
            zero, one = dirichlet_sets(args.shape, points, tets, region, caps)
            value, iterations, residual, converged = laplace(points, tets, zero, one)
        except ImportError as e:
            sys.exit("make_tet_mesh: %s; --field laplace needs Debian's python3-scipy" % e)
        except RuntimeError as e:
            sys.exit("make_tet_mesh: --field laplace: %s" % e)
        potential = value.astype(np.float32)
        point_fields["potential"] = potential
        potential_note = " potential [%.4g, %.4g]" % (value.min(), value.max())
        laplace_note = ", laplace: %d points at 0, %d at 1, cg %d iterations, residual " \
                       "%.2g%s" % (len(zero), len(one), iterations, residual,
                                   "" if converged else " (NOT converged)")
        laplace_time = ", laplace %.1f s" % (time.perf_counter() - laplace_start)
        if not converged:
            print("make_tet_mesh: warning: the Laplace solve did not converge (residual "
                  "%.2g)" % residual, file=sys.stderr)

    try:
        write_vtu(args.out, points, tets, point_fields, {"region": region}, args.ascii)
    except OSError as e:
        sys.exit("make_tet_mesh: cannot write '%s': %s" % (args.out, e.strerror))

    counts = np.bincount(region, minlength=len(regions))
    print("make_tet_mesh: %s: %s size %g seed %d%s%s%s: %d tets (%s), %d points, "
          "bounds [%.4g, %.4g] x [%.4g, %.4g] x [%.4g, %.4g], point fields distance "
          "[%.4g, %.4g] wave [%.4g, %.4g]%s, cell field region [0, %d], %d negative "
          "(%d turned, %d flipped), %d degenerate, min dihedral < 5 deg: %d tets, "
          "< 1 deg: %d%s%s, mesh %.1f s%s%s, total %.1f s" % (
              args.out, args.shape, args.size, args.seed, " slivers" if args.slivers else "",
              " jitter %g" % args.jitter if args.jitter > 0 else "",
              " laplace" if laplace_field else "",
              len(tets), ", ".join("region %d: %d" % (r, c) for r, c in enumerate(counts)),
              len(points), lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], distance.min(),
              distance.max(), wave.min(), wave.max(), potential_note, len(regions) - 1,
              int((vol < 0).sum()), int(wrong.sum()), flipped, int((np.abs(vol) <= 0).sum()),
              int((dihedral < 5).sum()), int((dihedral < 1).sum()), jitter_note, laplace_note,
              mesh_time, jitter_time, laplace_time, time.perf_counter() - start))

if __name__ == "__main__":
    main(sys.argv[1:])
