"""The PettingZoo env's ``rgb_array`` render: the replay's drawing of the live world."""

from __future__ import annotations

import numpy as np
import pytest

from ecosim.env import EnvArgumentError, parallel_env
from ecosim.replay import Viewport
from ecosim.replay.style import FRAME, swarm_colour


def _first_actions(obs):
    return {a: int(np.flatnonzero(o["action_mask"])[0]) for a, o in obs.items()}


def test_render_is_the_world_now() -> None:
    """The render is an RGB frame; a swarm's leader is drawn in its colour at its position."""
    env = parallel_env("storm", render_mode="rgb_array", max_time=30.0, seed=2)
    obs, _ = env.reset()
    for _ in range(40):
        obs, *_ = env.step(_first_actions(obs))
    img = env.render()
    assert img.shape == (FRAME["height"], FRAME["width"], 3) and img.dtype == np.uint8
    w = env.world
    b = w.bots
    v = Viewport(w.geometry.width, w.geometry.height)
    checked = 0
    alive = np.flatnonzero(b.alive)
    cs, rs = v.px(b.x[alive], b.y[alive])
    for sw in w.registry.swarms.values():
        i = sw.leader
        k = int(np.flatnonzero(alive == i)[0])
        others = np.hypot(cs - cs[k], rs - rs[k])
        if (others[np.arange(len(alive)) != k] < 9).any() or b.dormant[i]:
            continue  # another symbol drawn over it
        assert tuple(img[rs[k], cs[k]]) == swarm_colour(sw.id)
        checked += 1
    assert checked >= 1
    obs, *_ = env.step(_first_actions(obs))
    for _ in range(20):
        obs, *_ = env.step(_first_actions(obs))
    assert (env.render()[:, : FRAME["map"]] != img[:, : FRAME["map"]]).any()


def test_render_without_mode_is_none() -> None:
    """render_mode None: render() returns None; an unknown mode is refused up front."""
    env = parallel_env("storm", max_time=5.0)
    env.reset()
    assert env.render() is None
    with pytest.raises(EnvArgumentError, match="render_mode 'human' is not available"):
        parallel_env("storm", render_mode="human")
