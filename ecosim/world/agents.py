"""Our own learners on the decision boundary: one Controller per swarm, and the knowledge
that travels with bots (App. A).

:class:`Controllers` is the driver :class:`ecosim.world.Simulation` (``ecosim run``)
puts on the world's boundary; any driver that wants our controllers (the equality test
drives :func:`ecosim.env.parallel_env` with one) uses it the same way::

    ctls = Controllers(scenario.controller, world.seed_sequence("swarms"))
    for record in ctls.deliver(batch.events): ...      # observe, form, end episodes
    actions = ctls.act(batch)                          # one act per deciding swarm

It replays the world's events in order: a Transition (or each row of a Transitions) is
``observe``, Formed makes a
controller (its stream spawned in turn from the ``swarms`` seed sequence) that starts
from the knowledge the leader carries, Joined takes on what a newcomer leader brings,
Left and Ended hand copies of the swarm's knowledge to the bots that go, EpisodeEnded
ends every learner's episode and yields the episode's stacked ethogram.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import Any

import numpy as np

import learning
from ecosim.scenario.schema import ControllerSpec
from ecosim.world import tables as T
from ecosim.world.boundary import (
    Batch, Ended, EpisodeEnded, Event, Formed, Joined, Left, Transition, Transitions,
)
from ecosim.world.clock import EpisodeRecord
from learning import seeding
from learning.ethogram import Ethogram

__all__ = ["Controllers"]

# Table 3 as the controllers take it (state -> its actions)
_ACTION_SETS: dict[Hashable, Sequence[Hashable]] = {s: a for s, a in T.ACTION_SETS.items()}


class Controllers:
    """The scenario's learning method, one instance per swarm.

    Args:
        cfg: the scenario's ``controller`` section.
        seeds: the ``swarms`` seed sequence; each new controller's generator is spawned
            from it in the order swarms form.

    Raises:
        learning.UnknownMethodError, learning.ParameterError: bad method or parameters
            (checked here, before anything runs).

    Attributes:
        make_controller: ``make_controller(swarm_id, knowledge_or_None)`` -> Controller
            (replace it to put other controllers on the swarms).
        controllers: swarm id -> its controller, for the swarms that exist.
    """

    def __init__(self, cfg: ControllerSpec, seeds: np.random.SeedSequence) -> None:
        self.cfg = cfg
        self.seeds = seeds
        self.children = seeding.Children(seeds)  # one stream per controller, in turn
        learning.make(
            cfg.method, rng=np.random.default_rng(0), decide_by_reward=cfg.decide_by_reward,
            **cfg.params,
        )  # fail before anything runs
        self.make_controller: Callable[[int, Any], learning.Controller] = self._make
        self.controllers: dict[int, learning.Controller] = {}
        self.episode = 0
        self._carried: dict[int, Any] = {}  # bot uid -> the knowledge it carries
        self._ended: list[Ethogram] = []

    def _make(self, sid: int, knowledge: Any) -> learning.Controller:
        c = self.cfg
        ctl = learning.make(
            c.method,
            rng=self.children.next(),  # spawn key: swarms key + (k,), k-th swarm formed
            agent=sid,
            decide_by_reward=c.decide_by_reward,
            **c.params,
        )
        if knowledge is not None:
            ctl.load_knowledge(knowledge)
        ctl.ethogram.episode = self.episode
        return ctl

    def act(self, batch: Batch) -> np.ndarray:
        """One action from A(s) per deciding swarm of ``batch`` (in its order)."""
        ctl, sets = self.controllers, _ACTION_SETS
        return np.array(
            [ctl[sid].act(s, sets[s]) for sid, s in zip(batch.swarms.tolist(), batch.s.tolist())],
            np.int64,
        )

    def deliver(
        self, events: Iterable[Event], on_episode: Callable[[EpisodeRecord], Any] | None = None
    ) -> list[EpisodeRecord]:
        """Replay ``events`` in order; the episodes that ended, each also passed to
        ``on_episode`` as soon as it is complete."""
        done: list[EpisodeRecord] = []
        ctl = self.controllers
        for ev in events:
            if type(ev) is Transitions:
                for tr in ev.rows():
                    ctl[tr.swarm].observe(tr.s, tr.a, tr.r, tr.s_next, pc=tr.pc, t=tr.t,
                                          extra=tr.extra)
            elif type(ev) is Transition:
                ctl[ev.swarm].observe(ev.s, ev.a, ev.r, ev.s_next, pc=ev.pc, t=ev.t, extra=ev.extra)
            elif type(ev) is EpisodeEnded:
                self._episode_ended(ev, [c.end_episode() for c in ctl.values()], done, on_episode)
            else:
                self._membership(ev)
        return done

    def _membership(self, ev: Event) -> None:
        """A swarm formed, gained or lost bots, or ended: its knowledge moves (App. A)."""
        ctl, carried = self.controllers, self._carried
        if type(ev) is Formed:
            ctl[ev.swarm] = self.make_controller(ev.swarm, carried.get(ev.leader))
            for u in ev.members:
                carried.pop(u, None)
        elif type(ev) is Joined:
            if ev.leader in ev.newcomers and carried.get(ev.leader) is not None:
                ctl[ev.swarm].load_knowledge(carried[ev.leader])
            for u in ev.newcomers:
                carried.pop(u, None)
        elif type(ev) is Left:
            if ev.leavers:
                self._carry(ctl[ev.swarm].knowledge(), ev.leavers)
        elif type(ev) is Ended:
            c = ctl.pop(ev.swarm)
            self._ended.append(c.end_episode())
            if ev.absorbed_by is None and ev.members:
                self._carry(c.knowledge(), ev.members)

    def _carry(self, knowledge: Any, uids: Iterable[int]) -> None:
        """The bots ``uids`` each carry ``knowledge`` (one snapshot shared, never changed)."""
        for u in uids:
            self._carried[u] = knowledge

    def _episode_ended(self, ev: EpisodeEnded, parts: list[Ethogram], done: list,
                       on_episode: Callable[[EpisodeRecord], Any] | None) -> None:
        """The episode's record: the ended swarms' ethograms, then the live ones'."""
        parts = [*self._ended, *parts]
        self._ended = []
        rec = EpisodeRecord(
            ev.index, ev.start, ev.end, Ethogram.concat(parts), ev.mean_reward, ev.decisions,
        )
        self.episode = ev.index + 1
        done.append(rec)
        if on_episode is not None:
            on_episode(rec)
