"""Scripting the Raystream render server from Python (proto/protocol.md).

connect() opens a blocking Session (scripts, notebooks); RaystreamClient is the asyncio
client it wraps (load tests, many sessions at once). Frames come as NumPy arrays: colour
(premultiplied RGBA) and linear depth; slices and picks as the server sends them. The decoders
of the binary messages (tiles, tracks, particles, slices) are here too.
"""
from ._version import __version__
from .client import (
    PROTOCOL, Frame, RaystreamClient, ServerError, decode_particles, decode_slice, decode_tile, decode_tracks,
    orbit_modelview, percentile,
)
from .session import Session, connect

__all__ = [
    "__version__", "PROTOCOL", "Frame", "RaystreamClient", "ServerError", "Session", "connect", "decode_particles",
    "decode_slice", "decode_tile", "decode_tracks", "orbit_modelview", "percentile",
]
