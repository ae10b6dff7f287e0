"""Benchmark: decisions per second of the seven methods, and RCRC's end_episode.

Targets (issue 3): act + observe on an 18-state, 8-action problem ≥ 100,000 decisions/s on
one core for IRC and AC; ``end_episode`` for RCRC on a 40-step, 8-action episode ≤ 1 ms.

Baselines measured in the same run: a straightforward numpy controller (softmax with
``np.exp`` and ``rng.choice`` per decision) for the decision rate, and the pandas route
(``to_pandas`` + ``roughsets.discretize`` + ``average_coverage(by_action=True)``) for the
episode end.  Best and median of several repeats are printed, since the machine is shared.

Run: ``python bench/bench_learning.py [--repeats 5] [--steps 200000] [--episodes 2000]
[--clock wall|cpu]``
"""

from __future__ import annotations

import os
import statistics

import numpy as np

import learning
from learning import roughsets

import clocks  # bench/clocks.py, beside this script

N_STATES, N_ACTIONS = 18, 8


class NumpyIRC:
    """The obvious numpy implementation of Alg. 2, as the baseline."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.p = np.zeros((N_STATES, N_ACTIONS))
        self.r_bar = 0.0

    def act(self, s: int, actions) -> int:
        e = np.exp(self.p[s] - self.p[s].max())
        return int(self.rng.choice(N_ACTIONS, p=e / e.sum()))

    def observe(self, s: int, a: int, r: float, s2: int) -> None:
        self.p[s, a] += 0.1 * (r - self.r_bar)
        self.r_bar += 0.1 * (r - self.r_bar)


def _workload(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return rng.integers(N_STATES, size=n).tolist(), rng.random(n).tolist()


def decisions_per_second(ctl, n: int) -> float:
    """act + observe rate of the baseline controller."""
    states, rewards = _workload(n)
    actions = tuple(range(N_ACTIONS))
    t0 = _clock()
    s = states[0]
    for k in range(n - 1):
        a = ctl.act(s, actions)
        s2 = states[k + 1]
        ctl.observe(s, a, rewards[k], s2)
        s = s2
    return (n - 1) / (_clock() - t0)


def rate(name: str, n: int) -> float:
    """Decisions/s for one method: act+observe over n steps, ethogram drained per episode."""
    ctl = learning.make(name, seed=1)
    states, rewards = _workload(n)
    actions = tuple(range(N_ACTIONS))
    s = states[0]
    steps = 0
    elapsed = 0.0
    for start in range(0, n - 1, 40):
        stop = min(start + 40, n - 1)
        t0 = _clock()
        for k in range(start, stop):
            a = ctl.act(s, actions)
            s2 = states[k + 1]
            ctl.observe(s, a, rewards[k], s2)
            s = s2
        elapsed += _clock() - t0
        steps += stop - start
        ctl.end_episode()  # not timed: the episode end is measured on its own
    return steps / elapsed


def _timed_episode_ends(ctl, repeats: int, finish) -> list[float]:
    """Play ``repeats`` 40-step, 8-action episodes with ``ctl``; time ``finish(ctl)`` at
    each end."""
    rng = np.random.default_rng(3)
    actions = tuple(range(N_ACTIONS))
    out = []
    for _ in range(repeats):
        s = int(rng.integers(N_STATES))
        for _ in range(40):
            a = ctl.act(s, actions)
            s2 = int(rng.integers(N_STATES))
            ctl.observe(s, a, float(rng.random()), s2)
            s = s2
        t0 = _clock()
        finish(ctl)
        out.append(_clock() - t0)
    return out


def end_episode_times(name: str, repeats: int) -> list[float]:
    """Seconds per end_episode of a 40-step, 8-action episode (the recorder's finish included)."""
    return _timed_episode_ends(learning.make(name, seed=2), repeats, lambda c: c.end_episode())


def _pandas_reference(ctl) -> None:
    df = ctl.end_episode().to_pandas()
    roughsets.average_coverage(roughsets.discretize(df, ["p", "r"]), ["s", "pc", "a", "p", "r"],
                               by_action=True)


def pandas_end_episode_times(repeats: int) -> list[float]:
    """The same episode end through pandas (baseline for the numpy fast path)."""
    # irc only produces ethograms of the same shape; the timed work is the pandas route
    return _timed_episode_ends(learning.make("irc", seed=2), repeats, _pandas_reference)


_clock = clocks.CLOCKS["wall"]


def main() -> None:
    global _clock
    ap = clocks.parser(__doc__)
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--episodes", type=int, default=2000, help="episode ends timed per method")
    args = ap.parse_args()
    _clock = clocks.CLOCKS[args.clock]
    print(f"load average: {os.getloadavg()}; {os.cpu_count()} cores; {args.clock} clock; "
          f"best / median of {args.repeats} repeats\n")

    base = []
    for _ in range(args.repeats):
        ctl = NumpyIRC(np.random.default_rng(1))
        base.append(decisions_per_second(ctl, args.steps // 10))
    b_best = max(base)
    print(f"{'baseline numpy IRC':<22} best {b_best:>10,.0f}/s  "
          f"median {statistics.median(base):>10,.0f}/s")
    for name in ("irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe"):
        rs = [rate(name, args.steps) for _ in range(args.repeats)]
        best = max(rs)
        flag = "  (target >= 100,000)" if name in ("irc", "ac") else ""
        print(f"{name:<22} best {best:>10,.0f}/s  median {statistics.median(rs):>10,.0f}/s"
              f"  x{best / b_best:.1f} baseline{flag}")

    print()
    reps = args.episodes
    pd_t = pandas_end_episode_times(max(1, reps // 4))
    print(f"{'baseline pandas end':<22} best {min(pd_t) * 1e3:.3f} ms  median "
          f"{statistics.median(pd_t) * 1e3:.3f} ms")
    for name in ("rcrc", "acrc", "toe", "eoe", "mc", "irc", "ac"):
        ts = end_episode_times(name, reps)
        med = statistics.median(ts)
        flag = "  (target <= 1 ms)" if name == "rcrc" else ""
        print(f"{name + ' end_episode':<22} best {min(ts) * 1e3:.3f} ms  median {med * 1e3:.3f} ms"
              f"  x{statistics.median(pd_t) / med:.1f} faster than pandas{flag}")


if __name__ == "__main__":
    main()
