"""How the runner starts and waits for its writer process (ecosim.run_writer)."""

from __future__ import annotations

import signal

from ecosim.run_writer import _group_signals_blocked


def test_the_group_signals_are_blocked_while_a_writer_starts() -> None:
    """SIGINT and SIGTERM are blocked inside, and the mask is as before after."""
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    with _group_signals_blocked():
        inside = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    assert {signal.SIGINT, signal.SIGTERM} <= inside
    assert signal.pthread_sigmask(signal.SIG_BLOCK, set()) == before
