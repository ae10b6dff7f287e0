"""Batched preference methods: IRC (Alg. 2), RCRC (Alg. 3), AC (Alg. 4), ACRC (Alg. 5).

The same lines as :mod:`learning.methods.comparison` and :mod:`learning.methods.actor_critic`,
over arrays: ``p[slot, s, k]`` is p(s, A(s)[k]); the Gibbs softmax (Eq. 24) draws one
uniform per deciding slot.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from learning.batched.base import Population, register_population
from learning.policies import sample_softmax

__all__ = ["ACPopulation", "ACRCPopulation", "IRCPopulation", "RCRCPopulation"]


def softmax_draw(prefs: np.ndarray, outside_t: np.ndarray, n: np.ndarray, u: np.ndarray):
    """Index drawn from the Eq. 24 softmax of each row of ``prefs`` (``sample_softmax``).

    Positions outside A(s) (``outside_t`` -inf there, 0 in A(s), one column per row of
    ``prefs``) weigh 0; the cumulative sum runs left to right as the reference loop does; a
    uniform above the total (rounding) takes the last action.  The result is the
    reference's index exactly (near-boundary rows are redone with it).  The work is laid
    out one row per action position: every step is then one operation over all the swarms
    (reducing each short row of ``prefs`` on its own costs far more).
    """
    c = np.add(prefs.T, outside_t, order="C")  # p, or -inf outside A(s)
    c -= c.max(axis=0)
    np.exp(c, out=c)  # Eq. 24, shifted by max p
    # the cumulative sum, left to right: each position is added to the sum before it, one
    # addition per element, as in the reference loop
    c.cumsum(axis=0, out=c)
    total = c[-1]
    target = u * total
    i = np.minimum((c <= target).sum(axis=0), n - 1)
    # numpy's exp may differ from math.exp in the last bit: where the draw lies that close
    # to a boundary, redo the row exactly as the reference does (math.exp, same loop)
    c -= target
    near = np.abs(c, out=c) <= 1e-12 * total
    if np.count_nonzero(near):
        for j in near.any(axis=0).nonzero()[0].tolist():
            i[j] = sample_softmax(prefs[j, : n[j]].tolist(), float(u[j]))
    return i


class _Preference(Population):
    """Gibbs-softmax actor over p(s, a), all starting at 0 (Alg. 2-5)."""

    fields = {"p": (("S", "K"), float, 0.0)}

    def act(self, slots: np.ndarray, s: np.ndarray) -> np.ndarray:
        slots = np.asarray(slots, np.int64)
        s = np.asarray(s, np.int64)
        prefs = self.rows("p", slots, s)
        k = softmax_draw(prefs, self.outside_t.take(s, axis=1), self.n_act.take(s),
                         self.uniforms.draw(slots))
        self.last_s[slots] = s
        self.last_k[slots] = k
        self.last_vals[slots] = prefs
        self.has_last[slots] = True
        return k

    def _observe(self, slots, r, s_next, pc, t, extra) -> None:
        s = self.last_s.take(slots)  # take: a fraction of the cost of indexing by an array
        k = self.last_k.take(slots)
        vals = self.last_vals.take(slots, axis=0)
        rows = np.arange(len(slots))
        new_p, r_ref = self._update(slots, s, k, r, s_next, vals[rows, k])
        self.know["p"][slots, s, k] = new_p
        if self.p_at == "after":
            vals[rows, k] = new_p
        self._record(slots, s, k, vals, r, r_ref, pc, t, extra)

    def _update(self, slots, s, k, r, s_next, p_sa):  # pragma: no cover - abstract
        raise NotImplementedError


class _RoughReference:
    """r̄ from rough coverage (Eq. 26) of each slot's episode ethogram (Alg. 3, 5)."""

    # provided by the population class this mixes into
    know: dict[str, np.ndarray]
    params: Any
    act_idx: np.ndarray
    coverage_of: Any

    _rough_fields = {"r_bar": ((), float, 0.0), "r_bar_a": (("A",), float, 0.0),
                     "r_bar_a_has": (("A",), bool, False)}

    def _reference(self, slots, s, k):
        """r̄ in force for the chosen actions (``RoughReference.reference``)."""
        r_bar = self.know["r_bar"][slots]
        if self.params.reference != "action":
            return r_bar
        a = self.act_idx[s, k]
        has = self.know["r_bar_a_has"][slots, a]
        # an action without blocks in the last episode: its old value, or the overall one
        missing = r_bar if getattr(self.params, "absent", "keep") == "overall" else 0.0
        return np.where(has, self.know["r_bar_a"][slots, a], missing)

    def _learn(self, slots, rows, per, eth) -> None:
        r_bar, r_bar_a, has = self.know["r_bar"], self.know["r_bar_a"], self.know["r_bar_a_has"]
        fresh = getattr(self.params, "absent", "keep") == "overall"
        for slot, _, erows in per:
            # Alg. 3/5: extract the ethogram, discretise it, compute r_bar as in Eq. 26
            res, nu_bar, _ = self.coverage_of(eth, erows, self.params.attributes)
            r_bar[slot] = res.overall  # Eq. 26 over all blocks
            if fresh:  # absent actions fall back to r_bar
                has[slot] = False
            if nu_bar:
                r_bar_a[slot, list(nu_bar)] = list(nu_bar.values())  # Eq. 26 per action
                has[slot, list(nu_bar)] = True


@register_population
class IRCPopulation(_Preference):
    """Incremental reinforcement comparison (``irc``, Alg. 2) over many slots."""

    name = "irc"
    fields = {**_Preference.fields, "r_bar": ((), float, 0.0)}

    def _update(self, slots, s, k, r, s_next, p_sa):
        prm = self.params
        r_bar = self.know["r_bar"].take(slots)
        excess = r - r_bar
        p_sa = p_sa + float(prm.beta) * excess  # Eq. 22: p <- p + beta [r - r_bar]
        self.know["r_bar"][slots] = r_bar + float(prm.alpha) * excess  # Eq. 23
        return p_sa, r_bar


@register_population
class RCRCPopulation(_RoughReference, _Preference):
    """Rough coverage reinforcement comparison (``rcrc``, Alg. 3) over many slots."""

    name = "rcrc"
    fields = {**_Preference.fields, **_RoughReference._rough_fields}

    def _update(self, slots, s, k, r, s_next, p_sa):
        r_bar = self._reference(slots, s, k)
        return p_sa + float(self.params.beta) * (r - r_bar), r_bar  # Alg. 3


@register_population
class ACPopulation(_Preference):
    """Actor-critic (``ac``, Alg. 4) over many slots."""

    name = "ac"
    fields = {**_Preference.fields, "V": (("S",), float, 0.0), "count": (("S",), np.int64, 0)}

    def _delta(self, slots, s, r, s_next):
        V, count = self.know["V"], self.know["count"]
        n = count[slots, s] + 1  # Alg. 4: Count(s) <- Count(s) + 1
        count[slots, s] = n
        v = V[slots, s]
        v = v + (r - v) / n  # Alg. 4: V(s) <- V(s) + 1/Count(s) [r - V(s)]
        V[slots, s] = v
        return r + float(self.params.gamma) * V[slots, s_next] - v  # Eq. 27

    def _update(self, slots, s, k, r, s_next, p_sa):
        delta = self._delta(slots, s, r, s_next)
        return p_sa + float(self.params.beta) * delta, np.nan  # Eq. 28


@register_population
class ACRCPopulation(_RoughReference, ACPopulation):
    """Rough coverage actor-critic (``acrc``, Alg. 5) over many slots."""

    name = "acrc"
    fields = {**ACPopulation.fields, **_RoughReference._rough_fields}

    def _update(self, slots, s, k, r, s_next, p_sa):
        delta = self._delta(slots, s, r, s_next)
        r_bar = self._reference(slots, s, k)
        return p_sa + float(self.params.beta) * (delta - r_bar), r_bar  # Eq. 29
