"""The tracker in its own OS process, beside a busy simulation or a command-line front end.

A thread is not enough: sharing the GIL with a busy SimPy simulation adds milliseconds
of lateness to every frame.  :func:`spawn_tracker` starts a fresh interpreter
(multiprocessing ``spawn``) that runs :class:`vision.tracker.Tracker` in real time and
returns a :class:`TrackerProcess` handle; progress counters come back on a queue.

The tracker stops with its parent: SIGTERM, SIGINT and the parent's stop event stop it
(servo to neutral, manifest ``interrupted``), and on Linux the child asks the kernel for a
SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``), so a front end or an ``ecosim
run`` killed with SIGKILL never leaves a tracker moving the servo; elsewhere a thread polls
``os.getppid()``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing as mp
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from learning.records import MANIFEST, read_manifest

__all__ = ["TrackerProcess", "check_start", "spawn_tracker"]

_CTX = mp.get_context("spawn")


class _QueueProgress:
    """Sends progress dicts to the parent without ever blocking the real-time loop."""

    def __init__(self, q: Any) -> None:
        self.q = q

    def __call__(self, info: dict[str, Any]) -> None:
        try:
            self.q.put_nowait(info)
        except queue.Full:
            pass


class _Stop:
    """The child's stop: the parent's event, or a signal or the parent's death seen here.

    A signal handler must not take the event's lock: the loop asks ``is_set()`` 30 times
    a second, holding that lock for a moment, and a SIGTERM landing then ran a handler
    that waited on the lock its own thread held, forever (the tracker of a SIGKILLed
    front end then never stopped, and every later SIGTERM was swallowed the same way).
    What happens here only sets a flag.
    """

    def __init__(self, event: Any) -> None:
        self.event = event
        self.here = False

    def set(self) -> None:
        self.here = True  # no lock: safe in a signal handler

    def is_set(self) -> bool:
        return self.here or self.event.is_set()


def _stop_on_signals(event: Any) -> _Stop:
    """SIGTERM and SIGINT end the run cleanly (neutral servo, manifest "interrupted")."""
    stop = _Stop(event)

    def _handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _handler)
    signal.signal(signal.SIGINT, _handler)
    return stop


_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int, stop: _Stop) -> None:
    """Set ``stop`` when process ``parent`` dies (parent-death signal, else polling)."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent:  # the parent died before the signal was armed
        stop.set()
    if armed:
        return

    def poll() -> None:
        while not stop.is_set():
            if os.getppid() != parent:
                stop.set()
                return
            time.sleep(0.2)

    threading.Thread(target=poll, name="parent-watch", daemon=True).start()


def _child(
    section: dict[str, Any],
    run_dir: str,
    duration: float | None,
    seed: int,
    faster_than_real_time: bool,
    scenario: str,
    scenario_text: str | None,
    stop: Any,
    progress: Any,
    record: str | None = None,
    parent: int | None = None,
) -> None:
    stopping = _stop_on_signals(stop)
    if parent is not None:
        _die_with_parent(parent, stopping)
    from vision.tracker import run_tracker

    summary = run_tracker(
        section,
        run_dir,
        faster_than_real_time=faster_than_real_time,
        duration=duration,
        seed=seed,
        scenario=scenario,
        scenario_text=scenario_text,
        progress=_QueueProgress(progress) if progress is not None else None,
        stop=stopping,
        record=record,
    )
    if progress is not None:
        # Never let the exit wait on the queue: a parent that stopped reading (or died)
        # would keep this process alive forever.  The summary is in the manifest too.
        progress.cancel_join_thread()
        if parent is None or os.getppid() == parent:
            try:
                progress.put({"final": True, **summary}, timeout=1.0)
            except queue.Full:
                pass


class TrackerProcess:
    """Handle on a tracker running in another process.

    Attributes:
        run_dir: the run directory the tracker writes.
        process: the ``multiprocessing`` process.
        progress: a queue of progress dicts (the last one has ``final: True``), or None.
    """

    def __init__(self, process: Any, stop: Any, run_dir: Path, progress: Any) -> None:
        self.process, self._stop, self.run_dir, self.progress = process, stop, run_dir, progress
        self.final: dict[str, Any] | None = None  # the final summary, if stop() drained it

    @property
    def pid(self) -> int | None:
        return self.process.pid

    def alive(self) -> bool:
        """Whether the tracker process is still running."""
        return self.process.is_alive()

    def status(self) -> str:
        """The manifest's status now (``running`` until the tracker ends)."""
        try:
            return str(read_manifest(self.run_dir)["status"])
        except (OSError, ValueError, KeyError):
            return "running" if self.alive() else "failed"

    def wait(self, timeout: float | None = None) -> str:
        """Wait up to ``timeout`` seconds (forever if None) and return the final status.

        Returns ``running`` if the tracker is still running when the timeout expires; a
        process that died without closing its manifest counts as ``failed``.
        """
        self.process.join(timeout)
        if self.process.is_alive():
            return "running"
        status = self.status()
        return "failed" if status == "running" else status

    def stop(self, timeout: float = 5.0) -> str:
        """Ask the tracker to stop (servo to neutral, status ``interrupted``) and wait.

        A tracker that does not end within ``timeout`` seconds is terminated.
        """
        self._stop.set()
        deadline = time.monotonic() + timeout
        while self.process.is_alive() and time.monotonic() < deadline:
            self._drain()  # a full queue would keep the child from exiting
            self.process.join(0.05)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout)
        return self.wait(0)

    def _drain(self) -> None:
        """Take what waits in the progress queue, keeping the final summary if it came."""
        if self.progress is None:
            return
        try:
            while True:
                item = self.progress.get_nowait()
                if item.get("final"):
                    self.final = item
        except (queue.Empty, OSError, EOFError, ValueError):
            pass


def check_start(
    cfg: Any, *, faster_than_real_time: bool = False, record: str | Path | None = None
) -> None:
    """Refuse, in the caller and before anything is written, a run that cannot start.

    Args:
        cfg: the run's :class:`~vision.config.VisionConfig`.
        faster_than_real_time: the run is to be simulated.
        record: the ``.mp4`` the frames are to be written to.

    Raises:
        learning.EcosimError: an unknown method or bad parameters; faster than real time
            with a real camera or servo (VisionError); a record path that cannot be written.
    """
    import learning
    from vision.devices import check_simulated_time
    from vision.recording import check_record_path

    learning.make(cfg.method, seed=0, **cfg.params)
    check_simulated_time(cfg, faster_than_real_time)
    if record is not None:
        check_record_path(record)


def spawn_tracker(
    section: dict[str, Any],
    run_dir: str | Path,
    *,
    duration: float | None = None,
    seed: int = 0,
    faster_than_real_time: bool = False,
    scenario: str = "tracker",
    scenario_text: str | None = None,
    progress: bool = False,
    record: str | Path | None = None,
) -> TrackerProcess:
    """Start the tracker as its own OS process; return at once with a handle.

    Args:
        section: the scenario's ``vision:`` mapping (validated in the child; a bad section
            ends the child with a ``failed`` manifest naming the key).
        run_dir: the tracker's run directory; if it already holds another run's manifest
            (as when ``ecosim run`` passes its own), the tracker writes ``run_dir/tracker``.
        duration: seconds to run (the section's ``duration`` when None).
        seed: seed of the run.
        faster_than_real_time: run on a plain SimPy Environment instead.
        scenario: scenario name for the records.
        scenario_text: the scenario file's text for the manifest.
        progress: open a queue of progress counters (``handle.progress``).
        record: write the annotated camera frames to this ``.mp4`` (checked here).
    """
    from vision.config import parse_vision

    parse_vision(section)  # fail fast, in the caller, on a bad section
    if record is not None:
        from vision.recording import check_record_path

        record = str(check_record_path(record).resolve())
    run_dir = _own_dir(Path(run_dir))
    stop = _CTX.Event()
    q = _CTX.Queue(maxsize=1000) if progress else None
    p = _CTX.Process(
        target=_child,
        name="ecosim-tracker",
        args=(
            dict(section or {}),
            str(run_dir),
            duration,
            int(seed),
            bool(faster_than_real_time),
            scenario,
            scenario_text,
            stop,
            q,
            record,
            os.getpid(),
        ),
    )
    p.start()
    return TrackerProcess(p, stop, run_dir, q)


def _own_dir(run_dir: Path) -> Path:
    """``run_dir``, or its ``tracker`` subfolder when it holds another run's manifest."""
    if (run_dir / MANIFEST).exists():
        # Another run's directory (``ecosim run`` passes its own): never overwrite its
        # manifest or ethograms; the tracker's records go in a subfolder.
        run_dir = run_dir / "tracker"
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir
