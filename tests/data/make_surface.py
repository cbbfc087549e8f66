#!/usr/bin/python3
"""Writes triangle surfaces for the surface ray tracer's tests and benchmarks (issue 18).

    /usr/bin/python3 tests/data/make_surface.py OUT.{vtp,stl,ply,obj} [--shape brain]
        [--resample F] [--iso V] [--res N] [--nifti PATH]

Needs Debian's python3-vtk9 (run it with /usr/bin/python3). Shapes:

  brain   the iso surface of the ch2better MRI template (Debian's mricron-data,
          /usr/share/mricron/templates/ch2better.nii.gz; --nifti PATH takes another
          NIfTI) at --iso V (default 40: the head's skin and the skull's outside), by VTK's
          flying edges after resampling the volume by --resample F (default 1: about 2.2 M
          triangles; 0.68 gives about 1 M, 0.25 about 140 k). A real scan's surface: many
          small, irregular triangles, thin sheets and cavities.
  sphere  a UV sphere of radius 1 about the origin with --res N (default 64) segments in
          longitude and N / 2 in latitude: the analytic case (its depth is known).
  torus   a torus (radii 1 and 0.35) with N x N / 2 quads split into triangles.

Point fields: "distance" (Float32, distance to the point at fractions (0.25, 0.5, 0.75)
of the bounding box, as tests/data/make_tet_mesh.py) and "wave" (Float32,
sin(4 pi x / dx) cos(3 pi y / dy) + (z - zmin) / dz). .vtp (binary, appended raw) and
.ply keep the fields; .stl and .obj hold geometry only. Points are merged (shared by the
triangles around them), so the renderer's smooth normals apply.
"""
import argparse
import math
import sys

import vtk
from vtk.util import numpy_support
import numpy as np


def brain(args):
    reader = vtk.vtkNIFTIImageReader()
    reader.SetFileName(args.nifti)
    reader.Update()
    src = reader.GetOutputPort()
    if args.resample != 1.0:
        res = vtk.vtkImageResample()
        res.SetInputConnection(src)
        res.SetAxisMagnificationFactor(0, args.resample)
        res.SetAxisMagnificationFactor(1, args.resample)
        res.SetAxisMagnificationFactor(2, args.resample)
        res.SetInterpolationModeToLinear()
        src = res.GetOutputPort()
    fe = vtk.vtkFlyingEdges3D()
    fe.SetInputConnection(src)
    fe.SetValue(0, args.iso)
    fe.ComputeNormalsOff()
    fe.ComputeScalarsOff()
    fe.Update()
    return fe.GetOutput()


def sphere(args):
    s = vtk.vtkSphereSource()
    s.SetRadius(1.0)
    s.SetThetaResolution(args.res)
    s.SetPhiResolution(max(3, args.res // 2))
    s.SetOutputPointsPrecision(vtk.vtkAlgorithm.DOUBLE_PRECISION)
    s.Update()
    return s.GetOutput()


def torus(args):
    p = vtk.vtkParametricTorus()
    p.SetRingRadius(1.0)
    p.SetCrossSectionRadius(0.35)
    f = vtk.vtkParametricFunctionSource()
    f.SetParametricFunction(p)
    f.SetUResolution(args.res)
    f.SetVResolution(max(3, args.res // 2))
    f.SetOutputPointsPrecision(vtk.vtkAlgorithm.DOUBLE_PRECISION)
    f.GenerateTextureCoordinatesOff()
    f.SetScalarModeToNone()
    f.Update()
    return f.GetOutput()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--shape", choices=["brain", "sphere", "torus"], default="brain")
    ap.add_argument("--resample", type=float, default=1.0)
    ap.add_argument("--iso", type=float, default=40.0)
    ap.add_argument("--res", type=int, default=64)
    ap.add_argument("--nifti", default="/usr/share/mricron/templates/ch2better.nii.gz")
    args = ap.parse_args()
    poly = {"brain": brain, "sphere": sphere, "torus": torus}[args.shape](args)
    # Triangles only, points merged, no normals (the renderer computes its own).
    tri = vtk.vtkTriangleFilter()
    tri.SetInputData(poly)
    clean = vtk.vtkCleanPolyData()
    clean.SetInputConnection(tri.GetOutputPort())
    clean.PointMergingOn()
    clean.ConvertPolysToLinesOff()  # triangles that merging made degenerate stay (a hard case)
    clean.ConvertLinesToPointsOff()
    clean.SetTolerance(0.0)
    clean.Update()
    poly = clean.GetOutput()
    poly.GetPointData().Initialize()
    pts = numpy_support.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = np.maximum(hi - lo, 1e-30)
    origin = lo + np.array([0.25, 0.5, 0.75]) * size
    fields = {
        "distance": np.linalg.norm(pts - origin, axis=1),
        "wave": np.sin(4 * math.pi * (pts[:, 0] - lo[0]) / size[0]) * np.cos(3 * math.pi * (pts[:, 1] - lo[1]) / size[1])
        + (pts[:, 2] - lo[2]) / size[2],
    }
    for name, values in fields.items():
        a = numpy_support.numpy_to_vtk(values.astype(np.float32), deep=True)
        a.SetName(name)
        poly.GetPointData().AddArray(a)
    out = args.out
    if out.endswith(".vtp"):
        w = vtk.vtkXMLPolyDataWriter()
        w.SetDataModeToAppended()
        w.EncodeAppendedDataOff()
    elif out.endswith(".stl"):
        w = vtk.vtkSTLWriter()
        w.SetFileTypeToBinary()
    elif out.endswith(".ply"):
        w = vtk.vtkPLYWriter()
        w.SetFileTypeToBinary()
    elif out.endswith(".obj"):
        w = vtk.vtkOBJWriter()
    else:
        sys.exit("make_surface.py: OUT must end in .vtp, .stl, .ply or .obj")
    w.SetFileName(out)
    w.SetInputData(poly)
    if not w.Write():
        sys.exit("make_surface.py: VTK could not write " + out)
    print("%s: %d triangles, %d points" % (out, poly.GetNumberOfCells(), poly.GetNumberOfPoints()))


if __name__ == "__main__":
    main()
