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

With ``--instructions`` it counts instead (valgrind callgrind, one run per variant):
the simulation process's instructions with writing on vs off, i.e. what writing costs
the process whose time is the run's wall time, a figure the machine's load does not
move (the writer process runs beside it, on another core when one is free; the kernel's
share, fsync included, is not counted).  Slow: a 60 s run takes minutes under valgrind.

Usage:  python bench/bench_write_cost.py [--rounds 6] [--duration 300] [--scenario ...]
        python bench/bench_write_cost.py --instructions [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import os
import re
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


def instructions(scenario: str, duration: float, write: bool) -> int:
    """Instructions of the simulation process (callgrind's count for its own pid)."""
    cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
           __file__, "--child", "1" if write else "0", "--scenario", scenario,
           "--duration", str(duration)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONHASHSEED": "0"})
    out, err = proc.communicate()
    if proc.returncode:
        raise RuntimeError(err[-2000:])
    if json.loads(out.strip().splitlines()[-1])["status"] != "complete":
        raise SystemExit(f"the run did not complete: {out}")
    # the writer is forked (it inherits the counts so far): only the runner's own pid
    found = re.findall(rf"=={proc.pid}== Collected\s*:\s*(\d+)", err)
    if not found:
        raise SystemExit(f"no callgrind count for pid {proc.pid}:\n{err[-2000:]}")
    return int(found[0])


def count_main(a: argparse.Namespace) -> None:
    print(f"# write cost in instructions of the simulation process  {Path(a.scenario).name}, "
          f"{a.duration:g} s; load average {os.getloadavg()[0]:.2f} (does not matter here)")
    on = instructions(a.scenario, a.duration, True)
    off = instructions(a.scenario, a.duration, False)
    print(f"  on {on:,}  off {off:,}  ->  writing costs the simulation process "
          f"{100 * (on / off - 1):+.2f} % (end to end, imports included); target <= 3 %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "storm.yaml"))
    ap.add_argument("--instructions", action="store_true",
                    help="count the simulation process's instructions (valgrind) instead")
    ap.add_argument("--child", choices=["0", "1"], help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        print(json.dumps(child(a.scenario, a.duration, a.child == "1")))
        return
    if a.instructions:
        count_main(a)
        return
    print(f"# write cost  {Path(a.scenario).name}, {a.duration:g} s, {a.rounds} rounds; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    wall, cpu = [], []
    for r in range(a.rounds):
        order = (True, False) if r % 2 == 0 else (False, True)
        got = {w: spawn(a.scenario, a.duration, w) for w in order}
        on, off = got[True], got[False]
        if not on["status"] == off["status"] == "complete":
            raise SystemExit(f"a run did not complete: {on} {off}")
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
