"""The run's file writer: ethograms and trajectory chunks written by a helper process.

Writing a Parquet file and fsyncing it costs about a millisecond on an idle disk and far
more on a busy one, which is several per cent of an episode's wall time when the world
runs at 100+ simulated seconds per wall second.  A writer *thread* would still take the
GIL from the simulation at every hand-over, and on a loaded machine each hand-over waits
for the scheduler.  So the runner forks one writer process at the start of the run and
sends it each finished episode's numpy columns through a pipe, out of band (pickle
protocol 5: each column from its own memory, no pickled copy of an episode); the child
builds the Arrow table (no pandas) and writes it.  The child runs at a lower priority
(niceness 10), so on a busy machine it uses the time the simulation leaves instead of
preempting it; the socket's send buffer is raised (to 4 MB where the kernel allows) so
that a writer starved for a moment does not stop the simulation.  The pipe's buffer
bounds what is in flight, so memory stays flat if the disk is slow: the simulation waits
instead.

Episode files are committed in groups (:class:`_EpisodeFiles`): each is written whole to
a temporary file; up to :data:`GROUP_FILES` of them, or those written in the last
:data:`GROUP_SECONDS` (the writer also commits as soon as it is idle that long), are
fsynced together, renamed to their final names and made durable with one fsync of the
directory.  What that guarantees (docs/decisions.md, "Writing files"):

* a file under its final name ``episode-NNNNNN.parquet`` is always whole and durable,
  whatever dies (the runner, the writer, both, the machine);
* the episodes the runner finished before a SIGINT, SIGTERM or SIGKILL *of the runner*
  are all written (the writer commits what it was sent, then exits);
* a SIGKILL of the writer itself, or a power loss, loses at most the episodes still
  waiting for their group (at most :data:`GROUP_FILES`, at most about
  :data:`GROUP_SECONDS` old), together with those still in the pipe; the manifest then
  counts exactly the files on disk.

The trajectory (and ``events.parquet`` likewise) is one Parquet file built row group by
row group into a temporary file, closed, fsynced and renamed at the end, so memory does
not grow with the length of the run and a reader never sees it half-written.  The child
ignores SIGINT and SIGTERM (Ctrl-C, ``timeout`` and batch schedulers signal the whole
process group): the runner decides when to stop and the child finishes the files it was
given.  The child holds only its own end of the socket pair, so if the runner dies
(SIGKILL) the child reads end of file, commits the episodes it holds, finishes and closes
the trajectory, marks the manifest ``interrupted`` with the episode files that exist, and
exits.  A failed write (a full disk) stops all later writes; the temporary file is
removed and the error names the cause ("no space left on device").

:class:`InlineWriter` does the same work in the calling process, with the same methods.
Sweeps use it: there every core already runs a simulation, so a writer process per run
would only compete with the other runs, and forking from a multi-threaded Dask worker is
unsafe.
"""

from __future__ import annotations

import errno
import multiprocessing as mp
import os
import pickle
import signal
import socket
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from learning.errors import EcosimError
from learning.ethogram import Ethogram
from learning.records import (
    ETHOGRAM_DIR,
    RUN_COLUMNS,
    abandon_manifest,
    ethogram_file_metadata,
    ethogram_path,
    ethogram_run_values,
    fsync_dir,
    json_metadata,
    with_run_columns,
)

__all__ = ["GROUP_FILES", "GROUP_SECONDS", "InlineWriter", "RunWriter", "WriterError",
           "make_writer"]

#: Niceness of the writer process (it yields the CPU to the simulation on a busy machine;
#: a full pipe makes the simulation wait, so the writer never falls behind for long).
NICENESS = 10
#: Bytes of episodes that may wait for the writer (an episode is ~10-40 kB): memory stays
#: bounded, and a writer starved of CPU for a moment does not stop the simulation.
SEND_BUFFER = 4 * 2**20
#: Episode files committed together at most (one fsync of each, one of the directory):
#: fsyncing files one by one cost the writer ~1 ms of CPU per episode, a third of its work.
GROUP_FILES = 16
#: Seconds an episode file waits for its group at most (it is committed sooner when the
#: writer is idle that long): the files on disk lag the simulation by about this much.
GROUP_SECONDS = 1.0
#: Parquet options of the episode files (plain Parquet for pandas, pyarrow, duckdb and
#: polars; the tables read back are the same).  Dictionary pages for the run columns
#: only, and min/max statistics only for the columns a query selects files by: on
#: every column they cost ~0.2 ms of the ~1.2 ms an episode costs the writer.
PARQUET_OPTIONS: dict[str, Any] = {
    "use_dictionary": list(RUN_COLUMNS),
    "write_statistics": [*RUN_COLUMNS, "episode", "t", "agent"],
}



class WriterError(EcosimError, RuntimeError):
    """The writer process failed or died; the files it finished stay valid."""


def _context() -> mp.context.BaseContext:
    # fork: no re-import of numpy/pyarrow in the child (spawn costs ~0.5 s of CPU)
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


# -- messages: how they travel to the writer --------------------------------------------------
def _send_msg(conn: Connection, msg: tuple) -> None:
    """Send ``msg`` with its arrays' memory out of band (pickle protocol 5): each column
    goes straight from its array to the socket, with no pickled copy of an episode on
    either side (tens of MB at 10,000 bots)."""
    bufs: list[pickle.PickleBuffer] = []
    head = pickle.dumps(msg, protocol=5, buffer_callback=bufs.append)
    conn.send((head, len(bufs)))
    for b in bufs:
        conn.send_bytes(b.raw())


def _recv_msg(conn: Connection) -> tuple:
    """A message sent by :func:`_send_msg`."""
    head, n = conn.recv()
    return pickle.loads(head, buffers=[conn.recv_bytes() for _ in range(n)])  # noqa: S301


class RunWriter:
    """Writes a run's ethograms and trajectory from a child process.

    Args:
        run_dir: the run directory.
        trajectory_name: file name of the trajectory table in ``run_dir``.
        trajectory_metadata: JSON-able metadata stored in the trajectory file's schema.
    """

    def __init__(self, run_dir: Path, trajectory_name: str,
                 trajectory_metadata: dict[str, Any] | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.busy_time = 0.0  # wall seconds the child spent writing (known after close)
        self.cpu_time = 0.0  # CPU seconds of the child, user + system (known after close)
        self.files = 0
        self.trajectory_rows = 0
        self._sent_traj = 0
        self._sent_events = 0
        self._error: str | None = None
        self._conn, child = _context().Pipe()
        _grow_send_buffer(self._conn)
        self._proc = _context().Process(
            target=_child_main, name="ecosim-writer", daemon=True,
            args=(child, str(self.run_dir), trajectory_name, trajectory_metadata or {},
                  self._conn, os.getpid()))
        self._proc.start()
        child.close()

    # -- called by the runner ------------------------------------------------------------
    def ethogram(self, episode: int, table: pa.Table | Ethogram, metadata: dict[str, Any]) -> None:
        """Send one episode's ethogram (its numpy columns, or an Arrow table) to the writer."""
        payload = table.columns if isinstance(table, Ethogram) else table
        self._send(("ethogram", episode, payload, metadata))

    def trajectory(self, table: pa.Table, *, force: bool = False) -> None:
        """Send a chunk of trajectory rows (appended as a row group).

        Empty chunks are skipped unless ``force`` and nothing was sent yet (the last
        chunk of a run, so that a run without samples still gets a file with columns).
        """
        if table.num_rows or (force and self._sent_traj == 0):
            self._send(("trajectory", table))
            self._sent_traj += table.num_rows

    def events(self, table: pa.Table, *, force: bool = False) -> None:
        """Send a chunk of event rows (appended to ``events.parquet`` as a row group).

        Empty chunks are skipped unless ``force`` and nothing was sent yet.
        """
        if table.num_rows or (force and self._sent_events == 0):
            self._send(("events", table))
            self._sent_events += table.num_rows + 1

    def close(self, *, timeout: float | None = None) -> None:
        """Let the writer finish everything sent, close the trajectory file, and stop it.

        A KeyboardInterrupt while waiting terminates the writer (a file cut short is
        only ever a temporary file) and is re-raised.

        Raises:
            WriterError: a write failed or the writer died.
        """
        try:
            try:
                _send_msg(self._conn, ("close",))
                alive = True
            except OSError:
                alive = False
                self._error = self._error or self._died()
            if alive:
                self._hurry()
                self._wait_done(timeout)
        except KeyboardInterrupt:
            self._proc.terminate()
            raise
        finally:
            self._proc.join(timeout=10)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
            self._conn.close()
        if self._error is not None:
            raise WriterError(self._error)

    # -- internals -----------------------------------------------------------------------
    def _hurry(self) -> None:
        """The simulation is over: let the writer finish at the runner's own priority.

        At niceness 10 on a busy machine the writer gets little CPU, and the run would
        end only once it has worked through what waits in the pipe.  Lowering a niceness
        needs the privilege to (root, or RLIMIT_NICE); without it the writer keeps 10.
        """
        if self._proc.pid is None:
            return
        try:
            os.setpriority(os.PRIO_PROCESS, self._proc.pid, os.getpriority(os.PRIO_PROCESS, 0))
        except (AttributeError, OSError):
            pass

    def _wait_done(self, timeout: float | None) -> None:
        """Read the writer's replies until its "done" (or an error, or its death)."""
        while True:
            try:
                if not self._conn.poll(timeout if timeout is not None else 3600):
                    self._error = self._error or "the writer did not finish in time"
                    return
                msg = self._conn.recv()
            except (EOFError, OSError):
                self._error = self._error or self._died()
                return
            if msg[0] == "error":
                self._error = self._error or msg[1]
            elif msg[0] == "done":
                self.busy_time, self.files, self.trajectory_rows, self.cpu_time = msg[1:5]
                return

    def _died(self) -> str:
        self._proc.join(timeout=1.0)
        code = self._proc.exitcode
        if code is not None and code < 0:
            how = f"killed by {signal.Signals(-code).name}"
        else:
            how = "still running" if code is None else f"exit code {code}"
        return f"the writer process died ({how})"

    def _send(self, msg: tuple) -> None:
        try:
            if self._error is None and self._conn.poll():  # an error reported early
                reply = self._conn.recv()
                if reply[0] == "error":
                    self._error = reply[1]
        except (OSError, EOFError):
            self._error = self._error or self._died()
        if self._error is not None:
            raise WriterError(f"writing the run's files failed: {self._error}")
        try:
            _send_msg(self._conn, msg)
        except OSError:
            self._error = self._died()
            raise WriterError(self._error) from None


def _grow_send_buffer(conn: Connection, size: int = SEND_BUFFER) -> None:
    """Let more episodes wait in the socket (the writer may be starved for a moment)."""
    try:
        sock = socket.fromfd(conn.fileno(), socket.AF_UNIX, socket.SOCK_STREAM)
    except OSError:
        return
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, size)  # capped by the kernel
    except OSError:
        pass
    finally:
        sock.close()  # a duplicate of the descriptor; the connection keeps its own


# -- the child process ----------------------------------------------------------------------
class _EpisodeFiles:
    """The run's episode files, written whole to temporary files and committed in groups.

    A file is renamed to its final name only after its fsync (then the directory is
    fsynced once per group), so a name always means a whole, durable file; see the
    module's docstring for what may be lost and when.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self.dir = root / ETHOGRAM_DIR
        self.files = 0  # committed: under their final names
        self.pending: list[tuple[int, Path, Path]] = []  # (open fd, temporary, final)
        self._since = 0.0  # monotonic time the oldest pending file was written
        self._schema: pa.Schema | None = None  # of the last table (run columns included)
        self._run: dict[str, pa.Array] = {}  # the run columns, sliced to each episode
        self._key: dict[str, Any] = {}  # the run values they hold

    # -- tables --------------------------------------------------------------------------
    def table(self, episode: int, payload: dict | pa.Table,
              metadata: dict[str, Any]) -> pa.Table:
        """The episode's table as :func:`learning.records.write_ethogram` writes it."""
        n = len(next(iter(payload.values()))) if isinstance(payload, dict) and payload else 0
        if n:  # numpy columns: the cached schema and run columns, sliced to n rows
            arrays = [pa.array(v) for v in payload.values()]
            self._prepare(list(payload), arrays, n, metadata)
            cols = [self._run[k].slice(0, n) for k in RUN_COLUMNS]
            table = pa.Table.from_arrays([*cols, *arrays], schema=self._schema)
        else:  # an Arrow table (an empty episode's): the reference path
            given = Ethogram(payload).to_arrow() if isinstance(payload, dict) else payload
            table = with_run_columns(given, **self._run_values(metadata))
        md = dict(table.schema.metadata or {})
        md.update(json_metadata(ethogram_file_metadata(episode, metadata)))
        return table.replace_schema_metadata(md)

    def _run_values(self, metadata: dict[str, Any]) -> dict[str, Any]:
        return ethogram_run_values(self.root, metadata)

    def _prepare(self, names: list[str], arrays: list[pa.Array], n: int,
                 metadata: dict[str, Any]) -> None:
        """Build the schema and the run columns (by ``with_run_columns``) when the
        columns or run values change, or when an episode is longer than those held."""
        key = self._run_values(metadata)
        types = [a.type for a in arrays]
        schema = self._schema
        if (schema is None or key != self._key or schema.names[len(RUN_COLUMNS):] != names
                or schema.types[len(RUN_COLUMNS):] != types
                or len(self._run[RUN_COLUMNS[0]]) < n):
            held = len(self._run[RUN_COLUMNS[0]]) if self._run else 0
            probe = with_run_columns(pa.table({"_": pa.nulls(max(n, 2 * held), pa.int8())}),
                                     **key)
            self._run = {k: probe.column(k).combine_chunks() for k in RUN_COLUMNS}
            self._key = key
            self._schema = pa.schema([*(probe.schema.field(k) for k in RUN_COLUMNS),
                                      *(pa.field(k, t) for k, t in zip(names, types))])

    # -- files ---------------------------------------------------------------------------
    def write(self, episode: int, table: pa.Table) -> None:
        """Write the episode's file to a temporary file (committed with its group)."""
        if not self.pending:
            self.dir.mkdir(parents=True, exist_ok=True)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, **PARQUET_OPTIONS)
        data = memoryview(sink.getvalue())
        path = ethogram_path(self.root, episode)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            while data:
                data = data[os.write(fd, data):]
        except BaseException:
            os.close(fd)
            tmp.unlink(missing_ok=True)
            raise
        if not self.pending:
            self._since = time.monotonic()
        self.pending.append((fd, tmp, path))
        if len(self.pending) >= GROUP_FILES or self.due_in() == 0.0:
            self.commit()

    def due_in(self) -> float | None:
        """Seconds until the waiting files must be committed (None: nothing waits)."""
        if not self.pending:
            return None
        return max(0.0, GROUP_SECONDS - (time.monotonic() - self._since))

    def commit(self) -> None:
        """Make the waiting files durable: fsync each, rename it, fsync the folder once.

        A file whose fsync fails is removed with every file after it (never renamed);
        the ones before it are committed; the error is raised.
        """
        pending, self.pending = self.pending, []
        synced = 0
        try:
            for fd, _, _ in pending:
                os.fsync(fd)
                synced += 1
        finally:
            for k, (fd, tmp, path) in enumerate(pending):
                os.close(fd)
                if k < synced:
                    os.replace(tmp, path)
                    self.files += 1
                else:
                    tmp.unlink(missing_ok=True)
            if synced:
                fsync_dir(self.dir)

    def abort(self) -> None:
        """Commit what is whole, never raising (after a failed write elsewhere)."""
        try:
            self.commit()
        except Exception:  # noqa: BLE001, S110 - the first error is the one reported
            pass


class _Trajectory:
    def __init__(self, run_dir: Path, name: str, metadata: dict[str, Any]) -> None:
        self.path = run_dir / name
        self.tmp = run_dir / f".{name}.{os.getpid()}.tmp"
        self.meta = json_metadata(metadata)
        self.writer: pq.ParquetWriter | None = None
        self.rows = 0

    def append(self, table: pa.Table) -> None:
        if self.writer is None:
            schema = table.schema.with_metadata({**(table.schema.metadata or {}), **self.meta})
            self.writer = pq.ParquetWriter(str(self.tmp), schema)
        self.writer.write_table(table.replace_schema_metadata(self.writer.schema.metadata))
        self.rows += table.num_rows

    def finish(self) -> None:
        if self.writer is None:
            return
        writer, self.writer = self.writer, None
        try:
            writer.close()
        except BaseException:
            writer.is_open = False  # its __del__ would retry the close and print the error
            self.tmp.unlink(missing_ok=True)
            raise
        with open(self.tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(self.tmp, self.path)
        fsync_dir(self.path.parent)

    def abort(self) -> None:
        """Drop the file in progress after a failed write (never leaves a half file)."""
        if self.writer is not None:
            writer, self.writer = self.writer, None
            try:
                writer.close()
            except Exception:  # noqa: BLE001, S110 - the first error is the one reported
                pass
            writer.is_open = False
        self.tmp.unlink(missing_ok=True)


def describe_error(exc: BaseException, where: Path | str) -> str:
    """One line for a failed write; a full disk says so plainly."""
    if getattr(exc, "errno", None) == errno.ENOSPC or "No space left" in str(exc):
        return f"no space left on device (writing under {where})"
    return f"{type(exc).__name__}: {exc}"


class _Sink:
    """What the writer does with each message, wherever it runs."""

    def __init__(self, run_dir: str | Path, traj_name: str, traj_meta: dict[str, Any],
                 events_name: str = "events.parquet") -> None:
        self.root = Path(run_dir)
        self.episodes = _EpisodeFiles(self.root)
        self.traj = _Trajectory(self.root, traj_name, traj_meta)
        self.events_file = _Trajectory(self.root, events_name, traj_meta)
        self.busy = 0.0

    @property
    def files(self) -> int:
        return self.episodes.files

    def ethogram(self, episode: int, payload: dict | pa.Table, metadata: dict[str, Any]) -> None:
        t0 = time.perf_counter()
        try:
            self.episodes.write(episode, self.episodes.table(episode, payload, metadata))
        finally:
            self.busy += time.perf_counter() - t0

    def trajectory(self, table: pa.Table) -> None:
        t0 = time.perf_counter()
        self.traj.append(table)
        self.busy += time.perf_counter() - t0

    def events(self, table: pa.Table) -> None:
        t0 = time.perf_counter()
        self.events_file.append(table)
        self.busy += time.perf_counter() - t0

    def commit(self) -> None:
        """Commit the waiting episode files now (the writer is idle)."""
        t0 = time.perf_counter()
        self.episodes.commit()
        self.busy += time.perf_counter() - t0

    def finish(self) -> None:
        t0 = time.perf_counter()
        self.episodes.commit()
        self.traj.finish()
        self.events_file.finish()
        self.busy += time.perf_counter() - t0

    def abort(self) -> None:
        """After a failure: commit the whole episode files, drop the files in progress."""
        self.episodes.abort()
        self.traj.abort()
        self.events_file.abort()


class InlineWriter:
    """The writer's work done in the calling process (same methods as :class:`RunWriter`)."""

    def __init__(self, run_dir: Path, trajectory_name: str,
                 trajectory_metadata: dict[str, Any] | None = None) -> None:
        self._sink = _Sink(run_dir, trajectory_name, trajectory_metadata or {})
        self._sent_traj = 0
        self._sent_events = 0
        self.cpu_time = 0.0  # no separate process: its CPU is the run's own

    @property
    def busy_time(self) -> float:
        return self._sink.busy

    @property
    def files(self) -> int:
        return self._sink.files

    @property
    def trajectory_rows(self) -> int:
        return self._sink.traj.rows

    def ethogram(self, episode: int, table: pa.Table | Ethogram, metadata: dict[str, Any]) -> None:
        """Write one episode's ethogram now (committed with its group)."""
        payload = table.columns if isinstance(table, Ethogram) else table
        self._guard(self._sink.ethogram, episode, payload, metadata)

    def trajectory(self, table: pa.Table, *, force: bool = False) -> None:
        """Append a chunk of trajectory rows (see :meth:`RunWriter.trajectory`)."""
        if table.num_rows or (force and self._sent_traj == 0):
            self._guard(self._sink.trajectory, table)
            self._sent_traj += table.num_rows

    def events(self, table: pa.Table, *, force: bool = False) -> None:
        """Append a chunk of event rows (see :meth:`RunWriter.events`)."""
        if table.num_rows or (force and self._sent_events == 0):
            self._guard(self._sink.events, table)
            self._sent_events += table.num_rows + 1

    def close(self, *, timeout: float | None = None) -> None:
        """Commit the episode files, close the trajectory and events files."""
        try:
            self._sink.finish()
        except Exception as exc:  # noqa: BLE001
            self._sink.abort()
            raise WriterError(f"closing the trajectory failed: "
                              f"{describe_error(exc, self._sink.root)}") from exc

    def _guard(self, write: Any, *args: Any) -> None:
        try:
            write(*args)
        except Exception as exc:  # noqa: BLE001 - the runner fails the run with this message
            self._sink.abort()
            raise WriterError(f"writing the run's files failed: "
                              f"{describe_error(exc, self._sink.root)}") from exc


def make_writer(kind: str, run_dir: Path, trajectory_name: str,
                trajectory_metadata: dict[str, Any] | None = None) -> RunWriter | InlineWriter:
    """``"process"`` (a writer process, for a single run) or ``"inline"`` (for sweeps)."""
    if kind == "process":
        return RunWriter(run_dir, trajectory_name, trajectory_metadata)
    if kind == "inline":
        return InlineWriter(run_dir, trajectory_name, trajectory_metadata)
    raise ValueError(f"writer must be 'process' or 'inline' (got {kind!r})")


# -- the writer process's loop ------------------------------------------------------------------
def _child_main(conn: Connection, run_dir: str, traj_name: str, traj_meta: dict[str, Any],
                parent_end: Connection | None = None, parent_pid: int | None = None) -> None:
    _become_writer(parent_end)
    sink = _Sink(run_dir, traj_name, traj_meta)
    failed = False
    while True:
        if not failed:
            failed = not _commit_while_idle(conn, sink)
        try:
            msg = _recv_msg(conn)
        except (EOFError, OSError):  # the runner died: leave what is finished readable
            _runner_died(sink, failed, run_dir, parent_pid)
            return
        if msg[0] == "close":
            _reply_done(conn, sink, failed)
            return
        if failed:
            continue  # drain without writing after a failure
        try:
            _handle(sink, msg)
        except Exception as exc:  # noqa: BLE001 - reported to the runner, which fails the run
            failed = True
            if not _report(conn, sink, exc):
                return


def _become_writer(parent_end: Connection | None) -> None:
    """Hold no end of the runner's, ignore the group's signals, yield the CPU."""
    if parent_end is not None:
        parent_end.close()  # only the runner holds it now: its death is our end of file
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)  # the runner decides when to stop
    try:  # background work: never preempt the simulation when the cores are busy
        os.nice(NICENESS)
    except (AttributeError, OSError):
        pass


def _commit_while_idle(conn: Connection, sink: _Sink) -> bool:
    """Wait for the next message, committing the waiting episode files when they are due.

    Returns False if a commit failed (reported to the runner).
    """
    while (due := sink.episodes.due_in()) is not None:
        try:
            if conn.poll(due):
                return True
        except (EOFError, OSError):
            return True  # the next recv says so
        try:
            sink.commit()
        except Exception as exc:  # noqa: BLE001
            _report(conn, sink, exc)
            return False
    return True


def _handle(sink: _Sink, msg: tuple) -> None:
    if msg[0] == "ethogram":
        _, episode, payload, metadata = msg
        sink.ethogram(episode, payload, metadata)
    elif msg[0] == "events":
        sink.events(msg[1])
    else:
        sink.trajectory(msg[1])


def _report(conn: Connection, sink: _Sink, exc: BaseException) -> bool:
    """Keep the whole files, tell the runner what failed; False if the runner is gone."""
    sink.abort()
    try:
        conn.send(("error", describe_error(exc, sink.root)))
    except OSError:
        return False
    return True


def _runner_died(sink: _Sink, failed: bool, run_dir: str, parent_pid: int | None) -> None:
    """Finish every file that can be finished, and close the manifest ``interrupted``."""
    if not failed:
        try:
            sink.finish()
        except Exception:  # noqa: BLE001 - nobody is left to tell
            sink.abort()
    else:
        sink.abort()
    abandon_manifest(Path(run_dir), f"the runner (pid {parent_pid}) died before closing "
                     f"the run; the writer finished the episode files it was sent")


def _reply_done(conn: Connection, sink: _Sink, failed: bool) -> None:
    """Finish the files (unless a write failed) and tell the runner what was written."""
    if not failed:
        try:
            sink.finish()
        except Exception as exc:  # noqa: BLE001 - reported like any failed write
            _report(conn, sink, exc)
    try:
        conn.send(("done", sink.busy, sink.files, sink.traj.rows, time.process_time()))
    except OSError:
        pass
