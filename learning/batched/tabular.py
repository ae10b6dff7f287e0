"""Batched textbook baselines: Q-learning, SARSA, off-policy MC (weighted IS), the gradient
bandit and the one-step actor-critic (:mod:`learning.baselines`), over arrays.

``has_row[slot, s]`` says whether the table has a row for s (the per-object dict has the
key): a state never acted in is worth 0 (terminal), as in the reference.
"""

from __future__ import annotations

import math

import numpy as np

from learning.batched.base import Population, register_population

__all__ = [
    "ActorCriticTDPopulation",
    "GradientBanditPopulation",
    "MCWeightedISPopulation",
    "QLearningPopulation",
    "SarsaPopulation",
]

_exp = np.frompyfunc(math.exp, 1, 1)


def _math_exp(x: np.ndarray) -> np.ndarray:
    """Elementwise ``math.exp`` (bit-equal to the reference's pure-Python weights)."""
    return _exp(x).astype(float)


class _Tabular(Population):
    def _grow_private(self, old: int, cap: int) -> None:
        add = cap - old
        self.last_prob = np.concatenate([getattr(self, "last_prob", np.zeros(0)), np.zeros(add)])

    def _masked(self, vals: np.ndarray, s: np.ndarray) -> np.ndarray:
        return np.where(self.valid[s], vals, -np.inf)

    def _epsilon_greedy(self, slots, s, vals, eps):
        """``TabularController._epsilon_greedy`` for every row: (index, probability)."""
        n = self.n_act[s]
        x = self._masked(vals, s)
        top = x.max(axis=1)
        is_top = x == top[:, None]
        nb = is_top.sum(axis=1)
        explore = self.uniforms.draw(slots) < eps
        need = explore | (nb > 1)
        u2 = np.zeros(len(slots))
        if need.any():
            u2[need] = self.uniforms.draw(slots[need])
        i_exp = np.minimum((u2 * n).astype(np.int64), n - 1)
        kk = np.minimum((u2 * nb).astype(np.int64), nb - 1)
        i_tie = np.argmax(is_top & (np.cumsum(is_top, axis=1) == (kk + 1)[:, None]), axis=1)
        i_first = np.argmax(is_top, axis=1)
        i = np.where(explore, i_exp, np.where(nb == 1, i_first, i_tie))
        rows = np.arange(len(slots))
        prob = eps / n + np.where(x[rows, i] == top, (1.0 - eps) / nb, 0.0)
        return i, prob

    def _softmax(self, slots, s, vals, tau):
        """``TabularController._softmax`` for every row: (index, probability)."""
        n = self.n_act[s]
        x = self._masked(vals if tau == 1.0 else vals / tau, s)
        top = x.max(axis=1, keepdims=True)
        w = _math_exp(x - top)
        z = 1.0 / np.cumsum(w, axis=1)[:, -1]
        probs = w * z[:, None]
        u = self.uniforms.draw(slots)
        c = np.cumsum(probs, axis=1)
        i = np.minimum((c <= u[:, None]).sum(axis=1), n - 1)
        return i, probs[np.arange(len(slots)), i]

    def _gibbs(self, slots, s, vals):
        """``_gibbs_act``: index drawn with weights w = exp(h - max h); keeps (w, z)."""
        n = self.n_act[s]
        x = self._masked(vals, s)
        w = _math_exp(x - x.max(axis=1, keepdims=True))
        c = np.cumsum(w, axis=1)
        z = c[:, -1]
        target = self.uniforms.draw(slots) * z
        i = np.minimum((c <= target[:, None]).sum(axis=1), n - 1)
        self.last_w[slots] = w
        self.last_z[slots] = z
        return i

    def _row_max(self, slots, s):
        return self._masked(self.know[self.table][slots, s], s).max(axis=1)


class _TD(_Tabular):
    table = "Q"
    q_is_p = True

    @classmethod
    def _fields(cls):
        return {"Q": (("S", "K"), float, None), "has_row": (("S",), bool, False)}

    def __init__(self, params, *args, **kwargs):
        self.fields = {**self._fields(), "Q": (("S", "K"), float, float(params.q0))}
        super().__init__(params, *args, **kwargs)

    def _select(self, slots, s):
        self.know["has_row"][slots, s] = True
        vals = self.know["Q"][slots, s]
        prm = self.params
        if prm.exploration == "softmax":
            i, prob = self._softmax(slots, s, vals, float(prm.tau))
        else:
            i, prob = self._epsilon_greedy(slots, s, vals, float(prm.epsilon))
        self.last_s[slots] = s
        self.last_k[slots] = i
        self.last_prob[slots] = prob
        self.has_last[slots] = True
        return i

    def _policy_value(self, slots, s):
        """E_pi[Q(s, A)] under the exploring policy (``_TDControl._policy_value``)."""
        prm = self.params
        vals = self.know["Q"][slots, s]
        x = self._masked(vals, s)
        n = self.n_act[s]
        if prm.exploration == "softmax":
            tau = float(prm.tau)
            y = x if tau == 1.0 else x / tau
            w = _math_exp(y - y.max(axis=1, keepdims=True))
            z = 1.0 / np.cumsum(w, axis=1)[:, -1]
            pv = np.where(self.valid[s], (w * z[:, None]) * vals, 0.0)
            return np.cumsum(pv, axis=1)[:, -1]
        eps = float(prm.epsilon)
        tot = np.cumsum(np.where(self.valid[s], vals, 0.0), axis=1)[:, -1]
        return eps * tot / n + (1.0 - eps) * x.max(axis=1)


@register_population
class QLearningPopulation(_TD):
    name = "q_learning"

    def act(self, slots, s):
        return self._select(np.asarray(slots, np.int64), np.asarray(s, np.int64))

    def _observe(self, slots, r, s_next, pc, t, extra):
        Q, has = self.know["Q"], self.know["has_row"]
        s, k = self.last_s[slots], self.last_k[slots]
        v_next = np.where(has[slots, s_next], self._row_max(slots, s_next), 0.0)
        r_ref = self._row_max(slots, s)
        q = Q[slots, s, k]
        prm = self.params
        Q[slots, s, k] = q + float(prm.alpha) * (r + float(prm.gamma) * v_next - q)  # Eq. 6.8
        self._record(slots, s, k, Q[slots, s], r, r_ref, pc, t, extra)


@register_population
class SarsaPopulation(_TD):
    name = "sarsa"

    def _grow_private(self, old, cap):
        super()._grow_private(old, cap)
        add = cap - old
        for name, fill, dt in (("pend", False, bool), ("pend_s", 0, np.int64),
                               ("pend_k", 0, np.int64), ("pend_r", 0.0, float),
                               ("pend_next", 0, np.int64)):
            old_a = getattr(self, name, np.zeros(0, dt))
            setattr(self, name, np.concatenate([old_a, np.full(add, fill, dt)]))

    def _reset_private(self, slot):
        self.pend[slot] = False

    def _update(self, slots, target_next):
        Q = self.know["Q"]
        s, k, r = self.pend_s[slots], self.pend_k[slots], self.pend_r[slots]
        q = Q[slots, s, k]
        prm = self.params
        Q[slots, s, k] = q + float(prm.alpha) * (r + float(prm.gamma) * target_next - q)  # Eq. 6.7
        self.pend[slots] = False

    def _flush(self, slots):
        if not len(slots):
            return
        nxt = self.pend_next[slots]
        has = self.know["has_row"][slots, nxt]
        v = np.zeros(len(slots))
        if has.any():
            v[has] = self._policy_value(slots[has], nxt[has])
        self._update(slots, v)

    def act(self, slots, s):
        slots = np.asarray(slots, np.int64)
        s = np.asarray(s, np.int64)
        pend = self.pend[slots]
        self._flush(slots[pend & (self.pend_next[slots] != s)])
        i = self._select(slots, s)
        still = self.pend[slots]
        if still.any():
            ps = slots[still]
            self._update(ps, self.know["Q"][ps, s[still], i[still]])
        return i

    def _observe(self, slots, r, s_next, pc, t, extra):
        self._flush(slots[self.pend[slots]])
        s, k = self.last_s[slots], self.last_k[slots]
        self.pend[slots] = True
        self.pend_s[slots], self.pend_k[slots] = s, k
        self.pend_r[slots], self.pend_next[slots] = r, s_next
        self._record(slots, s, k, self.know["Q"][slots, s], r, self._row_max(slots, s),
                     pc, t, extra)

    def _before_end(self, slots):
        self._flush(slots[self.pend[slots]])


@register_population
class MCWeightedISPopulation(_TD):
    name = "mc_wis"

    @classmethod
    def _fields(cls):
        return {"Q": (("S", "K"), float, None), "log_C": (("S", "K"), float, -math.inf)}

    def act(self, slots, s):
        slots = np.asarray(slots, np.int64)
        s = np.asarray(s, np.int64)
        vals = self.know["Q"][slots, s]
        i, prob = self._epsilon_greedy(slots, s, vals, float(self.params.epsilon))
        self.last_s[slots], self.last_k[slots], self.last_prob[slots] = s, i, prob
        self.has_last[slots] = True
        return i

    def _observe(self, slots, r, s_next, pc, t, extra):
        s, k = self.last_s[slots], self.last_k[slots]
        self._record(slots, s, k, self.know["Q"][slots, s], r, self._row_max(slots, s),
                     pc, t, extra, {"prob": self.last_prob[slots]})

    def _learn(self, slots, rows, per, eth):
        c = self._steps.cols
        Q, LC = self.know["Q"], self.know["log_C"]
        gamma = float(self.params.gamma)
        for slot, srows, _ in per:
            r_idx = rows[srows]
            steps = zip(c["s"][r_idx].tolist(), c["k"][r_idx].tolist(),
                        c["r"][r_idx].tolist(), c["prob"][r_idx].tolist())
            G = 0.0
            log_W = 0.0
            for s, k, r, b in reversed(list(steps)):
                G = gamma * G + r  # G <- gamma G + R_{t+1} (§5.7)
                lc = float(LC[slot, s, k])
                if lc == -math.inf:
                    log_c = log_W
                else:
                    x, y = (lc, log_W) if lc >= log_W else (log_W, lc)
                    log_c = x + math.log1p(math.exp(y - x))  # C <- C + W (Eq. 5.8)
                LC[slot, s, k] = log_c
                q = float(Q[slot, s, k])
                Q[slot, s, k] = q + math.exp(log_W - log_c) * (G - q)  # Eq. 5.7
                row = Q[slot, s, : self.n_act[s]].tolist()
                if k != row.index(max(row)):  # A_t != pi(S_t)
                    break
                if not b > 0.0:
                    break
                log_W -= math.log(b)  # W <- W / b(A_t | S_t)


class _Softmax(_Tabular):
    """Softmax over preferences with the weights of the act kept for the update."""

    def _grow_private(self, old, cap):
        super()._grow_private(old, cap)
        add = cap - old
        self.last_w = np.concatenate([getattr(self, "last_w", np.zeros((0, self.K))),
                                      np.zeros((add, self.K))])
        self.last_z = np.concatenate([getattr(self, "last_z", np.zeros(0)), np.zeros(add)])

    def act(self, slots, s):
        slots = np.asarray(slots, np.int64)
        s = np.asarray(s, np.int64)
        i = self._gibbs(slots, s, self.know[self.table][slots, s])
        self.last_s[slots], self.last_k[slots] = s, i
        self.has_last[slots] = True
        return i

    def _actor_step(self, slots, s, k, step):
        """h(s, b) -= step/z w_b for every b, then h(s, a) += step (Eq. 2.12, §13.5)."""
        H = self.know[self.table]
        c = step / self.last_z[slots]
        vals = H[slots, s] - c[:, None] * self.last_w[slots]
        rows = np.arange(len(slots))
        vals[rows, k] = vals[rows, k] + step
        vals = np.where(self.valid[s], vals, 0.0)
        H[slots, s] = vals
        return vals


@register_population
class GradientBanditPopulation(_Softmax):
    name = "gradient_bandit"
    table = "H"
    fields = {"H": (("S", "K"), float, 0.0), "r_bar": (("S",), float, 0.0),
              "n": (("S",), np.int64, 0)}

    def _observe(self, slots, r, s_next, pc, t, extra):
        s, k = self.last_s[slots], self.last_k[slots]
        n = self.know["n"][slots, s]
        mean = self.know["r_bar"][slots, s]
        if self.params.baseline:
            r_bar = np.where(n > 0, mean, r)  # R_bar_1 = R_1
        else:
            r_bar = np.zeros(len(slots))
        step = float(self.params.alpha) * (r - r_bar)
        vals = self._actor_step(slots, s, k, step)
        self.know["n"][slots, s] = n + 1
        self.know["r_bar"][slots, s] = mean + (r - mean) / (n + 1)  # Eq. 2.3
        self._record(slots, s, k, vals, r, r_bar, pc, t, extra)


@register_population
class ActorCriticTDPopulation(_Softmax):
    name = "ac_td"
    table = "h"
    fields = {"h": (("S", "K"), float, 0.0), "V": (("S",), float, 0.0)}

    def _grow_private(self, old, cap):
        super()._grow_private(old, cap)
        self.I = np.concatenate([getattr(self, "I", np.zeros(0)), np.ones(cap - old)])

    def _reset_private(self, slot):
        self.I[slot] = 1.0

    def _observe(self, slots, r, s_next, pc, t, extra):
        prm = self.params
        s, k = self.last_s[slots], self.last_k[slots]
        V = self.know["V"]
        v = V[slots, s]
        delta = r + float(prm.gamma) * V[slots, s_next] - v  # TD error, Eq. 6.5
        V[slots, s] = v + float(prm.alpha_v) * delta  # critic (§13.5)
        step = float(prm.alpha) * self.I[slots] * delta
        vals = self._actor_step(slots, s, k, step)
        self.I[slots] *= float(prm.gamma)  # I <- gamma I
        self._record(slots, s, k, vals, r, v, pc, t, extra)

    def _after_end(self, slots):
        self.I[slots] = 1.0
