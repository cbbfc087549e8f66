"""python -m raystream: one frame, or the orbit preset's frames, of a scene to PNG files."""
from .client import main

main()
