"""Animal adversaries: they roam, hunt bots on the ground within their sensor range,
drain charge and can destroy bots (App. A: "attacks by animals").

All adversaries of all populations move in one vectorised step, a SimPy process that
runs half a decision step after each world tick (so adversaries act between swarm
decisions).  A hunting adversary heads for the nearest visible bot on the ground
(a :class:`~ecosim.world.grid.SortedCells` over those bots, one batched query; the same cells
find the victims of every attack); the others roam on a correlated random
walk and turn back at the world's edge.  An adversary attacks at most once per
``attack_interval``: every visible ground bot within ``attack_range`` loses
``attack_drain`` charge and is destroyed with ``kill_chance``.  Bots that hide are
invisible to adversaries until their next decision; shut-down bots are visible.
"""

from __future__ import annotations

import math

import numpy as np
import simpy
from scipy.spatial import cKDTree

from ecosim.scenario.schema import Adversaries as AdversaryConfig
from ecosim.world.bots import GROUND, Bots
from ecosim.world.grid import (
    GRID_MIN_POINTS,
    TREE_OPTS,
    CellGrid,
    SortedCells,
    TreeIndex,
    arange,
    neighbour_index,
)
from ecosim.world.geometry import Geometry
from ecosim.world.records import NULL_LOG

__all__ = ["Adversaries"]

_TURN = 0.6  # roaming heading noise (rad per sqrt(s))


class Adversaries:
    """Every adversary of every population.

    Args:
        env: the simulation environment.
        populations: the scenario's ``adversaries`` list.
        geometry, bots: the world.
        rng: this component's generator.
        dt: the step (the scenario's decision step).
    """

    def __init__(
        self,
        env: simpy.Environment,
        populations: list[AdversaryConfig],
        geometry: Geometry,
        bots: Bots,
        rng: np.random.Generator,
        dt: float,
    ) -> None:
        self.event_log = NULL_LOG
        self.env = env
        self.geometry = geometry
        self.bots = bots
        self.rng = rng
        self.dt = dt
        self.kinds = [p.kind for p in populations]
        pop = (
            np.concatenate([np.full(p.count, i, np.int64) for i, p in enumerate(populations)])
            if populations
            else np.zeros(0, np.int64)
        )
        n = len(pop)
        self.n = n
        self.pop = pop

        def col(name: str) -> np.ndarray:
            return np.array([getattr(populations[i], name) for i in pop], float)

        self.speed, self.sensor = col("speed"), col("sensor_range")
        self.attack_range, self.attack_drain = col("attack_range"), col("attack_drain")
        self.attack_interval, self.kill_chance = col("attack_interval"), col("kill_chance")
        # fixed for the run: a hunter stops half its attack range short of its prey, and
        # hunts the nearest bot closer than the farthest sensor range (the tree's strict bound)
        self._keep_off = 0.5 * self.attack_range
        self._sense_bound = math.nextafter(float(self.sensor.max()), math.inf) if n else 0.0
        self._step_dt: float | None = None
        self._stride, self._reach = np.zeros(n), 0.0
        self.x = rng.uniform(0, geometry.width, n)
        self.y = rng.uniform(0, geometry.height, n)
        self.heading = rng.uniform(0, 2 * np.pi, n)
        self.last_attack = np.full(n, -np.inf)
        self.attacks = 0
        if n:
            env.process(self._run())

    def _run(self):
        k = 0
        yield self.env.timeout(0.5 * self.dt)
        while True:
            self.step(self.dt)
            k += 1
            yield self.env.timeout((k + 0.5) * self.dt - self.env.now)

    def step(self, dt: float) -> None:
        """Move every adversary one step and let the ready ones attack."""
        b, t = self.bots, self.env.now
        visible = (b.alive & (b.support == GROUND) & (b.hidden_until <= t)).nonzero()[0]
        stride = self._per_step(dt)
        hunting = None
        if len(visible):
            index, d, j = self._hunt(visible)
            hunting = d <= self.sensor
        x, y, heading = self._roam(hunting, dt)
        if hunting is not None and np.count_nonzero(hunting):
            hx, hy, hh = self._chase(visible, d, j, stride)
            x, y, heading = (np.where(hunting, hx, x), np.where(hunting, hy, y),
                             np.where(hunting, hh, heading))
        self.x, self.y, self.heading = x, y, heading
        if hunting is not None:
            # only an adversary whose nearest visible bot was within reach can attack
            # (max(d - stride, 0) <= attack range, which is positive)
            self._attack(index, visible, t, hunting & (d - stride <= self.attack_range))

    def _per_step(self, dt: float) -> np.ndarray:
        """Each adversary's stride in a step of ``dt``; keeps :attr:`_reach`, the farthest
        one senses or attacks in such a step (both fixed for a ``dt``: worked out once)."""
        if dt != self._step_dt:
            self._step_dt, self._stride = dt, self.speed * dt
            self._reach = max(float(self.sensor.max()),
                              float((self.attack_range + self._stride).max()))
        return self._stride

    def _roam(
        self, hunting: np.ndarray | None, dt: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every adversary's next (x, y, heading) on its correlated random walk, turning back
        at the world's edge; only the others than ``hunting`` draw their turns, in order."""
        heading = self.heading
        roams = arange(self.n) if hunting is None else (~hunting).nonzero()[0]
        if len(roams):
            turn = np.zeros(self.n)
            turn[roams] = self.rng.normal(0.0, _TURN * math.sqrt(dt), len(roams))
            heading = heading + turn
        nx = self.x + np.cos(heading) * self.speed * dt
        ny = self.y + np.sin(heading) * self.speed * dt
        g = self.geometry
        heading = np.where((nx < 0) | (nx > g.width), np.pi - heading, heading)
        heading = np.where((ny < 0) | (ny > g.height), -heading, heading)
        return *g.clip_xy(nx, ny), heading

    def _chase(
        self, visible: np.ndarray, d: np.ndarray, j: np.ndarray, stride: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every adversary's next (x, y, heading) toward its nearest visible bot (at
        distance ``d``, ``visible[j]``), stopping half its attack range short; meaningful
        for the hunters only (an adversary with no bot in reach has ``j = len(visible)``)."""
        prey = visible.take(np.minimum(j, len(visible) - 1))
        vx, vy = self.bots.x.take(prey) - self.x, self.bots.y.take(prey) - self.y
        dist = np.maximum(d, 1e-9)
        step = np.minimum(stride, np.maximum(dist - self._keep_off, 0.0))
        return self.x + vx / dist * step, self.y + vy / dist * step, np.arctan2(vy, vx)

    def _hunt(
        self, visible: np.ndarray
    ) -> tuple[SortedCells | CellGrid | TreeIndex, np.ndarray, np.ndarray]:
        """An index over the visible bots (cells as wide as the farthest reach: an
        adversary's nearest bot and its attack's victims are in its cell or a neighbouring
        one), and (distance, index into ``visible``) of each adversary's nearest."""
        bx, by = self.bots.x.take(visible), self.bots.y.take(visible)
        bound = self._sense_bound
        index: SortedCells | CellGrid | TreeIndex = SortedCells(bx, by, self._reach)
        d, j, exact = index.nearest(self.x, self.y, bound)
        if not exact:  # two bots tie for nearest: as a grid or tree named it before
            index = neighbour_index(bx, by, None, self._reach)
            d, j, exact = index.nearest(self.x, self.y, bound)
            if not exact:
                d, j = self._tree_nearest(visible, bound)
        return index, d, j

    def _tree_nearest(self, visible: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
        """(distance, index into ``visible``) of each adversary's nearest bot as the k-d
        tree over the reachable bots names it (for a tie between two bots)."""
        b = self.bots
        sub = np.flatnonzero(self._reachable(b.x[visible], b.y[visible]))
        tree = cKDTree(np.column_stack([b.x[visible[sub]], b.y[visible[sub]]]), **TREE_OPTS)
        d, j = tree.query(np.column_stack([self.x, self.y]), distance_upper_bound=bound)
        return d, np.append(sub, len(visible))[j]

    def _reachable(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask of the points an adversary may sense or attack this step (a superset).

        Cells of side ``c`` at least the farthest reach (sensor range, or a step plus the
        attack range); a point within ``c`` of an adversary is in its cell or a
        neighbouring one, so the nearest bot and the attack hits of every adversary are
        the same as over all points, and in the same order (a subsequence).  Skipped (all
        True) when the grid would be large beside the points.  Only called on a
        :class:`~ecosim.world.grid.CellGrid`'s tie, so on at least ``GRID_MIN_POINTS``.
        """
        c = 1.01 * self._reach + 1e-6
        w = self.geometry.width, self.geometry.height
        nx, ny = int(w[0] // c) + 1, int(w[1] // c) + 1
        if nx * ny > 8 * (len(x) + self.n) + 4096:
            return np.ones(len(x), bool)
        inv, mx, my = 1.0 / c, nx - 1, ny - 1
        ax = np.minimum(np.maximum((self.x * inv).astype(np.int64), 0), mx) + 1
        ay = np.minimum(np.maximum((self.y * inv).astype(np.int64), 0), my) + 1
        occ = np.zeros((ny + 2, nx + 2), bool)  # padded: no neighbour falls off the grid
        for oy in (-1, 0, 1):
            for ox in (-1, 0, 1):
                occ[ay + oy, ax + ox] = True
        bx = np.minimum(np.maximum((x * inv).astype(np.int64), 0), mx) + 1
        by = np.minimum(np.maximum((y * inv).astype(np.int64), 0), my) + 1
        return occ.ravel()[by * (nx + 2) + bx]

    def _attack(
        self, grid: SortedCells | CellGrid | TreeIndex, visible: np.ndarray, t: float,
        near: np.ndarray,
    ) -> None:
        ready = (near & (t - self.last_attack >= self.attack_interval)).nonzero()[0]
        if not len(ready):
            return
        x, y, r = self.x.take(ready), self.y.take(ready), self.attack_range.take(ready)
        if len(ready) <= 2 or len(visible) < GRID_MIN_POINTS:
            # a loop over a few attacks costs less than the passes below
            self._attack_each(ready, grid.hits(x, y, r), visible, t)
            return
        row, hit = grid.within(x, y, r)
        if not len(hit):
            return
        victims = visible.take(hit)
        attacker = ready.take(row)
        sv = np.sort(victims)
        twice = bool(np.count_nonzero(sv[1:] == sv[:-1]))  # a bot attacked by two adversaries
        state = self.rng.bit_generator.state if twice else None
        # one draw of every kill chance is the draws one attack at a time, in the same
        # order, as long as no attack kills a bot a later one would hit
        chance = self.kill_chance.take(attacker)
        kill = self.rng.random(len(victims)) < chance
        # it may: then the attacks one at a time from the same draws
        if state is not None and np.count_nonzero(kill):
            self.rng.bit_generator.state = state
            self._attack_each(ready, grid.hits(x, y, r), visible, t)
            return
        b = self.bots
        first = np.concatenate(([True], row[1:] != row[:-1])).nonzero()[0]
        a = attacker[first]
        self.last_attack[a] = t
        self.attacks += len(a)
        drain = self.attack_drain.take(attacker)
        if twice:  # each bot's drains in the order of the attacks, one attack at a time
            by = np.argsort(victims, kind="stable")
            v = victims[by]
            group = np.flatnonzero(np.concatenate(([True], v[1:] != v[:-1])))
            rank = np.empty(len(v), np.int64)
            rank[by] = np.arange(len(v)) - np.repeat(group, np.diff(np.append(group, len(v))))
            for k in range(int(rank.max()) + 1):
                sel = rank == k
                b.drain(victims[sel], drain[sel])
        else:
            b.drain(victims, drain)
        if not np.count_nonzero(kill):
            self.event_log.emit("attack", t, self.x[a], self.y[a], adversary=a,
                                victims=np.diff(np.append(first, len(row))), killed=0)
            return
        for lo, hi in zip(first.tolist(), np.append(first[1:], len(row)).tolist()):
            i = int(attacker[lo])
            killed = victims[lo:hi][kill[lo:hi]]
            self.event_log.emit("attack", t, self.x[i], self.y[i], adversary=i,
                                victims=hi - lo, killed=len(killed))
            b.kill(killed, "adversary")

    def _attack_each(self, ready: np.ndarray, hits_of: list, visible: np.ndarray,
                     t: float) -> None:
        """The attacks one after another (a bot killed by one is no victim of the next);
        ``hits_of``: for each ready adversary, its hits (indices into ``visible``)."""
        for a, hits in zip(ready.tolist(), hits_of):
            if not len(hits):
                continue
            victims = visible[np.asarray(hits, np.int64)]
            victims = victims[self.bots.alive[victims]]
            if not len(victims):
                continue
            self.last_attack[a] = t
            self.attacks += 1
            self.bots.drain(victims, self.attack_drain[a])
            killed = victims[self.rng.random(len(victims)) < self.kill_chance[a]]
            self.event_log.emit("attack", t, self.x[a], self.y[a], adversary=a,
                                victims=len(victims), killed=len(killed))
            if len(killed):  # mostly none: kill_chance is small
                self.bots.kill(killed, "adversary")

    def nearest(self, x: np.ndarray, y: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
        """(distance, index) of the nearest adversary to each point; inf/-1 beyond ``within``."""
        m = len(x)
        if not self.n or not m:
            return np.full(m, np.inf), np.full(m, -1, np.int64)
        bound = math.nextafter(within, math.inf)
        d, j, exact = SortedCells(self.x, self.y, within).nearest(x, y, bound)
        if exact:
            return d, np.where(j < self.n, j, -1)
        # two adversaries exactly as near: the one the k-d tree names
        d, j = cKDTree(np.column_stack([self.x, self.y]), **TREE_OPTS).query(
            np.column_stack([x, y]), distance_upper_bound=bound
        )
        far = ~np.isfinite(d)
        return d, np.where(far, -1, j)
