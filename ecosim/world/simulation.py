"""One run of the ecosystem with the scenario's own learners: the world's boundary driven
by :class:`~ecosim.world.agents.Controllers`.

::

    sim = Simulation(scenario)
    sim.run(on_episode=lambda rec: print(rec.index, len(rec.ethogram), rec.mean_reward))
    sim.stats, sim.trajectory()

This is the one world loop of ``ecosim run``: advance the world to its next decision
step, replay its events to the controllers, let them act, apply the actions.  An outside
agent drives the same boundary through :func:`ecosim.env.parallel_env`.
"""

from __future__ import annotations

import gc
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import pyarrow as pa

from ecosim.scenario.schema import Scenario
from ecosim.world.agents import Controllers
from ecosim.world.batched_agents import BatchedControllers, batchable
from ecosim.world.clock import EpisodeRecord
from ecosim.world.world import COMPONENTS, World

__all__ = ["COMPONENTS", "Simulation"]


class Simulation:
    """One run of the ecosystem.

    Args:
        scenario: a validated :class:`~ecosim.scenario.schema.Scenario`.
        batched: run a built-in method as one :mod:`learning.batched` population (the
            default; identical results) instead of one controller object per swarm.

    Raises:
        learning.UnknownMethodError, learning.ParameterError: the controller section
            names an unknown method or bad parameters.

    Attributes:
        world: the :class:`~ecosim.world.world.World` (its parts are also reachable as
            attributes of the simulation: ``sim.bots``, ``sim.registry``, ...).
        controllers: the learners, one per swarm.
    """

    def __init__(self, scenario: Scenario, *, batched: bool = True) -> None:
        self.scenario = scenario
        self.world = World(scenario)
        seeds = self.world.seed_sequence("swarms")
        # the built-in methods run as one population (same results, one call per step);
        # a user's controller, or batched=False, runs one object per swarm
        self.controllers: BatchedControllers | Controllers
        if batched and batchable(scenario.controller):
            self.controllers = BatchedControllers(scenario.controller, seeds)
        else:
            self.controllers = Controllers(scenario.controller, seeds)

    def __getattr__(self, name: str) -> Any:
        if name == "world":  # not built yet
            raise AttributeError(name)
        return getattr(self.world, name)

    @property
    def rng_streams(self) -> dict[str, list[int]]:
        """Component -> spawn key of its stream (controllers: ``swarms`` key + their index)."""
        return self.world.rng_streams

    @property
    def now(self) -> float:
        """Simulated time (s)."""
        return self.world.now

    @property
    def stats(self) -> dict[str, Any]:
        """Counts so far: swarms, losses by cause, inspections, decisions, hazards."""
        return self.world.stats

    def trajectory(self) -> pa.Table:
        """The trajectory samples not yet taken (columns in docs/ecosystem.md)."""
        return self.world.trajectory()

    def take_trajectory(self) -> pa.Table:
        """Like :meth:`trajectory`, then forget the samples (for incremental writing)."""
        return self.world.take_trajectory()

    def take_trajectory_columns(self) -> dict[str, Any] | pa.Table:
        """Like :meth:`take_trajectory`, as the columns the run's writer builds the table
        from (:func:`ecosim.trajectory_table.trajectory_table`), off the simulation."""
        return self.world.take_trajectory_columns()

    def take_records(self) -> pa.Table:
        """The ``events.parquet`` rows since the last call (then forgotten)."""
        return self.world.take_records()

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
        world, ctls = self.world, self.controllers
        world.on_progress = on_progress
        world.stop_at(self.scenario.duration if until is None else float(until))
        with _start_up_frozen():
            while (batch := world.advance()) is not None:
                ctls.deliver(batch.events, on_episode)
                if len(batch):
                    world.apply(ctls.act(batch))


@contextmanager
def _start_up_frozen() -> Iterator[None]:
    """Keep the objects that exist before the loop (modules, the built world) out of the
    cyclic collector's passes while it runs: at 1,000 bots its full passes over them
    were ~13 % of the loop.  Undone after, so a discarded world is collected as usual;
    left alone when the caller froze the heap itself (we would thaw theirs too)."""
    if gc.get_freeze_count() or not gc.isenabled():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
