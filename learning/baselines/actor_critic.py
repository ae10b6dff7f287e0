"""One-step actor-critic with a TD(0) critic (Sutton & Barto 2nd ed., §13.5), tabular.

Actor: softmax in action preferences, pi(a | s) = exp h(s, a) / sum_b exp h(s, b)
(Eq. 13.2).  Critic: V(s), 0 for a state never acted in (terminal).  After (s, a, r, s')::

    delta  = r + gamma V(s') - V(s)                                  (§13.5; Eq. 6.5)
    V(s)  += alpha_v delta                                           (critic, TD(0))
    h(s, b) += alpha I delta (1{b = a} - pi(b | s))                  (actor: grad ln pi)
    I     *= gamma

I = 1 at the start of each episode (the book's episodic pseudocode).

Ethogram: ``p`` is h(s, a) after the update, ``q`` NaN, ``r_ref`` the critic's V(s)
before the update.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.baselines.tabular import TabularController
from learning.controller import Params, check_range, register
from learning.ethogram import Ethogram

__all__ = ["ActorCriticTD", "ActorCriticTDParams"]


@dataclasses.dataclass(frozen=True)
class ActorCriticTDParams(Params):
    """Hyperparameters of the one-step actor-critic."""

    alpha: float = 0.2
    """actor step size alpha (the book's alpha^theta), in (0, 10]."""
    alpha_v: float = 0.2
    """critic step size alpha_v (the book's alpha^w) in (0, 1]."""
    gamma: float = 0.95
    """discount rate gamma in [0, 1]."""

    def validate(self) -> None:
        check_range("alpha", self.alpha, 0.0, 10.0, lo_open=True)
        check_range("alpha_v", self.alpha_v, 0.0, 1.0, lo_open=True)
        check_range("gamma", self.gamma, 0.0, 1.0)


@register
class ActorCriticTD(TabularController):
    """One-step actor-critic: a TD(0) critic V and a softmax actor over preferences h."""

    name = "ac_td"
    Params = ActorCriticTDParams
    knowledge_fields = ("h", "V")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.h: dict[Hashable, dict[Hashable, float]] = {}
        self.V: dict[Hashable, float] = {}
        self._I = 1.0

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        a = self._act_softmax(self.h, state, actions, explore)  # softmax in h, Eq. 13.2
        if explore:
            self.V.setdefault(state, 0.0)
        return a

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        p = self.params
        actions, i, row, w, z = self._gibbs_recall(self.h, state, action)  # pi(b|s) = w_b / z
        v = self.V.get(state, 0.0)
        delta = float(reward) + p.gamma * self.V.get(next_state, 0.0) - v  # TD error, Eq. 6.5
        self.V[state] = v + p.alpha_v * delta  # critic: w += alpha^w delta grad v (§13.5)
        # actor: theta += alpha I delta grad ln pi(A|S) (§13.5; Eq. 13.2's softmax)
        vals = self._ascend_ln_pi(row, actions, i, w, z, p.alpha * self._I * delta)
        self._I *= p.gamma  # I <- gamma I (§13.5)
        self.ethogram.record(t, state, pc, actions, i, tuple(vals), None, reward, v, extra)
        self._last = None

    def end_episode(self) -> Ethogram:
        self._I = 1.0
        self._last = None
        return self.ethogram.finish()
