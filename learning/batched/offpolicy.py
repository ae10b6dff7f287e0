"""Batched off-policy Monte Carlo control: MC (Alg. 6), TOE (Alg. 7), EOE (§13.4).

Behaviour (Eq. 35 around π(s)) runs over arrays for all deciding slots; the episodic
learning at the episode's end runs per slot over its steps with the reference's own
arithmetic (:mod:`learning.methods.montecarlo`), so Q, W and π come out bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from learning.batched.base import Population, register_population
from learning.methods.montecarlo import _TINY, _neg_log_suffix, log_add

__all__ = ["EOEPopulation", "MCPopulation", "TOEPopulation"]


def cumulative_draw(probs: np.ndarray, n: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``learning.policies.sample`` per row: the first index whose running sum exceeds u."""
    c = np.cumsum(probs, axis=1)
    return np.minimum((c <= u[:, None]).sum(axis=1), n - 1)


class _OffPolicy(Population):
    """Knowledge: Q and log W per (s, k), π(s) as a position (-1: not chosen yet) and
    ``seen`` (actions_of: s has been part of a finished episode)."""

    q_is_p = True
    log_W0 = -math.inf

    @classmethod
    def _fields(cls):
        return {
            "Q": (("S", "K"), float, 0.0),
            "log_W": (("S", "K"), float, cls.log_W0),
            "pi": (("S",), np.int64, -1),
            "seen": (("S",), bool, False),
        }

    def _grow_private(self, old: int, cap: int) -> None:
        add = cap - old
        self.last_prob = np.concatenate([getattr(self, "last_prob", np.zeros(0)), np.zeros(add)])
        self.last_greedy = np.concatenate(
            [getattr(self, "last_greedy", np.zeros(0, bool)), np.zeros(add, bool)]
        )

    def act(self, slots: np.ndarray, s: np.ndarray) -> np.ndarray:
        slots = np.asarray(slots, np.int64)
        s = np.asarray(s, np.int64)
        Q, pi = self.know["Q"], self.know["pi"]
        qs = Q[slots, s]
        g = pi[slots, s]
        n = self.n_act[s]
        miss = g < 0
        if miss.any():  # Alg. 6/7: pi(s) is randomly chosen on the first visit
            ms = slots[miss]
            g[miss] = (self.uniforms.draw(ms) * n[miss]).astype(np.int64)
            pi[ms, s[miss]] = g[miss]
        eps = float(self.params.epsilon)
        low = eps / n  # Eq. 35, a != a*
        probs = np.where(self.valid[s], low[:, None], 0.0)
        rows = np.arange(len(slots))
        probs[rows, g] = 1.0 - eps + low  # Eq. 35, a = a*
        k = cumulative_draw(probs, n, self.uniforms.draw(slots))
        self.last_s[slots] = s
        self.last_k[slots] = k
        self.last_vals[slots] = qs
        self.last_prob[slots] = probs[rows, k]
        self.last_greedy[slots] = k == g
        self.has_last[slots] = True
        return k

    def _r_ref(self, slots, s, k):
        return np.nan

    def _observe(self, slots, r, s_next, pc, t, extra) -> None:
        s, k = self.last_s[slots], self.last_k[slots]
        private = {
            "prob": np.maximum(self.last_prob[slots], _TINY),
            "greedy": self.last_greedy[slots],
        }
        self._record(slots, s, k, self.last_vals[slots], r, self._r_ref(slots, s, k),
                     pc, t, extra, private)

    # -- learning at the episode's end -----------------------------------------------------
    def _learn(self, slots, rows, per, eth) -> None:
        c = self._steps.cols
        for slot, srows, erows in per:
            r_idx = rows[srows]
            s = c["s"][r_idx]
            self.know["seen"][slot, s] = True
            episode = list(zip(s.tolist(), c["k"][r_idx].tolist(), c["r"][r_idx].tolist(),
                               c["prob"][r_idx].tolist(), c["greedy"][r_idx].tolist()))
            self._learn_slot(slot, episode, eth, erows)
            for st in set(s.tolist()):
                self._improve(slot, st)

    def _improve(self, slot: int, s: int) -> None:
        """π(s) <- argmax_a Q(s, a) (Alg. 6-7), keeping π(s) when it is among the maxima."""
        n = int(self.n_act[s])
        qs = self.know["Q"][slot, s, :n].tolist()
        best = max(qs)
        cur = int(self.know["pi"][slot, s])
        if 0 <= cur < n and qs[cur] == best:
            return
        self.know["pi"][slot, s] = qs.index(best)

    def _weighted_step(self, slot: int, s: int, k: int, log_w: float, target: float) -> None:
        """Eq. 17-18 in log space, as ``_OffPolicy._weighted_step``."""
        LW, Q = self.know["log_W"], self.know["Q"]
        log_W = log_add(float(LW[slot, s, k]), log_w)  # Eq. 17
        LW[slot, s, k] = log_W
        q = float(Q[slot, s, k])
        Q[slot, s, k] = q + math.exp(log_w - log_W) * (target - q)  # Eq. 18

    def _learn_slot(self, slot, episode, eth, erows) -> None:  # pragma: no cover
        raise NotImplementedError


@register_population
class MCPopulation(_OffPolicy):
    name = "mc"
    fields = _OffPolicy._fields()

    def _learn_slot(self, slot, episode, eth, erows) -> None:
        T = len(episode)
        tau = 0
        for t in range(T - 1, -1, -1):
            if not episode[t][4]:
                tau = t  # Alg. 6: the latest time at which a_tau != pi(s_tau)
                break
        gamma = float(self.params.gamma)
        R = [0.0] * T
        G = 0.0
        for t in range(T - 1, -1, -1):
            G = episode[t][2] + gamma * G  # Eq. 12
            R[t] = G
        log_w = _neg_log_suffix([e[3] for e in episode], inclusive=False)
        first: set[tuple] = set()
        for t in range(tau, T):
            key = (episode[t][0], episode[t][1])
            if key in first:
                continue
            first.add(key)
            self._weighted_step(slot, key[0], key[1], log_w[t], R[t])  # Eq. 36, 17-18


class _RoughOffPolicy(_OffPolicy):
    log_W0 = 0.0  # Alg. 7: W(s, a) <- 1

    def _nu_bar(self, slot: int, current: dict[int, float], overall: float) -> np.ndarray:
        """ν̄ by action index for this episode's weights (missing actions filled in)."""
        raise NotImplementedError  # pragma: no cover

    def _learn_slot(self, slot, episode, eth, erows) -> None:
        T = len(episode)
        tau = 0
        for t in range(T):
            if not episode[t][4]:
                tau = t  # Alg. 7: the first time at which a_tau != pi(s_tau)
                break
        res, current, idx = self.coverage_of(eth, erows, self.params.attributes)  # Eq. 37
        nu_bar = self._nu_bar(slot, current, res.overall)  # by action index
        log_prod = _neg_log_suffix([e[3] for e in episode], inclusive=True)
        C: dict[tuple, int] = {}
        Rm: dict[tuple, float] = {}
        act_idx = self.act_idx
        for t in range(tau, T):
            s, k, r = episode[t][0], episode[t][1], episode[t][2]
            key = (s, k)
            c = C.get(key, 0) + 1
            C[key] = c
            R_sa = Rm.get(key, 0.0)
            R_sa = R_sa + (r - R_sa) / c  # Alg. 7: R <- R + 1/C [r_t - R]
            Rm[key] = R_sa
            log_w = math.log1p(float(nu_bar[act_idx[s, k]])) + log_prod[t]  # Eq. 39
            self._weighted_step(slot, s, k, log_w, R_sa)
        used = np.array([float(nu_bar[i]) for i in idx], dtype=float)
        if len(used):
            eth.columns["r_ref"][erows] = used[res.block_action[res.block]]


@register_population
class TOEPopulation(_RoughOffPolicy):
    name = "toe"
    fields = _RoughOffPolicy._fields()

    def _nu_bar(self, slot, current, overall):
        out = np.zeros(self.A)  # every action of the episode has rows in its own ethogram
        for i, v in current.items():
            out[i] = v
        return out


@register_population
class EOEPopulation(_RoughOffPolicy):
    name = "eoe"
    fields = {**_RoughOffPolicy._fields(), "nu_bar": (("A",), float, 0.0),
              "nu_bar_has": (("A",), bool, False), "nu_bar_overall": ((), float, 0.0)}

    def _missing(self, slots):
        if getattr(self.params, "absent", "keep") == "overall":
            return self.know["nu_bar_overall"][slots]
        return 0.0

    def _r_ref(self, slots, s, k):
        a = self.act_idx[s, k]
        return np.where(self.know["nu_bar_has"][slots, a], self.know["nu_bar"][slots, a],
                        self._missing(slots))

    def _nu_bar(self, slot, current, overall):
        nu, has = self.know["nu_bar"], self.know["nu_bar_has"]
        previous = np.where(has[slot], nu[slot], self._missing(slot))
        if getattr(self.params, "absent", "keep") == "overall":
            has[slot] = False  # in force from the next episode: this episode's only
        for i, v in current.items():
            nu[slot, i] = v
            has[slot, i] = True
        self.know["nu_bar_overall"][slot] = overall
        return previous
