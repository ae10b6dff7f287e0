"""What a lightning strike does where it lands (§14): mounted swarms in the danger zone
are forced off their wires, and bots up high (on a wire or a tower) are hurt and may be
killed.  The strikes themselves (when and where) are :class:`ecosim.world.hazards.
LightningStrikes`; this part only applies their effect to the bots.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ecosim.scenario.schema import Lightning
from ecosim.world.bots import TOWER, WIRE, Bots
from ecosim.world.records import NULL_LOG
from ecosim.world.swarms import Swarm

__all__ = ["StrikeEffects"]


class StrikeEffects:
    """Applies strikes to the bots; counts forced dismounts.

    Args:
        bots: the population.
        cfg: the scenario's ``lightning`` section (danger radius, damage, kill chance).
        swarms: ``swarms()`` -> the swarms that exist now, by id.
        rng: the lightning component's generator (who is killed).
    """

    def __init__(
        self,
        bots: Bots,
        cfg: Lightning,
        swarms: Callable[[], Mapping[int, Swarm]],
        rng: np.random.Generator,
    ) -> None:
        self.event_log = NULL_LOG
        self.bots = bots
        self.cfg = cfg
        self.swarms = swarms
        self.rng = rng
        self.forced_dismounts = 0

    def _mounted_near(self, x: float, y: float, r2: float) -> list[Swarm]:
        """The swarms not climbing, with a member on a wire, whose centre may be within
        the danger radius: every swarm's centre from one pass over the bots (``bots.swarm``
        holds each bot's swarm), kept with a margin for the rounding of that sum (the
        caller decides on the members' own mean, as for each swarm alone)."""
        b = self.bots
        in_swarm = np.flatnonzero(b.swarm >= 0)
        if not len(in_swarm):
            return []
        sid = b.swarm[in_swarm]
        n = np.bincount(sid)
        wire = np.bincount(sid, b.support[in_swarm] == WIRE, minlength=len(n))
        size = np.maximum(n, 1)
        cx = np.bincount(sid, b.x[in_swarm], minlength=len(n)) / size
        cy = np.bincount(sid, b.y[in_swarm], minlength=len(n)) / size
        margin = 1e-6 * (1.0 + np.sqrt(r2))
        near = (wire > 0) & ((cx - x) ** 2 + (cy - y) ** 2 <= r2 + margin)
        swarms = self.swarms()
        found = (swarms.get(i) for i in np.flatnonzero(near).tolist())
        return [sw for sw in found if sw is not None and not sw.busy]

    def strike(self, x: float, y: float) -> None:
        """A strike lands at (x, y)."""
        b, c = self.bots, self.cfg
        r2 = c.danger_radius**2
        dismounted = self.forced_dismounts
        near = b.alive & ((b.x - x) ** 2 + (b.y - y) ** 2 <= r2)
        forced = near & (b.support == WIRE)
        for sw in self._mounted_near(x, y, r2):
            m = sw.members
            if (b.x[m].mean() - x) ** 2 + (b.y[m].mean() - y) ** 2 <= r2:
                forced[m[b.support[m] == WIRE]] = True
                self.forced_dismounts += 1
        hurt = np.flatnonzero(forced | (near & (b.support == TOWER)))
        b.drain(hurt, c.damage)
        fi = np.flatnonzero(forced)
        killed = fi[self.rng.random(len(fi)) < c.kill_chance]
        self.event_log.emit("strike", self.event_log.now(), x, y, victims=len(hurt),
                            killed=len(killed), dismounted=self.forced_dismounts - dismounted)
        b.kill(killed, "lightning")
        b.drop(fi[b.alive[fi]])
