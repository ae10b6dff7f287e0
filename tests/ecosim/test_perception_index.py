"""The perception's indexes answer as the k-d tree they replace: the nearest tower within the
detect range (a table built once per world), the nearest adversary / bot (points sorted by
cell, built per step) and the nearest of a few points (due towers, EMF faults), on random
points and on points exactly at the range."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from ecosim.world.grid import SortedCells
from ecosim.world.geometry import ALL_PAIRS, TowerCells, nearest_of

# unit vectors with exact components: points this far along them are exactly at the range
_DIRS = np.array([(1, 0), (0, 1), (-1, 0), (0, -1), (0.6, 0.8), (-0.8, 0.6), (0.6, -0.8),
                  (-0.6, -0.8)])


def _at_range(rng: np.random.Generator, x: np.ndarray, y: np.ndarray, r: float, m: int):
    """``m`` points exactly ``r`` from random ones of ``(x, y)``, and as many one ulp beyond."""
    k, a = rng.integers(0, len(x), m), rng.integers(0, len(_DIRS), m)
    px, py = x[k] + r * _DIRS[a, 0], y[k] + r * _DIRS[a, 1]
    return np.concatenate((px, np.nextafter(px, px + _DIRS[a, 0]))), np.concatenate((py, py))


@pytest.mark.parametrize("seed", range(4))
def test_tower_cells_are_the_trees(seed: int) -> None:
    """Random towers on a metre grid (so some stand at one place, or exactly 2r apart), a range
    that is not a round number, queries everywhere, exactly at the range, and far outside."""
    rng = np.random.default_rng(seed)
    n, r = 80, [25.0, 7.3, 40.0, 5.0][seed]
    tx, ty = np.round(rng.uniform(0, 400, n)), np.round(rng.uniform(0, 400, n))
    tx[:4], ty[:4] = 100.0, [100.0, 100.0, 100.0 + 2 * r, 100.0 + 4 * r]
    tree = cKDTree(np.column_stack([tx, ty]))
    k = rng.integers(0, n, 1500)  # half of them near a tower
    qx = np.concatenate((rng.uniform(-60, 460, 1500), tx[k] + rng.uniform(-2 * r, 2 * r, 1500)))
    qy = np.concatenate((rng.uniform(-60, 460, 1500), ty[k] + rng.uniform(-2 * r, 2 * r, 1500)))
    ex, ey = _at_range(rng, tx, ty, r, 500)
    qx, qy = np.concatenate((qx, ex, [-1e6, 1e6, 100.0])), np.concatenate((qy, ey, [0, 1e6, 100]))
    d, j = tree.query(np.column_stack([qx, qy]), distance_upper_bound=np.nextafter(r, np.inf))
    got_d, got_j = TowerCells(tx, ty, r, tree).nearest(qx, qy)
    np.testing.assert_array_equal(got_d, d)
    np.testing.assert_array_equal(got_j, j)
    assert 0.05 < np.isfinite(d[:3000]).mean() < 0.9
    if r % 5 == 0:  # then r along _DIRS is whole metres: exactly r away
        assert np.isfinite(d[3000:3500]).all()


@pytest.mark.parametrize("seed", range(3))
def test_sorted_cells_are_the_trees(seed: int) -> None:
    """Nearest closer than a strict bound and all within a radius (ascending), as the tree;
    places exactly at the range and an ulp beyond, off the plane and far outside."""
    rng = np.random.default_rng(seed)
    n, side = [150, 900, 40][seed], 30.0
    x, y = np.round(rng.uniform(0, 600, n) * 2) / 2, np.round(rng.uniform(0, 600, n) * 2) / 2
    k = rng.integers(0, n, 800)
    qx = np.concatenate((rng.uniform(-40, 640, 800), x[k] + rng.uniform(-40, 40, 800)))
    qy = np.concatenate((rng.uniform(-40, 640, 800), y[k] + rng.uniform(-40, 40, 800)))
    ex, ey = _at_range(rng, x, y, side, 300)
    qx, qy = np.concatenate((qx, ex, [-1e5, 3e5])), np.concatenate((qy, ey, [5.0, -2e5]))
    tree, bound = cKDTree(np.column_stack([x, y])), np.nextafter(side, np.inf)
    d, j = tree.query(np.column_stack([qx, qy]), distance_upper_bound=bound)
    cells = SortedCells(x, y, side)
    got_d, got_j, exact = cells.nearest(qx, qy, bound)
    found = np.isfinite(d)
    assert 0.05 < found[:1600].mean() < 0.99 and found[1600:1900].all()
    np.testing.assert_array_equal(got_d, d)
    if exact:
        np.testing.assert_array_equal(got_j, j)
    else:  # a tie (points on a half-metre grid): only the distance is the tree's
        np.testing.assert_array_equal(got_j[~found], n)
    r = rng.uniform(1.0, side, len(qx))
    r[1600:1900] = side  # exactly as far as a point: included
    want = tree.query_ball_point(np.column_stack([qx, qy]), r)
    place, idx = cells.within(qx, qy, r)
    assert place.tolist() == [p for p, hits in enumerate(want) for _ in hits]
    assert idx.tolist() == [i for hits in want for i in hits]
    assert [h.tolist() for h in cells.hits(qx, qy, r)] == [list(w) for w in want]


def test_sorted_cells_flag_a_tie() -> None:
    """Two points exactly as near (at different places, or at one place): not exact, so the
    caller asks the tree; one point nearest: exact."""
    x, y = np.array([10.0, -10.0, 100.0, 100.0]), np.array([0.0, 0.0, 50.0, 50.0])
    cells = SortedCells(x, y, 30.0)
    assert not cells.nearest(np.array([0.0]), np.array([5.0]), 20.0)[2]
    assert not cells.nearest(np.array([100.0]), np.array([60.0]), 20.0)[2]
    d, j, exact = cells.nearest(np.array([8.0, 0.0]), np.array([0.0, -500.0]), 20.0)
    assert exact and d.tolist() == [2.0, np.inf] and j.tolist() == [0, 4]


@pytest.mark.parametrize("n", [1, 2, 40, 300])
@pytest.mark.parametrize("bounded", [False, True])
def test_nearest_of_is_the_trees(n: int, bounded: bool) -> None:
    """A few points on a metre grid (two places often tie), places everywhere and exactly
    at the bound; all pairs when few, the trees when many (``n`` = 300: over ALL_PAIRS)."""
    rng = np.random.default_rng(n)
    px, py = np.round(rng.uniform(0, 200, n)), np.round(rng.uniform(0, 200, n))
    m = 200
    x, y = np.round(rng.uniform(-20, 220, m)), np.round(rng.uniform(-20, 220, m))
    r = 25.0
    ex, ey = _at_range(rng, px, py, r, 20)
    x, y = np.concatenate((x, ex)), np.concatenate((y, ey))
    assert (len(x) * n > ALL_PAIRS) == (n == 300)
    bound = np.nextafter(r, np.inf) if bounded else np.inf
    d, j = cKDTree(np.column_stack([px, py])).query(np.column_stack([x, y]),
                                                      distance_upper_bound=bound)
    got_d, got_j = nearest_of(px, py, x, y, bound)
    np.testing.assert_array_equal(got_d, d)
    np.testing.assert_array_equal(got_j, j)
    if bounded:
        assert 0 < np.isfinite(d).sum() < len(d)


@pytest.mark.parametrize("within", [None, 25.0, 7.3])
def test_nearest_tower_of_a_world_without_towers_is_none(within: float | None) -> None:
    """`world.lines: []` is allowed (a control): every point has no tower near, at any
    range, as a k-d tree over no points would say (it failed on the missing tree)."""
    from ecosim.scenario.schema import World
    from ecosim.world.geometry import Geometry

    g = Geometry(World(lines=[]))
    assert g.n_towers == 0
    x, y = np.array([0.0, 500.0, 1000.0]), np.array([0.0, 250.0, 1000.0])
    d, i = g.nearest_tower(x, y, within)
    assert np.isinf(d).all() and d.shape == (3,)
    assert (i == g.n_towers).all()
