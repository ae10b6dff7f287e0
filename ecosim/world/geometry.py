"""The plane, the power lines and the towers (§7, Fig. 5).

Positions are metres on a plane, ``x`` east and ``y`` north, ``z`` up.  A power line is
a sequence of towers; a sky wire joins the apexes of consecutive towers.  A bot on a
wire is held as ``(line, arc)``: its line and the distance along that line's wires from
the first tower, so crawling past a tower onto the next wire is just ``arc += v dt``.

Towers need inspection and remember when they were last inspected
(``world.inspection_interval``): whether a tower needs inspection is computed from that
time, and a process wakes exactly when the next tower falls due (no polling) to keep
count of the time towers wait for an inspection.
"""

from __future__ import annotations

import math

import numpy as np
import simpy
from scipy.spatial import cKDTree

from ecosim.scenario.schema import World

__all__ = ["Geometry", "TowerCells", "Towers", "nearest_of"]

_DUE_EPS = 1e-9  # s: towers fall due within this of last + interval (float rounding)
_SEVERAL = -1  # TowerCells: a cell within reach of more than one tower
ALL_PAIRS = 20_000  # places x points up to which comparing all pairs beats a k-d tree


def nearest_of(
    px: np.ndarray, py: np.ndarray, x: np.ndarray, y: np.ndarray, bound: float = math.inf
) -> tuple[np.ndarray, np.ndarray]:
    """(distance, index) of the nearest of a few points ``(px, py)`` to each place ``(x, y)``
    closer than ``bound`` (inf and ``len(px)`` beyond it): the answer of
    ``cKDTree(points).query(places, distance_upper_bound=bound)``.

    The distance is unique, the index too unless two points are as near.  Few pairs are
    compared all at once (cheaper than building a tree), with the tree's sum of squares
    and its strict test on them; many go to a tree that is quicker to build, asked for two
    neighbours to see ties.  A tie within the bound leaves the choice to the default tree.
    """
    n, m = len(px), len(x)
    if n == 1:  # one point (one EMF fault, the usual case): no pairs, no ties
        dx, dy = px - x, py - y
        d2 = dx * dx + dy * dy
        if bound == math.inf:
            return np.sqrt(d2), np.zeros(m, np.intp)
        far = d2 >= bound * bound
        return np.where(far, np.inf, np.sqrt(d2)), far.astype(np.intp)  # index 1: none
    if m * n <= ALL_PAIRS:
        dx = px - x[:, None]
        dy = py - y[:, None]
        dx *= dx
        dy *= dy
        d2 = np.add(dx, dy, out=dx)
        j = d2.argmin(axis=1)
        best = d2.min(axis=1)
        if np.count_nonzero(d2 == best[:, None]) == m:  # one nearest in every row
            if bound == math.inf:
                return np.sqrt(best), j
            inside = best < bound * bound
            return np.where(inside, np.sqrt(best), np.inf), np.where(inside, j, n)
    else:
        tree = cKDTree(np.column_stack([px, py]), balanced_tree=False, compact_nodes=False)
        d, j = tree.query(np.column_stack([x, y]), k=2, distance_upper_bound=bound)
        if not (np.isfinite(d[:, 0]) & (d[:, 0] == d[:, 1])).any():
            return d[:, 0], j[:, 0]
    return cKDTree(np.column_stack([px, py])).query(np.column_stack([x, y]),
                                                    distance_upper_bound=bound)


class TowerCells:
    """The towers within ``r`` of every square cell of side ``r``, built once (towers do not
    move), for the nearest tower within ``r`` of many points in a few numpy passes.

    A cell within reach of one tower answers directly: the point's distance to it,
    ``sqrt(dx*dx + dy*dy)`` compared with the squared strict bound, as the k-d tree
    computes it.  A cell within reach of several (towers closer than about ``3 r``) asks
    ``tree``, so ties between towers are broken as the tree breaks them.

    Args:
        tx, ty: tower feet.
        r: the range.
        tree: the k-d tree over ``(tx, ty)``.
    """

    def __init__(self, tx: np.ndarray, ty: np.ndarray, r: float, tree: cKDTree) -> None:
        self.r, self.tree, self.n = float(r), tree, len(tx)
        self.inv = 1.0 / self.r
        # cells reach two beyond every tower: a point off them is out of every tower's
        # reach, and whatever cell its key names, its distance to the cell's tower says so
        # (as for a point in a cell within r of no tower)
        self.x0, self.y0 = float(tx.min()) - 2 * self.r, float(ty.min()) - 2 * self.r
        self.nx = int((float(tx.max()) + 2 * self.r - self.x0) * self.inv) + 1
        self.ny = int((float(ty.max()) + 2 * self.r - self.y0) * self.inv) + 1
        ix, iy = self._cell(tx, ty)
        ox, oy = (o.ravel() for o in np.meshgrid(np.arange(-2, 3), np.arange(-2, 3)))
        cx, cy = (ix[:, None] + ox).ravel(), (iy[:, None] + oy).ravel()  # 5 x 5 cells around each
        tower = np.repeat(np.arange(len(tx)), len(ox))
        # distance from the tower to the cell's square, with a margin for the rounding of
        # a point's cell: a tower within r of a point is in the cell's list
        gx = np.maximum(np.abs(self.x0 + (cx + 0.5) * self.r - tx[tower]) - 0.5 * self.r, 0.0)
        gy = np.maximum(np.abs(self.y0 + (cy + 0.5) * self.r - ty[tower]) - 0.5 * self.r, 0.0)
        near = gx * gx + gy * gy <= (self.r * (1 + 1e-6)) ** 2
        key, tower = cy[near] * self.nx + cx[near], tower[near]
        keys, first, count = np.unique(key, return_index=True, return_counts=True)
        # a sentinel cell past every key (searchsorted lands there for a cell with none),
        # whose tower is n, the tree's "none"
        self.keys = np.append(keys, np.iinfo(np.int64).max)
        self.tower = np.append(np.where(count == 1, tower[first], _SEVERAL), self.n)
        self.several = bool((count > 1).any())  # else no point ever asks the tree
        # the feet, and one far away read for "none" (n) and "several" (-1)
        self.fx, self.fy = np.append(tx, np.inf), np.append(ty, np.inf)
        self.bound = np.nextafter(self.r, np.inf)  # the tree's strict bound

    def _cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return ((x - self.x0) * self.inv).astype(np.int64), ((y - self.y0) * self.inv).astype(
            np.int64)

    def nearest(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance, index) of the nearest tower within ``r`` of each point (inf, n: none),
        as ``tree.query(points, distance_upper_bound=nextafter(r, inf))``."""
        ix, iy = self._cell(x, y)
        key = iy * self.nx + ix
        # a point's cell, or when no tower is within r of its cell the next one listed,
        # whose tower (if any) is then out of the point's reach, as its distance says;
        # the method, as numpy's function adds a dispatch
        j = self.tower[self.keys.searchsorted(key)]
        dx, dy = self.fx[j] - x, self.fy[j] - y
        d2 = dx * dx + dy * dy
        inside = d2 < self.bound * self.bound  # the tree's test, on squared distances
        d, i = np.where(inside, np.sqrt(d2), np.inf), np.where(inside, j, self.n)
        if self.several and len(several := (j == _SEVERAL).nonzero()[0]):
            d[several], i[several] = self.tree.query(
                np.column_stack([x[several], y[several]]), distance_upper_bound=self.bound
            )
        return d, i


class Geometry:
    """Towers and wires as flat arrays, with vectorised wire positions.

    Attributes:
        tx, ty, th: tower foot coordinates and apex heights (one entry per tower).
        tline: line index of each tower; tarc: arc position of the tower on its line.
        line_start, line_count, line_len: first tower, tower count and wire length per line.
    """

    def __init__(self, world: World) -> None:
        self.width = float(world.width)
        self.height = float(world.height)
        xs: list[float] = []
        ys: list[float] = []
        hs: list[float] = []
        arcs: list[float] = []
        lens: list[float] = []
        ls: list[int] = []
        starts: list[int] = []
        counts: list[int] = []
        for li, line in enumerate(world.lines):
            starts.append(len(xs))
            counts.append(len(line.towers))
            arc = 0.0
            prev = None
            for t in line.towers:
                if prev is not None:
                    arc += float(
                        np.sqrt(
                            (t.x - prev.x) ** 2
                            + (t.y - prev.y) ** 2
                            + (t.height - prev.height) ** 2
                        )
                    )
                xs.append(t.x)
                ys.append(t.y)
                hs.append(t.height)
                ls.append(li)
                arcs.append(arc)
                prev = t
            lens.append(arc)
        self.tx = np.asarray(xs, float)
        self.ty = np.asarray(ys, float)
        self.th = np.asarray(hs, float)
        self.tline = np.asarray(ls, np.int64)
        self.tarc = np.asarray(arcs, float)
        self.line_start = np.asarray(starts, np.int64)
        self.line_count = np.asarray(counts, np.int64)
        self.line_len = np.asarray(lens, float)
        self.n_towers = len(xs)
        self.n_lines = len(starts)
        # Global arc coordinate: lines laid end to end, so one searchsorted finds the wire.
        self._offset = np.concatenate(([0.0], np.cumsum(self.line_len + 1.0)))[:-1]
        self._garc = self.tarc + self._offset[self.tline]
        # per wire (tower k to k + 1; lines have at least two towers): its last on each line,
        # and its spans in arc and in x, y, z (the towers do not move)
        self._last_wire = self.line_start + self.line_count - 2
        self._span = np.diff(self._garc)
        self._dx, self._dy, self._dz = np.diff(self.tx), np.diff(self.ty), np.diff(self.th)
        # the total wire length, and where each line begins along all of them
        self._total_len = self.line_len.sum()
        self._line_begin = np.concatenate(([0.0], np.cumsum(self.line_len)))
        self.tree = cKDTree(np.column_stack([self.tx, self.ty])) if self.n_towers else None
        # the swarms ask for the nearest tower within the detect range every decision step
        self.cells = (TowerCells(self.tx, self.ty, world.tower_detect_range, self.tree)
                      if self.n_towers else None)

    def wire_xyz(
        self, line: np.ndarray, arc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Coordinates of points ``arc`` metres along ``line`` (arrays of equal length)."""
        line = np.asarray(line, np.int64)
        arc = np.asarray(arc, float).clip(0.0, self.line_len[line])  # methods: no dispatch
        g = arc + self._offset[line]
        seg = (self._garc.searchsorted(g, side="right") - 1).clip(
            self.line_start[line], self._last_wire[line])
        span = self._span[seg]
        f = np.where(span > 0, (g - self._garc[seg]) / np.where(span > 0, span, 1.0), 0.0)
        x = self.tx[seg] + f * self._dx[seg]
        y = self.ty[seg] + f * self._dy[seg]
        z = self.th[seg] + f * self._dz[seg]
        return x, y, z

    def nearest_tower(
        self, x: np.ndarray, y: np.ndarray, within: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(distance on the plane, index) of the nearest tower foot to each point.

        With ``within``, only towers at most that far count (the search stops there, much
        sooner): points with none get distance inf and index ``n_towers``.  Within the
        detect range, :attr:`cells` answers, the same.
        """
        if self.cells is not None and within == self.cells.r:
            return self.cells.nearest(np.asarray(x, float), np.asarray(y, float))
        bound = np.inf if within is None else np.nextafter(within, np.inf)  # strict bound
        if self.tree is None:  # no towers: none near (index n_towers, 0)
            return np.full(len(x), np.inf), np.zeros(len(x), np.int64)
        d, i = self.tree.query(np.column_stack([x, y]), distance_upper_bound=bound)
        return d, i

    def nearest_due_on_line(self, line: np.ndarray, arc: np.ndarray, due: np.ndarray) -> np.ndarray:
        """Signed arc distance from each point to the nearest due tower on its line (inf: none).

        One ``searchsorted`` in the global arc coordinate (lines laid end to end), so the
        cost does not grow with towers x points.
        """
        tj = np.flatnonzero(due)
        out = np.full(len(arc), np.inf)
        if not len(tj) or not len(arc):
            return out
        ga = self._garc[tj]  # increasing: towers are stored line by line, in order
        g = np.asarray(arc, float) + self._offset[line]
        k = np.searchsorted(ga, g)
        for cand in (np.clip(k - 1, 0, len(tj) - 1), np.clip(k, 0, len(tj) - 1)):
            same = self.tline[tj[cand]] == line
            diff = np.where(same, ga[cand] - g, np.inf)
            better = np.abs(diff) < np.abs(out)
            out = np.where(better, diff, out)
        return out

    def random_wire_points(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points uniform over the total wire length: (line, arc)."""
        u = rng.uniform(0.0, self._total_len, n)
        cum = self._line_begin
        line = (cum.searchsorted(u, side="right") - 1).clip(0, self.n_lines - 1)
        return line, u - cum[line]

    def clip_xy(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep points on the plane [0, width] x [0, height]."""
        return x.clip(0.0, self.width), y.clip(0.0, self.height)  # the method: no dispatch


class Towers:
    """Inspection memory of every tower, and a process that notices when towers fall due.

    Args:
        geometry: the towers.
        interval: a tower needs inspection again this long after its last one (s).
        rng: draws the initial "last inspected" times, uniform over the previous
            interval, so towers fall due at different moments.
        env: the simulation environment; with it, a SimPy process wakes exactly when
            the next tower falls due and keeps :attr:`overdue_time` (tower-seconds spent
            waiting for an inspection), a measure of how well the swarms keep up.
    """

    def __init__(
        self,
        geometry: Geometry,
        interval: float,
        rng: np.random.Generator,
        env: simpy.Environment | None = None,
    ) -> None:
        self.interval = float(interval)
        self.last = rng.uniform(-self.interval, 0.0, geometry.n_towers)
        self.inspections = 0
        self.env = env
        self._due = self.needs(0.0)
        self._overdue = 0.0
        self._since = 0.0
        self._wake: simpy.Event | None = None
        if env is not None and geometry.n_towers:
            env.process(self._watch())

    def needs(self, t: float) -> np.ndarray:
        """Boolean per tower: due for inspection at time ``t``.

        Compared as ``last + interval <= t`` up to ``_DUE_EPS``: the watcher wakes at
        ``last + interval`` computed the same way, so the tower it woke for is due then
        (comparing ``t - last >= interval`` could be false at that instant by one
        rounding, and the watcher would wake again at once, forever).
        """
        return self.last + self.interval <= t + _DUE_EPS

    def inspect(self, idx: np.ndarray, t: float) -> None:
        """Record inspections of the towers ``idx`` at time ``t``."""
        idx = np.asarray(idx, np.int64)
        self._account(t)
        self.last[idx] = t
        self._due[idx] = False
        self.inspections += len(idx)
        if self._wake is not None and not self._wake.triggered:
            self._wake.succeed()

    @property
    def overdue_time(self) -> float:
        """Tower-seconds spent due and uninspected, up to now."""
        now = self.env.now if self.env is not None else self._since
        return self._overdue + self._due.sum() * (now - self._since)

    def _account(self, t: float) -> None:
        self._overdue += self._due.sum() * (t - self._since)
        self._since = t

    def _watch(self):
        env = self.env
        while True:
            pending = ~self._due
            if pending.any():
                at = float((self.last[pending] + self.interval).min())
                self._wake = env.event()
                yield env.timeout(max(_DUE_EPS, at - env.now)) | self._wake
            else:
                self._wake = env.event()
                yield self._wake
            self._account(env.now)
            self._due |= self.needs(env.now)
