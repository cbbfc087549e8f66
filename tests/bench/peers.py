#!/usr/bin/env python3
"""Raystream against peer renderers: same run, same data, same camera path, same threads.

    /usr/bin/python3 tests/bench/peers.py [--bin build/bin/raystream] [--frames N] [--quick]
        [--tet-frames N] [--tet-level Q] [--threads N] [--zsweep] [--images DIR]

Prints markdown tables (stdout; progress goes to stderr), writes the numbers to
tests/bench/plots/peers.json and a bar plot to tests/bench/plots/peers.png. About 8 minutes
on 2 cores (10-11 minutes with --zsweep); --quick is a smoke run of under a minute
(3 frames, 128x128, gen:tetcube:4). --replot peers.json redraws the plot from stored numbers.

What runs
---------
Ours: `raystream bench --json --threads T --size WxH --frames N` (medians of the frame
times after a warm-up frame) and `raystream render --camera-path` for the images compared.

Peers, each timed frame by frame over the same orbit (`Render()` + `WaitForCompletion()`,
i.e. until the image is finished, median after one warm-up frame at frame 0's camera):
  * grid (the default scene's MRI, /usr/share/mricron/templates/ch2better.nii.gz, read with
    VTK's vtkNIFTIImageReader as ours does: 301 x 370 x 316 uint8, 0.5 mm):
      - VTK vtkFixedPointVolumeRayCastMapper (CPU ray caster), MIP and composite, T threads,
        one ray per pixel, trilinear, sample distance 0.5 cell (= our default step), no
        shading, no automatic sample-distance adjustment;
      - VTK vtkFlyingEdges3D (T threads, vtkSMPTools STDThread) + vtkPolyDataMapper: the
        extraction time per iso value, the first frame after it (upload + draw), and the
        frame time over the orbit;
      - NumPy brute-force MIP: every ray of the same perspective camera sampled trilinearly
        every 0.5 cell from box entry to exit (touches every voxel; T processes), and
        np.max(volume, axis) (orthographic, the memory-bound floor of touching every voxel).
  * tets (gen:tetcube:Q, default Q = 6, 1.31 M tets): raystream cannot write meshes, so the
    script builds the same mesh in NumPy following server/src/data/generators/generators.cpp
    (same points, tets, orientation and `distance` field) and checks it by writing a .vtu
    and reading it back with `raystream info` (tets, points, value range, bounds):
      - VTK vtkUnstructuredGridVolumeRayCastMapper (Bunyk ray casting, T threads),
        vtkProjectedTetrahedraMapper (GPU-style projection, here on llvmpipe with
        LP_NUM_THREADS = T), and with --zsweep vtkUnstructuredGridVolumeZSweepMapper
        (single-threaded, ~70 s a frame at Q = 6: two frames of the path, no warm-up);
      - VTK vtkContourFilter on the unstructured grid + vtkPolyDataMapper (iso latency and
        frame time), against our iso mode.
Transfer functions are the same on both sides, written out as points: grids
tests/bench/brain_tf.json (opacity per a 32nd of the box diagonal, ours' default unit
distance), tets the documented default (viridis, opacity 0.5 x^2) sampled at 17 points.
MIP is grey (value - min) / (max - min) on both sides.

Iso-change latency: ours needs no rebuild for a new iso value (the implicit min/max tree is
built once per field and cached by (data, field, tree type), never by iso value; the
server keeps it across `set_params`), so ours is the frame time at the new iso value
(`raystream bench --mode iso --iso V`, median); the one-time tree build per data set is
listed apart. VTK's is extraction + the first frame with the new triangles.

Offscreen rendering: the PyPI `vtk` wheel (pinned below) is installed into build/peers-venv
(git-ignored; created with `python3 -m venv --system-site-packages` if missing, so Debian's
PIL stays usable). Without a display the wheel falls back from X to its EGL render window;
the script asks for it directly (VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow), which gives
Mesa's surfaceless EGL with llvmpipe (software OpenGL on the same cores). No Xvfb and no
OSMesa wheel needed. The ray casters compute on the CPU themselves; llvmpipe only draws
their image (and rasterizes the triangles of the iso peers and projected tetrahedra).

Camera: ours' thesis protocol as built in server/src/cli/cmd_bench.cpp and orbitCameras()
(server/src/render/scene_json.cpp): frame i rotates view direction (0, 0, 1) and up
(0, 1, 0) by 2 pi i / N about (1, 1, 0); eye = centre + direction x box diagonal; 45 degree
vertical field of view; near/far fitted to the box as resolveCamera() does. The same
eye, focal point, up, view angle and clipping range are given to vtkCamera. Differences:
VTK's ray casters place samples from their own ray origin (fixed-point positions in the
fixed-point mapper), and pixel rounding of VTK's image-to-screen texture may shift by
sub-pixels; image errors therefore include these.

Threads: ours `--threads T`; VTK mappers SetNumberOfThreads(T) and
vtkMultiThreader global maximum T; vtkSMPTools STDThread backend with T threads; llvmpipe
LP_NUM_THREADS = T; NumPy in T processes. T defaults to the number of cores.
"""
import argparse
import gzip
import json
import math
import multiprocessing
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
from plot_util import font  # noqa: E402  (shared with sweeps.py and dvr_bench.py)
VENV = ROOT / "build" / "peers-venv"
VTK_VERSION = "9.7.2"
VTK_REQUIREMENT = f"vtk=={VTK_VERSION}"
CH2 = "/usr/share/mricron/templates/ch2better.nii.gz"
BRAIN_TF = HERE / "brain_tf.json"
ORBIT_AXIS = (1.0, 1.0, 0.0)
FOV_Y_DEG = 45.0
# The default scene's iso-surface colour (configs/scenes/default.json) for the VTK surfaces.
SURFACE_RGB = (0.93, 0.82, 0.74)
# matplotlib's viridis, 9 samples, as in server/src/render/shading/colormap.cpp.
VIRIDIS = [(0.000, (0.267, 0.005, 0.329)), (0.125, (0.279, 0.175, 0.483)), (0.250, (0.230, 0.322, 0.546)),
           (0.375, (0.173, 0.449, 0.558)), (0.500, (0.128, 0.567, 0.551)), (0.625, (0.158, 0.684, 0.502)),
           (0.750, (0.369, 0.789, 0.383)), (0.875, (0.678, 0.864, 0.190)), (1.000, (0.993, 0.906, 0.144))]


def log(*args):
    print("peers:", *args, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------------------
# Camera path: the protocol of `raystream bench`.
# ----------------------------------------------------------------------------------------

def rotate(v, axis, angle):
    """Rodrigues' rotation of v about the unit axis (right-handed, as glm::rotate)."""
    v, k = np.asarray(v, float), np.asarray(axis, float)
    return v * math.cos(angle) + np.cross(k, v) * math.sin(angle) + k * np.dot(k, v) * (1.0 - math.cos(angle))


def orbit_cameras(lo, hi, frames):
    """Frame i of N: (eye, target, up, fov, near, far) as cmd_bench.cpp + resolveCamera()."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    center, diag = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    axis = np.asarray(ORBIT_AXIS) / np.linalg.norm(ORBIT_AXIS)
    corners = np.array([[(hi if (c >> a) & 1 else lo)[a] for a in range(3)] for c in range(8)])
    cams = []
    for i in range(frames):
        angle = 2.0 * math.pi * i / frames
        direction, up = rotate((0, 0, 1), axis, angle), rotate((0, 1, 0), axis, angle)
        eye = center + direction / np.linalg.norm(direction) * diag
        z = (corners - eye) @ (-direction)
        near = max(z.min() * 0.99, 1e-3 * diag)
        far = max(z.max() * 1.01, 2.0 * near)
        cams.append({"eye": eye.tolist(), "target": center.tolist(), "up": up.tolist(), "fov": FOV_Y_DEG,
                     "near": float(near), "far": float(far)})
    return cams


def saved_frames(frames, count):
    """Frames whose images are compared: evenly spread, as `bench --reference-frames`."""
    count = max(1, min(frames, count))
    return sorted({int(i * frames / count) for i in range(count)})


# ----------------------------------------------------------------------------------------
# Data: the NIfTI volume for NumPy, the tet cube of generators.cpp, transfer functions.
# ----------------------------------------------------------------------------------------

def read_nifti(path):
    """Voxels as an array [k, j, i] (x fastest, as stored and as VTK reads them) + spacing."""
    raw = gzip.open(path).read() if path.endswith(".gz") else Path(path).read_bytes()
    e = "<" if struct.unpack("<i", raw[:4])[0] == 348 else ">"
    dim = struct.unpack(e + "8h", raw[40:56])
    datatype = struct.unpack(e + "h", raw[70:72])[0]
    pixdim = struct.unpack(e + "8f", raw[76:108])
    offset = int(struct.unpack(e + "f", raw[108:112])[0])
    types = {2: np.uint8, 4: np.int16, 8: np.int32, 16: np.float32, 64: np.float64, 256: np.int8, 512: np.uint16}
    nx, ny, nz = dim[1:4]
    vol = np.frombuffer(raw, np.dtype(types[datatype]).newbyteorder(e), nx * ny * nz, offset).reshape(nz, ny, nx)
    if pixdim[0] < 0:  # qfac -1: VTK's reader (and so raystream) reverses the slices
        vol = vol[::-1]
    return np.ascontiguousarray(vol), tuple(abs(float(s)) for s in pixdim[1:4])


def tetcube(q):
    """gen:tetcube:Q exactly as generateTetCube(): points, tets (int64), distance (float32)."""
    n = 1 << q
    m = n + 1
    k, j, i = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
    points = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(np.float64) / n  # id (k m + j) m + i
    distance = np.linalg.norm(points, axis=1).astype(np.float32)
    k, j, i = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"))
    c = np.arange(8)  # cube corner c = i + 2j + 4k
    corner = ((k[:, None] + ((c >> 2) & 1)) * m + j[:, None] + ((c >> 1) & 1)) * m + i[:, None] + (c & 1)
    even = np.array([[1, 2, 4, 7], [0, 1, 2, 4], [3, 1, 2, 7], [5, 1, 4, 7], [6, 2, 4, 7]])
    odd = np.array([[0, 3, 5, 6], [1, 0, 3, 5], [2, 0, 3, 6], [4, 0, 5, 6], [7, 3, 5, 6]])
    is_odd = ((i + j + k) & 1).astype(bool)
    tets = np.where(is_odd[:, None, None], corner[:, odd], corner[:, even]).reshape(-1, 4).astype(np.int64)
    p = points[tets]
    volume = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])
    neg = volume < 0.0  # negative orientation: swap the last two vertices
    tets[neg, 2], tets[neg, 3] = tets[neg, 3].copy(), tets[neg, 2].copy()
    return points, tets, distance


def viridis(x):
    for (x0, c0), (x1, c1) in zip(VIRIDIS, VIRIDIS[1:]):
        if x <= x1:
            f = (x - x0) / (x1 - x0)
            return [round(a + f * (b - a), 6) for a, b in zip(c0, c1)]
    return list(VIRIDIS[-1][1])


def tet_default_tf():
    """The tets' documented default (colour map, opacity 0.5 x^2) as 17 explicit points."""
    return [[x] + viridis(x) + [round(0.5 * x * x, 6)] for x in (k / 16 for k in range(17))]


MIP_TF = [[0.0, 0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0]]  # grey = windowed value


# ----------------------------------------------------------------------------------------
# Ours: the raystream binary.
# ----------------------------------------------------------------------------------------

class Ours:
    def __init__(self, binary, threads, width, height):
        self.binary, self.threads, self.width, self.height = binary, threads, width, height

    def run(self, *args):
        cmd = [self.binary, *map(str, args)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"peers: {' '.join(cmd)} failed:\n{p.stderr}")
        return p.stdout

    def bench(self, data, mode, frames, *extra):
        args = ["bench", "--data", data, "--mode", mode, "--frames", frames, "--threads", self.threads,
                "--size", f"{self.width}x{self.height}", "--json", *extra]
        out = json.loads(self.run(*args))
        shown = [os.path.relpath(a, ROOT) if isinstance(a, Path) and a.is_relative_to(ROOT) else
                 Path(a).name if isinstance(a, Path) else str(a) for a in args if a != "--json"]
        out["cmd"] = "raystream " + " ".join(shown)
        return out

    def info(self, data):
        return json.loads(self.run("info", data, "--json"))

    def render(self, obj, cameras, workdir, name):
        """Renders the cameras with the bench's scene (one object, default light, black)."""
        scene, path = Path(workdir) / f"{name}_scene.json", Path(workdir) / f"{name}_path.json"
        scene.write_text(json.dumps({"objects": [obj], "background": [0, 0, 0],
                                     "size": [self.width, self.height]}))
        path.write_text(json.dumps({"cameras": [{"eye": c["eye"], "target": c["target"], "up": c["up"],
                                                 "fov_y_deg": c["fov"]} for c in cameras]}))
        pattern = str(Path(workdir) / f"{name}_%04d.png")
        self.run("render", "--scene", scene, "--camera-path", path, "--size", f"{self.width}x{self.height}",
                 "--threads", self.threads, "--out", pattern)
        return [pattern % i for i in range(len(cameras))]


# ----------------------------------------------------------------------------------------
# The VTK side: this file run by the venv's Python with --worker JOB.json.
# ----------------------------------------------------------------------------------------

def ensure_venv():
    """build/peers-venv with the PyPI vtk wheel; created on first use. The venv sees Debian's
    site-packages (numpy, PIL), which may hold Debian's own VTK (python3-vtk9): the wheel
    installed into the venv shadows it, and the probe makes sure that is the one imported."""
    python = VENV / "bin" / "python"
    probe_code = "import vtk, PIL; print(vtk.vtkVersion.GetVTKVersion(), vtk.__file__)"

    def probe():
        p = subprocess.run([str(python), "-c", probe_code], capture_output=True, text=True)
        if p.returncode != 0:
            return None
        version, where = p.stdout.split()
        return version if version == VTK_VERSION and Path(where).resolve().is_relative_to(VENV.resolve()) else None

    if not python.exists():
        log(f"creating {VENV} and installing {VTK_REQUIREMENT} from PyPI")
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(VENV)], check=True)
    if probe() is None:
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", VTK_REQUIREMENT], check=True)
        if probe() is None:
            sys.exit(f"peers: {python} does not import the {VTK_REQUIREMENT} wheel from its own site-packages")
    return python


class VtkRunner:
    def __init__(self, python, threads, width, height, workdir):
        self.python, self.threads, self.width, self.height = python, threads, width, height
        self.workdir, self.count = Path(workdir), 0

    def run(self, kind, **job):
        self.count += 1
        job.update(kind=kind, threads=self.threads, width=self.width, height=self.height,
                   out=str(self.workdir / f"vtk{self.count}"), result=str(self.workdir / f"vtk{self.count}.json"))
        job_path = self.workdir / f"job{self.count}.json"
        job_path.write_text(json.dumps(job))
        env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", LP_NUM_THREADS=str(self.threads))
        p = subprocess.run([str(self.python), __file__, "--worker", str(job_path)], env=env,
                           capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"peers: VTK worker {kind} failed:\n{p.stderr[-4000:]}")
        return json.loads(Path(job["result"]).read_text())


def worker(job_path):
    import vtk
    from vtkmodules.util import numpy_support
    from PIL import Image

    job = json.loads(Path(job_path).read_text())
    n, w, h = job["threads"], job["width"], job["height"]
    vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(n)
    vtk.vtkMultiThreader.SetGlobalDefaultNumberOfThreads(n)
    vtk.vtkSMPTools.SetBackend("STDThread")
    vtk.vtkSMPTools.Initialize(n)
    os.makedirs(job["out"], exist_ok=True)
    cameras, save = job["cameras"], set(job.get("save", []))

    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(w, h)
    window.SetMultiSamples(0)
    renderer = vtk.vtkRenderer()
    renderer.SetBackground(0, 0, 0)
    window.AddRenderer(renderer)

    def set_camera(c):
        cam = renderer.GetActiveCamera()
        cam.SetPosition(*c["eye"])
        cam.SetFocalPoint(*c["target"])
        cam.SetViewUp(*c["up"])
        cam.SetViewAngle(c["fov"])
        cam.SetClippingRange(c["near"], c["far"])

    def frame(c):
        set_camera(c)
        t = time.perf_counter()
        window.Render()
        window.WaitForCompletion()
        return 1e3 * (time.perf_counter() - t)

    def grab(path):
        w2i = vtk.vtkWindowToImageFilter()
        w2i.SetInput(window)
        w2i.SetInputBufferTypeToRGB()
        w2i.ReadFrontBufferOff()
        w2i.Update()
        rgb = numpy_support.vtk_to_numpy(w2i.GetOutput().GetPointData().GetScalars()).reshape(h, w, 3)
        Image.fromarray(np.ascontiguousarray(rgb[::-1])).save(path)  # VTK's rows are bottom-up
        return path

    def orbit(frames=None):
        """Warm-up at frame 0, then every frame (or the listed ones): times and images."""
        indices = range(len(cameras)) if frames is None else frames
        out = {"warmup_ms": frame(cameras[0]) if frames is None else None, "ms": [], "images": {}}
        for f in indices:
            out["ms"].append(frame(cameras[f]))
            if f in save:
                out["images"][str(f)] = grab(f"{job['out']}/frame_{f:04d}.png")
        out["median_ms"] = statistics.median(out["ms"])
        return out

    def transfer(points, lo, hi):
        color, opacity = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
        for x, r, g, b, a in points:
            color.AddRGBPoint(lo + x * (hi - lo), r, g, b)
            opacity.AddPoint(lo + x * (hi - lo), a)
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(color)
        prop.SetScalarOpacity(opacity)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOff()
        if job.get("unit_distance"):
            prop.SetScalarOpacityUnitDistance(job["unit_distance"])
        return prop

    def unstructured_grid():
        points, tets, distance = tetcube(job["level"])
        grid = vtk.vtkUnstructuredGrid()
        vp = vtk.vtkPoints()
        vp.SetData(numpy_support.numpy_to_vtk(points, deep=True))
        grid.SetPoints(vp)
        cells = vtk.vtkCellArray()
        offsets = np.arange(0, 4 * len(tets) + 1, 4, dtype=np.int64)
        cells.SetData(numpy_support.numpy_to_vtkIdTypeArray(offsets, deep=True),
                      numpy_support.numpy_to_vtkIdTypeArray(tets.ravel(), deep=True))
        grid.SetCells(vtk.VTK_TETRA, cells)
        scalars = numpy_support.numpy_to_vtk(distance, deep=True)
        scalars.SetName("distance")
        grid.GetPointData().SetScalars(scalars)
        return grid

    def surface(source):
        mapper = vtk.vtkPolyDataMapper()
        mapper.SetInputConnection(source.GetOutputPort())
        mapper.ScalarVisibilityOff()
        actor = vtk.vtkActor()
        actor.SetMapper(mapper)
        actor.GetProperty().SetColor(*SURFACE_RGB)
        renderer.AddActor(actor)

    def iso_run(source, isos, main_iso):
        """Per iso value: extraction, first frame (the latency); the orbit at main_iso."""
        source.SetValue(0, isos[-1])  # warm-up: GL context, shaders, a first upload
        source.Update()
        frame(cameras[0])
        out = {"isos": []}
        for iso in isos:
            source.SetValue(0, iso)
            t = time.perf_counter()
            source.Update()
            extract_ms = 1e3 * (time.perf_counter() - t)
            first_ms = frame(cameras[0])
            tris = source.GetOutput().GetNumberOfCells()
            out["isos"].append({"iso": iso, "extract_ms": extract_ms, "first_frame_ms": first_ms,
                                "latency_ms": extract_ms + first_ms, "triangles": tris})
            if iso == main_iso:
                out["orbit"] = orbit()
                out["orbit"]["iso"] = iso
        return out

    kind = job["kind"]
    result = {"window": window.GetClassName(), "vtk": vtk.vtkVersion.GetVTKVersion()}
    if kind in ("grid_volume", "grid_iso"):
        reader = vtk.vtkNIFTIImageReader()
        reader.SetFileName(job["data"])
        reader.Update()
        image = reader.GetOutput()
        result["dims"] = list(image.GetDimensions())
        if kind == "grid_volume":
            mapper = vtk.vtkFixedPointVolumeRayCastMapper()
            mapper.SetInputData(image)
            mapper.SetNumberOfThreads(n)
            mapper.AutoAdjustSampleDistancesOff()
            mapper.LockSampleDistanceToInputSpacingOff()
            mapper.SetSampleDistance(job["sample_distance"])
            mapper.SetInteractiveSampleDistance(job["sample_distance"])
            mapper.SetImageSampleDistance(1.0)
            mapper.SetMinimumImageSampleDistance(1.0)
            mapper.SetMaximumImageSampleDistance(1.0)
            mapper.SetBlendModeToMaximumIntensity() if job["blend"] == "mip" else mapper.SetBlendModeToComposite()
            volume = vtk.vtkVolume()
            volume.SetMapper(mapper)
            volume.SetProperty(transfer(job["tf"], *job["window"]))
            renderer.AddVolume(volume)
            result.update(orbit(), threads=mapper.GetNumberOfThreads())
        else:
            fe = vtk.vtkFlyingEdges3D()
            fe.SetInputData(image)
            fe.ComputeNormalsOn()
            fe.ComputeGradientsOff()
            fe.ComputeScalarsOff()
            surface(fe)
            result.update(iso_run(fe, job["isos"], job["main_iso"]))
    elif kind == "tet_vtu":
        writer = vtk.vtkXMLUnstructuredGridWriter()
        writer.SetFileName(job["path"])
        writer.SetInputData(unstructured_grid())
        writer.SetDataModeToAppended()
        writer.EncodeAppendedDataOff()
        writer.Write()
        result["path"] = job["path"]
    elif kind == "tet_volume":
        grid = unstructured_grid()
        name = job["mapper"]
        if name == "raycast":
            mapper = vtk.vtkUnstructuredGridVolumeRayCastMapper()
            mapper.SetNumberOfThreads(n)
        elif name == "projected":
            mapper = vtk.vtkProjectedTetrahedraMapper()
        else:
            mapper = vtk.vtkUnstructuredGridVolumeZSweepMapper()
        if hasattr(mapper, "SetImageSampleDistance"):
            mapper.AutoAdjustSampleDistancesOff()
            mapper.SetImageSampleDistance(1.0)
        mapper.SetInputData(grid)
        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(transfer(job["tf"], *job["window"]))
        renderer.AddVolume(volume)
        result.update(orbit(job.get("frames_only")))
        result["threads"] = mapper.GetNumberOfThreads() if hasattr(mapper, "GetNumberOfThreads") else 1
    elif kind == "tet_iso":
        contour = vtk.vtkContourFilter()
        contour.SetInputData(unstructured_grid())
        contour.ComputeNormalsOn()
        contour.ComputeScalarsOff()
        surface(contour)
        result.update(iso_run(contour, job["isos"], job["main_iso"]))
    caps = window.ReportCapabilities() or ""
    result["gl_renderer"] = next((line.split(":", 1)[1].strip() for line in caps.splitlines()
                                  if line.startswith("OpenGL renderer")), "")
    Path(job["result"]).write_text(json.dumps(result))


# ----------------------------------------------------------------------------------------
# NumPy brute-force MIP (touches every voxel).
# ----------------------------------------------------------------------------------------

_VOLUME = None  # the volume for the forked worker processes


def _mip_rows(args):
    """MIP of image rows [r0, r1): trilinear samples every `step` world units, box entry to exit."""
    cam, width, height, spacing, step, r0, r1 = args
    vol = _VOLUME
    nz, ny, nx = vol.shape
    flat = vol.ravel()
    eye, target, up = (np.asarray(cam[k], np.float64) for k in ("eye", "target", "up"))
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    th = math.tan(math.radians(cam["fov"]) / 2.0)
    xs = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * th * width / height
    ys = (1.0 - 2.0 * (np.arange(r0, r1) + 0.5) / height) * th
    d = f + xs[None, :, None] * r + ys[:, None, None] * u
    d = (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)
    # In voxel-index units: p = o + t * dv for t in world units along the unit direction.
    sp = np.asarray(spacing)
    o, dv = eye / sp, d / sp
    hi = np.array([nx - 1, ny - 1, nz - 1], np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dv
        ta, tb = (0.0 - o) * inv, (hi - o) * inv
    t0 = np.nanmax(np.minimum(ta, tb), axis=1)
    t1 = np.nanmin(np.maximum(ta, tb), axis=1)
    count = np.where(t1 > t0, np.floor((t1 - t0) / step) + 1, 0).astype(np.int64)
    order = np.argsort(-count, kind="stable")  # longest rays first: the active rays are a prefix
    cnt, t0s = count[order], t0[order].astype(np.float32)
    ox, oy, oz = (np.float32(c) for c in o)
    dx, dy, dz = (dv[order, a].astype(np.float32) for a in range(3))
    best = np.zeros(len(order), np.float32)
    neg_cnt = -cnt
    lim = np.array([nx - 2, ny - 2, nz - 2])
    for k in range(int(cnt[0]) if len(cnt) else 0):
        a = int(np.searchsorted(neg_cnt, -k, side="left"))  # rays with cnt > k
        t = t0s[:a] + np.float32(k * step)
        px, py, pz = ox + t * dx[:a], oy + t * dy[:a], oz + t * dz[:a]
        ix = np.clip(px.astype(np.int32), 0, lim[0])
        iy = np.clip(py.astype(np.int32), 0, lim[1])
        iz = np.clip(pz.astype(np.int32), 0, lim[2])
        fx, fy, fz = np.clip(px - ix, 0, 1), np.clip(py - iy, 0, 1), np.clip(pz - iz, 0, 1)
        base = (iz * ny + iy) * nx + ix
        c00 = flat[base] * (1 - fx) + flat[base + 1] * fx
        c10 = flat[base + nx] * (1 - fx) + flat[base + nx + 1] * fx
        c01 = flat[base + nx * ny] * (1 - fx) + flat[base + nx * ny + 1] * fx
        c11 = flat[base + nx * ny + nx] * (1 - fx) + flat[base + nx * ny + nx + 1] * fx
        v = (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz
        np.maximum(best[:a], v, out=best[:a])
    out = np.empty_like(best)
    out[order] = best
    return out.reshape(r1 - r0, width)


def numpy_mip_orbit(volume, spacing, cameras, frames, width, height, processes, lo, hi, step_cells=0.5):
    """Times (ms) and 8-bit grey images of the listed frames; rows split over processes."""
    global _VOLUME
    _VOLUME = volume.astype(np.float32)
    step = step_cells * min(spacing)
    bands = np.linspace(0, height, 4 * processes + 1).astype(int)
    times, images = [], {}
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(processes) as pool:
        for f in frames:
            jobs = [(cameras[f], width, height, spacing, step, int(a), int(b)) for a, b in zip(bands, bands[1:])]
            t = time.perf_counter()
            img = np.concatenate(pool.map(_mip_rows, jobs), axis=0)
            times.append(1e3 * (time.perf_counter() - t))
            images[f] = np.rint(255.0 * np.clip((img - lo) / (hi - lo), 0.0, 1.0)).astype(np.uint8)
    return times, images


def numpy_axis_max(volume, repeats=5):
    """ms of np.max over each axis (orthographic MIP along x, y, z), median of repeats."""
    out = {}
    for axis, name in ((2, "x"), (1, "y"), (0, "z")):
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            np.max(volume, axis=axis)
            ts.append(1e3 * (time.perf_counter() - t))
        out[name] = statistics.median(ts)
    return out


# ----------------------------------------------------------------------------------------
# Image comparison, tables, plot.
# ----------------------------------------------------------------------------------------

def load_rgb(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB"))


def image_error(ours, peer):
    """8-bit colour: RMSE, PSNR, and the fraction of pixels covered by only one of the two."""
    a, b = ours.astype(np.float64), peer.astype(np.float64)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if b.ndim == 2:
        b = np.repeat(b[..., None], 3, axis=2)
    rmse = float(np.sqrt(np.mean((a - b) ** 2)))
    coverage = float(np.mean((a.max(axis=2) > 0) != (b.max(axis=2) > 0)))
    return {"rmse": rmse, "psnr_db": 99.0 if rmse == 0 else 20 * math.log10(255.0 / rmse), "coverage_diff": coverage,
            "max_abs": float(np.abs(a - b).max())}


def worst_error(ours_images, peer_images):
    errors = [image_error(ours_images[f], peer_images[f]) for f in sorted(peer_images)]
    if not errors:
        return None
    return {"rmse": max(e["rmse"] for e in errors), "psnr_db": min(e["psnr_db"] for e in errors),
            "coverage_diff": max(e["coverage_diff"] for e in errors), "frames": sorted(peer_images)}


def err_text(e, coverage_only=False):
    if not e:
        return ""
    if coverage_only:
        return f"coverage differs {100 * e['coverage_diff']:.2f} % of px"
    return f"PSNR {e['psnr_db']:.1f} dB, RMSE {e['rmse']:.1f}/255, coverage differs {100 * e['coverage_diff']:.2f} %"


def row(renderer, mode, ms, ours_ms, error="", notes=""):
    ratio = f"{ours_ms / ms:.2f}" if ms and ours_ms else ""
    return {"renderer": renderer, "mode": mode, "ms": ms, "ratio": ratio, "error": error, "notes": notes}


def table(rows):
    lines = ["| renderer | mode | ms/frame (median) | fps (1000 / median) | ours/peer time | image error vs ours | notes |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        ratio = "1 (ours)" if r["renderer"].startswith("ours") else r["ratio"]
        lines.append(f"| {r['renderer']} | {r['mode']} | {r['ms']:.1f} | {1e3 / r['ms']:.2f} | {ratio} | "
                     f"{r['error']} | {r['notes']} |")
    return "\n".join(lines)


def latency_table(rows):
    lines = ["| data | iso | ours: frame at new iso ms | VTK extraction ms | VTK first frame ms | "
             "VTK latency ms | ours/VTK latency | VTK triangles |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['data']} | {r['iso']:g} | {r['ours_ms']:.1f} | {r['extract_ms']:.1f} | "
                     f"{r['first_frame_ms']:.1f} | {r['latency_ms']:.1f} | {r['ours_ms'] / r['latency_ms']:.3f} | "
                     f"{r['triangles']:,} |")
    return "\n".join(lines)


def without_images(x):
    """The results without the paths of the temporary images."""
    if isinstance(x, dict):
        return {k: without_images(v) for k, v in x.items() if k != "images"}
    if isinstance(x, list):
        return [without_images(v) for v in x]
    return x


def plot(groups, path, subtitle):
    """Horizontal bars on a log time axis. groups: [(title, [(label, ms, ours_ms)])], ours_ms
    None for our own bars, else the time of ours that the bar is compared with."""
    from PIL import Image, ImageDraw
    f_text, f_small, f_title = font(15), font(13), font(19)
    left, right, top, bar, gap = 330, 250, 100, 22, 34
    n_bars = sum(len(g) for _, g in groups)
    width = 1300
    height = top + n_bars * (bar + 6) + len(groups) * gap + 60
    img = Image.new("RGB", (width, height), "white")
    d = ImageDraw.Draw(img)
    values = [ms for _, g in groups for _, ms, _ in g]
    e0, e1 = math.floor(math.log10(min(values))), math.ceil(math.log10(max(values)))
    x_end = width - right
    y_axis_bottom = height - 40

    def x_of(ms):
        return left + (math.log10(ms) - e0) / (e1 - e0) * (x_end - left)

    d.text((20, 12), "Raystream vs peers: time per frame or per iso change (log scale, shorter is faster)",
           fill="black", font=f_title)
    d.text((20, 40), subtitle, fill=(80, 80, 80), font=f_small)
    colors = {"ours": (31, 119, 180), "VTK": (230, 126, 34), "NumPy": (140, 140, 140)}
    for i, (name, c) in enumerate(colors.items()):
        d.rectangle([20 + i * 200, 64, 34 + i * 200, 78], fill=c)
        d.text((40 + i * 200, 63), {"ours": "ours (raystream)", "VTK": "VTK 9 (PyPI wheel)",
                                    "NumPy": "NumPy brute force"}[name], fill="black", font=f_small)
    for e in range(e0, e1 + 1):
        for m in (1, 2, 5):
            v = m * 10 ** e
            if v > 10 ** e1:
                break
            x = x_of(v)
            d.line([x, top - 8, x, y_axis_bottom], fill=(190, 190, 190) if m == 1 else (232, 232, 232))
            if m == 1 or e1 - e0 <= 3:
                label = f"{v:g} ms" if v < 1000 else f"{v / 1000:g} s"
                tw = d.textlength(label, font=f_small)
                d.text((x - tw / 2, y_axis_bottom + 6), label, fill="black", font=f_small)
    y = top
    for title, bars in groups:
        d.text((20, y), title, fill="black", font=f_text)
        y += gap - 10
        for label, ms, ours_ms in bars:
            kind = "ours" if ours_ms is None else label.split()[0] if label.split()[0] in colors else "VTK"
            tw = d.textlength(label, font=f_small)
            d.text((left - 10 - tw, y + 3), label, fill="black", font=f_small)
            d.rectangle([left, y, max(left + 2, x_of(ms)), y + bar], fill=colors[kind])
            text = f"{ms:.1f} ms" if ms < 1000 else f"{ms / 1000:.2f} s"
            if ours_ms is not None:
                factor = max(ms / ours_ms, ours_ms / ms)
                text += f"   ours {factor:.{2 if factor < 10 else 1}f}x {'faster' if ours_ms <= ms else 'slower'}"
            d.text((x_of(ms) + 6, y + 3), text, fill="black", font=f_small)
            y += bar + 6
        y += 10
    d.line([left, top - 8, left, y_axis_bottom], fill="black")
    d.line([left, y_axis_bottom, x_end, y_axis_bottom], fill="black")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    img.save(path)


# ----------------------------------------------------------------------------------------
# The comparisons.
# ----------------------------------------------------------------------------------------

def iso_comparison(ours, vtkr, workdir, spec, frames, isos, main_iso, cams, save, tag, job, job_args, vtk_name,
                   our_note, vtk_note):
    """Ours (a frame per iso value, no rebuild) against a VTK job that extracts triangles per
    iso value and rasterizes them. Returns (ours by iso, VTK's run, table rows, latency rows,
    the plot's bars). our_note(ours' main bench), vtk_note(triangles): the rows' notes."""
    o_iso = {}
    for iso in isos:
        log(f"ours: {spec} iso {iso:g}")
        o_iso[iso] = ours.bench(spec, "iso", frames, "--iso", iso)
    o_img = dict(zip(save, map(load_rgb, ours.render({"data": spec, "mode": "iso", "iso": main_iso},
                                                     [cams[f] for f in save], workdir, tag))))
    log(f"VTK: {vtk_name}")
    v_iso = vtkr.run(job, isos=isos, main_iso=main_iso, cameras=cams, save=save, **job_args)
    v_img = {int(f): load_rgb(p) for f, p in v_iso["orbit"]["images"].items()}
    tris = next(x["triangles"] for x in v_iso["isos"] if x["iso"] == main_iso)
    main = o_iso[main_iso]
    oi = main["ms_per_frame_median"]
    rows = [
        row(f"ours {main['renderer']}", f"iso {main_iso:g}", oi, None, "", our_note(main)),
        row(f"VTK {vtk_name}", f"iso {main_iso:g}, frame only", v_iso["orbit"]["median_ms"], oi,
            err_text(worst_error(o_img, v_img), coverage_only=True), vtk_note(tris)),
    ]
    latency = [{"iso": x["iso"], "ours_ms": o_iso[x["iso"]]["ms_per_frame_median"], **x} for x in v_iso["isos"]]
    short = vtk_name.replace("vtk", "")
    bars = [("ours: frame", oi, None),
            (f"VTK {short}: frame", v_iso["orbit"]["median_ms"], oi),
            ("ours: iso change (next frame)", oi, None),
            ("VTK: iso change (extract + first frame)",
             next(x["latency_ms"] for x in v_iso["isos"] if x["iso"] == main_iso), oi)]
    return o_iso, v_iso, rows, latency, bars


def grid_comparisons(a, ours, vtkr, workdir, results, groups):
    w, h, threads = a.width, a.height, a.threads
    info = ours.info(CH2)
    lo_b, hi_b = info["bounds"]
    field = info["fields"][0]
    vmin, vmax = field["min"], field["max"]
    cams = orbit_cameras(lo_b, hi_b, a.frames)
    save = saved_frames(a.frames, a.image_frames)
    diag = float(np.linalg.norm(np.subtract(hi_b, lo_b)))
    volume, spacing = read_nifti(CH2)
    assert list(volume.shape[::-1]) == info["dims"], (volume.shape, info["dims"])
    step = 0.5 * min(spacing)
    common = f"{threads} threads, {w}x{h}, {a.frames} frames"
    dims = "x".join(map(str, info["dims"]))
    data_name = f"ch2better {dims} {field['type']}"

    # MIP.
    log("ours: mip")
    o_mip = ours.bench(CH2, "mip", a.frames)
    o_mip_img = dict(zip(save, map(load_rgb, ours.render({"data": CH2, "mode": "mip"}, [cams[f] for f in save],
                                                         workdir, "ours_mip"))))
    log("VTK: fixed-point ray cast, MIP")
    v_mip = vtkr.run("grid_volume", data=CH2, blend="mip", tf=MIP_TF, window=[vmin, vmax], sample_distance=step,
                     cameras=cams, save=save)
    v_mip_img = {int(f): load_rgb(p) for f, p in v_mip["images"].items()}
    log(f"NumPy: ray-sampled MIP on frames {save}")
    np_ms, np_img = numpy_mip_orbit(volume, spacing, cams, save, w, h, threads, vmin, vmax)
    axis_ms = numpy_axis_max(volume)
    mip_rows = [
        row(f"ours {o_mip['renderer']}", "MIP exact", o_mip["ms_per_frame_median"], None, "",
            f"{common}; exact maximum of the trilinear field in each cell visited; tree build {o_mip['build_s']:.2f} s once"),
        row("VTK vtkFixedPointVolumeRayCastMapper", "MIP", v_mip["median_ms"], o_mip["ms_per_frame_median"],
            err_text(worst_error(o_mip_img, v_mip_img)),
            f"{v_mip['threads']} threads, {w}x{h}, {a.frames} frames; trilinear samples every 0.5 cell; "
            f"first frame {v_mip['warmup_ms']:.0f} ms"),
        row("NumPy ray-sampled MIP", "MIP", statistics.median(np_ms), o_mip["ms_per_frame_median"],
            err_text(worst_error(o_mip_img, np_img)),
            f"{threads} processes, {w}x{h}, frames {save} of the path; trilinear every 0.5 cell (touches every voxel)"),
        row("NumPy np.max(volume, axis=0)", "MIP, orthographic along z", axis_ms["z"], o_mip["ms_per_frame_median"],
            "not the same projection",
            f"1 thread; {dims} values, no interpolation, no camera; along x {axis_ms['x']:.0f} ms, "
            f"y {axis_ms['y']:.0f} ms: the floor of reading every voxel once"),
    ]

    # Composite (DVR), the same transfer function on both sides.
    tf = json.loads(BRAIN_TF.read_text())["points"]
    log("ours: volume (brain_tf.json)")
    o_dvr = ours.bench(CH2, "volume", a.frames, "--tf", BRAIN_TF)
    o_dvr_img = dict(zip(save, map(load_rgb, ours.render({"data": CH2, "mode": "volume",
                                                          "transfer_function": {"points": tf}},
                                                         [cams[f] for f in save], workdir, "ours_dvr"))))
    log("VTK: fixed-point ray cast, composite")
    v_dvr = vtkr.run("grid_volume", data=CH2, blend="composite", tf=tf, window=[vmin, vmax], sample_distance=step,
                     unit_distance=diag / 32.0, cameras=cams, save=save)
    v_dvr_img = {int(f): load_rgb(p) for f, p in v_dvr["images"].items()}
    dvr_rows = [
        row(f"ours {o_dvr['renderer']}", "composite (brain_tf.json)", o_dvr["ms_per_frame_median"], None, "",
            f"{common}; step 0.5 cell; early termination at opacity 0.995"),
        row("VTK vtkFixedPointVolumeRayCastMapper", "composite (brain_tf.json)", v_dvr["median_ms"],
            o_dvr["ms_per_frame_median"], err_text(worst_error(o_dvr_img, v_dvr_img)),
            f"{v_dvr['threads']} threads, {w}x{h}, {a.frames} frames; step 0.5 cell, unit distance diag/32, "
            f"no shading; first frame {v_dvr['warmup_ms']:.0f} ms"),
    ]

    # Iso: VTK extracts triangles per iso value (flying edges) and rasterizes them.
    isos = a.grid_isos
    main_iso = isos[0]
    o_iso, v_iso, iso_rows, latency, iso_bars = iso_comparison(
        ours, vtkr, workdir, CH2, a.frames, isos, main_iso, cams, save, "ours_iso", "grid_iso", {"data": CH2},
        "vtkFlyingEdges3D + vtkPolyDataMapper",
        lambda m: f"{common}; ray cast, no triangles; tree build {m['build_s']:.2f} s once per field",
        lambda tris: f"{tris:,} triangles on llvmpipe ({threads} threads), {w}x{h}, {a.frames} frames; "
                     "VTK headlight vs our light: shading differs")
    latency = [{"data": "ch2better", **x} for x in latency]

    results["grid"] = {"data": data_name, "frames": a.frames, "saved_frames": save,
                       "ours": {"mip": o_mip, "volume": o_dvr, "iso": {str(k): v for k, v in o_iso.items()}},
                       "vtk": {"mip": v_mip, "composite": v_dvr, "iso": v_iso},
                       "numpy": {"mip_ms": np_ms, "axis_max_ms": axis_ms},
                       "rows": {"mip": mip_rows, "composite": dvr_rows, "iso": iso_rows}, "latency": latency}
    om, od = o_mip["ms_per_frame_median"], o_dvr["ms_per_frame_median"]
    groups += [(f"{data_name}: MIP", [("ours (max-opt tree)", om, None),
                                      ("VTK FixedPointVolumeRayCast MIP", v_mip["median_ms"], om),
                                      ("NumPy ray-sampled MIP", statistics.median(np_ms), om),
                                      ("NumPy np.max(axis) (orthographic)", axis_ms["z"], om)]),
               (f"{data_name}: composite (brain_tf.json)", [("ours", od, None),
                                                             ("VTK FixedPointVolumeRayCast", v_dvr["median_ms"], od)]),
               (f"{data_name}: iso {main_iso:g}", iso_bars)]
    return [("MIP", mip_rows), ("composite", dvr_rows), ("iso", iso_rows)], latency, data_name


def tet_comparisons(a, ours, vtkr, workdir, results, groups):
    w, h, threads, q = a.width, a.height, a.threads, a.tet_level
    spec = f"gen:tetcube:{q}"
    frames = a.tet_frames
    log(f"checking the NumPy {spec} against raystream's generator")
    vtu = str(Path(workdir) / f"tetcube{q}.vtu")
    vtkr.run("tet_vtu", level=q, path=vtu, cameras=[])
    mine, theirs = ours.info(vtu), ours.info(spec)
    same = all(mine[k] == theirs[k] for k in ("tets", "points", "bounds")) and \
        mine["fields"][0]["min"] == theirs["fields"][0]["min"] and mine["fields"][0]["max"] == theirs["fields"][0]["max"]
    if not same:
        sys.exit(f"peers: the NumPy tet cube differs from {spec}: {mine} vs {theirs}")
    os.remove(vtu)
    lo_b, hi_b = theirs["bounds"]
    vmin, vmax = theirs["fields"][0]["min"], theirs["fields"][0]["max"]
    diag = float(np.linalg.norm(np.subtract(hi_b, lo_b)))
    cams = orbit_cameras(lo_b, hi_b, frames)
    save = saved_frames(frames, a.image_frames)
    tf = tet_default_tf()
    tf_path = Path(workdir) / "tet_tf.json"
    tf_path.write_text(json.dumps({"points": tf}))
    common = f"{threads} threads, {w}x{h}, {frames} frames"
    name = f"{spec} ({theirs['tets']:,} tets)"

    log(f"ours: {spec} volume")
    o_vol = ours.bench(spec, "volume", frames, "--tf", tf_path)
    o_img = dict(zip(save, map(load_rgb, ours.render({"data": spec, "mode": "volume",
                                                      "transfer_function": {"points": tf}},
                                                     [cams[f] for f in save], workdir, "ours_tetvol"))))
    rows = [row(f"ours {o_vol['renderer']}", "volume (viridis, 0.5 x^2)", o_vol["ms_per_frame_median"], None, "",
                f"{common}; exact per-tet integration; tree build {o_vol['build_s']:.2f} s once")]
    vtk_runs = {}
    mappers = [("raycast", "VTK vtkUnstructuredGridVolumeRayCastMapper", None),
               ("projected", "VTK vtkProjectedTetrahedraMapper", None)]
    if a.zsweep:
        mappers.append(("zsweep", "VTK vtkUnstructuredGridVolumeZSweepMapper", sorted({0, frames // 2})))
    plot_bars = [("ours", o_vol["ms_per_frame_median"], None)]
    for key, label, only in mappers:
        log(f"VTK: {label}")
        r = vtkr.run("tet_volume", level=q, mapper=key, tf=tf, window=[vmin, vmax], unit_distance=diag / 32.0,
                     cameras=cams, save=[f for f in save if only is None or f in only], frames_only=only)
        vtk_runs[key] = r
        img = {int(f): load_rgb(p) for f, p in r["images"].items()}
        threads_note = f"{r['threads']} thread{'s' if r['threads'] > 1 else ''}"
        if key == "projected":
            threads_note = f"no thread setting: drawn by llvmpipe with {threads} threads"
        frames_note = f"frames {only} of the path, no warm-up" if only else f"{frames} frames"
        warm = f"; first frame {r['warmup_ms']:.0f} ms" if r["warmup_ms"] else ""
        rows.append(row(label, "volume (same TF)", r["median_ms"], o_vol["ms_per_frame_median"],
                        err_text(worst_error(o_img, img)),
                        f"{threads_note}, {w}x{h}, {frames_note}{warm}"))
        plot_bars.append((label.replace("VTK vtk", "VTK ").replace("Mapper", ""), r["median_ms"],
                          o_vol["ms_per_frame_median"]))

    isos = a.tet_isos
    main_iso = isos[len(isos) // 2]
    o_iso, v_iso, iso_rows, latency, iso_bars = iso_comparison(
        ours, vtkr, workdir, spec, frames, isos, main_iso, cams, save, "ours_tetiso", "tet_iso", {"level": q},
        "vtkContourFilter + vtkPolyDataMapper", lambda m: f"{common}; ray cast through the tets",
        lambda tris: f"{tris:,} triangles on llvmpipe ({threads} threads), {w}x{h}, {frames} frames; shading differs")
    latency = [{"data": spec, **x} for x in latency]
    results["tets"] = {"data": name, "frames": frames, "saved_frames": save, "tet_tf.json": {"points": tf},
                       "ours": {"volume": o_vol, "iso": {str(k): v for k, v in o_iso.items()}},
                       "vtk": {**vtk_runs, "iso": v_iso}, "rows": {"volume": rows, "iso": iso_rows},
                       "latency": latency}
    groups += [(f"{name}: volume", plot_bars), (f"{name}: iso {main_iso:g}", iso_bars)]
    return [("volume", rows), ("iso", iso_rows)], latency, name


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin", default=str(ROOT / "build" / "bin" / "raystream"))
    p.add_argument("--frames", type=int, default=50, help="frames of the orbit on the grid (both sides)")
    p.add_argument("--tet-frames", type=int, default=20,
                   help="frames of the orbit on the tet mesh (both sides; VTK's tet ray caster takes ~3 s a frame)")
    p.add_argument("--tet-level", type=int, default=6, help="gen:tetcube:Q")
    p.add_argument("--size", default="512x512")
    p.add_argument("--threads", type=int, default=os.cpu_count())
    p.add_argument("--image-frames", type=int, default=3, help="frames whose images are compared (and NumPy MIP)")
    p.add_argument("--zsweep", action="store_true", help="also vtkUnstructuredGridVolumeZSweepMapper (slow)")
    p.add_argument("--skip-tets", action="store_true")
    p.add_argument("--out", default=str(HERE / "plots" / "peers.png"), help="plot; the numbers go to .json beside it")
    p.add_argument("--images", help="keep the compared images in this folder")
    p.add_argument("--quick", action="store_true", help="smoke run: 3 frames, 128x128, gen:tetcube:4")
    p.add_argument("--replot", metavar="JSON", help="only draw the plot (--out) from a peers.json of an earlier run")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        return worker(a.worker)
    if a.replot:
        stored = json.loads(Path(a.replot).read_text())["plot"]
        return plot(stored["groups"], a.out, stored["subtitle"])
    if a.quick:
        a.frames, a.tet_frames, a.tet_level, a.size, a.image_frames = 3, 3, min(a.tet_level, 4), "128x128", 1
    a.width, a.height = map(int, a.size.lower().split("x"))
    # ch2better is skull-stripped: 0 outside, 51..130 inside, so every iso value up to 51
    # gives the same surface; 50 is the default scene's.
    a.grid_isos = [50.0, 85.0] if a.quick else [50.0, 70.0, 85.0, 100.0, 115.0]
    a.tet_isos = [0.5, 0.9] if a.quick else [0.5, 0.9, 1.2]
    if not os.path.exists(a.bin):
        sys.exit(f"peers: {a.bin} not found (build raystream first)")
    python = ensure_venv()
    ours = Ours(a.bin, a.threads, a.width, a.height)
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    results, groups, sections, latency = {"cpu": cpu, "threads": a.threads, "size": a.size}, [], [], []
    with tempfile.TemporaryDirectory(prefix="peers-") as tmp:
        workdir = a.images or tmp
        os.makedirs(workdir, exist_ok=True)
        vtkr = VtkRunner(python, a.threads, a.width, a.height, workdir)
        tables, lat, name = grid_comparisons(a, ours, vtkr, workdir, results, groups)
        sections.append((name, tables))
        latency += lat
        if not a.skip_tets:
            tables, lat, name = tet_comparisons(a, ours, vtkr, workdir, results, groups)
            sections.append((name, tables))
            latency += lat
        vtk_info = results["grid"]["vtk"]["mip"]
    results["vtk"] = {"version": vtk_info["vtk"], "window": vtk_info["window"], "gl_renderer": vtk_info["gl_renderer"]}
    subtitle = (f"{a.size}, {a.threads} threads each side, medians after a warm-up frame; {cpu}; VTK "
                f"{vtk_info['vtk']} ({vtk_info['window']}, {vtk_info['gl_renderer']})")
    print(f"# Peers: {subtitle}\n")
    for name, tables in sections:
        for mode, rows in tables:
            print(f"## {name}: {mode}\n\n{table(rows)}\n")
    print("## Iso-change latency (ours: the next frame, no rebuild; VTK: extraction + first frame)\n")
    print(latency_table(latency) + "\n")
    out = Path(a.out)
    plot(groups, str(out), subtitle)
    results["plot"] = {"groups": groups, "subtitle": subtitle}
    out.with_suffix(".json").write_text(json.dumps(without_images(results), indent=1, default=str))
    print(f"plot: {os.path.relpath(out)}; numbers: {os.path.relpath(out.with_suffix('.json'))}")


if __name__ == "__main__":
    sys.exit(main())
