"""What writing the run's files costs end to end: storm.yaml with writing on vs off.

Figure (issue 15): ``ecosim run scenarios/storm.yaml`` is at most 3 % slower with its
files written (one Parquet ethogram per episode, the trajectory) than with writing off
(``output.ethograms: false``, ``output.trajectory_interval: 0``), measured end to end.

The two variants run alternately (on, off, off, on, on, off, ...) through the real runner
(``ecosim.run.Run``, writer process as ``ecosim run`` uses it), each in a fresh
interpreter so that neither warms the other's allocator or page cache; the figure is the
median over rounds of (on / off - 1), in wall time and in CPU time of the whole run
(simulation process + writer process).  The machine may be shared: the load average is
printed, and the CPU figure is the one to trust on a busy machine.

Usage:  python bench/bench_write_cost.py [--rounds 6] [--duration 300] [--scenario ...]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def child(scenario: str, duration: float, write: bool) -> dict:
    import resource

    from ecosim.run import Run
    from ecosim.scenario import load, override

    sc = override(load(scenario), duration=duration)
    if not write:
        sc.output.ethograms = False
        sc.output.trajectory_interval = 0.0
    with tempfile.TemporaryDirectory() as d:
        t0, c0 = time.perf_counter(), time.process_time()
        res = Run(sc, out=d).execute()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"status": res.status, "wall": wall, "cpu": cpu,
            "writer_cpu": ch.ru_utime + ch.ru_stime}


def spawn(scenario: str, duration: float, write: bool) -> dict:
    cmd = [sys.executable, __file__, "--child", "1" if write else "0",
           "--scenario", scenario, "--duration", str(duration)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "storm.yaml"))
    ap.add_argument("--child", choices=["0", "1"], help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        print(json.dumps(child(a.scenario, a.duration, a.child == "1")))
        return
    print(f"# write cost  {Path(a.scenario).name}, {a.duration:g} s, {a.rounds} rounds; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    wall, cpu = [], []
    for r in range(a.rounds):
        order = (True, False) if r % 2 == 0 else (False, True)
        got = {w: spawn(a.scenario, a.duration, w) for w in order}
        on, off = got[True], got[False]
        assert on["status"] == off["status"] == "complete", (on, off)
        wall.append(on["wall"] / off["wall"] - 1)
        cpu.append((on["cpu"] + on["writer_cpu"]) / (off["cpu"] + off["writer_cpu"]) - 1)
        print(f"  round {r + 1}: on {on['wall']:.2f} s wall, {on['cpu']:.2f} + "
              f"{on['writer_cpu']:.2f} writer CPU s | off {off['wall']:.2f} s wall, "
              f"{off['cpu']:.2f} + {off['writer_cpu']:.2f} CPU s")
    print(f"write cost, median of {a.rounds}: wall {100 * statistics.median(wall):+.1f} % "
          f"(range {100 * min(wall):+.1f} .. {100 * max(wall):+.1f}), CPU "
          f"{100 * statistics.median(cpu):+.1f} % (range {100 * min(cpu):+.1f} .. "
          f"{100 * max(cpu):+.1f}); target <= 3 %")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
