"""The small-problem protocol, its exact dynamic-programming solver and the episode driver.

A :class:`Problem` is a finite episodic decision problem with a known model, small enough
to solve exactly.  Its objective is defined precisely as

    J(pi) = E[ sum_{t=0}^{T-1} gamma^t r_{t+1} ],   T = min(first terminal step, horizon)

from the start distribution: the ``gamma``-discounted return of an episode that ends at
a terminal state or is cut after ``horizon`` steps, whichever comes first.  The optimum
``optimal_return()`` is the maximum of J over all policies (finite-horizon backward
induction on the model, exact up to float rounding); ``policy_return(pi)`` is J of a given
stationary deterministic policy, computed exactly the same way.  The evaluation of a
learner's greedy policy therefore carries no sampling noise.

States and actions are hashable labels; ``actions(state)`` may differ per state.  Terminal
states are labels that never appear in ``states()`` (so a learner never acts in one).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from learning.controller import Controller
from learning.errors import EcosimError
from learning.ethogram import Ethogram

__all__ = [
    "Episode",
    "Problem",
    "Transition",
    "UnknownProblemError",
    "greedy_policy",
    "run_episode",
]

#: One outcome of (s, a): probability, expected reward, next state, episode over.
Transition = tuple[float, float, Hashable, bool]


class UnknownProblemError(EcosimError, KeyError):
    """``learning.problems.make_problem`` was given a name it does not know."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class Problem(ABC):
    """A finite episodic problem with an exact model (see the module docstring).

    Subclasses define ``name``, ``gamma``, ``horizon``, :meth:`states`, :meth:`actions`,
    :meth:`start_distribution`, :meth:`transitions` and the sampler :meth:`step`.  The
    sampler must draw from exactly the distribution :meth:`transitions` describes (the
    tests check it by simulation).
    """

    name: str = ""
    #: discount of the objective (1.0: plain sum of rewards).
    gamma: float = 1.0
    #: an episode is cut after this many steps.
    horizon: int = 1

    # -- the model -------------------------------------------------------------------
    @abstractmethod
    def states(self) -> tuple[Hashable, ...]:
        """Every non-terminal state, in a fixed order."""

    @abstractmethod
    def actions(self, state: Hashable) -> tuple[Hashable, ...]:
        """A(s): the actions available in non-terminal ``state`` (never empty)."""

    @abstractmethod
    def start_distribution(self) -> Sequence[tuple[float, Hashable]]:
        """(probability, state) pairs of the first state of an episode."""

    @abstractmethod
    def transitions(self, state: Hashable, action: Hashable) -> Sequence[Transition]:
        """Every outcome of ``action`` in ``state``: (probability, reward, next state, done).

        ``reward`` may be the mean of a random reward (the bandit); the objective only
        needs expectations.
        """

    # -- the sampler -----------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> Hashable:
        """Draw the first state of an episode."""
        dist = self.start_distribution()
        if len(dist) == 1:
            return dist[0][1]
        u = rng.random()
        acc = 0.0
        for prob, s in dist:
            acc += prob
            if u < acc:
                return s
        return dist[-1][1]

    def step(
        self, state: Hashable, action: Hashable, rng: np.random.Generator
    ) -> tuple[float, Hashable, bool]:
        """Draw one step: (reward, next state, done).  Default: sample :meth:`transitions`."""
        outcomes = self._outcomes(state, action)
        if len(outcomes) == 1:
            _, r, s2, done = outcomes[0]
            return r, s2, done
        u = rng.random()
        acc = 0.0
        for prob, r, s2, done in outcomes:
            acc += prob
            if u < acc:
                return r, s2, done
        _, r, s2, done = outcomes[-1]
        return r, s2, done

    def _outcomes(self, state: Hashable, action: Hashable) -> Sequence[Transition]:
        key = (state, action)
        cache = self._model
        try:
            return cache[key]
        except KeyError:
            if state not in self._state_index:
                raise EcosimError(
                    f"{self.name}: {state!r} is not a non-terminal state of this problem"
                ) from None
            if action not in self.actions(state):
                raise EcosimError(
                    f"{self.name}: action {action!r} is not in A({state!r}) = "
                    f"{self.actions(state)}"
                ) from None
            cache[key] = out = tuple(self.transitions(state, action))
            return out

    @cached_property
    def _model(self) -> dict:
        return {}

    @cached_property
    def _state_index(self) -> dict[Hashable, int]:
        return {s: i for i, s in enumerate(self.states())}

    # -- exact solutions -------------------------------------------------------------
    @cached_property
    def _arrays(self) -> dict[str, Any]:
        """The model as flat arrays: (s, a) pairs grouped by state, outcomes per pair."""
        states = self.states()
        index = self._state_index
        pair_state: list[int] = []
        pair_action: list[Hashable] = []
        o_pair: list[int] = []
        o_prob: list[float] = []
        o_rew: list[float] = []
        o_next: list[int] = []
        for i, s in enumerate(states):
            for a in self.actions(s):
                k = len(pair_state)
                pair_state.append(i)
                pair_action.append(a)
                for prob, r, s2, done in self._outcomes(s, a):
                    o_pair.append(k)
                    o_prob.append(prob)
                    o_rew.append(r)
                    o_next.append(len(states) if done else index[s2])  # slot n: V = 0
        pair_state_arr = np.asarray(pair_state, dtype=np.int64)
        return {
            "pair_state": pair_state_arr,
            "pair_action": pair_action,
            "starts": np.flatnonzero(np.r_[True, pair_state_arr[1:] != pair_state_arr[:-1]]),
            "o_pair": np.asarray(o_pair, dtype=np.int64),
            "o_prob": np.asarray(o_prob, dtype=float),
            "o_rew": np.asarray(o_rew, dtype=float),
            "o_next": np.asarray(o_next, dtype=np.int64),
            "start": np.asarray([index[s] for _, s in self.start_distribution()], dtype=np.int64),
            "start_p": np.asarray([p for p, _ in self.start_distribution()], dtype=float),
        }

    def _backward(self, choose: str, policy_pairs: np.ndarray | None = None) -> float:
        """Backward induction over time-to-go h = 1..horizon (V_0 = 0).

        ``choose`` maps Q_h(s, .) to V_h(s): ``"max"`` (the optimum), ``"mean"`` (the
        uniform random policy) or ``"policy"`` (Q_h(s, pi(s)), pair indices given).
        """
        m = self._arrays
        n = len(self.states())
        v = np.zeros(n + 1)  # the extra slot is every terminal state: V = 0
        expected_r = m["o_prob"] * m["o_rew"]
        npairs = len(m["pair_state"])
        counts = np.diff(np.r_[m["starts"], npairs])
        for _ in range(self.horizon):
            backup = expected_r + self.gamma * m["o_prob"] * v[m["o_next"]]
            q = np.bincount(m["o_pair"], weights=backup, minlength=npairs)
            if choose == "max":
                v[:n] = np.maximum.reduceat(q, m["starts"])
            elif choose == "mean":
                v[:n] = np.add.reduceat(q, m["starts"]) / counts
            else:
                v[:n] = q[policy_pairs]
        return float(m["start_p"] @ v[m["start"]])

    def optimal_return(self) -> float:
        """Max over policies of J (finite-horizon backward induction, exact)."""
        return self._optimum

    @cached_property
    def _optimum(self) -> float:
        return self._backward("max")

    def policy_return(
        self, policy: Mapping[Hashable, Hashable] | Callable[[Hashable], Hashable]
    ) -> float:
        """J of the stationary deterministic ``policy`` (a mapping or a function of the state)."""
        pick = policy.__getitem__ if isinstance(policy, Mapping) else policy
        m = self._arrays
        pairs = np.empty(len(self.states()), dtype=np.int64)
        for i, (s, lo) in enumerate(zip(self.states(), m["starts"])):
            a = pick(s)
            acts = self.actions(s)
            try:
                pairs[i] = lo + acts.index(a)
            except ValueError:
                raise EcosimError(
                    f"{self.name}: the policy chose {a!r} in {s!r}; A(s) = {acts}"
                ) from None
        return self._backward("policy", pairs)

    def myopic_policy(self) -> dict[Hashable, Hashable]:
        """argmax_a E[r | s, a] in every state, ties to the first action of A(s).

        The greedy policy of a learner that credits only the immediate reward and has
        learned it exactly (untouched ties keep the first action, as every greedy
        evaluation here does).
        """
        pol = {}
        for s in self.states():
            acts = self.actions(s)
            means = [sum(p * r for p, r, _, _ in self._outcomes(s, a)) for a in acts]
            pol[s] = acts[means.index(max(means))]
        return pol

    def myopic_return(self) -> float:
        """J of :meth:`myopic_policy`: the ceiling of immediate-reward credit on this problem."""
        return self.policy_return(self.myopic_policy())

    def random_return(self) -> float:
        """J of the uniform random policy (the zero of the normalised score)."""
        return self._random

    @cached_property
    def _random(self) -> float:
        return self._backward("mean")

    def score(self, ret: float) -> float:
        """Normalised score of a return: 0 for the uniform random policy, 1 for the optimum."""
        span = self.optimal_return() - self.random_return()
        return math.nan if span == 0 else (ret - self.random_return()) / span

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} gamma={self.gamma:g} horizon={self.horizon}>"


@dataclass(frozen=True)
class Episode:
    """What :func:`run_episode` returns.

    Attributes:
        ret: the discounted return sum_t gamma^t r_{t+1} (the problem's gamma).
        steps: number of steps taken.
        ethogram: the controller's ethogram of the episode (``None`` with ``explore=False``).
    """

    ret: float
    steps: int
    ethogram: Ethogram | None


def run_episode(
    controller: Controller,
    problem: Problem,
    rng: np.random.Generator,
    *,
    explore: bool = True,
    max_steps: int | None = None,
) -> Episode:
    """Drive ``controller`` through one episode of ``problem``.

    With ``explore=True`` this is the protocol: ``act`` -> ``observe`` at each step, then
    ``end_episode``.  With ``explore=False`` the controller is only asked for its greedy
    action (``act(..., explore=False)``); ``observe`` and ``end_episode`` are never called,
    so it learns and records nothing.

    Args:
        controller: any :class:`~learning.controller.Controller`.
        problem: the problem to play.
        rng: the generator of the problem's randomness (the controller has its own).
        explore: learn (True) or evaluate the greedy policy (False).
        max_steps: cut the episode after this many steps (default ``problem.horizon``).
    """
    limit = problem.horizon if max_steps is None else int(max_steps)
    s = problem.reset(rng)
    ret = 0.0
    disc = 1.0
    g = problem.gamma
    steps = 0
    for steps in range(1, limit + 1):  # noqa: B007 - steps is the count after the loop
        a = controller.act(s, problem.actions(s), explore=explore)
        r, s2, done = problem.step(s, a, rng)
        ret += disc * r
        disc *= g
        if explore:
            controller.observe(s, a, r, s2)
        s = s2
        if done:
            break
    table = controller.end_episode() if explore else None
    return Episode(ret, steps, table)


def greedy_policy(controller: Controller, problem: Problem) -> dict[Hashable, Hashable]:
    """The controller's greedy action in every state (``act(..., explore=False)``)."""
    return {s: controller.act(s, problem.actions(s), explore=False) for s in problem.states()}
