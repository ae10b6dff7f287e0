"""Across-seed statistics: t-intervals, mean bands, tail means and paired comparisons."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import analysis


def test_t_interval_matches_the_formula() -> None:
    """The interval is mean ± t(0.975, n-1) s / sqrt(n)."""
    v = np.array([1.0, 2.0, 3.0, 4.0])
    mean, lo, hi = analysis.t_interval(v)
    half = stats.t.ppf(0.975, 3) * v.std(ddof=1) / 2
    assert (mean, lo, hi) == pytest.approx((2.5, 2.5 - half, 2.5 + half))


def test_mean_band_per_group_and_episode() -> None:
    """mean_band gives n, mean and interval per method and episode."""
    m = pd.DataFrame({"method": ["a"] * 4, "episode": [0, 0, 1, 1], "x": [1.0, 3.0, 2.0, 2.0]})
    band = analysis.mean_band(m, "x")
    assert band["mean"].tolist() == [2.0, 2.0] and band["n"].tolist() == [2, 2]
    assert band.loc[1, "low"] == band.loc[1, "high"] == 2.0
    assert band.loc[0, "low"] < 2.0 < band.loc[0, "high"]


def test_tail_means_use_the_last_half_of_the_longest_run() -> None:
    """Runs are averaged over the last half of the longest run's episodes; none there is NaN."""
    m = pd.DataFrame({"run": ["r0"] * 4 + ["r1"] * 6 + ["r2"] * 2,
                      "seed": [0] * 4 + [1] * 6 + [2] * 2,
                      "episode": [0, 1, 2, 3, 0, 1, 2, 3, 4, 5, 0, 1],
                      "x": [0, 0, 1, 3, 0, 0, 5, 7, 100, 100, 9, 9]})
    tm = analysis.tail_means(m, "x")
    assert tm[0] == 3.0 and tm[1] == pytest.approx((7 + 100 + 100) / 3) and np.isnan(tm[2])
    assert analysis.tail_means(m, "x", episodes=4).to_dict() == {
        0: 2.0, 1: 6.0, 2: pytest.approx(np.nan, nan_ok=True)}


def test_compare_pairs_by_seed() -> None:
    """With shared seeds the comparison is a paired t-test on per-seed differences."""
    a = pd.Series([1.0, 2.0, 3.5, 4.0], index=[0, 1, 2, 3])
    b = pd.Series([0.5, 1.8, 3.0, 3.9], index=[0, 1, 2, 3])
    c = analysis.compare(a, b)
    assert c.test == "paired t" and c.n == 4
    assert c.diff == pytest.approx((a - b).mean())
    assert c.p == pytest.approx(stats.ttest_rel(a, b).pvalue)
    assert c.low < c.diff < c.high


def test_compare_falls_back_to_welch_without_shared_seeds() -> None:
    """Different seeds: Welch's t-test on the two groups."""
    a = pd.Series([1.0, 2.0, 3.0], index=[0, 1, 2])
    b = pd.Series([2.0, 3.0, 5.0], index=[7, 8, 9])
    c = analysis.compare(a, b)
    assert c.test == "Welch t"
    assert c.p == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)
    assert c.diff == pytest.approx(-4 / 3)


class TestCompareDegenerate:
    """Every paired difference the same value: the t statistic is undefined."""

    def test_constant_nonzero_difference_is_not_p_zero(self) -> None:
        """p is the exact Wilcoxon p, 2 / 2^n, never 0 (the old bug)."""
        a = pd.Series([1.0, 2.0, 3.0, 4.0, 5.0])
        c = analysis.compare(a, a - 0.1)
        assert c.p == pytest.approx(2 / 2**5) and c.p > 0
        assert c.test.startswith("Wilcoxon") and c.diff == pytest.approx(0.1)
        assert np.isnan(c.effect)

    def test_constant_zero_difference(self) -> None:
        """Identical values: p = 1, no difference."""
        a = pd.Series([1.0, 2.0, 3.0])
        c = analysis.compare(a, a.copy())
        assert (c.p, c.diff) == (1.0, 0.0)


def test_compare_interval_and_effect_come_from_scipy() -> None:
    """The mean difference's interval is scipy's; d_z's interval inverts the noncentral t."""
    a = pd.Series([1.0, 2.0, 3.5, 4.0, 2.5])
    b = pd.Series([0.5, 1.8, 3.0, 3.9, 1.0])
    c = analysis.compare(a, b)
    ci = stats.ttest_rel(a, b).confidence_interval()
    assert (c.low, c.high) == pytest.approx((ci.low, ci.high))
    d = (a - b).to_numpy()
    n = len(d)
    assert c.effect == pytest.approx(d.mean() / d.std(ddof=1))
    t = c.effect * np.sqrt(n)
    assert stats.nct.cdf(t, n - 1, c.effect_low * np.sqrt(n)) == pytest.approx(0.975)
    assert stats.nct.cdf(t, n - 1, c.effect_high * np.sqrt(n)) == pytest.approx(0.025)
    assert c.effect_low < c.effect < c.effect_high


class TestHolm:
    """Holm's step-down adjustment."""

    def test_hand_worked(self) -> None:
        """Sorted p (0.01, 0.03, 0.04) x (3, 2, 1), made monotone, capped at 1."""
        assert analysis.holm([0.04, 0.01, 0.03]).tolist() == pytest.approx([0.06, 0.03, 0.06])
        assert analysis.holm([0.5, 0.9]).tolist() == [1.0, 1.0]

    def test_nan_is_left_out_of_the_family(self) -> None:
        """An untestable comparison does not enlarge the family."""
        out = analysis.holm([np.nan, 0.02, 0.5])
        assert np.isnan(out[0]) and out[1:].tolist() == pytest.approx([0.04, 0.5])

    def test_issue_13_panels(self) -> None:
        """The README's two p-values of Fig. 13 over its six panels: neither stays below 0.05."""
        adj = analysis.holm([0.035, 0.015, 0.54, 0.6, 0.7, 0.8])
        assert adj[0] == pytest.approx(0.035 * 5) and adj[1] == pytest.approx(0.015 * 6)
        assert (adj >= 0.05).all()


def test_report_words_identical_arms_plainly() -> None:
    """Two arms equal on every seed are reported as equal, not as one 'ahead by 0'."""
    from analysis.report import _ahead, verdict

    a = pd.Series([0.2, 0.4, 0.3])
    c = analysis.compare(a, a.copy())
    assert _ahead("TOE", "EOE", c, "reward_norm") == (
        "TOE and EOE equal on every one of 3 seeds (no test needed; p = 1)")
    assert verdict(">=", c) == "agrees (comparable)" and verdict(">", c).startswith("not shown")
