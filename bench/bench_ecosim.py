"""Speed of the ecosystem simulation, against baselines measured in the same run.

Figures (issues 2 and 15): storm.yaml tiled to 1,000 bots at >= 100 simulated s per wall
s, 10,000 bots at >= 15, 100,000 bots for 60 simulated s at >= 1 with peak RSS <= 4 GB;
bot-steps per CPU second >= 0.8 of the vectorised anchor below; doubling the bots
(1k -> 2k -> 4k -> 8k) costing <= 2.05x each step; peak RSS of a 10,000-bot ``ecosim
run`` <= 400 MB in all (simulation and writer process).  "storm.yaml with N bots" keeps
storm.yaml's density: its 1 km x 1 km world (two lines, foxes, 40 bots) is tiled N/40
times, so hazards, towers and adversaries grow with the population.

Baselines, same machine, same bench run:
  * the vectorised anchor: a plain SimPy process that each 0.2 s moves every bot
    (vectorised random walk) and makes the batched cKDTree queries a swarm world needs
    (all pairs within sensor range, nearest other bot) over the same area and density;
    bot-steps per CPU second;
  * Mesa-style per-agent code: each agent scans every agent for neighbours within sensor
    range in Python, then moves (agent-steps per CPU second, 1,000 agents);
  * bare SimPy: timeout events per second.

Every measurement runs in a fresh interpreter (so peak RSS is its own and one size does
not warm the allocator for the next), sizes interleaved over ``--repeat`` rounds; the
figure is the best round.  CPU time (``time.process_time``) is the clock: the machine
may be shared, the load average is printed.

Usage:  python bench/bench_ecosim.py [--repeat 2] [--seconds 20] [--quick]
                                     [--big] [--rss] [--method irc]
  --big   also 100,000 bots for 60 simulated s (minutes)
  --rss   also the peak RSS of a 10,000-bot ``ecosim run`` with its writer process
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import simpy

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_SIMPY = 0.45e6  # midpoint of the 0.3-0.6 M timeout events/s
sys.path.insert(0, str(ROOT))

from ecosim.scenario import load
from ecosim.scenario.schema import Scenario
from ecosim.world import Simulation


_MAX_LINES = 1000  # the scenario schema's cap on world.lines


def tiled(base: Scenario, n_bots: int) -> Scenario:
    """storm.yaml at ``n_bots`` bots and the same density: the world tiled n/count times."""
    tiles = max(1, round(n_bots / base.bots.count))
    cols = math.ceil(math.sqrt(tiles))
    rows = math.ceil(tiles / cols)
    w, h = base.world.width, base.world.height
    lines = []
    k = 0
    for r in range(rows):
        for c in range(cols):
            if k == tiles:
                break
            k += 1
            for line in base.world.lines:
                lines.append(
                    {
                        "name": f"{line.name}-{r}-{c}",
                        "towers": [
                            {"x": t.x + c * w, "y": t.y + r * h, "height": t.height}
                            for t in line.towers
                        ],
                    }
                )
    d = base.model_dump()
    d["world"]["width"] = cols * w
    d["world"]["height"] = rows * h
    # a scenario file may hold at most _MAX_LINES lines; 100,000 bots tile 5,000: validate
    # the rest line by line and set them past the list's cap
    d["world"]["lines"] = lines[:_MAX_LINES]
    for a in d["adversaries"]:
        a["count"] = a["count"] * tiles
    d["bots"]["count"] = n_bots
    d["bots"]["arrival_rate"] = d["bots"].get("arrival_rate", 0.0) * tiles
    sc = Scenario.model_validate(d)
    if len(lines) > _MAX_LINES:
        line_model = type(sc.world.lines[0])
        object.__setattr__(sc.world, "lines", [line_model.model_validate(v) for v in lines])
    return sc


def run_sim(sc: Scenario, duration: float) -> tuple[float, dict, float]:
    """(wall seconds, stats, CPU seconds of this process) for ``duration`` simulated seconds."""
    sim = Simulation(sc)
    c0 = time.process_time()
    t0 = time.perf_counter()
    sim.run(until=duration)
    return time.perf_counter() - t0, sim.stats, time.process_time() - c0


def best(f, repeat: int):
    out = [f() for _ in range(repeat)]
    return min(out, key=lambda r: r[0]), out


def bare_simpy(n_events: int = 200_000) -> float:
    env = simpy.Environment()

    def p():
        while True:
            yield env.timeout(1.0)

    env.process(p())
    t0 = time.perf_counter()
    env.run(until=n_events)
    return n_events / (time.perf_counter() - t0)


class _Agent:
    __slots__ = ("neigh", "x", "y")

    def __init__(self, rng):
        self.x, self.y, self.neigh = rng.uniform(0, 1000), rng.uniform(0, 1000), 0


def mesa_style(n_agents: int = 1000, steps: int = 5, r: float = 30.0) -> float:
    """Per-agent neighbour scan in Python (the Mesa-style model): agent-steps per CPU second."""
    rng = np.random.default_rng(0)
    agents = [_Agent(rng) for _ in range(n_agents)]
    r2 = r * r
    t0 = time.process_time()
    for _ in range(steps):
        for a in agents:
            ax, ay = a.x, a.y
            a.neigh = sum(1 for b in agents if (b.x - ax) ** 2 + (b.y - ay) ** 2 <= r2) - 1
            a.x = min(1000.0, max(0.0, ax + rng.normal()))
            a.y = min(1000.0, max(0.0, ay + rng.normal()))
    return n_agents * steps / (time.process_time() - t0)


def anchor(n_bots: int, seconds: float, side: float, dt: float = 0.2, r: float = 30.0) -> float:
    """The vectorised anchor: bot-steps per CPU second (see the module's docstring)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, side, n_bots), rng.uniform(0, side, n_bots)
    heading = rng.uniform(0, 2 * np.pi, n_bots)
    env = simpy.Environment()
    sink = [0]

    def tick():
        nonlocal x, y
        while True:
            heading[:] += rng.normal(0.0, 0.4, n_bots)
            x = np.clip(x + np.cos(heading) * 1.5 * dt, 0, side)
            y = np.clip(y + np.sin(heading) * 1.5 * dt, 0, side)
            pts = np.column_stack([x, y])
            tree = cKDTree(pts)
            pairs = tree.query_pairs(r, output_type="ndarray")
            d, j = tree.query(pts, k=2, distance_upper_bound=r)
            sink[0] += len(pairs) + int(np.isfinite(d[:, 1]).sum())
            yield env.timeout(dt)

    env.process(tick())
    c0 = time.process_time()
    env.run(until=seconds)
    return n_bots * round(seconds / dt) / (time.process_time() - c0)


def _child(kind: str, n: int, seconds: float, method: str | None) -> dict:
    """One measurement in this (fresh) process; returns a JSON-able dict."""
    import resource

    base = load(ROOT / "scenarios" / "storm.yaml")
    if method:
        base.controller.method = method
        base.controller.params = {}
    sc = tiled(base, n)
    out: dict = {"kind": kind, "n": n, "seconds": seconds}
    if kind == "anchor":
        out["bot_steps_per_cpu_s"] = anchor(n, seconds, sc.world.width * 1.0,
                                            float(base.decision_step),
                                            float(base.bots.sensor_range))
    elif kind == "mesa":
        c0 = time.process_time()
        rate = mesa_style(n, steps=3, r=float(base.bots.sensor_range))
        out["agent_steps_per_s"] = rate
        out["cpu"] = time.process_time() - c0
    elif kind == "ecosim":
        w, st, cpu = run_sim(sc, seconds)
        out.update(wall=w, cpu=cpu, decisions=st["decisions"], swarms=st["swarms_formed"],
                   bot_steps_per_cpu_s=n * round(seconds / float(base.decision_step)) / cpu)
    elif kind == "run":  # ecosim run as the CLI does it: files, writer process
        import tempfile

        from ecosim.run import Run

        import threading

        sc.duration = seconds
        peak = {"pss": 0.0, "rss": 0.0}
        done = threading.Event()

        def sample():  # PSS of this process + its children (the writer): shared pages once
            while not done.wait(0.1):
                pids = [os.getpid()] + _children(os.getpid())
                pss = sum(_smaps(p, "Pss") for p in pids)
                rss = sum(_smaps(p, "Rss") for p in pids)
                peak["pss"], peak["rss"] = max(peak["pss"], pss), max(peak["rss"], rss)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        with tempfile.TemporaryDirectory() as d:
            c0, t0 = time.process_time(), time.perf_counter()
            res = Run(sc, out=d).execute()
            out.update(status=res.status, wall=time.perf_counter() - t0,
                       cpu=time.process_time() - c0)
        done.set()
        th.join()
        out["writer_rss_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        out["peak_pss_total_mb"] = peak["pss"] / 1024
        out["peak_rss_total_mb"] = peak["rss"] / 1024
    out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out += [int(c) for c in fh.read().split()]
    except OSError:
        pass
    return out


def _smaps(pid: int, field: str) -> float:
    """kB of ``field`` (Pss, Rss) in /proc/PID/smaps_rollup (0 if the process is gone)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return 0.0


def spawn(kind: str, n: int, seconds: float, method: str | None) -> dict:
    """Run :func:`_child` in a fresh interpreter."""
    import json
    import subprocess

    cmd = [sys.executable, __file__, "--child", kind, str(n), str(seconds)]
    if method:
        cmd += ["--method", method]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode:
        raise RuntimeError(f"{kind} {n}: {res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    import json

    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated s per run")
    ap.add_argument("--quick", action="store_true", help="10 s runs, 1k-4k and 10k only")
    ap.add_argument("--big", action="store_true", help="also 100,000 bots for 60 s")
    ap.add_argument("--rss", action="store_true", help="also a 10,000-bot ecosim run's RSS")
    ap.add_argument("--method", default=None, help="controller method (default: storm.yaml's)")
    ap.add_argument("--child", nargs=3, metavar=("KIND", "N", "SECONDS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, n, sec = args.child
        print(json.dumps(_child(kind, int(n), float(sec), args.method)))
        return
    secs = 10.0 if args.quick else args.seconds
    sizes = [1000, 2000, 4000] + ([] if args.quick else [8000]) + [10000]
    base = load(ROOT / "scenarios" / "storm.yaml")
    method = args.method or base.controller.method
    print(
        f"# ecosim speed   load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
        f"method {method}; {secs:g} simulated s per run; best of {args.repeat} (CPU time)"
    )
    ev = max(bare_simpy() for _ in range(args.repeat))
    print(f"baseline bare SimPy           {ev / 1e6:8.3f} M timeout events/s")
    eco: dict[int, list] = {n: [] for n in sizes}
    anc: dict[int, list] = {n: [] for n in (1000, 10000)}
    mesa = []
    for _ in range(args.repeat):  # interleaved, so load bursts spread over all of them
        mesa.append(spawn("mesa", 1000, 0, args.method)["agent_steps_per_s"])
        for n in sizes:
            eco[n].append(spawn("ecosim", n, secs, args.method))
            if n in anc:
                anc[n].append(spawn("anchor", n, secs, args.method)["bot_steps_per_cpu_s"])
    mesa_rate = max(mesa)
    print(f"baseline Mesa-style scan      {mesa_rate / 1e3:8.1f} k agent-steps/CPU s "
          "(1,000 agents)")
    best = {n: min(v, key=lambda r: r["cpu"]) for n, v in eco.items()}
    for n in sizes:
        b = best[n]
        line = (
            f"storm x{n:>6} bots (tiled)  {secs / b['cpu']:7.1f} sim s/CPU s "
            f"(wall {secs / min(r['wall'] for r in eco[n]):6.1f})  "
            f"{b['bot_steps_per_cpu_s'] / 1e3:8.1f} k bot-steps/CPU s  "
            f"peak RSS {b['rss_mb']:6.0f} MB"
        )
        if n in anc:
            a = max(anc[n])
            line += f"  | anchor {a / 1e3:8.1f} k  ratio {b['bot_steps_per_cpu_s'] / a:.2f}"
        if n == 1000:
            line += f"  | {b['bot_steps_per_cpu_s'] / mesa_rate:.1f}x Mesa-style"
        print(line)
    prev = None
    for n in sizes:
        if prev is not None and n == 2 * prev:
            print(f"doubling {prev} -> {n} bots costs "
                  f"{best[n]['cpu'] / best[prev]['cpu']:.2f}x CPU time")
        prev = n
    if args.rss:
        r = spawn("run", 10000, secs, args.method)
        print(f"ecosim run, 10,000 bots, {secs:g} s: {r['status']}; peak RSS simulation "
              f"{r['rss_mb']:.0f} MB, writer {r['writer_rss_mb']:.0f} MB (each counts the pages "
              f"they share, if any: the writer is a fresh interpreter from 2,000 bots); "
              f"sampled peak of both together: PSS "
              f"{r['peak_pss_total_mb']:.0f} MB (shared pages once), "
              f"RSS {r['peak_rss_total_mb']:.0f} MB")
    if args.big:
        r = spawn("ecosim", 100_000, 60.0, args.method)
        print(f"storm x100000 bots, 60 s: {60 / r['cpu']:.2f} sim s/CPU s "
              f"(wall {60 / r['wall']:.2f}); peak RSS {r['rss_mb']:.0f} MB")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
