"""Running a sweep on Dask distributed: a local cluster, or an existing one by address.

Without an address a :class:`distributed.LocalCluster` is started with one single-threaded
worker *process* per core (the simulations are pure Python and CPU-bound, so threads would
share one interpreter lock) and no dashboard unless asked.  With an address the client
connects to that scheduler and uses its workers as they are.

Each run is one Dask task (:func:`ecosim.sweep.task.execute_task`); it writes its own run
directory, and only a small dict of metadata travels back.  Runs already complete on disk
(same configuration digest) are skipped, so re-running a sweep after a crash or Ctrl-C
redoes only the runs that were interrupted, failed or never started.  A run that raises
is recorded as failed and the others go on; a worker process that dies is replaced and
its task retried elsewhere by the scheduler (``distributed.scheduler.allowed-failures``,
3 by default), after which the run is recorded as failed.

The output folder must be one path that the client and every worker can read and write
(on several machines: a shared filesystem), since workers write the runs and the client
reads their status.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import select
import socket
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ecosim.sweep.plan import Plan, RunSpec
from ecosim.sweep.task import execute_task, run_dir_of, task_status
from learning.errors import EcosimError
from learning.records import atomic_write_bytes, strict_json, utc_now

__all__ = ["CONNECT_TIMEOUT", "SWEEP_MANIFEST", "SchedulerError", "SweepResult",
           "local_cluster", "read_sweep_manifest", "run_sweep"]

SWEEP_MANIFEST = "sweep.json"
RUNS_DIR = "runs"
#: Seconds to reach a scheduler given by address (``--connect-timeout``).
CONNECT_TIMEOUT = 5.0


class SchedulerError(EcosimError):
    """The Dask scheduler given by address is malformed, unreachable or not a scheduler."""


def _now() -> str:
    return utc_now().isoformat(timespec="seconds")


@dataclass
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        out: the sweep's output folder.
        total: runs in the sweep.
        skipped: runs already complete before this call.
        complete: runs complete now (skipped ones included).
        failed: runs that failed in this call.
        seconds: wall-clock time of this call.
        runs: the sweep manifest's run entries.
    """

    out: Path
    total: int
    skipped: int
    complete: int
    failed: int
    seconds: float
    runs: list[dict[str, Any]] = field(default_factory=list)


def read_sweep_manifest(out: str | Path) -> dict[str, Any]:
    """The ``sweep.json`` of a sweep's output folder."""
    return json.loads((Path(out) / SWEEP_MANIFEST).read_text())


#: Most of the client's time that rewriting ``sweep.json`` may take while runs complete
#: (its runs list, JSON with indents, and two fsyncs: ~0.15 s a write at 200 runs on this
#: loaded machine, which took a third of the client's time for 200 short runs).
MANIFEST_SHARE = 0.1


class _Manifest:
    """``sweep.json``, rewritten atomically (at most every ``interval`` s, less often when a
    write takes more than :data:`MANIFEST_SHARE` of that, and at the end).

    The first write also writes ``sweep.yaml`` (the sweep file as given).  With ``now``
    false nothing is written until :meth:`write` is called: a sweep with runs to do
    writes both once its tasks are submitted, while the workers already run them.
    """

    def __init__(self, out: Path, plan: Plan, entries: list[dict[str, Any]], scheduler: str,
                 interval: float = 0.5, *, now: bool = True) -> None:
        self.path = out / SWEEP_MANIFEST
        self._plan: tuple[Path, bytes] | None = (out / "sweep.yaml", plan.text.encode())
        sw = plan.sweep
        self.data: dict[str, Any] = {
            "name": sw.name, "description": sw.description, "kind": sw.kind,
            "file": None if plan.path is None else str(plan.path), "grid": sw.grid,
            "methods": {n: (m.label or n.upper()) for n, m in sw.methods.items()},
            "figures": sw.figures, "reward_range": list(sw.reward_range),
            "seeds": sw.seed_list(), "scheduler": scheduler, "started": _now(), "updated": None,
            "status": "running", "counts": {}, "runs": entries,
        }
        self.interval = interval
        self._last = 0.0
        self._pause = interval  # seconds from one unforced write to the next
        if now:
            self.write(force=True)

    def write(self, *, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self._pause:
            return
        counts: dict[str, int] = {}
        for e in self.data["runs"]:
            counts[e["status"]] = counts.get(e["status"], 0) + 1
        self.data["counts"] = counts
        self.data["updated"] = _now()
        if self._plan is not None:
            atomic_write_bytes(*self._plan)
            self._plan = None
        atomic_write_bytes(self.path, strict_json(self.data, indent=2).encode())
        self._last = time.monotonic()
        self._pause = max(self.interval, (self._last - now) / MANIFEST_SHARE)


def _progress(enabled: bool):
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        SpinnerColumn(), TextColumn("[bold]{task.description}"), BarColumn(),
        TextColumn("{task.fields[done]} done · {task.fields[failed]} failed · "
                   "{task.fields[left]} remaining"),
        TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
        console=Console(stderr=True), disable=not enabled, transient=False,
    )


def local_cluster(workers: int | None = None, dashboard: str | None = None):
    """A LocalCluster as sweeps need it: ``workers`` single-threaded worker processes.

    Runs in a sweep write their files in the worker itself (``Run(writer="inline")``), so
    workers start no processes of their own and Dask's defaults (daemonic workers under a
    nanny, which restarts a worker that dies) are kept.
    """
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    # No dashboard unless asked; the scheduler's small HTTP server (health, metrics) then
    # takes a free port instead of 8787, so several sweeps never collide.
    quiet_http = {} if dashboard else {"dashboard": False, "dashboard_address": ":0"}
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                        dashboard_address=dashboard, silence_logs=logging.ERROR,
                        scheduler_kwargs=quiet_http)


def _probe(address: str, timeout: float) -> None:
    """Check that ``address`` names a Dask scheduler that answers within ``timeout`` s.

    A scheduler sends its handshake as soon as a connection is accepted; anything else
    (an HTTP server waits for a request) would leave the client waiting far beyond its
    timeout, so a TCP address is tried by hand first.
    """
    from distributed.comm import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc)
    except (ValueError, TypeError) as exc:
        raise SchedulerError(f"--scheduler {address!r}: not a scheduler address ({exc}); "
                             "expected tcp://HOST:PORT") from None
    if scheme != "tcp":
        return  # tls://, ucx://, inproc://: the client's own timeout applies
    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout)
    except OSError as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address} within "
                             f"{timeout:g} s: {exc.strerror or exc}") from None
    with sock:
        ready, _, _ = select.select([sock], [], [], timeout)
        first = sock.recv(64) if ready else b""
    if not first:
        raise SchedulerError(
            f"{address} accepted the connection but sent no Dask handshake within {timeout:g} s "
            "(is it a Dask scheduler? an HTTP server, for one, is not)")


def _client(scheduler: str | None, workers: int | None, dashboard: str | None,
            connect_timeout: float = CONNECT_TIMEOUT):
    from distributed import Client

    if scheduler:
        _probe(scheduler, connect_timeout)
        try:
            return Client(scheduler, timeout=f"{connect_timeout}s"), None
        except (OSError, ValueError, TimeoutError) as exc:
            raise SchedulerError(f"cannot connect to the Dask scheduler at {scheduler}: "
                                 f"{exc}") from None
    cluster = local_cluster(workers, dashboard)
    return Client(cluster), cluster


def run_sweep(
    plan: Plan,
    out: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    dashboard: str | None = None,
    progress: bool = True,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> SweepResult:
    """Run every run of ``plan`` that is not complete yet; write the sweep manifest.

    Args:
        plan: the expanded sweep (:func:`ecosim.sweep.load_plan`).
        out: output folder (default: the sweep's ``out`` or ``runs/sweeps/<name>``).
        scheduler: address of a running Dask scheduler (``tcp://host:8786``); default: start
            a local cluster.
        workers: worker processes of the local cluster (default: one per core).
        dashboard: address of the local cluster's dashboard (e.g. ``:8787``); default none.
        progress: show a progress bar on stderr.
        connect_timeout: seconds to reach ``scheduler`` before giving up.

    Returns:
        A :class:`SweepResult`; ``sweep.json`` in ``out`` lists every run and its status.

    Raises:
        SchedulerError: ``scheduler`` is malformed, unreachable or not a Dask scheduler
            (``sweep.json`` then says ``failed`` with the reason).
    """
    t0 = time.perf_counter()
    out = Path(out) if out is not None else plan.sweep.output_dir()
    entries, todo = _survey(plan, out)
    manifest = _Manifest(out, plan, entries, scheduler or "local", now=not todo)
    failed = 0
    if todo:
        client, cluster = _connect(manifest, scheduler, workers, dashboard, connect_timeout)
        try:
            failed = _run_on(client, plan.sweep.name, todo, manifest, out,
                             local=scheduler is None, progress=progress)
        finally:
            with _closed_comms_quiet():
                client.close()
                if cluster is not None:
                    cluster.close()
    complete = sum(e["status"] == "complete" for e in entries)
    manifest.data["status"] = "complete" if complete == len(entries) else "incomplete"
    manifest.data["ended"] = _now()
    manifest.write(force=True)
    return SweepResult(out, len(entries), len(entries) - len(todo), complete, failed,
                       time.perf_counter() - t0, entries)


_Todo = tuple[RunSpec, dict[str, Any], Path]


@contextlib.contextmanager
def _closed_comms_quiet():
    """While the client closes, keep its loop from printing tracebacks of closed comms.

    A run that ends just as the sweep is interrupted (Ctrl-C, SIGTERM) still has its result
    being fetched by ``as_completed``'s background task; closing the client closes that
    task's connection, and tornado logs the task's ``CommClosedError`` with a traceback
    (dask/distributed#7331), about one interruption in ten on a loaded machine.  The client
    is being closed on purpose, so a closed comm is expected and nothing is lost: the run's
    own folder is complete, and the next sweep finds it.
    """
    from distributed.comm.core import CommClosedError

    def quiet(record: logging.LogRecord) -> bool:  # False: drop the record
        return not (record.exc_info and isinstance(record.exc_info[1], CommClosedError))

    log = logging.getLogger("tornado.application")
    log.addFilter(quiet)
    try:
        yield
    finally:
        log.removeFilter(quiet)


def _survey(plan: Plan, out: Path) -> tuple[list[dict[str, Any]], list[_Todo]]:
    """Every run's manifest entry, and the runs not complete on disk (to do)."""
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    todo: list[_Todo] = []
    for spec in plan.runs:
        task_dir = out / RUNS_DIR / spec.run_id
        status = task_status(task_dir, spec.digest)
        entry = {"run_id": spec.run_id, "method": spec.method, "label": spec.label,
                 "params": spec.params, "seed": spec.seed, "cell": spec.cell,
                 "panels": spec.panels, "dir": f"{RUNS_DIR}/{spec.run_id}",
                 "status": "complete" if status == "complete" else "pending",
                 "previous": None if status in ("complete", "pending") else status}
        if status == "complete":
            found = run_dir_of(task_dir)
            entry["run_dir"] = os.path.relpath(found, out) if found else entry["dir"]
        else:
            todo.append((spec, entry, task_dir))
        entries.append(entry)
    return entries, todo


def _connect(manifest: _Manifest, scheduler: str | None, workers: int | None,
             dashboard: str | None, connect_timeout: float):
    """A client (and the local cluster it started, or None); a refusal is recorded
    (``failed``), and so is a Ctrl-C while the cluster starts (``interrupted``)."""
    try:
        return _client(scheduler, workers, dashboard, connect_timeout)
    except SchedulerError as exc:
        manifest.data.update(status="failed", reason=str(exc), ended=_now())
        manifest.write(force=True)
        raise
    except BaseException:
        manifest.data["status"] = "interrupted"
        manifest.write(force=True)
        raise


def _run_on(client: Any, name: str, todo: list[_Todo], manifest: _Manifest, out: Path, *,
            local: bool, progress: bool) -> int:
    """Submit the runs to do, record each as it ends; return how many failed.

    Any exception (Ctrl-C, a lost scheduler) leaves the manifest ``interrupted`` with the
    runs not started back at ``pending``, and is re-raised.
    """
    from ecosim.sweep.shipping import ship_to_workers

    futures: dict[Any, dict[str, Any]] = {}
    try:
        shipped = ship_to_workers(client, {spec.method for spec, _, _ in todo})
        if shipped:
            manifest.data["shipped_modules"] = shipped
        if local:
            n_workers = len(client.scheduler_info()["workers"])
            manifest.data["scheduler"] = f"local ({n_workers} workers)"
        with _progress(progress) as bar:
            task = bar.add_task(name, total=len(todo), done=0, failed=0, left=len(todo))
            futures = _submit(client, todo)
            manifest.write(force=True)  # the first write, while the workers start the runs
            return _collect(futures, out, manifest,
                            lambda done, failed: bar.update(task, advance=1, done=done - failed,
                                                            failed=failed, left=len(todo) - done))
    except BaseException:
        for entry in futures.values():  # closing the client releases their tasks
            if entry["status"] == "queued":
                entry["status"] = "pending"
        manifest.data["status"] = "interrupted"
        manifest.write(force=True)
        raise


def _submit(client: Any, todo: list[_Todo]) -> dict[Any, dict[str, Any]]:
    """One Dask task per run (its manifest entry ``queued``): future -> entry.

    All in one ``client.map``, i.e. one graph sent to the scheduler: a ``submit`` per run
    cost the client ~2 ms of CPU a run (a message each), beside the workers' runs.
    """
    token = uuid.uuid4().hex[:8]  # this call's keys, unlike any earlier call's
    # absolute paths (a remote worker's working directory is not ours), each folder of
    # task folders resolved once
    folders = {p: str(p.resolve()) for p in {d.parent for _, _, d in todo}}
    futs = client.map(execute_task, [spec.to_dict() for spec, _, _ in todo],
                      [os.path.join(folders[d.parent], d.name) for _, _, d in todo],
                      key=[f"{spec.run_id}-{token}" for spec, _, _ in todo], pure=False)
    futures = {}
    for fut, (_, entry, _) in zip(futs, todo):
        futures[fut] = entry
        entry["status"] = "queued"  # submitted; the cluster decides when it runs
    return futures


def _collect(futures: dict[Any, dict[str, Any]], out: Path, manifest: _Manifest,
             advance: Any) -> int:
    """Record each run as its task ends (results come with the completions, no extra
    round trip per run); return how many failed."""
    from distributed import as_completed

    failed = 0
    done = 0
    pending = list(futures)
    # on our client's event loop: as_completed takes the *default* client's, and when the
    # caller has a client of its own open (a notebook watching the dashboard), that one's
    # loop noticed our completions seconds late (2.5-4.5 s a sweep of 8 runs, here)
    loop = pending[0].client.loop if pending else None
    for fut, got in as_completed(pending, loop=loop, with_results=True, raise_errors=False):
        entry = futures[fut]
        if fut.status == "error" or isinstance(got, BaseException):
            # KilledWorker after the retries, a lost cluster: the task's own error
            exc = got[1] if isinstance(got, tuple) else got
            got = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
        entry.update(status=got.get("status", "failed"), reason=got.get("reason"),
                     seconds=got.get("seconds"), worker=got.get("worker"))
        if got.get("run_dir"):
            entry["run_dir"] = os.path.relpath(got["run_dir"], out)
        done += 1
        failed += entry["status"] != "complete"
        advance(done, failed)
        manifest.write()
        fut.release()
    return failed
