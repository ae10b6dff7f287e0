"""The benchmark scripts of issue 3 run end to end (tiny sizes; no timing is asserted)."""

from __future__ import annotations

import importlib
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # starts Python subprocesses

BENCH = Path(__file__).resolve().parents[2] / "bench"


def run(script: str, *args: str) -> str:
    done = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout


_TIMED = re.compile(r"^(?P<label>.+?)\s+best\s+(?P<best>[\d,.]+)(?: ms|/s)\s+median\s+"
                    r"(?P<median>[\d,.]+)(?: ms|/s)(?:\s+x(?P<ratio>[\d.]+) )?")


def timed_lines(lines: list[str]) -> list[dict]:
    """The label, best, median and ratio of each timing line (numbers as printed)."""
    out = []
    for line in lines:
        m = _TIMED.match(line)
        assert m, line
        out.append({k: (float(v.replace(",", "")) if v and k != "label" else v)
                    for k, v in m.groupdict().items()})
    return out


def ratio_agrees(ratio: float, num: float, den: float, steps: tuple[float, float, float]) -> bool:
    """``ratio`` (printed to ``steps[2]``) is num / den for values printing as num and den."""
    num_step, den_step, ratio_step = steps
    lo = (num - num_step / 2) / (den + den_step / 2)
    hi = (num + num_step / 2) / (den - den_step / 2) if den > den_step / 2 else math.inf
    return lo - ratio_step / 2 <= ratio <= hi + ratio_step / 2


def test_bench_roughsets_runs_and_agrees_with_naive(monkeypatch: pytest.MonkeyPatch):
    """bench_roughsets checks the vectorised and naive results agree before timing them."""
    out = run("bench_roughsets.py", "--rows", "5000", "--repeats", "1")
    head, *rest = out.splitlines()
    # the nu_bar it prints are the literal Eq. 1-9, 37 implementation's on its 5,000 rows
    monkeypatch.syspath_prepend(str(BENCH))
    bench = importlib.import_module("bench_roughsets")
    df = bench.synthetic_ethogram(5000)
    naive, order = bench.naive(df), list(bench.vectorised(df))[:4]
    printed = re.search(r"results agree \(nu_bar = \[([^\]]*)\]", head).group(1)
    assert head.startswith("5,000 rows;")
    assert [float(v) for v in printed.split(",")] == pytest.approx(
        [round(naive[a], 6) for a in order], abs=1e-12)
    rows = timed_lines(rest)
    assert [r["label"] for r in rows] == ["naive set-based", "roughsets.ethogram_coverage",
                                          "discretize + average_coverage"]
    assert all(ratio_agrees(r["ratio"], rows[0]["best"], r["best"], (0.1, 0.1, 1.0))
               for r in rows[1:])  # "xN faster than naive": best against best, as printed


def test_bench_learning_runs_every_method():
    """bench_learning reports a rate and an episode-end time for each method."""
    out = run("bench_learning.py", "--repeats", "1", "--steps", "2000", "--episodes", "8")
    rates, ends = (timed_lines([ln for ln in part.splitlines() if ln.strip()])
                   for part in out.split("\n\n")[1:])
    methods = ["irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe"]
    assert [r["label"] for r in rates] == ["baseline numpy IRC", *methods]
    assert [r["label"] for r in ends] == ["baseline pandas end", *(
        f"{m} end_episode" for m in ("rcrc", "acrc", "toe", "eoe", "mc", "irc", "ac"))]
    # each figure is a ratio to the baseline of the same run: best rate to best rate, and
    # the pandas route's median episode end to the method's
    assert all(ratio_agrees(r["ratio"], r["best"], rates[0]["best"], (1.0, 1.0, 0.1))
               for r in rates[1:])
    assert all(ratio_agrees(r["ratio"], ends[0]["median"], r["median"], (1e-3, 1e-3, 0.1))
               for r in ends[1:])
