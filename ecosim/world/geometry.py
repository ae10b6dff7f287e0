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

import numpy as np
import simpy
from scipy.spatial import cKDTree

from ecosim.scenario.schema import World

__all__ = ["Geometry", "Towers"]

_DUE_EPS = 1e-9  # s: towers fall due within this of last + interval (float rounding)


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
        xs, ys, hs, ls, arcs, starts, counts, lens = [], [], [], [], [], [], [], []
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
        self.tree = cKDTree(np.column_stack([self.tx, self.ty])) if self.n_towers else None

    def wire_xyz(
        self, line: np.ndarray, arc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Coordinates of points ``arc`` metres along ``line`` (arrays of equal length)."""
        line = np.asarray(line, np.int64)
        arc = np.clip(np.asarray(arc, float), 0.0, self.line_len[line])
        g = arc + self._offset[line]
        seg = np.searchsorted(self._garc, g, side="right") - 1
        seg = np.clip(seg, self.line_start[line], self.line_start[line] + self.line_count[line] - 2)
        span = self._garc[seg + 1] - self._garc[seg]
        f = np.where(span > 0, (g - self._garc[seg]) / np.where(span > 0, span, 1.0), 0.0)
        x = self.tx[seg] + f * (self.tx[seg + 1] - self.tx[seg])
        y = self.ty[seg] + f * (self.ty[seg + 1] - self.ty[seg])
        z = self.th[seg] + f * (self.th[seg + 1] - self.th[seg])
        return x, y, z

    def nearest_tower(
        self, x: np.ndarray, y: np.ndarray, within: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(distance on the plane, index) of the nearest tower foot to each point.

        With ``within``, only towers at most that far count (the search stops there, much
        sooner): points with none get distance inf and index ``n_towers``.
        """
        bound = np.inf if within is None else np.nextafter(within, np.inf)  # strict bound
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
        total = self.line_len.sum()
        u = rng.uniform(0.0, total, n)
        cum = np.concatenate(([0.0], np.cumsum(self.line_len)))
        line = np.clip(np.searchsorted(cum, u, side="right") - 1, 0, self.n_lines - 1)
        return line, u - cum[line]

    def clip_xy(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep points on the plane [0, width] x [0, height]."""
        return np.clip(x, 0.0, self.width), np.clip(y, 0.0, self.height)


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
