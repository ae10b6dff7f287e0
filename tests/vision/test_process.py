"""The tracker in its own OS process, in real time (simpy.rt), as ``ecosim run`` starts it."""

from __future__ import annotations

import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from learning.records import read_manifest
from vision import ConfigError, VisionConfig, spawn_tracker

pytestmark = pytest.mark.slow


def test_spawned_tracker_runs_in_real_time_and_reports_lateness(tmp_path: Path) -> None:
    """A 2.5 s real-time run completes; the manifest has the loop's lateness and deadlines."""
    h = spawn_tracker({"method": "random", "realtime_priority": 10}, tmp_path, duration=2.5, seed=3)
    assert h.pid is not None
    assert h.wait(timeout=60) == "complete"
    m = read_manifest(tmp_path)
    lat = m["lateness"]
    assert m["mode"] == "real-time" and lat["ticks"] == 74
    assert set(lat) >= {"mean_ms", "p99_ms", "max_ms", "missed_deadlines", "loadavg_start"}
    assert 0 <= lat["mean_ms"] <= lat["p99_ms"] <= lat["max_ms"]
    assert m["scheduler"].startswith(
        ("SCHED_FIFO 10", "nice -10 (SCHED_FIFO 10 refused", "default (SCHED_FIFO 10 refused")
    )
    files = sorted((tmp_path / "ethograms").glob("*.parquet"))
    assert len(files) == m["counts"]["episodes"] >= 1
    # every decision is a step of |A| rows (the default pan steps) but the last of each
    # episode, left without its reward when the episode ends (no loss penalty by default)
    counts = m["counts"]
    assert sum(pq.read_table(f).num_rows for f in files) == len(VisionConfig().actions_deg) * (
        counts["decisions"] - counts["episodes"])


def test_stop_interrupts_the_tracker_cleanly(tmp_path: Path) -> None:
    """stop() ends a running tracker: manifest interrupted, no traceback, episodes kept."""
    h = spawn_tracker({"method": "random"}, tmp_path, duration=60, seed=1)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if (tmp_path / "ethograms").is_dir() and any((tmp_path / "ethograms").iterdir()):
            break
        time.sleep(0.2)
    assert h.wait(timeout=0) == "running"
    assert h.stop() == "interrupted"
    assert read_manifest(tmp_path)["counts"]["episodes"] >= 1


def test_a_bad_section_is_refused_before_a_process_starts(tmp_path: Path) -> None:
    """spawn_tracker validates in the caller, naming the key."""
    with pytest.raises(ConfigError, match=r"vision\.camera\.fps"):
        spawn_tracker({"camera": {"fps": -3}}, tmp_path, duration=1, seed=1)


def test_a_directory_of_another_run_gets_a_tracker_subfolder(tmp_path: Path) -> None:
    """Given a run directory that has a manifest, the tracker writes run_dir/tracker."""
    (tmp_path / "manifest.json").write_text('{"status": "running"}')
    h = spawn_tracker({"method": "random"}, tmp_path, duration=0.5, seed=1)
    assert h.run_dir == tmp_path / "tracker"
    assert h.wait(timeout=60) == "complete"
    assert read_manifest(tmp_path)["status"] == "running"  # the other run's, untouched
    assert read_manifest(tmp_path / "tracker")["testbed"] == "vision"


_SIGNAL_WHILE_LOCKED = """
import multiprocessing as mp, os, signal, time
from vision.process import _stop_on_signals
event = mp.get_context("spawn").Event()
stop = _stop_on_signals(event)
with event._cond:  # the lock that event.is_set() holds for a moment, 30 times a second
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(0.05)  # the handler runs here, in this thread, with the lock held
print(stop.is_set(), event.is_set())
"""


def test_a_signal_while_the_loop_asks_the_stop_event_stops_the_tracker() -> None:
    """SIGTERM landing while the loop holds the stop event's lock (inside ``is_set``) stops
    the tracker; a handler that took the lock again waited for itself forever."""
    import subprocess
    import sys

    try:
        done = subprocess.run([sys.executable, "-c", _SIGNAL_WHILE_LOCKED], capture_output=True,
                              text=True, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("the signal handler deadlocked on the stop event's lock")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "False"]  # stopped here; the parent's event untouched
