"""Machinery shared by the textbook baselines: dict tables, pre-drawn uniforms, selection.

Tables are plain dicts ``table[s][a]`` (fast in pure Python for the small state spaces
of the testbeds, and readable in a checkpoint).  Random draws come from a
:class:`~learning.policies.UniformStream` on the controller's ``numpy.random.Generator``
(one numpy call per 4096 draws instead of one per step), so a run is still fully
determined by the seed.

A state whose row does not exist yet (never acted in) has value 0: that is how terminal
states, which no learner ever acts in, get V = 0 without the protocol carrying a
``done`` flag.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.controller import LastAct, StepController, offered, recall
from learning.errors import ParameterError
from learning.policies import UniformStream

__all__ = ["TabularController", "check_exploration", "first_argmax"]

def check_exploration(exploration: str) -> None:
    """Refuse an exploration rule other than ``"epsilon"`` or ``"softmax"``."""
    if exploration not in ("epsilon", "softmax"):
        raise ParameterError(
            f"'exploration' must be 'epsilon' or 'softmax' (got {exploration!r})"
        )


def first_argmax(row: dict[Hashable, float], actions: Sequence[Hashable]) -> Hashable:
    """The first action of ``actions`` with the largest ``row`` value (deterministic)."""
    best = actions[0]
    best_v = row.get(best, -math.inf)
    for a in actions:
        v = row.get(a, -math.inf)
        if v > best_v:
            best, best_v = a, v
    return best


class TabularController(StepController):
    """Base of the baselines: uniform buffer, table rows, epsilon-greedy and softmax draws.

    Subclasses keep their tables in attributes listed in ``knowledge_fields``.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._uniform = UniformStream(self.rng)
        self._last: LastAct | None = None
        # the A(s) tuple last validated per state (each baseline has one table per action
        # set): an identity check lets the next act skip re-validating the row
        self._seen: dict[Hashable, tuple[Hashable, ...]] = {}
        self._w: list[float] = []
        self._z = 1.0

    def load_knowledge(self, knowledge: Mapping[str, Any]) -> None:
        super().load_knowledge(knowledge)
        self._seen = {}

    # -- tables ----------------------------------------------------------------------
    def _row(
        self, table: dict, state: Hashable, actions: tuple[Hashable, ...], init: float
    ) -> dict:
        """``table[state]``, created (or extended by new actions) with ``init`` values."""
        row = table.get(state)
        if row is not None and self._seen.get(state) is actions:
            return row
        if row is None:
            row = table[state] = dict.fromkeys(actions, init)
        else:
            for a in actions:
                if a not in row:
                    row[a] = init
        self._seen[state] = actions
        return row

    # -- selection -------------------------------------------------------------------
    def _epsilon_greedy(
        self, row: dict, actions: tuple[Hashable, ...], epsilon: float
    ) -> tuple[int, float]:
        """Index of an epsilon-greedy choice (ties broken at random) and its probability."""
        n = len(actions)
        vals = [row[a] for a in actions]
        top = max(vals)
        nb = vals.count(top)
        if self._uniform() < epsilon:
            i = min(int(self._uniform() * n), n - 1)
        elif nb == 1:
            i = vals.index(top)
        else:
            k = min(int(self._uniform() * nb), nb - 1)
            i = [j for j, v in enumerate(vals) if v == top][k]
        return i, epsilon / n + ((1.0 - epsilon) / nb if vals[i] == top else 0.0)

    def _softmax(self, row: dict, actions: tuple[Hashable, ...], tau: float) -> tuple[int, float]:
        """Index of a Gibbs/softmax choice, pi(a) ~ exp(row[a] / tau), and its probability."""
        probs = self._softmax_probs(row, actions, tau)
        u = self._uniform()
        acc = 0.0
        for i, p in enumerate(probs):
            acc += p
            if u < acc:
                return i, p
        return len(probs) - 1, probs[-1]

    @staticmethod
    def _softmax_probs(row: dict, actions: tuple[Hashable, ...], tau: float) -> list[float]:
        vals = [row[a] for a in actions] if tau == 1.0 else [row[a] / tau for a in actions]
        top = max(vals)
        exp = math.exp
        w = [exp(v - top) for v in vals]
        z = 1.0 / sum(w)
        return [x * z for x in w]

    def _gibbs_act(self, row: dict, state: Hashable, actions: tuple[Hashable, ...]) -> int:
        """Draw from pi(a) = exp h(a) / sum_b exp h(b) (temperature 1); keep the weights.

        The unnormalised weights w and their sum z stay in ``_w`` / ``_z`` for the
        preference update of the following :meth:`observe` (pi(b) = w_b / z).
        """
        vals = [row[a] for a in actions]
        top = max(vals)
        exp = math.exp
        w = [exp(v - top) for v in vals]
        z = sum(w)
        u = self._uniform() * z
        acc, i = 0.0, len(w) - 1
        for j, x in enumerate(w):
            acc += x
            if u < acc:
                i = j
                break
        self._w, self._z = w, z
        self._last = LastAct(state, actions, i, w[i] / z)
        return i

    def _act_softmax(
        self, table: dict, state: Hashable, actions: Sequence[Hashable], explore: bool
    ) -> Hashable:
        """``act`` for a softmax in preferences ``table[s][a]`` (0 at first): a draw from
        pi(a) = exp h(a) / sum_b exp h(b), or the greedy action when not exploring."""
        if not explore:
            return self._greedy(table, state, actions)
        actions = offered(state, actions)
        row = self._row(table, state, actions, 0.0)
        return actions[self._gibbs_act(row, state, actions)]

    def _gibbs_weights(self, row: dict, actions: tuple[Hashable, ...]) -> tuple[list[float], float]:
        """(w, z) of the last :meth:`_gibbs_act` if it was for ``actions``, else recomputed."""
        last = self._last
        if last is not None and last.actions is actions:
            return self._w, self._z
        vals = [row[a] for a in actions]
        top = max(vals)
        w = [math.exp(v - top) for v in vals]
        return w, sum(w)

    def _gibbs_recall(
        self, table: dict, state: Hashable, action: Hashable
    ) -> tuple[tuple[Hashable, ...], int, dict, list[float], float]:
        """For a softmax-in-preferences ``observe``: A(s), the index of ``action``, the
        preference row ``table[state]`` and the weights (w, z), pi(b | s) = w_b / z."""
        actions, i, _ = self._chosen(state, action)
        row = self._row(table, state, actions, 0.0)
        w, z = self._gibbs_weights(row, actions)
        return actions, i, row, w, z

    @staticmethod
    def _ascend_ln_pi(
        row: dict, actions: tuple[Hashable, ...], i: int, w: list[float], z: float, step: float
    ) -> list[float]:
        """h(b) += step (1{b = A} - pi(b)) for every b of A(s), A = ``actions[i]``; the new h.

        The gradient of ln pi(A) for a softmax in preferences (Eq. 2.12; §13.5, Eq. 13.2):
        d ln pi(A) / d h(b) = 1{b = A} - pi(b), with pi(b) = w_b / z.
        """
        c = step / z
        vals = []
        for a, w_b in zip(actions, w):
            h = row[a] - c * w_b  # - step pi(b), every b ...
            row[a] = h
            vals.append(h)
        row[actions[i]] = vals[i] = vals[i] + step  # ... + step for b = A
        return vals

    def _greedy(self, table: dict, state: Hashable, actions: Sequence[Hashable]) -> Hashable:
        """explore=False: the first best action of ``table[state]``; nothing is touched."""
        actions = offered(state, actions)
        row = table.get(state)
        return actions[0] if row is None else first_argmax(row, actions)

    def _chosen(self, state: Hashable, action: Hashable) -> tuple[tuple[Hashable, ...], int, float]:
        """(A(s), index of ``action``, its probability) from the last act, or a fallback."""
        last = self._last
        actions, i, _ = recall(last, state, action)
        prob = last.prob if last is not None and last.drew(state, action) else math.nan
        return tuple(actions), i, prob  # tuple() of a tuple is itself: act's A(s) object
