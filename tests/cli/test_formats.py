"""The readers of the formats big data comes in (issue 19): NRRD, MetaImage, TIFF, DICOM series
(ITK + GDCM), HDF5, Zarr v2 / OME-Zarr, OpenVDB.

Samples are written by the formats' own writers (tests/data/make_format_samples.py: h5py, zarr,
tifffile, pydicom; make_native_samples: ITK, OpenVDB), all holding value = x + 10 y + 100 z.
Each is read by the server (`raystream convert IN OUT.json`, which writes what the reader made
as raw + sidecar) and compared value by value, with its grid, placement and fields. Broken
variants of every format must give one clear error naming the file, never a crash.

Run by ctest, which sets RAYSTREAM_BIN, RAYSTREAM_ROOT and RAYSTREAM_NATIVE_SAMPLES.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

BIN = os.environ.get("RAYSTREAM_BIN", "build/bin/raystream")
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
NATIVE = os.environ.get("RAYSTREAM_NATIVE_SAMPLES", os.path.join(ROOT, "build", "bin", "make_native_samples"))
NX, NY, NZ = 7, 6, 5
DTYPES = {"uint8": np.uint8, "uint16": np.uint16, "int16": np.int16, "float32": np.float32}


def run(*args, check=True, timeout=300):
    p = subprocess.run([BIN, *args], capture_output=True, text=True, timeout=timeout)
    assert p.returncode >= 0, f"raystream killed by signal {-p.returncode}: {args}\n{p.stderr}"
    if check and p.returncode != 0:
        raise AssertionError(f"raystream {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def base_field(nx=NX, ny=NY, nz=NZ):
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return (x + 10 * y + 100 * z).astype(np.int64)


def read_raw(sidecar):
    """The arrays of a raw + sidecar export: {field: [step arrays (z, y, x)]}."""
    meta = json.load(open(sidecar))
    raw = open(os.path.join(os.path.dirname(sidecar), meta["fields"][0]["file"]), "rb").read()
    nx, ny, nz = meta["dims"]
    out = {}
    for f in meta["fields"]:
        dt = np.dtype(DTYPES[f["type"]]).newbyteorder("<")
        n = nx * ny * nz
        steps = []
        for s in range(f["time_steps"]):
            off = f["offset"] + s * n * dt.itemsize
            steps.append(np.frombuffer(raw, dt, n, off).reshape(nz, ny, nx))
        out[f["name"]] = (f["type"], steps)
    return meta, out


class Samples(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls._tmp = tempfile.TemporaryDirectory(prefix="raystream-formats-")
        cls.dir = cls._tmp.name
        cls.samples = os.path.join(cls.dir, "samples")
        subprocess.run([sys.executable, os.path.join(ROOT, "tests", "data", "make_format_samples.py"), cls.samples],
                       check=True, timeout=300)
        subprocess.run([NATIVE, cls.samples], check=True, timeout=300)
        cls.manifest = json.load(open(os.path.join(cls.samples, "manifest.json")))

    @classmethod
    def tearDownClass(cls):
        cls._tmp.cleanup()

    def sample(self, name):
        return os.path.join(self.samples, name)


class Readers(Samples):
    def check_sample(self, name, want):
        out = os.path.join(self.dir, name.replace("/", "_") + ".json")
        run("convert", self.sample(name), out)
        meta, fields = read_raw(out)
        self.assertEqual(meta["dims"], want["dims"], name)
        nx, ny, nz = want["dims"]
        if "spacing" in want:
            np.testing.assert_allclose(meta["spacing"], want["spacing"], rtol=1e-6, err_msg=name)
        if "origin" in want:
            np.testing.assert_allclose(meta["origin"], want["origin"], rtol=1e-9, atol=1e-9, err_msg=name)
        if "unit" in want:
            self.assertEqual(meta.get("unit"), want["unit"], name)
        if "space" in want:
            self.assertEqual(meta.get("space"), want["space"], name)
        if "world_from_grid" in want:
            np.testing.assert_allclose(meta["world_from_grid"], want["world_from_grid"], atol=1e-9, err_msg=name)
        else:
            self.assertNotIn("world_from_grid", meta, name)
        self.assertEqual(sorted(fields), sorted(want["fields"]), name)
        steps = want.get("steps", 1)
        for fname, (ftype, scale) in want["fields"].items():
            got_type, got = fields[fname]
            self.assertEqual(got_type, ftype, f"{name} {fname}")
            self.assertEqual(len(got), steps, f"{name} {fname}")
            for s, arr in enumerate(got):
                sub = want.get("subsample", 1)
                pad = want.get("pad", 0)
                expect = base_field(NX, NY, NZ)[::sub, ::sub, ::sub]
                expect = expect + want.get("offsets", {}).get(fname, 0) + want.get("offset", 0) + s * want.get("step_offset", 0)
                expect = expect * scale
                if ftype == "uint8":
                    expect = expect.astype(np.int64).astype(np.uint8)  # the writers wrap above 255
                if pad:
                    padded = np.zeros((nz, ny, nx))
                    padded[pad:-pad, pad:-pad, pad:-pad] = expect
                    expect = padded
                if "fill_below_y" in want:
                    y0, fill = want["fill_below_y"]
                    expect = expect.astype(np.float64)
                    expect[:, :y0, :] = fill
                np.testing.assert_array_equal(arr.astype(np.float64), np.asarray(expect, np.float64), f"{name} {fname} step {s}")

    def test_every_sample_reads_its_values_grid_and_placement(self):
        self.assertGreaterEqual(len(self.manifest), 20)
        for name, want in sorted(self.manifest.items()):
            with self.subTest(sample=name):
                self.check_sample(name, want)

    def test_info_names_the_format_and_json_lists_the_fields(self):
        for name, words in [("image.ome.zarr", ["OME-Zarr", "2 levels"]), ("dicom", ["DICOM series of 5 files"]),
                            ("volume.h5", ["element_size_um", "skipped"]), ("sparse.vdb", ["sphere", "skipped"]),
                            ("rotated.nrrd", ["LPS", "RAS"]), ("slices", ["TIFF stack of 5 slices"]),
                            ("series.h5", ["memory-mapped"])]:
            text = run("info", self.sample(name)).stdout
            for w in words:
                self.assertIn(w, text, name)
            j = json.loads(run("info", self.sample(name), "--json").stdout)
            self.assertEqual(sorted(f["name"] for f in j["fields"]), sorted(self.manifest[name]["fields"]), name)

    def test_renders_from_each_reader(self):
        # The real render path on a few formats: the same field seen through each reader gives
        # the same picture (the grids are placed alike where their frames agree).
        pics = {}
        for name, field in [("zstd.zarr", "value"), ("stack.tif", "intensity"), ("volume.h5", "/sim/density")]:
            scene = {"objects": [{"data": self.sample(name), "field": field, "mode": "mip", "window": [0, 456]}],
                     "camera": {"view_direction": [0, 0, -1], "up": [0, 1, 0], "fov_y_deg": 30, "distance": 1.5},
                     "size": [64, 64]}
            path = os.path.join(self.dir, f"scene_{len(pics)}.json")
            json.dump(scene, open(path, "w"))
            out = os.path.join(self.dir, f"mip_{len(pics)}.png")
            run("render", "--scene", path, "--out", out)
            from PIL import Image
            pics[name] = np.asarray(Image.open(out).convert("L"), np.float64)
            self.assertGreater(pics[name].max() - pics[name].min(), 50, name)
        np.testing.assert_array_equal(pics["zstd.zarr"], pics["stack.tif"])

    def test_the_raw_export_opens_again_with_its_placement(self):
        out = os.path.join(self.dir, "again.json")
        run("convert", self.sample("rotated.nrrd"), out)
        a = json.loads(run("info", self.sample("rotated.nrrd"), "--json").stdout)
        b = json.loads(run("info", out, "--json").stdout)
        for key in ("dims", "world_from_grid", "space"):
            self.assertEqual(a.get(key), b.get(key), key)


CH2BETTER = "/usr/share/mricron/templates/ch2better.nii.gz"


@unittest.skipUnless(os.path.exists(CH2BETTER), "mricron-data is not installed")
class StoredTrees(unittest.TestCase):
    """`raystream convert` stores the trees beside the data; a later open maps them, and the
    picture is the one of the original file, bit for bit, also when a stored tree is damaged."""

    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="raystream-trees-")
        self.dir = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def render(self, data, mode, name):
        scene = json.load(open(os.path.join(ROOT, "configs", "scenes", "default.json")))
        scene["objects"][0]["data"] = data
        scene["objects"][0]["mode"] = mode
        scene["size"] = [128, 128]
        path = os.path.join(self.dir, name + ".json")
        json.dump(scene, open(path, "w"))
        out = os.path.join(self.dir, name + ".png")
        run("render", "--scene", path, "--out", out)
        return open(out, "rb").read()

    def test_convert_stores_trees_that_render_the_same_picture(self):
        out = os.path.join(self.dir, "brain.json")
        first = json.loads(run("convert", CH2BETTER, out, "--json").stdout)
        self.assertEqual(sorted(t["kind"] for t in first["trees"]), ["max-opt", "minmax-opt"])
        self.assertFalse(any(t["was_stored"] for t in first["trees"]))
        trees = os.path.join(self.dir, "brain.trees")
        files = sorted(os.listdir(trees))
        # level 0's two trees, the coarse levels (average and max) and a tree of each level
        levels = first["levels"]
        self.assertEqual(len(levels), 4, levels)
        self.assertEqual(len(files), 2 + 2 * len(levels), files)
        again = json.loads(run("convert", CH2BETTER, out, "--json").stdout)
        self.assertTrue(all(t["was_stored"] for t in again["trees"]))
        self.assertTrue(all(t["was_stored"] for t in again["levels"]))
        base = [f for f in files if f.startswith("level1-average")][0].split("-")[-1]
        level0 = [f for f in files if f.startswith("minmax-opt") and f.endswith(base)]
        self.assertEqual(len(level0), 1, files)
        for mode in ("iso", "mip"):
            self.assertEqual(self.render(CH2BETTER, mode, "orig_" + mode), self.render(out, mode, "conv_" + mode), mode)
        # A damaged stored tree is not used: the picture stays, the tree is built and stored again.
        for f in files:
            p = os.path.join(trees, f)
            data = open(p, "rb").read()
            open(p, "wb").write(data[: len(data) // 2])
        self.assertEqual(self.render(CH2BETTER, "iso", "orig_iso2"), self.render(out, "iso", "damaged_iso"))
        self.assertEqual(open(os.path.join(trees, level0[0]), "rb").read()[:8], b"RSTREE\0\1")
        self.assertGreater(os.path.getsize(os.path.join(trees, level0[0])), 4096 * 100)
        meta = json.load(open(out))
        self.assertEqual(meta["trees"], "brain.trees")
        p = run("info", out, "--json")
        self.assertIn("world_from_grid", json.loads(p.stdout))


class OutOfCore(unittest.TestCase):
    """`raystream convert --bricked`: the out-of-core layout (data/bricked_volume.h) from a file
    and from an upsampled one written slab by slab; `info` shows its levels; commands that need
    the whole grid in memory refuse it clearly; `render` waits for its bricks and draws the
    picture of the original (brick_pixels 0: level 0 everywhere)."""

    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="raystream-bricks-")
        self.dir = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def render(self, data, name, mode="iso"):
        scene = json.load(open(os.path.join(ROOT, "configs", "scenes", "default.json")))
        scene["objects"][0].update({"data": data, "mode": mode, "brick_pixels": 0})
        scene["size"] = [128, 128]
        path = os.path.join(self.dir, name + ".json")
        json.dump(scene, open(path, "w"))
        out = os.path.join(self.dir, name + ".png")
        run("render", "--scene", path, "--out", out, "--brick-cache-mb", "256")
        from PIL import Image
        return np.asarray(Image.open(out).convert("RGB")).astype(int)

    def test_convert_info_render_and_refusals(self):
        if not os.path.exists(CH2BETTER):
            self.skipTest("mricron-data is not installed")
        out = os.path.join(self.dir, "brain.json")
        r = json.loads(run("convert", CH2BETTER, out, "--bricked", "--brick", "64", "--json").stdout)
        self.assertEqual(r["dims"], [301, 370, 316])
        self.assertEqual(r["levels"], 4)
        self.assertTrue(os.path.exists(os.path.join(self.dir, "brain.bricks", "level-0.bricks")))
        info = json.loads(run("info", out, "--json").stdout)
        self.assertEqual(info["bricked"]["dims"], [301, 370, 316])
        self.assertEqual([l["dims"] for l in info["bricked"]["levels"]][-1], info["dims"])  # the top level as the proxy
        self.assertEqual(info["bricked"]["levels"][0]["bricks"], [5, 6, 5])
        text = run("info", out).stdout
        self.assertIn("out of core", text)
        self.assertIn("level 3:", text)
        for mode in ("iso", "mip"):
            a, b = self.render(CH2BETTER, "flat_" + mode, mode), self.render(out, "bricked_" + mode, mode)
            self.assertLessEqual(np.abs(a - b).max(), 2, mode)
        # Upsampled slab by slab (never the whole result in memory).
        up = os.path.join(self.dir, "up.json")
        r = json.loads(run("convert", CH2BETTER, up, "--bricked", "--upsample", "2", "--json").stdout)
        self.assertEqual(r["dims"], [602, 740, 632])
        self.assertEqual(r["levels"], 3)
        # Refusals, each naming what to do instead.
        p = run("convert", out, os.path.join(self.dir, "again.json"), check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("out of core", p.stderr)
        p = run("bench", "--data", out, "--mode", "iso", "--frames", "1", check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("out_of_core_bench.py", p.stderr)
        p = run("convert", CH2BETTER, os.path.join(self.dir, "odd.json"), "--bricked", "--brick", "7", check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("must be even", p.stderr)
        scene = {"objects": [{"data": out, "mode": "iso", "iso": 50}], "size": [32, 32]}
        path = os.path.join(self.dir, "ref.json")
        json.dump(scene, open(path, "w"))
        p = run("render", "--scene", path, "--out", os.path.join(self.dir, "r.png"), "--compare-reference", check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("out of core", p.stderr)


class BadFiles(Samples):
    def expect_error(self, path, *extra):
        p = run("info", path, *extra, check=False)
        self.assertEqual(p.returncode, 1, f"{path}: {p.stdout}{p.stderr}")
        msg = p.stderr.strip()
        self.assertTrue(msg.startswith("raystream info: "), msg)
        self.assertIn(os.path.basename(path.rstrip("/")), msg)
        self.assertNotIn("terminate", msg)
        self.assertEqual(len(msg.splitlines()), 1, msg)
        return msg

    def copy(self, name, new):
        src, dst = self.sample(name), os.path.join(self.dir, "bad", new)
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        (shutil.copytree if os.path.isdir(src) else shutil.copy)(src, dst)
        return dst

    def write(self, path, data, mode="wb"):
        with open(path, mode) as f:
            f.write(data)

    def test_itk_formats(self):
        p = self.copy("rotated.nrrd", "truncated.nrrd")
        data = open(p, "rb").read()
        self.write(p, data[:-40])
        self.expect_error(p)
        p = self.copy("rotated.nrrd", "lying.nrrd")
        self.write(p, data.replace(b"sizes: 7 6 5", b"sizes: 7000 6000 5000"))
        self.expect_error(p)
        self.write(os.path.join(self.dir, "bad", "garbage.mha"), b"ObjectType = Image\nNDims = 3\nDimSize = -4 2 2\n")
        self.expect_error(os.path.join(self.dir, "bad", "garbage.mha"))
        p = self.copy("header.mhd", "missing.mhd")
        self.write(p, open(p).read().replace("header.raw", "absent.raw"), "w")
        self.expect_error(p)
        p = self.copy("stack.tif", "cut.tif")
        self.write(p, open(p, "rb").read()[:300])
        self.expect_error(p)
        self.write(os.path.join(self.dir, "bad", "empty.nrrd"), b"")
        self.expect_error(os.path.join(self.dir, "bad", "empty.nrrd"))
        self.assertIn("over the memory budget", self.expect_error(self.sample("rotated.nrrd"), "--max-bytes", "100"))
        # Detached data outside the header's folder is refused (a header inside the server's data
        # root must not read files elsewhere).
        secret = os.path.join(self.dir, "secret.raw")
        self.write(secret, b"\1" * 420)
        for name, line in [("escape.nhdr", "data file: ../secret.raw"), ("absolute.nhdr", "data file: " + secret)]:
            p = os.path.join(self.dir, "bad", name)
            self.write(p, ("NRRD0004\ntype: short\ndimension: 3\nsizes: 7 6 5\nencoding: raw\n" + line + "\n").encode())
            self.assertIn("lies outside the header's folder", self.expect_error(p))
        p = self.copy("header.mhd", "escape.mhd")
        self.write(p, open(p).read().replace("ElementDataFile = header.raw", "ElementDataFile = ../secret.raw"), "w")
        self.assertIn("lies outside the header's folder", self.expect_error(p))

    def test_image_folders(self):
        d = self.copy("dicom", "dicom_broken")
        first = sorted(os.listdir(d))[0]
        self.write(os.path.join(d, first), b"\0" * 128 + b"DICM" + b"\xff" * 64)
        p = run("info", d)  # the rest of the series is read, and the note says what was not
        self.assertEqual(p.stderr, "")
        self.assertIn("1 DICOM file(s) in the folder not read", p.stdout)
        self.assertIn("4 points (", p.stdout.replace("7 x 6 x 4 points (", "4 points ("))
        for name in os.listdir(d):
            self.write(os.path.join(d, name), b"\0" * 128 + b"DICM" + b"\xff" * 64)
        self.expect_error(d)
        d = self.copy("slices", "slices_mixed")
        from PIL import Image
        Image.fromarray(np.zeros((3, 3), np.uint16)).save(os.path.join(d, "s99.tif"))
        self.expect_error(d)
        empty = os.path.join(self.dir, "bad", "nothing")
        os.makedirs(empty, exist_ok=True)
        self.write(os.path.join(empty, "readme.txt"), b"no images\n")
        self.assertIn("neither a Zarr store", self.expect_error(empty))
        one = os.path.join(self.dir, "bad", "one_slice")
        os.makedirs(one, exist_ok=True)
        shutil.copy(os.path.join(self.sample("slices"), "s0.tif"), one)
        self.assertIn("at least 2", self.expect_error(one))

    def test_hdf5(self):
        p = self.copy("volume.h5", "cut.h5")
        self.write(p, open(p, "rb").read()[:2000])
        self.expect_error(p)
        import h5py
        p = os.path.join(self.dir, "bad", "flat.h5")
        with h5py.File(p, "w") as f:
            f["a"] = np.zeros(10)
            f["s"] = np.array([b"text"])
        self.assertIn("no dataset of integers or floats", self.expect_error(p))
        p = os.path.join(self.dir, "bad", "thin.h5")
        with h5py.File(p, "w") as f:
            f["a"] = np.zeros((1, 4, 4), np.float32)
        self.assertIn("points along z", self.expect_error(p))
        # A deflated chunk damaged (decoded in parallel by the reader, not by HDF5)
        p = os.path.join(self.dir, "bad", "bad_chunk.h5")
        with h5py.File(p, "w") as f:
            f.create_dataset("v", data=base_field().astype(np.uint16), chunks=(5, 6, 7), compression="gzip", shuffle=True)
        with h5py.File(p, "r") as f:
            info = f["v"].id.get_chunk_info(0)
        data = bytearray(open(p, "rb").read())
        for i in range(info.byte_offset + 2, info.byte_offset + info.size):
            data[i] ^= 0x5A
        self.write(p, bytes(data))
        self.assertIn("does not inflate to its size", self.expect_error(p))
        p = os.path.join(self.dir, "bad", "lzf.h5")
        with h5py.File(p, "w") as f:  # h5py's own LZF filter: not in the HDF5 library
            f.create_dataset("v", data=np.zeros((4, 4, 4), np.float32), compression="lzf")
        self.assertIn("required filter 'lzf' is not registered", self.expect_error(p))
        self.write(os.path.join(self.dir, "bad", "text.h5"), b"not hdf5 at all\n" * 10)
        self.assertIn("not an HDF5 file", self.expect_error(os.path.join(self.dir, "bad", "text.h5")))
        self.assertIn("over the memory budget", self.expect_error(self.sample("volume.h5"), "--max-bytes", "100"))

    def test_zarr(self):
        cases = []
        d = self.copy("zstd.zarr", "bad_zstd.zarr")
        self.write(os.path.join(d, "0.0.0"), b"\x28\xb5\x2f\xfd" + b"\x01" * 30)
        cases.append((d, "chunk '0.0.0'"))
        d = self.copy("blosc_lz4.zarr", "bad_blosc.zarr")
        chunk = os.path.join(d, "1.1.1")
        data = bytearray(open(chunk, "rb").read())
        data[4:8] = (10 ** 6).to_bytes(4, "little")  # claims a million bytes
        self.write(chunk, bytes(data))
        cases.append((d, "chunk '1.1.1'"))
        d = self.copy("zlib.zarr", "bad_zlib.zarr")
        self.write(os.path.join(d, "0.0.1"), b"x\x9c" + b"\xff" * 20)
        cases.append((d, "chunk '0.0.1'"))
        d = self.copy("raw_f_order.zarr", "short_raw.zarr")
        self.write(os.path.join(d, "0.0.0"), b"\0" * 5)
        cases.append((d, "uncompressed chunk"))
        d = self.copy("zstd.zarr", "huge_chunk_file.zarr")
        self.write(os.path.join(d, "0.0.0"), b"\0" * 100000)
        cases.append((d, "more than"))
        for key, value, words in [("dtype", "<c8", "dtype"), ("dtype", "|O", "dtype"), ("shape", [5, 6], "2 dimensions"),
                                  ("chunks", [0, 1, 1], "chunk dimension is 0"), ("zarr_format", 3, "Zarr v2"),
                                  ("filters", [{"id": "delta", "dtype": "<u2"}], "filters"),
                                  ("compressor", {"id": "lz4"}, "compressor 'lz4'"), ("order", "X", "order"),
                                  ("shape", [2 ** 40, 2 ** 40, 2 ** 40], "points along"), ("fill_value", "blue", "fill_value")]:
            d = self.copy("zstd.zarr", f"meta_{key}_{len(cases)}.zarr")
            meta = json.load(open(os.path.join(d, ".zarray")))
            meta[key] = value
            json.dump(meta, open(os.path.join(d, ".zarray"), "w"))
            cases.append((d, words))
        d = self.copy("zstd.zarr", "not_json.zarr")
        self.write(os.path.join(d, ".zarray"), b"{\"zarr_format\": 2, ")
        cases.append((d, "not valid JSON"))
        d = self.copy("image.ome.zarr", "bad_axes.ome.zarr")
        attrs = json.load(open(os.path.join(d, ".zattrs")))
        attrs["multiscales"][0]["axes"] = attrs["multiscales"][0]["axes"][:4]
        json.dump(attrs, open(os.path.join(d, ".zattrs"), "w"))
        cases.append((d, "4 axes"))
        d = self.copy("image.ome.zarr", "escape.ome.zarr")
        attrs["multiscales"][0]["axes"] = json.load(open(self.sample("image.ome.zarr/.zattrs")))["multiscales"][0]["axes"]
        attrs["multiscales"][0]["datasets"][0]["path"] = "../../etc"
        json.dump(attrs, open(os.path.join(d, ".zattrs"), "w"))
        cases.append((d, "inside the group"))
        d = os.path.join(self.dir, "bad", "v3.zarr")
        os.makedirs(d, exist_ok=True)
        self.write(os.path.join(d, "zarr.json"), b'{"zarr_format": 3, "node_type": "array"}')
        self.write(os.path.join(d, ".zattrs"), b"{}")
        cases.append((d, "Zarr v3"))
        for path, words in cases:
            with self.subTest(case=os.path.basename(path)):
                self.assertIn(words, self.expect_error(path))

    def test_raw_sidecar_placement_and_trees(self):
        out = os.path.join(self.dir, "bad", "r.json")
        os.makedirs(os.path.dirname(out), exist_ok=True)
        run("convert", self.sample("rotated.nrrd"), out, "--no-trees")
        meta = json.load(open(out))
        self.assertNotIn("trees", meta)
        for key, value, words in [("trees", "", "'trees'"), ("trees", 3, "'trees'"), ("trees", "/tmp/x", "beside the sidecar"),
                                  ("trees", "../x.trees", "beside the sidecar"),
                                  ("world_from_grid", [[1, 0, 0, 0]], "world_from_grid"),
                                  ("world_from_grid", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], "last row"),
                                  ("space", "LPS", "'space'")]:
            bad = dict(meta)
            bad[key] = value
            p = os.path.join(self.dir, "bad", f"r_{key}.json")
            json.dump(bad, open(p, "w"))
            with self.subTest(key=key, value=value):
                self.assertIn(words, self.expect_error(p))

    def test_vdb(self):
        p = self.copy("sparse.vdb", "cut.vdb")
        self.write(p, open(p, "rb").read()[:200])
        self.expect_error(p)
        self.write(os.path.join(self.dir, "bad", "text.vdb"), b"hello" * 40)
        self.expect_error(os.path.join(self.dir, "bad", "text.vdb"))
        self.assertIn("over the memory budget", self.expect_error(self.sample("sparse.vdb"), "--max-bytes", "100"))


if __name__ == "__main__":
    unittest.main()
