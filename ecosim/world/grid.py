"""A uniform grid (cell list) over points, built once per tick in a few numpy passes.

The swarm registry links the bots within sensor range of each other, and lone bots head
for the nearest one they detect; both ask the same question of the same points, so one
grid, of cells at least the range wide, answers both.  A point within the range of
another is in the same cell or a neighbouring one, so only those candidates are
measured.  Points carry a level (ground 0, wire 1): cells of different levels are never
neighbours, as a large height gap between the levels would make them in a tree.

The answers are those of ``scipy.spatial.cKDTree`` over the same points (``(x, y,
level x gap)``), computed the same way (squared distances ``dx*dx + dy*dy`` compared
with the squared bound), so a world that used the tree before draws the same numbers:
:meth:`CellGrid.pairs` is ``query_pairs(r)`` (distance at most ``r``) and
:meth:`CellGrid.second_nearest` is column 1 of ``query(points, k=2,
distance_upper_bound=nextafter(r, inf))`` for points of the grid.

:class:`SortedCells` answers the same questions for a few places about many points (the
adversaries' hunt and attacks, and a swarm's nearest adversary): points sorted by cell,
three ``searchsorted`` per place.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "CellGrid", "SortedCells", "TreeIndex", "arange", "by_place", "filled", "neighbour_index",
    "ranges",
]

#: fewer points than this: a k-d tree (a few C calls) costs less than the grid's numpy
#: passes, and answers the same
GRID_MIN_POINTS = 500
_LEVEL_GAP = 1e7  # puts wire points "far" from ground points in a tree
#: trees rebuilt every tick: a sliding-midpoint tree without node compaction builds in
#: about half the time of the default and answers the same queries
TREE_OPTS = {"balanced_tree": False, "compact_nodes": False}

#: points from which SortedCells sorts packed keys (below, its two extra passes cost more)
_PACKED_SORT_MIN = 500
_NO_PAIRS = np.zeros((0, 2), np.int64)
_ROW = 1 << 32  # cell key = row x _ROW + column: a neighbour never wraps round onto a row
_WEST = np.array([[-_ROW - 1], [-1], [_ROW - 1]])  # the west cells of the rows below, at, above


def filled(n: int, value: float | bool, dtype: type = float) -> np.ndarray:
    """``np.full(n, value, dtype)`` at about half the cost on the per-tick paths (np.full is a
    Python wrapper around the same two steps)."""
    a: np.ndarray = np.empty(n, dtype)
    a.fill(value)
    return a


_COUNT = np.arange(1 << 12)  # 0, 1, 2, ..: arange(n) is a view of its start
_COUNT.flags.writeable = False


def arange(n: int) -> np.ndarray:
    """``np.arange(n)``, read-only: a view of one buffer of 0, 1, 2, .. (grown as needed),
    for the per-tick paths, where making and filling a fresh one costs several times more."""
    global _COUNT
    if n > len(_COUNT):
        _COUNT = np.arange(max(n, 2 * len(_COUNT)))
        _COUNT.flags.writeable = False
    return _COUNT[:n]


def ranges(starts: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(which range, value) for every value of the ranges ``[start, start + length)``."""
    which = arange(len(lengths)).repeat(lengths)
    # value k of the run is its range's start + (k - where the range begins in the run)
    shift = starts - (lengths.cumsum() - lengths)
    return which, shift.take(which) + arange(len(which))


def _by_cell(key: np.ndarray, top: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, sorted keys): the points by cell key (all below ``top``), ascending index
    within a cell.

    ``argsort(key, kind="stable")``, as one plain sort of the distinct values ``key << b |
    index`` (``b`` bits hold any index) when they fit in 63 bits (a stable argsort costs
    several times as much at 10,000 points)."""
    n = len(key)
    bits = max(n - 1, 1).bit_length()
    if top > 1 << (63 - bits):
        order = key.argsort(kind="stable")
        return order, key[order]
    packed = (key << bits) | arange(n)
    packed.sort()
    return packed & ((1 << bits) - 1), packed >> bits


def _searchsorted_merge(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``np.searchsorted(a, q)`` for ascending ``a`` and ``q``, as one stable merge of the two
    (a stable argsort finds the two runs and merges them: a fraction of the cost of a binary
    search per query).  Each query precedes the values equal to it, so before it are the
    queries before it and the values of ``a`` less than it."""
    order = np.concatenate((q, a)).argsort(kind="stable")
    return (order < len(q)).nonzero()[0] - arange(len(q))


def _rows_around(sk: np.ndarray, west: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(place, point in sorted order) for every point of sorted cell keys ``sk`` in the
    three rows of three cells that start at ``west`` (3, m: below, at, above each of m
    places), each row a run of ``sk``.  Laid out (3, m), so that numpy's inner loops run
    along the places; each row's points come by cell."""
    lo = sk.searchsorted(west)  # the methods: numpy's functions add a dispatch
    which, q = ranges(lo.ravel(), (sk.searchsorted(west + 3) - lo).ravel())
    return which % west.shape[1], q


def by_place(place: np.ndarray, idx: np.ndarray, n: int) -> list[np.ndarray]:
    """``idx`` (ascending by ``place``) as one array per place ``0 .. n-1``."""
    bounds = place.searchsorted(arange(n + 1)).tolist()
    return [idx[lo:hi] for lo, hi in zip(bounds[:-1], bounds[1:])]


class CellGrid:
    """Points ``(x, y)`` at ``level`` sorted into square cells of side ``side``.

    Args:
        x, y: positions.
        level: 0 or 1 per point; points of different levels are never near.
        side: the cell side, at least the largest distance asked about.
    """

    def __init__(self, x: np.ndarray, y: np.ndarray, level: np.ndarray, side: float) -> None:
        n = len(x)
        self.n = n
        self.x, self.y, self.level = x, y, level
        self.side = float(side)
        self.inv = 1.0 / (self.side * (1.0 + 1e-9))  # a hair wider: rounding never splits a pair
        if not n:
            self.order = self.sk = np.zeros(0, np.int64)
            self.nx, self.ny, self.x0, self.y0 = 3, 3, 0, 0
            self.xs = self.ys = np.zeros(0)
            return
        ix = np.floor(x * self.inv).astype(np.int64)
        iy = np.floor(y * self.inv).astype(np.int64)
        self.x0, self.y0 = int(ix.min()), int(iy.min())
        # one empty column and row on every side: a neighbour offset never wraps around
        ix -= self.x0 - 1
        iy -= self.y0 - 1
        nx, ny = int(ix.max()) + 2, int(iy.max()) + 2
        self.ny = ny
        key = (level.astype(np.int64) * ny + iy) * nx + ix
        self.nx = nx
        # the points by cell (ascending index within a cell), and the cell of each
        # levels 0 and 1: every key is below 2 x ny x nx
        self.order, self.sk = _by_cell(key, 2 * ny * nx)
        self.xs, self.ys = x.take(self.order), y.take(self.order)

    def pairs(self, r: float) -> np.ndarray:
        """Every pair ``(i, j)``, ``i < j``, of points at most ``r`` apart (k x 2)."""
        if self.n < 2:
            return _NO_PAIRS
        n, sk = self.n, self.sk
        # each point against half its neighbourhood (each pair of points once): the points
        # after it to the end of the east cell, and those of the three cells above; cells
        # are sorted by row, so both are runs of the sorted points
        at = arange(n)
        east_end = _searchsorted_merge(sk, sk + 2)
        above = _searchsorted_merge(sk, sk + (self.nx - 1))
        above_end = _searchsorted_merge(sk, sk + (self.nx + 2))
        east = east_end - at - 1
        which, q = ranges(np.concatenate((at + 1, above)),
                          np.concatenate((east, above_end - above)))
        # which: ascending, the east runs first; point k's second run is range n + k
        which[int(east.sum()):] -= n
        xs, ys = self.xs, self.ys
        dx = xs.take(which) - xs.take(q)
        dy = ys.take(which) - ys.take(q)
        near = (dx * dx + dy * dy <= r * r).nonzero()[0]
        i, j = self.order.take(which.take(near)), self.order.take(q.take(near))
        out = np.empty((2, len(near)), np.int64)
        np.minimum(i, j, out=out[0])
        np.maximum(i, j, out=out[1])
        return out.T

    def _around(self, cell_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, point in sorted order) for every point in the nine cells around each of
        ``cell_keys`` (:func:`_rows_around`): rows come in no order, but each row's points
        come by cell, as the callers' stable sorts by row expect."""
        return _rows_around(self.sk, cell_keys + np.array([[-self.nx - 1], [-1], [self.nx - 1]]))

    def _ground_keys(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The level-0 cell of each place (places beyond the grid: an edge cell, whose
        neighbours are then measured and found too far)."""
        ix = (np.floor(x * self.inv).astype(np.int64) - (self.x0 - 1)).clip(0, self.nx - 1)
        iy = (np.floor(y * self.inv).astype(np.int64) - (self.y0 - 1)).clip(0, self.ny - 1)
        return iy * self.nx + ix

    def nearest(
        self, x: np.ndarray, y: np.ndarray, bound: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """(distance, index) of the nearest level-0 grid point to each place ``(x, y)``
        closer than ``bound`` (at most the side; inf/n beyond it), and whether that is the
        tree's answer too (False when two points at different places tie)."""
        m = len(x)
        dist, idx = np.full(m, np.inf), np.full(m, self.n, np.int64)
        if not m or not self.n:
            return dist, idx, True
        row, q = self._around(self._ground_keys(x, y))
        dx = x.take(row) - self.xs.take(q)
        dy = y.take(row) - self.ys.take(q)
        d2 = dx * dx + dy * dy
        inside = (d2 < bound * bound).nonzero()[0]
        return self._kth(m, row.take(inside), q.take(inside), d2.take(inside), 0, dist, idx)

    def within(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(place, index) of every level-0 grid point at most ``r`` (per place, at most the
        side) from each place, ascending by place then index (``query_ball_point``)."""
        if not len(x) or not self.n:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        row, q = self._around(self._ground_keys(x, y))
        dx = x[row] - self.xs[q]
        dy = y[row] - self.ys[q]
        near = dx * dx + dy * dy <= r[row] * r[row]
        row, i = row[near], self.order[q[near]]
        by = np.lexsort((i, row))
        return row[by], i[by]

    def hits(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> list[np.ndarray]:
        """:meth:`within`, one array of indices per place."""
        return by_place(*self.within(x, y, r), len(x))

    def second_nearest(
        self, points: np.ndarray, bound: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """For grid points ``points``: (distance, index) of the second nearest grid point
        (the point itself being the nearest) closer than ``bound`` (inf/n beyond it), and
        whether that is the tree's answer too: False when two points at different places
        tie for second (which one a tree names depends on its layout)."""
        m = len(points)
        dist, idx = np.full(m, np.inf), np.full(m, self.n, np.int64)
        if not m or self.n < 2:
            return dist, idx, True
        at_sorted = np.empty(self.n, np.int64)
        at_sorted[self.order] = arange(self.n)
        row, q = self._around(self.sk[at_sorted[points]])
        dx = self.x[points[row]] - self.xs[q]
        dy = self.y[points[row]] - self.ys[q]
        d2 = dx * dx + dy * dy
        inside = d2 < bound * bound
        return self._kth(m, row[inside], q[inside], d2[inside], 1, dist, idx)

    def _kth(self, m: int, row: np.ndarray, q: np.ndarray, d2: np.ndarray, k: int,
             dist: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """The ``k``-th nearest (from 0) of each row's candidates into ``dist``/``idx``;
        False if another candidate elsewhere is exactly as near (a tie a tree breaks by its
        own layout)."""
        by = np.lexsort((d2, row))
        row, q, d2 = row.take(by), q.take(by), d2.take(by)
        n_in = np.bincount(row, minlength=m)
        has = n_in > k
        at = (n_in.cumsum() - n_in + k)[has]
        dist[has] = np.sqrt(d2[at])
        idx[has] = self.order[q[at]]
        kth = np.full(m, -1.0)
        kth[has] = d2[at]
        kx, ky = np.zeros(m), np.zeros(m)
        kx[has], ky[has] = self.xs[q[at]], self.ys[q[at]]
        tie = (d2 == kth[row]) & ((self.xs[q] != kx[row]) | (self.ys[q] != ky[row]))
        return dist, idx, not np.count_nonzero(tie)


class SortedCells:
    """Points sorted by square cell of side ``side`` (a hair more, so rounding never parts a
    pair), to ask about the points near a few places: every point within ``side`` of a place
    is in its cell or one of the eight around it.  A cell is the position over the side,
    truncated (the two cells either side of 0 are one, twice as wide: still true); three
    ``searchsorted`` find a place's rows of three cells.

    It answers the questions of :class:`CellGrid` asked of the places
    (the same numbers as the k-d tree) with fewer passes for a few places.

    Args:
        x, y: the points.
        side: the cell side, at least the largest distance asked about.
    """

    def __init__(self, x: np.ndarray, y: np.ndarray, side: float) -> None:
        self.n = len(x)
        self.inv = 1.0 / (side * (1.0 + 1e-9))
        key = self._key(x, y)
        # any order within a cell will do (every answer is by distance, or sorted): many
        # points on the plane (keys from 0) by one plain sort of packed keys, a few by argsort
        if self.n >= _PACKED_SORT_MIN and key.min() >= 0:
            self.order, self.keys = _by_cell(key, int(key.max()) + 1)
        else:
            self.order = key.argsort()
            self.keys = key.take(self.order)
        self.xs, self.ys = x.take(self.order), y.take(self.order)

    def _key(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (y * self.inv).astype(np.int64) * _ROW + (x * self.inv).astype(np.int64)

    def _around(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(place, point in sorted order, squared distance) for every point in the nine
        cells around each place, by row (below, at, above) then place.  Laid out (3, m), so
        that numpy's inner loops run along the m places."""
        place, q = _rows_around(self.keys, _WEST + self._key(x, y))
        dx, dy = x.take(place) - self.xs.take(q), y.take(place) - self.ys.take(q)
        return place, q, dx * dx + dy * dy

    def nearest(
        self, x: np.ndarray, y: np.ndarray, bound: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """(distance, index) of the nearest point closer than ``bound`` to each place (inf/n
        beyond it) and whether that is the tree's answer (False when two points are exactly
        as near: a tree breaks the tie by its layout)."""
        place, q, d2 = self._around(x, y)
        low = filled(len(x), np.inf)  # each place's least squared distance closer than bound
        np.minimum.at(low, place, d2)
        low[low >= bound * bound] = np.inf
        best = (d2 == low.take(place)).nonzero()[0]
        idx = filled(len(x), self.n, np.int64)
        idx[place.take(best)] = self.order.take(q.take(best))
        return np.sqrt(low), idx, len(best) == np.count_nonzero(low < np.inf)

    def within(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(place, index) of every point at most ``r`` (per place, at most the side) from
        each place, ascending by place then index (``query_ball_point``)."""
        place, q, d2 = self._around(x, y)
        near = (d2 <= r[place] * r[place]).nonzero()[0]
        place, i = place[near], self.order[q[near]]
        by = np.lexsort((i, place))
        return place[by], i[by]

    def hits(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> list[np.ndarray]:
        """:meth:`within`, one array of indices per place."""
        return by_place(*self.within(x, y, r), len(x))


class TreeIndex:
    """The same questions as :class:`CellGrid`, answered by a k-d tree over ``(x, y)``, or
    ``(x, y, level x gap)`` when ``level`` is given (for a few points)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, level: np.ndarray | None) -> None:
        self.n = len(x)
        self.x, self.y, self.level = x, y, level
        pts = (np.column_stack([x, y]) if level is None
               else np.column_stack([x, y, level * _LEVEL_GAP]))
        self.tree = cKDTree(pts, **TREE_OPTS)

    def pairs(self, r: float) -> np.ndarray:
        """As :meth:`CellGrid.pairs`."""
        return self.tree.query_pairs(r, output_type="ndarray")

    def second_nearest(
        self, points: np.ndarray, bound: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """As :meth:`CellGrid.second_nearest` (always the tree's answer)."""
        d, j = self.tree.query(self.tree.data[points], k=2, distance_upper_bound=bound)
        return d[:, 1], j[:, 1], True

    def nearest(
        self, x: np.ndarray, y: np.ndarray, bound: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """As :meth:`CellGrid.nearest` (the tree's points are on the ground)."""
        d, j = self.tree.query(np.column_stack([x, y]), distance_upper_bound=bound)
        return d, j, True

    def within(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`CellGrid.within`."""
        hits = self.tree.query_ball_point(np.column_stack([x, y]), r)
        sizes = np.fromiter(map(len, hits), np.int64, len(hits))
        if not sizes.sum():
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.repeat(np.arange(len(hits)), sizes), np.concatenate(hits).astype(np.int64)

    def hits(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> list:
        """As :meth:`CellGrid.hits` (lists, ascending)."""
        return self.tree.query_ball_point(np.column_stack([x, y]), r)


def neighbour_index(
    x: np.ndarray, y: np.ndarray, level: np.ndarray | None, side: float
) -> CellGrid | TreeIndex:
    """A :class:`CellGrid` of cells ``side`` wide over the points, or for fewer than
    :data:`GRID_MIN_POINTS` a :class:`TreeIndex` (the same answers); ``level`` None: all
    on the ground."""
    if len(x) < GRID_MIN_POINTS:
        return TreeIndex(x, y, level)
    return CellGrid(x, y, np.zeros(len(x), np.int8) if level is None else level, side)
