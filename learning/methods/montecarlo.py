"""Off-policy Monte Carlo control: conventional (Alg. 6), TOE (Alg. 7) and EOE (§13.4).

All three behave with an ε-soft policy π' around the deterministic estimation policy π
(Eq. 35), learn at the episode's end and then set π(s) <- argmax_a Q(s, a).

- ``mc`` (Alg. 6): τ is the latest time at which a_τ ≠ π(s_τ); each (s, a) first seen
  at or after τ gets its return R_t (Eq. 12) with weight w = Π_{k=t+1}^{T-1} 1/π'(s_k, a_k)
  (Alg. 6, line 16), averaged into Q by the incremental weighted rule (Eq. 17-18).
  The thesis contradicts itself here: Eq. 36, the weight Alg. 6 is said to be "based
  on", multiplies from k = t, and Alg. 6 itself from k = t + 1.  We implement Alg. 6
  (k = t + 1, Sutton & Barto's form: a_t is the action being evaluated, so its own
  probability does not weight its return).  TOE/EOE use Eq. 39 and Alg. 7, which agree
  with Eq. 36 (k = t).
- ``toe`` (Alg. 7): τ is the *first* deviation; for every step t ≥ τ the running mean
  R(s_t, a_t) of the episode's *immediate* rewards is averaged into Q with weight
  w = (1 + ν̄_ac) Π_{k=t}^{T-1} 1/π'(s_k, a_k) (Eq. 39), ν̄_ac the average lower rough
  coverage of the action's blocks in the current episode's discretised ethogram (Eq. 37).
- ``eoe``: as TOE, with ν̄_ac from the previous episode's ethogram (§13.4).

Weights are kept in log space: log w is a sum of -log π', and W(s, a) is stored as
log W, so the Eq. 18 step size w/W = exp(log w - log(W + w)) lies in (0, 1] and nothing
overflows however long the episode (a 10,000-step episode has products near e^40000).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from learning.controller import LastAct, Params, StepController, no_action, recall, register
from learning.ethogram import Ethogram
from learning.methods.base import (
    DEFAULT_ATTRIBUTES,
    check_absent,
    check_attributes,
    episode_coverage,
    unit_interval,
)
from learning.policies import UniformStream, argmax, epsilon_soft, sample

__all__ = ["EOE", "MC", "TOE", "EOEParams", "MCParams", "RoughMCParams", "log_add"]

_NEG_INF = -math.inf
_TINY = 1e-300  # floor of pi'(s, a) for an action the caller forced against an epsilon = 0 policy


def log_add(a: float, b: float) -> float:
    """log(e^a + e^b) without overflow (Eq. 17 in log space: log W_{n+1} = log(W_n + w))."""
    if a == _NEG_INF:
        return b
    if b == _NEG_INF:
        return a
    m = max(b, a)
    return m + math.log1p(math.exp(-abs(a - b)))


@dataclasses.dataclass(frozen=True)
class MCParams(Params):
    """Hyperparameters of conventional off-policy Monte Carlo control (Alg. 6)."""

    epsilon: float = 0.1
    """Exploration ε in [0, 1] of the ε-soft behaviour policy π' (Eq. 35); 0 never explores."""
    gamma: float = 1.0
    """Discount rate γ in [0, 1] of the return R_t (Eq. 12)."""

    def validate(self) -> None:
        unit_interval("epsilon", self.epsilon, open_low=False)
        unit_interval("gamma", self.gamma, open_low=False)


@dataclasses.dataclass(frozen=True)
class RoughMCParams(Params):
    """Hyperparameters of the approximation-space off-policy methods (Alg. 7, TOE and EOE)."""

    epsilon: float = 0.1
    """Exploration ε in [0, 1] of the ε-soft behaviour policy π' (Eq. 35)."""
    attributes: tuple[str, ...] = DEFAULT_ATTRIBUTES
    """Condition attributes B (ethogram columns) of the approximation space (§3.2)."""

    def validate(self) -> None:
        unit_interval("epsilon", self.epsilon, open_low=False)
        check_attributes(self.attributes)
        object.__setattr__(self, "attributes", tuple(self.attributes))  # lists from YAML


@dataclasses.dataclass(frozen=True)
class EOEParams(RoughMCParams):
    """Hyperparameters of EOE (§13.4): those of Alg. 7 and the absent-action rule."""

    absent: str = "keep"
    """ν̄ of an action absent from the previous episode's ethogram (the thesis is silent):
    ``"keep"`` its older value (0 if never seen), ``"overall"`` the previous episode's
    overall Eq. 26 value (docs/learning.md)."""

    def validate(self) -> None:
        super().validate()
        check_absent(self.absent)


class _OffPolicy(StepController):
    """Behaviour by Eq. 35 around π(s); the episode is kept for learning at its end.

    Knowledge: ``Q`` (keyed by (s, a), 0 until learned), ``log_W`` (log of the Eq. 17
    weight sums), ``pi`` (π(s), chosen at random on the first visit, Alg. 6-7) and
    ``actions_of`` (the actions seen in each state, the domain of the argmax).
    Ethogram: ``p`` and ``q`` both hold Q(s, a) at decision time (DESIGN.md: the action
    value for the Monte Carlo methods).
    """

    knowledge_fields: ClassVar[tuple[str, ...]] = ("Q", "log_W", "pi", "actions_of")
    log_W0 = _NEG_INF  # log of the initial W(s, a)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.Q: dict[tuple[Hashable, Hashable], float] = {}
        self.log_W: dict[tuple[Hashable, Hashable], float] = {}
        self.pi: dict[Hashable, Hashable] = {}
        self.actions_of: dict[Hashable, dict[Hashable, None]] = {}
        self._u = UniformStream(self.rng)
        self._eps = float(self.params.epsilon)
        self._last: LastAct | None = None
        self._episode: list[tuple[Hashable, Hashable, float, float, bool]] = []

    # -- behaviour -------------------------------------------------------------------
    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        """Draw a from π' (Eq. 35 around π(s)); π(s) itself when not exploring."""
        if not actions:
            raise no_action(state)
        Q = self.Q
        qs = [Q.get((state, a), 0.0) for a in actions]
        pi_s = self.pi.get(state, _MISSING)
        g = _index(actions, pi_s)
        if not explore:
            return actions[g] if g >= 0 else actions[argmax(qs)]
        if g < 0:  # Alg. 6/7: pi(s) is randomly chosen (first visit, or pi(s) not in A(s))
            g = int(self._u() * len(actions))
            self.pi[state] = actions[g]
        probs = epsilon_soft(len(actions), g, self._eps)  # Eq. 35
        i = sample(probs, self._u())
        self._last = LastAct(state, actions, i, probs[i], qs, i == g)
        return actions[i]

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        """Store (s, a, r, π'(s, a)) for the episode's end and record the step."""
        last = self._last
        self._last = None
        actions, i, qs = recall(last, state, action, extend=True)
        if last is not None and last.drew(state, action):
            prob, greedy = last.prob, last.greedy
        else:  # the environment chose: probability under pi' of that action
            g = _index(actions, self.pi.get(state, _MISSING))
            probs = (epsilon_soft(len(actions), g, self._eps) if g >= 0
                     else [1.0 / len(actions)] * len(actions))
            qs = [self.Q.get((state, a), 0.0) for a in actions]
            prob, greedy = probs[i], i == g
        # an action pi' could not choose (epsilon = 0, the caller overrode) gets a tiny
        # probability instead of 0, so its weight is huge but finite
        self._episode.append((state, action, float(reward), max(prob, _TINY), greedy))
        self.ethogram.record(t, state, pc, actions, i, qs, qs, reward, self._r_ref(action), extra)

    def _r_ref(self, a: Hashable) -> float:
        return math.nan

    # -- learning --------------------------------------------------------------------
    def end_episode(self) -> Ethogram:
        """Learn from the episode (Alg. 6 or 7), improve π, return the ethogram."""
        self._last = None
        steps = list(self.ethogram.steps())
        for st in steps:
            seen = self.actions_of.setdefault(st[1], {})
            for a in st[3]:
                seen[a] = None
        eth = self.ethogram.finish()
        episode, self._episode = self._episode, []
        if episode:
            self._learn(episode, eth, steps)
            for s in {e[0] for e in episode}:
                self._improve(s)
        return eth

    def _learn(self, episode: list[tuple], eth: Ethogram, steps: list[tuple]) -> None:
        raise NotImplementedError  # pragma: no cover - abstract

    def _improve(self, s: Hashable) -> None:
        """π(s) <- argmax_a Q(s, a) (Alg. 6-7), keeping π(s) when it is among the maxima."""
        acts = list(self.actions_of[s])
        qs = [self.Q.get((s, a), 0.0) for a in acts]
        best = max(qs)
        cur = self.pi.get(s, _MISSING)
        if cur in self.actions_of[s] and self.Q.get((s, cur), 0.0) == best:
            return
        self.pi[s] = acts[argmax(qs)]

    def _weighted_step(self, key: tuple, log_w: float, target: float) -> None:
        """Eq. 17-18: W <- W + w; Q <- Q + w/W [target - Q], with W and w in log space."""
        log_W = log_add(self.log_W.get(key, self.log_W0), log_w)  # Eq. 17: W_{n+1} = W_n + w_{n+1}
        self.log_W[key] = log_W
        q = self.Q.get(key, 0.0)
        self.Q[key] = q + math.exp(log_w - log_W) * (target - q)  # Eq. 18


class _Missing:
    __slots__ = ()


_MISSING = _Missing()


def _index(actions: Sequence[Hashable], a: Any) -> int:
    """Position of ``a`` in ``actions``, -1 if absent."""
    if a is _MISSING:
        return -1
    for i, b in enumerate(actions):
        if b == a:
            return i
    return -1


def _neg_log_suffix(probs: Sequence[float], *, inclusive: bool) -> list[float]:
    """out[t] = Σ_k -log π'(s_k, a_k) over k ≥ t (``inclusive``) or k > t: log of Π 1/π'."""
    out = [0.0] * len(probs)
    acc = 0.0
    for t in range(len(probs) - 1, -1, -1):
        if inclusive:
            acc -= math.log(probs[t])
            out[t] = acc
        else:
            out[t] = acc
            acc -= math.log(probs[t])
    return out


@register
class MC(_OffPolicy):
    """Conventional off-policy Monte Carlo control (Alg. 6)."""

    name = "mc"
    Params = MCParams

    def _learn(self, episode: list[tuple], eth: Ethogram, steps: list[tuple]) -> None:
        T = len(episode)
        tau = 0  # no deviation: every action agreed with pi, learn from the whole episode
        for t in range(T - 1, -1, -1):
            if not episode[t][4]:
                tau = t  # Alg. 6: tau <- the latest time at which a_tau != pi(s_tau)
                break
        gamma = float(self.params.gamma)
        R = [0.0] * T
        G = 0.0
        for t in range(T - 1, -1, -1):
            G = episode[t][2] + gamma * G  # Eq. 12: R_t = r_{t+1} + gamma r_{t+2} + ...
            R[t] = G
        log_w = _neg_log_suffix([e[3] for e in episode], inclusive=False)
        first: set[tuple] = set()
        for t in range(tau, T):
            key = (episode[t][0], episode[t][1])
            if key in first:
                continue  # Alg. 6: t is the first occurrence of (s, a) at or after tau
            first.add(key)
            # Alg. 6 line 16: w = prod_{k=t+1}^{T-1} 1/pi'(s_k, a_k), as log w.  Eq. 36
            # starts at k = t; the thesis contradicts itself and we follow Alg. 6.
            self._weighted_step(key, log_w[t], R[t])  # N/D of Alg. 6 via Eq. 18


class _RoughOffPolicy(_OffPolicy):
    """Alg. 7: R(s, a) immediate-reward means weighted by (1 + ν̄_ac) Π 1/π' (Eq. 39)."""

    log_W0 = 0.0  # Alg. 7: W(s, a) <- 1

    def _nu_bar(self, current: dict[Hashable, float], overall: float) -> tuple[dict, float]:
        """ν̄_ac for this episode's weights, and the value of an action missing from it."""
        raise NotImplementedError  # pragma: no cover - abstract

    def _learn(self, episode: list[tuple], eth: Ethogram, steps: list[tuple]) -> None:
        T = len(episode)
        tau = 0  # no deviation: every action agreed with pi, learn from the whole episode
        for t in range(T):
            if not episode[t][4]:
                tau = t  # Alg. 7: tau <- the first time at which a_tau != pi(s_tau)
                break
        res, current, labels = episode_coverage(eth, steps, self.params.attributes)  # Eq. 37
        nu_bar, missing = self._nu_bar(current, res.overall)
        log_prod = _neg_log_suffix([e[3] for e in episode], inclusive=True)
        C: dict[tuple, int] = {}  # Alg. 7: C(s, a) <- 0 (reset every episode)
        Rm: dict[tuple, float] = {}  # Alg. 7: R(s, a) <- 0 (reset every episode)
        for t in range(tau, T):
            s, a, r = episode[t][0], episode[t][1], episode[t][2]
            key = (s, a)
            c = C.get(key, 0) + 1  # Alg. 7: C(s_t, a_t) <- C(s_t, a_t) + 1
            C[key] = c
            R_sa = Rm.get(key, 0.0)
            R_sa = R_sa + (r - R_sa) / c  # Alg. 7: R <- R + 1/C [r_t - R] (immediate rewards)
            Rm[key] = R_sa
            # Eq. 39: w = (1 + nu_bar_ac) prod_{k=t}^{T-1} 1/pi'(s_k, a_k), as log w
            log_w = math.log1p(nu_bar.get(a, missing)) + log_prod[t]
            self._weighted_step(key, log_w, R_sa)  # Alg. 7: W += w; Q += w/W [R - Q]
        # r_ref of each row: the nu_bar_ac this episode's weights used for that row's action
        used = np.array([nu_bar.get(a, missing) for a in labels], dtype=float)
        if len(used):
            eth.columns["r_ref"] = used[res.block_action[res.block]]


@register
class TOE(_RoughOffPolicy):
    """Tail-of-episode off-policy Monte Carlo with approximation spaces (Alg. 7).

    ν̄_ac comes from the current episode's ethogram; ``r_ref`` of each row is filled at
    the episode's end with the ν̄_ac of its action.
    """

    name = "toe"
    Params = RoughMCParams

    def _nu_bar(self, current: dict[Hashable, float], overall: float) -> tuple[dict, float]:
        return current, 0.0  # every action of the episode has rows in its own ethogram


@register
class EOE(_RoughOffPolicy):
    """End-of-episode off-policy Monte Carlo with approximation spaces (§13.4).

    ν̄_ac comes from the previous episode's ethogram (0 in the first episode); it is
    knowledge (``nu_bar``, and ``nu_bar_overall``, the previous episode's overall Eq. 26
    value) and travels with copies and checkpoints.  An action absent from the previous
    episode's ethogram keeps its older ν̄ (``absent="keep"``, 0 if never seen) or takes
    ``nu_bar_overall`` (``absent="overall"``); the thesis does not say.
    """

    name = "eoe"
    Params = EOEParams
    knowledge_fields = (*_OffPolicy.knowledge_fields, "nu_bar", "nu_bar_overall")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.nu_bar: dict[Hashable, float] = {}
        self.nu_bar_overall = 0.0
        self._absent_overall = self.params.absent == "overall"

    def _missing(self) -> float:
        return self.nu_bar_overall if self._absent_overall else 0.0

    def _r_ref(self, a: Hashable) -> float:
        return self.nu_bar.get(a, self._missing())

    def _nu_bar(self, current: dict[Hashable, float], overall: float) -> tuple[dict, float]:
        previous, missing = self.nu_bar, self._missing()
        # in force from the next episode; absent actions keep theirs or fall back (_missing)
        self.nu_bar = dict(current) if self._absent_overall else {**previous, **current}
        self.nu_bar_overall = overall
        return previous, missing
