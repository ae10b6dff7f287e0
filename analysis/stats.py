"""Statistics across seeds: mean curves with 95% intervals, and method comparisons.

Seeds are the unit of replication: each run (one seed) gives one value per episode, or
one value for a whole stretch of episodes, and intervals and tests are computed across
those values.  Two methods run with the same seed see the same initial environment
stream, so comparisons are *paired by seed* when both methods have the same seeds; they
fall back to Welch's unequal-variance test when they do not.  Which test is primary and
how a figure's tests are corrected for multiplicity (:func:`holm`) is declared in
docs/experiments.md.

Example::

    >>> m = analysis.episode_metrics(analysis.load("runs/sweeps/thesis-rc", beta=0.5))
    >>> analysis.mean_band(m, "reward_norm", by="method").head()
    >>> a = analysis.tail_means(m[m.method == "rcrc"], "reward_norm")
    >>> b = analysis.tail_means(m[m.method == "irc"], "reward_norm")
    >>> analysis.compare(a, b)          # RCRC - IRC over the last half, paired by seed
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import optimize, stats

__all__ = ["Comparison", "compare", "holm", "mean_band", "t_interval", "tail_means"]


def t_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high) of the Student-t interval of the mean of ``values`` (NaNs dropped).

    With one value the interval is that value; with none, NaNs.
    """
    v = np.asarray(values, float)
    v = v[~np.isnan(v)]
    n = len(v)
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(v.mean())
    if n == 1 or np.ptp(v) == 0:
        return mean, mean, mean
    lo, hi = stats.t.interval(level, n - 1, loc=mean, scale=stats.sem(v))
    return mean, float(lo), float(hi)


def mean_band(metrics: pd.DataFrame, metric: str, *, by: str | list[str] = "method",
              level: float = 0.95) -> pd.DataFrame:
    """Mean of ``metric`` across runs (seeds) per group and episode, with a t-interval.

    Args:
        metrics: per-episode metrics (:func:`analysis.episode_metrics`), one row per run
            and episode.
        metric: the column to summarise.
        by: the grouping column(s) (a curve each), e.g. ``"method"`` or ``"label"``.
        level: the interval's confidence level.

    Returns:
        Columns: the ``by`` columns, ``episode``, ``n`` (runs), ``mean``, ``low``, ``high``.
    """
    keys = [by] if isinstance(by, str) else list(by)
    g = metrics.groupby(keys + ["episode"], observed=True, sort=True)[metric]
    out = g.agg(n="count", mean="mean", sd="std").reset_index()
    n = out["n"].to_numpy(float)
    se = out["sd"].fillna(0).to_numpy(float) / np.sqrt(np.maximum(n, 1))
    spread = (n > 1) & (se > 0)  # one run, or runs all equal: the band is the mean itself
    lo, hi = stats.t.interval(level, np.maximum(n - 1, 1), loc=out["mean"].to_numpy(float),
                              scale=np.where(spread, se, 1.0))
    out["low"] = np.where(spread, lo, out["mean"])
    out["high"] = np.where(spread, hi, out["mean"])
    return out.drop(columns="sd")


def tail_means(metrics: pd.DataFrame, metric: str, *, fraction: float = 0.5,
               episodes: int | None = None) -> pd.Series:
    """Each run's mean of ``metric`` over the last ``fraction`` of the episodes, by seed.

    Args:
        metrics: per-episode metrics of the runs to summarise (one method, one cell).
        metric: the column.
        fraction: the share of episodes at the end to average (0.5: the last half).
        episodes: the number of episodes the stretch is taken from (default: the most any
            run has: the ecosystem's episode clock is shared, and an episode in which no
            swarm decided has no file, so a run without data in the stretch gives NaN
            and drops out of the comparison, which then counts fewer seeds).

    Returns:
        A Series indexed by seed (one value per run).
    """
    n_ep = metrics.groupby("run", observed=True)["episode"].max() + 1
    total = int(n_ep.max()) if episodes is None else int(episodes)
    start = int(np.floor(total * (1 - fraction)))
    sub = metrics[(metrics["episode"] >= start) & (metrics["episode"] < total)]
    seeds = metrics.groupby("run", observed=True)["seed"].first()
    values = sub.groupby("run", observed=True)[metric].mean().reindex(seeds.index)
    return pd.Series(values.to_numpy(float), index=seeds.to_numpy(), name=metric).sort_index()


@dataclass
class Comparison:
    """The outcome of :func:`compare`: ``a - b`` across seeds.

    Attributes:
        diff: mean difference a - b (paired: mean of per-seed differences).
        low, high: its t-interval (``scipy.stats`` ``confidence_interval``).
        p: two-sided p-value of the primary test (paired t, or Welch; the exact Wilcoxon
            signed-rank test when every paired difference is the same non-zero value,
            where the t statistic is undefined).
        p_wilcoxon: two-sided p of the Wilcoxon signed-rank test (paired only; NaN else),
            the sensitivity check.
        test: which test gave ``p``.
        n: seeds (pairs, or the smaller group).
        mean_a, mean_b: the two means.
        effect: standardised effect size: d_z = mean(d) / sd(d) for paired data, Hedges'
            g for two groups; NaN when the spread is 0.
        effect_low, effect_high: its interval, by inverting the noncentral t
            distribution (``scipy.stats.nct``).
        p_adj: ``p`` adjusted for the family of tests it belongs to (:func:`holm`);
            NaN until a caller adjusts it.
    """

    diff: float
    low: float
    high: float
    p: float
    p_wilcoxon: float
    test: str
    n: int
    mean_a: float
    mean_b: float
    effect: float = float("nan")
    effect_low: float = float("nan")
    effect_high: float = float("nan")
    p_adj: float = float("nan")

    def to_dict(self) -> dict[str, float | str | int]:
        return asdict(self)


def holm(p: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (controls the family-wise error).

    Valid under any dependence between the tests (e.g. panels that share an arm's runs).
    NaN entries are left NaN and do not count towards the family's size.

    >>> holm([0.01, 0.04, 0.03]).round(3).tolist()
    [0.03, 0.06, 0.06]
    """
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = len(ok)
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    stepped = np.maximum.accumulate((m - np.arange(m)) * p[order])  # (m - i) p_(i), monotone
    out[order] = np.minimum(stepped, 1.0)
    return out


def _nct_interval(t_obs: float, df: float, scale: float, level: float) -> tuple[float, float]:
    """Interval of an effect size ``t / scale`` from the noncentral t (ncp at both tails)."""
    if not np.isfinite(t_obs) or df <= 0:
        return float("nan"), float("nan")
    tail = (1 - level) / 2
    width = 10.0 + 2 * abs(t_obs)

    def cdf(nc: float) -> float:  # far tails can come back NaN: use their limits 0 and 1
        v = float(stats.nct.cdf(t_obs, df, nc))
        return v if v == v else float(nc < t_obs)

    def ncp_at(prob: float) -> float:  # the ncp whose cdf at t_obs is prob (decreasing in ncp)
        return optimize.brentq(lambda nc: cdf(nc) - prob, t_obs - width, t_obs + width)

    return float(ncp_at(1 - tail) / scale), float(ncp_at(tail) / scale)


def _all_equal(d: np.ndarray) -> bool:
    """Every paired difference is the same value (up to float rounding)."""
    return bool(np.ptp(d) <= 1e-12 * max(1.0, float(np.max(np.abs(d)))))


def compare(a: pd.Series, b: pd.Series, *, level: float = 0.95) -> Comparison:
    """Compare per-seed values ``a`` and ``b`` (Series indexed by seed).

    Paired by seed (paired t-test, Wilcoxon signed-rank on the differences as the
    sensitivity check) when the two share at least two seeds; otherwise Welch's t-test.
    When every paired difference is the same non-zero value the t statistic is undefined
    (zero spread): ``p`` is then the exact Wilcoxon p (2 / 2^n for n pairs, never 0);
    when they are all 0, ``p`` is 1.  Tests and intervals are ``scipy.stats``'.
    """
    a = a.dropna()
    b = b.dropna()
    common = a.index.intersection(b.index)
    if len(common) >= 2:
        xa, xb = a.loc[common].to_numpy(float), b.loc[common].to_numpy(float)
        d = xa - xb
        n = len(d)
        mean = float(d.mean())
        if _all_equal(d):
            if d[0] == 0:
                p = pw = 1.0
            else:
                pw = p = float(stats.wilcoxon(d, method="exact").pvalue)
            return Comparison(mean, mean, mean, p, pw,
                              "Wilcoxon (t undefined: every difference equal)" if d[0] else
                              "none (every difference 0)", n, float(xa.mean()), float(xb.mean()))
        res = stats.ttest_rel(xa, xb)
        ci = res.confidence_interval(confidence_level=level)
        try:
            pw = float(stats.wilcoxon(d).pvalue)
        except ValueError:
            pw = float("nan")
        dz = mean / float(d.std(ddof=1))  # Cohen's d_z = t / sqrt(n)
        lo_e, hi_e = _nct_interval(float(res.statistic), n - 1, np.sqrt(n), level)
        return Comparison(mean, float(ci.low), float(ci.high), float(res.pvalue), pw,
                          "paired t", n, float(xa.mean()), float(xb.mean()), dz, lo_e, hi_e)
    va, vb = a.to_numpy(float), b.to_numpy(float)
    if len(va) < 2 or len(vb) < 2:
        diff = float(np.mean(va) - np.mean(vb)) if len(va) and len(vb) else float("nan")
        return Comparison(diff, float("nan"), float("nan"), float("nan"), float("nan"),
                          "too few seeds", min(len(va), len(vb)),
                          float(np.mean(va)) if len(va) else float("nan"),
                          float(np.mean(vb)) if len(vb) else float("nan"))
    res = stats.ttest_ind(va, vb, equal_var=False)
    ci = res.confidence_interval(confidence_level=level)
    diff = float(va.mean() - vb.mean())
    na, nb = len(va), len(vb)
    pooled = np.sqrt(((na - 1) * va.var(ddof=1) + (nb - 1) * vb.var(ddof=1)) / (na + nb - 2))
    g = lo_e = hi_e = float("nan")
    if pooled > 0:
        j = 1 - 3 / (4 * (na + nb) - 9)  # Hedges' small-sample correction
        scale = 1 / np.sqrt(1 / na + 1 / nb)
        g = float(j * diff / pooled)
        lo_e, hi_e = (j * x for x in _nct_interval(diff / pooled * scale, na + nb - 2, scale,
                                                    level))
    return Comparison(diff, float(ci.low), float(ci.high), float(res.pvalue), float("nan"),
                      "Welch t", min(na, nb), float(va.mean()), float(vb.mean()), g, lo_e, hi_e)
