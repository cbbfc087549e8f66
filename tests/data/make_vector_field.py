#!/usr/bin/python3
"""Writes analytic vector fields on a grid, for the tracer tests and benchmarks (issue 25).

    /usr/bin/python3 tests/data/make_vector_field.py OUT.vtk [--shape rotation|uniform] [--n N]
    /usr/bin/python3 tests/data/make_vector_field.py OUT.vtu [--n N]      # tets (python3-vtk9)

A legacy ASCII VTK STRUCTURED_POINTS file over [-1, 1]^3 with N points per axis (default 17)
and one vector array "velocity" (loaded as the fields velocity[0], velocity[1], velocity[2]):

  rotation   (-y, x, 0): circles about the z axis, period 2 pi
  uniform    (1, 0.5, 0)

Both are linear in x, y, z, so trilinear interpolation reproduces them exactly and the tracers'
errors are the integrator's. No dependencies beyond Python.

OUT.vtu: a tet mesh instead (VTK's triangle filter over the unit cube's N^3 grid, Debian's
python3-vtk9) with "velocity" = (-(y - 0.5), x - 0.5, 0), the rotation about the cube's
vertical centre line: linear, so P1 interpolation in each tet is exact too.
"""
import argparse


def write(path, shape="rotation", n=17):
    h = 2.0 / (n - 1)
    lines = ["# vtk DataFile Version 3.0", f"{shape} field", "ASCII", "DATASET STRUCTURED_POINTS",
             f"DIMENSIONS {n} {n} {n}", "ORIGIN -1 -1 -1", f"SPACING {h} {h} {h}",
             f"POINT_DATA {n ** 3}", "VECTORS velocity float"]
    for k in range(n):
        for j in range(n):
            for i in range(n):
                x, y = -1 + h * i, -1 + h * j
                lines.append(f"{-y} {x} 0" if shape == "rotation" else "1 0.5 0")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def write_tets(path, n=6):
    import numpy as np
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkFiltersGeneral import vtkDataSetTriangleFilter
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    img = vtkImageData()
    img.SetDimensions(n, n, n)
    img.SetSpacing(1.0 / (n - 1), 1.0 / (n - 1), 1.0 / (n - 1))
    tf = vtkDataSetTriangleFilter()
    tf.SetInputData(img)
    tf.Update()
    ug = tf.GetOutput()
    pts = np.array([ug.GetPoint(i) for i in range(ug.GetNumberOfPoints())])
    v = np.stack([-(pts[:, 1] - 0.5), pts[:, 0] - 0.5, np.zeros(len(pts))], 1)
    arr = numpy_to_vtk(np.ascontiguousarray(v, np.float32), deep=True)
    arr.SetName("velocity")
    ug.GetPointData().AddArray(arr)
    w = vtkXMLUnstructuredGridWriter()
    w.SetFileName(path)
    w.SetInputData(ug)
    if not w.Write():
        raise SystemExit(f"cannot write {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--shape", choices=["rotation", "uniform"], default="rotation")
    ap.add_argument("--n", type=int, default=17)
    a = ap.parse_args()
    if a.out.endswith(".vtu"):
        write_tets(a.out, a.n)
    else:
        write(a.out, a.shape, a.n)


if __name__ == "__main__":
    main()
