"""Lone bots (state 17): recharge when low, else search for other bots.

A lone bot does not run a controller (App. A: its behaviour "is limited to searching
for other bots or recharging"); shutting down (the third action of A(17)) happens when
its charge reaches zero.  A low bot stays put recharging (waiting for the sun at
night, when it gains nothing and drains ``idle_drain``).  Searching heads for the
nearest other bot within sensor range (App. A: "a bot will search out any other
bot(s) which it detects within its sensor range"; with ``min_size`` 2 a bot in range
already forms a swarm, so this matters for larger minimum sizes), else it is a
correlated random walk (on a wire: along it); bots moving apart after a dispersal
head away from where the swarm was.
"""

from __future__ import annotations

import numpy as np

from ecosim.scenario.schema import Bots as BotsConfig
from ecosim.world.bots import GROUND, MOVE, RECHARGE, TOWER, Bots
from ecosim.world.geometry import Geometry
from ecosim.world.grid import TreeIndex, arange, filled
from ecosim.world.swarms import SwarmRegistry

__all__ = ["LoneBots"]


class LoneBots:
    """Moves every bot that is in no swarm, once per tick.

    Args:
        bots: the population.
        cfg: the scenario's ``bots`` section (threshold, speeds).
        geometry: line lengths (turning back at a line's end).
        registry: its grid (this tick's links) tells who detects whom.
        dt: the decision step (s).
    """

    def __init__(
        self, bots: Bots, cfg: BotsConfig, geometry: Geometry, registry: SwarmRegistry, dt: float
    ) -> None:
        self.bots = bots
        self.cfg = cfg
        self.geometry = geometry
        self.registry = registry
        self.dt = dt

    def step(self, t: float) -> None:
        """State 17 for every lone bot at time ``t``."""
        b, cfg, dt = self.bots, self.cfg, self.dt
        lone = b.alive & ~b.dormant & (b.swarm < 0) & (b.support != TOWER)
        idx = lone.nonzero()[0]
        if not len(idx):
            return
        recharge = ((b.charge.take(idx) < cfg.low_charge_threshold)
                    & (b.cooldown_until.take(idx) <= t))
        b.activity[idx] = np.where(recharge, RECHARGE, MOVE)
        mv = idx[~recharge] if np.count_nonzero(recharge) else idx  # often none recharges
        ux, uy = b.random_walk(mv, 0.4)
        self._toward_bots(mv, ux, uy)
        cool = b.cooldown_until.take(mv) > t
        if np.count_nonzero(cool):
            vx = b.x[mv[cool]] - b.scatter_x[mv[cool]]
            vy = b.y[mv[cool]] - b.scatter_y[mv[cool]]
            d = np.hypot(vx, vy)
            ok = d > 1e-6
            ux[np.flatnonzero(cool)[ok]] = vx[ok] / d[ok]
            uy[np.flatnonzero(cool)[ok]] = vy[ok] / d[ok]
        gm = b.support.take(mv) == GROUND
        n_ground = np.count_nonzero(gm)
        if n_ground == len(mv):  # all on the ground (the usual case): nothing to select
            if n_ground:
                b.move_ground(mv, ux, uy, cfg.speed.ground * dt)
            return
        if n_ground:
            b.move_ground(mv[gm], ux[gm], uy[gm], cfg.speed.ground * dt)
        wm = mv[~gm]
        if len(wm):
            sign = np.where(ux[~gm] >= 0, 1.0, -1.0)
            arc = b.arc[wm] + sign * cfg.speed.wire * dt
            end = (arc <= 0) | (arc >= self.geometry.line_len[b.line[wm]])
            b.heading[wm[end]] += np.pi
            b.move_wire(wm, sign * cfg.speed.wire * dt)

    def _toward_bots(self, mv: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> None:
        """Point lone searchers ``mv`` at the nearest other bot they detect (in place)."""
        reg, b = self.registry, self.bots
        grid, linked = reg.grid, reg.grid_idx
        if grid is None or len(linked) < 2 or not len(mv):
            return
        at = filled(len(b.x), -1, np.int64)  # each bot's place among the linked ones (-1: none)
        at[linked] = arange(len(linked))
        pos = at.take(mv)
        # only a bot whose group holds others can detect one (a lone bot in a group of one
        # sees nobody in range: with min_size 2 that is every lone bot once swarms formed)
        ok = (pos >= 0) & (reg.grid_group[pos] >= 2)
        if not ok.any():
            return
        rows = np.flatnonzero(ok)
        bound = np.nextafter(reg.range, np.inf)
        d, j, exact = grid.second_nearest(pos[rows], bound)
        if not exact:  # two bots tie for nearest: the one a k-d tree names, as before
            d, j, _ = TreeIndex(grid.x, grid.y, grid.level).second_nearest(pos[rows], bound)
        seen = np.isfinite(d) & (d > 1.0)
        if not seen.any():
            return
        rows, other = rows[seen], linked[j[seen]]
        vx, vy = b.x[other] - b.x[mv[rows]], b.y[other] - b.y[mv[rows]]
        n = np.maximum(np.hypot(vx, vy), 1e-9)
        ux[rows], uy[rows] = vx / n, vy / n
