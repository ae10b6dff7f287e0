"""Independent tabular Q-learning on the ecosystem, through PettingZoo's parallel API.

Every swarm is an independent Q-learner (Watkins's Q-learning, Sutton & Barto Eq. 6.8)
over the Table 4 states and the Table 5 actions its mask allows; the swarms share one
table (a swarm lives only seconds, the table outlives them).  Nothing here comes from
the project's controllers: only ``ecosim.env.parallel_env`` is used.  It prints the
learning curve (mean Table 6 reward per decision, in blocks of §7 episodes) beside a
uniform random policy over the masks, on the same scenario and seed::

    python examples/q_learning_parallel.py                      # storm, 600 s simulated
    python examples/q_learning_parallel.py --budget 120 --scenario calm
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ecosim.env import parallel_env


class QLearner:
    """Tabular Q-learning with epsilon-greedy choices restricted to the action mask."""

    def __init__(self, n_states: int = 18, n_actions: int = 12, *, alpha: float = 0.1,
                 gamma: float = 0.9, epsilon: float = 0.1, seed: int = 0) -> None:
        self.Q = np.zeros((n_states, n_actions))
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.rng = np.random.default_rng(seed)

    def act(self, s: int, mask: np.ndarray) -> int:
        """Epsilon-greedy over the allowed actions (ties broken at random)."""
        allowed = np.flatnonzero(mask)
        if self.rng.random() < self.epsilon:
            return int(self.rng.choice(allowed))
        q = self.Q[s, allowed]
        return int(self.rng.choice(allowed[q == q.max()]))

    def learn(self, s: int, a: int, r: float, s_next: int, mask_next: np.ndarray,
              terminal: bool) -> None:
        """Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)]."""
        best = 0.0 if terminal or not mask_next.any() else self.Q[s_next, mask_next == 1].max()
        self.Q[s, a] += self.alpha * (r + self.gamma * best - self.Q[s, a])  # Eq. 6.8


class RandomMasked:
    """Uniform random choice over the allowed actions (the baseline)."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, s: int, mask: np.ndarray) -> int:
        return int(self.rng.choice(np.flatnonzero(mask)))

    def learn(self, *args) -> None:
        pass


def run(policy, scenario: str, budget: float, seed: int) -> list[float]:
    """One run of ``budget`` simulated seconds; the mean reward of each §7 episode."""
    env = parallel_env(scenario, seed=seed, max_time=budget)
    obs, infos = env.reset()
    curve: list[float] = []
    while env.agents:
        actions = {a: policy.act(int(obs[a]["state"]), obs[a]["action_mask"]) for a in env.agents}
        nxt, rewards, terms, truncs, infos = env.step(actions)
        for a, act in actions.items():
            o = nxt[a]
            policy.learn(int(obs[a]["state"]), act, rewards[a], int(o["state"]),
                         o["action_mask"], terms[a])
        for info in infos.values():  # the same episode ends are reported to every agent
            curve.extend(e["mean_reward"] for e in info["episodes_ended"]
                         if e["mean_reward"] is not None)
            break
        obs = nxt
    env.close()
    return curve


def blocks(curve: list[float], n: int) -> list[float]:
    """Means of ``curve`` over ``n`` equal blocks (fewer when there are few episodes)."""
    parts = np.array_split(np.asarray(curve), min(n, len(curve))) if curve else []
    return [float(p.mean()) for p in parts]


def compare(run_fn, argv: list[str] | None = None, *, label: str = "") -> None:
    """Parse the command line, run Q-learning and the random baseline with ``run_fn``,
    print both curves."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="storm", help="scenario file or shipped name")
    ap.add_argument("--budget", type=float, default=600.0, help="simulated seconds per run")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--blocks", type=int, default=10)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    q = run_fn(QLearner(seed=args.seed), args.scenario, args.budget, args.seed)
    rnd = run_fn(RandomMasked(seed=args.seed), args.scenario, args.budget, args.seed)
    print(f"{args.scenario}{label}, seed {args.seed}, {args.budget:g} s simulated:"
          f" {len(q)} episodes (Q-learning), {len(rnd)} (random)")
    print("block  Q-learning  random   (mean Table 6 reward per decision)")
    for i, (a, b) in enumerate(zip(blocks(q, args.blocks), blocks(rnd, args.blocks))):
        print(f"{i:5d}  {a:10.4f}  {b:6.4f}")
    print(f"overall {np.mean(q) if q else float('nan'):.4f} vs"
          f" {np.mean(rnd) if rnd else float('nan'):.4f}  ({time.perf_counter() - t0:.1f} s wall)")


if __name__ == "__main__":
    compare(run)
