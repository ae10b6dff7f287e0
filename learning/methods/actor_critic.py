"""Actor-critic: AC (Alg. 4, Eq. 27-28) and rough coverage actor-critic ACRC (Alg. 5, Eq. 29).

The actor is a Gibbs softmax over preferences (Eq. 24); the critic V(s) is, as Alg. 4
writes it, the incremental mean of the *immediate* rewards received in s (Eq. 18 with
w_i = 1, using Count(s)) — not a value of returns.  The TD error of Eq. 27 therefore
compares r + γ V(s') with the mean immediate reward of s.  ACRC subtracts the rough
coverage reference reward r̄ (Eq. 26, recomputed at every episode end) from δ (Eq. 29).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable
from typing import Any, ClassVar

from learning.controller import Params as ParamsBase
from learning.controller import register
from learning.ethogram import Ethogram
from learning.methods.base import (
    PreferenceController,
    PreferenceParams,
    RoughParams,
    RoughReference,
    unit_interval,
)

__all__ = ["AC", "ACRC", "ACParams", "ACRCParams"]


@dataclasses.dataclass(frozen=True)
class ACParams(PreferenceParams):
    """Hyperparameters of the actor-critic method (Alg. 4)."""

    beta: float = 0.1
    """Preference step size β in (0, 1] (Eq. 28; Eq. 29 in ACRC)."""
    gamma: float = 1.0
    """Discount rate γ in [0, 1] (Eq. 27)."""

    def validate(self) -> None:
        super().validate()
        unit_interval("beta", self.beta, open_low=True)
        unit_interval("gamma", self.gamma, open_low=False)


@register
class AC(PreferenceController):
    """Actor-critic (Alg. 4).

    Knowledge: ``p`` (preferences), ``V`` (critic, mean immediate reward per state) and
    ``count`` (Count(s)).  Ethogram: ``p`` the preferences at decision time (``record_p``),
    ``q`` NaN (no action-value estimate), ``r_ref`` NaN (no reference reward).
    """

    name = "ac"
    Params: ClassVar[type[ParamsBase]] = ACParams
    knowledge_fields: ClassVar[tuple[str, ...]] = ("p", "V", "count")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.V: dict[Hashable, float] = {}
        self.count: dict[Hashable, int] = {}  # Alg. 4: Count(s) <- 0
        self._beta = float(self.params.beta)
        self._gamma = float(self.params.gamma)

    def _delta(self, s: Hashable, r: float, s_next: Hashable) -> float:
        n = self.count.get(s, 0) + 1  # Alg. 4: Count(s) <- Count(s) + 1
        self.count[s] = n
        v = self.V.get(s, 0.0)
        v = v + (r - v) / n  # Alg. 4: V(s) <- V(s) + 1/Count(s) [r - V(s)]
        self.V[s] = v
        # Eq. 27: delta = r + gamma V(s') - V(s)
        return r + self._gamma * self.V.get(s_next, 0.0) - v

    def _update(self, s: Hashable, a: Hashable, r: float, s_next: Hashable, p_sa: float):
        delta = self._delta(s, r, s_next)
        p_sa = p_sa + self._beta * delta  # Eq. 28: p(s,a) <- p(s,a) + beta delta
        self.p[(s, a)] = p_sa
        return p_sa, float("nan")


@dataclasses.dataclass(frozen=True)
class ACRCParams(RoughParams, ACParams):
    """Hyperparameters of the rough coverage actor-critic method (Alg. 5): AC's β and γ
    and the rough reference's options."""


@register
class ACRC(RoughReference, AC):
    """Rough coverage actor-critic (Alg. 5).

    Knowledge: as AC plus ``r_bar`` and ``r_bar_a``.  Ethogram: as AC, with ``r_ref`` the
    r̄ used for the chosen action.
    """

    name = "acrc"
    Params = ACRCParams
    knowledge_fields = ("p", "V", "count", "r_bar", "r_bar_a")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._init_reference()

    def _update(self, s: Hashable, a: Hashable, r: float, s_next: Hashable, p_sa: float):
        delta = self._delta(s, r, s_next)  # Alg. 5: Count, V(s) and Eq. 27 as Alg. 4
        r_bar = self.reference(a)
        p_sa = p_sa + self._beta * (delta - r_bar)  # Eq. 29: p <- p + beta [delta - r_bar]
        self.p[(s, a)] = p_sa
        return p_sa, r_bar

    def end_episode(self) -> Ethogram:
        """Close the episode; r̄ <- Eq. 26 on the discretised ethogram (Alg. 5)."""
        self._last = None
        return self._end_with_coverage()
