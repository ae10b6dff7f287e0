"""Speed of the decision boundary: the PettingZoo env against ``ecosim run``, and
``ecosim run`` after the change against a base revision, both measured in the same run.

Figures (issue 9):

  (i)  storm.yaml stepped through ``ecosim.env.parallel_env`` with uniform random masked
       actions (a numpy generator choosing among each agent's mask in Python, as an
       outside agent would) against ``ecosim run --method random`` on the same scenario
       and seed: simulated seconds per wall second, the ratio env / run (goal >= 0.7).
  (ii) ``ecosim run`` (the real command, the scenario's own method) of this tree against
       a temporary ``git worktree`` of ``--base`` (default ``main``): the ratio of their
       speeds (goal: within 5%).

``ecosim run`` speeds are the manifest's ``timing.sim_s_per_wall_s`` (the simulation
loop with its writer, no start-up) and simulated seconds per CPU second of the runner's
process (``timing.cpu_s``, less sensitive to a loaded machine).  Runs are interleaved
(env, run, base, env, ...) so a burst of load elsewhere falls on all of them; each figure
is the median over ``--repeat`` runs and the median of the per-round ratios is reported
beside it.

Usage:  python bench/bench_env.py [--repeat 5] [--duration 300] [--seed 1] [--base main]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ecosim.env import parallel_env  # noqa: E402

SCENARIO = ROOT / "scenarios" / "storm.yaml"


def env_speed(duration: float, seed: int) -> tuple[float, float]:
    """Simulated s per wall s (and per CPU s) of parallel_env with random masked actions."""
    rng = np.random.default_rng(seed)
    env = parallel_env(SCENARIO, seed=seed, max_time=duration)
    t0, c0 = time.perf_counter(), time.process_time()
    obs, _ = env.reset()
    while env.agents:
        actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        obs, *_ = env.step(actions)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return env.world.now / wall, env.world.now / cpu


def run_speed(tree: Path, duration: float, seed: int, method: str | None) -> tuple[float, float]:
    """``ecosim run`` from source tree ``tree`` (its own packages first on the path):
    simulated s per wall s and per CPU s of the runner's process (its manifest)."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "ecosim", "run", str(tree / "scenarios" / "storm.yaml"),
               "--seed", str(seed), "--duration", str(duration), "--out", out, "-q"]
        if method:
            cmd += ["--method", method]
        done = subprocess.run(cmd, cwd=tree, capture_output=True, text=True)
        if done.returncode:
            raise SystemExit(f"{' '.join(cmd)} failed in {tree}:\n{done.stderr}")
        (manifest,) = Path(out).glob("*/manifest.json")
        m = json.loads(manifest.read_text())
        return (float(m["timing"]["sim_s_per_wall_s"]),
                m["counts"]["sim_time"] / m["timing"]["cpu_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--base", default="main", help="git revision to compare ecosim run with")
    args = ap.parse_args()
    base_dir = Path(tempfile.mkdtemp(prefix="bench-env-base-"))
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_dir), args.base],
                   cwd=ROOT, check=True)
    rev = subprocess.run(["git", "rev-parse", "--short", args.base], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()
    print(f"# bench_env   storm.yaml, {args.duration:g} s simulated, seed {args.seed};"
          f" {args.repeat} interleaved rounds; load average {os.getloadavg()[0]:.2f}"
          f" on {os.cpu_count()} cores; this tree {head}, base {args.base} ({rev})")
    env_s, rnd_s, new_s, old_s = [], [], [], []
    try:
        for k in range(args.repeat):
            env_s.append(env_speed(args.duration, args.seed))
            rnd_s.append(run_speed(ROOT, args.duration, args.seed, "random"))
            new_s.append(run_speed(ROOT, args.duration, args.seed, None))
            old_s.append(run_speed(base_dir, args.duration, args.seed, None))
            print(f"  round {k}: env {env_s[-1][0]:6.1f}  run random {rnd_s[-1][0]:6.1f}  "
                  f"run {new_s[-1][0]:6.1f}  base {old_s[-1][0]:6.1f} sim s / wall s"
                  f"   (load {os.getloadavg()[0]:.1f})", flush=True)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(base_dir)], cwd=ROOT,
                       check=False)
    med = statistics.median

    def ratio(xs, ys, i):
        return med(x[i] / y[i] for x, y in zip(xs, ys))

    def col(xs, i):
        return med(x[i] for x in xs)

    r1, r1c = ratio(env_s, rnd_s, 0), ratio(env_s, rnd_s, 1)
    r2, r2c = ratio(new_s, old_s, 0), ratio(new_s, old_s, 1)
    print("medians                                  wall            CPU   (sim s per s)")
    print(f"(i)  parallel_env, random masked actions  {col(env_s, 0):8.1f}  {col(env_s, 1):8.1f}")
    print(f"     ecosim run --method random           {col(rnd_s, 0):8.1f}  {col(rnd_s, 1):8.1f}")
    print(f"     ratio env / run                      {r1:8.3f}  {r1c:8.3f}   (goal >= 0.7:"
          f" {'PASS' if r1 >= 0.7 else 'MISS'})")
    print(f"(ii) ecosim run, this tree ({head})        {col(new_s, 0):8.1f}  {col(new_s, 1):8.1f}")
    print(f"     ecosim run, base {args.base} ({rev})   {col(old_s, 0):8.1f}  {col(old_s, 1):8.1f}")
    print(f"     ratio this / base                    {r2:8.3f}  {r2c:8.3f}   (goal >= 0.95:"
          f" {'PASS' if r2 >= 0.95 else 'MISS'})")
    print(f"# load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
