"""A random tabular MDP of given size (the 18-state, 8-action problem of the speed bench)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from learning import seeding
from learning.controller import check_range
from learning.errors import ParameterError
from learning.problems.base import Problem, Transition

__all__ = ["RandomMDP"]

TERMINAL = "end"


class RandomMDP(Problem):
    """States 0..n-1, actions 0..m-1; each (s, a) leads to ``branching`` random successors.

    The successor probabilities are Dirichlet(1) draws, the rewards of the outcomes
    N(0, 1) draws, and every outcome ends the episode with probability ``p_end`` (a
    separate outcome to the terminal ``"end"`` with reward 0).  All of it is fixed by
    ``seed``; the start state is uniform.

    Args:
        n_states: number of states (18 like the ecosystem's Table 4).
        n_actions: actions per state.
        branching: successors per (s, a).
        p_end: probability that a step ends the episode.
        gamma: discount of the objective.
        horizon: an episode is cut after this many steps.
        seed: seed of the MDP instance.
    """

    def __init__(
        self,
        n_states: int = 18,
        n_actions: int = 8,
        *,
        branching: int = 3,
        p_end: float = 0.05,
        gamma: float = 0.9,
        horizon: int = 50,
        seed: int = 0,
    ) -> None:
        counts = (("n_states", n_states), ("n_actions", n_actions), ("branching", branching))
        for label, v in counts:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ParameterError(f"{label!r} must be an integer >= 1 (got {v!r})")
        self.n_states, self.n_actions = int(n_states), int(n_actions)
        self.p_end = check_range("p_end", p_end, 0.0, 1.0)
        self.gamma = check_range("gamma", gamma, 0.0, 1.0, lo_open=True)
        self.horizon = int(horizon)
        self.name = f"mdp{self.n_states}x{self.n_actions}"
        rng = seeding.generator(seed)
        self._states = tuple(range(self.n_states))
        self._actions = tuple(range(self.n_actions))
        self._table: dict[tuple[int, int], tuple[Transition, ...]] = {}
        for s in self._states:
            for a in self._actions:
                succ = rng.choice(self.n_states, size=min(branching, self.n_states), replace=False)
                probs = rng.dirichlet(np.ones(len(succ)))
                rewards = rng.normal(0.0, 1.0, len(succ))
                out: list[Transition] = [((1 - self.p_end) * float(p), float(r), int(s2), False)
                       for p, r, s2 in zip(probs, rewards, succ)]
                if self.p_end > 0:
                    out.append((self.p_end, 0.0, TERMINAL, True))
                self._table[s, a] = tuple(out)

    def states(self) -> tuple[Hashable, ...]:
        return self._states

    def actions(self, state: Any) -> tuple[Hashable, ...]:
        return self._actions

    def start_distribution(self) -> Sequence[tuple[float, Hashable]]:
        return tuple((1.0 / self.n_states, s) for s in self._states)

    def transitions(self, state: Any, action: Any) -> Sequence[Transition]:
        return self._table[state, action]
