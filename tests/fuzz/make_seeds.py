#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into tests/fuzz/corpus/<target>/ and the
message dictionary tests/fuzz/message.dict.

    python3 tests/fuzz/make_seeds.py

The seeds are committed; rerun this after changing it (it rewrites the folders). Each
seed is a small valid input (and a few near-valid ones) so that the fuzzer starts deep
inside each parser: the shared protocol vectors (proto/vectors/messages/client.json)
as messages, hand-made NIfTI-1/2 files, legacy and XML VTK files, raw + JSON sidecars,
triangle surfaces (STL, OBJ, PLY, polydata), point sets (CSV, .vtp; the HDF5 seeds are
files written by the HDF5 library, kept as they are). The seeds named lib-* (corpus/zarr, itk,
vdb, hdf5) are files the formats' own writers made (tests/data/make_format_samples.py and
make_native_samples; a Zarr seed is the .zarray, a NUL, then chunk 0.0.0): kept as they are.
So are corpus/bricks/lib-*: what `raystream convert gen:... --bricked --brick 4` wrote, packed
as fuzz_bricks.cpp reads them (sidecar, level-0.bricks, level-1.bricks with u32 lengths).
"""
import gzip
import json
import os
import re
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

# Flag byte of fuzz_message: 1 hello, 2 open the grid scene, 4 open the tet scene,
# 8 a camera, 16 the rest is one binary frame, 32 a foreign Origin.
HELLO, GRID, TETS, CAMERA, BINARY = 1, 2, 4, 8, 16

CAMERA_MSG = {"type": "set_camera", "seq": 3, "viewport": [40, 32],
              "modelview": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1],
              "projection": [1.81, 0, 0, 0, 0, 2.414, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.202, 0]}


def message_seeds():
    with open(os.path.join(ROOT, "proto", "vectors", "messages", "client.json")) as f:
        vectors = json.load(f)
    seeds = []
    for v in vectors:
        m = json.dumps(v["message"])
        flags = 0 if v["message"]["type"] == "hello" else HELLO | GRID | CAMERA
        seeds.append(bytes([flags]) + m.encode())
    # Sequences: a tet scene, paths, playback, summaries, parameter changes, stream changes.
    seqs = [
        (HELLO | TETS | CAMERA, [{"type": "set_params", "mode": "iso", "iso": 0.5},
                                 {"type": "set_params", "color_field": "", "iso_lines": 4, "mesh_edges": True},
                                 {"type": "get_summary"}]),
        (HELLO, [{"type": "open", "scene": {"objects": [{"data": "sub/tiny.raw.json", "mode": "volume"}]},
                  "viewport": [24, 24]}, CAMERA_MSG, {"type": "set_params", "mode": "mip", "mip_levels": 32},
                 {"type": "set_params", "clip_box": {"min": [0, 0, 0], "max": [0.5, 0.5, 0.5]}}]),
        (HELLO, [{"type": "open", "scene": {"objects": [{"data": "gen:marschner-lobb:12:steps=3", "mode": "volume"}]}},
                 CAMERA_MSG, {"type": "play", "rate": 1000, "skip": False, "loop": False}]),
        (HELLO | GRID, [{"type": "render_path", "id": "p", "viewport": [16, 16],
                         "path": {"preset": "orbit", "frames": 3}}]),
        (HELLO | GRID | CAMERA, [{"type": "set_stream", "color": "raw", "depth": "f32", "tile_size": 16},
                                 {"type": "request_frame", "all": True},
                                 {"type": "set_stream", "color": "png", "depth": "u24", "depth_compression": "zstd"},
                                 {"type": "request_frame"}]),
        (HELLO | GRID, [{"type": "set_params", "mode": "volume", "transfer_function":
                         {"points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.5]]}, "integration": "preintegrated"},
                        CAMERA_MSG]),
        (HELLO, [{"type": "open", "scene": {"objects": [{"data": "escape/passwd"}]}},
                 {"type": "open", "scene": {"objects": [{"data": "../x"}]}},
                 {"type": "open", "scene": "missing"}]),
        (0, [{"type": "ping"}, {"type": "hello", "protocol": 1, "token": "x" * 40}]),
        (HELLO | TETS | CAMERA, [{"type": "set_params", "slices": [{"axis": "x", "position": 0.5},
                                                                   {"point": [0.2, 0.2, 0.2], "normal": [1, 2, 3]}]},
                                 {"type": "request_frame"},
                                 {"type": "get_slice", "plane": {"point": [0.5, 0.5, 0.5], "normal": [0, 1, 1]},
                                  "viewport": [12, 9], "up": [1, 0, 0]},
                                 {"type": "set_params", "mode": "slice", "slices": None},
                                 {"type": "pick", "x": 10, "y": 10}]),
        (HELLO | GRID | CAMERA, [{"type": "set_params", "mode": "slice", "clip_box": {"min": [0, 0, 0], "max": [0, 1, 1]}},
                                 {"type": "get_slice", "plane": {"axis": "z", "position": 0}, "viewport": [16, 16],
                                  "rect": [-1e300, -1, 1e300, 1]}]),
    ]
    for flags, msgs in seqs:
        seeds.append(bytes([flags]) + "\n".join(json.dumps(m) for m in msgs).encode())
    # Depth bounds (binary): a header only, and a 2 x 2 bound.
    seeds.append(bytes([HELLO | GRID | CAMERA | BINARY]) + b"RSDB")
    bound = b"RSDB" + struct.pack("<IIII", 1, 3, 2, 2) + struct.pack("<4f", 0.5, 0.6, 1.0, 0.25)
    seeds.append(bytes([HELLO | GRID | CAMERA | BINARY]) + bound)
    seeds.append(bytes([HELLO | GRID | CAMERA]) + b'{"type": "set_camera", "seq": 1e999}\n{not json\n[1,2]\n"x"')
    return seeds


def nifti1(dims, datatype, bitpix, data, spacing=(1.0, 1.0, 1.0), units=2, qfac=1.0, slope=0.0):
    h = bytearray(352)
    struct.pack_into("<i", h, 0, 348)
    nd = len(dims)
    struct.pack_into("<8h", h, 40, nd, *dims, *([1] * (7 - nd)))
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    pix = [qfac, *spacing, 1.0, 0, 0, 0][:8]
    struct.pack_into("<8f", h, 76, *pix)
    struct.pack_into("<ff", h, 108, 352.0, slope)
    h[123] = units
    struct.pack_into("<hh", h, 252, 1, 1)  # qform_code, sform_code
    h[344:348] = b"n+1\0"
    return bytes(h) + data


def nifti2(dims, datatype, bitpix, data):
    h = bytearray(544)
    struct.pack_into("<i", h, 0, 540)
    h[4:12] = b"n+2\0\r\n\x1a\n"
    struct.pack_into("<hh", h, 12, datatype, bitpix)
    struct.pack_into("<8q", h, 16, len(dims), *dims, *([1] * (7 - len(dims))))
    struct.pack_into("<8d", h, 104, 1.0, 1.0, 1.0, 1.0, 1.0, 0, 0, 0)
    struct.pack_into("<q", h, 168, 544)  # vox_offset
    return bytes(h) + data


def nifti_seeds():
    n = 4 * 3 * 2
    u8 = bytes(i * 9 % 256 for i in range(n))
    i16 = struct.pack(f"<{n}h", *[i * 300 - 3000 for i in range(n)])
    f32 = struct.pack(f"<{n}f", *[i * 0.5 - 2 for i in range(n)])
    f32_odd = struct.pack("<8f", 0.0, float("nan"), float("inf"), -float("inf"), -0.0, 1e38, -1e-38, 3.0)
    u16_t = struct.pack(f"<{2 * n}H", *[i * 1300 for i in range(2 * n)])
    return [
        nifti1([4, 3, 2], 2, 8, u8),
        nifti1([4, 3, 2], 4, 16, i16, spacing=(0.5, 0.5, 2.0), qfac=-1.0, slope=2.0),
        nifti1([4, 3, 2], 16, 32, f32, units=3),
        nifti1([2, 2, 2], 16, 32, f32_odd),
        nifti1([4, 3, 2, 2], 512, 16, u16_t),
        nifti1([4, 3, 2], 64, 64, struct.pack(f"<{n}d", *range(n))),
        nifti1([4, 3, 2], 2, 8, u8[:10]),  # truncated
        gzip.compress(nifti1([4, 3, 2], 2, 8, u8), mtime=0),
        nifti2([4, 3, 2], 2, 8, u8),
    ]


def vtk_seeds():
    pts = " ".join(str(i % 200) for i in range(24))
    legacy_sp = ("# vtk DataFile Version 3.0\nv\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 3 2\n"
                 f"ORIGIN 1 2 3\nSPACING 0.5 1 2\nPOINT_DATA 24\nSCALARS d unsigned_char 1\n"
                 f"LOOKUP_TABLE default\n{pts}\n")
    binary = (b"# vtk DataFile Version 3.0\nv\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\n"
              b"ORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 12\nSCALARS s short 1\nLOOKUP_TABLE default\n"
              + struct.pack(">12h", *range(-6, 6)) + b"\n")
    rect = ("# vtk DataFile Version 3.0\nr\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n"
            "X_COORDINATES 3 float\n0 0.5 2\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 3\n"
            "POINT_DATA 12\nSCALARS t float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7 8 9 10 11\n")
    tets = ("# vtk DataFile Version 3.0\ntets\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
            "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nCELLS 3 14\n4 0 1 2 3\n4 1 2 3 4\n3 0 1 2\nCELL_TYPES 3\n10\n10\n5\n"
            "POINT_DATA 5\nSCALARS temp float 1\nLOOKUP_TABLE default\n0 1 2 3 4\n"
            "CELL_DATA 3\nSCALARS region int 1\nLOOKUP_TABLE default\n1 2 0\n")
    vti = ('<?xml version="1.0"?>\n<VTKFile type="ImageData" version="0.1" byte_order="LittleEndian">\n'
           '<ImageData WholeExtent="0 2 0 1 0 1" Origin="0 0 0" Spacing="1 2 3">\n'
           '<Piece Extent="0 2 0 1 0 1"><PointData Scalars="v">\n'
           '<DataArray type="UInt16" Name="v" format="ascii">0 1 2 3 4 5 6 7 8 9 10 1000</DataArray>\n'
           '</PointData></Piece></ImageData></VTKFile>\n')
    vtr = ('<?xml version="1.0"?>\n<VTKFile type="RectilinearGrid" version="0.1" byte_order="LittleEndian">\n'
           '<RectilinearGrid WholeExtent="0 2 0 1 0 1"><Piece Extent="0 2 0 1 0 1">\n'
           '<PointData><DataArray type="Float32" Name="f" format="ascii">0 1 2 3 4 5 6 7 8 9 10 11</DataArray></PointData>\n'
           '<Coordinates><DataArray type="Float64" format="ascii">0 0.25 1</DataArray>\n'
           '<DataArray type="Float64" format="ascii">0 2</DataArray>\n'
           '<DataArray type="Float64" format="ascii">-1 1</DataArray></Coordinates>\n'
           '</Piece></RectilinearGrid></VTKFile>\n')
    vtu = ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">\n'
           '<UnstructuredGrid><Piece NumberOfPoints="5" NumberOfCells="2">\n'
           '<PointData><DataArray type="Float32" Name="p" format="ascii">0 1 2 3 4</DataArray>\n'
           '<DataArray type="Float32" Name="vel" NumberOfComponents="3" format="ascii">'
           '0 0 0 1 1 1 2 2 2 3 3 3 4 4 4</DataArray></PointData>\n'
           '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">'
           '0 0 0 1 0 0 0 1 0 0 0 1 1 1 1</DataArray></Points>\n'
           '<Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3 1 2 3 4</DataArray>\n'
           '<DataArray type="Int32" Name="offsets" format="ascii">4 8</DataArray>\n'
           '<DataArray type="UInt8" Name="types" format="ascii">10 10</DataArray></Cells>\n'
           '</Piece></UnstructuredGrid></VTKFile>\n')
    return [legacy_sp.encode(), binary, rect.encode(), tets.encode(), vti.encode(), vtr.encode(), vtu.encode()]


def raw_seeds():
    out = []

    def seed(sidecar, data):
        out.append(json.dumps(sidecar).encode() + b"\0" + data)

    seed({"dims": [4, 3, 2], "type": "uint8"}, bytes(range(24)))
    seed({"dims": [4, 3, 2], "type": "int16", "spacing": [1, 2, 3], "origin": [10, 0, 0], "unit": "mm",
          "endian": "big"}, struct.pack(">24h", *range(-12, 12)))
    seed({"dims": [2, 2, 2], "type": "float32", "planes": {"z": [0, 10], "x": [-1, 1]}, "offset": 4},
         b"\0\0\0\0" + struct.pack("<8f", 0, 1, float("nan"), 3, float("inf"), 5, 6, 7))
    seed({"dims": [2, 2, 2], "type": "uint16", "time_steps": 3, "field": "density"},
         struct.pack("<24H", *[i * 2700 for i in range(24)]))
    seed({"dims": [3, 2, 2], "fields": [{"name": "a", "type": "uint8"},
                                        {"name": "b", "type": "float32", "offset": 12}]},
         bytes(range(12)) + struct.pack("<12f", *range(12)))
    seed({"dims": [1600, 1600, 1600], "type": "uint8"}, b"\0" * 16)  # over the budget
    return out


def surface_seeds():
    """Triangle surfaces: a tetrahedron's boundary in each format, and a few near-valid ones."""
    pts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    out = []
    stl = "solid t\n" + "".join(
        " facet normal 0 0 0\n  outer loop\n" + "".join("   vertex %g %g %g\n" % pts[v] for v in f) +
        "  endloop\n endfacet\n" for f in faces) + "endsolid t\n"
    out.append(stl.encode())
    b = bytearray(b"binary".ljust(80, b" ")) + struct.pack("<I", len(faces))
    for f in faces:
        b += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *pts[v]) for v in f) + b"\0\0"
    out.append(bytes(b))
    obj = "".join("v %g %g %g\n" % p for p in pts)
    out.append((obj + "".join("f %d %d %d\n" % tuple(v + 1 for v in f) for f in faces)).encode())
    out.append((obj + "vn 0 0 1\nvt 0 0\n" + "".join("f %d/1/1 %d/1/1 %d/1/1\n" % tuple(v - 4 for v in f)
                                                     for f in faces) + "f 1 2 3 4\n").encode())
    head = ("ply\nformat {}\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 4\nproperty list uchar int vertex_indices\nend_header\n")
    out.append((head.format("ascii 1.0") + "".join("%g %g %g\n" % p for p in pts) +
                "".join("3 %d %d %d\n" % f for f in faces)).encode())
    out.append(head.format("binary_little_endian 1.0").encode() + b"".join(struct.pack("<3f", *p) for p in pts) +
               b"".join(struct.pack("<B3i", 3, *f) for f in faces))
    legacy = ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n" +
              "".join("%g %g %g\n" % p for p in pts) + "POLYGONS 4 16\n" +
              "".join("3 %d %d %d\n" % f for f in faces) +
              "TRIANGLE_STRIPS 1 5\n4 0 1 2 3\nPOINT_DATA 4\nSCALARS p float 1\nLOOKUP_TABLE default\n1 2 3 4\n")
    out.append(legacy.encode())
    out.append(("# vtk DataFile Version 5.1\nt\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n" +
                "".join("%g %g %g\n" % p for p in pts) +
                "POLYGONS 5 12\nOFFSETS vtktypeint64\n0 3 6 9 12\nCONNECTIVITY vtktypeint64\n" +
                " ".join("%d %d %d" % f for f in faces) + "\n").encode())
    out.append(("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                "<PolyData><Piece NumberOfPoints=\"4\" NumberOfPolys=\"4\">\n"
                "<PointData Scalars=\"p\"><DataArray type=\"Float32\" Name=\"p\" format=\"ascii\">1 2 3 4</DataArray>"
                "</PointData>\n<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">" +
                " ".join("%g %g %g" % p for p in pts) + "</DataArray></Points>\n<Polys>"
                "<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">" +
                " ".join("%d %d %d" % f for f in faces) + "</DataArray>"
                "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3 6 9 12</DataArray></Polys>\n"
                "</Piece></PolyData>\n</VTKFile>\n").encode())
    return out


def points_seeds():
    """Point sets: CSV variants (ids and times, vectors, ParaView's Points:k, tabs, a BOM,
    quoted names, empty cells) and .vtp points. The HDF5 target's seeds (corpus/hdf5:
    hdf5-h5md, hdf5-plain) are files the HDF5 library wrote, kept as they are."""
    out = [
        b"x,y,z\n0,0,0\n1,2,3\n",
        b"id,time,x,y,z,speed,velocity:0,velocity:1,velocity:2\n1,0,0,0,0,1,1,0,0\n2,0,1,0,0,2,0,2,0\n1,0.5,0,1,0,3,0,0,3\n",
        b'"Points:0","Points:1","Points:2",temp\n0.5,0.25,1e-3,20\n-1,+2,3,\n',
        b"\xef\xbb\xbfa\tb\tc\tx_x\tx_y\tx_z\n1\t2\t3\t4\t5\t6\n",
        b"# comment\nstep;x;y;z\n0;1;1;1\n1;2;2;2\n1;3;3;3\n",
        b"X,Y,Z,pid,mass\n1,1,1,4,nan\n2,2,2,4,1\n",
    ]
    out.append(('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n<PolyData>\n'
                '<Piece NumberOfPoints="3" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">\n'
                '<PointData><DataArray type="Float32" Name="temp" format="ascii">1 2 3</DataArray>\n'
                '<DataArray type="Float32" Name="vel" NumberOfComponents="3" format="ascii">1 0 0 0 1 0 0 0 1</DataArray>\n'
                '<DataArray type="Int32" Name="id" format="ascii">4 5 6</DataArray></PointData>\n'
                '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray></Points>\n'
                '</Piece></PolyData>\n</VTKFile>\n').encode())
    return out


def write(name, seeds):
    d = os.path.join(HERE, "corpus", name)
    os.makedirs(d, exist_ok=True)
    for f in os.listdir(d):  # the seeds only: inputs that once failed (regress-*) stay
        if f.startswith("seed-"):
            os.remove(os.path.join(d, f))
    for i, s in enumerate(seeds):
        with open(os.path.join(d, f"seed-{i:02d}"), "wb") as f:
            f.write(s)
    print(f"{name}: {len(seeds)} seeds")


def message_dictionary():
    """The keys and enum values of the client message and scene schemas, plus tokens."""
    words = set()

    def walk(o):
        if isinstance(o, dict):
            for k, v in o.items():
                if k == "properties" and isinstance(v, dict):
                    words.update(v.keys())
                if k == "enum" and isinstance(v, list):
                    words.update(x for x in v if isinstance(x, str))
                if k == "const" and isinstance(v, str):
                    words.add(v)
                walk(v)
        elif isinstance(o, list):
            for x in o:
                walk(x)

    for schema in ("client_messages.schema.json", "scene.schema.json"):
        with open(os.path.join(ROOT, "proto", schema)) as f:
            walk(json.load(f))
    entries = ['"' + w + '"' for w in sorted(words) if re.fullmatch(r"[A-Za-z0-9_:.\-]+", w)]
    entries += ["{", "}", "[", "]", ":", ",", "null", "true", "false", "1e308", "-0", "NaN",
                '"gen:sphere:8"', '"gen:tetcube:2"', '"gen:marschner-lobb:16:steps=2"',
                '"sub/tiny.raw.json"', '"../"', '"escape/"', "\n"]
    with open(os.path.join(HERE, "message.dict"), "w") as f:
        f.write("# libFuzzer dictionary of fuzz_message, written by make_seeds.py from the keys and\n"
                "# enum values of proto/client_messages.schema.json and proto/scene.schema.json.\n")
        for e in entries:  # libFuzzer's escapes: \\, \" and \xNN
            f.write('"' + "".join(c if 32 <= ord(c) < 127 and c not in '\\"' else
                                  ("\\" + c if c in '\\"' else f"\\x{ord(c):02x}") for c in e) + '"\n')
    print(f"message.dict: {len(entries)} entries")


def main():
    message_dictionary()
    write("message", message_seeds())
    write("nifti", nifti_seeds())
    write("vtk", vtk_seeds())
    write("raw", raw_seeds())
    write("surface", surface_seeds())
    write("points", points_seeds())


if __name__ == "__main__":
    main()
