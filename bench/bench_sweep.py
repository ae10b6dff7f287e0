"""Sweep throughput on Dask: parallel speed-up and per-run scheduling overhead.

Figures (issue 5):
  * two local workers finish a sweep of 8 equal runs in <= 0.56 of the serial
    wall time (reference measured on this machine: LocalCluster 1.87x on 8 x 2 s tasks);
  * per-run scheduling overhead <= 20 ms.

Baselines, same machine, same run:
  * serial: the same 8 tasks through the same task function (``execute_task``: task
    folder, run, manifest), one after the other in this process;
  * plain Dask: the same 8 tasks as ``client.map(execute_task, ...)`` + ``gather`` on the
    same warm 2-worker cluster, no engine (issue 15: the engine's sweep should reach
    >= 0.95 of plain Dask's speed-up; the ratio printed is plain Dask time / engine time);
  * what each adds outside its tasks: the scheduler's task stream gives, per sweep, when
    the first task started and the last one ended on the workers; wall time less that
    span is the sweep's own cost (connecting, submitting, collecting, the manifest).
    Both run the same tasks, placed the same way (4 per worker), so the span moves only
    with the machine's speed in that round, which on a shared machine swings by +-25 %
    between rounds (seen here: one task 1.2 s in one round, 1.9 s in the next, on both
    workers at once).  The ratio "at equal task time" puts each sweep's own cost on the
    median span of all rounds, which takes that swing out: the engine's speed-up against
    plain Dask's for the same work.
  * for the overhead: the same many trivial tasks run serially in this process.

The runs are the ``problem`` kind (a learning method on ``mdp18x8``, real ethogram files
per episode), sized to about ``--seconds`` each; all 8 have the same configuration but
their seed, so they cost the same.  They are not CPU-bound: each episode's file is
written atomically (fsync of the file and of its folder), and on this machine's shared
disk the tasks were on a CPU for a fifth to a half of their time (2,416 fsyncs a sweep of
8 runs of 148 episodes, 0.3-1.2 s of each run in fsync alone, swinging 3x with the other
users' I/O).  So the tasks' wall time (their "compute" in the task stream) moves with the
disk from one sweep to the next; the tasks' CPU (Dask's own thread-time meter around each
task) is printed beside it, and ``--dir /dev/shm`` writes the runs to memory, where
fsync costs nothing and the runs are CPU-bound, for both sweeps alike.  The sweep ratio
is given with the cluster already up (what the engine costs) and with the cluster's
start-up included (what ``ecosim sweep`` costs from a cold start).

Usage:  python bench/bench_sweep.py [--repeat 6] [--seconds 2] [--tiny 200] [--dir DIR]
The machine may be shared: each figure is the best of ``--repeat`` runs; the load
average is printed.  The engine and plain Dask take turns going first, round by round
(the second sweep on a cluster was the slower one in most rounds here), so an even
``--repeat`` gives each the first place equally often.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from distributed import Client

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ecosim.sweep import execute_task, local_cluster, plan_from_text, register_kind, run_sweep


def noop_prepare(base, overrides, *, method, params, seed, duration):
    return {"seed": seed}


def noop_run(config, task_dir):
    return {"status": "complete", "run_dir": str(task_dir)}


register_kind("bench-noop", prepare=f"{__name__}:noop_prepare", run=f"{__name__}:noop_run")


def cpu_plan(episodes: int, n: int = 8):
    return plan_from_text(
        f"name: bench\nkind: problem\noverrides: {{problem: mdp18x8, episodes: {episodes}}}\n"
        f"seeds: {n}\nmethods: {{irc: {{}}}}\n")


def serial(plan, out: Path) -> float:
    t0 = time.perf_counter()
    for spec in plan.runs:
        execute_task(spec.to_dict(), str(out / "runs" / spec.run_id))
    return time.perf_counter() - t0


def plain_dask(address: str, plan, out: Path) -> float:
    """The same runs as a plain ``client.map`` of the task function: wall seconds."""
    specs = [spec.to_dict() for spec in plan.runs]
    dirs = [str(out / "runs" / spec.run_id) for spec in plan.runs]
    t0 = time.perf_counter()  # connecting is part of it, as it is for the engine
    with Client(address) as client:
        futures = client.map(execute_task, specs, dirs, pure=False)
        client.gather(futures)
    return time.perf_counter() - t0


def engine(address: str, plan, out: Path) -> float:
    """The same runs through the sweep engine: wall seconds."""
    t0 = time.perf_counter()
    run_sweep(plan, out, scheduler=address, progress=False)
    return time.perf_counter() - t0


def _task_seconds(dask_worker) -> tuple[float, float]:
    """(thread CPU s, wall s less that) of every task this worker has run so far: Dask's
    own per-task meters (``thread_time`` around the task function)."""
    cpu = noncpu = 0.0
    for key, value in dask_worker.digests_total.items():
        if isinstance(key, tuple) and key[0] == "execute" and key[-1] == "seconds":
            cpu += value if key[-2] == "thread-cpu" else 0.0
            noncpu += value if key[-2] == "thread-noncpu" else 0.0
    return cpu, noncpu


def _cluster_task_seconds(monitor) -> tuple[float, float]:
    got = monitor.run(_task_seconds).values()
    return sum(c for c, _ in got), sum(n for _, n in got)


def timed_with_span(monitor, sweep, *args) -> tuple[float, float, float, float, float]:
    """(wall s, span s, task compute s, task CPU s, task wait s) of ``sweep(*args)``.

    The span runs from the first task's start to the last one's end on the workers (the
    scheduler's task stream); compute is the tasks' summed wall time there, CPU the
    workers' thread time inside the task function and wait the rest of compute (fsync,
    the run queue of a busy machine)."""
    from distributed import get_task_stream

    cpu0, wait0 = _cluster_task_seconds(monitor)
    with get_task_stream(client=monitor) as ts:
        wall = sweep(*args)
    cpu1, wait1 = _cluster_task_seconds(monitor)
    computes = [s for rec in ts.data for s in rec["startstops"] if s["action"] == "compute"]
    span = max(s["stop"] for s in computes) - min(s["start"] for s in computes)
    return (wall, span, sum(s["stop"] - s["start"] for s in computes), cpu1 - cpu0,
            wait1 - wait0)


def calibrate(seconds: float, where: str | None = None) -> int:
    """Episodes of mdp18x8 that take about ``seconds`` for one run written under ``where``
    (after a warm-up, so that imports do not count as work)."""
    episodes = 20
    with tempfile.TemporaryDirectory(dir=where) as d:
        serial(cpu_plan(episodes, 1), Path(d) / "warm-up")
        while True:
            plan = cpu_plan(episodes, 1)
            t = serial(plan, Path(d) / str(episodes))
            if t >= seconds / 2 or episodes > 100_000:
                return max(1, int(episodes * seconds / t))
            episodes *= 2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=2.0, help="serial seconds per run")
    ap.add_argument("--tiny", type=int, default=200, help="trivial runs for the overhead figure")
    ap.add_argument("--dir", default=None,
                    help="folder to write the runs under (default: the system's temporary "
                         "folder); e.g. /dev/shm takes the disk's fsync out of the tasks")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}  cores: {os.cpu_count()}")
    episodes = calibrate(args.seconds, args.dir)
    plan = cpu_plan(episodes)
    tiny = plan_from_text(f"name: tiny\nkind: bench-noop\nseeds: {args.tiny}\n"
                          "methods: {random: {}}\n")
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-", dir=args.dir))
    best = {"serial": 1e9, "warm": 1e9, "cold": 1e9, "tiny_serial": 1e9, "tiny_1w": 1e9}
    paired: list[float] = []  # plain Dask time / engine time, round by round
    own: dict[str, list[float]] = {"engine": [], "dask": []}  # wall less the tasks' span
    spans: list[float] = []
    compute: list[float] = []  # engine / plain Dask task compute seconds, round by round
    task_cpu: list[float] = []  # engine / plain Dask task thread CPU seconds, round by round
    cpu_share: list[float] = []  # the tasks' CPU / their compute (wall), both sweeps
    try:
        serial(cpu_plan(5, 1), tmp / "warm-up")  # this process's imports, as for the workers
        for r in range(args.repeat):
            best["serial"] = min(best["serial"], serial(plan, tmp / f"serial{r}"))
            with local_cluster(2) as c, Client(c.scheduler_address) as monitor:
                # Warm the workers (imports, first ethogram write) as a running cluster is.
                run_sweep(cpu_plan(5, 2), tmp / f"warm-up{r}", scheduler=c.scheduler_address,
                          progress=False)
                # engine and plain Dask alternate which goes first, round by round
                got = {}
                for which in (("engine", "dask") if r % 2 == 0 else ("dask", "engine")):
                    sweep = engine if which == "engine" else plain_dask
                    got[which] = timed_with_span(monitor, sweep, c.scheduler_address, plan,
                                                 tmp / f"{which}{r}")
                (e_wall, e_span, e_comp, e_cpu, _), (d_wall, d_span, d_comp, d_cpu, _) = (
                    got["engine"], got["dask"])
                best["dask"] = min(best.get("dask", 1e9), d_wall)
                best["warm"] = min(best["warm"], e_wall)
                paired.append(d_wall / e_wall)
                own["engine"].append(e_wall - e_span)
                own["dask"].append(d_wall - d_span)
                spans += [e_span, d_span]
                compute.append(e_comp / d_comp)
                task_cpu.append(e_cpu / d_cpu)
                cpu_share += [e_cpu / e_comp, d_cpu / d_comp]
                print(f"  round {r + 1}: engine {e_wall:.2f} s (tasks' span {e_span:.2f}, CPU "
                      f"{e_cpu:.2f}), plain Dask {d_wall:.2f} s (span {d_span:.2f}, CPU "
                      f"{d_cpu:.2f}), ratio {paired[-1]:.3f}", flush=True)
            t0 = time.perf_counter()
            run_sweep(plan, tmp / f"cold{r}", workers=2, progress=False)
            best["cold"] = min(best["cold"], time.perf_counter() - t0)
            best["tiny_serial"] = min(best["tiny_serial"], serial(tiny, tmp / f"ts{r}"))
            with local_cluster(1) as c:
                run_sweep(cpu_plan(5, 1), tmp / f"t1-warm-up{r}", scheduler=c.scheduler_address,
                          progress=False)
                t0 = time.perf_counter()
                run_sweep(tiny, tmp / f"t1{r}", scheduler=c.scheduler_address, progress=False)
                best["tiny_1w"] = min(best["tiny_1w"], time.perf_counter() - t0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n = len(plan.runs)
    print(f"8 equal runs ({episodes} episodes of mdp18x8 each, under {tmp.parent}, "
          f"{best['serial'] / n:.2f} s per run serially), best of {args.repeat}:")
    print(f"  serial in-process           {best['serial']:7.2f} s")
    print(f"  2 workers, cluster up, warm {best['warm']:7.2f} s   ratio "
          f"{best['warm'] / best['serial']:.3f}"
          f"  (speed-up {best['serial'] / best['warm']:.2f}x; target ratio <= 0.56)")
    print(f"  plain Dask map, same cluster {best['dask']:7.2f} s   (speed-up "
          f"{best['serial'] / best['dask']:.2f}x); engine / plain Dask speed-up ratio "
          f"{best['dask'] / best['warm']:.3f}  (target >= 0.95); paired round by round: "
          f"median {statistics.median(paired):.3f}, range {min(paired):.3f} .. "
          f"{max(paired):.3f}")
    span = statistics.median(spans)
    e_own, d_own = statistics.median(own["engine"]), statistics.median(own["dask"])
    print(f"  outside the tasks (wall less the tasks' span), median: engine {e_own * 1e3:.0f} ms,"
          f" plain Dask {d_own * 1e3:.0f} ms; the tasks' compute, engine / plain Dask: median "
          f"{statistics.median(compute):.3f}; their CPU (thread time inside the tasks), engine / "
          f"plain Dask: median {statistics.median(task_cpu):.3f}, range {min(task_cpu):.3f} .. "
          f"{max(task_cpu):.3f}")
    print(f"  the tasks were on a CPU for {statistics.median(cpu_share):.0%} of their compute "
          "(median; the rest waits: fsync of each episode's file and its folder, a busy "
          "machine's run queue)")
    print(f"  the sweeps' own cost only, at equal task time (median span {span:.2f} s): engine /"
          f" plain Dask speed-up ratio {(span + d_own) / (span + e_own):.3f} (leaves out any "
          "difference in the tasks' compute, shown above)")
    print(f"  2 workers, cold start       {best['cold']:7.2f} s   ratio "
          f"{best['cold'] / best['serial']:.3f}"
          f"  (speed-up {best['serial'] / best['cold']:.2f}x; includes starting the cluster)")
    per = (best["tiny_1w"] - best["tiny_serial"]) / args.tiny
    print(f"{args.tiny} trivial runs: serial {best['tiny_serial']:.2f} s, one worker "
          f"{best['tiny_1w']:.2f} s -> scheduling overhead {per * 1e3:.1f} ms per run "
          "(target <= 20 ms)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
