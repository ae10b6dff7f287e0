"""What writing ethograms costs a run of storm.yaml, against the run's wall time.

Issue 2 asks that writing ethograms take at most 5 % of the run's wall time for
storm.yaml.  This script runs the real simulation through the real runner
(``ecosim.run.Run``), which times its own write path on the simulation's thread (Arrow
columns sent to the writer process, which builds the Arrow table and does Parquet, fsync
and rename), and reports that time as a share of the run, the writer's CPU time beside
the simulation's, and, as an end-to-end check, the same run with
``output.ethograms: false``.

As the baseline in the same run it then rewrites the episodes' ethograms both ways into a
scratch directory: the Arrow path the runner uses, and the pandas-conversion path
(``Ethogram.to_pandas()`` -> ``pa.Table.from_pandas``) that DESIGN.md rules out, and
reports the per-file cost of each and their ratio.  The machine is shared, so every
figure is the median of ``--repeat`` runs; the load average is printed beside it.

    python bench/bench_ethogram_write.py [--duration 300] [--repeat 3] \\
        [--scenario scenarios/storm.yaml]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import pyarrow as pa

from ecosim.run import Run
from ecosim.scenario import load, override
from learning.records import write_ethogram

ROOT = Path(__file__).resolve().parents[1]


class _Keep:
    """Wraps the real Simulation to keep each episode's ethogram for the rewrite baseline."""

    def __init__(self, sim, kept: list) -> None:
        self.sim, self.kept = sim, kept

    def __getattr__(self, name):
        return getattr(self.sim, name)

    def run(self, *, until, on_episode, on_progress=None):
        def keep(record):
            self.kept.append(record.ethogram)
            on_episode(record)

        return self.sim.run(until=until, on_episode=keep, on_progress=on_progress)


def one_run(scenario, out: Path) -> tuple[dict, list]:
    from ecosim.world import Simulation

    kept: list = []
    result = Run(scenario, out=out,
                 simulation_factory=lambda s: _Keep(Simulation(s), kept)).execute()
    if result.status != "complete":
        sys.exit(f"run {result.status}: {result.reason}")
    return {
        "wall": result.wall_time,
        "write": result.write_time,
        "writer": result.writer_time,
        "cpu": result.cpu_time,
        "write_cpu": result.write_cpu_time,
        "writer_cpu": result.writer_cpu_time,
        "episodes": len(result.episodes),
        "rows": sum(e.rows for e in result.episodes),
        "speed": result.speed,
    }, kept


def rewrite(ethograms: list, scratch: Path, *, via_pandas: bool) -> float:
    """Seconds to write every ethogram once (atomic, fsync), synchronously, by one path."""
    meta = {"scenario": "bench", "seed": 0, "method": "irc", "params": {}}
    t0 = time.perf_counter()
    for i, eth in enumerate(ethograms):
        table = (pa.Table.from_pandas(eth.to_pandas(), preserve_index=False) if via_pandas
                 else eth.to_arrow())
        write_ethogram(scratch, i, table, meta)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "storm.yaml"))
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds (default: the scenario's)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    sc = load(args.scenario)
    if args.duration is not None:
        sc = override(sc, duration=args.duration)
    no_ethograms = override(sc, **{"output.ethograms": False})
    print(f"scenario {sc.name}: {sc.bots.count} bots, {sc.duration:g} sim s, method "
          f"{sc.controller.method}; load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores")
    runs, off_walls, arrow_ms, pandas_ms = [], [], [], []
    with tempfile.TemporaryDirectory(dir=ROOT) as tmp:  # the disk runs are written to
        for k in range(args.repeat):
            fig, kept = one_run(sc, Path(tmp) / f"run{k}")
            runs.append(fig)
            off = Run(no_ethograms, out=Path(tmp) / f"off{k}").execute()
            off_walls.append(off.wall_time)
            n = max(len(kept), 1)
            arrow_ms.append(1e3 * rewrite(kept, Path(tmp) / f"arrow{k}", via_pandas=False) / n)
            pandas_ms.append(1e3 * rewrite(kept, Path(tmp) / f"pandas{k}", via_pandas=True) / n)
            print(f"  run {k + 1}: wall {fig['wall']:.2f} s ({fig['speed']:.1f} sim s/wall s), "
                  f"{fig['episodes']} episodes, {fig['rows']} rows; simulation thread in the "
                  f"write path {1e3 * fig['write']:.0f} ms = "
                  f"{100 * fig['write'] / fig['wall']:.2f} % "
                  f"(CPU {1e3 * fig['write_cpu']:.0f} ms = "
                  f"{100 * fig['write_cpu'] / fig['cpu']:.2f} % "
                  f"of the run's CPU); "
                  f"writer process CPU {1e3 * fig['writer_cpu']:.0f} ms vs simulation CPU "
                  f"{1e3 * fig['cpu']:.0f} ms; same run without ethograms "
                  f"{off.wall_time:.2f} s; synchronous rewrite per file: "
                  f"arrow {arrow_ms[-1]:.2f} ms, "
                  f"pandas {pandas_ms[-1]:.2f} ms")
    med = statistics.median
    shares = [r["write"] / r["wall"] for r in runs]
    on, off = med(r["wall"] for r in runs), med(off_walls)
    print(f"median share of the run's wall time spent in the write path (simulation thread): "
          f"{100 * med(shares):.2f} %  (target <= 5 %); as CPU: "
          f"{100 * med(r['write_cpu'] / r['cpu'] for r in runs):.2f} % of the simulation's CPU")
    print(f"median CPU of the writer process / CPU of the simulation process: "
          f"{100 * med(r['writer_cpu'] / r['cpu'] for r in runs):.1f} % (the wall cost if no core "
          f"were free for the writer)")
    print(f"median wall with ethograms {on:.2f} s, without {off:.2f} s: difference "
          f"{100 * (on - off) / on:+.1f} % of the run (noisy on a shared machine)")
    print(f"median synchronous write per file (atomic, fsync): arrow path {med(arrow_ms):.2f} ms, "
          f"pandas path {med(pandas_ms):.2f} ms "
          f"(pandas/arrow = {med(pandas_ms) / med(arrow_ms):.2f}x); "
          f"load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
