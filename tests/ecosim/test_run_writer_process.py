"""How the runner starts and waits for its writer process (ecosim.run_writer)."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from ecosim.run_writer import _Forked, _group_signals_blocked


def _child(code: int, seconds: float = 0.0) -> _Forked:
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        time.sleep(seconds)
        os._exit(code)
    return _Forked(pid)


@pytest.fixture(params=["pidfd", "polling"])
def wait_kind(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Both ways of waiting with a timeout: a pidfd, and polling where there is none."""
    if request.param == "polling":
        monkeypatch.delattr(os, "pidfd_open", raising=False)
    elif not hasattr(os, "pidfd_open"):
        pytest.skip("no os.pidfd_open here")
    return request.param


def test_a_forked_writer_is_waited_for_with_or_without_a_timeout(wait_kind: str) -> None:
    """wait() returns the exit code, the same again once reaped; -9 after a kill."""
    assert _child(3, 0.05).wait() == 3
    child = _child(4, 0.05)
    assert child.wait(timeout=30) == 4
    assert (child.wait(), child.wait(timeout=0), child.poll()) == (4, 4, 4)
    child = _child(0, 30)
    child.kill()
    assert child.wait(timeout=30) == -signal.SIGKILL


def test_a_forked_writer_still_running_times_out(wait_kind: str) -> None:
    """TimeoutExpired (for any timeout, even 0 or negative) while it runs; no reaping."""
    child = _child(0, 30)
    try:
        for timeout in (-1.0, 0.0, 0.05):
            with pytest.raises(subprocess.TimeoutExpired, match=f"writer {child.pid}"):
                child.wait(timeout=timeout)
        assert child.returncode is None
    finally:
        child.kill()
        child.wait()


@pytest.mark.parametrize("timeout", [None, 1.0])
def test_a_child_reaped_elsewhere_is_an_error(timeout: float | None) -> None:
    """No such child: ChildProcessError, as from os.waitpid, with or without a timeout."""
    child = _child(0)
    os.waitpid(child.pid, 0)
    with pytest.raises(ChildProcessError):
        child.wait(timeout=timeout)


def test_the_group_signals_are_blocked_while_a_writer_starts() -> None:
    """SIGINT and SIGTERM are blocked inside, and the mask is as before after."""
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    with _group_signals_blocked():
        inside = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    assert {signal.SIGINT, signal.SIGTERM} <= inside
    assert signal.pthread_sigmask(signal.SIG_BLOCK, set()) == before
