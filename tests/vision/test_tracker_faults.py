"""The tracker stops with its parent (issue 11, classes 3 and 10).

A real `ecosim track` (or `ecosim run` with a ``vision:`` section) in its own process
group drives a servo controller emulated in *this* process on a real pty, so the test
sees the last command the controller received after the tracker was stopped.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest
from procs import ROOT, children, ecosim, reaped, wait_for, wait_gone, wait_group_gone

from vision.emulator import EmulatedController
from vision.servo import MaestroServo, ServoError, ServoSpec

NEUTRAL = ServoSpec().neutral_us


def _manifest(root: Path) -> dict | None:
    found = sorted(root.rglob("tracker*/manifest.json")) or sorted(
        p for p in root.rglob("manifest.json") if "ethograms" not in p.parts)
    if not found:
        return None
    try:
        return json.loads(found[-1].read_text())
    except ValueError:
        return None


def _moved(em: EmulatedController) -> bool:
    return any(us != NEUTRAL for _, _, us in em.commands)


def _start_track(em: EmulatedController, out: Path):
    proc = ecosim("track", str(ROOT / "scenarios" / "metronome.yaml"), "--servo", em.port,
                  "--duration", "600", "--method", "random", "--out", str(out), "--quiet")
    wait_for(lambda: _moved(em) or proc.poll() is not None, 60, "the tracker to move the servo")
    assert proc.poll() is None, proc.communicate()
    return proc


def _after_stop(em: EmulatedController, out: Path, pids: list[int]) -> dict:
    wait_gone(pids, 15)
    wait_group_gone(pids[0], 15)  # nothing of the group is left (tracker, resource tracker)
    man = _manifest(out)
    assert man is not None
    assert man["status"] == "interrupted", man.get("reason")
    assert em.commands[-1][2] == NEUTRAL  # the last thing the servo was told: neutral
    return man


@pytest.mark.slow
@pytest.mark.parametrize("how", ["group-sigterm", "front-end-sigterm", "front-end-sigkill"])
def test_ecosim_track_stops_with_its_front_end(how: str, tmp_path: Path) -> None:
    """SIGTERM to the group or the front end, or SIGKILL of the front end: neutral, interrupted."""
    with EmulatedController() as em, reaped(_start_track(em, tmp_path)) as proc:
        pids = [proc.pid, *children(proc.pid)]
        assert len(pids) >= 2, "the tracker runs in its own process"
        if how == "group-sigterm":
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            os.kill(proc.pid, signal.SIGTERM if how == "front-end-sigterm" else signal.SIGKILL)
        proc.wait(timeout=20)
        if how != "front-end-sigkill":
            assert proc.returncode == 130, proc.communicate()
            out, err = proc.communicate()
            assert "track interrupted" in out and "Traceback" not in err
        _after_stop(em, tmp_path, pids)


@pytest.mark.slow
def test_a_tracker_started_by_ecosim_run_dies_with_the_run(tmp_path: Path) -> None:
    """SIGKILL of `ecosim run`: its tracker stops (neutral, interrupted), no process is left."""
    text = (ROOT / "scenarios" / "metronome.yaml").read_text()
    with EmulatedController() as em:
        sc = tmp_path / "both.yaml"
        sc.write_text(text.replace("port: emulated", f"port: {em.port}")
                      + "duration: 100000\n")
        out = tmp_path / "out"
        proc = ecosim("run", str(sc), "--out", str(out), "--quiet")
        with reaped(proc):
            wait_for(lambda: _moved(em) or proc.poll() is not None, 60, "the tracker to move")
            assert proc.poll() is None, proc.communicate()
            pids = [proc.pid, *children(proc.pid)]
            assert len(pids) >= 3, "runner, writer and tracker"
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
            _after_stop(em, out, pids)
        (run_dir,) = out.iterdir()
        assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"


def test_a_frozen_controller_is_reported() -> None:
    """A Maestro that stops answering Get Position raises ServoError on the next move."""
    with EmulatedController() as em, MaestroServo(em.port, heartbeat_s=0.0, timeout=0.2) as servo:
        servo.set_angle(5.0)  # answers: fine
        em.freeze()
        with pytest.raises(ServoError, match="stopped answering"):
            servo.set_angle(6.0)


@pytest.mark.slow
def test_ecosim_track_on_a_frozen_controller_fails(tmp_path: Path) -> None:
    """A servo port that takes bytes but never answers: `failed`, the reason, no `complete`."""
    with EmulatedController() as em:
        em.freeze()
        proc = ecosim("track", str(ROOT / "scenarios" / "metronome.yaml"), "--servo", em.port,
                      "--duration", "3", "--out", str(tmp_path), "--quiet")
        with reaped(proc):
            out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "stopped answering" in err and "Traceback" not in err
    man = _manifest(tmp_path)
    assert man["status"] == "failed" and "stopped answering" in man["reason"]


@pytest.mark.slow
@pytest.mark.parametrize("key, value, message", [
    ("duration", ".inf", "t.yaml:3:13: vision.duration: expected a finite number (got inf)"),
    ("camera: {width: 100000}", None,
     "t.yaml:3:19: vision.camera.width: expected a number <= 4096"),
    ("actions_deg", "[.nan, 1]", "t.yaml:3:17: vision.actions_deg[0]: expected a finite number"),
    ("rig: {arm_deg: 1e300}", None, "t.yaml:3:18: vision.rig.arm_deg: expected a number <= 170"),
    ("episode: {step_s: 1e-300}", None, "vision.episode.step_s: expected a number >= 0.01"),
])
def test_bad_tracker_values_are_refused_before_anything_runs(
        key: str, value: str | None, message: str, tmp_path: Path) -> None:
    """Every bad value: exit 2, the key named, no run directory, no traceback."""
    line = f"  {key}: {value}" if value is not None else f"  {key}"
    sc = tmp_path / "t.yaml"
    sc.write_text(f"name: t\nvision:\n{line}\n")
    proc = ecosim("track", str(sc), "--out", str(tmp_path / "out"), "--quiet")
    with reaped(proc):
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
