"""The ecosystem as one SimPy simulation: build it from a Scenario, run it, collect episodes.

::

    sim = Simulation(scenario)
    sim.run(on_episode=lambda rec: print(rec.index, len(rec.ethogram), rec.mean_reward))
    sim.stats, sim.trajectory()

Processes: weather (clouds, gusts, storms), lightning, EMF faults, adversaries, the
world tick (App. B's time step: links and swarms, lone bots, swarm decisions, movement
and energy, rewards, wind, clean-up), climbs and descents, the episode clock and the
trajectory sampler.  Every component draws from its own ``numpy.random.Generator``,
spawned from ``SeedSequence(scenario.seed)``; swarm controllers get streams spawned in
turn from the ``swarms`` stream, so a run is fully determined by scenario and seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pyarrow as pa
import simpy

import learning
from ecosim.scenario.schema import Scenario
from ecosim.world.adversaries import Adversaries
from ecosim.world.bots import IDLE, MOVE, TOWER, WIRE, Bots
from ecosim.world.clock import EpisodeClock, EpisodeRecord
from ecosim.world.decisions import decide, lone_step, perceive, reward_steps
from ecosim.world.geometry import Geometry, Towers
from ecosim.world.hazards import EmfFaults, LightningStrikes
from ecosim.world.records import EventLog, TrajectorySampler
from ecosim.world.swarms import Swarm, SwarmRegistry, _centre
from ecosim.world.weather import Weather
from learning.ethogram import Ethogram

__all__ = ["COMPONENTS", "Simulation"]

#: Components with their own random stream, in spawn order (spawn key = (index,)).
COMPONENTS = (
    "weather",
    "lightning",
    "emf",
    "adversaries",
    "towers",
    "bots",
    "swarms",
    "episodes",
    "arrivals",
)


class Simulation:
    """One run of the ecosystem.

    Args:
        scenario: a validated :class:`~ecosim.scenario.schema.Scenario`.

    Raises:
        learning.UnknownMethodError, learning.ParameterError: the controller section
            names an unknown method or bad parameters.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.dt = float(scenario.decision_step)
        root = np.random.SeedSequence(scenario.seed)
        self._ss = dict(zip(COMPONENTS, root.spawn(len(COMPONENTS))))
        rng = {k: np.random.Generator(np.random.PCG64(ss)) for k, ss in self._ss.items()}
        c = scenario.controller
        learning.make(
            c.method, rng=np.random.default_rng(0), decide_by_reward=c.decide_by_reward, **c.params
        )  # fail before anything runs
        self.env = simpy.Environment()
        self.geometry = Geometry(scenario.world)
        self.towers = Towers(
            self.geometry, scenario.world.inspection_interval, rng["towers"], self.env
        )
        self.weather = Weather(
            self.env, scenario.sunlight, scenario.wind, scenario.storms, rng["weather"]
        )
        self.lightning = LightningStrikes(
            self.env,
            scenario.lightning,
            self.geometry,
            self.weather,
            rng["lightning"],
            self._strike,
        )
        self.emf = EmfFaults(self.env, scenario.emf, self.geometry, rng["emf"])
        self.bots = Bots(scenario.bots, self.geometry, rng["bots"])
        self.adversaries = Adversaries(
            self.env, scenario.adversaries, self.geometry, self.bots, rng["adversaries"], self.dt
        )
        self.registry = SwarmRegistry(
            self.bots,
            scenario.bots.swarm,
            scenario.bots.sensor_range,
            self._make_controller,
            self._swarm_ended,
        )
        self.clock = EpisodeClock(
            self.env, scenario.episode, self.dt, rng["episodes"], self._episode_end
        )
        self.counters = {
            "decisions": 0,
            "time_in_danger": 0.0,
            "mounts": 0,
            "forced_dismounts": 0,
            "blown_off": 0,
            "episodes": 0,
        }
        self.after_energy: list = []
        self._ep_reward = 0.0
        self._ep_steps = 0
        self._ended: list[Ethogram] = []
        self.events = EventLog(lambda: self.env.now, enabled=scenario.output.events)
        for part in (self.weather, self.emf, self.bots, self.adversaries, self.registry):
            part.events = self.events
        g = self.geometry
        self.events.emit("inspection", self.towers.last, g.tx, g.ty, tower=np.arange(g.n_towers))
        self.sampler = TrajectorySampler(self.env, self.bots, self.registry, self.adversaries,
                                         scenario.output.trajectory_interval)
        self.on_episode: Callable[[EpisodeRecord], Any] | None = None
        self.on_progress: Callable[[float], Any] | None = None
        self.env.process(self._world())
        self._arrivals_rng = rng["arrivals"]
        if scenario.bots.arrival_rate > 0:
            self.env.process(self._arrivals(scenario.bots.arrival_rate))

    # -- public -------------------------------------------------------------------------
    @property
    def rng_streams(self) -> dict[str, list[int]]:
        """Component -> spawn key of its stream (controllers: ``swarms`` key + their index)."""
        return {k: list(ss.spawn_key) for k, ss in self._ss.items()}

    @property
    def now(self) -> float:
        """Simulated time (s)."""
        return float(self.env.now)

    def run(
        self,
        until: float | None = None,
        on_episode: Callable[[EpisodeRecord], Any] | None = None,
        on_progress: Callable[[float], Any] | None = None,
    ) -> None:
        """Run to simulated time ``until`` (default: the scenario's duration).

        ``on_episode(record)`` is called at every episode's end, ``on_progress(t)`` a few
        times per simulated second.  Exceptions (from the model or the callbacks,
        KeyboardInterrupt included) propagate; episodes already delivered stay valid.  An
        episode ending exactly at ``until`` is delivered; one still in progress is not.
        """
        self.on_episode = on_episode
        self.on_progress = on_progress
        until = self.scenario.duration if until is None else float(until)
        if until <= self.env.now:
            raise ValueError(f"until ({until:g}) must be after the current time ({self.env.now:g})")
        # a normal-priority stop: an episode ending exactly at `until` is still delivered
        self.env.run(until=self.env.timeout(until - self.env.now))

    @property
    def stats(self) -> dict[str, Any]:
        """Counts so far: swarms, losses by cause, inspections, decisions, hazards."""
        b = self.bots
        return {
            **self.registry.stats,
            "swarms_active": len(self.registry.swarms),
            "bots_alive": int(b.alive.sum()),
            "bots_arrived": b.arrived,
            "bots_dormant": int((b.alive & b.dormant).sum()),
            "bots_lost": dict(sorted(b.lost.items())),
            "towers_inspected": self.towers.inspections,
            "tower_overdue_time": float(self.towers.overdue_time),
            "decisions": self.counters["decisions"],
            "time_in_danger": self.counters["time_in_danger"],
            "mounts": self.counters["mounts"],
            "forced_dismounts": self.counters["forced_dismounts"],
            "blown_off": self.counters["blown_off"],
            "storms": self.weather.storms,
            "lightning_strikes": self.lightning.strikes,
            "emf_faults": self.emf.faults,
            "emf_reported": self.emf.reports,
            "adversary_attacks": self.adversaries.attacks,
            "episodes": self.counters["episodes"],
        }

    def trajectory(self) -> pa.Table:
        """The samples not yet taken (long format; columns in docs/ecosystem.md)."""
        table = self.sampler.take()
        self.sampler._chunks.append(table)
        return table

    def take_trajectory(self) -> pa.Table:
        """Like :meth:`trajectory`, then forget the samples (for incremental writing)."""
        return self.sampler.take()

    def take_events(self) -> pa.Table:
        """The events recorded since the last call (``events.parquet`` rows), then forget them."""
        return self.events.take()

    # -- controllers and swarm ends -------------------------------------------------------
    def _make_controller(self, sid: int, knowledge: Any) -> learning.Controller:
        c = self.scenario.controller
        stream = self._ss["swarms"].spawn(1)[0]
        ctl = learning.make(
            c.method,
            rng=np.random.Generator(np.random.PCG64(stream)),
            agent=sid,
            decide_by_reward=c.decide_by_reward,
            **c.params,
        )
        if knowledge is not None:
            ctl.load_knowledge(knowledge)
        ctl.ethogram.episode = self.clock.index
        return ctl

    def _observe(self, sw: Swarm, s_next: int) -> None:
        ps, pa_, pr, ppc, pt, pex = sw.pending
        sw.ctl.observe(ps, pa_, pr, s_next, pc=ppc, t=pt, extra=pex)
        sw.pending = None

    def _swarm_ended(self, sw: Swarm) -> None:
        """A swarm dissolves mid-episode: its last step ends in state 17 and its partial
        ethogram is kept for this episode's record."""
        if sw.pending is not None:
            self._count(sw.pending)
            self._observe(sw, 17)
        self._ended.append(sw.ctl.end_episode())

    def _count(self, pending: list) -> None:
        self._ep_steps += 1
        self._ep_reward += pending[2]

    def _episode_end(self, index: int, start: float, end: float) -> None:
        ready = [sw for sw in self.registry.swarms.values() if sw.pending is not None]
        if ready:
            p = perceive(self, ready)
            for sw, s in zip(ready, p.s.tolist()):
                self._count(sw.pending)
                self._observe(sw, s)
        parts = self._ended + [sw.ctl.end_episode() for sw in self.registry.swarms.values()]
        self._ended = []
        rec = EpisodeRecord(
            index,
            start,
            end,
            Ethogram.concat(parts),
            self._ep_reward / self._ep_steps if self._ep_steps else math.nan,
            self._ep_steps,
        )
        self.events.emit("episode_end", end, episode=index, steps=self._ep_steps,
                         reward=self._ep_reward)
        self._ep_reward, self._ep_steps = 0.0, 0
        self.counters["episodes"] += 1
        if self.on_episode is not None:
            self.on_episode(rec)

    # -- the world tick ------------------------------------------------------------------
    def _world(self):
        every = max(1, round(0.25 / self.dt))
        k = 0
        while True:
            self._tick(self.env.now)
            if self.on_progress is not None and k % every == 0:
                self.on_progress(float(self.env.now))
            k += 1
            yield self.env.timeout(k * self.dt - self.env.now)

    def _tick(self, t: float) -> None:
        b, dt = self.bots, self.dt
        up = np.flatnonzero(b.alive & (b.support == TOWER))
        if len(up):
            f = np.clip((t - b.t0[up]) / np.maximum(b.t1[up] - b.t0[up], 1e-12), 0.0, 1.0)
            b.z[up] = b.z0[up] + (b.z1[up] - b.z0[up]) * f
        self.registry.update(t)
        lone_step(self)
        deciding = [sw for sw in self.registry.swarms.values() if not sw.busy]
        for sw in deciding:
            if sw.pending is not None:
                self._count(sw.pending)
        decide(self, deciding)
        b.energy(dt, self.weather.irradiance(t), t)
        for p, acts, eff in self.after_energy:
            reward_steps(self, p, acts, eff)
        self.after_energy = []
        self._wind(t)
        self.registry.remove_lost(t)

    def _wind(self, t: float) -> None:
        b, w = self.bots, self.scenario.wind
        if w.blow_off_chance <= 0 or not self.weather.high_winds(t):
            return
        exposed = np.flatnonzero(b.alive & (b.support == WIRE) & (b.shelter_until <= t))
        if not len(exposed):
            return
        p_tick = 1.0 - (1.0 - w.blow_off_chance) ** self.dt
        off = exposed[b.rng.random(len(exposed)) < p_tick]
        if len(off):
            self.events.emit("blown_off", t, b.x[off], b.y[off], bot=b.uid[off], swarm=b.swarm[off])
            self.counters["blown_off"] += len(off)
            b.drop(off)
            b.kill(off[b.rng.random(len(off)) < w.fall_kill_chance], "wind")

    # -- climbs --------------------------------------------------------------------------
    def climb(self, sw: Swarm, j: int) -> None:
        """Start ``sw`` walking to tower ``j`` and climbing onto its wire (busy until then)."""
        b, g, sp = self.bots, self.geometry, self.scenario.bots.speed
        m = sw.members.copy()
        walk = float(np.hypot(b.x[m] - g.tx[j], b.y[m] - g.ty[j]).max()) / sp.ground
        dur = max(walk + g.th[j] / sp.tower, 1e-9)
        self._start_vertical(sw, m, 0.0, float(g.th[j]), dur)
        b.x[m], b.y[m] = g.tx[j], g.ty[j]
        self.env.process(self._climb(sw, m, j, dur))

    def _climb(self, sw: Swarm, m: np.ndarray, j: int, dur: float):
        yield self.env.timeout(dur)
        b, g = self.bots, self.geometry
        m = m[b.alive[m] & (b.support[m] == TOWER)]
        b.support[m] = WIRE
        b.line[m] = g.tline[j]
        b.arc[m] = g.tarc[j]
        b.sync_wire(m)
        b.activity[m] = IDLE
        if sw.id in self.registry.swarms:
            sw.busy = False
            self.counters["mounts"] += 1
            self.events.emit("mount", self.env.now, g.tx[j], g.ty[j], swarm=sw.id, tower=j,
                             size=len(m))

    def descend(self, sw: Swarm) -> None:
        """Start ``sw`` letting down from its wire to the ground (busy until it lands)."""
        b = self.bots
        m = sw.members.copy()
        dur = max(float(b.z[m].max()) / self.scenario.bots.speed.tower, 1e-9)
        self._start_vertical(sw, m, None, 0.0, dur)
        self.env.process(self._descend(sw, m, dur))

    def _descend(self, sw: Swarm, m: np.ndarray, dur: float):
        yield self.env.timeout(dur)
        b = self.bots
        m = m[b.alive[m] & (b.support[m] == TOWER)]
        b.drop(m)
        b.activity[m] = IDLE
        if sw.id in self.registry.swarms:
            sw.busy = False
            self.events.emit("dismount", self.env.now, *_centre(b, m), swarm=sw.id, size=len(m))

    def _start_vertical(
        self, sw: Swarm, m: np.ndarray, z0: float | None, z1: float, dur: float
    ) -> None:
        b, now = self.bots, self.env.now
        b.z0[m] = b.z[m] if z0 is None else z0
        b.z1[m] = z1
        b.t0[m] = now
        b.t1[m] = now + dur
        b.support[m] = TOWER
        b.activity[m] = MOVE
        sw.busy = True

    # -- lightning -----------------------------------------------------------------------
    def _strike(self, x: float, y: float) -> None:
        """A strike lands: mounted swarms in the zone are forced off; bots up high are hurt."""
        b, c = self.bots, self.scenario.lightning
        r2 = c.danger_radius**2
        dismounted = self.counters["forced_dismounts"]
        near = b.alive & ((b.x - x) ** 2 + (b.y - y) ** 2 <= r2)
        forced = near & (b.support == WIRE)
        for sw in self.registry.swarms.values():
            if sw.busy:
                continue
            m = sw.members
            if (b.support[m] == WIRE).any() and (b.x[m].mean() - x) ** 2 + (
                b.y[m].mean() - y
            ) ** 2 <= r2:
                forced[m[b.support[m] == WIRE]] = True
                self.counters["forced_dismounts"] += 1
        hurt = np.flatnonzero(forced | (near & (b.support == TOWER)))
        b.drain(hurt, c.damage)
        fi = np.flatnonzero(forced)
        killed = fi[self.lightning.rng.random(len(fi)) < c.kill_chance]
        self.events.emit("strike", self.env.now, x, y, victims=len(hurt), killed=len(killed),
                         dismounted=self.counters["forced_dismounts"] - dismounted)
        b.kill(killed, "lightning")
        b.drop(fi[b.alive[fi]])

    # -- arrivals -------------------------------------------------------------------------
    def _arrivals(self, rate: float):
        """New bots arrive at Poisson times (populations change: the world is non-stationary)."""
        while True:
            yield self.env.timeout(self._arrivals_rng.exponential(1.0 / rate))
            self.bots.add(1, float(self.env.now))
