"""vision.decisions on real devices (emulated servo on a pty) and hand-made measurements:
decision points (Alg. 1, Eq. 21), the pan, §14's lost target, the search, §7 episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision.config import parse_vision
from vision.decisions import Action, DecisionPoints
from vision.devices import open_devices
from vision.motion import Motion
from vision.state import LEFT, RIGHT

SEEN = {"count": 400, "fraction": 0.004, "y_bar": 100.0, "camera_moving": False, "seen": True}
NOTHING = Motion(0, 0.0, math.nan, math.nan, False, False)
MOVING = Motion(90_000, 0.9, 170.0, 140.0, True, False)


def _seen(x: float) -> Motion:
    return Motion(x_bar=x, **SEEN)


@pytest.fixture
def points():
    cfg = parse_vision({"reward": {"lost_penalty": 0.5, "lost_after_s": 0.3,
                                   "search_after_s": 1.0}})
    dev = open_devices(cfg, faster_than_real_time=True, rng=np.random.default_rng(0))
    yield DecisionPoints(cfg, dev, np.random.default_rng(7))
    dev.close()


def test_two_measurements_in_a_row_make_a_decision_point(points) -> None:
    """x = 200 then 210 (W = 352): moving right in the right half, Alg. 1 s = 210 - 176,
    Eq. 21 r = 1 - 34/176; one measurement alone, or a gap, is no decision."""
    assert points.frame(0.0, _seen(200.0)).decision is None
    d = points.frame(1 / 30, _seen(210.0)).decision
    assert (d.s, d.x, d.direction, d.rewarded) == (34, 210.0, RIGHT, None)
    assert d.r == pytest.approx(1 - 34 / 176)
    assert points.xs == [] and points.last_decision == 1 / 30
    points.frame(2 / 30, _seen(100.0))
    points.frame(3 / 30, NOTHING)
    assert points.frame(4 / 30, _seen(95.0)).decision is None  # the gap broke the run
    d = points.frame(5 / 30, _seen(90.0)).decision
    assert (d.s, d.direction) == (176 - 90, LEFT)  # Alg. 1: s = W/2 - x, moving left


def test_the_pan_follows_the_target_and_its_reward_comes_at_the_next_point(points) -> None:
    """act pans step_deg in the target's direction; the next decision rewards that action."""
    points.frame(0.0, _seen(200.0))
    d = points.frame(0.1, _seen(190.0)).decision  # moving left
    points.act(d, "four", 4.0, 0.1)
    assert points.dev.servo.angle == -4.0 and points.pending == Action(d.s, "four", 0.1)
    points.frame(0.2, _seen(180.0))
    nxt = points.frame(0.3, _seen(181.0)).decision
    assert nxt.rewarded == Action(d.s, "four", 0.1) and points.pending is None


def test_a_still_camera_that_sees_nothing_loses_the_target_and_then_searches(points) -> None:
    """§14: nothing seen for lost_after_s after the action (0.3 s) loses it, once; with no
    decision for search_after_s (1 s) the camera goes back to neutral.  A moving camera
    does neither."""
    points.frame(0.0, _seen(300.0))
    d = points.frame(0.1, _seen(310.0)).decision
    points.act(d, 8, 8.0, 0.1)
    assert points.frame(0.35, NOTHING) == (None, None, False)
    assert points.frame(0.4, MOVING) == (None, None, False)
    assert points.frame(0.4, NOTHING).lost == Action(d.s, 8, 0.1)
    assert points.frame(0.5, NOTHING).lost is None  # lost once
    assert points.frame(1.0, NOTHING).searched is False  # 0.9 s since the decision
    assert points.frame(1.15, MOVING).searched is False
    assert points.dev.servo.angle == 8.0
    assert points.frame(1.2, NOTHING).searched is True
    assert points.dev.servo.angle == 0.0 and points.last_decision == 1.2
    assert points.frame(2.5, NOTHING).searched is False  # already at neutral


def test_episode_lengths_follow_the_section_7_grid(points) -> None:
    """Episodes last 2, 2.2, ..., 4 s (one draw of the episode stream each); an action left
    without its reward at the boundary is dropped."""
    rng = np.random.default_rng(7)
    lengths = []
    for k in range(50):
        points.pending = Action(1, 0, float(k))
        points.start_episode(float(k))
        assert points.pending is None
        lengths.append(points.episode_end - k)
        expected = 2.0 + 0.2 * int(rng.integers(11))
        assert lengths[-1] == pytest.approx(expected, abs=1e-12)
        assert not points.episode_over(points.episode_end - 0.01)
        assert points.episode_over(points.episode_end)
    assert min(lengths) == pytest.approx(2.0) and max(lengths) == pytest.approx(4.0)
