"""The k-armed Gaussian bandit (Sutton & Barto 2nd ed., §2.3, the 10-armed testbed)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from learning import seeding
from learning.controller import check_range
from learning.errors import ParameterError
from learning.problems.base import Problem, Transition

__all__ = ["Bandit"]


class Bandit(Problem):
    """k arms; arm a pays N(mu_a, sigma^2); the means mu_a ~ N(0, 1) are drawn from ``seed``.

    One pull per episode (``horizon = 1``, one state ``"bandit"``, terminal ``"pulled"``),
    so every episode is one decision and the exact optimum is max_a mu_a.

    Args:
        k: number of arms.
        sigma: standard deviation of a pull's reward around the arm's mean.
        seed: seed of the arms' means (the problem instance, not the episodes).
    """

    gamma = 1.0
    horizon = 1
    STATE = "bandit"
    TERMINAL = "pulled"

    def __init__(self, k: int = 10, *, sigma: float = 1.0, seed: int = 0) -> None:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
            raise ParameterError(f"'k' must be an integer >= 2 (got {k!r})")
        self.k = int(k)
        self.sigma = check_range("sigma", sigma, 0.0, float("inf"), hi_open=True)
        self.seed = seed
        self.means = seeding.generator(seed).normal(0.0, 1.0, self.k)
        self._arms = tuple(range(self.k))
        self.name = f"bandit{self.k}"

    def states(self) -> tuple[Hashable, ...]:
        return (self.STATE,)

    def actions(self, state: Any) -> tuple[Hashable, ...]:
        return self._arms

    def start_distribution(self) -> Sequence[tuple[float, Hashable]]:
        return ((1.0, self.STATE),)

    def transitions(self, state: Any, action: Any) -> Sequence[Transition]:
        return ((1.0, float(self.means[action]), self.TERMINAL, True),)

    def reset(self, rng: np.random.Generator) -> Hashable:
        return self.STATE

    def step(self, state: Any, action: Any, rng: np.random.Generator):
        if action not in self._arms:
            raise ParameterError(f"{self.name}: no arm {action!r} (arms 0..{self.k - 1})")
        return float(self.means[action] + self.sigma * rng.standard_normal()), self.TERMINAL, True
