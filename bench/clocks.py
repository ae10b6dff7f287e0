"""The clock a benchmark times with, and the command line that chooses it.

``--clock wall`` (the default) times with :func:`time.perf_counter`; ``--clock cpu`` with
this process's CPU time, less sensitive to other processes on a shared machine.  The
scripts import this module from beside them (a script's folder is on ``sys.path``).
"""

from __future__ import annotations

import argparse
import time

CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def parser(doc: str) -> argparse.ArgumentParser:
    """A parser described by the first line of ``doc``, with ``--clock`` and ``--repeats``."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--clock", choices=tuple(CLOCKS), default="wall",
                    help="wall: perf_counter; cpu: this process's CPU time (less sensitive to "
                         "other processes on a shared machine)")
    ap.add_argument("--repeats", type=int, default=5)
    return ap
