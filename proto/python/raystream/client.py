"""The asynchronous client of the Raystream render server (protocol: proto/protocol.md).

Library (raystream.Session wraps this for scripts and notebooks without asyncio):
    async with RaystreamClient("ws://127.0.0.1:8080/ws") as c:
        await c.hello()
        opened = await c.open("default", viewport=(512, 512))
        frame = await c.render(opened["camera"]["modelview"], opened["camera"]["projection"], (512, 512))
        frame.save_png("frame.png")           # colour over the scene background
        frame.depth                           # numpy float32, linear depth, inf = no hit

Command line (python -m raystream, or raystream-client once installed; needs websockets,
Pillow, NumPy; zstd tiles need zstandard):
    python -m raystream --url ws://127.0.0.1:8080/ws --scene default --out frame.png
    python -m raystream --scene default --orbit 50 --out frames/f.png   # the thesis orbit
"""
import argparse
import asyncio
import io
import json
import os
import struct
import time
import zlib

import numpy as np
import websockets
from PIL import Image

from ._version import __version__

try:
    import zstandard
except ImportError:  # only needed for zstd depth tiles
    zstandard = None

HEADER = struct.Struct("<IHHIIHHHHBBBBIIffI")
MAGIC = 0x4C545352  # "RSTL"
EMPTY = 1
# The session protocol this client speaks (version.json at the repository root; the release
# test tests/release/test_versions.py checks that they agree).
PROTOCOL = 1


class ServerError(Exception):
    def __init__(self, message):
        super().__init__(f"{message.get('code')}: {message.get('message')}")
        self.message = message
        self.code = message.get("code")
        self.field = message.get("field")


def decode_tile(data):
    """One binary tile message -> (header dict, rgba uint8 HxWx4 premultiplied, depth float32 HxW)."""
    if len(data) < HEADER.size:
        raise ValueError("tile shorter than its header")
    (magic, version, header_bytes, frame, seq, x, y, w, h, color, depth_enc, comp, scale,
     color_bytes, depth_bytes, lo, hi, flags) = HEADER.unpack_from(data)
    if magic != MAGIC or version != 1:
        raise ValueError("not a Raystream tile message")
    if header_bytes + color_bytes + depth_bytes != len(data):
        raise ValueError("tile lengths do not add up")
    hd = dict(frame=frame, seq=seq, x=x, y=y, width=w, height=h, color=color, depth=depth_enc,
              compression=comp, scale=scale, lo=lo, hi=hi, flags=flags)
    rgba = np.zeros((h, w, 4), np.uint8)
    depth = np.full((h, w), np.inf, np.float32)
    if flags & EMPTY:
        return hd, rgba, depth
    cdata = data[header_bytes:header_bytes + color_bytes]
    ddata = data[header_bytes + color_bytes:]
    if depth_enc:
        raw = {0: lambda b: b, 1: zlib.decompress,
               2: lambda b: zstandard.ZstdDecompressor().decompress(b, max_output_size=w * h * 4)}[comp](ddata)
        if depth_enc == 1:
            depth = np.frombuffer(raw, "<f4").reshape(h, w).copy()
        else:
            if depth_enc == 2:
                q = np.frombuffer(raw, "<u2").astype(np.float64)
                levels = 65534.0
            else:
                b = np.frombuffer(raw, np.uint8).reshape(-1, 3).astype(np.uint32)
                q = (b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)).astype(np.float64)
                levels = 16777214.0
            d = lo + (q - 1.0) / levels * (float(hi) - float(lo))
            d[q == 0] = np.inf
            depth = d.astype(np.float32).reshape(h, w)
    if color == 1:
        rgba = np.frombuffer(cdata, np.uint8).reshape(h, w, 4).copy()
    elif color in (2, 3):
        img = Image.open(io.BytesIO(cdata))
        img.load()
        if color == 2:
            rgba = np.asarray(img.convert("RGBA"), np.uint8).copy()
        else:
            rgba[..., :3] = np.asarray(img.convert("RGB"), np.uint8)
            rgba[..., 3] = np.where(np.isfinite(depth), 255, 0)  # JPEG: alpha from the depth
    return hd, rgba, depth


TRACKS_MAGIC = 0x4B545352  # "RSTK"


def decode_tracks(data):
    """One binary tracks message (proto/protocol.md, "Tracks") -> (header dict, list of
    (positions float32 Nx3, speeds float32 N) per track)."""
    if len(data) < 32:
        raise ValueError("tracks message shorter than its header")
    magic, version, header_bytes, tracers, points, flags, dt, keep_every = struct.unpack_from("<IHHIIIfI", data)
    if magic != TRACKS_MAGIC or version != 1:
        raise ValueError("not a Raystream tracks message")
    offsets = np.frombuffer(data, np.uint32, tracers + 1, header_bytes)
    at = header_bytes + 4 * (tracers + 1)
    xyz = np.frombuffer(data, np.float32, 3 * points, at).reshape(points, 3)
    speed = np.frombuffer(data, np.float32, points, at + 12 * points) if flags & 1 else np.zeros(points, np.float32)
    if len(data) != at + 12 * points + (4 * points if flags & 1 else 0) or offsets[-1] != points:
        raise ValueError("tracks message lengths do not add up")
    tracks = [(xyz[offsets[i]:offsets[i + 1]], speed[offsets[i]:offsets[i + 1]]) for i in range(tracers)]
    return {"tracers": tracers, "points": points, "flags": flags, "dt": dt, "keep_every": keep_every}, tracks


SLICE_MAGIC = 0x4C535352  # "RSSL"
PARTICLES_MAGIC = 0x54505352  # "RSPT"
PARTICLE_ABSENT = 65535


def decode_slice(data):
    """One binary slice message (proto/protocol.md, "Slices") -> (header dict, RGBA uint8
    HxWx4 with row 0 at the top, values float32 HxW with NaN where the plane has no data, or
    None when the message has no values)."""
    magic, version, header_bytes, w, h, flags, obj = struct.unpack_from("<IHHIIII", data)
    if magic != SLICE_MAGIC or version != 1:
        raise ValueError("not a version 1 slice message")
    rgba = np.frombuffer(data, np.uint8, w * h * 4, header_bytes).reshape(h, w, 4)
    values = None
    if flags & 1:
        values = np.frombuffer(data, "<f4", w * h, header_bytes + w * h * 4).reshape(h, w)
    return {"width": w, "height": h, "flags": flags, "object": obj}, rgba, values


def decode_particles(data):
    """One binary particles message (proto/protocol.md, "Particles") -> (header dict, world
    positions float64 Nx3 with NaN rows for absent particles (None in a values-only message),
    values float64 N or None)."""
    if len(data) < 64:
        raise ValueError("particles message shorter than its header")
    magic, version, header_bytes, pset, step, count, total, flags, t = struct.unpack_from("<IHHIIIIIf", data)
    if magic != PARTICLES_MAGIC or version != 1:
        raise ValueError("not a Raystream particles message")
    origin = np.array(struct.unpack_from("<3f", data, 32), np.float64)
    scale = np.array(struct.unpack_from("<3f", data, 44), np.float64)
    value_lo, value_scale = struct.unpack_from("<2f", data, 56)
    quantized, with_values, values_quantized = bool(flags & 1), bool(flags & 2), bool(flags & 4)
    has_positions = not flags & 8
    pos_bytes = 0 if not has_positions else (6 * count + 3) // 4 * 4 if quantized else 12 * count
    val_bytes = (2 if values_quantized else 4) * count if with_values else 0
    if len(data) != header_bytes + pos_bytes + val_bytes:
        raise ValueError("particles message lengths do not add up")
    if not has_positions:
        xyz = None
    elif quantized:
        q = np.frombuffer(data, np.uint16, 3 * count, header_bytes).reshape(count, 3)
        xyz = origin + q.astype(np.float64) * scale
        xyz[q[:, 0] == PARTICLE_ABSENT] = np.nan
    else:
        xyz = np.frombuffer(data, np.float32, 3 * count, header_bytes).reshape(count, 3).astype(np.float64)
    values = None
    if with_values:
        at = header_bytes + pos_bytes
        if values_quantized:
            qv = np.frombuffer(data, np.uint16, count, at)
            values = value_lo + qv.astype(np.float64) * value_scale
            values[qv == PARTICLE_ABSENT] = np.nan
        else:
            values = np.frombuffer(data, np.float32, count, at).astype(np.float64)
    header = {"set": pset, "step": step, "count": count, "total": total, "flags": flags, "time": t,
              "origin": origin, "scale": scale}
    return header, xyz, values


class Frame:
    """A frame as the client holds it: tiles applied onto the previous frame's pixels."""

    def __init__(self, header, rgba, depth, background=(0, 0, 0)):
        self.header = header
        self.rgba = rgba
        self.depth = depth
        self.background = background
        self.received_at = time.monotonic()

    def image(self):
        """Colour composited over the background, uint8 HxWx3."""
        c = self.rgba[..., :3].astype(np.float64)
        a = self.rgba[..., 3:4].astype(np.float64) / 255.0
        bg = np.array(self.background, np.float64) * 255.0
        return np.clip(np.rint(c + (1.0 - a) * bg), 0, 255).astype(np.uint8)

    def save_png(self, path):
        Image.fromarray(self.image()).save(path)


class RaystreamClient:
    def __init__(self, url, token=None, max_size=None, ssl=None, origin=None):
        self.url = url
        self.token = token
        self.max_size = max_size
        self.ssl = ssl  # an ssl.SSLContext for wss:// (e.g. trusting a test certificate)
        self.origin = origin
        self.ws = None
        self.rgba = None  # the client's current picture (tiles accumulate)
        self.depth = None
        self.size = None
        self.background = (0, 0, 0)
        self.messages = []  # JSON messages seen, for tests (progress, stats, ...)

    async def __aenter__(self):
        extra = {"ssl": self.ssl} if self.ssl is not None else {}
        if self.origin:
            extra["origin"] = self.origin
        self.ws = await websockets.connect(self.url, subprotocols=["raystream"], max_size=self.max_size, **extra)
        return self

    async def __aexit__(self, *exc):
        await self.ws.close()

    async def send(self, message):
        await self.ws.send(json.dumps(message) if not isinstance(message, (str, bytes)) else message)

    async def recv_json(self, until=None, timeout=120):
        """Next JSON message (of a type in `until`, skipping others, and the tiles of frames
        not asked for); raises ServerError on errors."""
        while True:
            m = await asyncio.wait_for(self.ws.recv(), timeout)
            if isinstance(m, bytes):
                raise RuntimeError("unexpected binary message")
            m = json.loads(m)
            self.messages.append(m)
            if m["type"] == "error" and (until is None or "error" not in until):
                raise ServerError(m)
            if until is None or m["type"] in until:
                return m
            if m["type"] == "frame":
                for _ in range(m["tiles"]):
                    await asyncio.wait_for(self.ws.recv(), timeout)

    async def hello(self):
        msg = {"type": "hello", "protocol": PROTOCOL, "client": f"raystream-python/{__version__}"}
        if self.token:
            msg["token"] = self.token
        await self.send(msg)
        return await self.recv_json({"welcome"})

    async def open(self, scene, viewport=None):
        msg = {"type": "open", "scene": scene}
        if viewport:
            msg["viewport"] = list(viewport)
        await self.send(msg)
        opened = await self.recv_json({"opened"}, timeout=600)
        self.background = tuple(opened.get("background", (0, 0, 0)))
        return opened

    async def read_frame(self, timeout=120, header=None):
        """Reads the next frame: its JSON header (unless given: one just received) and tile
        messages; returns a Frame."""
        if header is None:
            header = await self.recv_json({"frame"}, timeout)
        w, h = header["width"], header["height"]
        if self.size != (w, h):
            self.size = (w, h)
            self.rgba = np.zeros((h, w, 4), np.uint8)
            self.depth = np.full((h, w), np.inf, np.float32)
        for _ in range(header["tiles"]):
            data = await asyncio.wait_for(self.ws.recv(), timeout)
            if not isinstance(data, bytes):
                raise RuntimeError(f"expected a tile, got {data[:200]}")
            hd, rgba, depth = decode_tile(data)
            if hd["frame"] != header["frame"]:
                raise RuntimeError("tile of another frame")
            y, x = hd["y"], hd["x"]
            self.rgba[y:y + hd["height"], x:x + hd["width"]] = rgba
            self.depth[y:y + hd["height"], x:x + hd["width"]] = depth
        return Frame(header, self.rgba.copy(), self.depth.copy(), self.background)

    async def send_depth_bound(self, seq, depth, quantize=True, deflate=True):
        """Sends the client's depth bound ("RSDB", protocol.md) for the camera `seq`: a
        (height, width) array of linear depth, rows from the top, inf = no bound; None
        clears it. Send it before the set_camera of that seq."""
        import struct
        import zlib
        if depth is None:
            await self.ws.send(struct.pack("<IHHIHHBBHffI", 0x42445352, 1, 32, seq, 0, 0, 2, 0, 0, 0, 0, 0))
            return
        depth = np.asarray(depth, np.float32)
        h, w = depth.shape
        finite = np.isfinite(depth)
        lo = float(depth[finite].min()) if finite.any() else 0.0
        hi = float(depth[finite].max()) if finite.any() else 0.0
        if quantize:
            q = np.zeros(depth.shape, np.uint16)
            if hi > lo:
                q[finite] = 1 + np.floor((depth[finite] - lo) / (hi - lo) * 65534).astype(np.uint16)
            else:
                q[finite] = 1
            raw = q.astype("<u2").tobytes()
        else:
            raw = depth.astype("<f4").tobytes()
        payload = zlib.compress(raw, 1) if deflate else raw
        header = struct.pack("<IHHIHHBBHffI", 0x42445352, 1, 32, seq, w, h, 2 if quantize else 1,
                             1 if deflate else 0, 0, lo, hi, len(payload))
        await self.ws.send(header + payload)

    async def summary(self, obj=0, preview=64):
        """The histogram, label values and preview grid of an object (get_summary)."""
        await self.send({"type": "get_summary", "object": obj, "preview": preview})
        return await self.recv_json({"summary"})

    async def set_camera(self, modelview, projection, viewport, seq):
        await self.send({"type": "set_camera", "seq": seq, "modelview": list(modelview),
                         "projection": list(projection), "viewport": list(viewport)})

    async def trace(self, vector, seeds, obj=0, **options):
        """Tracers through object obj's vector field: sends `trace` (seeds: {"points": [x, y, z,
        ...]} or {"count": N, "box": {...}}; options: steps, step_cells, time, keep_every, id),
        returns (the `traced` message, its decoded tracks)."""
        await self.send({"type": "trace", "object": obj, "vector": vector, "seeds": seeds, **options})
        traced = await self.recv_json({"traced"}, timeout=600)
        return traced, decode_tracks(await self.recv_binary(TRACKS_MAGIC))[1]

    async def recv_binary(self, magic, timeout=600):
        """The next binary message starting with `magic` (uint32, little endian); the frames
        that come in between are skipped with their tiles."""
        while True:
            data = await asyncio.wait_for(self.ws.recv(), timeout)
            if isinstance(data, bytes) and struct.unpack_from("<I", data)[0] == magic:
                return data
            if not isinstance(data, bytes):
                m = json.loads(data)
                self.messages.append(m)
                if m["type"] == "frame":
                    for _ in range(m["tiles"]):
                        await asyncio.wait_for(self.ws.recv(), timeout)

    async def particles(self, pset=0, steps=(0,), **options):
        """A point set's steps (get_particles; options: color_by, max_count, encoding, id):
        returns [(the `particles` message, header, positions, values)] in step order sent."""
        await self.send({"type": "get_particles", "set": pset, "steps": list(steps), **options})
        out = []
        while len(out) < len(steps):
            msg = await self.recv_json({"particles"}, timeout=600)
            out.append((msg, *decode_particles(await self.recv_binary(PARTICLES_MAGIC))))
        return out

    async def slice(self, plane, viewport, obj=0, **options):
        """One slice plane of object obj as a 2D image (get_slice; plane: {"axis", "position"}
        or {"point", "normal"}; options: rect, up, time, values, id): returns (the `slice`
        message, RGBA HxWx4, values HxW or None)."""
        await self.send({"type": "get_slice", "object": obj, "plane": plane, "viewport": list(viewport), **options})
        msg = await self.recv_json({"slice"}, timeout=600)
        _, rgba, values = decode_slice(await self.recv_binary(SLICE_MAGIC))
        return msg, rgba, values

    async def render(self, modelview, projection, viewport, seq=1, full=True):
        """Sets the camera and returns its (full quality, if asked) frame."""
        await self.set_camera(modelview, projection, viewport, seq)
        while True:
            f = await self.read_frame()
            if f.header["seq"] == seq and (not full or f.header["quality"] == "full"):
                return f

    async def render_path(self, path, viewport, path_id="path"):
        """Renders a camera path (proto/camera_path.schema.json); yields Frames in order."""
        await self.send({"type": "render_path", "id": path_id, "path": path, "viewport": list(viewport)})
        frames = []
        count = None
        while count is None or len(frames) < count:
            f = await self.read_frame(timeout=600)
            if "path" not in f.header or f.header["path"]["id"] != path_id:  # echoed as sent
                continue
            count = f.header["path"]["count"]
            frames.append(f)
        await self.recv_json({"path_done"})
        return frames



def percentile(values, p):
    """The p-th percentile (nearest rank) of values; NaN when empty."""
    v = sorted(values)
    if not v:
        return float("nan")
    return v[min(len(v) - 1, int(round(p / 100 * (len(v) - 1))))]


def orbit_modelview(opened, angle):
    """The opened camera's modelview turned by `angle` about its up axis (the eye-space y
    axis in world coordinates) through the centre of the scene bounds."""
    import math
    import numpy as np
    m = np.array(opened["camera"]["modelview"], float).reshape(4, 4).T
    b = opened["bounds"]
    c = (np.array(b["min"], float) + np.array(b["max"], float)) / 2
    up = m[1, :3] / np.linalg.norm(m[1, :3])
    k = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    r = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)
    rot = np.eye(4)
    rot[:3, :3] = r
    rot[:3, 3] = c - r @ c
    return list((m @ rot).T.reshape(-1))

async def main_async(args):
    async with RaystreamClient(args.url, args.token) as c:
        await c.hello()
        viewport = tuple(int(v) for v in args.size.split("x"))
        scene = json.load(open(args.scene)) if args.scene.endswith(".json") else args.scene
        opened = await c.open(scene, viewport)
        cam = opened["camera"]
        if args.orbit:
            frames = await c.render_path({"preset": "orbit", "frames": args.orbit}, viewport)
            base, ext = os.path.splitext(args.out)
            for i, f in enumerate(frames):
                f.save_png(f"{base}_{i:04d}{ext}")
            print(f"wrote {len(frames)} frames like {base}_0000{ext}")
        else:
            t0 = time.monotonic()
            f = await c.render(cam["modelview"], cam["projection"], viewport)
            f.save_png(args.out)
            print(f"wrote {args.out}: {f.header['tiles']} tiles, {f.header['bytes']} bytes, "
                  f"render {f.header['render_ms']:.1f} ms, {1000 * (time.monotonic() - t0):.1f} ms round trip")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    ap.add_argument("--token")
    ap.add_argument("--scene", default="default", help="scene name on the server, or a scene .json file")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--orbit", type=int, default=0, help="render the orbit preset with this many frames")
    ap.add_argument("--out", default="frame.png")
    asyncio.run(main_async(ap.parse_args()))

