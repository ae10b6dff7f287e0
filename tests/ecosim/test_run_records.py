"""The runner's records: run directory, manifest, ethogram files, stop and failure paths.

These tests drive :class:`ecosim.run.Run` with ``_ScriptedWorld``, a TEST DOUBLE of
``ecosim.world.Simulation`` that replays a fixed script of episodes through the same
callbacks, so the runner's own behaviour (files, manifest, signals) is checked in
isolation.  The end-to-end tests with the real world are in ``test_cli_run.py``.
"""

from __future__ import annotations

import json
import os
import signal
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from ecosim.run import Run, make_run_dir
from ecosim.scenario import Scenario
from learning.ethogram import Ethogram


@dataclass
class _Record:
    index: int
    start: float
    end: float
    ethogram: Ethogram
    mean_reward: float


def _ethogram(episode: int, rows: int) -> Ethogram:
    rng = np.random.default_rng(episode)
    return Ethogram({
        "episode": np.full(rows, episode, dtype=np.int64),
        "t": np.linspace(0, 1, rows),
        "agent": np.zeros(rows, dtype=np.int64),
        "s": rng.integers(1, 19, rows),
        "a": rng.integers(1, 10, rows),
        "r": rng.random(rows),
        "d": (np.arange(rows) % 2).astype(np.int64),
        "swarm": np.zeros(rows, dtype=np.int64),
        "leader": np.ones(rows, dtype=np.int64),
        "size": np.full(rows, 3, dtype=np.int64),
        "charge": np.full(rows, 0.7),
    })


class _ScriptedWorld:
    """Test double of ecosim.world.Simulation: replays episodes of 2 s with given rows."""

    def __init__(self, scenario: Scenario, rows=(4, 5, 6, 7), *, signal_at=None, fail_at=None):
        self.scenario = scenario
        self.rows = rows
        self.signal_at = signal_at
        self.fail_at = fail_at
        self.rng_streams = {"weather": [0], "bots": [1]}
        self.stats = {"swarms_formed": 2, "bots_lost": {"lightning": 1}, "towers_inspected": 3}

    def run(self, *, until, on_episode, on_progress):
        for i, n in enumerate(self.rows):
            for k in range(4):
                t = 2.0 * i + 0.5 * k
                if self.signal_at is not None and t >= self.signal_at:
                    os.kill(os.getpid(), signal.SIGINT)
                    self.signal_at = None
                if self.fail_at is not None and t >= self.fail_at:
                    raise RuntimeError("bot 7 fell through the floor")
                on_progress(t)
            on_episode(_Record(i, 2.0 * i, 2.0 * i + 2.0, _ethogram(i, n), 0.1 * i))

    def trajectory(self) -> pa.Table:
        return pa.table({"t": [0.0, 1.0], "id": [0, 0], "x": [1.0, 2.0], "y": [3.0, 4.0]})


def _run(tmp_path: Path, **world_kw) -> Run:
    sc = Scenario(name="unit", seed=5, duration=8.0)
    return Run(sc, scenario_text="name: unit\n", out=tmp_path,
               simulation_factory=lambda s: _ScriptedWorld(s, **world_kw))


def test_complete_run_writes_every_episode_and_a_complete_manifest(tmp_path: Path) -> None:
    """Four episodes give four Parquet files and a manifest with status complete."""
    result = _run(tmp_path).execute()
    files = sorted((result.run_dir / "ethograms").glob("*.parquet"))
    man = json.loads((result.run_dir / "manifest.json").read_text())
    assert [f.name for f in files] == [f"episode-00000{i}.parquet" for i in range(4)]
    assert (man["status"], man["counts"]["episodes"], man["counts"]["rows"]) == ("complete", 4, 22)
    assert man["rng_streams"] == {"weather": [0], "bots": [1]}
    assert man["scenario_text"] == "name: unit\n" and man["scenario_resolved"]["seed"] == 5


def test_file_metadata_names_scenario_seed_method_params(tmp_path: Path) -> None:
    """Each ethogram carries scenario, seed, method, params and episode in its metadata."""
    result = _run(tmp_path).execute()
    md = pq.read_schema(result.run_dir / "ethograms" / "episode-000002.parquet").metadata
    got = {k: json.loads(md[k.encode()])
           for k in ("scenario", "seed", "method", "params", "episode")}
    assert got == {"scenario": "unit", "seed": 5, "method": "irc", "params": {}, "episode": 2}


def test_files_read_back_as_plain_tables(tmp_path: Path) -> None:
    """The run's ethograms read as one table with pandas, pyarrow.dataset, DuckDB and polars."""
    duckdb = pytest.importorskip("duckdb")
    polars = pytest.importorskip("polars")
    d = _run(tmp_path).execute().run_dir / "ethograms"
    frames = [pd.read_parquet(f) for f in sorted(d.glob("*.parquet"))]
    assert sum(map(len, frames)) == 22
    assert ds.dataset(d, format="parquet").to_table().num_rows == 22
    query = f"select count(*) from read_parquet('{d}/*.parquet')"
    assert duckdb.sql(query).fetchall() == [(22,)]
    assert polars.read_parquet(f"{d}/*.parquet").height == 22


def test_empty_first_episodes_are_written_with_the_later_schema(tmp_path: Path) -> None:
    """Episodes without any decision become zero-row files with the run's columns."""
    result = _run(tmp_path, rows=(0, 0, 5)).execute()
    d = result.run_dir / "ethograms"
    first = pq.read_table(d / "episode-000000.parquet")
    assert first.num_rows == 0 and "charge" in first.column_names
    assert ds.dataset(d, format="parquet").to_table().num_rows == 5


def test_sigint_stops_cleanly_and_drops_the_episode_in_progress(tmp_path: Path) -> None:
    """A SIGINT mid-episode leaves the finished episodes, readable, and 'interrupted'."""
    result = _run(tmp_path, signal_at=4.5).execute()
    man = json.loads((result.run_dir / "manifest.json").read_text())
    files = sorted((result.run_dir / "ethograms").glob("*"))
    assert (result.status, man["status"], man["reason"]) == (
        "interrupted", "interrupted", "stopped by SIGINT")
    assert [f.name for f in files] == ["episode-000000.parquet", "episode-000001.parquet"]
    assert pq.read_table(result.run_dir / "trajectories.parquet").num_rows == 2
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_exception_marks_the_manifest_failed_and_keeps_finished_episodes(tmp_path: Path) -> None:
    """An error in the world is recorded with its traceback; earlier episodes stay."""
    result = _run(tmp_path, fail_at=2.5).execute()
    man = json.loads((result.run_dir / "manifest.json").read_text())
    assert man["status"] == "failed"
    assert man["reason"] == "RuntimeError: bot 7 fell through the floor"
    assert "Traceback" in man["traceback"] and man["counts"]["episodes"] == 1
    assert pq.read_table(result.run_dir / "ethograms" / "episode-000000.parquet").num_rows == 4


def test_world_refusing_the_scenario_writes_nothing(tmp_path: Path) -> None:
    """If the simulation cannot be built no run directory is created, and the writer
    process, started while the world was being built, is gone."""
    import os

    from procs import children

    started = []

    def refuse(_s):
        started.extend(children(os.getpid()))
        raise ValueError("no")

    with pytest.raises(ValueError):
        Run(Scenario(), out=tmp_path / "runs", simulation_factory=refuse).execute()
    assert not (tmp_path / "runs").exists()
    assert started and not set(started) & set(children(os.getpid()))


def test_reruns_never_clobber(tmp_path: Path) -> None:
    """Two run directories made in the same second get distinct names."""
    import datetime as dt

    now = dt.datetime(2026, 1, 2, 3, 4, 5, tzinfo=dt.UTC)
    a = make_run_dir(tmp_path, Scenario(name="storm", seed=3), now=now)
    b = make_run_dir(tmp_path, Scenario(name="storm", seed=3), now=now)
    assert (a.name, b.name) == ("storm-seed3-20260102T030405Z", "storm-seed3-20260102T030405Z-2")


def test_summary_counts_in_result(tmp_path: Path) -> None:
    """The result carries the world's stats and the mean reward per episode."""
    result = _run(tmp_path).execute()
    assert result.stats["bots_lost"] == {"lightning": 1}
    assert result.mean_reward == pytest.approx(0.15)
    assert result.sim_time == 8.0


def test_inline_writer_writes_the_same_files(tmp_path: Path) -> None:
    """A run with the in-process writer (as sweeps use) leaves the same ethograms as one with
    the writer process."""
    import pandas as pd

    from ecosim.scenario import load, override

    root = Path(__file__).resolve().parents[2]
    sc = override(load(root / "scenarios" / "storm.yaml"), duration=12.0, seed=5)
    a = Run(sc, out=tmp_path / "a", writer="process").execute()
    b = Run(sc, out=tmp_path / "b", writer="inline").execute()
    assert a.status == b.status == "complete"
    fa = sorted((a.run_dir / "ethograms").glob("*.parquet"))
    fb = sorted((b.run_dir / "ethograms").glob("*.parquet"))
    assert [f.name for f in fa] == [f.name for f in fb] and fa
    for x, y in zip(fa, fb):
        # every column but `run`, the run directory's name
        pd.testing.assert_frame_equal(pd.read_parquet(x).drop(columns="run"),
                                      pd.read_parquet(y).drop(columns="run"))
    pd.testing.assert_frame_equal(pd.read_parquet(a.run_dir / "trajectories.parquet"),
                                  pd.read_parquet(b.run_dir / "trajectories.parquet"))
