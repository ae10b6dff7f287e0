"""Off-policy Monte Carlo control with weighted importance sampling (Sutton & Barto 2nd ed., §5.7).

Behaviour b: epsilon-greedy on Q (ties at random), its probability b(A_t | S_t) kept for
each step.  Target pi: greedy on Q, ties to the first action of A(s) (deterministic, and
the same action ``act(..., explore=False)`` returns).  At the end of an episode, from the
last step backwards, with G = 0 and W = 1 (§5.7 box, incremental form Eq. 5.7-5.8)::

    G <- gamma G + R_{t+1}
    C(S_t, A_t) <- C(S_t, A_t) + W
    Q(S_t, A_t) <- Q(S_t, A_t) + W / C(S_t, A_t) [G - Q(S_t, A_t)]
    if A_t != pi(S_t): stop
    W <- W / b(A_t | S_t)

W and C are kept as logarithms (log C += W by log-add-exp), so W / C = exp(log W - log C)
never overflows however long the greedy tail: W / C is at most 1.

Ethogram: ``p`` and ``q`` are Q(s, a) in force during the episode, ``r_ref`` max_a Q(s, a).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.baselines.tabular import TabularController, first_argmax
from learning.controller import LastAct, Params, check_range, offered, register
from learning.ethogram import Ethogram

__all__ = ["MCWeightedIS", "MCWeightedISParams"]


def _logaddexp(x: float, y: float) -> float:
    if x == -math.inf:
        return y
    if x < y:
        x, y = y, x
    return x + math.log1p(math.exp(y - x))


@dataclasses.dataclass(frozen=True)
class MCWeightedISParams(Params):
    """Hyperparameters of off-policy MC control with weighted importance sampling."""

    epsilon: float = 0.1
    """exploration of the epsilon-greedy behaviour policy, in (0, 1] (b must cover pi)."""
    gamma: float = 0.95
    """discount rate gamma in [0, 1]."""
    q0: float = 0.0
    """initial value of Q(s, a)."""

    def validate(self) -> None:
        check_range("epsilon", self.epsilon, 0.0, 1.0, lo_open=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("q0", self.q0, -math.inf, math.inf, lo_open=True, hi_open=True)


@register
class MCWeightedIS(TabularController):
    """Off-policy every-visit MC control, weighted importance sampling, incremental (§5.7)."""

    name = "mc_wis"
    Params = MCWeightedISParams
    knowledge_fields = ("Q", "log_C")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.Q: dict[Hashable, dict[Hashable, float]] = {}
        self.log_C: dict[Hashable, dict[Hashable, float]] = {}
        self._episode: list[tuple[Hashable, Hashable, float, float]] = []
        self._eps, self._q0 = float(self.params.epsilon), float(self.params.q0)

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        if not explore:
            return self._greedy(self.Q, state, actions)
        actions = offered(state, actions)
        row = self._row(self.Q, state, actions, self._q0)
        i, prob = self._epsilon_greedy(row, actions, self._eps)
        self._last = LastAct(state, actions, i, prob)
        return actions[i]

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        actions, i, b = self._chosen(state, action)
        row = self.Q.get(state)
        if row is None or action not in row:
            row = self._row(self.Q, state, actions, self._q0)
        self._episode.append((state, action, float(reward), b))
        vals = tuple([row[a] for a in actions])
        self.ethogram.record(t, state, pc, actions, i, vals, vals, reward, max(row.values()), extra)
        self._last = None

    def end_episode(self) -> Ethogram:
        gamma = self.params.gamma
        G = 0.0
        log_W = 0.0  # W = 1
        for s, a, r, b in reversed(self._episode):
            G = gamma * G + r  # G <- gamma G + R_{t+1} (§5.7)
            row = self.Q[s]
            c_row = self.log_C.setdefault(s, {})
            log_c = _logaddexp(c_row.get(a, -math.inf), log_W)  # C(S, A) <- C(S, A) + W (Eq. 5.8)
            c_row[a] = log_c
            q = row[a]
            row[a] = q + math.exp(log_W - log_c) * (G - q)  # Q <- Q + W / C [G - Q] (Eq. 5.7)
            if a != first_argmax(row, tuple(row)):  # A_t != pi(S_t): the greedy tail ends here
                break
            if not b > 0.0:  # no behaviour probability known (observe without act)
                break
            log_W -= math.log(b)  # W <- W / b(A_t | S_t)
        self._episode = []
        self._last = None
        return self.ethogram.finish()
