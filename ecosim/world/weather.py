"""Weather: sunlight with a day cycle and cloud cover, wind with gusts, storms.

Each is a SimPy process drawing from its own generator:

* Sunlight: clear-sky irradiance ``peak * max(0, -cos(2 pi phase))`` (0 at midnight,
  ``peak`` at noon), reduced by cloud cover ``c`` with the Kasten-Czeplak factor
  ``1 - 0.75 c**3.4``.  Cloud cover changes regime at Poisson times
  (``cloud_change_rate``); each regime's cover is drawn from a Beta distribution with
  mean ``cloud_mean``.  "Weak sunlight" is irradiance below ``weak_threshold``.
* Wind: ``mean`` plus the storm's ``intensity`` while a storm lasts, plus every gust in
  progress.  Gusts arrive as a Poisson process (``gust_rate``); each adds an exponential
  speed (mean ``gust_strength``) for an exponential time (mean ``gust_duration``).
* Storms: Poisson arrivals (``rate``) with exponential durations; lightning listens to
  :attr:`Weather.storm_started`.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import simpy

from ecosim.scenario.schema import Storms, Sunlight, Wind
from ecosim.world.records import NULL_LOG

__all__ = ["Weather"]

_CLOUD_CONCENTRATION = 4.0  # Beta(k m, k (1 - m)): regimes spread widely about the mean


class Weather:
    """Sun, wind and storms for one run (one generator for all three).

    ``events`` (the run's :class:`~ecosim.world.records.EventLog`) gets storm_start/end.

    Args:
        env: the simulation environment.
        sun, wind, storms: scenario sections.
        rng: this component's generator.
    """

    def __init__(
        self,
        env: simpy.Environment,
        sun: Sunlight,
        wind: Wind,
        storms: Storms,
        rng: np.random.Generator,
    ) -> None:
        self.event_log = NULL_LOG
        self.env = env
        self.sun = sun
        self.wind_cfg = wind
        self.storms_cfg = storms
        self.rng = rng
        self.cloud = self._draw_cloud()
        self.storm = False
        self.storms = 0
        self.storm_started = env.event()
        self._gusts: list[tuple[float, float]] = []  # (end time, extra speed)
        env.process(self._clouds())
        env.process(self._gust_arrivals())
        env.process(self._storm_arrivals())

    # -- sunlight -----------------------------------------------------------------------
    def _draw_cloud(self) -> float:
        m = self.sun.cloud_mean
        if m <= 0.0 or m >= 1.0:
            return float(m)
        k = _CLOUD_CONCENTRATION
        return float(self.rng.beta(k * m, k * (1.0 - m)))

    def _clouds(self):
        rate = self.sun.cloud_change_rate
        while rate > 0:
            yield self.env.timeout(self.rng.exponential(1.0 / rate))
            self.cloud = self._draw_cloud()

    def irradiance(self, t: float | None = None) -> float:
        """Sunlight on the solar cells (0..1) at time ``t`` (default: now)."""
        t = self.env.now if t is None else t
        phase = self.sun.start_phase + t / self.sun.day_length
        clear = self.sun.peak * max(0.0, -math.cos(2.0 * math.pi * phase))
        return clear * (1.0 - 0.75 * self.cloud**3.4)  # Kasten-Czeplak cloud factor

    def plenty_sun(self, t: float | None = None) -> bool:
        """Table 4's "plenty of sunlight" (otherwise weak)."""
        return self.irradiance(t) >= self.sun.weak_threshold

    # -- wind ---------------------------------------------------------------------------
    def _gust_arrivals(self):
        w = self.wind_cfg
        while w.gust_rate > 0:
            yield self.env.timeout(self.rng.exponential(1.0 / w.gust_rate))
            strength = self.rng.exponential(w.gust_strength) if w.gust_strength > 0 else 0.0
            end = self.env.now + self.rng.exponential(w.gust_duration)
            bisect.insort(self._gusts, (end, strength))  # kept sorted by end time

    def wind(self, t: float | None = None) -> float:
        """Wind speed (m/s) at time ``t`` (default: now)."""
        t = self.env.now if t is None else t
        if self._gusts and self._gusts[0][0] <= t:
            self._gusts = [g for g in self._gusts if g[0] > t]
        extra = sum(g[1] for g in self._gusts)
        return self.wind_cfg.mean + (self.storms_cfg.intensity if self.storm else 0.0) + extra

    def high_winds(self, t: float | None = None) -> bool:
        """Wind at or above the high-wind threshold."""
        return self.wind(t) >= self.wind_cfg.high_threshold

    # -- storms -------------------------------------------------------------------------
    def _storm_arrivals(self):
        s = self.storms_cfg
        while s.rate > 0:
            yield self.env.timeout(self.rng.exponential(1.0 / s.rate))
            self.storm = True
            self.event_log.emit("storm_start", self.env.now)
            self.storms += 1
            started, self.storm_started = self.storm_started, self.env.event()
            started.succeed()
            yield self.env.timeout(self.rng.exponential(s.duration))
            self.storm = False
            self.event_log.emit("storm_end", self.env.now)
