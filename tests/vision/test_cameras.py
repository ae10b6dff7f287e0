"""Camera sources: real lossless video files through ``file:``, the synthetic rig, devices."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from vision.cameras import FileCamera, open_camera, parse_source
from vision.errors import CameraError
from vision.motion import MotionDetector, direction
from vision.rig import Rig, RigSpec
from vision.state import LEFT, RIGHT

W, H = 352, 288


def _disc_frame(x: float, y: float) -> np.ndarray:
    """A black-and-white disc centred at (x, y) on a uniform grey card (sub-pixel drawing)."""
    img = np.full((H, W, 3), 128, np.uint8)
    f = 16
    c = (int(round(x * f)), int(round(y * f)))
    cv2.circle(img, c, 20 * f, (0, 0, 0), -1, cv2.LINE_AA, 4)
    cv2.circle(img, c, 16 * f, (255, 255, 255), -1, cv2.LINE_AA, 4)
    cv2.circle(img, c, 7 * f, (0, 0, 0), -1, cv2.LINE_AA, 4)
    return img


def _write_video(path: Path, frames: list[np.ndarray], fps: float = 30.0) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, (W, H))
    assert writer.isOpened(), "this OpenCV build cannot write FFV1"
    for fr in frames:
        writer.write(fr)
    writer.release()


@pytest.fixture
def disc_video(tmp_path: Path):
    """A lossless (FFV1) video of a disc moving right then left, with its true positions."""
    xs = [100.0, 106.5, 113.25, 120.0, 112.0, 104.5]
    ys = [140.0, 140.5, 141.0, 141.5, 141.0, 140.5]
    frames = [_disc_frame(x, y) for x, y in zip(xs, ys)]
    path = tmp_path / "disc.mkv"
    _write_video(path, frames)
    return path, frames, xs, ys


def test_ffv1_file_reads_back_exactly(disc_video) -> None:
    """The file: camera returns the frames written, bit for bit (FFV1 is lossless)."""
    path, frames, _, _ = disc_video
    with open_camera(f"file:{path}") as cam:
        assert (cam.width, cam.height, cam.fps) == (W, H, 30.0)
        for fr in frames:
            assert np.array_equal(cam.read(0.0), fr)


def test_centroid_from_a_file_is_within_a_pixel_of_the_truth(disc_video) -> None:
    """The motion centroid of two frames is the midpoint of the disc's true centres (±1 px)."""
    path, frames, xs, ys = disc_video
    det = MotionDetector(W, H)
    with FileCamera(str(path)) as cam:
        prev = cam.read(0.0)
        for k in range(1, len(frames)):
            cur = cam.read(k / 30)
            m = det.measure(prev, cur)
            assert m.seen
            assert abs(m.x_bar - (xs[k - 1] + xs[k]) / 2) < 1.0
            assert abs(m.y_bar - (ys[k - 1] + ys[k]) / 2) < 1.0
            prev = cur


def test_direction_from_a_file_matches_the_truth(disc_video) -> None:
    """Three consecutive frames give Right while the disc moves right, Left after it turns."""
    path, frames, xs, _ = disc_video
    det = MotionDetector(W, H)
    with FileCamera(str(path)) as cam:
        fr = [cam.read(0.0) for _ in frames]
    cx = [det.measure(fr[k - 1], fr[k]).x_bar for k in range(1, len(fr))]
    got = [direction(cx[k - 1], cx[k]) for k in range(1, len(cx))]
    truth = [
        RIGHT if (xs[k] + xs[k + 1]) > (xs[k - 1] + xs[k]) else LEFT for k in range(1, len(xs) - 1)
    ]
    assert got == truth == [RIGHT, RIGHT, LEFT, LEFT]


def test_end_of_file_is_a_camera_that_stopped(disc_video) -> None:
    """Reading past the last frame raises CameraError saying how many frames came."""
    path, frames, _, _ = disc_video
    with FileCamera(str(path)) as cam:
        for _ in frames:
            cam.read(0.0)
        with pytest.raises(CameraError, match=r"stopped delivering frames after 6 frames"):
            cam.read(0.0)


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    """A file that does not exist cannot be opened."""
    with pytest.raises(CameraError, match=r"camera file:.*nothing\.mkv cannot be opened"):
        open_camera(f"file:{tmp_path / 'nothing.mkv'}")


def test_missing_device_is_a_clear_error() -> None:
    """A device number with no camera behind it cannot be opened."""
    with pytest.raises(CameraError, match=r"camera device:97 cannot be opened"):
        open_camera("device:97")


@pytest.mark.parametrize("bad", ["usb", "file:", "device:x", "device"])
def test_source_names_are_checked(bad: str) -> None:
    """Only synthetic, file:PATH and device:N are sources."""
    with pytest.raises(CameraError, match="camera must be 'synthetic', 'file:PATH' or 'device:N'"):
        parse_source(bad)


def test_synthetic_rig_is_reproducible() -> None:
    """Same seed, same frames; another seed, another backdrop."""
    a = Rig(RigSpec(), rng=np.random.default_rng(5)).render(0.4, 3.0)
    b = Rig(RigSpec(), rng=np.random.default_rng(5)).render(0.4, 3.0)
    c = Rig(RigSpec(), rng=np.random.default_rng(6)).render(0.4, 3.0)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_synthetic_camera_needs_a_seeded_generator() -> None:
    """No unseeded fallback: a synthetic camera without ``rng=`` is refused."""
    with pytest.raises(TypeError, match=r"needs rng="):
        open_camera("synthetic", rig=RigSpec(width=64, height=48))


def test_synthetic_rig_pan_looks_like_camera_motion() -> None:
    """Half a degree of pan changes most of the high-contrast backdrop: camera moving."""
    rig = Rig(RigSpec(noise_sigma=2.0), rng=np.random.default_rng(7))
    m = MotionDetector(W, H).measure(rig.render(0.0, 0.0), rig.render(0.0, 0.5))
    assert m.camera_moving


def test_synthetic_rig_target_motion_is_seen_near_the_disc() -> None:
    """With the camera still, the motion centroid lies near the true disc positions."""
    rig = Rig(RigSpec(noise_sigma=2.0), rng=np.random.default_rng(8))
    a = rig.render(0.30, 0.0)
    ta = rig.last_truth
    b = rig.render(0.30 + 1 / 30, 0.0)
    tb = rig.last_truth
    m = MotionDetector(W, H).measure(a, b)
    assert m.seen and not m.camera_moving
    assert abs(m.x_bar - (ta[0] + tb[0]) / 2) < 12.0  # the arm pulls it a little
    assert direction(m.x_bar, m.x_bar + 1) == RIGHT


def test_synthetic_target_moves_against_the_pan() -> None:
    """Panning right by 1 deg moves the target left by the pixels per degree."""
    rig = Rig(RigSpec(), rng=np.random.default_rng(9))
    x0, _ = rig.target_pixel(0.2, 0.0)
    x1, _ = rig.target_pixel(0.2, 1.0)
    assert x0 - x1 == pytest.approx(W / 48.0)


@pytest.mark.hardware
def test_real_webcam_delivers_frames_of_the_asked_size() -> None:
    """A real camera (ECOSIM_CAMERA, default device:0) gives 352x288 frames with motion stats."""
    with open_camera(os.environ.get("ECOSIM_CAMERA", "device:0")) as cam:
        a, b = cam.read(0.0), cam.read(0.1)
        assert a.shape == (H, W, 3)
        MotionDetector(W, H).measure(a, b)
