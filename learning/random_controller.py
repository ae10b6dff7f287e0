"""The uniform-random controller: the baseline every learning method must beat."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from learning.controller import Controller, LastAct, Params, recall, register
from learning.errors import NoActionError
from learning.ethogram import Ethogram

__all__ = ["RandomController"]


@dataclasses.dataclass(frozen=True)
class RandomParams(Params):
    """The random controller has no hyperparameters."""


@register
class RandomController(Controller):
    """Chooses uniformly among A(s); learns nothing. ``p`` is the choice probability."""

    name = "random"
    Params = RandomParams
    knowledge_fields = ()

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._last: LastAct | None = None

    def act(self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True) -> Hashable:
        actions = tuple(actions)
        if not actions:
            raise NoActionError(f"no actions available in state {state!r}")
        if not explore:
            return actions[0]  # no estimation policy: the first action, deterministically
        i = int(self.rng.integers(len(actions)))
        self._last = LastAct(state, actions, i)
        return actions[i]

    def observe(
        self,
        state: Hashable,
        action: Hashable,
        reward: float,
        next_state: Hashable,
        *,
        pc: Hashable | None = None,
        t: float | None = None,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        actions, i, _ = recall(self._last, state, action, extend=True)
        k = len(actions)
        self.ethogram.record(
            t, state, pc, actions, i, (1.0 / k,) * k, None, reward,
            math.nan, extra,
        )
        self._last = None

    def end_episode(self) -> Ethogram:
        return self.ethogram.finish()
