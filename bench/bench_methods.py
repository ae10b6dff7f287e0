"""Decisions per second of the textbook baselines on an 18-state, 8-action problem.

Measures ``act`` + ``observe`` (the per-step cost of a controller, ethogram recording
included) for each baseline on ``learning.problems.RandomMDP(18, 8)``, against a naive
Q-learning that does the same work with numpy per step (``rng.random()``, ``np.argmax``
on an array row, numpy scalar arithmetic) in the same run, and reports absolute figures
and the ratio.  ``end_episode`` (the ethogram's expansion into columns, and mc_wis's
backward pass) is timed separately, per decision.

The environment's step is a table look-up with pre-drawn outcome indices, the same for
every contestant; its cost alone is measured too and subtracted for the "net" figures.

With ``--figures`` it measures instead the two learning figures of issue 6, seed by seed:
the episode at which Q-learning's greedy policy first becomes (and stays) optimal on the
deterministic maze, and mc_wis's final greedy return on the slippery cliff as a fraction
of the optimum (parameters of ``learning.problems.compare.BENCH_PARAMS``).

Usage::

    python bench/bench_methods.py [--steps 200000] [--repeats 5] [--episode 1000]
    python bench/bench_methods.py --figures [--seeds 10]

Also rebuild the comparison table of the docs with ``ecosim bench-methods`` (see
docs/baselines.md).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import learning
from learning.baselines import BASELINES
from learning.ethogram import EthogramRecorder
from learning.problems import RandomMDP


class NaiveNumpyQ:
    """Q-learning the straightforward numpy way: generator calls and array ops every step.

    It records the same ethogram step as the baselines (``EthogramRecorder.record`` with
    the row's values), so the two do the same work.
    """

    def __init__(self, n_states: int, n_actions: int, *, alpha=0.1, gamma=0.95, epsilon=0.1,
                 seed=0):
        self.Q = np.zeros((n_states, n_actions))
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.rng = np.random.default_rng(seed)
        self.ethogram = EthogramRecorder(0)

    def act(self, state, actions, *, explore=True):
        if self.rng.random() < self.epsilon:
            return actions[self.rng.integers(len(actions))]
        row = self.Q[state]
        best = np.flatnonzero(row == row.max())
        return actions[best[self.rng.integers(len(best))]]  # ties at random, as the baselines

    def observe(self, state, action, reward, next_state):
        r_ref = self.Q[state].max()
        q = self.Q[state, action]
        target = reward + self.gamma * self.Q[next_state].max()
        self.Q[state, action] = q + self.alpha * (target - q)
        vals = self.Q[state].tolist()
        self.ethogram.record(None, state, None, range(len(vals)), action, vals, vals, reward, r_ref)

    def end_episode(self):
        return self.ethogram.finish()


def _env(problem: RandomMDP, steps: int, seed: int):
    """(outcome table, pre-drawn outcome choices): a cheap, identical step for all."""
    table = {}
    for s in problem.states():
        for a in problem.actions(s):
            outs = [(r, s2) for _, r, s2, done in problem.transitions(s, a) if not done]
            table[s, a] = outs
    picks = np.random.default_rng(seed).integers(0, 3, steps).tolist()
    return table, picks


def _time(ctl, problem, table, picks, episode: int) -> tuple[float, float, float]:
    """(seconds of act + observe + env, seconds of end_episode, seconds of env alone)."""
    actions = problem.actions(0)
    s = 0
    t_step = t_end = 0.0
    n = len(picks)
    for start in range(0, n, episode):
        chunk = picks[start:start + episode]
        t0 = time.perf_counter()
        for k in chunk:
            a = ctl.act(s, actions)
            outs = table[s, a]
            r, s2 = outs[k % len(outs)]
            ctl.observe(s, a, r, s2)
            s = s2
        t1 = time.perf_counter()
        ctl.end_episode()
        t_step += t1 - t0
        t_end += time.perf_counter() - t1
    # the environment alone, with a fixed action
    t0 = time.perf_counter()
    s = 0
    for k in picks:
        outs = table[s, 3]
        r, s2 = outs[k % len(outs)]
        s = s2
    t_env = time.perf_counter() - t0
    return t_step, t_end, t_env


def figures(seeds: int) -> None:
    """Q-learning on the maze and mc_wis on the slippery cliff, per seed (exact evaluation)."""
    from learning.problems import make_problem
    from learning.problems.compare import run_trial

    maze = make_problem("maze")
    print(f"q_learning on maze (optimum {maze.optimal_return():.4f}), 500 episodes, "
          "greedy policy evaluated every 10 episodes")
    firsts = []
    for seed in range(seeds):
        tr = run_trial("q_learning", maze, seed, 500, 50, label="maze")
        opt = [r >= maze.optimal_return() - 1e-12 for r in tr.returns]
        stays = next((e for k, e in enumerate(tr.episodes) if all(opt[k:])), None)
        first = next((e for e, o in zip(tr.episodes, opt) if o), None)
        firsts.append(stays)
        print(f"  seed {seed}: first optimal at episode {first}, optimal from episode {stays} on; "
              f"final {tr.returns[-1]:.4f}")
    ok = [f for f in firsts if f is not None]
    print(f"  optimal and staying so by episode {max(ok) if ok else '-'} "
          f"in {len(ok)}/{seeds} seeds")
    cliff = make_problem("cliff")
    for episodes in (5000, 20000):
        print(f"mc_wis on cliff (optimum {cliff.optimal_return():.4f}), {episodes} episodes")
        fr = []
        for seed in range(seeds):
            tr = run_trial("mc_wis", cliff, seed, episodes, 4, label="cliff")
            fr.append(tr.returns[-1] / cliff.optimal_return())
        print("  final greedy return / optimum per seed: " + " ".join(f"{f:.3f}" for f in fr))
        print(f"  within 5%: {sum(f >= 0.95 for f in fr)}/{seeds}; mean {np.mean(fr):.3f}, "
              f"worst {min(fr):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", action="store_true", help="the learning figures, not speed")
    ap.add_argument("--seeds", type=int, default=10, help="seeds for --figures")
    ap.add_argument("--steps", type=int, default=200_000, help="decisions per measurement")
    ap.add_argument("--repeats", type=int, default=5, help="measurements per contestant")
    ap.add_argument("--episode", type=int, default=1000, help="decisions per episode")
    args = ap.parse_args()
    if args.figures:
        figures(args.seeds)
        return
    problem = RandomMDP(18, 8, seed=0)
    table, picks = _env(problem, args.steps, seed=1)
    contestants = {name: (lambda name=name: learning.make(name, seed=0)) for name in BASELINES}
    contestants["random"] = lambda: learning.make("random", seed=0)
    contestants["naive numpy Q-learning"] = lambda: NaiveNumpyQ(18, 8, seed=0)
    print(f"18 states x 8 actions, {args.steps:,} decisions x {args.repeats} repeats, "
          f"episodes of {args.episode}; load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores (one core used)")
    print(f"{'method':<24} {'act+observe /s (best)':>22} {'median':>10} {'net of env':>11} "
          f"{'end_episode us/dec':>19} {'vs naive':>9}")
    runs: dict[str, list[tuple[float, float, float]]] = {name: [] for name in contestants}
    for _ in range(args.repeats):  # round-robin, so that every contestant sees the same load
        for name, factory in contestants.items():
            runs[name].append(_time(factory(), problem, table, picks, args.episode))
    results = {}
    for name, rs in runs.items():
        rates = [args.steps / t for t, _, _ in rs]
        net = [args.steps / max(t - e, 1e-9) for t, _, e in rs]
        end_us = min(te for _, te, _ in rs) / args.steps * 1e6
        results[name] = (max(rates), statistics.median(rates), max(net), end_us)
    naive = results["naive numpy Q-learning"][0]
    for name, (best, med, net, end_us) in results.items():
        print(f"{name:<24} {best:>22,.0f} {med:>10,.0f} {net:>11,.0f} {end_us:>19.2f} "
              f"{best / naive:>8.1f}x")


if __name__ == "__main__":
    main()
