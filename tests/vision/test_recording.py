"""``ecosim track --record``: the annotated camera frames as an mp4, read back with OpenCV."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from ecosim.scenario import load_model
from vision.config import TrackerScenario
from vision.errors import VisionError
from vision.motion import Motion
from vision.recording import TrackerRecorder, check_record_path, motion_overlay
from vision.tracker import run_tracker

ROOT = Path(__file__).resolve().parents[2]


def test_motion_overlay_tints_moving_pixels_only() -> None:
    """Pixels over the threshold turn red; the others keep the camera's colour."""
    frame = np.full((20, 30, 3), 100, np.uint8)
    j3 = np.zeros((20, 30), np.uint16)
    j3[5:10, 5:10] = 255
    out = motion_overlay(frame, j3)
    assert (out[0, 0] == 100).all()
    assert out[7, 7, 2] > 200 and out[7, 7, 0] < 50  # BGR: red


def test_recorder_writes_frames_read_back(tmp_path: Path) -> None:
    """Every frame added is in the file, at the camera's size, with the centroid drawn."""
    path = tmp_path / "t.mp4"
    rec = TrackerRecorder(path, 30.0, 352, 288)
    m = Motion(100, 0.01, 200.0, 144.0, False, True)
    for k in range(12):
        frame = np.full((288, 352, 3), 10 * k, np.uint8)
        rec.add(frame, np.zeros((288, 352), np.uint16), m, 1, 3.0 * k)
    rec.close()
    cap = cv2.VideoCapture(str(path))
    frames = []
    while (got := cap.read())[0]:
        frames.append(got[1])
    assert len(frames) == 12 and frames[0].shape == (288, 352, 3)
    assert frames[5][138, 200, 2] > 150 and frames[5][138, 200, 1] < 100  # red cross arm


def test_record_path_errors(tmp_path: Path) -> None:
    """A wrong suffix or a missing folder is one clear VisionError."""
    with pytest.raises(VisionError, match=r"must end in \.mp4"):
        check_record_path(tmp_path / "x.avi")
    with pytest.raises(VisionError, match="no folder"):
        check_record_path(tmp_path / "nope" / "x.mp4")


def test_tracker_run_records_its_frames(tmp_path: Path) -> None:
    """A 2 s faster-than-real-time metronome run records one frame per measured frame."""
    sc = load_model(ROOT / "scenarios" / "metronome.yaml", TrackerScenario)
    out = tmp_path / "track.mp4"
    s = run_tracker(sc.vision.model_dump(), tmp_path / "run", duration=2.0, seed=1, record=out)
    assert s["status"] == "complete", s["reason"]
    cap = cv2.VideoCapture(str(out))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    cap.release()
    assert n == s["frames"] - 1 == s["record"]["frames"]
    assert (w, h) == (sc.vision.camera.width, sc.vision.camera.height)


@pytest.mark.slow
def test_track_cli_record(tmp_path: Path) -> None:
    """`ecosim track --record` names the video in its summary; a bad path is one line, no run."""
    out = tmp_path / "t.mp4"
    p = subprocess.run([sys.executable, "-m", "ecosim", "track", "scenarios/metronome.yaml",
                        "--duration", "2", "--faster-than-real-time", "--out", str(tmp_path / "r"),
                        "--record", str(out), "--quiet"], cwd=ROOT, capture_output=True,
                       text=True, timeout=120, check=False)
    assert p.returncode == 0, p.stderr
    assert "video" in p.stdout and str(out) in p.stdout and out.stat().st_size > 0
    p = subprocess.run([sys.executable, "-m", "ecosim", "track", "scenarios/metronome.yaml",
                        "--record", str(tmp_path / "no" / "t.mp4"), "--out",
                        str(tmp_path / "r2")], cwd=ROOT, capture_output=True, text=True,
                       timeout=120, check=False)
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0 and "no folder" in p.stderr
    assert not (tmp_path / "r2").exists()
