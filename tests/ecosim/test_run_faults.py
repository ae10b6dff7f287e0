"""`ecosim run` under faults: SIGTERM to the process group, SIGKILL, a full disk (issue 11).

Each test starts the real command in its own process group, waits for a few episode
files, and checks what a researcher finds afterwards: the exit status, the manifest (strict
JSON, counts equal to the files on disk) and that every file is readable.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import uuid
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from procs import (
    ROOT,
    children,
    ecosim,
    episode_files,
    reaped,
    running,
    wait_for,
    wait_gone,
    wait_group_gone,
)
from world_records import check_trajectory

from ecosim.scenario import load
from learning.records import run_state

STORM = str(ROOT / "scenarios" / "storm.yaml")


def _strict(text: str) -> dict:
    """Parse like a strict parser (JSON.parse): NaN or Infinity is an error."""
    def refuse(token: str):
        raise ValueError(f"not JSON: {token}")
    return json.loads(text, parse_constant=refuse)


def _start(out: Path, n: int = 3):
    proc = ecosim("run", STORM, "--duration", "100000", "--out", str(out), "--quiet")
    wait_for(lambda: len(episode_files(out)) >= n or proc.poll() is not None, 60,
             f"{n} episode files")
    assert proc.poll() is None, proc.communicate()
    return proc


def _check_files(run_dir: Path, man: dict) -> None:
    files = sorted((run_dir / "ethograms").glob("episode-*.parquet"))
    assert len(files) == man["counts"]["episodes"] >= 1
    for f in files:
        pq.read_table(f)  # every counted episode is a whole file
    assert not list(run_dir.rglob("*.tmp"))


@pytest.mark.slow
def test_sigterm_to_the_process_group_ends_like_a_sigterm_to_the_runner(tmp_path: Path) -> None:
    """`kill -TERM -PGID` (what `timeout` does): exit 130, interrupted, every file whole."""
    with reaped(_start(tmp_path)) as proc:
        writer = children(proc.pid)
        assert writer, "the writer process should run beside the simulation"
        os.killpg(proc.pid, signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        wait_gone(writer)
        wait_group_gone(proc.pid)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Exception ignored" not in err
    (run_dir,) = tmp_path.iterdir()
    man = _strict((run_dir / "manifest.json").read_text())
    assert (man["status"], man["reason"]) == ("interrupted", "stopped by SIGTERM")
    _check_files(run_dir, man)
    check_trajectory(run_dir, load(STORM), complete=False)  # every bot, every sample so far
    assert out.startswith("run interrupted: storm")


@pytest.mark.slow
def test_sigkill_of_the_runner_leaves_no_writer_and_a_truthful_manifest(tmp_path: Path) -> None:
    """After `kill -9` of `ecosim run` the writer finishes its files, closes the manifest, exits."""
    # 15 episodes are over 30 simulated s: the first trajectory chunk has gone to the writer
    with reaped(_start(tmp_path, 15)) as proc:
        writer = children(proc.pid)
        assert writer
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)
        wait_gone(writer)
        wait_group_gone(proc.pid)
    (run_dir,) = tmp_path.iterdir()
    man = _strict((run_dir / "manifest.json").read_text())
    assert man["status"] == "interrupted" and f"pid {proc.pid}" in man["reason"]
    _check_files(run_dir, man)
    assert check_trajectory(run_dir, load(STORM), complete=False) >= 30  # the first chunk


@pytest.mark.slow
def test_sigkill_of_the_whole_group_is_seen_as_a_dead_run(tmp_path: Path) -> None:
    """Writer and runner both killed: the manifest says running, its pid tells it is dead."""
    with reaped(_start(tmp_path)) as proc:
        writer = children(proc.pid)
        assert running(proc.pid)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)
        wait_gone(writer)
    (run_dir,) = tmp_path.iterdir()
    man = _strict((run_dir / "manifest.json").read_text())
    assert man["status"] == "running" and man["pid"] == proc.pid
    assert run_state(man) == "dead"
    assert run_state({**man, "pid": os.getpid()}) == "running"  # a live pid is believed
    from analysis import runs

    (row,) = runs(tmp_path).runs.to_dict("records")
    assert row["status"] == "dead"


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 2 MB tmpfs (root only; skipped with the reason elsewhere)."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    mnt = tmp_path / f"small-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {proc.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.mark.slow
def test_a_full_disk_fails_clearly_and_keeps_counts_equal_to_files(small_disk: Path) -> None:
    """`--out` on a 2 MB tmpfs: "no space left on device", failed, every file readable."""
    proc = ecosim("run", STORM, "--duration", "100000", "--out", str(small_disk), "--quiet")
    with reaped(proc):
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert "no space left on device" in err
    assert "Exception ignored" not in err and "Traceback" not in err
    (run_dir,) = small_disk.iterdir()
    man = _strict((run_dir / "manifest.json").read_text())
    assert man["status"] == "failed" and "no space left on device" in man["reason"]
    _check_files(run_dir, man)
    assert man["counts"]["episodes_simulated"] >= man["counts"]["episodes"]


@pytest.mark.slow
def test_manifest_is_strict_json_and_the_summary_averages_what_exists(tmp_path: Path) -> None:
    """Episodes without a decision are null in the manifest and left out of the mean."""
    from ecosim.cli.run import summary
    from ecosim.run import Run
    from ecosim.scenario import Scenario

    class World:
        rng_streams: dict = {}
        stats = {"swarms_formed": 1, "sim_rate": float("inf")}

        def run(self, *, until, on_episode, on_progress):
            from types import SimpleNamespace

            from learning.ethogram import Ethogram
            for i, mr in enumerate([0.5, float("nan"), 0.25, float("nan")]):
                on_progress(2.0 * i)
                rows = 0 if mr != mr else 2
                eth = Ethogram({"episode": np.full(rows, i), "t": np.zeros(rows),
                                "r": np.full(rows, mr), "d": np.ones(rows, np.int64)})
                on_episode(SimpleNamespace(index=i, start=2.0 * i, end=2.0 * i + 2,
                                           ethogram=eth, mean_reward=mr))

        def trajectory(self):
            import pyarrow as pa
            return pa.table({"t": [0.0]})

    sc = Scenario(name="unit", duration=8.0)
    result = Run(sc, out=tmp_path, simulation_factory=lambda s: World()).execute()
    man = _strict((result.run_dir / "manifest.json").read_text())
    assert man["mean_reward_per_episode"] == [0.5, None, 0.25, None]
    assert (man["mean_reward"], man["episodes_without_reward"]) == (0.375, 2)
    assert man["counts"]["sim_rate"] is None  # infinity is not JSON either
    assert "0.3750 per episode (2 episodes without a decision left out)" in summary(result, sc)


@pytest.mark.slow
def test_a_killed_writer_fails_the_run_with_counts_equal_to_files(tmp_path: Path) -> None:
    """SIGKILL of the writer process alone: failed, says so, counts only the files on disk."""
    with reaped(_start(tmp_path)) as proc:
        (writer,) = children(proc.pid)
        os.kill(writer, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
        wait_group_gone(proc.pid)
    assert proc.returncode == 1, err
    assert "writer process died" in err and "Traceback" not in err
    (run_dir,) = tmp_path.iterdir()
    man = _strict((run_dir / "manifest.json").read_text())
    assert man["status"] == "failed" and "writer process died" in man["reason"]
    _check_files(run_dir, man)
