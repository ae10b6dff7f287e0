"""Q-learning and SARSA: one-step temporal-difference control (Sutton & Barto 2nd ed., §6.4-6.5).

Both keep a table Q(s, a) (initial value ``q0``) and explore by epsilon-greedy or
softmax selection.  The value of a state never acted in is 0 (terminal states).

Ethogram: ``p`` and ``q`` are Q(s, a) after the step's update (SARSA: before it, since its
update waits for the next action), ``r_ref`` is max_a Q(s, a) before the update.
"""

from __future__ import annotations

import dataclasses
import math
from abc import abstractmethod
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.baselines.tabular import TabularController, check_exploration
from learning.controller import LastAct, Params, check_range, offered, recall, register
from learning.ethogram import Ethogram

__all__ = ["QLearning", "Sarsa", "TDParams"]


@dataclasses.dataclass(frozen=True)
class TDParams(Params):
    """Hyperparameters of Q-learning and SARSA."""

    alpha: float = 0.1
    """step size alpha in (0, 1]."""
    gamma: float = 0.95
    """discount rate gamma in [0, 1]."""
    exploration: str = "epsilon"
    """``"epsilon"`` (epsilon-greedy, ties at random) or ``"softmax"`` (Gibbs, temperature tau)."""
    epsilon: float = 0.1
    """probability of a uniformly random action (epsilon-greedy), in [0, 1]."""
    tau: float = 0.1
    """softmax temperature, > 0."""
    q0: float = 0.0
    """initial value of Q(s, a)."""

    def validate(self) -> None:
        check_range("alpha", self.alpha, 0.0, 1.0, lo_open=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_exploration(self.exploration)
        check_range("epsilon", self.epsilon, 0.0, 1.0)
        check_range("tau", self.tau, 0.0, math.inf, lo_open=True, hi_open=True)
        check_range("q0", self.q0, -math.inf, math.inf, lo_open=True, hi_open=True)


class _TDControl(TabularController):
    Params = TDParams
    knowledge_fields = ("Q",)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.Q: dict[Hashable, dict[Hashable, float]] = {}
        p = self.params
        self._alpha, self._gamma, self._q0 = float(p.alpha), float(p.gamma), float(p.q0)
        self._soft = p.exploration == "softmax"
        self._eps, self._tau = float(p.epsilon), float(p.tau)

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        """Greedy in Q when not exploring; else :meth:`_explore` (the method's own draw)."""
        if not explore:
            return self._greedy(self.Q, state, actions)
        return self._explore(state, offered(state, actions))

    @abstractmethod
    def _explore(self, state: Hashable, actions: tuple[Hashable, ...]) -> Hashable:
        """Draw from the exploring policy over A(s) (``actions``, non-empty)."""

    def _select(self, state: Hashable, actions: tuple[Hashable, ...]) -> tuple[Hashable, dict]:
        row = self._row(self.Q, state, actions, self._q0)
        if self._soft:
            i, prob = self._softmax(row, actions, self._tau)
        else:
            i, prob = self._epsilon_greedy(row, actions, self._eps)
        self._last = LastAct(state, actions, i, prob)
        return actions[i], row

    def _q_row(self, state: Hashable, action: Hashable) -> dict[Hashable, float]:
        """Q(state, .), with Q(state, action) = q0 added if the environment chose an action
        ``act`` never offered here."""
        row = self.Q.get(state)
        if row is None or action not in row:
            row = self._row(self.Q, state, (action,), self._q0)
        return row

    def _policy_value(self, row: dict[Hashable, float]) -> float:
        """E_pi[Q(s', A')] under the current exploring policy (for SARSA's cut episodes)."""
        acts = tuple(row)
        if self._soft:
            return sum(p * row[a] for p, a in zip(self._softmax_probs(row, acts, self._tau), acts))
        return self._eps * sum(row.values()) / len(row) + (1.0 - self._eps) * max(row.values())

    def _record(self, state, action, reward, row, r_ref, pc, t, extra) -> None:
        actions, i, _ = recall(self._last, state, action)
        vals = tuple([row.get(a, self._q0) for a in actions])
        self.ethogram.record(t, state, pc, actions, i, vals, vals, reward, r_ref, extra)
        self._last = None


@register
class QLearning(_TDControl):
    """Off-policy TD control: Q(s, a) += alpha [r + gamma max_a' Q(s', a') - Q(s, a)] (Eq. 6.8)."""

    name = "q_learning"

    def _explore(self, state: Hashable, actions: tuple[Hashable, ...]) -> Hashable:
        return self._select(state, actions)[0]

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        row = self._q_row(state, action)
        nxt = self.Q.get(next_state)
        v_next = max(nxt.values()) if nxt else 0.0
        r_ref = max(row.values())
        q = row[action]
        row[action] = q + self._alpha * (reward + self._gamma * v_next - q)  # Eq. 6.8
        self._record(state, action, reward, row, r_ref, pc, t, extra)

    def end_episode(self) -> Ethogram:
        self._last = None
        return self.ethogram.finish()


@register
class Sarsa(_TDControl):
    """On-policy TD control: Q(s, a) += alpha [r + gamma Q(s', a') - Q(s, a)] (Eq. 6.7).

    The update of step t waits for A' chosen at step t + 1.  When the episode ends first,
    s' is terminal (value 0) if it was never acted in; otherwise (an episode cut by its
    horizon or by the ecosystem's clock) Q(s', A') is replaced by its expectation under
    the current exploring policy.
    """

    name = "sarsa"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._pending: tuple[Hashable, Hashable, float, Hashable] | None = None

    def _update(
        self, pending: tuple[Hashable, Hashable, float, Hashable], target_next: float
    ) -> None:
        s, a, r, _ = pending
        row = self.Q[s]
        q = row[a]
        row[a] = q + self._alpha * (r + self._gamma * target_next - q)  # Eq. 6.7
        self._pending = None

    def _explore(self, state: Hashable, actions: tuple[Hashable, ...]) -> Hashable:
        if self._pending is not None and self._pending[3] != state:
            self._flush(self._pending)
        a, row = self._select(state, actions)
        if self._pending is not None:
            self._update(self._pending, row[a])
        return a

    def _flush(self, pending: tuple[Hashable, Hashable, float, Hashable]) -> None:
        nxt = self.Q.get(pending[3])
        self._update(pending, self._policy_value(nxt) if nxt else 0.0)

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        if self._pending is not None:  # observe without act in between: no A' to use
            self._flush(self._pending)
        row = self._q_row(state, action)
        self._pending = (state, action, float(reward), next_state)
        self._record(state, action, reward, row, max(row.values()), pc, t, extra)

    def end_episode(self) -> Ethogram:
        if self._pending is not None:
            self._flush(self._pending)
        self._last = None
        return self.ethogram.finish()
