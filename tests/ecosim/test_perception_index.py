"""The perception's indexes answer as the k-d tree they replace: the nearest tower within the
detect range (a table built once per world) and the nearest adversary / bot (points sorted by
cell, built per step), on random points and on points exactly at the range."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from ecosim.world.geometry import TowerCells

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
