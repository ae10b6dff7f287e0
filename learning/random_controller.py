"""The uniform-random controller: the baseline every learning method must beat."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.controller import LastAct, Params, StepController, offered, recall, register
from learning.ethogram import Ethogram

__all__ = ["RandomController"]


@dataclasses.dataclass(frozen=True)
class RandomParams(Params):
    """The random controller has no hyperparameters."""


@register
class RandomController(StepController):
    """Chooses uniformly among A(s); learns nothing. ``p`` is the choice probability."""

    name = "random"
    Params = RandomParams
    knowledge_fields = ()

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._last: LastAct | None = None

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        actions = offered(state, actions)
        if not explore:
            return actions[0]  # no estimation policy: the first action, deterministically
        i = int(self.rng.integers(len(actions)))
        self._last = LastAct(state, actions, i)
        return actions[i]

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        actions, i, _ = recall(self._last, state, action, extend=True)
        k = len(actions)
        self.ethogram.record(
            t, state, pc, actions, i, (1.0 / k,) * k, None, reward,
            math.nan, extra,
        )
        self._last = None

    def end_episode(self) -> Ethogram:
        return self.ethogram.finish()
