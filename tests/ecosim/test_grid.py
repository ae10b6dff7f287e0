"""The cell grid answers what the k-d tree answered, pair for pair (ecosim.world.grid)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from ecosim.world.grid import GRID_MIN_POINTS, CellGrid, TreeIndex, neighbour_index

R = 30.0
GAP = 1e7  # the height gap the tree used to keep ground and wire bots apart


def _tree(x, y, level):
    return cKDTree(np.column_stack([x, y, level * GAP]), balanced_tree=False,
                   compact_nodes=False)


def _clustered(seed: int, n: int, side: float):
    """Swarm-like clumps of 1-9 points, some points doubled, a third on the wires."""
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 10, n)
    sizes = sizes[: np.searchsorted(np.cumsum(sizes), n) + 1]
    cx, cy = rng.uniform(0, side, len(sizes)), rng.uniform(0, side, len(sizes))
    x = np.repeat(cx, sizes)[:n] + rng.normal(0, 10, n)
    y = np.repeat(cy, sizes)[:n] + rng.normal(0, 10, n)
    dup = rng.choice(n, n // 20)
    x[dup], y[dup] = x[(dup + 1) % n], y[(dup + 1) % n]
    return x, y, (rng.random(n) < 0.3).astype(np.int8)


@pytest.mark.parametrize(("seed", "n", "side"), [(0, 2, 10.0), (1, 50, 100.0),
                                                 (2, 2000, 1000.0), (3, 5000, 20000.0)])
def test_pairs_are_the_trees(seed: int, n: int, side: float) -> None:
    """Every pair within R, each once as (i < j), the same set as query_pairs."""
    x, y, level = _clustered(seed, n, side)
    want = _tree(x, y, level).query_pairs(R, output_type="ndarray")
    got = CellGrid(x, y, level, R).pairs(R)
    assert len(got) == len(want) > 0
    assert (got[:, 0] < got[:, 1]).all()
    assert set(map(tuple, got.tolist())) == set(map(tuple, want.tolist()))


def test_pairs_at_exactly_the_range_count() -> None:
    """Points exactly R apart are linked (at most R, as the tree has it): a 20 x 20
    lattice of spacing R has 2 x 20 x 19 such pairs and no diagonal ones."""
    x, y = np.meshgrid(np.arange(20) * R, np.arange(20) * R)
    x, y = x.ravel() + 1234.5, y.ravel()
    level = np.zeros(len(x), np.int8)
    got = CellGrid(x, y, level, R).pairs(R)
    assert len(got) == 2 * 20 * 19
    assert len(CellGrid(x, y, np.ones(len(x), np.int8), R).pairs(R)) == 2 * 20 * 19


def test_levels_never_pair() -> None:
    """A ground point and a wire point at the same place are not neighbours."""
    x, y = np.array([5.0, 5.0, 6.0]), np.array([5.0, 5.0, 5.0])
    got = CellGrid(x, y, np.array([0, 1, 0], np.int8), R).pairs(R)
    assert got.tolist() == [[0, 2]]


@pytest.mark.parametrize("seed", [4, 5])
def test_second_nearest_is_the_trees(seed: int) -> None:
    """Distance and place of each point's nearest other point within R, as the tree's
    second neighbour (k=2); a tie between different places is flagged, never guessed."""
    x, y, level = _clustered(seed, 3000, 3000.0)
    rng = np.random.default_rng(seed)
    q = rng.choice(len(x), 400, replace=False)
    bound = np.nextafter(R, np.inf)
    tree = _tree(x, y, level)
    d, j = tree.query(tree.data[q], k=2, distance_upper_bound=bound)
    got_d, got_j, exact = CellGrid(x, y, level, R).second_nearest(q, bound)
    assert exact
    np.testing.assert_array_equal(got_d, d[:, 1])
    found = np.isfinite(got_d)
    assert found.sum() > 100 and (~found).sum() > 10
    # a doubled point may be named by either copy: the same place either way
    np.testing.assert_array_equal(x[got_j[found]], x[j[found, 1]])
    np.testing.assert_array_equal(y[got_j[found]], y[j[found, 1]])


def test_second_nearest_flags_a_tie() -> None:
    """Two others exactly as near, at different places: not exact (the caller asks a tree)."""
    x, y = np.array([0.0, 10.0, -10.0, 100.0]), np.zeros(4)
    level = np.zeros(4, np.int8)
    d, _, exact = CellGrid(x, y, level, R).second_nearest(np.array([0, 3]), R)
    assert not exact
    assert d.tolist() == [10.0, np.inf]
    d, j, exact = CellGrid(x[:2], y[:2], level[:2], R).second_nearest(np.array([0, 1]), R)
    assert exact and d.tolist() == [10.0, 10.0] and j.tolist() == [1, 0]


def test_nearest_and_within_are_the_trees() -> None:
    """From places off the grid's points (adversaries): the nearest point closer than the
    bound, and every point within a radius per place in ascending order, as the tree's
    query and query_ball_point (at most r) give them; places far outside find nothing."""
    x, y, _ = _clustered(6, 3000, 3000.0)
    level = np.zeros(len(x), np.int8)
    rng = np.random.default_rng(6)
    qx, qy = rng.uniform(-200, 3200, 500), rng.uniform(-200, 3200, 500)
    qx[:3], qy[:3] = [-1e4, 5e4, x[7]], [0.0, 5e4, y[7] + 20.0]
    side, bound = 90.0, np.nextafter(90.0, np.inf)
    tree = cKDTree(np.column_stack([x, y]))
    d, j = tree.query(np.column_stack([qx, qy]), distance_upper_bound=bound)
    grid = CellGrid(x, y, level, side)
    got_d, got_j, exact = grid.nearest(qx, qy, bound)
    assert exact
    np.testing.assert_array_equal(got_d, d)
    found = np.isfinite(d)
    assert 50 < found.sum() < 500 and not found[:2].any() and found[2]
    np.testing.assert_array_equal(x[got_j[found]], x[j[found]])
    r = rng.uniform(5.0, 60.0, 500)
    r[2] = 20.0  # exactly as far as point 7: included
    want = tree.query_ball_point(np.column_stack([qx, qy]), r)
    place, idx = grid.within(qx, qy, r)
    assert place.tolist() == [k for k, hits in enumerate(want) for _ in hits]
    assert idx.tolist() == [i for hits in want for i in hits]
    assert 7 in idx[place == 2]


def test_few_points_take_the_tree_with_the_same_answers() -> None:
    """Below GRID_MIN_POINTS the index is a tree; its answers are the grid's."""
    x, y, level = _clustered(7, GRID_MIN_POINTS - 1, 400.0)
    small = neighbour_index(x, y, level, R)
    assert isinstance(small, TreeIndex)
    grid = CellGrid(x, y, level, R)
    assert set(map(tuple, small.pairs(R).tolist())) == set(map(tuple, grid.pairs(R).tolist()))
    q = np.arange(0, len(x), 7)
    np.testing.assert_array_equal(small.second_nearest(q, R)[0], grid.second_nearest(q, R)[0])
    ground = neighbour_index(x, y, None, 90.0)
    flat = CellGrid(x, y, np.zeros(len(x), np.int8), 90.0)
    qx, qy = x[q] + 3.0, y[q] - 4.0
    np.testing.assert_array_equal(ground.nearest(qx, qy, 90.0)[0], flat.nearest(qx, qy, 90.0)[0])
    r = np.full(len(q), 25.0)
    for got, want in zip(ground.within(qx, qy, r), flat.within(qx, qy, r)):
        np.testing.assert_array_equal(got, want)
    assert isinstance(neighbour_index(x[:1], y[:1], None, R).pairs(R), np.ndarray)


def test_points_by_cell_are_a_stable_argsort():
    """The cell order is ``argsort(key, kind="stable")``: packed into one plain sort, and
    for keys too large to pack."""
    from ecosim.world.grid import _by_cell

    rng = np.random.default_rng(4)
    for key in (rng.integers(0, 50, 3000), rng.integers(2**60, 2**62, 40).repeat(3)):
        order, sk = _by_cell(key, int(key.max()) + 1)
        want = np.argsort(key, kind="stable")
        assert order.tolist() == want.tolist() and sk.tolist() == key[want].tolist()


def test_arange_is_numpys_read_only_and_grows():
    """``arange(n)`` equals ``np.arange(n)`` for any n (past the buffer too) and cannot be
    written, so no caller changes what the next one gets."""
    from ecosim.world.grid import arange

    for n in (0, 1, 900, 5000, 20_000, 3):
        a = arange(n)
        assert a.dtype == np.arange(n).dtype and a.tolist() == list(range(n))
    with pytest.raises(ValueError, match="read-only"):
        arange(5)[0] = 1
