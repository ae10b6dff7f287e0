"""Seeing a run: one frame drawer, and the video, page and summary picture built on it.

::

    from ecosim.replay import load, draw_frame, write_video, write_html
    rec = load("runs/storm-seed1-...")
    img = draw_frame(rec, 42.0)          # RGB uint8, 720 x 960
    write_video(rec, "storm.mp4", speed=10, fps=20)
    write_html(rec, "storm.html")

``ecosim replay RUN_DIR`` is the command-line face of this package.
"""

from ecosim.replay.data import ReplayError, RunRecords, WorldView, load
from ecosim.replay.draw import Drawer, Viewport, draw_frame, frame_times
from ecosim.replay.html import page_data, write_html
from ecosim.replay.summary import write_summary
from ecosim.replay.video import write_video

__all__ = [
    "Drawer",
    "ReplayError",
    "RunRecords",
    "Viewport",
    "WorldView",
    "draw_frame",
    "frame_times",
    "load",
    "page_data",
    "write_html",
    "write_summary",
    "write_video",
]
