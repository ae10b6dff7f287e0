"""One task of a sweep, as it runs in a worker, and the on-disk status of a run.

Layout of a sweep's output folder::

    OUT/
      sweep.json                   the sweep manifest: every run and its status
      sweep.yaml                   the sweep file as given
      runs/
        <run_id>/                  one task folder per run
          task.json                what the task was (method, params, seed, cell, panels,
                                   config, digest)
          <run directory>/         written by the run kind: manifest.json, ethograms/

A task that raises before its run directory exists gets a ``manifest.json`` of its own in
the task folder, with status ``failed``, the reason and the traceback; one that raises
after leaves its run's manifest ``failed`` with the traceback.  Either way the exception
never leaves the task: the worker returns small metadata and goes on with the next run.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
import traceback
from pathlib import Path
from typing import Any

from ecosim.sweep.kinds import resolve
from learning.records import MANIFEST, Manifest, atomic_write_bytes, strict_json

__all__ = ["TASK_FILE", "execute_task", "run_dir_of", "task_status"]

TASK_FILE = "task.json"


def _manifests(task_dir: Path) -> list[Path]:
    return sorted(task_dir.rglob(MANIFEST))


def task_status(task_dir: str | Path, digest: str) -> str:
    """The status of one task folder.

    ``complete`` if the folder holds a complete run of this exact spec, else the status
    found (``failed``, ``interrupted``, ``running`` = killed) or ``pending``.
    """
    task_dir = Path(task_dir)
    try:
        task = json.loads((task_dir / TASK_FILE).read_text())
    except (OSError, json.JSONDecodeError):
        return "pending"
    if task.get("digest") != digest:
        return "pending"
    statuses = []
    for m in _manifests(task_dir):
        try:
            statuses.append(json.loads(m.read_text()).get("status"))
        except (OSError, json.JSONDecodeError):
            statuses.append("running")
    if not statuses:
        return "running"
    for s in ("failed", "running", "interrupted"):
        if s in statuses:
            return s
    return "complete" if all(s == "complete" for s in statuses) else "pending"


def run_dir_of(task_dir: str | Path) -> Path | None:
    """The run directory inside a task folder (the folder holding its manifest), if any."""
    found = _manifests(Path(task_dir))
    nested = [m.parent for m in found if m.parent != Path(task_dir)]
    return nested[0] if nested else (found[0].parent if found else None)


def _record_failure(task_dir: Path, spec: dict[str, Any], reason: str, tb: str) -> str:
    """Mark the run failed with its traceback; return the run directory."""
    for m in _manifests(task_dir):  # the run kind got as far as creating its run directory
        if m.parent != task_dir:
            data = json.loads(m.read_text())
            data.update(status="failed", reason=reason, traceback=tb)
            atomic_write_bytes(m, strict_json(data, indent=2).encode())
            return str(m.parent)
    manifest = Manifest(task_dir, kind=spec["kind"], method=spec["method"], params=spec["params"],
                        seed=spec["seed"], run_id=spec["run_id"])
    manifest.finish("failed", reason=reason, traceback=tb)
    return str(task_dir)


def execute_task(spec: dict[str, Any], task_dir: str) -> dict[str, Any]:
    """Run one sweep task in this process; never raises for a failing run.

    Args:
        spec: a :class:`ecosim.sweep.plan.RunSpec` as a dict.
        task_dir: the task folder (any previous attempt in it is removed first).

    Returns:
        ``run_id``, ``status``, ``run_dir``, ``seconds``, ``reason``, ``worker`` (host:pid)
        and the run kind's own small metadata: never an ethogram.
    """
    path = Path(task_dir)
    if path.exists():
        shutil.rmtree(path)
    path.mkdir(parents=True)
    task = {k: v for k, v in spec.items()}
    atomic_write_bytes(path / TASK_FILE, strict_json(task, indent=2).encode())
    t0 = time.perf_counter()
    out: dict[str, Any] = {}
    try:
        run = resolve(spec["runner"])
        out = dict(run(spec["config"], path) or {})
        status = out.get("status", "complete")
        reason = out.get("reason")
    except Exception as exc:  # noqa: BLE001  (recorded in the manifest, never raised)
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
        out["run_dir"] = _record_failure(path, spec, reason, traceback.format_exc())
    return {
        **{k: v for k, v in out.items() if isinstance(v, (str, int, float, bool, type(None)))},
        "run_id": spec["run_id"],
        "status": status,
        "reason": reason,
        "seconds": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
