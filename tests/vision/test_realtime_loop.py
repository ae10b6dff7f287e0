"""The real-time loop's defences against a busy machine: scheduling, frames, the collector."""

from __future__ import annotations

import gc
import logging
from pathlib import Path

import numpy as np
import pytest

from vision.cameras import open_camera
from vision.config import parse_vision
from vision.rig import RigSpec
from vision.tracker import Tracker


def test_the_default_asks_for_real_time_scheduling() -> None:
    assert parse_vision({}).realtime_priority == 10
    assert parse_vision({"realtime_priority": 0}).realtime_priority == 0


def test_refused_priorities_fall_back_with_one_logged_line(
    tmp_path: Path, monkeypatch, caplog
) -> None:
    def refuse(*a):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr("os.sched_setscheduler", refuse)
    monkeypatch.setattr("os.setpriority", refuse)
    tr = Tracker({"method": "random"}, tmp_path)
    with caplog.at_level(logging.WARNING, logger="vision.tracker"):
        got = tr._scheduler()
    assert got.startswith("default (SCHED_FIFO 10 refused")
    assert len([r for r in caplog.records if r.name == "vision.tracker"]) == 1


def test_nice_is_the_second_choice(tmp_path: Path, monkeypatch) -> None:
    calls = []

    def refuse(*a):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr("os.sched_setscheduler", refuse)
    monkeypatch.setattr("os.setpriority", lambda *a: calls.append(a))
    assert Tracker({"method": "random"}, tmp_path)._scheduler().startswith("nice -10 (")
    assert calls and calls[0][2] == -10


def test_reused_frame_buffers_give_the_same_frames() -> None:
    spec = RigSpec(width=64, height=48, noise_sigma=2.0)

    def cam():
        return open_camera("synthetic", rig=spec, pan=lambda t: 3.0 * t,
                           rng=np.random.default_rng(4), fps=30.0)

    plain, reuse = cam(), cam()
    reuse.reuse_frames = True
    prev = plain_prev = None
    for k in range(10):
        a, b = plain.read(k / 30), reuse.read(k / 30)
        assert np.array_equal(a, b)
        if prev is not None:
            assert b is not prev  # the previous frame stays intact for the motion step
            assert np.array_equal(prev, plain_prev)
        prev, plain_prev = b, a


@pytest.mark.slow
def test_the_collector_is_back_on_after_a_real_time_run(tmp_path: Path) -> None:
    assert gc.isenabled()
    s = Tracker({"method": "random", "realtime_priority": 0}, tmp_path).run(1.0)
    assert s["status"] == "complete" and s["lateness"]["ticks"] == 29
    assert gc.isenabled() and gc.get_freeze_count() == 0
