"""`ecosim run` end to end with the real world: every shipped scenario, determinism, Ctrl-C."""

from __future__ import annotations

import json
import os
import pty
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest
from procs import read_pty, signal_when
from world_records import check_trajectory

import learning
from ecosim.cli.run import prepare
from ecosim.run import Run
from ecosim.scenario import load, override

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))


def _only_run_dir(out: Path) -> Path:
    (run_dir,) = list(out.iterdir())
    return run_dir


def _ethograms(run_dir: Path) -> pd.DataFrame:
    files = sorted((run_dir / "ethograms").glob("*.parquet"))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_scenario_runs(path: Path, tmp_path: Path) -> None:
    """`ecosim run SCENARIO --duration 4` completes and leaves readable files."""
    proc = subprocess.run(
        [sys.executable, "-m", "ecosim", "run", str(path), "--duration", "4",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    run_dir = _only_run_dir(tmp_path)
    man = json.loads((run_dir / "manifest.json").read_text())
    assert man["status"] == "complete" and man["counts"]["episodes"] >= 1
    assert "files" in proc.stdout and str(run_dir) in proc.stdout
    assert "simulating" not in proc.stderr  # no progress bar when stderr is not a terminal
    rows = ds.dataset(run_dir / "ethograms", format="parquet").to_table().num_rows
    assert rows == man["counts"]["rows"]
    check_trajectory(run_dir, override(load(path), duration=4.0))  # every bot, every sample
    if load(path).vision is not None:  # the tracker ran beside the world, in its own folder
        assert man["companions"] == {"tracker": "complete"}
        tracker = json.loads((run_dir / "tracker" / "manifest.json").read_text())
        assert tracker["status"] == "complete"


def _run_storm(tmp_path: Path, seed: int, name: str) -> pd.DataFrame:
    sc = override(load(ROOT / "scenarios" / "storm.yaml"), seed=seed, duration=12.0)
    result = Run(sc, out=tmp_path / name).execute()
    assert result.status == "complete", result.reason
    return _ethograms(result.run_dir).drop(columns="run")  # `run` names the run directory


def test_same_seed_same_ethograms_different_seed_differs(tmp_path: Path) -> None:
    """storm.yaml twice with one seed gives identical ethograms; another seed does not."""
    a = _run_storm(tmp_path, 3, "a")
    b = _run_storm(tmp_path, 3, "b")
    c = _run_storm(tmp_path, 4, "c")
    assert len(a) > 0
    pd.testing.assert_frame_equal(a, b)
    assert not (a.shape == c.shape and a.equals(c))


@pytest.mark.parametrize("method", learning.method_names())
def test_any_method_learning_knows_runs(method: str, tmp_path: Path) -> None:
    """`--method NAME` works for every name learning.make knows, with the real world."""
    sc, _ = prepare(ROOT / "scenarios" / "calm.yaml", duration=4.0, method=method)
    result = Run(sc, out=tmp_path).execute()
    assert result.status == "complete", result.reason
    (first, *_) = sorted((result.run_dir / "ethograms").glob("*.parquet"))
    assert json.loads(pq.read_schema(first).metadata[b"method"]) == method


@pytest.mark.slow
def test_sigint_leaves_readable_files_and_an_interrupted_manifest(tmp_path: Path) -> None:
    """A real SIGINT to a real `ecosim run` stops it cleanly (exit 130, 'interrupted')."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "ecosim", "run", str(ROOT / "scenarios" / "storm.yaml"),
         "--duration", "36000", "--out", str(tmp_path), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def two_episodes() -> bool:
        runs = list(tmp_path.iterdir())
        return bool(runs) and len(list((runs[0] / "ethograms").glob("*.parquet"))) >= 2

    out, err = signal_when(proc, signal.SIGINT, two_episodes, 120, "two ethogram files",
                           every=0.05)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    run_dir = _only_run_dir(tmp_path)
    man = json.loads((run_dir / "manifest.json").read_text())
    assert man["status"] == "interrupted" and man["reason"] == "stopped by SIGINT"
    files = sorted((run_dir / "ethograms").iterdir())
    assert [f.name for f in files] == [f"episode-{i:06d}.parquet" for i in range(len(files))]
    assert sum(pq.read_table(f).num_rows for f in files) == man["counts"]["rows"]
    check_trajectory(run_dir, load(ROOT / "scenarios" / "storm.yaml"), complete=False)
    events = pq.read_table(run_dir / "events.parquet").to_pandas()
    assert (events["kind"] == "episode_end").sum() >= len(files)
    assert (run_dir / "summary.png").stat().st_size > 0  # drawn from what was written
    assert not list(run_dir.rglob("*.tmp"))
    assert out.startswith("run interrupted: storm")


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [False, True], ids=["tty", "tty-quiet"])
def test_progress_bar_only_on_a_terminal(quiet: bool, tmp_path: Path) -> None:
    """On a real pseudo-terminal stderr shows a progress bar, unless --quiet."""
    leader, follower = pty.openpty()
    args = [sys.executable, "-m", "ecosim", "run", str(ROOT / "scenarios" / "calm.yaml"),
            "--duration", "10", "--out", str(tmp_path)] + (["--quiet"] if quiet else [])
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=follower,
                            env={**os.environ, "COLUMNS": "100", "TERM": "xterm"})
    os.close(follower)
    try:
        shown = read_pty(leader, proc, timeout=120)
        proc.wait(timeout=60)
    finally:
        os.close(leader)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert (b"simulating" in shown) is not quiet
    assert b"run complete: calm" in proc.stdout.read()
