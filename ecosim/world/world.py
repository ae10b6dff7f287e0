"""The ecosystem world as an environment stepped from outside: run SimPy to the next
decision step, hand out a :class:`~ecosim.world.boundary.Batch`, take actions back.

::

    world = World(scenario)
    world.stop_at(60.0)
    while (batch := world.advance()) is not None:
        ...                                   # replay batch.events; choose from batch.mask
        rewards = world.apply(actions)        # Table 5 effects, Table 6 rewards

The world never calls a controller.  Its SimPy processes: weather (clouds, gusts,
storms), lightning, EMF faults, adversaries, the world tick (App. B's time step: links
and swarms, lone bots, the decision step, energy, rewards, wind, clean-up), climbs and
descents, the episode clock, arrivals and the trajectory sampler.  The tick pauses at
the decision step without threads: it yields an event that only :meth:`World.apply`
triggers, with urgent priority at the same instant, so the tick resumes before any other
event of that instant and the order of operations is exactly that of an uninterrupted
tick.  Every component draws from its own ``numpy.random.Generator``, spawned from
``SeedSequence(scenario.seed)``; the ``swarms`` stream is left for the learners (spawned
per swarm by :class:`ecosim.world.agents.Controllers`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import filterfalse
from operator import attrgetter
from typing import Any

import numpy as np
import pyarrow as pa
import simpy
from simpy.events import URGENT

from ecosim.scenario.schema import Scenario
from ecosim.world.adversaries import Adversaries
from ecosim.world.boundary import (
    ACTION_MASKS,
    Batch,
    EpisodeEnded,
    Event,
    check_actions,
)
from ecosim.world.bots import WIRE, Bots
from ecosim.world.climbs import Climbs
from ecosim.world.clock import EpisodeClock
from ecosim.world.decisions import IS_DANGER, DecisionStep, Perception, Senses
from ecosim.world.geometry import Geometry, Towers
from ecosim.world.hazards import EmfFaults, LightningStrikes
from ecosim.world.lone import LoneBots
from ecosim.world.records import EventLog, TrajectorySampler
from ecosim.world.strike_effects import StrikeEffects
from ecosim.world.swarms import Swarm, SwarmRegistry
from ecosim.world.tables import State
from ecosim.world.weather import Weather
from learning import seeding

__all__ = ["COMPONENTS", "World"]

_ID, _BUSY = attrgetter("id"), attrgetter("busy")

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

_NO_INT = np.zeros(0, np.int64)
_ALONE = np.array([State.ALONE], np.int64)  # the next state of a swarm that ends


class World:
    """The ecosystem of one scenario, paused at each decision step.

    Args:
        scenario: a validated :class:`~ecosim.scenario.schema.Scenario`.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.dt = float(scenario.decision_step)
        self._ss = seeding.sequences(scenario.seed, COMPONENTS)
        rng = seeding.generators(self._ss)
        self.env = simpy.Environment()
        #: what happened since the last batch, in order (handed out with each batch)
        self.events: list[Event] = []
        self._parts(scenario, rng)
        self._swarm_parts(scenario)
        self.clock = EpisodeClock(
            self.env, scenario.episode, self.dt, rng["episodes"], self._episode_end
        )
        self.counters = {"decisions": 0, "time_in_danger": 0.0, "blown_off": 0, "episodes": 0}
        self._ep_reward = 0.0
        self._ep_steps = 0
        #: the decision steps in flight, by swarm id (closed into Transitions events)
        self.inflight = self.registry.inflight
        self._records(scenario)
        self._boundary()
        self.env.process(self._tick_loop())
        self._arrivals_rng = rng["arrivals"]
        if scenario.bots.arrival_rate > 0:
            self.env.process(self._arrivals(scenario.bots.arrival_rate))

    def _parts(self, scenario: Scenario, rng: dict[str, np.random.Generator]) -> None:
        """The map, the bots, the weather and the hazards (each drawing from its own stream)."""
        self.geometry = Geometry(scenario.world)
        self.towers = Towers(
            self.geometry, scenario.world.inspection_interval, rng["towers"], self.env
        )
        self.weather = Weather(
            self.env, scenario.sunlight, scenario.wind, scenario.storms, rng["weather"]
        )
        self.bots = Bots(scenario.bots, self.geometry, rng["bots"])
        self.strikes = StrikeEffects(
            self.bots, scenario.lightning, lambda: self.registry.swarms, rng["lightning"]
        )
        self.lightning = LightningStrikes(
            self.env,
            scenario.lightning,
            self.geometry,
            self.weather,
            rng["lightning"],
            self.strikes.strike,
        )
        self.emf = EmfFaults(self.env, scenario.emf, self.geometry, rng["emf"])
        self.adversaries = Adversaries(
            self.env, scenario.adversaries, self.geometry, self.bots, rng["adversaries"], self.dt
        )

    def _swarm_parts(self, scenario: Scenario) -> None:
        """Swarms, climbs, lone bots and the decision step over them."""
        self.registry = SwarmRegistry(
            self.bots,
            scenario.bots.swarm,
            scenario.bots.sensor_range,
            self.events,
            self._swarm_ended,
        )
        self.climbs = Climbs(
            self.env,
            self.bots,
            self.geometry,
            scenario.bots.speed,
            lambda sid: sid in self.registry.swarms,
        )
        self.lone = LoneBots(self.bots, scenario.bots, self.geometry, self.registry, self.dt)
        self.decisions = DecisionStep(
            Senses(
                self.bots,
                self.geometry,
                self.towers,
                self.weather,
                self.lightning,
                self.emf,
                self.adversaries,
                self.climbs,
            ),
            scenario,
            self.dt,
        )

    def _records(self, scenario: Scenario) -> None:
        """The event log every part writes to, and the trajectory sampler."""
        #: the records for pictures (events.parquet rows; see ecosim.world.records)
        self.event_log = EventLog(lambda: self.env.now, enabled=scenario.output.events)
        for part in (self.weather, self.emf, self.bots, self.adversaries, self.registry,
                     self.climbs, self.strikes, self.decisions):
            part.event_log = self.event_log
        g = self.geometry
        # the towers' last inspections before the run (t < 0; drawn by the towers stream)
        self.event_log.emit("inspection", self.towers.last, g.tx, g.ty,
                            tower=np.arange(g.n_towers))
        self.sampler = TrajectorySampler(self.env, self.bots, self.registry, self.adversaries,
                                         scenario.output.trajectory_interval)

    def _boundary(self) -> None:
        """No decision step in flight; the world stopped until :meth:`stop_at`."""
        self.on_progress: Callable[[float], Any] | None = None
        # the decision step in flight: the batch handed out and what the tick resumes with
        self._asked: Batch | None = None
        self._perceived: Perception | None = None
        self._resume: simpy.Event | None = None
        self._actions: np.ndarray = _NO_INT
        self._rewards: np.ndarray = np.zeros(0)
        self._flush = False
        self._stopped = True

    # -- the boundary ---------------------------------------------------------------------
    @property
    def now(self) -> float:
        """Simulated time (s)."""
        return float(self.env.now)

    def seed_sequence(self, component: str) -> np.random.SeedSequence:
        """The seed sequence of ``component`` (the learners spawn theirs from ``swarms``)."""
        return self._ss[component]

    @property
    def rng_streams(self) -> dict[str, list[int]]:
        """Component -> spawn key of its stream (learners: ``swarms`` key + their index)."""
        return seeding.spawn_keys(self._ss)

    def stop_at(self, until: float) -> None:
        """Let :meth:`advance` run until simulated time ``until`` (exclusive of the tick at
        ``until``; an episode ending exactly then is still delivered)."""
        if self._asked is not None:
            raise RuntimeError("apply() the actions of the batch handed out first")
        until = float(until)
        if until <= self.env.now:
            raise ValueError(f"until ({until:g}) must be after the current time ({self.env.now:g})")
        self._stopped = False
        # a normal-priority stop, as simpy.Environment.run(until=...) makes it
        stop = self.env.timeout(until - self.env.now)
        stop.callbacks.append(self._stop)

    def _stop(self, _event: simpy.Event) -> None:
        self._stopped = True

    def advance(self) -> Batch | None:
        """Run to the next decision step or episode end; ``None`` once the stop time is
        reached and every event has been handed out."""
        if self._asked is not None:
            raise RuntimeError("apply() the actions of the batch handed out first")
        step = self.env.step
        while True:
            if self._asked is not None:
                return self._asked
            if self._flush:
                self._flush = False
                return self._events_only()
            if self._stopped:
                return self._events_only() if self.events else None
            step()

    def apply(self, actions: Any) -> np.ndarray:
        """Carry out one Table 5 action per deciding swarm of the batch handed out (in its
        order); return their Table 6 rewards.

        Raises:
            IllegalActionError: an action is not in A(s) (Table 7); nothing is applied.
        """
        batch, ev = self._asked, self._resume
        if batch is None or ev is None:
            raise RuntimeError("no decision step in flight: call advance() first")
        acts = np.asarray(actions, np.int64)
        check_actions(batch, acts)
        self._actions = acts
        ev._ok, ev._value = True, None
        self.env.schedule(ev, URGENT)  # resumes the tick before anything else at this instant
        step = self.env.step
        while self._asked is not None:
            step()
        return self._rewards

    def _events_only(self) -> Batch:
        return Batch(
            float(self.env.now), self.take_events(), _NO_INT, _NO_INT, _NO_INT,
            np.zeros((0, 12), np.int8), _NO_INT, np.zeros(0),
        )

    def take_events(self) -> list[Event]:
        """Hand out (and forget) the events so far: for tools and tests that move the
        world by hand (``world.registry.update(t)``) instead of through :meth:`advance`."""
        events = self.events[:]
        self.events.clear()  # the registry appends to this very list
        return events

    # -- the world tick -------------------------------------------------------------------
    def _tick_loop(self):
        every = max(1, round(0.25 / self.dt))
        k = 0
        while True:
            t = self.env.now
            self.climbs.lift(t)
            self.registry.update(t)
            self.lone.step(t)
            deciding = list(filterfalse(_BUSY, self.registry.swarms.values()))
            if deciding:
                self._begin(deciding, t)
                yield self._resume
                self._finish(t)
            else:
                self.bots.energy(self.dt, self.weather.irradiance(t), t)
            self._wind(t)
            self.registry.remove_lost(t)
            if self.on_progress is not None and k % every == 0:
                self.on_progress(float(t))
            k += 1
            yield self.env.timeout(k * self.dt - self.env.now)

    def _begin(self, deciding: list[Swarm], t: float) -> None:
        """Perceive the deciding swarms, close their steps in flight, hand out the batch."""
        ids = np.fromiter(map(_ID, deciding), np.int64, len(deciding))
        self.inflight.fit(int(ids.max()) + 1)
        closing = self.inflight.has.take(ids)
        shut = ids[closing]
        self._count(shut)
        p = self.decisions.perceive(deciding, t, ids)
        if len(shut):
            self._close(shut, p.s[closing])
        self._perceived = p
        self._resume = simpy.Event(self.env)
        self._asked = Batch(
            float(t),
            self.take_events(),
            ids,
            p.s,
            p.pc,
            ACTION_MASKS.take(p.s, axis=0),  # rows by take: cheaper than by indexing
            p.size,
            p.charge,
        )

    def _finish(self, t: float) -> None:
        """The rest of the tick once the actions are in: effects, energy, rewards."""
        p, batch, acts, dt, b = self._perceived, self._asked, self._actions, self.dt, self.bots
        if p is None or batch is None:  # set together by _begin
            raise RuntimeError("no decision step in flight")
        k = len(acts)
        ids = batch.swarms
        self.inflight.open(ids, p.s, acts, p.pc, t, b.uid.take(p.leaders), p.size, p.charge)
        self.sampler.decided(ids, p.s, acts)
        effective = self.decisions.apply(p, acts, t)
        self.counters["decisions"] += k
        self.counters["time_in_danger"] += np.count_nonzero(IS_DANGER.take(p.pc)) * dt
        # energy is spent before the rewards: they use the charge after the step
        b.energy(dt, self.weather.irradiance(t), t)
        r = self.decisions.rewards(p, acts, effective)
        self.inflight.r[ids] = r
        self._rewards = r
        self._asked = self._perceived = self._resume = None

    def _count(self, ids: np.ndarray) -> None:
        """The steps in flight of swarms ``ids`` are observed: count them (in order)."""
        if len(ids):  # added one by one, in order (a cumulative sum is sequential)
            r = self.inflight.r[ids]
            r[0] += self._ep_reward
            self._ep_reward = float(r.cumsum()[-1])
        self._ep_steps += len(ids)

    def _close(self, ids: np.ndarray, s_next: np.ndarray) -> None:
        self.events.append(self.inflight.close(ids, s_next))

    def _swarm_ended(self, sw: Swarm) -> None:
        """A swarm ceases to exist: its step in flight ends in state 17."""
        has = self.inflight.has
        if sw.id < len(has) and has[sw.id]:
            ids = np.array([sw.id], np.int64)
            self._count(ids)
            self._close(ids, _ALONE)

    def _episode_end(self, index: int, start: float, end: float) -> None:
        inflight, swarms = self.inflight, self.registry.swarms
        ids = np.fromiter(swarms, np.int64, len(swarms))
        inflight.fit(int(ids.max()) + 1 if len(ids) else 0)
        ready = ids[inflight.has[ids]]
        if len(ready):
            p = self.decisions.perceive([swarms[i] for i in ready.tolist()], self.env.now, ready)
            self._count(ready)
            self._close(ready, p.s)
        mean = self._ep_reward / self._ep_steps if self._ep_steps else math.nan
        self.events.append(EpisodeEnded(index, start, end, mean, self._ep_steps))
        self.event_log.emit("episode_end", end, episode=index, steps=self._ep_steps,
                            reward=self._ep_reward)
        self._ep_reward, self._ep_steps = 0.0, 0
        self.counters["episodes"] += 1
        self._flush = True

    def _wind(self, t: float) -> None:
        b, w = self.bots, self.scenario.wind
        if w.blow_off_chance <= 0 or not self.weather.high_winds(t):
            return
        exposed = (b.alive & (b.support == WIRE) & (b.shelter_until <= t)).nonzero()[0]
        if not len(exposed):
            return
        p_tick = 1.0 - (1.0 - w.blow_off_chance) ** self.dt
        off = exposed[b.rng.random(len(exposed)) < p_tick]
        if len(off):
            self.event_log.emit("blown_off", t, b.x[off], b.y[off], bot=b.uid[off],
                                swarm=b.swarm[off])
            self.counters["blown_off"] += len(off)
            b.drop(off)
            b.kill(off[b.rng.random(len(off)) < w.fall_kill_chance], "wind")

    # -- arrivals -------------------------------------------------------------------------
    def _arrivals(self, rate: float):
        """New bots arrive at Poisson times (populations change: the world is non-stationary)."""
        while True:
            yield self.env.timeout(self._arrivals_rng.exponential(1.0 / rate))
            self.bots.add(1, float(self.env.now))

    # -- counts and records ---------------------------------------------------------------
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
            "mounts": self.climbs.mounts,
            "forced_dismounts": self.strikes.forced_dismounts,
            "blown_off": self.counters["blown_off"],
            "storms": self.weather.storms,
            "lightning_strikes": self.lightning.strikes,
            "emf_faults": self.emf.faults,
            "emf_reported": self.emf.reports,
            "adversary_attacks": self.adversaries.attacks,
            "episodes": self.counters["episodes"],
        }

    def trajectory(self) -> pa.Table:
        """The samples not yet taken (long format; the columns are in docs/ecosystem.md)."""
        return self.sampler.peek()

    def take_trajectory(self) -> pa.Table:
        """Like :meth:`trajectory`, then forget the samples (for incremental writing)."""
        return self.sampler.take()

    def take_trajectory_columns(self) -> dict[str, Any] | pa.Table:
        """Like :meth:`take_trajectory`, as the columns the writer builds the table from
        (:func:`ecosim.trajectory_table.trajectory_table`)."""
        return self.sampler.take_columns()

    def take_records(self) -> pa.Table:
        """The ``events.parquet`` rows recorded since the last call, then forget them."""
        return self.event_log.take()
