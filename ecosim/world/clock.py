"""The episode clock (§7): episodes last a random time, uniform over
``min, min + step, ..., max`` (default 2.0, 2.2, ..., 4.0 s), drawn from its own stream.

Swarms decide on the tick grid ``k * decision_step``; an episode's end is snapped to
that grid (decisions happen only there, so nothing is lost) and is scheduled *before*
the tick at the same instant, as App. B orders a time step: "if end of episode
reached, then report it to agents", then adjust the swarms' (s, a).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import simpy
from simpy.events import URGENT

from ecosim.scenario.schema import EpisodeRule
from learning.episodes import draw_length, episode_lengths
from learning.ethogram import Ethogram

__all__ = ["EpisodeClock", "EpisodeRecord"]


@dataclasses.dataclass
class EpisodeRecord:
    """One finished episode.

    Attributes:
        index: 0-based episode number.
        start, end: simulated times (s).
        ethogram: every swarm's rows for the episode, stacked (columns of
            ``learning.CORE_COLUMNS`` plus ``swarm``, ``leader``, ``size``, ``charge``).
        mean_reward: mean reward per decision step observed in the episode (NaN if none).
        decisions: decision steps observed in the episode.
    """

    index: int
    start: float
    end: float
    ethogram: Ethogram
    mean_reward: float
    decisions: int


class _Urgent(simpy.events.Event):
    """A timeout processed before ordinary events scheduled for the same instant."""

    def __init__(self, env: simpy.Environment, delay: float) -> None:
        super().__init__(env)
        self._ok = True
        self._value = None
        env.schedule(self, URGENT, delay)


class EpisodeClock:
    """Ends episodes at random lengths and calls ``on_end(index, start, end)``.

    Args:
        env: the simulation environment.
        rule: episode lengths.
        dt: the decision step (the grid episode ends are snapped to).
        rng: this component's generator.
        on_end: callback at each episode's end.
    """

    def __init__(
        self,
        env: simpy.Environment,
        rule: EpisodeRule,
        dt: float,
        rng: np.random.Generator,
        on_end: Callable[[int, float, float], None],
    ) -> None:
        self.env = env
        self.dt = dt
        self.rng = rng
        self.on_end = on_end
        self.lengths = episode_lengths(rule.min, rule.max, rule.step)  # §7
        self.index = 0
        self.start = 0.0
        env.process(self._run())

    def _run(self):
        start_tick = 0
        while True:
            length = draw_length(self.lengths, self.rng)
            end_tick = max(start_tick + 1, round(start_tick + length / self.dt))
            end = end_tick * self.dt
            yield _Urgent(self.env, end - self.env.now)
            self.on_end(self.index, self.start, end)
            self.index += 1
            self.start = end
            start_tick = end_tick
