"""Helpers for the fault tests: real `ecosim` processes in their own process group.

Every process is started with ``start_new_session=True`` so that a test can signal the
whole group (as ``timeout``, systemd or a batch scheduler do) without touching pytest.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def ecosim(*args: str, **kwargs) -> subprocess.Popen:
    """Start ``ecosim ARGS`` in a new session (its own process group), pipes for output."""
    return subprocess.Popen([sys.executable, "-m", "ecosim", *args], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def children(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out.extend(kids)
        todo.extend(kids)
    return out


def group(pgid: int) -> list[int]:
    """Live (non-zombie) processes whose process group is ``pgid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def wait_group_gone(pgid: int, timeout: float = 15.0) -> None:
    """Every process of group ``pgid`` (started with start_new_session) ends in time."""
    wait_for(lambda: not group(pgid), timeout, f"process group {pgid} to end "
             f"(left: {group(pgid)})")


def running(pid: int) -> bool:
    """Whether ``pid`` is alive and not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_for(cond: Callable[[], bool], timeout: float, what: str, *,
             every: float = 0.02) -> None:
    """Poll ``cond`` every ``every`` s; fail the test naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def signal_when(proc: subprocess.Popen, sig: int, cond: Callable[[], bool], timeout: float,
                what: str, *, every: float = 0.02) -> tuple[str, str]:
    """Send ``sig`` to ``proc`` once ``cond`` holds (see :func:`wait_for`); return what it
    wrote, (stdout, stderr), by the time it ended.  ``proc`` is killed if it outlives this."""
    try:
        wait_for(cond, timeout, what, every=every)
        proc.send_signal(sig)
        return proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()


def wait_gone(pids: list[int], timeout: float = 10.0) -> None:
    """Every pid in ``pids`` ends (a zombie counts as ended) within ``timeout`` s."""
    wait_for(lambda: not any(running(p) for p in pids), timeout,
             f"processes {[p for p in pids if running(p)]} to end")


def episode_files(out: Path) -> list[Path]:
    """The ethogram files of the only run under ``out`` (empty while none exists)."""
    runs = [p for p in out.iterdir() if p.is_dir()] if out.exists() else []
    return sorted((runs[0] / "ethograms").glob("episode-*.parquet")) if runs else []


@contextlib.contextmanager
def reaped(proc: subprocess.Popen) -> Iterator[subprocess.Popen]:
    """Kill the whole group of ``proc`` at the end whatever happened (nothing left behind)."""
    try:
        yield proc
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # the group outlives its leader
        with contextlib.suppress(Exception):
            proc.communicate(timeout=10)


def read_pty(fd: int, proc: subprocess.Popen, timeout: float = 120.0) -> bytes:
    """Everything ``proc`` writes to the pseudo-terminal ``fd`` until it closes its end,
    exits, or ``timeout`` seconds pass (whichever is first)."""
    import select

    data = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            data += chunk
        elif proc.poll() is not None:
            break
    return data
