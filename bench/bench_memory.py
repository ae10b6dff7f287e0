"""Does memory stay flat over a long storm.yaml run?

Issue 2 asks that peak memory of a 1-hour simulated storm.yaml run stays flat (no growth
with episodes).  This script runs the real simulation through the real runner (files
written as ``ecosim run`` writes them) and samples, after every episode, the resident set
size (``/proc/self/statm``) and, with ``--tracemalloc``, the Python heap traced by
:mod:`tracemalloc` (slower, but blind to allocator caching).  It fits a line to the
samples after a warm-up and reports the slope per episode and per simulated hour, and
the peak.  The baseline is the run itself: the first and last tenths are compared.

If a full simulated hour takes too long, run a shorter ``--duration`` and read the
extrapolated growth per hour (the slope times episodes per hour); say so when quoting it.
A world that empties says little about memory, so the script also prints how active the
world still is at the end (ethogram rows per episode, bots alive).

``--bots N`` tiles the scenario to N bots as ``bench/bench_ecosim.py`` does (issue 15: peak
of a 10,000-bot run <= 400 MB in all).  The peak of the simulation and its writer process
together is sampled every 0.1 s, both as RSS (each process counts the pages they share:
libraries, and after a fork the runner's memory; from 2,000 bots the writer is a fresh
interpreter, ``ecosim.run_writer.SPAWN_BOTS``) and as PSS (shared pages split between
them, so counted once), with each process's own peak.

    python bench/bench_memory.py [--duration 3600] [--tracemalloc] [--bots N]
                                 [--scenario scenarios/storm.yaml]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np

from ecosim.run import Run
from ecosim.scenario import load, override

ROOT = Path(__file__).resolve().parents[1]
PAGE = os.sysconf("SC_PAGE_SIZE")
sys.path.insert(0, str(ROOT / "bench"))

from bench_ecosim import _children, _smaps, tiled  # noqa: E402  (bench/ is not a package)


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * PAGE / 2**20


def slope(y: list[float], skip: float = 0.1) -> tuple[float, float]:
    """Least-squares slope per sample after the first ``skip`` fraction, and its std error."""
    y = np.asarray(y, dtype=float)
    y = y[int(len(y) * skip):]
    if len(y) < 3:
        return float("nan"), float("nan")
    x = np.arange(len(y), dtype=float)
    (b, _a), cov = np.polyfit(x, y, 1, cov=True)
    return float(b), float(np.sqrt(cov[0, 0]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "storm.yaml"))
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--tracemalloc", action="store_true", help="also trace the Python heap")
    ap.add_argument("--bots", type=int, default=None, help="tile the scenario to N bots")
    args = ap.parse_args()

    sc = load(args.scenario)
    if args.bots:
        sc = tiled(sc, args.bots)
    sc = override(sc, duration=args.duration)
    rss: list[float] = []
    heap: list[float] = []
    ends: list[float] = []
    if args.tracemalloc:
        tracemalloc.start()

    def sample(ep) -> None:
        rss.append(rss_mb())
        ends.append(ep.end)
        if args.tracemalloc:
            heap.append(tracemalloc.get_traced_memory()[0] / 2**20)

    print(f"scenario {sc.name}: {sc.bots.count} bots, "
          f"{sc.duration:g} sim s; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; start RSS {rss_mb():.1f} MB")
    peak = {"Pss": 0.0, "Rss": 0.0}
    own = {"simulation": 0.0, "writer": 0.0}  # each process's peak RSS
    done = threading.Event()

    def sample_both() -> None:  # this process + its children (the writer), every 0.1 s
        while not done.wait(0.1):
            pids = [os.getpid(), *_children(os.getpid())]
            for field in peak:
                peak[field] = max(peak[field], sum(_smaps(p, field) for p in pids) / 1024)
            own["simulation"] = max(own["simulation"], _smaps(pids[0], "Rss") / 1024)
            own["writer"] = max([own["writer"], *(_smaps(p, "Rss") / 1024 for p in pids[1:])])

    sampler = threading.Thread(target=sample_both, daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        result = Run(sc, out=tmp, on_episode=sample).execute()
    wall = time.perf_counter() - t0
    done.set()
    sampler.join()
    n = len(rss)
    per_hour = n / max(result.sim_time, 1e-9) * 3600.0
    print(f"run {result.status}: {n} episodes over {result.sim_time:.0f} sim s in {wall:.0f} s "
          f"wall ({result.speed:.1f} sim s/wall s); load average {os.getloadavg()[0]:.2f}")
    print(f"peak of simulation + writer together: PSS {peak['Pss']:.0f} MB (shared pages once), "
          f"RSS {peak['Rss']:.0f} MB (shared pages in each); each one's peak RSS: simulation "
          f"{own['simulation']:.0f} MB, writer {own['writer']:.0f} MB; target <= 400 MB")
    if n < 10:
        print("too few episodes to fit a slope")
        return
    tenth = max(n // 10, 1)
    b, se = slope(rss)
    print(f"RSS: first tenth mean {np.mean(rss[:tenth]):.1f} MB, last tenth mean "
          f"{np.mean(rss[-tenth:]):.1f} MB, peak {max(rss):.1f} MB "
          f"(ru_maxrss {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.1f} MB)")
    rows = [e.rows for e in result.episodes]
    print(f"activity: ethogram rows per episode first tenth {np.mean(rows[:tenth]):.0f}, last "
          f"tenth {np.mean(rows[-tenth:]):.0f}; bots alive at the end "
          f"{result.stats.get('bots_alive')}, lost {result.stats.get('bots_lost')}")
    print(f"RSS slope after warm-up: {1024 * b:+.3f} ± {1024 * se:.3f} KB per episode "
          f"= {b * per_hour:+.2f} MB per simulated hour ({per_hour:.0f} episodes/h)")
    if heap:
        hb, hse = slope(heap)
        print(f"traced Python heap: first tenth {np.mean(heap[:tenth]):.2f} MB, last tenth "
              f"{np.mean(heap[-tenth:]):.2f} MB; slope {1024 * hb:+.3f} ± {1024 * hse:.3f} KB per "
              f"episode = {hb * per_hour:+.2f} MB per simulated hour")
        tracemalloc.stop()


if __name__ == "__main__":
    main()
