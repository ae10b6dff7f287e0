"""What a lightning strike does where it lands (§14): mounted swarms in the danger zone
are forced off their wires, and bots up high (on a wire or a tower) are hurt and may be
killed.  The strikes themselves (when and where) are :class:`ecosim.world.hazards.
LightningStrikes`; this part only applies their effect to the bots.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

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
        swarms: ``swarms()`` -> the swarms that exist now.
        rng: the lightning component's generator (who is killed).
    """

    def __init__(
        self,
        bots: Bots,
        cfg: Lightning,
        swarms: Callable[[], Iterable[Swarm]],
        rng: np.random.Generator,
    ) -> None:
        self.event_log = NULL_LOG
        self.bots = bots
        self.cfg = cfg
        self.swarms = swarms
        self.rng = rng
        self.forced_dismounts = 0

    def strike(self, x: float, y: float) -> None:
        """A strike lands at (x, y)."""
        b, c = self.bots, self.cfg
        r2 = c.danger_radius**2
        dismounted = self.forced_dismounts
        near = b.alive & ((b.x - x) ** 2 + (b.y - y) ** 2 <= r2)
        forced = near & (b.support == WIRE)
        for sw in self.swarms():
            if sw.busy:
                continue
            m = sw.members
            if (b.support[m] == WIRE).any() and (b.x[m].mean() - x) ** 2 + (
                b.y[m].mean() - y
            ) ** 2 <= r2:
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
