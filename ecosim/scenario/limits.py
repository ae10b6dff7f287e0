"""Resource limits checked before a run starts: a scenario that cannot fit is refused.

The schema bounds every field; some combinations are still too big for the machine at
hand (ten million bots fit the schema, not every laptop).  :func:`memory_problems`
estimates the memory a run needs from its populations and compares it with the memory
available now, so such a run is refused up front with the figures instead of failing
(or swapping) after minutes.
"""

from __future__ import annotations

import os

from ecosim.scenario.schema import Scenario
from ecosim.scenario.yamlpos import Located, Problem

__all__ = ["BYTES_PER_ADVERSARY", "BYTES_PER_BOT", "available_memory", "estimate_bytes",
           "memory_problems"]

#: Resident bytes a bot costs while a run is built and simulated (measured: ~1 kB at
#: 20 000 bots, rounded up for swarms, controllers and the trajectory buffer).
BYTES_PER_BOT = 2048
BYTES_PER_ADVERSARY = 1024
#: Fraction of the available memory a run may plan to use.
SHARE = 0.8


def available_memory() -> int | None:
    """Bytes of memory available now (MemAvailable on Linux), or None when unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def estimate_bytes(sc: Scenario) -> int:
    """Memory the populations of ``sc`` need: the bots at the start and those expected to arrive."""
    bots = sc.bots.count + sc.bots.arrival_rate * sc.duration
    adversaries = sum(a.count for a in sc.adversaries)
    return int(bots * BYTES_PER_BOT + adversaries * BYTES_PER_ADVERSARY)


def _gib(n: float) -> str:
    return f"{n / 2**30:.2f} GiB" if n >= 2**30 else f"{n / 2**20:.0f} MiB"


def memory_problems(sc: Scenario, located: Located | None = None,
                    available: int | None = None) -> list[Problem]:
    """A problem at ``bots.count`` when the run would not fit in memory, else none."""
    need = estimate_bytes(sc)
    have = available_memory() if available is None else available
    if have is None or need <= SHARE * have:
        return []
    path = ("bots", "arrival_rate") if sc.bots.arrival_rate * sc.duration > sc.bots.count \
        else ("bots", "count")
    mark = located.mark(path) if located is not None else None
    from ecosim.scenario.yamlpos import Mark

    return [Problem(mark or Mark(1, 1), path,
                    f"the run would need about {_gib(need)} of memory "
                    f"({BYTES_PER_BOT} B a bot) but {_gib(have)} is available; "
                    f"refused before it starts")]
