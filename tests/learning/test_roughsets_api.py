"""learning.roughsets: Table 1 of the thesis (§3.2), the equations one by one, the errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from learning import EcosimError
from learning import roughsets as rs

B = ["s", "pc", "a", "p", "r"]


@pytest.fixture
def table1() -> pd.DataFrame:
    """Table 1 (Sample Information System), rows x0..x9."""
    return pd.DataFrame(
        {
            "s": [1] * 10,
            "pc": [3] * 10,
            "a": [4, 5] * 5,
            "p": [0.010, 0.010, 0.010, 0.020, 0.010, 0.031, 0.010, 0.043, 0.010, 0.056],
            "r": [0.010, 0.010, 0.010, 0.011, 0.010, 0.012, 0.010, 0.013, 0.010, 0.014],
            "d": [0, 1, 0, 1, 0, 1, 0, 1, 1, 0],
        },
        index=[f"x{i}" for i in range(10)],
    )


def D(table: pd.DataFrame) -> pd.Index:
    return table.index[table["d"] == 1]


class TestTable1:
    """The worked example of §3.2 reproduces exactly."""

    def test_blocks(self, table1):
        """B_ac=4(x0) = {x0, x2, x4, x6, x8}; every ac=5 row is its own block."""
        blocks = [set(b) for b in rs.partition(table1, B)]
        assert blocks == [{"x0", "x2", "x4", "x6", "x8"}, {"x1"}, {"x3"}, {"x5"}, {"x7"}, {"x9"}]

    def test_lower_approximation(self, table1):
        """B_*D = {x1, x3, x5, x7}."""
        assert set(rs.lower_approximation(table1, B, D(table1))) == {"x1", "x3", "x5", "x7"}

    def test_lower_coverage_of_each_block(self, table1):
        """ν = 0.25 for the blocks of x1, x3, x5, x7 and 0 for those of x0 and x9."""
        nu = {x: rs.lower_coverage(table1, B, x) for x in ["x0", "x1", "x3", "x5", "x7", "x9"]}
        assert nu == {"x0": 0.0, "x1": 0.25, "x3": 0.25, "x5": 0.25, "x7": 0.25, "x9": 0.0}

    def test_block_table(self, table1):
        """block_coverages lists the six blocks with their action, size and ν."""
        bc = rs.block_coverages(table1, B)
        assert bc["action"].tolist() == [4, 5, 5, 5, 5, 5]
        assert bc["size"].tolist() == [5, 1, 1, 1, 1, 1]
        assert bc["nu"].tolist() == [0.0, 0.25, 0.25, 0.25, 0.25, 0.0]
        assert bc["in_lower"].tolist() == [False, True, True, True, True, False]

    def test_average_coverage(self, table1):
        """Eq. 26 over the six blocks is 1/6; per action (Eq. 37) 0 for ac=4 and 1/5 for ac=5."""
        assert rs.average_coverage(table1, B) == pytest.approx(1 / 6)
        per = rs.average_coverage(table1, B, by_action=True)
        assert per.to_dict() == {4: 0.0, 5: pytest.approx(0.2)}

    def test_d_is_rough(self, table1):
        """D is rough: x8 is accepted but indiscernible from rejected rows."""
        assert rs.is_rough(table1, B, D(table1))
        assert set(rs.upper_approximation(table1, B, D(table1))) == set(table1.index) - {"x9"}


class TestApproximations:
    """Eq. 2-3, Def. 1 and the classical measures."""

    def test_mask_and_labels_agree(self, table1):
        """A set given as a boolean mask or as labels gives the same approximation."""
        mask = (table1["d"] == 1).to_numpy()
        assert rs.lower_approximation(table1, B, mask).equals(
            rs.lower_approximation(table1, B, D(table1)))

    def test_nullable_boolean_mask(self, table1):
        """A pandas 'boolean' Series works as a mask too."""
        mask = (table1["d"] == 1).astype("boolean")
        assert set(rs.lower_approximation(table1, B, mask)) == {"x1", "x3", "x5", "x7"}

    def test_mask_of_wrong_length(self, table1):
        """A mask must have one entry per row."""
        with pytest.raises(rs.RoughSetError, match="boolean mask of length 3 for a table of 10"):
            rs.upper_approximation(table1, B, np.array([True, False, True]))

    def test_exact_set_is_not_rough(self, table1):
        """A union of blocks is crisp: lower = upper."""
        x = ["x0", "x2", "x4", "x6", "x8", "x1"]
        assert not rs.is_rough(table1, B, x)
        assert rs.accuracy(table1, B, x) == 1.0

    def test_accuracy(self, table1):
        """Accuracy |B_*D| / |B^*D| = 4/9 on Table 1."""
        assert rs.accuracy(table1, B, D(table1)) == pytest.approx(4 / 9)

    def test_positive_region_and_dependency(self, table1):
        """POS_B(d) holds the singleton blocks; γ(B, d) = 5/10."""
        assert set(rs.positive_region(table1, B)) == {"x1", "x3", "x5", "x7", "x9"}
        assert rs.dependency(table1, B) == 0.5

    def test_coverage_with_action_only(self, table1):
        """B = ∅ is allowed for coverage: the blocks are then those of {a}."""
        assert rs.average_coverage(table1, []) == 1.0  # no action block lies inside D
        assert rs.block_coverages(table1, [])["size"].tolist() == [5, 5]

    def test_coarser_attributes(self, table1):
        """With B = {a} alone no block lies inside D."""
        assert len(rs.lower_approximation(table1, ["a"], D(table1))) == 0
        assert len(rs.partition(table1, ["a"])) == 2


class TestInclusionCoverage:
    """Eq. 5 and 6, with their empty-set cases."""

    def test_inclusion(self):
        """ν_SRI(X, Y) = |X ∩ Y| / |X|."""
        assert rs.inclusion({1, 2, 3, 4}, {3, 4, 5}) == 0.5

    def test_inclusion_of_empty_set(self):
        """ν_SRI(∅, Y) = 1."""
        assert rs.inclusion(set(), {1}) == 1.0

    def test_coverage(self):
        """ν_SRC(X, Y) = |X ∩ Y| / |Y|."""
        assert rs.coverage({3, 4, 5}, {1, 2, 3, 4}) == 0.5

    def test_coverage_by_empty_set(self):
        """ν_SRC(X, ∅) = 1."""
        assert rs.coverage({1}, set()) == 1.0

    def test_equal_sets(self):
        """ν_SRC(X, X) = 1."""
        assert rs.coverage({1, 2}, {1, 2}) == 1.0


class TestEq9EmptyLower:
    """Eq. 9, second case."""

    def test_nu_is_one_when_lower_is_empty(self, table1):
        """With B_*D = ∅ every block's coverage is 1."""
        t = table1.assign(d=0)
        assert rs.block_coverages(t, B)["nu"].tolist() == [1.0] * 6
        assert rs.average_coverage(t, B) == 1.0


class TestDiscretize:
    """§11.1: intervals one standard deviation wide from the minimum."""

    def test_interval_index(self):
        """x = [0, 1, 2, 3, 4]: std = √2, so floor(x / √2) = [0, 0, 1, 2, 2]."""
        t = pd.DataFrame({"x": [0.0, 1.0, 2.0, 3.0, 4.0]})
        assert rs.discretize(t)["x"].tolist() == [0, 0, 1, 2, 2]

    def test_counted_from_minimum(self):
        """Shifting a column does not change its intervals."""
        x = np.array([0.3, 1.7, 2.2, 5.0, 9.1])
        a = rs.std_intervals(x)
        assert a.tolist() == rs.std_intervals(x + 1000.0).tolist()
        assert a[np.argmin(x)] == 0

    def test_zero_deviation_is_one_interval(self):
        """A constant float column becomes one interval."""
        assert rs.discretize(pd.DataFrame({"x": [2.5, 2.5, 2.5]}))["x"].tolist() == [0, 0, 0]

    def test_integer_columns_unchanged(self):
        """Integer and label columns are left alone."""
        t = pd.DataFrame({"s": [10, 20, 30], "a": ["u", "v", "u"], "r": [0.0, 1.0, 2.0]})
        out = rs.discretize(t)
        assert out["s"].tolist() == [10, 20, 30]
        assert out["a"].tolist() == ["u", "v", "u"]
        assert out["r"].dtype == np.int64

    def test_nan_is_its_own_interval(self):
        """NaN becomes interval -1; the others use std 2 of [0, 4]."""
        assert rs.std_intervals(np.array([np.nan, 0.0, 4.0])).tolist() == [-1, 0, 2]

    def test_only_named_columns(self):
        """discretize(table, columns) touches only those columns."""
        t = pd.DataFrame({"p": [0.0, 1.0, 2.0], "r": [0.5, 0.5, 0.7]})
        out = rs.discretize(t, ["p"])
        assert out["r"].tolist() == [0.5, 0.5, 0.7]


class TestFastPath:
    """ethogram_coverage (numpy) agrees with the DataFrame functions."""

    def test_agrees_with_dataframe_api(self):
        """Same ν̄ per action and overall on a random ethogram-shaped table."""
        rng = np.random.default_rng(5)
        n = 500
        cols = {"s": rng.integers(4, size=n), "pc": rng.integers(3, size=n),
                "a": rng.integers(5, size=n), "p": rng.normal(size=n).round(1),
                "r": rng.random(n).round(1), "d": (rng.random(n) < 0.8).astype(np.int8)}
        fast = rs.ethogram_coverage(cols, B)
        table = rs.discretize(pd.DataFrame(cols), ["p", "r"])
        per = rs.average_coverage(table, B, by_action=True)
        assert fast.action_map() == pytest.approx(per.to_dict())
        assert fast.overall == pytest.approx(rs.average_coverage(table, B))

    def test_string_actions(self):
        """Action labels may be strings."""
        cols = {"s": np.array(["u", "u", "v"], dtype=object),
                "a": np.array(["L", "R", "L"], dtype=object),
                "d": np.array([1, 0, 1])}
        assert rs.ethogram_coverage(cols, ["s", "a"]).action_map() == {"L": 0.5, "R": 0.0}

    def test_integer_actions_with_gaps(self):
        """Only the actions present appear, and each block maps to its own action."""
        cols = {"s": np.array([0, 0, 1, 1]), "a": np.array([1, 7, 1, 40]),
                "d": np.array([1, 0, 1, 0])}
        res = rs.ethogram_coverage(cols, ["s", "a"])
        assert res.action_map() == {1: 0.5, 7: 0.0, 40: 0.0}
        assert res.actions[res.block_action[res.block]].tolist() == [1, 7, 1, 40]

    def test_missing_column(self):
        """A missing column is named in the error."""
        cols = {"s": np.zeros(2), "a": np.zeros(2), "d": np.zeros(2)}
        with pytest.raises(rs.RoughSetError, match="no column 'pc'"):
            rs.ethogram_coverage(cols, ["s", "pc"])


class TestErrors:
    """Bad input gives an EcosimError that names the problem."""

    def test_unknown_attribute(self, table1):
        """An attribute that is not a column."""
        with pytest.raises(rs.RoughSetError, match=r"attribute\(s\) \['zz'\] not in the table"):
            rs.partition(table1, ["s", "zz"])

    def test_empty_attribute_set(self, table1):
        """B must not be empty."""
        with pytest.raises(rs.RoughSetError, match="attribute set B is empty"):
            rs.partition(table1, [])

    def test_unknown_row_label(self, table1):
        """A row label outside the index."""
        with pytest.raises(rs.RoughSetError, match=r"\['x99'\] are not in the table's index"):
            rs.lower_approximation(table1, B, ["x1", "x99"])

    def test_missing_decision(self, table1):
        """The decision column must exist."""
        with pytest.raises(rs.RoughSetError, match="decision column 'dd'"):
            rs.average_coverage(table1, B, decision="dd")

    def test_is_ecosim_error(self, table1):
        """RoughSetError derives from the project's root error."""
        with pytest.raises(EcosimError):
            rs.lower_coverage(table1, B, "nope")

    def test_empty_table(self):
        """An empty table has no blocks and an empty lower approximation."""
        t = pd.DataFrame({"s": pd.Series([], dtype=int), "d": pd.Series([], dtype=int)})
        assert rs.partition(t, ["s"]) == []
        assert len(rs.lower_approximation(t, ["s"], [])) == 0
