"""A blocking session with a Raystream server, for scripts and notebooks.

    import raystream
    with raystream.connect("ws://127.0.0.1:8080/ws") as rs:
        rs.open("default", size=(512, 512))
        frame = rs.render()                  # the scene's camera, full quality
        frame.image()                        # uint8 H x W x 3 over the background
        frame.depth                          # float32 H x W linear depth, inf = no hit
        rs.set_params(mode="mip", window=[20, 120])
        rs.render_path({"preset": "orbit", "frames": 36}, out="orbit/f%04d.png")

Each call sends its request and waits for the answer. The asyncio client (RaystreamClient)
runs on a loop in a thread of its own, so a Session also works where a loop is running
already (Jupyter).
"""
import asyncio
import os
import threading

from .client import RaystreamClient, ServerError


class Session:
    """One connection and session; see connect()."""

    def __init__(self, url, token=None, timeout=600, **options):
        self.url = url
        self.timeout = timeout
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="raystream-client", daemon=True)
        self._thread.start()
        self.client = RaystreamClient(url, token, **options)
        self.welcome = None
        self.opened = None
        self.size = None
        self._seq = 0
        try:
            self._run(self.client.__aenter__())
            self.welcome = self._run(self.client.hello())
        except BaseException:
            self._stop()
            raise

    def _run(self, coroutine):
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(self.timeout)

    def _stop(self):
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)
        self._loop.close()

    def close(self):
        """Closes the connection (the server ends the session)."""
        if self._loop.is_closed():
            return
        try:
            self._run(self.client.__aexit__(None, None, None))
        finally:
            self._stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- scene and parameters -------------------------------------------------------

    def scenes(self):
        """The scene names the server offers (welcome.scenes)."""
        return list((self.welcome or {}).get("scenes", []))

    def open(self, scene, size=(512, 512)):
        """Opens a scene (a name on the server or a scene dict, proto/scene.schema.json) for
        frames of size (width, height); returns the `opened` message."""
        self.size = tuple(int(v) for v in size)
        self.opened = self._run(self.client.open(scene, self.size))
        return self.opened

    def set_params(self, obj=0, **params):
        """set_params for object obj (any object key of the scene schema except data); waits
        for the server's `params`. Raises ServerError naming the field when refused."""
        self._run(self._send_and_wait({"type": "set_params", "object": obj, **params}, {"params"}))

    def set_stream(self, **settings):
        """set_stream (color, depth, jpeg_quality, tile_size, ...); returns the `stream` answer."""
        return self._run(self._send_and_wait({"type": "set_stream", **settings}, {"stream"}))

    async def _send_and_wait(self, message, until):
        await self.client.send(message)
        return await self.client.recv_json(until, timeout=self.timeout)

    # ---- frames -----------------------------------------------------------------------

    def camera(self):
        """The scene's camera as `opened` gives it: (modelview, projection), 16 numbers each,
        column major."""
        c = self._need_open()["camera"]
        return list(c["modelview"]), list(c["projection"])

    def render(self, modelview=None, projection=None, size=None):
        """The full-quality frame of a camera (default: the scene's): a Frame with rgba
        (uint8 H x W x 4, premultiplied), depth (float32 H x W, linear, inf = no hit),
        image() (RGB over the background) and save_png(path)."""
        self._need_open()
        mv, pr = self.camera()
        self._seq += 1
        size = tuple(size or self.size)
        return self._run(self.client.render(modelview or mv, projection or pr, size, seq=self._seq))

    def render_path(self, path, size=None, out=None):
        """Every camera of a camera path (proto/camera_path.schema.json: cameras, keyframes or
        the orbit preset) at full quality, in order. out: a printf pattern ("f%04d.png") or a
        file name ("f.png" becomes f_0000.png, ...) the frames are written to. Returns the
        Frames."""
        self._need_open()
        frames = self._run(self.client.render_path(path, tuple(size or self.size)))
        if out:
            for i, f in enumerate(frames):
                name = out % i if "%" in out else "{0}_{2:04d}{1}".format(*os.path.splitext(out), i)
                folder = os.path.dirname(name)
                if folder:
                    os.makedirs(folder, exist_ok=True)
                f.save_png(name)
        return frames

    # ---- values -----------------------------------------------------------------------

    def pick(self, x, y, modelview=None, projection=None, size=None):
        """What lies at pixel (x, y) (from the top left; pixel centres at +0.5) for a camera
        (default the scene's): the `picked` message (object, world, depth, values, ...)."""
        mv, pr = self.camera()
        w, h = tuple(size or self.size)
        msg = {"type": "pick", "x": x, "y": y, "modelview": modelview or mv, "projection": projection or pr,
               "viewport": [w, h]}
        return self._run(self._send_and_wait(msg, {"picked"}))

    def slice(self, plane, size=(256, 256), obj=0, **options):
        """One slice plane of object obj as a 2D image (get_slice): plane {"axis": "z",
        "position": p} or {"point": [..], "normal": [..]}; options rect, up, time, values.
        Returns (the `slice` message, RGBA uint8 H x W x 4, values float32 H x W or None)."""
        self._need_open()
        return self._run(self.client.slice(plane, size, obj, **options))

    def stats(self):
        """The server's `stats` (frames, latency, memory of data and trees)."""
        return self._run(self._send_and_wait({"type": "get_stats"}, {"stats"}))

    def _need_open(self):
        if not self.opened:
            raise RuntimeError("no scene open: call open() first")
        return self.opened


def connect(url="ws://127.0.0.1:8080/ws", token=None, timeout=600, **options):
    """A Session with the server at url (ws:// or wss://), after hello. options: max_size,
    ssl (an ssl.SSLContext), origin."""
    return Session(url, token, timeout, **options)


__all__ = ["Session", "connect", "ServerError"]
