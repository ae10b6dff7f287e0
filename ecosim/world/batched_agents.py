"""Our own learners on the decision boundary, batched: one population for all swarms.

:class:`BatchedControllers` is :class:`~ecosim.world.agents.Controllers` with the
per-swarm controller objects replaced by one :class:`learning.batched.Population` of
the scenario's method (a slot per swarm): a decision step is one ``act`` for every
deciding swarm, each ``Transitions`` event (the steps the world closed together) one
``observe``, an episode's end one ``end`` that expands every swarm's ethogram rows at once
(a swarm that ended during the episode is retired: its rows wait for that one expansion,
first, as the per-object path concatenates them).  Rare events (formation, join, leave,
end) touch one slot each.  The results are those of the per-object path exactly: each slot
draws from the stream its controller would have had
(spawned from the ``swarms`` seed sequence in the order swarms form), and the golden
test and ``tests/ecosim/test_batched_world.py`` hold both paths to the same ethograms.

Controllers a user brings, and a replaced ``make_controller``, keep the per-object path.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from ecosim.scenario.schema import ControllerSpec
from ecosim.world.agents import _ACTION_SETS, Controllers
from ecosim.world.boundary import (
    Batch, Ended, EpisodeEnded, Event, Formed, Joined, Left, Transition, Transitions,
)
from ecosim.world.clock import EpisodeRecord
from learning.batched import make_population, population_names

__all__ = ["BatchedControllers", "batchable"]


def batchable(cfg: ControllerSpec) -> bool:
    """Whether the scenario's method has a batched population."""
    return cfg.method in population_names()


class BatchedControllers(Controllers):
    """The scenario's learning method as one population, a slot per swarm.

    Attributes:
        population: the :class:`learning.batched.Population`.
        slots: swarm id -> slot, for the swarms that exist (in the order they formed).
        controllers: swarm id -> a :class:`learning.batched.SlotView` of its knowledge
            (``view.p[(s, a)]``), or the per-object controllers once ``make_controller``
            has been replaced.
    """

    def __init__(self, cfg: ControllerSpec, seeds: np.random.SeedSequence) -> None:
        super().__init__(cfg, seeds)
        self._per_object = self._make  # the per-object factory, until replaced
        self.population = make_population(
            cfg.method, _ACTION_SETS, decide_by_reward=cfg.decide_by_reward, **cfg.params
        )
        self.slots: dict[int, int] = {}
        self._slot_of = np.full(64, -1, np.int64)  # swarm id -> slot (vectorised lookup)

    @property
    def _batched(self) -> bool:
        return self.make_controller == self._per_object

    @property
    def controllers(self) -> dict[int, Any]:
        if not self._batched:
            return self._objects
        return {sid: self.population.view(sl) for sid, sl in self.slots.items()}

    @controllers.setter
    def controllers(self, value: dict[int, Any]) -> None:
        self._objects = value

    def act(self, batch: Batch) -> np.ndarray:
        """One Table 5 action per deciding swarm of ``batch``: one population call."""
        if not self._batched:
            return super().act(batch)
        pop = self.population
        s = pop.encode(batch.s)
        k = pop.act(self._slot_of.take(batch.swarms), s)
        return pop.labels(s, k)

    def deliver(
        self, events: Iterable[Event], on_episode: Callable[[EpisodeRecord], Any] | None = None
    ) -> list[EpisodeRecord]:
        """Replay ``events`` in order: runs of transitions are observed in one call, and an
        episode's ethogram is expanded once, for the swarms that ended during it and the
        live ones together."""
        if not self._batched:
            return super().deliver(events, on_episode)
        done: list[EpisodeRecord] = []
        run: list = []  # consecutive Transitions, or consecutive Formed: one call for them
        for ev in events:
            # type(ev) is X, not a variable holding type(ev): mypy narrows the former
            if run and type(ev) is not type(run[0]):  # every earlier event is handled first
                self._run(run)
                run = []
            if type(ev) is Transition or type(ev) is Formed:
                run.append(ev)
            elif type(ev) is Transitions:
                self._observe_arrays(ev)
            elif type(ev) is Joined:
                self._joined(ev)
            elif type(ev) is Left:
                self._left(ev)
            elif type(ev) is Ended:
                self._swarm_ended(ev)
            elif type(ev) is EpisodeEnded:
                eth = self.population.end(list(self.slots.values()))
                self._episode_ended(ev, [eth], done, on_episode)
        if run:
            self._run(run)
        return done

    def _run(self, run: list) -> None:
        if type(run[0]) is Formed:
            self._formed(run)
        else:
            self._observe(run)

    def _formed(self, run: list[Formed]) -> None:
        """Swarms formed one after another: a slot each (drawing from the next children, in
        turn), whose learner starts from the knowledge its leader carries."""
        pop, carried = self.population, self._carried
        sids = [ev.swarm for ev in run]
        slots = pop.alloc_many(self.children.take(len(run)), sids, episode=self.episode)
        self._bind(sids, slots)
        if not carried:  # nobody carries anything (as when the first swarms form)
            return
        for ev, sl in zip(run, slots, strict=True):
            knowledge = carried.get(ev.leader)
            if knowledge is not None:
                pop.load_knowledge(sl, knowledge)
            for u in ev.members:
                carried.pop(u, None)

    def _joined(self, ev: Joined) -> None:
        carried = self._carried
        if ev.leader in ev.newcomers and carried.get(ev.leader) is not None:
            self.population.load_knowledge(self.slots[ev.swarm], carried[ev.leader])
        for u in ev.newcomers:
            carried.pop(u, None)

    def _left(self, ev: Left) -> None:
        if ev.leavers:
            self._carry(self.population.knowledge(self.slots[ev.swarm]), ev.leavers)

    def _swarm_ended(self, ev: Ended) -> None:
        """The swarm's controller ends its episode now; its rows wait for the episode's."""
        pop = self.population
        sl = self.slots.pop(ev.swarm)
        self._slot_of[ev.swarm] = -1
        pop.retire(sl)
        if ev.absorbed_by is None and ev.members:
            self._carry(pop.knowledge(sl), ev.members)

    def _bind(self, sids: list[int], slots: list[int]) -> None:
        self.slots.update(zip(sids, slots, strict=True))
        n, top = len(self._slot_of), max(sids)
        if top >= n:
            while top >= n:
                n = max(2 * n, top + 1)
            grown = np.full(n, -1, np.int64)
            grown[: len(self._slot_of)] = self._slot_of
            self._slot_of = grown
        self._slot_of[sids] = slots

    def _observe_arrays(self, tr: Transitions) -> None:
        pop = self.population
        pop.observe(
            self._slot_of.take(tr.swarm), tr.r, pop.encode(tr.s_next), pc=tr.pc, t=tr.t,
            extra={"swarm": tr.swarm, "leader": tr.leader, "size": tr.size, "charge": tr.charge},
        )

    def _observe(self, run: list[Transition]) -> None:
        n = len(run)
        pop = self.population
        sw = np.fromiter((e.swarm for e in run), np.int64, n)
        pop.observe(
            self._slot_of[sw],
            np.fromiter((e.r for e in run), float, n),
            pop.encode(np.fromiter((e.s_next for e in run), np.int64, n)),
            pc=np.fromiter((e.pc for e in run), np.int64, n),
            t=np.fromiter((e.t for e in run), float, n),
            extra={
                "swarm": sw,
                "leader": np.fromiter((e.extra["leader"] for e in run), np.int64, n),
                "size": np.fromiter((e.extra["size"] for e in run), np.int64, n),
                "charge": np.fromiter((e.extra["charge"] for e in run), float, n),
            },
        )
