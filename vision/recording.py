"""``ecosim track --record FILE.mp4``: the camera frames as the tracker saw them, annotated.

Each frame the loop measures is written with the motion image (pixels over the noise
threshold of Eq. 19, tinted red in proportion to their difference), then the centroid
(Eq. 20), the direction of motion (§9) and a caption with the servo's pan angle, drawn
by :func:`vision.draw.draw_tracking` -- the same drawing as the Gymnasium env's
``rgb_array`` render.  The video goes to a temporary file beside the target and is
renamed when the run ends, so an unfinished file never sits under the name asked for.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from vision.draw import draw_tracking
from vision.errors import VisionError
from vision.motion import Motion

__all__ = ["TrackerRecorder", "check_record_path", "motion_overlay"]

_TINT = np.array([0, 0, 255], np.float32)  # BGR red


def check_record_path(path: str | Path) -> Path:
    """``path`` if a video can be written there, else a :class:`VisionError` saying why."""
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise VisionError(f"--record {path}: the file name must end in .mp4")
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise VisionError(f"--record {path}: it is a folder")
    if not parent.is_dir():
        raise VisionError(f"--record {path}: no folder {parent}")
    if not os.access(parent, os.W_OK):
        raise VisionError(f"--record {path}: folder {parent} is not writable")
    return path


def motion_overlay(frame: np.ndarray, j3: np.ndarray) -> np.ndarray:
    """``frame`` (BGR) with the motion image blended in red where ``j3`` (3 j, thresholded) > 0."""
    alpha = np.minimum(j3.astype(np.float32) / 255.0, 1.0)[..., None] * 0.8
    out = frame.astype(np.float32) * (1.0 - alpha) + _TINT * alpha
    return out.astype(np.uint8)


class TrackerRecorder:
    """An mp4 of annotated tracker frames.

    Args:
        path: the target ``.mp4``.
        fps: the camera's frame rate (the video plays in real time).
        width, height: the frame size.
    """

    def __init__(self, path: str | Path, fps: float, width: int, height: int) -> None:
        self.path = check_record_path(path)
        self.tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp.mp4")
        self.frames = 0
        self._out = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter.fourcc(*"mp4v"), float(fps),
                                    (int(width), int(height)))
        if not self._out.isOpened():
            raise VisionError(f"--record {self.path}: OpenCV could not open an mp4 writer")

    def add(self, frame: np.ndarray, j3: np.ndarray, m: Motion, direction: int | None,
            angle: float) -> None:
        """Write one frame: motion image, centroid, direction, pan angle."""
        img = motion_overlay(frame, j3)
        caption = f"pan {angle:+.1f} deg  motion {100 * m.fraction:.1f}%"
        if m.camera_moving:
            caption += "  camera moving"
        img = draw_tracking(img, m.x_bar if m.seen else None, m.y_bar if m.seen else None,
                            direction, caption=caption)
        self._out.write(img)
        self.frames += 1

    def close(self) -> None:
        """Finish the file and give it its name (kept even after a fault: frames so far)."""
        self._out.release()
        if self.frames:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)
