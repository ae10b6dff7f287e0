"""A learner on the tracker env (``ecosim/Tracker-v0``): any ``learning.make`` method
through the Controller protocol, against a uniform random choice of pan steps.

The Controller protocol is four calls that work for any discrete environment; here the
states are Alg. 1's pixel columns, the actions the pan step sizes, the rewards Eq. 21,
and a tracker episode's end (``truncated``) ends the learner's episode::

    python examples/tracker_learning.py                    # IRC, 1000 decision steps each
    python examples/tracker_learning.py --method ac --budget 1000
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np

import learning
import vision.env  # noqa: F401 - registers ecosim/Tracker-v0


def run(method: str, budget: int, seed: int) -> list[float]:
    """``budget`` decision steps; the mean reward of each tracker episode."""
    env = gymnasium.make("ecosim/Tracker-v0", camera="synthetic", servo="emulated",
                         faster_than_real_time=True)
    actions = tuple(range(env.action_space.n))
    ctl = learning.make(method, seed=seed)
    s, _ = env.reset(seed=seed)
    curve, rewards = [], []
    for _ in range(budget):
        a = ctl.act(int(s), actions)
        s_next, r, terminated, truncated, _ = env.step(a)
        ctl.observe(int(s), a, r, int(s_next))
        rewards.append(r)
        s = s_next
        if terminated or truncated:
            ctl.end_episode()
            curve.append(float(np.mean(rewards)))
            rewards = []
            s, _ = env.reset()
    env.close()
    return curve


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="irc", help="any name learning.make knows")
    ap.add_argument("--budget", type=int, default=1000, help="decision steps per run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--blocks", type=int, default=5)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    learned = run(args.method, args.budget, args.seed)
    rnd = run("random", args.budget, args.seed)
    n = min(args.blocks, len(learned), len(rnd))
    print(f"tracker, seed {args.seed}, {args.budget} decisions: {len(learned)} episodes")
    print(f"block  {args.method:>8}  random   (mean Eq. 21 reward per decision)")
    if n:
        for i, (a, b) in enumerate(zip(np.array_split(learned, n), np.array_split(rnd, n))):
            print(f"{i:5d}  {a.mean():8.4f}  {b.mean():6.4f}")
    print(f"overall {np.mean(learned) if learned else float('nan'):.4f} vs"
          f" {np.mean(rnd) if rnd else float('nan'):.4f}  ({time.perf_counter() - t0:.1f} s wall)")


if __name__ == "__main__":
    main()
