#!/usr/bin/env python3
"""Small volumes in the formats big data comes in, written by the formats' own writers:
h5py (HDF5), zarr + numcodecs (Zarr v2, OME-Zarr), tifffile (TIFF), pydicom (DICOM).

Every sample holds the same field, value(x, y, z) = x + 10 y + 100 z on a 7 x 6 x 5 grid
(x fastest; NumPy shape (z, y, x)), so a test can compare what the server reads with one
array. `manifest.json` in OUT lists each sample with what the reader must find: its type,
its spacing and origin (or world transform), its fields and time steps.

    make_format_samples.py OUT
"""
import json
import os
import sys

import numpy as np

NX, NY, NZ = 7, 6, 5


def field(dtype=np.uint16, nz=NZ, ny=NY, nx=NX):
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return (x + 10 * y + 100 * z).astype(dtype)


def write_hdf5(out, manifest):
    import h5py
    v = field()
    with h5py.File(os.path.join(out, "volume.h5"), "w") as f:
        d = f.create_dataset("/sim/density", data=v, chunks=(2, 3, 4), compression="gzip", shuffle=True)
        d.attrs["element_size_um"] = np.array([2.0, 0.5, 0.25])  # z, y, x
        f.create_dataset("/sim/pressure", data=v.astype(">f8") * 0.5)  # big-endian float64
        f.create_dataset("/sim/other", data=np.zeros((3, 4, 5), np.uint8))  # another shape: skipped
    manifest["volume.h5"] = {"dims": [NX, NY, NZ], "spacing": [0.25, 0.5, 2.0], "unit": "um",
                             "fields": {"/sim/density": ["uint16", 1.0], "/sim/pressure": ["float32", 0.5]}}
    # contiguous, uncompressed uint8 in time steps (t, z, y, x): memory-mapped
    with h5py.File(os.path.join(out, "series.h5"), "w") as f:
        f.create_dataset("data", data=np.stack([field(np.uint8), field(np.uint8) + 1]).astype(np.uint8))
    manifest["series.h5"] = {"dims": [NX, NY, NZ], "steps": 2, "fields": {"/data": ["uint8", 1.0]}, "step_offset": 1}
    with h5py.File(os.path.join(out, "int32.h5"), "w") as f:
        f.create_dataset("v", data=field(np.int32) - 300)
    manifest["int32.h5"] = {"dims": [NX, NY, NZ], "fields": {"/v": ["float32", 1.0]}, "offset": -300}


def write_zarr(out, manifest):
    import zarr
    from numcodecs import Blosc, GZip, Zlib, Zstd
    v = field()
    variants = {
        "blosc_lz4.zarr": dict(compressor=Blosc(cname="lz4", clevel=5, shuffle=Blosc.SHUFFLE)),
        "blosc_zstd_bitshuffle.zarr": dict(compressor=Blosc(cname="zstd", clevel=3, shuffle=Blosc.BITSHUFFLE)),
        "zstd.zarr": dict(compressor=Zstd(level=3)),
        "zlib.zarr": dict(compressor=Zlib(level=6)),
        "gzip.zarr": dict(compressor=GZip(level=6)),
        "raw_f_order.zarr": dict(compressor=None, order="F"),
        "nested.zarr": dict(compressor=Zstd(level=1), dimension_separator="/"),
    }
    for name, kw in variants.items():
        a = zarr.open_array(os.path.join(out, name), mode="w", shape=v.shape, chunks=(2, 4, 3), dtype=v.dtype, **kw)
        a[...] = v
        manifest[name] = {"dims": [NX, NY, NZ], "fields": {"value": ["uint16", 1.0]}}
    # big-endian float32 with a missing chunk (fill value 7)
    a = zarr.open_array(os.path.join(out, "big_endian_fill.zarr"), mode="w", shape=v.shape, chunks=(5, 3, 7),
                        dtype=">f4", fill_value=7.0, compressor=Zlib(level=1))
    a[:, 3:, :] = v[:, 3:, :].astype(np.float32)  # chunk (0, 0, 0) stays unwritten
    manifest["big_endian_fill.zarr"] = {"dims": [NX, NY, NZ], "fields": {"value": ["float32", 1.0]}, "fill_below_y": [3, 7.0]}

    # OME-Zarr 0.4: (t, c, z, y, x), two levels, scale + translation, channel names
    root = zarr.open_group(os.path.join(out, "image.ome.zarr"), mode="w")
    data = np.stack([np.stack([v, v + 1000])])  # t=1, c=2
    root.create_dataset("0", data=data, chunks=(1, 1, 3, 3, 3), compressor=Blosc(cname="zstd", clevel=5, shuffle=Blosc.SHUFFLE))
    root.create_dataset("1", data=data[:, :, ::2, ::2, ::2], chunks=(1, 1, 3, 3, 3), compressor=Blosc(cname="lz4"))
    root.attrs["multiscales"] = [{
        "version": "0.4", "name": "sample",
        "axes": [{"name": "t", "type": "time"}, {"name": "c", "type": "channel"},
                 {"name": "z", "type": "space", "unit": "micrometer"}, {"name": "y", "type": "space", "unit": "micrometer"},
                 {"name": "x", "type": "space", "unit": "micrometer"}],
        "datasets": [
            {"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 3.0, 2.0, 1.0]},
                                                        {"type": "translation", "translation": [0, 0, 30.0, 20.0, 10.0]}]},
            {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 6.0, 4.0, 2.0]},
                                                        {"type": "translation", "translation": [0, 0, 31.5, 21.0, 10.5]}]},
        ],
    }]
    root.attrs["omero"] = {"channels": [{"label": "DAPI"}, {"label": "GFP"}]}
    manifest["image.ome.zarr"] = {"dims": [NX, NY, NZ], "spacing": [1.0, 2.0, 3.0], "origin": [10.0, 20.0, 30.0], "unit": "um",
                                  "fields": {"DAPI": ["uint16", 1.0], "GFP": ["uint16", 1.0]}, "offsets": {"GFP": 1000}}
    manifest["image.ome.zarr/1"] = {"dims": [4, 3, 3], "spacing": [2.0, 4.0, 6.0], "origin": [10.5, 21.0, 31.5], "unit": "um",
                                    "fields": {"DAPI": ["uint16", 1.0], "GFP": ["uint16", 1.0]}, "offsets": {"GFP": 1000},
                                    "subsample": 2}


def write_tiff(out, manifest):
    import tifffile
    v = field()
    tifffile.imwrite(os.path.join(out, "stack.tif"), v)  # multi-page: one page per z
    manifest["stack.tif"] = {"dims": [NX, NY, NZ], "fields": {"intensity": ["uint16", 1.0]}}
    # real-world variants: deflate-compressed, tiled, big-endian (Motorola byte order)
    tifffile.imwrite(os.path.join(out, "deflate.tif"), v, compression="zlib")
    tifffile.imwrite(os.path.join(out, "tiled.tif"), v, tile=(16, 16))
    tifffile.imwrite(os.path.join(out, "big_endian.tif"), v, byteorder=">")
    for name in ("deflate.tif", "tiled.tif", "big_endian.tif"):
        manifest[name] = {"dims": [NX, NY, NZ], "fields": {"intensity": ["uint16", 1.0]}}
    os.makedirs(os.path.join(out, "slices"), exist_ok=True)
    for z in range(NZ):  # names that sort wrongly as text: s2 before s10
        tifffile.imwrite(os.path.join(out, "slices", "s%d.tif" % (z * 4)), v[z].astype(np.uint16))
    manifest["slices"] = {"dims": [NX, NY, NZ], "fields": {"intensity": ["uint16", 1.0]}}


def write_headers(out, manifest):
    """Variants ITK's writers do not make: a big-endian NRRD and a MetaImage with MSB data,
    headers written by hand as the formats specify (teem's NRRD0004, MetaIO's keys)."""
    v = field(np.int16)
    raw = v.astype(">i2").tobytes()
    with open(os.path.join(out, "big_endian.nrrd"), "wb") as f:
        f.write(b"NRRD0004\ntype: short\ndimension: 3\nspace: left-posterior-superior\n"
                b"sizes: 7 6 5\nspace directions: (1,0,0) (0,1,0) (0,0,2)\nkinds: domain domain domain\n"
                b"endian: big\nencoding: raw\nspace origin: (0,0,0)\n\n" + raw)
    manifest["big_endian.nrrd"] = {"dims": [NX, NY, NZ], "spacing": [1.0, 1.0, 2.0], "space": "RAS",
                                   "world_from_grid": [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                                   "fields": {"intensity": ["int16", 1.0]}}
    with open(os.path.join(out, "msb.raw"), "wb") as f:
        f.write(raw)
    with open(os.path.join(out, "msb.mhd"), "w") as f:
        f.write("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = True\n"
                "CompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = 0 0 0\n"
                "ElementSpacing = 1 1 1\nDimSize = 7 6 5\nElementType = MET_SHORT\nElementDataFile = msb.raw\n")
    manifest["msb.mhd"] = {"dims": [NX, NY, NZ], "space": "RAS",
                           "world_from_grid": [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                           "fields": {"intensity": ["int16", 1.0]}}


def write_dicom(out, manifest):
    write_dicom_series(out, manifest, "dicom", explicit=True, intercept=0)
    write_dicom_series(out, manifest, "dicom_implicit_hu", explicit=False, intercept=-1024)


def write_dicom_series(out, manifest, name, explicit, intercept):
    import pydicom
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, ImplicitVRLittleEndian, generate_uid
    v = field(np.int16)
    folder = os.path.join(out, name)
    os.makedirs(folder, exist_ok=True)
    series, study = generate_uid(), generate_uid()
    spacing = (0.8, 0.9, 2.5)  # column (x), row (y), slice
    origin = (-100.0, -80.0, 40.0)  # LPS
    order = [3, 0, 4, 1, 2]  # files written out of slice order
    for n, z in enumerate(order):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.2"  # CT Image Storage
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian if explicit else ImplicitVRLittleEndian
        ds = Dataset()
        ds.file_meta = meta
        ds.SOPClassUID = meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.Modality = "CT"
        ds.PatientName = "Sample^Raystream"
        ds.PatientID = "RS0001"
        ds.StudyInstanceUID = study
        ds.SeriesInstanceUID = series
        ds.FrameOfReferenceUID = study
        ds.SeriesNumber = 1
        ds.InstanceNumber = n + 1
        ds.ImagePositionPatient = [origin[0], origin[1], origin[2] + z * spacing[2]]
        ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
        ds.PixelSpacing = [spacing[1], spacing[0]]  # row spacing, column spacing
        ds.SliceThickness = spacing[2]
        ds.Rows, ds.Columns = NY, NX
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 1
        ds.RescaleIntercept = intercept  # CT: Hounsfield units = stored - 1024
        ds.RescaleSlope = 1
        ds.PixelData = v[z].tobytes()
        ds.is_little_endian, ds.is_implicit_VR = True, not explicit
        ds.save_as(os.path.join(folder, "IM%04d" % n), write_like_original=False)
    # LPS origin (-100, -80, 40) -> RAS (100, 80, 40); x and y axes point to -x, -y in RAS
    manifest[name] = {"dims": [NX, NY, NZ], "spacing": list(spacing), "unit": "mm", "space": "RAS",
                      "world_from_grid": [[-1, 0, 0, 100.0], [0, -1, 0, 80.0], [0, 0, 1, 40.0], [0, 0, 0, 1]],
                      "fields": {"intensity": ["int16", 1.0]}, "offset": intercept}


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    manifest = {}
    for w in (write_hdf5, write_zarr, write_tiff, write_headers, write_dicom):
        w(out, manifest)
    path = os.path.join(out, "manifest.json")
    old = json.load(open(path)) if os.path.exists(path) else {}
    old.update(manifest)
    json.dump(old, open(path, "w"), indent=1)


if __name__ == "__main__":
    main()
