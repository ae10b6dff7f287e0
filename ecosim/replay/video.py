"""A run as a video: ``.mp4`` through OpenCV's writer, ``.gif`` through Pillow.

Every frame is :func:`ecosim.replay.draw.draw_frame` at the frame's simulated time;
``speed`` is simulated seconds per video second, so a video has
``floor((to - from) * fps / speed) + 1`` frames.  The file is written to a temporary
name beside the target and renamed when complete, so an interrupted replay never
leaves half a video under the name asked for.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from ecosim.replay.data import ReplayError, RunRecords
from ecosim.replay.draw import Drawer, frame_times

__all__ = ["VIDEO_SUFFIXES", "write_video"]

VIDEO_SUFFIXES = (".mp4", ".gif")
#: GIF frames are drawn at full size and shrunk by this factor (GIFs are big).
GIF_SCALE = 0.5


def write_video(records: RunRecords, path: str | Path, *, fps: float = 20.0,
                speed: float = 10.0, start: float | None = None, stop: float | None = None,
                on_frame: Callable[[int, int], None] | None = None) -> int:
    """Write the frames from ``start`` to ``stop`` (default: the whole run); return their count.

    Raises:
        ReplayError: an unknown suffix, or a file that cannot be written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ReplayError(f"--video {path}: the file name must end in .mp4 or .gif "
                          f"(got {path.suffix or 'no suffix'!r})")
    start = records.start if start is None else float(start)
    stop = records.end if stop is None else float(stop)
    times = frame_times(start, stop, fps, speed)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{suffix}")
    drawer = Drawer(records)
    _check_writable(path)
    try:
        if suffix == ".mp4":
            _mp4(drawer, times, tmp, fps, on_frame)
        else:
            _gif(drawer, times, tmp, fps, on_frame)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return len(times)


def _check_writable(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ReplayError(f"{path}: cannot write the video: no folder {parent}")
    if not os.access(parent, os.W_OK):
        raise ReplayError(f"{path}: cannot write the video: folder {parent} is not writable")
    if path.is_dir():
        raise ReplayError(f"{path}: cannot write the video: it is a folder")


def _mp4(drawer: Drawer, times: np.ndarray, tmp: Path, fps: float, on_frame) -> None:
    h, w = drawer.size
    out = cv2.VideoWriter(str(tmp), cv2.VideoWriter.fourcc(*"mp4v"), float(fps), (w, h))
    if not out.isOpened():
        raise ReplayError(f"{tmp.with_name(tmp.name[1:])}: OpenCV could not open an mp4 writer")
    try:
        for k, t in enumerate(times.tolist()):
            out.write(cv2.cvtColor(drawer.draw(t), cv2.COLOR_RGB2BGR))
            if on_frame is not None:
                on_frame(k + 1, len(times))
    finally:
        out.release()


def _gif(drawer: Drawer, times: np.ndarray, tmp: Path, fps: float, on_frame) -> None:
    from PIL import Image

    h, w = drawer.size
    size = (int(w * GIF_SCALE), int(h * GIF_SCALE))

    def frames():
        for k, t in enumerate(times.tolist()):
            img = cv2.resize(drawer.draw(t), size, interpolation=cv2.INTER_AREA)
            if on_frame is not None:
                on_frame(k + 1, len(times))
            yield Image.fromarray(img).quantize(colors=64, method=Image.Quantize.MEDIANCUT)

    it = frames()
    first = next(it)
    first.save(tmp, format="GIF", save_all=True, append_images=it,
               duration=max(20, round(1000 / fps)), loop=0, optimize=False)
