"""The run's writer (ecosim/run_writer.py): the files it writes, and when they appear.

Episode files go through a real writer process (and the in-process writer sweeps use);
each is compared with what ``learning.records.write_ethogram`` writes for the same
episode, the reference the golden test and every reader rely on.
"""

from __future__ import annotations

import os
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from procs import wait_for

from ecosim import run_writer
from ecosim.run_writer import GROUP_FILES, _Channel, make_writer
from ecosim.scenario import load, override
from ecosim.trajectory_table import TRAJECTORY_SCHEMA
from ecosim.world import Simulation
from learning.ethogram import Ethogram
from learning.records import episodes_on_disk, ethogram_path, write_ethogram

META = {"scenario": "storm", "seed": 7, "method": "irc", "params": {"beta": 0.1},
        "decide_by_reward": False}


def _episode(k: int, rows: int, *, labels: bool = False) -> Ethogram:
    """An ethogram with every column kind a run writes (NaN q, int8 d, float charge), and
    booleans and unsigned integers."""
    rng = np.random.default_rng(k)
    agent = (np.array([f"bot-{i % 3}" for i in range(rows)], dtype=object) if labels
             else rng.integers(0, 40, rows))
    return Ethogram({
        "episode": np.full(rows, k, np.int64), "t": np.arange(rows) * 0.2, "agent": agent,
        "s": rng.integers(0, 18, rows), "a": rng.integers(0, 8, rows),
        "q": np.where(rng.random(rows) < 0.5, np.nan, rng.random(rows)),
        "d": rng.integers(0, 2, rows).astype(np.int8), "charge": rng.random(rows),
        "alive": rng.random(rows) < 0.9, "step": np.arange(rows, dtype=np.uint16),
    })


def _assert_same_file(got: Path, want: Path) -> None:
    a, b = pq.read_table(got), pq.read_table(want)
    assert a.schema == b.schema
    assert list(a.schema.metadata.items()) == list(b.schema.metadata.items())
    pd.testing.assert_frame_equal(a.to_pandas(), b.to_pandas(), check_exact=True)


def _open(run: Path, kind: str):
    """A new run folder and a ``kind`` writer on it."""
    run.mkdir()
    return run, make_writer(kind, run, "trajectories.parquet", META)


def _write(writer, episodes: int, rows: int) -> None:
    """Episodes 0 .. episodes-1 of ``rows`` rows each, then close."""
    for k in range(episodes):
        writer.ethogram(k, _episode(k, rows), META)
    writer.close()


@pytest.mark.parametrize("fork", [True, False])
def test_close_leaves_the_writers_exit_to_a_reaper(fork: bool, tmp_path: Path) -> None:
    """close() returns once the writer has said it is done, its files final; its exit is
    reaped on a thread of the runner's, which a later fork waits for: no zombie stays."""
    run = tmp_path / "run"
    run.mkdir()
    writer = run_writer.RunWriter(fork=fork).open(run, "trajectories.parquet", META)
    writer.ethogram(0, _episode(0, 10), META)
    writer.close()
    assert episodes_on_disk(run) == {0}  # final when close returns
    proc = writer._proc
    nxt = run_writer.RunWriter(fork=True)  # a fork waits for the reapers first
    assert not run_writer._REAPERS
    assert proc.returncode == 0  # reaped, after a clean exit
    with pytest.raises(ChildProcessError):
        os.waitpid(proc.pid, os.WNOHANG)  # no zombie of it left
    nxt.discard()


@pytest.mark.parametrize("kind", ["spawn", "fork", "inline"])
def test_trajectory_built_by_the_writer_equals_the_simulations_own(kind: str,
                                                                    tmp_path: Path) -> None:
    """The samples handed over as columns (the writer lays out the table) make the file
    that the simulation's own tables make, chunk by chunk: bots and adversaries, nulls,
    lone states, an empty chunk, and a chunk already built by a look at it (``peek``)."""
    storm = Path(__file__).resolve().parents[2] / "scenarios" / "storm.yaml"
    sc = override(load(storm), duration=12.0, seed=5)
    own, handed = Simulation(sc), Simulation(sc)
    run, writer = _open(tmp_path / "run", kind)
    want = []
    for until, look in ((4.0, False), (None, False), (8.0, True), (12.0, False)):
        if until is not None:  # else: nothing sampled since the last chunk
            own.run(until=until)
            handed.run(until=until)
        want.append(own.take_trajectory())
        if look:
            handed.trajectory()
        chunk = handed.take_trajectory_columns()
        assert isinstance(chunk, pa.Table) == (look or until is None)  # built, or empty
        writer.trajectory(chunk)
    writer.close()
    got, expected = pq.read_table(run / "trajectories.parquet"), pa.concat_tables(want)
    assert got.schema.remove_metadata() == TRAJECTORY_SCHEMA
    assert got.num_rows == expected.num_rows > 0
    assert set(got.column("kind").to_pylist()) > {"bot"}  # adversaries too
    pd.testing.assert_frame_equal(got.to_pandas(), expected.to_pandas(), check_exact=True)


@pytest.mark.parametrize("kind", ["spawn", "fork", "inline"])
def test_episode_files_equal_the_records_reference(kind: str, tmp_path: Path) -> None:
    """Longer and shorter episodes, string labels, an empty table, a new run value: every
    file equals write_ethogram's, row for row and key for key of its metadata."""
    run, ref = tmp_path / "run-a", tmp_path / "ref" / "run-a"
    run.mkdir()
    episodes = [(0, _episode(0, 30)), (1, _episode(1, 5)), (2, _episode(2, 300)),
                (3, _episode(3, 12, labels=True)), (4, _episode(4, 40))]
    empty = pa.table({"episode": pa.array([], pa.int64()), "t": pa.array([], pa.float64())})
    writer = make_writer(kind, run, "trajectories.parquet", META)
    for k, eth in episodes:
        meta = {**META, "start": k * 2.0, "end": k * 2.0 + 2, "mean_reward": 0.5}
        if k == 4:
            meta["seed"] = 8  # the run columns follow the metadata, not the first episode
        writer.ethogram(k, eth, meta)
        write_ethogram(ref, k, eth, meta)
    writer.ethogram(5, empty, {**META, "empty": True})
    write_ethogram(ref, 5, empty, {**META, "empty": True})
    writer.close()
    assert writer.files == 6 and episodes_on_disk(run) == set(range(6))
    for k in range(6):
        _assert_same_file(ethogram_path(run, k), ethogram_path(ref, k))
    assert not list(run.rglob("*.tmp"))


def test_every_reader_opens_the_episode_files(tmp_path: Path) -> None:
    """pandas, pyarrow, duckdb and polars read the same rows and run columns."""
    run, writer = _open(tmp_path / "run-b", "process")
    _write(writer, 3, 20)
    glob = str(run / "ethograms" / "*.parquet")
    assert len(pd.read_parquet(run / "ethograms")) == 60
    assert pq.read_table(ethogram_path(run, 1)).column("run").to_pylist() == ["run-b"] * 20
    got = duckdb.sql(f"select seed, method, count(*) from '{glob}' group by all").fetchall()
    assert got == [(7, "irc", 60)]
    frame = pl.read_parquet(glob)
    assert frame.height == 60 and frame["s"].to_list() == pd.read_parquet(
        run / "ethograms")["s"].tolist()


def test_a_group_is_committed_when_the_writer_is_idle(tmp_path: Path) -> None:
    """Fewer episodes than a group, then nothing: they appear under their names anyway,
    each whole, and no temporary file stays once they have."""
    run, writer = _open(tmp_path / "run-c", "process")
    try:
        for k in range(3):
            writer.ethogram(k, _episode(k, 10), META)
        assert 3 < GROUP_FILES
        wait_for(lambda: episodes_on_disk(run) == {0, 1, 2}, 30, "the idle commit")
        for k in range(3):
            assert pq.read_table(ethogram_path(run, k)).num_rows == 10
        wait_for(lambda: not list(run.rglob("*.tmp")), 10, "no temporary file")
    finally:
        writer.close()
    assert writer.files == 3


def test_a_full_group_is_committed_without_waiting(tmp_path: Path, monkeypatch) -> None:
    """In process (sweeps): the GROUP_FILES-th file commits the group, before close."""
    monkeypatch.setattr(run_writer, "GROUP_SECONDS", 3600.0)
    run, writer = _open(tmp_path / "run-d", "inline")
    for k in range(GROUP_FILES - 1):
        writer.ethogram(k, _episode(k, 4), META)
    assert episodes_on_disk(run) == set()  # waiting for their group (temporary files)
    assert len(list((run / "ethograms").glob(".*.tmp"))) == GROUP_FILES - 1
    writer.ethogram(GROUP_FILES - 1, _episode(0, 4), META)
    assert episodes_on_disk(run) == set(range(GROUP_FILES))
    assert not list(run.rglob("*.tmp"))
    writer.ethogram(GROUP_FILES, _episode(0, 4), META)
    writer.close()
    assert episodes_on_disk(run) == set(range(GROUP_FILES + 1)) and writer.files == GROUP_FILES + 1


def test_messages_to_the_writer_come_back_equal() -> None:
    """Columns sent out of band, labels and Arrow tables: equal, dtype for dtype, and each
    column aligned in the receiver's buffer, whatever the sizes before it."""
    import socket

    cols = {"i8": np.arange(5, dtype=np.int8), "i64": np.arange(5) * 10**12,
            "f": np.array([0.5, np.nan, -1.0, np.inf, 2.0]), "b": np.arange(5) % 2 == 0,
            "strided": np.arange(10.0)[::2],
            "agent": np.array(["a", "b", "c", "d", "e"], dtype=object)}
    table = pa.table({"x": [1, 2]})
    a, b = socket.socketpair()
    here, there = _Channel(a), _Channel(b)
    try:
        here.send(("ethogram", 3, cols, {"seed": 1}))
        here.send(("trajectory", table))
        assert there.poll(5.0)
        kind, episode, got, meta = there.recv()
        assert (kind, episode, meta) == ("ethogram", 3, {"seed": 1})
        for name, want in cols.items():
            assert got[name].dtype == want.dtype
            np.testing.assert_array_equal(got[name], want)
            assert got[name].ctypes.data % got[name].dtype.alignment == 0
        assert there.recv()[1].equals(table)
        assert not there.poll()
        here.close()
        with pytest.raises(EOFError):
            there.recv()
    finally:
        here.close()
        there.close()


def test_a_file_is_named_only_after_its_fsync_and_the_folder_is_synced_after(
        tmp_path: Path, monkeypatch) -> None:
    """The durability order of a group, seen in the system calls: fsync(temporary) before
    its rename, then one fsync of ethograms/ after the group's last rename."""
    import os

    calls: list[tuple[str, str]] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        calls.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    def replace(src, dst) -> None:
        calls.append(("rename", str(src)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    run, writer = _open(tmp_path / "run-e", "inline")
    _write(writer, 3, 4)
    folder = str(run / "ethograms")
    renamed = [path for what, path in calls if what == "rename"]
    assert len(renamed) == 3
    for path in renamed:
        assert calls.index(("fsync", path)) < calls.index(("rename", path))
    last = max(calls.index(("rename", p)) for p in renamed)
    assert ("fsync", folder) in calls[last:]


def test_the_fsync_threads_serve_every_group_and_end_with_the_writer(tmp_path: Path) -> None:
    """The fsync threads outlive a group (no new pool per group: ~60 threads started a
    300 s storm.yaml run), no more of them than a group's files, and closing ends them."""
    import threading

    def fsync_threads() -> set[threading.Thread]:
        return {t for t in threading.enumerate() if t.name.startswith("fsync")}

    run, writer = _open(tmp_path / "run-t", "inline")
    seen = []
    for k in range(2 * GROUP_FILES):
        writer.ethogram(k, _episode(k, 4), META)
        if k % GROUP_FILES == GROUP_FILES - 1:  # the group just committed
            seen.append(fsync_threads())
    assert seen[0] and seen[0] <= seen[1]
    assert len(seen[1]) <= GROUP_FILES + 2  # + the trajectory and events files at the end
    writer.close()
    assert not fsync_threads()
    assert episodes_on_disk(run) == set(range(2 * GROUP_FILES))


def test_a_failed_fsync_keeps_the_files_before_it_and_names_none_after(
        tmp_path: Path, monkeypatch) -> None:
    """A full disk seen at the fsync of the group's second file (the group's files are
    fsynced together): the first file is committed, the rest removed (never renamed
    unsynced), and the run is told why."""
    import errno
    import os

    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        if "/.episode-000001.parquet." in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    run, writer = _open(tmp_path / "run-f", "inline")
    for k in range(3):
        writer.ethogram(k, _episode(k, 4), META)
    with pytest.raises(run_writer.WriterError, match="no space left on device"):
        writer.close()
    assert episodes_on_disk(run) == {0}
    assert pq.read_table(ethogram_path(run, 0)).num_rows == 4
    assert not list(run.rglob("*.tmp"))


def test_the_writer_yields_while_the_simulation_runs_and_not_once_it_is_over(
        tmp_path: Path) -> None:
    """Niceness 10 above the runner's during the run; the runner's own at close (where
    lowering a niceness is permitted), so a busy machine does not hold the run's end."""
    import os

    run, writer = _open(tmp_path / "run-g", "process")
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    try:
        pid = writer._proc.pid
        wait_for(lambda: os.getpriority(os.PRIO_PROCESS, pid) == min(19, mine + 10), 10,
                 "the writer's niceness")
        if os.geteuid() != 0:
            pytest.skip("lowering a niceness needs root here")
        writer._hurry()
        assert os.getpriority(os.PRIO_PROCESS, pid) == mine
    finally:
        writer.close()


def test_the_writer_process_holds_none_of_the_simulation(tmp_path: Path) -> None:
    """A fresh interpreter, not a fork: no pandas, scipy or simpy mapped into it (numpy and
    pyarrow only), and the group's SIGINT and SIGTERM ignored (the runner handles them)."""
    import os

    run, writer = _open(tmp_path / "run-h", "spawn")
    try:
        writer.ethogram(0, _episode(0, 10), META)  # pyarrow has built arrays by now
        wait_for(lambda: list(run.rglob("*.parquet*")), 30, "the first file")
        pid = writer._proc.pid
        maps = Path(f"/proc/{pid}/maps").read_text()
        assert "pyarrow" in maps and "numpy" in maps
        for lib in ("/pandas/", "/scipy/", "/simpy/", "/cv2/"):
            assert lib not in maps, lib
        status = dict(line.split(":\t", 1) for line in
                      Path(f"/proc/{pid}/status").read_text().splitlines() if ":\t" in line)
        ignored = int(status["SigIgn"], 16)
        assert ignored >> 1 & 1 and ignored >> 14 & 1  # bits of SIGINT (2), SIGTERM (15)
        assert os.getpid() != pid
    finally:
        writer.close()
    run_writer._join_reapers()  # its exit is reaped beside the runner
    assert writer._proc.returncode == 0 and writer.files == 1

