"""Instructions the simulation loop executes, this tree against a base revision.

Wall and CPU time on a shared 2-core machine swing by tens of per cent between identical
runs; instruction counts under ``valgrind --tool=callgrind`` do not depend on the load.
For each tree this counts one process that builds ``Simulation(storm.yaml)`` and runs it
to ``--duration`` simulated seconds, minus one that only builds it, so imports and
set-up cancel.  Slow (valgrind runs Python about 50 times slower): a 60 s run takes a
minute or two per tree.

Usage:  python bench/count_instructions.py [--base f3d92ad] [--duration 60] [--bots 1000]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import sys
sys.path.insert(0, "bench")
from ecosim.scenario import load
from ecosim.world import Simulation
sc = load("scenarios/{scenario}")
if {bots}:
    from bench_ecosim import tiled
    sc = tiled(sc, {bots})
sim = Simulation(sc)
if {until} > 0:
    sim.run(until={until})
"""


def count(tree: Path, scenario: str, until: float, bots: int = 0) -> int:
    """Instructions of one child process in ``tree`` (callgrind's 'Collected')."""
    code = CHILD.format(scenario=scenario, until=until, bots=bots)
    done = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         sys.executable, "-c", code],
        # one BLAS thread: OpenBLAS's idle threads spin after import and added 15-42 M
        # instructions a process, varying run to run (2-5 % of a 1,000-bot loop)
        cwd=tree, env={**os.environ, "PYTHONPATH": str(tree), "PYTHONHASHSEED": "0",
                       "OPENBLAS_NUM_THREADS": "1"},
        capture_output=True, text=True, check=True,
    )
    found = re.findall(r"Collected\s*:\s*(\d+)", done.stderr)
    if not found:
        raise SystemExit(f"no callgrind count in the output of {tree}:\n{done.stderr[-2000:]}")
    return int(found[0])


def loop_instructions(tree: Path, scenario: str, duration: float, bots: int = 0) -> int:
    return count(tree, scenario, duration, bots) - count(tree, scenario, 0, bots)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="main", help="git revision to compare with")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--scenario", default="storm.yaml")
    ap.add_argument("--bots", type=int, default=0,
                    help="tile the scenario to this many bots, as bench_ecosim.py does "
                         "(the base revision needs bench/bench_ecosim.py's tiled())")
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (apt-get install valgrind)")
    with tempfile.TemporaryDirectory() as tmp:
        base_dir = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_dir), args.base],
                       cwd=ROOT, check=True)
        try:
            ours = loop_instructions(ROOT, args.scenario, args.duration, args.bots)
            theirs = loop_instructions(base_dir, args.scenario, args.duration, args.bots)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_dir)], cwd=ROOT,
                           check=False)
    tiled = f" tiled to {args.bots} bots" if args.bots else ""
    print(f"{args.scenario}{tiled}, {args.duration:g} s simulated: this tree {ours / 1e9:.3f} G "
          f"instructions, base {args.base} {theirs / 1e9:.3f} G, ratio {ours / theirs:.3f}")


if __name__ == "__main__":
    main()
