"""What writing the run's files costs end to end: storm.yaml with writing on vs off.

Figure (issue 15): ``ecosim run scenarios/storm.yaml`` is at most 3 % slower with its
files written (one Parquet ethogram per episode, the trajectory) than with writing off
(``output.ethograms: false``, ``output.trajectory_interval: 0``), measured end to end.

The two variants run alternately (on, off, off, on, on, off, ...) through the real runner
(``ecosim.run.Run``, writer process as ``ecosim run`` uses it), each in a fresh
interpreter so that neither warms the other's allocator or page cache; the figure is the
median over rounds of (on / off - 1), in wall time and in CPU time of the whole run
(simulation process + writer process), with a 95 % bootstrap interval of that median.
The machine may be shared: the load average is printed, and the CPU figure is the one to
trust on a busy machine.

With ``--instructions`` it counts instead (valgrind callgrind, one run per variant):
the simulation process's instructions with writing on vs off, i.e. what writing costs
the process whose time is the run's wall time, a figure the machine's load does not
move (the writer process runs beside it, on another core when one is free; the kernel's
share, fsync included, is not counted); and the forked writer's (storm.yaml has fewer
than ``run_writer.SPAWN_BOTS`` bots), so that both together give the CPU figure without
the load's noise.  Slow: a 60 s run takes minutes under valgrind.

Why the wall figure is noisy here: the writer runs at niceness 10 beside the simulation.
On an idle machine with a free core its work overlaps the simulation's and the run's
wall time grows only by the simulation's own extra work and the last commit it waits
for; on a 2-core machine that other jobs load, its CPU is taken from whichever process
shares its core, often the simulation, and the others' load moves each run's wall time
by tens of per cent.  So the wall median needs many rounds, and the CPU and instruction
figures are the ones that compare two versions.

With ``--command`` it times instead the whole command, ``ecosim run scenarios/storm.yaml``
as a user types it (interpreter start, imports, the run, the summary and summary.png),
with ``--set output.ethograms=false --set output.trajectory_interval=0`` for "off": the
same writing costs a smaller share of that, since start-up and the picture cost the same
either way.  The runner's figure above is the one the issue's target is held to.

Usage:  python bench/bench_write_cost.py [--rounds 6] [--duration 300] [--scenario ...]
        python bench/bench_write_cost.py --instructions [--duration 60]
        python bench/bench_write_cost.py --command [--rounds 10]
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

    from ecosim import run_writer
    from ecosim.run import Run
    from ecosim.scenario import load, override

    sc = override(load(scenario), duration=duration)
    if not write:
        sc.output.ethograms = False
        sc.output.trajectory_interval = 0.0
    waited = _time_close(run_writer.RunWriter)
    with tempfile.TemporaryDirectory() as d:
        t0, c0 = time.perf_counter(), time.process_time()
        res = Run(sc, out=d).execute()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"status": res.status, "wall": wall, "cpu": cpu,
            "writer_cpu": ch.ru_utime + ch.ru_stime, "sends": res.write_time,
            "close_wait": sum(waited)}


def _time_close(cls: type) -> list[float]:
    """Wall seconds the runner waits in ``cls.close`` (for the writer's last commit)."""
    waited: list[float] = []
    close = cls.close

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return close(self, *args, **kwargs)
        finally:
            waited.append(time.perf_counter() - t0)

    cls.close = timed
    return waited


def spawn(scenario: str, duration: float, write: bool) -> dict:
    cmd = [sys.executable, __file__, "--child", "1" if write else "0",
           "--scenario", scenario, "--duration", str(duration)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def interleaved(rounds: int, measure) -> list[tuple[dict, dict]]:
    """``rounds`` pairs (on, off) of ``measure(write)``, alternating which goes first (on,
    off, off, on, ...), so that neither always runs on a machine the other warmed."""
    pairs = []
    for r in range(rounds):
        order = (True, False) if r % 2 == 0 else (False, True)
        got = {w: measure(w) for w in order}
        pairs.append((got[True], got[False]))
    return pairs


def spread(values: list[float], digits: int = 1) -> str:
    """A list of fractions as "median % (range low .. high; 95 % interval of the median)"."""
    lo, hi = median_interval(values)
    return (f"{100 * statistics.median(values):+.{digits}f} % (range "
            f"{100 * min(values):+.{digits}f} .. {100 * max(values):+.{digits}f}; "
            f"median's 95 % interval {100 * lo:+.{digits}f} .. {100 * hi:+.{digits}f})")


def median_interval(values: list[float], resamples: int = 10_000) -> tuple[float, float]:
    """A 95 % bootstrap interval of the median of ``values`` (percentile method, fixed
    seed): the target holds as measured only when the interval's top is within it, since
    single rounds on a shared machine swing by tens of per cent."""
    import numpy as np

    v = np.asarray(values, float)
    draws = np.random.default_rng(0).integers(0, len(v), (resamples, len(v)))
    lo, hi = np.percentile(np.median(v[draws], axis=1), [2.5, 97.5])
    return float(lo), float(hi)


def command(scenario: str, duration: float, write: bool) -> dict:
    """``ecosim run`` as a user runs it, in a fresh process: wall and CPU seconds (it and
    its children, the writer among them)."""
    off = [] if write else ["--set", "output.ethograms=false",
                            "--set", "output.trajectory_interval=0"]
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "ecosim", "run", scenario, "--out", d, "-q",
               "--duration", str(duration), *off]
        before = os.times()
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        after = os.times()
    if res.returncode:
        raise SystemExit(f"ecosim run failed:\n{res.stderr[-2000:]}")
    cpu = (after.children_user - before.children_user
           + after.children_system - before.children_system)
    return {"wall": wall, "cpu": cpu}


def command_main(a: argparse.Namespace) -> None:
    print(f"# write cost of the whole command  ecosim run {Path(a.scenario).name} "
          f"--duration {a.duration:g}, {a.rounds} rounds; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    wall, cpu = [], []
    for r, (on, off) in enumerate(interleaved(a.rounds,
                                              lambda w: command(a.scenario, a.duration, w))):
        wall.append(on["wall"] / off["wall"] - 1)
        cpu.append(on["cpu"] / off["cpu"] - 1)
        print(f"  round {r + 1}: on {on['wall']:.2f} s wall, {on['cpu']:.2f} CPU s | off "
              f"{off['wall']:.2f} s wall, {off['cpu']:.2f} CPU s")
    print(f"whole command, median of {a.rounds}: wall {spread(wall)}, CPU {spread(cpu)}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


def instructions(scenario: str, duration: float, write: bool) -> tuple[int, int]:
    """Instructions of the simulation process and of its forked writer (callgrind's
    counts for each pid; the writer's includes the runner's up to the fork)."""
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
    counts = {int(pid): int(n) for pid, n in re.findall(r"==(\d+)== Collected\s*:\s*(\d+)", err)}
    if proc.pid not in counts or len(counts) != 2:
        raise SystemExit(f"expected the counts of the runner (pid {proc.pid}) and of its "
                         f"forked writer:\n{err[-2000:]}")
    writer = next(n for pid, n in counts.items() if pid != proc.pid)
    return counts[proc.pid], writer


def count_main(a: argparse.Namespace) -> None:
    print(f"# write cost in instructions of the simulation process  {Path(a.scenario).name}, "
          f"{a.duration:g} s; load average {os.getloadavg()[0]:.2f} (does not matter here)")
    on, writer_on = instructions(a.scenario, a.duration, True)
    off, writer_off = instructions(a.scenario, a.duration, False)
    # the forked writer's count starts from the runner's at the fork, the same either way:
    # with writing off it has nothing to do, so the difference is what writing costs it
    writes = writer_on - writer_off
    print(f"  simulation process: on {on:,}  off {off:,}  ->  writing costs it "
          f"{100 * (on / off - 1):+.2f} % (end to end, imports included); target <= 3 %")
    print(f"  writer process: {writes:,} more with writing on, {100 * writes / off:.2f} % of "
          f"the simulation's; both processes {100 * ((on + writes) / off - 1):+.2f} % "
          f"(the CPU figure; the kernel's share, fsync included, is not counted)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "storm.yaml"))
    ap.add_argument("--instructions", action="store_true",
                    help="count the simulation process's instructions (valgrind) instead")
    ap.add_argument("--command", action="store_true",
                    help="time the whole `ecosim run` command instead of the runner")
    ap.add_argument("--child", choices=["0", "1"], help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        print(json.dumps(child(a.scenario, a.duration, a.child == "1")))
        return
    if a.instructions:
        count_main(a)
        return
    if a.command:
        command_main(a)
        return
    print(f"# write cost  {Path(a.scenario).name}, {a.duration:g} s, {a.rounds} rounds; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    wall, cpu, runner = [], [], []
    for r, (on, off) in enumerate(interleaved(a.rounds,
                                              lambda w: spawn(a.scenario, a.duration, w))):
        if not on["status"] == off["status"] == "complete":
            raise SystemExit(f"a run did not complete: {on} {off}")
        wall.append(on["wall"] / off["wall"] - 1)
        cpu.append((on["cpu"] + on["writer_cpu"]) / (off["cpu"] + off["writer_cpu"]) - 1)
        # what the run itself waits for writing (its sends, its wait at the end), less the
        # same with writing off: the wall cost when the writer has a core of its own
        runner.append((on["sends"] + on["close_wait"] - off["sends"] - off["close_wait"])
                      / off["wall"])
        print(f"  round {r + 1}: on {on['wall']:.2f} s wall, {on['cpu']:.2f} + "
              f"{on['writer_cpu']:.2f} writer CPU s | off {off['wall']:.2f} s wall, "
              f"{off['cpu']:.2f} + {off['writer_cpu']:.2f} CPU s | on: sends "
              f"{on['sends']:.3f} s, wait at close {on['close_wait']:.3f} s")
    print(f"write cost, median of {a.rounds}: wall {spread(wall)}, CPU {spread(cpu)}; "
          "target <= 3 %")
    print(f"  the runner's own wait for writing (sends + wait at close, on less off) / off wall: "
          f"median {spread(runner, 2)}: the wall cost with a free core for the writer")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
