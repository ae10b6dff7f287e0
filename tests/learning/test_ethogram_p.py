"""The ethogram's p: the preference at decision time, as Table 1 has it (``record_p``)."""

from __future__ import annotations

import pytest

import learning
from learning.errors import ParameterError

# Table 1 (§2): s = 1, PC = 3, A(s) = {4, 5}; action 5 is chosen four times with rewards
# 0.010, 0.011, 0.012, 0.013, then action 4 once (x8) with reward 0.010.  Both start at
# p = 0.010.  With beta = 1 and r_bar = 0 (RCRC's first episode, Alg. 3) each choice of 5
# adds its reward to p(1, 5): x3's p = x1's p + x1's r = 0.020, then 0.031, 0.043, 0.056
# (x9), while the chosen x8 still shows the p it was chosen with, 0.010.
STEPS = [(5, 0.010), (5, 0.011), (5, 0.012), (5, 0.013), (4, 0.010)]
TABLE_1_P = [0.010, 0.010, 0.010, 0.020, 0.010, 0.031, 0.010, 0.043, 0.010, 0.056]
TABLE_1_D = [0, 1, 0, 1, 0, 1, 0, 1, 1, 0]
PREFERENCE_METHODS = ("irc", "rcrc", "ac", "acrc")


def table_1_episode(**params):
    """Play Table 1's five decisions through act + observe (the choice is forced)."""
    ctl = learning.make("rcrc", beta=1.0, seed=0, **params)
    ctl.p[(1, 4)] = ctl.p[(1, 5)] = 0.010
    for a, r in STEPS:
        ctl.act(1, (4, 5))
        ctl.observe(1, a, r, 1, pc=3)
    return ctl, ctl.end_episode().to_pandas()


class TestTable1:
    """A hand-worked sequence in the manner of Table 1."""

    def test_decision_time_p_is_table_1(self):
        """The default records p at decision time: Table 1's p and d columns, row by row."""
        _, df = table_1_episode()
        assert df["a"].tolist() == [4, 5] * 5
        assert df["s"].tolist() == [1] * 10 and df["pc"].tolist() == [3] * 10
        assert df["p"].tolist() == pytest.approx(TABLE_1_P, abs=1e-12)
        assert df["d"].tolist() == TABLE_1_D

    def test_updated_p_is_the_named_option(self):
        """``record_p="updated"`` shows the chosen row's p after the step's update."""
        ctl, df = table_1_episode(record_p="updated")
        updated = [0.010, 0.020, 0.010, 0.031, 0.010, 0.043, 0.010, 0.056, 0.020, 0.056]
        assert df["p"].tolist() == pytest.approx(updated, abs=1e-12)
        assert ctl.p[(1, 4)] == pytest.approx(0.020) and ctl.p[(1, 5)] == pytest.approx(0.056)

    def test_learning_is_the_same_within_the_episode(self):
        """Only what is recorded differs: p(s, a) itself is updated identically."""
        a, _ = table_1_episode()
        b, _ = table_1_episode(record_p="updated")
        assert a.p == b.p


@pytest.mark.parametrize("name", PREFERENCE_METHODS)
class TestDecisionTime:
    """Every preference method records the p its choice was drawn from."""

    def test_rows_hold_the_preferences_before_the_update(self, name):
        """Each step's rows equal p(s, ·) read just before act()."""
        ctl = learning.make(name, beta=0.5, seed=4)
        seen = []
        for k in range(30):
            s = k % 3
            seen.append([ctl.p.get((s, a), 0.0) for a in ("x", "y", "z")])
            a = ctl.act(s, ("x", "y", "z"))
            ctl.observe(s, a, float(k % 5) / 4, (k + 1) % 3)
        df = ctl.end_episode().to_pandas()
        assert df["p"].to_numpy().reshape(30, 3).tolist() == seen
        assert len({tuple(v) for v in seen}) > 3  # the preferences did move

    def test_record_p_is_checked(self, name):
        """An unknown convention is refused with the choices."""
        with pytest.raises(ParameterError, match="'record_p' must be one of 'decision', 'updated'"):
            learning.make(name, record_p="after")
