"""``ecosim track`` end to end: the real command in a subprocess, synthetic camera, emulated
servo."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from learning.records import read_manifest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _track(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ecosim", "track", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_track_runs_the_metronome_scenario(tmp_path: Path) -> None:
    """A 3 s real-time run: exit 0, a summary with frames, motion, reward and time on target."""
    p = _track(
        "scenarios/metronome.yaml",
        "--duration",
        "3",
        "--method",
        "random",
        "--out",
        str(tmp_path),
        "--seed",
        "2",
        "--quiet",
    )
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "track complete: method random, seed 2" in out
    for key in ("frames", "motion frames", "mean reward", "time on target", "loop lateness"):
        assert key in out
    (run_dir,) = tmp_path.iterdir()
    m = read_manifest(run_dir)
    assert m["status"] == "complete" and m["counts"]["frames"] == 90 and m["seed"] == 2
    assert "name: metronome" in m["scenario_text"]
    assert any((run_dir / "ethograms").glob("episode-*.parquet"))


def test_track_reports_a_missing_port(tmp_path: Path) -> None:
    """--servo with a port that is not there: exit 1, the reason, a failed manifest."""
    p = _track(
        "scenarios/metronome.yaml",
        "--servo",
        "/dev/ttyNOPE3",
        "--duration",
        "1",
        "--out",
        str(tmp_path),
        "--quiet",
    )
    assert p.returncode == 1
    assert (
        "error: tracking failed: cannot open servo controller on serial port '/dev/ttyNOPE3'"
        in p.stderr
    )
    assert "Traceback" not in p.stderr
    (run_dir,) = tmp_path.iterdir()
    assert read_manifest(run_dir)["status"] == "failed"


def test_track_points_at_the_bad_line(tmp_path: Path) -> None:
    """A bad value in the YAML is reported as file:line:col with its key; nothing runs."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: m\nvision:\n  camera:\n    fps: -5\n")
    p = _track(str(bad), "--out", str(tmp_path / "runs"))
    assert p.returncode == 2
    assert f"{bad}:4:10" in p.stderr and "vision.camera.fps" in p.stderr
    assert not (tmp_path / "runs").exists()


def test_track_refuses_an_unknown_method(tmp_path: Path) -> None:
    """--method must be a name learning.make knows; the known ones are listed."""
    p = _track("scenarios/metronome.yaml", "--method", "nope", "--out", str(tmp_path))
    assert p.returncode == 2 and "unknown learning method 'nope'" in p.stderr


@pytest.mark.hardware
def test_track_with_a_real_camera_and_servo(tmp_path: Path) -> None:
    """ECOSIM_CAMERA (device:0) and ECOSIM_SERVO_PORT (/dev/ttyACM0): a 3 s run completes."""
    import os

    p = _track("scenarios/metronome.yaml", "--camera", os.environ.get("ECOSIM_CAMERA", "device:0"),
               "--servo", os.environ.get("ECOSIM_SERVO_PORT", "/dev/ttyACM0"),
               "--duration", "3", "--out", str(tmp_path), "--quiet")
    assert p.returncode == 0, p.stderr
    (run_dir,) = tmp_path.iterdir()
    assert read_manifest(run_dir)["status"] == "complete"
