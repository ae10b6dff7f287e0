"""The gradient bandit algorithm (Sutton & Barto 2nd ed., §2.8), one bandit per state.

Preferences H(s, a) give pi(a | s) = exp H(s, a) / sum_b exp H(s, b) (Eq. 2.11).  After
reward R for action A in state s (Eq. 2.12)::

    H(s, A) <- H(s, A) + alpha (R - R_bar(s)) (1 - pi(A | s))
    H(s, a) <- H(s, a) - alpha (R - R_bar(s)) pi(a | s)        for a != A

R_bar(s) is the average of the rewards received in s before this one (R_bar = R on the
first visit, as in the book's final edition), or 0 with ``baseline=False``.  The next
state is ignored: it is a bandit, crediting only the immediate reward.

Ethogram: ``p`` is H(s, a) after the update, ``q`` NaN, ``r_ref`` the baseline R_bar(s).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.baselines.tabular import TabularController
from learning.controller import Params, check_range, register
from learning.errors import ParameterError
from learning.ethogram import Ethogram

__all__ = ["GradientBandit", "GradientBanditParams"]


@dataclasses.dataclass(frozen=True)
class GradientBanditParams(Params):
    """Hyperparameters of the gradient bandit."""

    alpha: float = 0.1
    """step size alpha of the preferences, > 0."""
    baseline: bool = True
    """use the average-reward baseline R_bar (False: R_bar = 0)."""

    def validate(self) -> None:
        check_range("alpha", self.alpha, 0.0, math.inf, lo_open=True, hi_open=True)
        if not isinstance(self.baseline, bool):
            raise ParameterError(f"'baseline' must be true or false (got {self.baseline!r})")


@register
class GradientBandit(TabularController):
    """Stochastic gradient ascent on softmax preferences with an average-reward baseline."""

    name = "gradient_bandit"
    Params = GradientBanditParams
    knowledge_fields = ("H", "r_bar", "n")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.H: dict[Hashable, dict[Hashable, float]] = {}
        self.r_bar: dict[Hashable, float] = {}
        self.n: dict[Hashable, int] = {}

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        return self._act_softmax(self.H, state, actions, explore)  # softmax in H, Eq. 2.11

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        actions, i, row, w, z = self._gibbs_recall(self.H, state, action)  # pi(b|s) = w_b / z
        reward = float(reward)
        n = self.n.get(state, 0)
        if self.params.baseline:
            r_bar = self.r_bar[state] if n else reward  # R_bar_1 = R_1: no update on a first visit
        else:
            r_bar = 0.0
        # Eq. 2.12: H(A) += alpha (R - R_bar)(1 - pi(A)); H(a) -= alpha (R - R_bar) pi(a), a != A
        vals = self._ascend_ln_pi(row, actions, i, w, z, self.params.alpha * (reward - r_bar))
        self.n[state] = n + 1
        mean = self.r_bar.get(state, 0.0)
        self.r_bar[state] = mean + (reward - mean) / (n + 1)  # sample mean, incremental (Eq. 2.3)
        self.ethogram.record(t, state, pc, actions, i, tuple(vals), None, reward, r_bar, extra)
        self._last = None

    def end_episode(self) -> Ethogram:
        self._last = None
        return self.ethogram.finish()
