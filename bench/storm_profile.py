"""What a run of a scenario looks like: its summary stats and its Table 4 state occupancy.

State occupancy is the share of decision steps spent in each Table 4 state (the chosen
rows, d = 1, of every episode's ethogram), grouped as Table 4's conditions: low / high
energy, each danger kind, mounted or not, tower detected.  Figures in docs/ecosystem.md
("What a storm run looks like") come from:

    python bench/storm_profile.py scenarios/storm.yaml --until 600
    python bench/storm_profile.py scenarios/storm.yaml --until 600 --set bots.arrival_rate=0

``--set key=value`` (repeatable) overrides a scenario key (dotted path; list items by
index, e.g. ``adversaries.0.count=6``; values are parsed as YAML).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ecosim.scenario import load
from ecosim.world import Simulation

GROUPS = {
    "low energy (0-9)": range(10),
    "high energy (10-16)": range(10, 17),
    "danger adversary (4, 5, 14)": (4, 5, 14),
    "danger lightning (6, 7, 15)": (6, 7, 15),
    "danger high winds (8, 9, 16)": (8, 9, 16),
    "mounted (0, 1, 6-11, 15, 16)": (0, 1, 6, 7, 8, 9, 10, 11, 15, 16),
    "not mounted (2-5, 12-14)": (2, 3, 4, 5, 12, 13, 14),
    "tower detected (10, 13)": (10, 13),
}


def _set(obj, key: str, value) -> None:
    *path, last = key.split(".")
    for p in path:
        obj = obj[int(p)] if p.isdigit() else getattr(obj, p)
    setattr(obj, last, value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--until", type=float, default=None,
                    help="simulated seconds (default: duration)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    sc = load(args.scenario)
    for kv in args.set:
        k, v = kv.split("=", 1)
        _set(sc, k, yaml.safe_load(v))
    sim = Simulation(sc)
    until = sc.duration if args.until is None else args.until
    steps: list[pd.DataFrame] = []
    alive: list[tuple[int, int, int, int]] = []

    def on_episode(rec) -> None:
        e = rec.ethogram
        if len(e):
            d = e["d"] == 1
            steps.append(pd.DataFrame({k: e[k][d] for k in ("s", "a", "r", "pc")}))

    marks = iter(np.arange(60.0, until + 1e-9, 60.0))
    nxt = [next(marks, np.inf)]

    def on_progress(t: float) -> None:
        if t >= nxt[0]:
            b = sim.bots
            alive.append((round(t), int(b.alive.sum()), int((b.alive & b.dormant).sum()),
                          len(sim.registry.swarms)))
            nxt[0] = next(marks, np.inf)

    wall = time.perf_counter()
    sim.run(until=until, on_episode=on_episode, on_progress=on_progress)
    wall = time.perf_counter() - wall
    print(f"# {args.scenario} seed {sc.seed} method {sc.controller.method}: "
          f"{until:g} sim s in {wall:.1f} wall s")
    for k, v in sim.stats.items():
        print(f"{k}: {v}")
    print("t, alive, dormant, swarms:", " ".join(f"{a}/{b}/{c}/{d}" for a, b, c, d in alive))
    df = pd.concat(steps) if steps else pd.DataFrame({"s": [], "a": [], "r": [], "pc": []})
    print(f"decision steps: {len(df)}")
    if not len(df):
        return
    def pct(c):
        shares = df[c].value_counts(normalize=True).sort_index()
        return {int(k): round(100 * v, 2) for k, v in shares.items()}
    print("state occupancy %:", pct("s"))
    print("pc occupancy %:", pct("pc"))
    print("action share %:", pct("a"))
    r = df["r"].value_counts(normalize=True).sort_index()
    print("reward share %:", {float(k): round(100 * v, 2) for k, v in r.items()},
          f"mean {df['r'].mean():.3f} sd {df['r'].std():.3f}")
    for name, states in GROUPS.items():
        print(f"  {name:32s} {100 * df['s'].isin(list(states)).mean():6.2f} %")


if __name__ == "__main__":
    main()
