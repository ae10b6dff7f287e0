"""Reading a 1,000-episode run and computing its per-episode metrics.

Figure (issue 5): ``analysis.load`` of a 1,000-episode run plus ``episode_metrics``:
<= 2 s (pyarrow.dataset reads 1,000 small Parquet files in ~0.5 s here; a pandas loop
takes ~2.3 s).

Baselines, same machine, same run, same files:
  * the pandas loop: ``pandas.read_parquet`` per file, ``concat``, then the same metrics;
  * the raw pyarrow.dataset read of the 1,000 files (no run columns, no metrics).

The run is written in the real format (``learning.records``): 1,000 episode files, each
with 3 swarms x 15 decision steps x 4 actions of A(s) (180 rows, the ecosystem's extra
columns ``size`` and ``charge``), q values as a Monte Carlo method records them.

Usage:  python bench/bench_analysis.py [--repeat 5] [--episodes 1000]
The machine may be shared: each figure is the best of ``--repeat``; the load is printed.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as ds

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import analysis
from learning.ethogram import Ethogram, EthogramRecorder
from learning.records import Manifest, write_ethogram


def write_run(run_dir: Path, episodes: int, *, agents: int = 3, steps: int = 15,
              seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    manifest = Manifest(run_dir, method="toe", params={"epsilon": 0.1}, seed=seed, kind="ecosystem")
    recs = [EthogramRecorder(i) for i in range(agents)]
    for e in range(episodes):
        for rec in recs:
            for k in range(steps):
                acts = [1, 2, 3, 9]
                rec.record(k * 0.2, int(rng.integers(18)), None, acts, int(rng.integers(4)),
                           rng.random(4), rng.random(4), float(rng.random()), 0.5,
                           {"size": 3, "charge": float(rng.random())})
        write_ethogram(run_dir, e, Ethogram.concat([r.finish() for r in recs]),
                       {"method": "toe", "seed": seed})
    manifest.finish("complete")


def pandas_loop(run_dir: Path) -> pd.DataFrame:
    files = sorted((run_dir / "ethograms").glob("episode-*.parquet"))
    parts = []
    for f in files:
        # the files' own run columns (schema 2) give way to the manifest's, as in analysis.load
        part = pd.read_parquet(f).drop(columns=["run", "method", "seed"], errors="ignore")
        part["episode"] = int(f.stem.split("-")[1])
        parts.append(part)
    df = pd.concat(parts, ignore_index=True)
    df.insert(0, "run", run_dir.name)
    df.insert(1, "kind", "ecosystem")
    df.insert(2, "method", "toe")
    df.insert(3, "seed", 0)
    cols = ["run", "kind", "method", "seed", "episode"] + [c for c in df.columns if c not in (
        "run", "kind", "method", "seed", "episode")]
    return df[cols]


def best(fn, repeat: int) -> float:
    out = 1e9
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=1000)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}  cores: {os.cpu_count()}")
    tmp = Path(tempfile.mkdtemp(prefix="bench-analysis-"))
    try:
        run = tmp / "run"
        write_run(run, args.episodes)
        files = sorted(str(p) for p in (run / "ethograms").glob("*.parquet"))
        ours = best(lambda: analysis.episode_metrics(analysis.load(run)), args.repeat)
        load_only = best(lambda: analysis.load(run), args.repeat)
        loop = best(lambda: analysis.episode_metrics(pandas_loop(run)), args.repeat)
        raw = best(lambda: ds.dataset(files, format="parquet").to_table(), args.repeat)
        rows = len(analysis.load(run))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{args.episodes}-episode run, {rows} rows, best of {args.repeat}:")
    print(f"  analysis.load + episode_metrics   {ours:6.3f} s   (target <= 2 s)")
    print(f"    of which analysis.load          {load_only:6.3f} s")
    print(f"  pandas loop + episode_metrics     {loop:6.3f} s   ratio ours/loop {ours / loop:.3f}")
    print(f"  raw pyarrow.dataset read          {raw:6.3f} s")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
