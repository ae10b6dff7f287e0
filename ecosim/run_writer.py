"""The run's file writer: ethograms and trajectory chunks written by a helper process.

Writing a Parquet file and fsyncing it costs about a millisecond on an idle disk and far
more on a busy one, which is several per cent of an episode's wall time when the world
runs at 100+ simulated seconds per wall second.  A writer *thread* would still take the
GIL from the simulation at every hand-over, and on a loaded machine each hand-over waits
for the scheduler.  So the runner starts one writer process per run before it builds
the world: a fresh interpreter (``python -m ecosim._writer_main``: numpy and pyarrow,
none of the simulation's memory) for a world of :data:`SPAWN_BOTS` bots or more, a fork
for a smaller one (ready at once; few pages to share).  It sends the writer each
finished episode's numpy columns through a socket pair, out of band (pickle protocol 5:
each column straight from its array into one ``sendmsg``, no pickled copy of an
episode); the child receives a message into one buffer with two ``recv`` calls, builds
the Arrow table (no pandas) and writes it.  Once started, the
child runs at a lower priority (niceness 10), so on a busy machine it uses the time the
simulation leaves instead of preempting it; the socket's send buffer is raised (to 4 MB
where the kernel allows) so that a writer starved for a moment does not stop the
simulation.  The socket's buffer bounds what is in flight, so memory stays flat if the
disk is slow: the simulation waits instead.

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
process group; it is started with both blocked, so none reaches it before): the runner
decides when to stop and the child finishes the files it was given.  The child holds
only its own end of the socket pair, so if the runner dies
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

import contextlib
import errno
import gc
import math
import os
import pickle
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import wait as wait_all
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ecosim.trajectory_table import trajectory_rows, trajectory_table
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
           "child_main", "make_writer", "start_writer"]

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
#: Bots from which a run's writer is a fresh interpreter rather than a fork.  A forked
#: writer's RSS counts every page it shares with the simulation (~150 MB of modules
#: and the world: peak RSS of both at 10,000 bots 467-483 MB forked, ~390 fresh), and
#: the simulation copies each shared page it writes; a fresh one needs ~0.3 s of CPU
#: to import numpy and pyarrow, which a world this big takes longer than to simulate
#: (a smaller one may be done before: a 10 s storm.yaml run would wait ~1 s for it).
SPAWN_BOTS = 2000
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


#: Folder holding the ``ecosim`` and ``learning`` packages, first on the child's path.
_ROOT = str(Path(__file__).resolve().parents[1])


# -- messages: how they travel to the writer --------------------------------------------------
class _Channel:
    """Messages over a stream socket: a pickle (protocol 5) and its out-of-band buffers.

    A message is a 16-byte prefix (number of buffers, bytes of the body) and a body: the
    sizes, the pickle, then each buffer padded to 8 bytes (numpy and Arrow keep their
    alignment).  The sender hands all parts to one ``sendmsg``, straight from the
    arrays' memory; the receiver reads the body into one buffer that the arrays then
    share.  Two reads per message, however many columns (one read per column and its
    header before).
    """

    _PREFIX = struct.Struct("<QQ")
    _PAD = bytes(8)
    _IOV_MAX = 1024  # buffers per sendmsg (Linux's UIO_MAXIOV)

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self._poll = select.poll()
        self._poll.register(sock.fileno(), select.POLLIN)

    def send(self, msg: tuple) -> None:
        """Send ``msg`` (blocks while the socket's buffer is full)."""
        bufs: list[pickle.PickleBuffer] = []
        head = pickle.dumps(msg, protocol=5, buffer_callback=bufs.append)
        data = [memoryview(head), *(b.raw() for b in bufs)]
        sizes = [d.nbytes for d in data]
        parts: list[Any] = [struct.pack(f"<{len(sizes)}Q", *sizes)]
        for d, n in zip(data, sizes):
            parts.append(d)
            if n % 8:
                parts.append(self._PAD[:8 - n % 8])
        body = 8 * len(sizes) + sum(n + -n % 8 for n in sizes)  # the size table, padded parts
        self._send_all([self._PREFIX.pack(len(bufs), body), *parts])

    def _send_all(self, parts: list[Any]) -> None:
        views = [memoryview(p) for p in parts]
        while views:
            sent = self.sock.sendmsg(views[:self._IOV_MAX])
            while sent:  # a signal may cut a send short: go on from where it stopped
                if sent >= views[0].nbytes:
                    sent -= views.pop(0).nbytes
                else:
                    views[0], sent = views[0][sent:], 0
            while views and not views[0].nbytes:
                views.pop(0)

    def recv(self) -> tuple:
        """The next message; EOFError once the other end is closed."""
        n, body = self._PREFIX.unpack(self._read(bytearray(self._PREFIX.size)))
        data = self._read(bytearray(body))
        view = memoryview(data)
        sizes = struct.unpack_from(f"<{n + 1}Q", data)
        pos, parts = 8 * (n + 1), []
        for size in sizes:
            parts.append(view[pos:pos + size])
            pos += size + -size % 8
        return pickle.loads(parts[0], buffers=parts[1:])  # noqa: S301 - our own child's

    def _read(self, buf: bytearray) -> bytearray:
        view = memoryview(buf)
        while view.nbytes:
            got = self.sock.recv_into(view, view.nbytes, socket.MSG_WAITALL)
            if not got:
                raise EOFError("the other end closed the socket")
            view = view[got:]
        return buf

    def poll(self, timeout: float | None = 0.0) -> bool:
        """Whether a message (or the end of the stream) is waiting, after up to ``timeout`` s."""
        wait = None if timeout is None else math.ceil(max(timeout, 0.0) * 1000)
        return bool(self._poll.poll(wait))

    def close(self) -> None:
        self.sock.close()


@contextlib.contextmanager
def _group_signals_blocked() -> Iterator[None]:
    """Hold the group's signals back while a writer process is started.

    The child inherits the mask and unblocks them only once it ignores them
    (:func:`ecosim._writer_main.ignore_group_signals`), so none reaches it first; the
    runner gets any that came when the block ends.  A forked child never leaves the
    block: it exits inside it.
    """
    # imported here, in the runner: a fresh writer runs that module as __main__, and an
    # import at the top would load it a second time (~2.6 M instructions of its start-up)
    from ecosim._writer_main import GROUP_SIGNALS

    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, GROUP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def _start_process(sock: socket.socket) -> subprocess.Popen:
    """The writer process, holding ``sock``; started with the group's signals blocked."""
    fd = sock.fileno()
    path = os.environ.get("PYTHONPATH")
    env = {**os.environ, "PYTHONPATH": _ROOT + (os.pathsep + path if path else "")}
    # malloc's pool, not mimalloc's: the writer's peak RSS at 10,000 bots 176 -> 135 MB
    env.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
    with _group_signals_blocked():
        return subprocess.Popen(  # noqa: S603 - this interpreter, our module, our descriptor
            [sys.executable, "-m", "ecosim._writer_main", str(fd)],
            pass_fds=(fd,), env=env, stdin=subprocess.DEVNULL)


class _Forked:
    """A forked writer process, waited for like a :class:`subprocess.Popen`."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """The exit code (``-N``: killed by signal N); blocks in ``waitpid`` until then, or
        raises :class:`subprocess.TimeoutExpired` after ``timeout`` seconds."""
        if self.returncode is None:
            if timeout is None:
                _, status = os.waitpid(self.pid, 0)
                self.returncode = os.waitstatus_to_exitcode(status)
            elif not self._reaped_within(timeout):
                raise subprocess.TimeoutExpired(f"writer {self.pid}", timeout)
        return self.returncode  # type: ignore[return-value]  # set here or by poll

    def _reaped_within(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for the child to exit; reap it if it did.

        A pidfd becomes readable when the child exits, so the wait ends then; without one
        (not Linux, a kernel before 5.3, or no such child: ``poll`` raises) it polls.
        """
        try:
            fd = os.pidfd_open(self.pid)
        except (AttributeError, OSError):
            end = time.monotonic() + timeout
            while self.poll() is None:
                if time.monotonic() > end:
                    return False
                time.sleep(0.005)
            return True
        try:
            exited = select.poll()
            exited.register(fd, select.POLLIN)
            exited.poll(max(0, math.ceil(timeout * 1000)))
        finally:
            os.close(fd)
        return self.poll() is not None

    def kill(self) -> None:
        if self.returncode is None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


#: Reapers of writers that are exiting (:class:`_Reaper`), joined before a fork.
_REAPERS: list[_Reaper] = []


def _reap(proc: subprocess.Popen | _Forked) -> None:
    """Wait for the writer to exit (killed after 10 s) and reap it."""
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class _Reaper:
    """Reaps the writer on a daemon thread once released.

    A forked writer's exit unmaps every page it shares with the runner (5-12 ms at
    storm.yaml's size, half the runner's wait at close) and a fresh interpreter's shuts
    Python down: once the writer has said it is done, its files are final, and the
    runner goes on while it exits.  The thread starts while the runner waits for "done"
    (a start cost 0.4-4 ms here), and waits for the exit only when released (the 10 s
    before a kill count from then, not from the start of the wait).
    """

    def __init__(self, proc: subprocess.Popen | _Forked) -> None:
        self._go = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(proc,),
                                        name="ecosim-writer-reaper", daemon=True)
        _REAPERS[:] = [r for r in _REAPERS if r._thread.is_alive()]  # the ones done go
        _REAPERS.append(self)
        self._thread.start()

    def _run(self, proc: subprocess.Popen | _Forked) -> None:
        self._go.wait()
        _reap(proc)

    def release(self, *, wait: bool) -> None:
        """Reap now: on the thread, or (``wait``) here, before returning."""
        self._go.set()
        if wait:
            self._thread.join()


def _join_reapers() -> None:
    """Wait for the writers still exiting (no thread of ours may be running across a fork)."""
    while _REAPERS:
        _REAPERS.pop().release(wait=True)


def _fork_process(sock: socket.socket, ours: socket.socket) -> _Forked:
    """The writer process as a fork of this one (no start-up: the modules are loaded)."""
    from ecosim._writer_main import ignore_group_signals

    _join_reapers()
    with _group_signals_blocked():
        pid = os.fork()
        if pid == 0:  # the writer: never returns into the runner's code
            code = 1
            try:
                gc.freeze()  # the runner's objects stay out of its collections (and uncopied)
                ours.close()  # only the runner holds it: its death is our end of file
                ignore_group_signals()
                child_main(sock.detach())
                code = 0
            except BaseException:  # noqa: BLE001 - shown, then the writer's exit status says so
                traceback.print_exc()
            finally:
                os._exit(code)
    return _Forked(pid)


class RunWriter:
    """Writes a run's ethograms and trajectory from a child process.

    The process starts at once; :meth:`open` names the run directory and the trajectory
    file, and :meth:`discard` stops a writer that was never opened.

    Args:
        fork: fork this process (the writer is ready at once) rather than start a fresh
            interpreter (its imports take ~0.3 s of CPU, done while the world is built
            and simulated, but it holds none of the simulation's memory: see
            :data:`SPAWN_BOTS`).
    """

    def __init__(self, *, fork: bool = False) -> None:
        self.run_dir: Path | None = None
        self.busy_time = 0.0  # wall seconds the child spent writing (known after close)
        self.cpu_time = 0.0  # CPU seconds of the child, user + system (known after close)
        self.files = 0
        self.trajectory_rows = 0
        self._sent_traj = 0
        self._sent_events = 0
        self._error: str | None = None
        self._done = False  # the writer said "done": every file it was sent is committed
        here, there = socket.socketpair()
        _grow_send_buffer(here)
        self._conn = _Channel(here)
        try:
            self._proc = _fork_process(there, here) if fork else _start_process(there)
        except BaseException:
            here.close()
            raise
        finally:
            there.close()  # only the child holds it now: our death is its end of file

    def open(self, run_dir: Path, trajectory_name: str,
             trajectory_metadata: dict[str, Any] | None = None) -> RunWriter:
        """Start writing into ``run_dir``: ``trajectory_name`` there, with
        ``trajectory_metadata`` (JSON-able) in its schema; returns the writer."""
        self.run_dir = Path(run_dir)
        self._send(("open", str(self.run_dir), trajectory_name, trajectory_metadata or {},
                    os.getpid()))
        return self

    def discard(self) -> None:
        """Stop a writer that was never opened (it has written nothing)."""
        self._conn.close()
        self._proc.kill()
        self._proc.wait()

    # -- called by the runner ------------------------------------------------------------
    def ethogram(self, episode: int, table: pa.Table | Ethogram, metadata: dict[str, Any]) -> None:
        """Send one episode's ethogram (its numpy columns, or an Arrow table) to the writer."""
        payload = _columns_out(table.columns) if isinstance(table, Ethogram) else table
        self._send(("ethogram", episode, payload, metadata))

    def trajectory(self, table: pa.Table | dict[str, Any], *, force: bool = False) -> None:
        """Send a chunk of trajectory rows (appended as a row group): a table, or the
        columns the writer builds it from (:func:`~ecosim.trajectory_table.trajectory_table`).

        Empty chunks are skipped unless ``force`` and nothing was sent yet (the last
        chunk of a run, so that a run without samples still gets a file with columns).
        """
        rows = _rows(table)
        if rows or (force and self._sent_traj == 0):
            self._send(("trajectory", table if isinstance(table, pa.Table)
                        else _columns_out(table)))
            self._sent_traj += rows

    def events(self, table: pa.Table, *, force: bool = False) -> None:
        """Send a chunk of event rows (appended to ``events.parquet`` as a row group).

        Empty chunks are skipped unless ``force`` and nothing was sent yet.
        """
        if table.num_rows or (force and self._sent_events == 0):
            self._send(("events", table))
            self._sent_events += table.num_rows + 1

    def close(self, *, timeout: float | None = None) -> None:
        """Let the writer finish everything sent, close the trajectory file, and stop it.

        A KeyboardInterrupt while waiting kills the writer (a file cut short is only
        ever a temporary file) and is re-raised.

        Once the writer has said it is done (every file final) its exit is reaped on a
        thread started now, which overlaps the runner's own last work; after a failure
        the exit is waited for here.

        Raises:
            WriterError: a write failed or the writer died.
        """
        reaper: _Reaper | None = None
        try:
            try:
                self._conn.send(("close",))
                alive = True
            except OSError:
                alive = False
                self._error = self._error or self._died()
            reaper = _Reaper(self._proc)  # its start overlaps the writer's last work
            if alive:
                self._hurry()
                self._wait_done(timeout)
        except KeyboardInterrupt:
            self._proc.kill()  # it ignores SIGTERM, like the group's other signals
            raise
        finally:
            if reaper is None:
                _reap(self._proc)
            else:  # done: its exit need not hold up the run
                reaper.release(wait=not self._done)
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
                self._done = self._error is None
                return

    def _died(self) -> str:
        try:
            code = self._proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            code = None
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
            self._conn.send(msg)
        except OSError:
            self._error = self._died()
            raise WriterError(self._error) from None


def _columns_out(columns: dict[str, Any]) -> dict[str, Any]:
    """Columns for the pipe (an episode's, a trajectory chunk's): each numeric array as
    (dtype, its memory), which pickles in ~2 us where numpy's own reduction of an array
    takes ~15 us (15 columns, 100 episodes a run); others (labels, lists) as they are."""
    # ndarray exports a buffer; numpy's stubs say so only from Python 3.12
    return {k: (v.dtype.str, pickle.PickleBuffer(v))  # type: ignore[arg-type]
            if isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and v.flags.c_contiguous
            else v
            for k, v in columns.items()}


def _rows(table: pa.Table | dict[str, Any]) -> int:
    """Rows of a trajectory chunk: a table's, or those its columns make."""
    return table.num_rows if isinstance(table, pa.Table) else trajectory_rows(table)


def _columns_in(columns: dict[str, Any]) -> dict[str, Any]:
    """The columns :func:`_columns_out` sent: numeric ones over the received memory."""
    return {k: np.frombuffer(v[1], v[0]) if isinstance(v, tuple) else v
            for k, v in columns.items()}


def _grow_send_buffer(sock: socket.socket, size: int = SEND_BUFFER) -> None:
    """Let more episodes wait in the socket (the writer may be starved for a moment)."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, size)  # capped by the kernel
    except OSError:
        pass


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
        self._pool: ThreadPoolExecutor | None = None  # the fsync threads, kept for the run
        self._run: dict[str, pa.Array] = {}  # the run columns, sliced to each episode
        self._key: dict[str, Any] = {}  # the run values they hold
        self._columns: tuple[list[str], list[pa.DataType]] = ([], [])  # the ethogram's own

    # -- tables --------------------------------------------------------------------------
    def table(self, episode: int, payload: dict | pa.Table,
              metadata: dict[str, Any]) -> pa.Table:
        """The episode's table as :func:`learning.records.write_ethogram` writes it."""
        n = len(next(iter(payload.values()))) if isinstance(payload, dict) and payload else 0
        md = json_metadata(ethogram_file_metadata(episode, metadata))
        if n:  # numpy columns: the cached schema and run columns, sliced to n rows
            arrays = [pa.array(v) for v in payload.values()]
            self._prepare(list(payload), arrays, n, metadata)
            cols = [self._run[k].slice(0, n) for k in RUN_COLUMNS]
            schema = self._schema.with_metadata(md)  # type: ignore[union-attr]  # _prepare's
            return pa.Table.from_arrays([*cols, *arrays], schema=schema)
        # an Arrow table (an empty episode's): the reference path
        given = Ethogram(payload).to_arrow() if isinstance(payload, dict) else payload
        table = with_run_columns(given, **self._run_values(metadata))
        return table.replace_schema_metadata({**(table.schema.metadata or {}), **md})

    def _run_values(self, metadata: dict[str, Any]) -> dict[str, Any]:
        return ethogram_run_values(self.root, metadata)

    def _prepare(self, names: list[str], arrays: list[pa.Array], n: int,
                 metadata: dict[str, Any]) -> None:
        """Build the schema and the run columns (by ``with_run_columns``) when the
        columns or run values change, or when an episode is longer than those held."""
        key = self._run_values(metadata)
        types = [a.type for a in arrays]
        held = len(self._run[RUN_COLUMNS[0]]) if self._run else 0  # rows of the run columns
        if (self._schema is None or key != self._key or (names, types) != self._columns
                or held < n):
            probe = with_run_columns(pa.table({"_": pa.nulls(max(n, 2 * held), pa.int8())}),
                                     **key)
            self._run = {k: probe.column(k).combine_chunks() for k in RUN_COLUMNS}
            self._key, self._columns = key, (names, types)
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

    def commit(self, others: list[tuple[int, Path, Path]] | None = None) -> None:
        """Make the waiting files durable: fsync each, rename it, fsync the folder once.

        ``others`` (the trajectory and events files at the end) are committed with them,
        after them.  A file whose fsync fails is removed with every file after it (never
        renamed); the ones before it are committed; the error is raised.
        """
        pending, self.pending = self.pending, []
        files = pending + (others or [])
        synced, error = _fsync_all([fd for fd, _, _ in files], self._threads)
        folders: set[Path] = set()
        for k, (fd, tmp, path) in enumerate(files):
            os.close(fd)
            if k < synced:
                os.replace(tmp, path)
                folders.add(path.parent)
                if k < len(pending):
                    self.files += 1
            else:
                tmp.unlink(missing_ok=True)
        for folder in sorted(folders):
            fsync_dir(folder)
        if error is not None:
            raise error

    @property
    def _threads(self) -> ThreadPoolExecutor:
        """The fsync threads: started at the first commit, kept until :meth:`stop` (a
        pool per commit started ~60 threads a 300 s storm.yaml run)."""
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=GROUP_FILES + 2,  # + trajectory, events
                                            thread_name_prefix="fsync")
        return self._pool

    def abort(self) -> None:
        """Commit what is whole, never raising (after a failed write elsewhere)."""
        try:
            self.commit()
        except Exception:  # noqa: BLE001, S110 - the first error is the one reported
            pass

    def stop(self) -> None:
        """End the fsync threads (the files are committed; a later commit starts them again)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown()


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

    def close(self) -> tuple[int, Path, Path] | None:
        """Close the file (not yet durable): its descriptor, temporary and final paths
        for :meth:`_EpisodeFiles.commit`; None if nothing was written."""
        if self.writer is None:
            return None
        writer, self.writer = self.writer, None
        try:
            writer.close()
        except BaseException:
            writer.is_open = False  # its __del__ would retry the close and print the error
            self.tmp.unlink(missing_ok=True)
            raise
        return os.open(self.tmp, os.O_RDWR), self.tmp, self.path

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


def _fsync_all(fds: list[int], pool: ThreadPoolExecutor) -> tuple[int, BaseException | None]:
    """Sync the descriptors all at once (one thread of ``pool`` each): how many succeeded
    before the first failure (in their order), and that failure.

    Concurrent fsyncs share the file system's journal commits: 16 new files took 55-70
    ms one after the other and 8-20 ms together here (ext4, loaded disk).
    """
    if len(fds) < 2:
        for k, fd in enumerate(fds):
            try:
                os.fsync(fd)
            except OSError as exc:
                return k, exc
        return len(fds), None
    done = [pool.submit(os.fsync, fd) for fd in fds]
    wait_all(done)  # all of them: the caller closes the descriptors next
    for k, future in enumerate(done):
        if (err := future.exception()) is not None:
            return k, err
    return len(fds), None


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

    def trajectory(self, table: pa.Table | dict[str, Any]) -> None:
        t0 = time.perf_counter()
        try:
            self.traj.append(table if isinstance(table, pa.Table) else trajectory_table(table))
        finally:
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
        """Close the trajectory and events files and commit them with the last episodes,
        all fsynced at once (the run waits for this)."""
        t0 = time.perf_counter()
        try:
            ends = [f for f in (self.traj.close(), self.events_file.close()) if f is not None]
            self.episodes.commit(ends)
        finally:
            self.episodes.stop()
        self.busy += time.perf_counter() - t0

    def abort(self) -> None:
        """After a failure: commit the whole episode files, drop the files in progress."""
        self.episodes.abort()
        self.episodes.stop()
        self.traj.abort()
        self.events_file.abort()


class InlineWriter:
    """The writer's work done in the calling process (same methods as :class:`RunWriter`)."""

    def __init__(self) -> None:
        self._sink: _Sink | None = None
        self._sent_traj = 0
        self._sent_events = 0
        self.cpu_time = 0.0  # no separate process: its CPU is the run's own

    def open(self, run_dir: Path, trajectory_name: str,
             trajectory_metadata: dict[str, Any] | None = None) -> InlineWriter:
        """Start writing into ``run_dir`` (see :meth:`RunWriter.open`)."""
        self._sink = _Sink(run_dir, trajectory_name, trajectory_metadata or {})
        return self

    def discard(self) -> None:
        """Nothing to stop (see :meth:`RunWriter.discard`)."""

    @property
    def sink(self) -> _Sink:
        if self._sink is None:
            raise RuntimeError("the writer writes once open() has named the run directory")
        return self._sink

    @property
    def busy_time(self) -> float:
        return self.sink.busy

    @property
    def files(self) -> int:
        return self.sink.files

    @property
    def trajectory_rows(self) -> int:
        return self.sink.traj.rows

    def ethogram(self, episode: int, table: pa.Table | Ethogram, metadata: dict[str, Any]) -> None:
        """Write one episode's ethogram now (committed with its group)."""
        payload = table.columns if isinstance(table, Ethogram) else table
        self._guard(self.sink.ethogram, episode, payload, metadata)

    def trajectory(self, table: pa.Table | dict[str, Any], *, force: bool = False) -> None:
        """Append a chunk of trajectory rows (see :meth:`RunWriter.trajectory`)."""
        rows = _rows(table)
        if rows or (force and self._sent_traj == 0):
            self._guard(self.sink.trajectory, table)
            self._sent_traj += rows

    def events(self, table: pa.Table, *, force: bool = False) -> None:
        """Append a chunk of event rows (see :meth:`RunWriter.events`)."""
        if table.num_rows or (force and self._sent_events == 0):
            self._guard(self.sink.events, table)
            self._sent_events += table.num_rows + 1

    def close(self, *, timeout: float | None = None) -> None:
        """Commit the episode files, close the trajectory and events files."""
        try:
            self.sink.finish()
        except Exception as exc:  # noqa: BLE001
            self.sink.abort()
            raise WriterError(f"closing the trajectory failed: "
                              f"{describe_error(exc, self.sink.root)}") from exc

    def _guard(self, write: Any, *args: Any) -> None:
        try:
            write(*args)
        except Exception as exc:  # noqa: BLE001 - the runner fails the run with this message
            self.sink.abort()
            raise WriterError(f"writing the run's files failed: "
                              f"{describe_error(exc, self.sink.root)}") from exc


def start_writer(kind: str, bots: int | None = None) -> RunWriter | InlineWriter:
    """A writer to be opened on the run directory: ``"process"`` (a writer process for a
    single run, started now: a fresh interpreter for a world of :data:`SPAWN_BOTS` bots
    or more, else a fork), ``"spawn"`` or ``"fork"`` (that process, either way), or
    ``"inline"`` (in this process, for sweeps)."""
    if kind == "process":
        kind = "spawn" if bots is None or bots >= SPAWN_BOTS else "fork"
    if kind in ("spawn", "fork"):
        return RunWriter(fork=kind == "fork")
    if kind == "inline":
        return InlineWriter()
    raise ValueError(f"writer must be 'process', 'spawn', 'fork' or 'inline' (got {kind!r})")


def make_writer(kind: str, run_dir: Path, trajectory_name: str,
                trajectory_metadata: dict[str, Any] | None = None) -> RunWriter | InlineWriter:
    """A writer of ``kind`` (see :func:`start_writer`) opened on ``run_dir``."""
    return start_writer(kind).open(run_dir, trajectory_name, trajectory_metadata)


# -- the writer process's loop ------------------------------------------------------------------
def child_main(fd: int) -> None:
    """The writer process (``ecosim._writer_main``): ``fd`` is its end of the socket pair.

    It waits for the runner's "open" (the runner closes the socket instead if the run
    never starts: then it exits, having written nothing), then writes what it is sent.
    """
    conn = _Channel(socket.socket(fileno=fd))
    try:  # background work from now on: never preempt the simulation on busy cores
        os.nice(NICENESS)
    except (AttributeError, OSError):
        pass
    try:
        _, run_dir, traj_name, traj_meta, parent_pid = conn.recv()
    except (EOFError, OSError):
        return
    _write_loop(conn, _Sink(run_dir, traj_name, traj_meta), parent_pid)


def _write_loop(conn: _Channel, sink: _Sink, parent_pid: int) -> None:
    failed = False
    while True:
        if not failed:
            failed = not _commit_while_idle(conn, sink)
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the runner died: leave what is finished readable
            _runner_died(sink, failed, parent_pid)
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


def _commit_while_idle(conn: _Channel, sink: _Sink) -> bool:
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
        if isinstance(payload, dict):
            payload = _columns_in(payload)
        sink.ethogram(episode, payload, metadata)
    elif msg[0] == "events":
        sink.events(msg[1])
    else:
        payload = msg[1]
        sink.trajectory(payload if isinstance(payload, pa.Table) else _columns_in(payload))


def _report(conn: _Channel, sink: _Sink, exc: BaseException) -> bool:
    """Keep the whole files, tell the runner what failed; False if the runner is gone."""
    sink.abort()
    try:
        conn.send(("error", describe_error(exc, sink.root)))
    except OSError:
        return False
    return True


def _runner_died(sink: _Sink, failed: bool, parent_pid: int) -> None:
    """Finish every file that can be finished, and close the manifest ``interrupted``."""
    if not failed:
        try:
            sink.finish()
        except Exception:  # noqa: BLE001 - nobody is left to tell
            sink.abort()
    else:
        sink.abort()
    abandon_manifest(sink.root, f"the runner (pid {parent_pid}) died before closing "
                     f"the run; the writer finished the episode files it was sent")


def _reply_done(conn: _Channel, sink: _Sink, failed: bool) -> None:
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
