"""Benchmark: §11.1 discretisation + average lower rough coverage per action (Eq. 37).

Target (issue 3): on a 1,000,000-row ethogram, discretisation plus average coverage per
action ≤ 100 ms on one core.  The baseline, measured in the same run, is a naive set-based
implementation that follows Eq. 1-9 literally (dict of blocks, Python sets).  Both are
checked to give the same ν̄_ac before timing is reported.

Run: ``python bench/bench_roughsets.py [--rows 1000000] [--repeats 5] [--clock wall|cpu]``
"""

from __future__ import annotations

import os
import statistics
from collections import defaultdict

import numpy as np
import pandas as pd

from learning import roughsets

import clocks  # bench/clocks.py, beside this script

ATTRS = ["s", "pc", "a", "p", "r"]


def synthetic_ethogram(n: int, seed: int = 0) -> pd.DataFrame:
    """An ethogram-shaped table: 18 states, 10 causes, 8 actions, float p and r, d 0/1."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "s": rng.integers(18, size=n),
        "pc": rng.integers(10, size=n),
        "a": rng.integers(8, size=n),
        "p": rng.normal(0.0, 1.0, size=n),
        "r": rng.exponential(1.0, size=n),
        "d": (rng.random(n) < 0.9).astype(np.int8),
    })


def naive(df: pd.DataFrame) -> dict:
    """Literal Eq. 1-9 and 37 with Python sets (the baseline)."""
    cols = {c: df[c].tolist() for c in ATTRS + ["d"]}
    for c in ("p", "r"):  # §11.1, the same rule as roughsets.std_intervals
        x = np.asarray(cols[c])
        lo, sd = x.min(), x.std()
        cols[c] = [int((v - lo) // sd) if sd > 0 else 0 for v in cols[c]]
    blocks: dict[tuple, set[int]] = defaultdict(set)
    for i, key in enumerate(zip(*(cols[c] for c in ATTRS))):
        blocks[key].add(i)
    D = {i for i, d in enumerate(cols["d"]) if d == 1}
    lower = set().union(*(b for b in blocks.values() if b <= D))
    per: dict = defaultdict(list)
    for key, b in blocks.items():
        per[key[2]].append(len(b & lower) / len(lower) if lower else 1.0)
    return {a: sum(v) / len(v) for a, v in per.items()}


def vectorised(df: pd.DataFrame) -> dict:
    """The package's numpy path on the table's columns: discretise, then Eq. 37."""
    cols = {c: df[c].to_numpy() for c in ATTRS + ["d"]}
    return roughsets.ethogram_coverage(cols, ATTRS).action_map()


def dataframe_api(df: pd.DataFrame) -> pd.Series:
    """The public DataFrame functions: discretize, then average_coverage(by_action=True)."""
    return roughsets.average_coverage(roughsets.discretize(df, ["p", "r"]), ATTRS, by_action=True)


def timed(fn, df, repeats):
    out = []
    for _ in range(repeats):
        t0 = _clock()
        fn(df)
        out.append(_clock() - t0)
    return out


_clock = clocks.CLOCKS["wall"]


def main() -> None:
    global _clock
    ap = clocks.parser(__doc__)
    ap.add_argument("--rows", type=int, default=1_000_000)
    args = ap.parse_args()
    _clock = clocks.CLOCKS[args.clock]
    df = synthetic_ethogram(args.rows)
    a, b, c = naive(df), vectorised(df), dataframe_api(df)
    for k, v in a.items():
        if not (np.isclose(v, b[k]) and np.isclose(v, c[k])):
            raise SystemExit(f"mismatch for action {k}: naive {v}, numpy {b[k]}, pandas {c[k]}")
    print(f"{args.rows:,} rows; {args.clock} clock; load average {os.getloadavg()}; "
          f"{os.cpu_count()} cores; "
          f"results agree (nu_bar = {[round(v, 6) for v in b.values()][:4]}...)")
    t_naive = timed(naive, df, max(1, args.repeats // 2))
    print(f"{'naive set-based':<28} best {min(t_naive) * 1e3:8.1f} ms  "
          f"median {statistics.median(t_naive) * 1e3:8.1f} ms")
    for label, fn in (("roughsets.ethogram_coverage", vectorised),
                      ("discretize + average_coverage", dataframe_api)):
        ts = timed(fn, df, args.repeats)
        print(f"{label:<28} best {min(ts) * 1e3:8.1f} ms  "
              f"median {statistics.median(ts) * 1e3:8.1f} ms"
              f"  x{min(t_naive) / min(ts):.0f} faster than naive  (target <= 100 ms)")


if __name__ == "__main__":
    main()
