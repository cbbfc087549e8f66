#!/usr/bin/python3
"""Writes a synthetic particle data set (issue 25): particles swirling on a torus around a box's
centre, for the particles demo scene, the browser tests and the page benchmark.

    /usr/bin/python3 tests/data/make_particles.py OUT [--count N] [--steps T]
        [--box X0,Y0,Z0,X1,Y1,Z1] [--missing F] [--seed S]

OUT ends in .csv (one row per particle and step: id, time, x, y, z, speed, velocity:0..2,
height) or .vtp.series (ParaView's file series, JSON, beside it one binary .vtp per step,
written by VTK, with point arrays id, speed, velocity (3 components) and height). Needs
Debian's python3-numpy (and python3-vtk9 for .vtp.series).

The motion: each particle circles the box's vertical axis at radius r on a torus (main
radius 0.72 of the box's larger horizontal half size, tube radius 0.22 of it) with the
angular speed of a Kepler orbit (omega ~ r^-1.5, so the torus shears), while it turns round
the tube once every 4 time units: helices that pass in front of and behind whatever lies at
the centre. Positions are exact functions of time (the velocity is their derivative), so a
renderer's blend between steps can be checked against them. --missing F leaves each particle
out of a fraction F of the steps (its id is absent there), as detected objects come and go.
"""
import argparse
import json
import os
import sys

import numpy as np


def motion(count, steps, box, seed, dt=0.1):
    lo, hi = np.array(box[:3], float), np.array(box[3:], float)
    c, h = (lo + hi) / 2, (hi - lo) / 2
    R = 0.72 * max(h[0], h[1])
    a = 0.22 * max(h[0], h[1])
    rng = np.random.default_rng(seed)
    theta0 = rng.uniform(0, 2 * np.pi, count)
    phi0 = rng.uniform(0, 2 * np.pi, count)
    rho = a * np.sqrt(rng.uniform(0, 1, count))  # uniform over the tube's cross-section
    for s in range(steps):
        t = s * dt
        phi = phi0 + 2 * np.pi * t / 4.0
        r = R + rho * np.cos(phi)
        omega = 1.2 * (R / r) ** 1.5
        theta = theta0 + omega * t
        z = c[2] + rho * np.sin(phi) * (h[2] / max(h[0], h[1]) * 1.6)
        x = c[0] + r * np.cos(theta)
        y = c[1] + r * np.sin(theta)
        # The derivative (omega depends on r, r on t: its chain term included).
        dphi = 2 * np.pi / 4.0
        dr = -rho * np.sin(phi) * dphi
        domega = -1.5 * omega / r * dr
        dtheta = omega + domega * t
        vx = dr * np.cos(theta) - r * np.sin(theta) * dtheta
        vy = dr * np.sin(theta) + r * np.cos(theta) * dtheta
        vz = rho * np.cos(phi) * dphi * (h[2] / max(h[0], h[1]) * 1.6)
        yield t, np.stack([x, y, z], 1), np.stack([vx, vy, vz], 1), z - lo[2]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('out')
    p.add_argument('--count', type=int, default=20000)
    p.add_argument('--steps', type=int, default=32)
    p.add_argument('--box', default='-1,-1,-1,1,1,1')
    p.add_argument('--missing', type=float, default=0.0)
    p.add_argument('--seed', type=int, default=7)
    a = p.parse_args()
    box = [float(v) for v in a.box.split(',')]
    if len(box) != 6:
        sys.exit('--box needs 6 numbers')
    rng = np.random.default_rng(a.seed + 1)
    ids = np.arange(a.count, dtype=np.int64)
    out_dir = os.path.dirname(os.path.abspath(a.out))
    os.makedirs(out_dir, exist_ok=True)
    if a.out.endswith('.csv'):
        with open(a.out, 'w') as f:
            f.write('id,time,x,y,z,speed,velocity:0,velocity:1,velocity:2,height\n')
            for t, xyz, v, height in motion(a.count, a.steps, box, a.seed):
                keep = rng.uniform(0, 1, a.count) >= a.missing
                speed = np.linalg.norm(v, axis=1)
                rows = np.column_stack([ids, np.full(a.count, t), xyz, speed, v, height])[keep]
                np.savetxt(f, rows, fmt=['%d', '%.6g'] + ['%.9g'] * 8, delimiter=',')
    elif a.out.endswith('.vtp.series'):
        from vtkmodules.util.numpy_support import numpy_to_vtk
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkPolyData
        from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter
        base = os.path.basename(a.out)[:-len('.vtp.series')]
        files = []
        for s, (t, xyz, v, height) in enumerate(motion(a.count, a.steps, box, a.seed)):
            keep = rng.uniform(0, 1, a.count) >= a.missing
            pd = vtkPolyData()
            pts = vtkPoints()
            pts.SetData(numpy_to_vtk(np.ascontiguousarray(xyz[keep], np.float32), deep=True))
            pd.SetPoints(pts)
            for name, arr in (('id', ids[keep]), ('speed', np.linalg.norm(v, axis=1)[keep].astype(np.float32)),
                              ('velocity', np.ascontiguousarray(v[keep], np.float32)), ('height', height[keep].astype(np.float32))):
                va = numpy_to_vtk(arr, deep=True)
                va.SetName(name)
                pd.GetPointData().AddArray(va)
            name = f'{base}_{s:04d}.vtp'
            w = vtkXMLPolyDataWriter()
            w.SetFileName(os.path.join(out_dir, name))
            w.SetInputData(pd)
            w.SetDataModeToAppended()
            w.EncodeAppendedDataOff()
            w.SetCompressorTypeToNone()
            if not w.Write():
                sys.exit(f'cannot write {name}')
            files.append({'name': name, 'time': round(t, 9)})
        with open(a.out, 'w') as f:
            json.dump({'file-series-version': '1.0', 'files': files}, f, indent=1)
    else:
        sys.exit('OUT must end in .csv or .vtp.series')


if __name__ == '__main__':
    main()
