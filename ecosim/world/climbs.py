"""Climbs and descents: a swarm walking to a tower and climbing onto its wire, or letting
down from the wire to the ground, at the scenario's speeds.  The swarm is busy (it makes
no decision) until the move ends; bots on the way are on the tower (support ``TOWER``)
and their height is interpolated each tick (:meth:`Climbs.lift`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import simpy

from ecosim.scenario.schema import Speeds
from ecosim.world.bots import IDLE, MOVE, TOWER, WIRE, Bots
from ecosim.world.geometry import Geometry
from ecosim.world.records import NULL_LOG
from ecosim.world.swarms import Swarm, _centre

__all__ = ["Climbs"]


class Climbs:
    """Starts and finishes climbs; counts successful mounts.

    Args:
        env: the simulation environment.
        bots: the population.
        geometry: towers and lines.
        speed: crawling speeds (ground, tower, wire).
        exists: ``exists(swarm_id)``: the swarm still exists (it may dissolve on the way).
    """

    def __init__(
        self,
        env: simpy.Environment,
        bots: Bots,
        geometry: Geometry,
        speed: Speeds,
        exists: Callable[[int], bool],
    ) -> None:
        self.event_log = NULL_LOG
        self.env = env
        self.bots = bots
        self.geometry = geometry
        self.speed = speed
        self.exists = exists
        self.mounts = 0

    def lift(self, t: float) -> None:
        """Set the height of every bot on a tower for time ``t``."""
        b = self.bots
        up = (b.alive & (b.support == TOWER)).nonzero()[0]
        if len(up):
            # each column taken once; the clip method skips np.clip's dispatch
            t0, z0 = b.t0.take(up), b.z0.take(up)
            f = ((t - t0) / np.maximum(b.t1.take(up) - t0, 1e-12)).clip(0.0, 1.0)
            b.z[up] = z0 + (b.z1.take(up) - z0) * f

    def climb(self, sw: Swarm, j: int) -> None:
        """Start ``sw`` walking to tower ``j`` and climbing onto its wire (busy until then)."""
        b, g, sp = self.bots, self.geometry, self.speed
        m = sw.members.copy()
        walk = float(np.hypot(b.x[m] - g.tx[j], b.y[m] - g.ty[j]).max()) / sp.ground
        dur = max(walk + g.th[j] / sp.tower, 1e-9)
        self._start(sw, m, 0.0, float(g.th[j]), dur)
        b.x[m], b.y[m] = g.tx[j], g.ty[j]
        self.env.process(self._climb(sw, m, j, dur))

    def descend(self, sw: Swarm) -> None:
        """Start ``sw`` letting down from its wire to the ground (busy until it lands)."""
        b = self.bots
        m = sw.members.copy()
        dur = max(float(b.z[m].max()) / self.speed.tower, 1e-9)
        self._start(sw, m, None, 0.0, dur)
        self.env.process(self._descend(sw, m, dur))

    def _climb(self, sw: Swarm, m: np.ndarray, j: int, dur: float):
        yield self.env.timeout(dur)
        b, g = self.bots, self.geometry
        m = m[b.alive[m] & (b.support[m] == TOWER)]
        b.support[m] = WIRE
        b.line[m] = g.tline[j]
        b.arc[m] = g.tarc[j]
        b.sync_wire(m)
        b.activity[m] = IDLE
        if self.exists(sw.id):
            sw.busy = False
            self.mounts += 1
            self.event_log.emit("mount", self.env.now, g.tx[j], g.ty[j], swarm=sw.id, tower=j,
                                size=len(m))

    def _descend(self, sw: Swarm, m: np.ndarray, dur: float):
        yield self.env.timeout(dur)
        b = self.bots
        m = m[b.alive[m] & (b.support[m] == TOWER)]
        b.drop(m)
        b.activity[m] = IDLE
        if self.exists(sw.id):
            sw.busy = False
            self.event_log.emit("dismount", self.env.now, *_centre(b, m), swarm=sw.id,
                                size=len(m))

    def _start(self, sw: Swarm, m: np.ndarray, z0: float | None, z1: float, dur: float) -> None:
        b, now = self.bots, self.env.now
        b.z0[m] = b.z[m] if z0 is None else z0
        b.z1[m] = z1
        b.t0[m] = now
        b.t1[m] = now + dur
        b.support[m] = TOWER
        b.activity[m] = MOVE
        sw.busy = True
