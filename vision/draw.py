"""The tracker's view drawn on a camera frame: the motion centroid (Eq. 20), the
direction of motion (§9), the image centre the tracker steers it to, and a caption.

One function for every picture of the tracker: the Gymnasium env's ``rgb_array``
render (:mod:`vision.env`) and recorded tracker videos use it alike.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from vision.state import LEFT, RIGHT

__all__ = ["draw_tracking"]

_CENTRE = (0, 200, 255)  # BGR: amber line at x = W/2
_CENTROID = (0, 0, 255)  # red cross at the centroid
_ARROW = (0, 255, 0)  # green arrow: the direction of motion
_TEXT = (255, 255, 255)


def draw_tracking(
    frame: np.ndarray,
    x_bar: float | None,
    y_bar: float | None = None,
    direction: int | None = None,
    *,
    caption: str | None = None,
) -> np.ndarray:
    """A copy of BGR ``frame`` (H x W x 3 uint8) with the tracker's view drawn on it.

    Args:
        frame: the camera frame (BGR, as cameras give it; it is not modified).
        x_bar, y_bar: the centroid (Eq. 20) in pixels; ``None`` or NaN when no motion
            was seen (only the centre line is drawn). ``y_bar`` defaults to mid-height.
        direction: :data:`~vision.state.RIGHT` or :data:`~vision.state.LEFT` (§9), or None.
        caption: text for the top-left corner (e.g. state, reward, pan angle).

    Returns:
        The annotated BGR frame, same shape and dtype.
    """
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"frame must be H x W x 3 uint8 (got {frame.shape} {frame.dtype})")
    out = np.ascontiguousarray(frame).copy()
    h, w = out.shape[:2]
    s = max(1, round(min(h, w) / 144))  # line width that scales with the frame
    cv2.line(out, (w // 2, 0), (w // 2, h - 1), _CENTRE, s)
    if x_bar is not None and not math.isnan(x_bar):
        y = h / 2 if y_bar is None or math.isnan(y_bar) else y_bar
        cx, cy = round(min(max(x_bar, 0), w - 1)), round(min(max(y, 0), h - 1))
        arm = 6 * s
        cv2.line(out, (cx - arm, cy), (cx + arm, cy), _CENTROID, s)
        cv2.line(out, (cx, cy - arm), (cx, cy + arm), _CENTROID, s)
        cv2.circle(out, (cx, cy), arm, _CENTROID, s)
        if direction in (RIGHT, LEFT):
            tip = (round(min(max(cx + direction * 24 * s, 0), w - 1)), cy)
            cv2.arrowedLine(out, (cx, cy), tip, _ARROW, s, tipLength=0.35)
    if caption:
        cv2.putText(out, caption, (4 * s, 12 * s), cv2.FONT_HERSHEY_SIMPLEX, 0.35 * s, _TEXT, s,
                    cv2.LINE_AA)
    return out
