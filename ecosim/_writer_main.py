"""Entry point of the run's writer process: ``python -m ecosim._writer_main FD``.

The runner starts this in a fresh interpreter (:class:`ecosim.run_writer.RunWriter`), so
the writer holds none of the simulation's memory (a forked writer shared ~150 MB with it
and, counted in each process's RSS, doubled it).  It imports only what writing needs:
numpy, pyarrow and ``learning.records`` (``learning`` imports its methods, which bring
pandas and scipy, ~50 MB and 0.3 s of CPU, only when ``learning.make`` first needs
them); and pandas is made unimportable, for pyarrow imports it the first time it builds
an array, to see whether that is a DataFrame (the writer never makes one).  ``FD`` is
the writer's end of the runner's socket pair.
"""

from __future__ import annotations

import os
import signal
import sys


#: The signals a process group gets from Ctrl-C, ``timeout`` or a batch scheduler; the
#: runner blocks them while it starts us (:mod:`ecosim.run_writer` takes them from here,
#: where they are at hand before the writer's imports, and cost none).
GROUP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


def ignore_group_signals() -> None:
    """The :data:`GROUP_SIGNALS` are the runner's to handle (Ctrl-C, ``timeout`` and batch
    schedulers signal the whole process group): the runner started us with them blocked,
    so none can arrive before they are ignored here."""
    for sig in GROUP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, GROUP_SIGNALS)


class _NoPandas:
    """An import finder that refuses pandas (pyarrow then knows it has none)."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("the run's writer process does without pandas")


def main() -> None:
    ignore_group_signals()
    sys.meta_path.insert(0, _NoPandas())
    from ecosim.run_writer import child_main

    child_main(int(sys.argv[1]))
    # every file is closed and the runner told: skip the interpreter's tear-down (~0.1 s
    # of freeing modules and Arrow's pools), which the runner would wait for
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
