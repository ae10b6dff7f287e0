"""Camera sources behind one interface: ``device:N``, ``file:PATH`` and ``synthetic``.

Every camera gives BGR uint8 frames of a fixed size with :meth:`Camera.read`, at the time
the tracker asks (its frame clock).  A device is read by a background thread that keeps
the newest frame, so the real-time loop never blocks on the driver; a camera that
delivers no new frame for ``stall_timeout`` seconds (or a file that runs out) raises
:class:`~vision.errors.CameraError`.
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable

import cv2
import numpy as np

from vision.errors import CameraError
from vision.rig import Rig, RigSpec

__all__ = ["Camera", "DeviceCamera", "FileCamera", "SyntheticCamera", "open_camera", "parse_source"]


class Camera(ABC):
    """A source of frames.

    Attributes:
        width: frame width in pixels.
        height: frame height in pixels.
        fps: the rate the tracker takes frames at (frames per second).
        name: the source as the user wrote it.
    """

    width: int
    height: int
    fps: float
    name: str

    @abstractmethod
    def read(self, t: float) -> np.ndarray:
        """The frame for tracker time ``t`` (seconds); raises CameraError when none comes."""

    def truth(self) -> tuple[float, float] | None:
        """The true target position in the last frame, when the source knows it."""
        return None

    def close(self) -> None:  # noqa: B027 - a no-op default: sources with nothing to release
        """Release the source."""

    def __enter__(self) -> Camera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SyntheticCamera(Camera):
    """The synthetic rig (:mod:`vision.rig`), panned by ``pan(t)`` degrees.

    Args:
        spec: rig geometry and camera resolution.
        pan: the servo's physical angle at time ``t`` (°).
        rng: the rig's generator.
        fps: frame rate.
        fail_after: stop delivering frames after this many (a fault to test recovery).
    """

    def __init__(
        self,
        spec: RigSpec,
        pan: Callable[[float], float],
        *,
        rng: np.random.Generator,
        fps: float = 30.0,
        fail_after: int | None = None,
    ) -> None:
        self.rig = Rig(spec, rng=rng)
        self.pan = pan
        self.width, self.height, self.fps = spec.width, spec.height, float(fps)
        self.name = "synthetic"
        self.frames = 0
        self.fail_after = fail_after
        self.reuse_frames = False
        self._ring = [np.empty((spec.height, spec.width, 3), np.uint8) for _ in range(3)]

    def read(self, t: float) -> np.ndarray:
        if self.fail_after is not None and self.frames >= self.fail_after:
            raise CameraError(
                f"camera synthetic stopped delivering frames after {self.frames} frames"
            )
        self.frames += 1
        # reuse_frames: three preallocated frames in turn (for a loop that keeps at most
        # the previous frame, as the real-time tracker does: no allocation per tick)
        buf = self._ring[self.frames % 3] if self.reuse_frames else None
        return self.rig.render(t, self.pan(t), out=buf)

    def truth(self) -> tuple[float, float]:
        return self.rig.last_truth


class FileCamera(Camera):
    """Frames of a video file, one per tick; the end of the file is a stall.

    Args:
        path: the video file.
        fps: frame rate to take frames at (the file's own rate when None).
    """

    def __init__(self, path: str, *, fps: float | None = None) -> None:
        self.name = f"file:{path}"
        self._cap = cv2.VideoCapture(path)
        if not self._cap.isOpened():
            raise CameraError(
                f"camera {self.name} cannot be opened (missing file or unknown format)"
            )
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        file_fps = self._cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps or (file_fps if file_fps and file_fps > 0 else 30.0))
        self.frames = 0

    def read(self, t: float) -> np.ndarray:
        ok, frame = self._cap.read()
        if not ok or frame is None:
            raise CameraError(
                f"camera {self.name} stopped delivering frames after {self.frames} frames"
                " (end of file)"
            )
        self.frames += 1
        return frame

    def close(self) -> None:
        self._cap.release()


class DeviceCamera(Camera):
    """A real camera through OpenCV, read by a thread; the resolution is asked for and checked.

    Args:
        index: the device number (``/dev/videoN``).
        width: the width to ask for.
        height: the height to ask for.
        fps: the rate to ask for and to take frames at.
        stall_timeout: seconds without a new frame before the camera counts as stopped.
    """

    def __init__(
        self,
        index: int,
        *,
        width: int = 352,
        height: int = 288,
        fps: float = 30.0,
        stall_timeout: float = 2.0,
    ) -> None:
        self.name = f"device:{index}"
        self._cap = cv2.VideoCapture(index)
        if not self._cap.isOpened():
            raise CameraError(
                f"camera {self.name} cannot be opened (no such device, or it is busy)"
            )
        self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._cap.set(cv2.CAP_PROP_FPS, fps)
        ok, frame = self._cap.read()
        if not ok or frame is None:
            self._cap.release()
            raise CameraError(f"camera {self.name} opened but delivers no frames")
        got = (frame.shape[1], frame.shape[0])
        if got != (width, height):
            self._cap.release()
            raise CameraError(
                f"camera {self.name} was asked for {width}x{height} but gives {got[0]}x{got[1]}; "
                f"set camera.width/height to a resolution it supports"
            )
        self.width, self.height, self.fps = width, height, float(fps)
        self.stall_timeout = stall_timeout
        self._frame = frame
        self._stamp = time.monotonic()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._grab, name=f"camera-{index}", daemon=True)
        self._thread.start()

    def _grab(self) -> None:
        while not self._stop.is_set():
            ok, frame = self._cap.read()
            if not ok or frame is None:
                time.sleep(0.01)
                continue
            with self._lock:
                self._frame, self._stamp = frame, time.monotonic()

    def read(self, t: float) -> np.ndarray:
        with self._lock:
            frame, stamp = self._frame, self._stamp
        age = time.monotonic() - stamp
        if age > self.stall_timeout:
            raise CameraError(
                f"camera {self.name} stopped delivering frames (none for {age:.1f} s)"
            )
        return frame

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._cap.release()


def parse_source(source: str) -> tuple[str, str | int | None]:
    """Split ``synthetic``, ``file:PATH`` or ``device:N`` into (kind, argument)."""
    if source == "synthetic":
        return "synthetic", None
    kind, sep, arg = source.partition(":")
    if sep and kind == "file" and arg:
        return "file", arg
    if sep and kind == "device":
        try:
            return "device", int(arg)
        except ValueError:
            pass
    raise CameraError(f"camera must be 'synthetic', 'file:PATH' or 'device:N' (got {source!r})")


def open_camera(
    source: str,
    *,
    rig: RigSpec | None = None,
    pan: Callable[[float], float] | None = None,
    rng: np.random.Generator | None = None,
    fps: float = 30.0,
    stall_timeout: float = 2.0,
    fail_after: int | None = None,
) -> Camera:
    """Open the camera named by ``source`` (see :func:`parse_source`)."""
    kind, arg = parse_source(source)
    if kind == "synthetic":
        if rng is None:  # an unseeded rig would make frames no seed can reproduce
            raise TypeError("open_camera('synthetic') needs rng=, the rig's seeded generator")
        return SyntheticCamera(
            rig or RigSpec(),
            pan or (lambda t: 0.0),
            rng=rng,
            fps=fps,
            fail_after=fail_after,
        )
    if kind == "file":
        return FileCamera(str(arg))
    if not isinstance(arg, int):  # parse_source gives a device's index as an int
        raise TypeError(f"camera source {source!r}: no device index")
    spec = rig or RigSpec()
    return DeviceCamera(
        int(arg), width=spec.width, height=spec.height, fps=fps, stall_timeout=stall_timeout
    )
