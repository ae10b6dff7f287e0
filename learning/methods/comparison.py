"""Reinforcement comparison: IRC (Alg. 2, Eq. 22-24) and RCRC (Alg. 3, Eq. 26).

Both keep preferences p(s, a) and choose by the Gibbs softmax (Eq. 24).  IRC compares each
reward with r̄, an exponential average of all rewards in all states (Eq. 23).  RCRC
compares it with the average lower rough coverage of the last episode's discretised
ethogram (Eq. 26), recomputed at every episode end; by default the average is taken over
the blocks of the action being judged (§1, §12.1), ``reference="overall"`` takes it over
all blocks.

Properties (the thesis's definitions, documented in docs/learning.md): both credit the
immediate reward only, so neither can learn a task whose reward comes later.  Whenever
B_*D is non-empty the overall Eq. 26 value is exactly 1/|𝓑|, which depends only on the
number of blocks and not on the rewards.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable
from typing import Any

from learning.controller import register
from learning.ethogram import Ethogram
from learning.methods.base import (
    PreferenceController,
    PreferenceParams,
    RoughParams,
    RoughReference,
    unit_interval,
)

__all__ = ["IRC", "RCRC", "IRCParams", "RCRCParams"]


@dataclasses.dataclass(frozen=True)
class IRCParams(PreferenceParams):
    """Hyperparameters of incremental reinforcement comparison (Alg. 2)."""

    beta: float = 0.1
    """Preference step size β in (0, 1] (Eq. 22)."""
    alpha: float = 0.1
    """Reference-reward step size α in (0, 1] (Eq. 23)."""

    def validate(self) -> None:
        super().validate()
        unit_interval("beta", self.beta, open_low=True)
        unit_interval("alpha", self.alpha, open_low=True)


@register
class IRC(PreferenceController):
    """Incremental reinforcement comparison (Alg. 2).

    Knowledge: ``p`` (preferences keyed by (s, a)) and ``r_bar`` (the reference reward).
    Ethogram: ``p`` the preferences of A(s) at decision time (``record_p``), ``q`` NaN,
    ``r_ref`` the r̄ the step's update compared with (before Eq. 23 moves it).
    """

    name = "irc"
    Params = IRCParams
    knowledge_fields = ("p", "r_bar")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.r_bar = 0.0
        self._beta = float(self.params.beta)
        self._alpha = float(self.params.alpha)

    def _update(self, s: Hashable, a: Hashable, r: float, s_next: Hashable, p_sa: float):
        r_bar = self.r_bar
        p_sa = p_sa + self._beta * (r - r_bar)  # Eq. 22: p(s,a) <- p(s,a) + beta [r - r_bar]
        self.p[(s, a)] = p_sa  # (pi(s, .) follows from p by Eq. 24 at the next act)
        self.r_bar = r_bar + self._alpha * (r - r_bar)  # Eq. 23: r_bar <- r_bar + alpha [r - r_bar]
        return p_sa, r_bar


@dataclasses.dataclass(frozen=True)
class RCRCParams(RoughParams):
    """Hyperparameters of rough coverage reinforcement comparison (Alg. 3)."""

    beta: float = 0.1
    """Preference step size β in (0, 1] (Alg. 3)."""

    def validate(self) -> None:
        super().validate()
        unit_interval("beta", self.beta, open_low=True)


@register
class RCRC(RoughReference, PreferenceController):
    """Rough coverage reinforcement comparison (Alg. 3).

    Knowledge: ``p``, ``r_bar`` (overall Eq. 26) and ``r_bar_a`` (Eq. 26 per action).
    Ethogram: ``p`` as IRC, ``q`` NaN, ``r_ref`` the r̄ used for the chosen action.
    """

    name = "rcrc"
    Params = RCRCParams
    knowledge_fields = ("p", "r_bar", "r_bar_a")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._init_reference()
        self._beta = float(self.params.beta)

    def _update(self, s: Hashable, a: Hashable, r: float, s_next: Hashable, p_sa: float):
        r_bar = self.reference(a)
        p_sa = p_sa + self._beta * (r - r_bar)  # Alg. 3: p(s,a) <- p(s,a) + beta [r - r_bar]
        self.p[(s, a)] = p_sa
        return p_sa, r_bar

    def end_episode(self) -> Ethogram:
        """Close the episode; r̄ <- Eq. 26 on the discretised ethogram (Alg. 3)."""
        self._last = None
        return self._end_with_coverage()
