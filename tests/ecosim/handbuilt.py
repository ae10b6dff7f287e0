"""Small hand-built worlds for the world tests: no hazards or drains unless asked."""

from __future__ import annotations

from typing import Any

import numpy as np

from ecosim.scenario.schema import Scenario
from learning.controller import LastAct
from learning.random_controller import RandomController


def quiet_scenario(n: int, *, seed: int, method: str = "random",
                   bots: dict[str, Any] | None = None, **over: Any) -> Scenario:
    """``n`` bots at noon under a clear sky: no storms, EMF, wind, adversaries or drain.

    ``bots`` entries and other sections in ``over`` are merged into the defaults
    (a dict merges one level deep; anything else replaces).
    """
    d: dict[str, Any] = {
        "seed": seed,
        "duration": 10.0,
        "adversaries": [],
        "bots": {
            "count": n,
            "initial_charge": 0.8,
            "initial_charge_spread": 0.0,
            "idle_drain": 0.0,
            "move_drain": 0.0,
            "swarm": {"min_size": 2, "max_size": 8},
            **(bots or {}),
        },
        "storms": {"rate": 0.0},
        "emf": {"fault_rate": 0.0},
        "wind": {"gust_rate": 0.0, "mean": 0.0},
        "sunlight": {"start_phase": 0.5, "cloud_mean": 0.0, "cloud_change_rate": 0.0},
        "controller": {"method": method},
        "output": {"trajectory_interval": 0.0},
    }
    for k, v in over.items():
        d[k] = {**d[k], **v} if isinstance(v, dict) and isinstance(d.get(k), dict) else v
    return Scenario.model_validate(d)


class Always(RandomController):
    """Chooses one action whenever A(s) offers it (else the first of A(s))."""

    def __init__(self, action: int, agent: int = 0) -> None:
        super().__init__(rng=np.random.default_rng(0), agent=agent)
        self.want = action

    def act(self, state, actions, *, explore=True):
        actions = tuple(actions)
        i = actions.index(self.want) if self.want in actions else 0
        self._last = LastAct(state, actions, i)
        return actions[i]
