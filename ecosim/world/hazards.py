"""Lightning and EMF faults: hazards as SimPy processes with Poisson timing (§14, App. A).

Lightning: during a storm, strikes arrive as a Poisson process (``strike_rate``).  Each
strike is placed near the lines: a point uniform along the wires plus a normal offset of
``near_line_spread`` on the plane.  A strike builds up for ``warning_time`` seconds
before it lands; during that time the zone (radius ``danger_radius``) is the "danger
lightning" of Table 4, so a swarm can learn to dismount in time.  When it lands, every
swarm mounted on a wire whose centre lies in the zone is forced off the wire to the
ground (§14), and each bot on a wire or tower in the zone loses ``damage`` charge; each
bot still on a wire is destroyed with ``kill_chance``.

EMF faults: Poisson arrivals (``fault_rate``) at points uniform along the wires, lasting
an exponential time (mean ``duration``); a swarm within ``detect_range`` detects the
fault, and the first "Report EMF" marks it reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import simpy

from ecosim.scenario.schema import Emf, Lightning
from ecosim.world.geometry import Geometry, nearest_of
from ecosim.world.records import NULL_LOG
from ecosim.world.weather import Weather

__all__ = ["EmfFaults", "LightningStrikes"]


class LightningStrikes:
    """Strike zones that build up and land during storms.

    Args:
        env, cfg, geometry, weather: the world.
        rng: this component's generator.
        on_strike: called as ``on_strike(x, y)`` when a strike lands (the simulation
            applies its effect on bots and swarms).
    """

    def __init__(
        self,
        env: simpy.Environment,
        cfg: Lightning,
        geometry: Geometry,
        weather: Weather,
        rng: np.random.Generator,
        on_strike: Callable[[float, float], None],
    ) -> None:
        self.env = env
        self.cfg = cfg
        self.geometry = geometry
        self.weather = weather
        self.rng = rng
        self.on_strike = on_strike
        self.zones: list[tuple[float, float, float]] = []  # (x, y, time it lands)
        self.strikes = 0
        if geometry.n_towers:
            env.process(self._strikes())

    def _strikes(self):
        c = self.cfg
        while True:
            if not self.weather.storm:
                yield self.weather.storm_started
                continue
            if c.strike_rate <= 0:
                return
            yield self.env.timeout(self.rng.exponential(1.0 / c.strike_rate))
            if self.weather.storm:
                self.env.process(self._strike(*self._place()))

    def _place(self) -> tuple[float, float]:
        line, arc = self.geometry.random_wire_points(self.rng, 1)
        x, y, _ = self.geometry.wire_xyz(line, arc)
        dx, dy = (
            self.rng.normal(0.0, self.cfg.near_line_spread, 2)
            if self.cfg.near_line_spread > 0
            else (0, 0)
        )
        x, y = self.geometry.clip_xy(x + dx, y + dy)
        return float(x[0]), float(y[0])

    def _strike(self, x: float, y: float):
        zone = (x, y, self.env.now + self.cfg.warning_time)
        self.zones.append(zone)
        yield self.env.timeout(self.cfg.warning_time)
        self.zones.remove(zone)
        self.strikes += 1
        self.on_strike(x, y)

    def danger(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean per point: inside a zone where a strike is building.

        Every point against every zone (a few build up at a time), with the test a k-d
        tree query makes: squared distance below the square of the strict bound."""
        if not self.zones or not len(x):
            return np.zeros(len(x), bool)
        zones = np.array(self.zones)  # (x, y, time it lands) per zone
        dx, dy = x[:, None] - zones[:, 0], y[:, None] - zones[:, 1]
        bound = math.nextafter(self.cfg.danger_radius, math.inf)
        return (dx * dx + dy * dy < bound * bound).any(axis=1)


class EmfFaults:
    """Active EMF faults on the lines.

    Args:
        env, cfg, geometry: the world.
        rng: this component's generator.
    """

    def __init__(
        self, env: simpy.Environment, cfg: Emf, geometry: Geometry, rng: np.random.Generator
    ) -> None:
        self.event_log = NULL_LOG
        self.env = env
        self.cfg = cfg
        self.geometry = geometry
        self.rng = rng
        self.x = np.zeros(0)
        self.y = np.zeros(0)
        self.reported = np.zeros(0, bool)
        self._ids = np.zeros(0, np.int64)
        self._next = 0
        self.faults = 0
        self.reports = 0
        if geometry.n_towers and cfg.fault_rate > 0:
            env.process(self._arrivals())

    def _arrivals(self):
        while True:
            yield self.env.timeout(self.rng.exponential(1.0 / self.cfg.fault_rate))
            line, arc = self.geometry.random_wire_points(self.rng, 1)
            x, y, _ = self.geometry.wire_xyz(line, arc)
            fid = self._next
            self._next += 1
            self.faults += 1
            self.x = np.append(self.x, x)
            self.y = np.append(self.y, y)
            self.reported = np.append(self.reported, False)
            self._ids = np.append(self._ids, fid)
            self.event_log.emit("emf_fault", self.env.now, x[0], y[0], fault=fid)
            self.env.process(self._clear(fid, self.rng.exponential(self.cfg.duration)))

    def _clear(self, fid: int, after: float):
        yield self.env.timeout(after)
        keep = self._ids != fid
        self.event_log.emit("emf_end", self.env.now, self.x[~keep], self.y[~keep], fault=fid)
        self.x, self.y, self.reported, self._ids = (
            self.x[keep],
            self.y[keep],
            self.reported[keep],
            self._ids[keep],
        )

    def detect(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index of an unreported fault within range of each point (the nearest, as a k-d
        tree names it), or -1."""
        open_ = (~self.reported).nonzero()[0]
        if not len(open_) or not len(x):
            return np.full(len(x), -1, np.int64)
        bound = math.nextafter(self.cfg.detect_range, math.inf)  # the tree's strict bound
        # a few faults at a time: all pairs, no tree (one fault is the usual case)
        _, j = nearest_of(self.x.take(open_), self.y.take(open_), x, y, bound)
        return np.append(open_, -1).take(j)  # j = len(open_): none within range

    def report(self, idx: np.ndarray, by: np.ndarray | None = None) -> None:
        """Mark faults reported (duplicates counted once; ``by``: the reporting swarms)."""
        idx, first = np.unique(np.asarray(idx, np.int64), return_index=True)
        new = idx[~self.reported[idx]]
        swarms = -1 if by is None else np.asarray(by)[first][~self.reported[idx]]
        self.event_log.emit("emf_reported", self.env.now, self.x[new], self.y[new],
                         fault=self._ids[new], swarm=swarms)
        self.reported[new] = True
        self.reports += len(new)
