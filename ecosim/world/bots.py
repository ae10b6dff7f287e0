"""The bot population as a struct of arrays, updated in vectorised ticks.

No bot has a process of its own: one world tick moves and charges every bot at once
(numpy), and bots "wake" by conditions evaluated on whole arrays (arrival at the end of
a climb, charge reaching zero or the wake-up level, an attack).  Only climbs and
descents (:mod:`ecosim.world.climbs`) and hazards are SimPy processes.

Support (where a bot is): ``GROUND`` (z = 0), ``TOWER`` (climbing or descending,
z between 0 and the apex), ``WIRE`` (on a sky wire at ``(line, arc)``).

Energy per second, by activity of the tick (charge is a fraction of a full battery):

=========== =============================================== =========================
activity    drain                                           solar gain
=========== =============================================== =========================
idle        ``idle_drain``                                  ``solar_recharge * I * f``
move        ``move_drain``                                  ``solar_recharge * I * f``
rapid       ``move_drain * rapid_drain_factor``             ``solar_recharge * I * f``
recharge    ``idle_drain``                                  ``solar_recharge * I``
shut down   0                                               ``solar_recharge * I / 2``
=========== =============================================== =========================

``I`` is the irradiance (0..1), ``f`` is ``passive_solar`` (the cells collect whatever the
bot does; *Recharge* stops and turns them to the sun for the full rate).  A bot whose
charge reaches zero shuts down (dormant): it leaves its swarm, recharges like a shut-down
bot and wakes at ``wake_charge``; a bot still dormant ``dormant_removal`` seconds after
shutting down is removed.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from ecosim.scenario.schema import Bots as BotsConfig
from ecosim.world.geometry import Geometry
from ecosim.world.records import NULL_LOG

__all__ = ["GROUND", "IDLE", "MOVE", "RAPID", "RECHARGE", "SHUTDOWN", "TOWER", "WIRE", "Bots"]

GROUND, TOWER, WIRE = 0, 1, 2
SUPPORT_NAMES = ("ground", "tower", "wire")
IDLE, MOVE, RAPID, RECHARGE, SHUTDOWN = 0, 1, 2, 3, 4
SHUTDOWN_SOLAR_FRACTION = 0.5


class Bots:
    """Every bot's state.

    Args:
        cfg: the scenario's ``bots`` section.
        geometry: the world.
        rng: this component's generator (placement, headings, blow-offs).
    """

    def __init__(self, cfg: BotsConfig, geometry: Geometry, rng: np.random.Generator) -> None:
        n = cfg.count
        self.event_log = NULL_LOG
        self.cfg = cfg
        # drain and the solar fraction collected, by activity (IDLE .. SHUTDOWN): the
        # solar cells collect whatever the bot does; Recharge faces the sun
        self._drain = np.array([cfg.idle_drain, cfg.move_drain,
                                cfg.move_drain * cfg.rapid_drain_factor, cfg.idle_drain, 0.0])
        f = cfg.passive_solar
        self._gain_f = np.array([f, f, f, 1.0, SHUTDOWN_SOLAR_FRACTION])
        self.geometry = geometry
        self.rng = rng
        self.n = n
        x, y = self._place(n)
        self.x = np.asarray(x, float)
        self.y = np.asarray(y, float)
        self.z = np.zeros(n)
        self.support = np.zeros(n, np.int8)
        self.line = np.zeros(n, np.int64)
        self.arc = np.zeros(n)
        lo = max(0.0, cfg.initial_charge - cfg.initial_charge_spread)
        hi = min(1.0, cfg.initial_charge + cfg.initial_charge_spread)
        self.charge = rng.uniform(lo, hi, n) if hi > lo else np.full(n, cfg.initial_charge)
        self.alive = np.ones(n, bool)
        self.dormant = np.zeros(n, bool)
        self.dormant_since = np.zeros(n)
        self.born = np.zeros(n)
        self.swarm = np.full(n, -1, np.int64)
        self.cooldown_until = np.full(n, -np.inf)
        self.scatter_x = np.zeros(n)
        self.scatter_y = np.zeros(n)
        self.heading = rng.uniform(0, 2 * np.pi, n)
        self.hidden_until = np.full(n, -np.inf)
        self.shelter_until = np.full(n, -np.inf)
        self.activity = np.zeros(n, np.int8)
        # climbs and descents: z moves linearly from z0 at t0 to z1 at t1
        self.z0 = np.zeros(n)
        self.z1 = np.zeros(n)
        self.t0 = np.zeros(n)
        self.t1 = np.ones(n)
        #: identity of the bot in a slot (slots of removed bots are reused by arrivals)
        self.uid = np.arange(n, dtype=np.int64)
        self.next_uid = n
        self.arrived = 0
        self.lost: Counter[str] = Counter()

    # -- queries ------------------------------------------------------------------------
    def sync_wire(self, idx: np.ndarray) -> None:
        """Recompute x, y, z of the wire bots ``idx`` from (line, arc)."""
        if len(idx):
            self.x[idx], self.y[idx], self.z[idx] = self.geometry.wire_xyz(
                self.line[idx], self.arc[idx]
            )

    # -- changes ------------------------------------------------------------------------
    def kill(self, idx: np.ndarray, cause: str) -> None:
        """Destroy the bots ``idx`` (already dead ones are ignored)."""
        idx = np.asarray(idx, np.int64)
        idx = idx[self.alive[idx]]
        if not len(idx):
            return
        self.alive[idx] = False
        self.lost[cause] += len(idx)
        self.event_log.emit("death", self.event_log.now(), self.x[idx], self.y[idx],
                            bot=self.uid[idx], cause=cause, swarm=self.swarm[idx])

    def add(self, k: int, t: float) -> np.ndarray:
        """``k`` new bots born at ``t`` (placed as at the start); returns their slots.

        Slots of removed bots are reused, so the arrays grow only when the population
        itself does, and by an eighth (every tick works on whole arrays: doubling them
        for a few arrivals would double its cost; an arrival takes the lowest free slot,
        so how much they grow changes no slot).
        """
        free = np.flatnonzero(~self.alive & (self.swarm < 0))[:k]
        if len(free) < k:
            self._grow(max(k - len(free), self.n // 8, 1))
            free = np.flatnonzero(~self.alive & (self.swarm < 0))[:k]
        x, y = self._place(k)
        c = self.cfg
        lo = max(0.0, c.initial_charge - c.initial_charge_spread)
        hi = min(1.0, c.initial_charge + c.initial_charge_spread)
        self.x[free], self.y[free], self.z[free] = x, y, 0.0
        self.support[free] = GROUND
        self.charge[free] = self.rng.uniform(lo, hi, k) if hi > lo else c.initial_charge
        self.alive[free] = True
        self.dormant[free] = False
        self.born[free] = t
        self.cooldown_until[free] = -np.inf
        self.hidden_until[free] = -np.inf
        self.shelter_until[free] = -np.inf
        self.heading[free] = self.rng.uniform(0, 2 * np.pi, k)
        self.activity[free] = IDLE
        self.uid[free] = np.arange(self.next_uid, self.next_uid + k)
        self.next_uid += k
        self.arrived += k
        self.event_log.emit("arrival", t, self.x[free], self.y[free], bot=self.uid[free])
        return free

    def _grow(self, extra: int) -> None:
        fills = {
            "alive": False,
            "swarm": -1,
            "t1": 1.0,
            "cooldown_until": -np.inf,
            "hidden_until": -np.inf,
            "shelter_until": -np.inf,
            "uid": -1,
        }
        for name, arr in list(vars(self).items()):
            if isinstance(arr, np.ndarray) and arr.shape == (self.n,):
                pad = np.full(extra, fills.get(name, 0), dtype=arr.dtype)
                setattr(self, name, np.concatenate([arr, pad]))
        self.n += extra

    def _place(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        g, rng = self.geometry, self.rng
        if self.cfg.spawn_area == "near_lines" and g.n_towers:
            line, arc = g.random_wire_points(rng, n)
            x, y, _ = g.wire_xyz(line, arc)
            return g.clip_xy(x + rng.normal(0, 20.0, n), y + rng.normal(0, 20.0, n))
        return rng.uniform(0, g.width, n), rng.uniform(0, g.height, n)

    def drop(self, idx: np.ndarray) -> None:
        """Put the bots ``idx`` on the ground below where they are (forced off a wire)."""
        idx = np.asarray(idx, np.int64)
        self.support[idx] = GROUND
        self.z[idx] = 0.0

    def drain(self, idx: np.ndarray, amount: float | np.ndarray) -> None:
        """Remove ``amount`` of charge from the bots ``idx`` (never below zero)."""
        self.charge[idx] = np.maximum(0.0, self.charge.take(idx) - amount)

    def energy(self, dt: float, irradiance: float, t: float) -> np.ndarray:
        """One tick of drain and solar gain; returns the bots that shut down this tick."""
        c = self.cfg
        # the change of charge per activity (a shut-down bot's whatever it was doing), then
        # per bot: the same operations on the same numbers as per bot throughout
        step = (dt * (c.solar_recharge * irradiance * self._gain_f - self._drain)).take(
            np.where(self.dormant, SHUTDOWN, self.activity))
        alive = self.alive
        self.charge = np.where(alive, (self.charge + step).clip(0.0, 1.0), self.charge)
        off = alive & ~self.dormant & (self.charge <= 0.0)
        off_idx = off.nonzero()[0]
        if len(off_idx):
            self.dormant[off_idx] = True
            self.dormant_since[off_idx] = t
        sleeping = alive & self.dormant
        if not np.count_nonzero(sleeping):  # nobody shut down (the usual case): none wakes
            return off_idx
        wake = sleeping & (self.charge >= c.wake_charge) & ~off
        self.dormant[wake] = False
        gone = (alive & self.dormant & (t - self.dormant_since >= c.dormant_removal)).nonzero()[0]
        if len(gone):
            self.kill(gone, "dormant")
        return off_idx

    def move_ground(
        self, idx: np.ndarray, ux: np.ndarray, uy: np.ndarray, dist: float | np.ndarray
    ) -> None:
        """Move ground bots ``idx`` by ``dist`` along unit vectors (ux, uy), on the plane."""
        x, y = self.geometry.clip_xy(self.x.take(idx) + ux * dist, self.y.take(idx) + uy * dist)
        self.x[idx] = x
        self.y[idx] = y

    def move_wire(self, idx: np.ndarray, delta: np.ndarray) -> None:
        """Crawl wire bots ``idx`` by ``delta`` metres along their lines (stopping at the ends)."""
        self.arc[idx] = np.clip(self.arc[idx] + delta, 0.0, self.geometry.line_len[self.line[idx]])
        self.sync_wire(idx)

    def random_walk(self, idx: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """Turn the headings of ``idx`` a little; return their unit vectors."""
        if len(idx):
            self.heading[idx] += self.rng.normal(0.0, sigma, len(idx))
        h = self.heading.take(idx)
        return np.cos(h), np.sin(h)
