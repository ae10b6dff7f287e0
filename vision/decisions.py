"""The tracker's decision points (§9-10, §14, §7), written once for the tracker and its env.

Every frame's motion measurement (Eq. 19-20) goes to :meth:`DecisionPoints.frame`.  Two
measurements in a row that show motion with the camera still make a decision point: the
three frames behind them give the target's direction (§9), the centroid of the last pair
gives the state (Alg. 1) and the reward (Eq. 21) of the action before.  A still camera
that sees nothing for ``lost_after_s`` after an action has lost the target (§14's
penalty, when one is set); nothing to decide on for ``search_after_s`` sends the camera
back to neutral, where the target was first found.  Episodes last a length drawn by the
§7 rule.  :class:`vision.tracker.Tracker` learns at these points in real time;
:class:`vision.env.TrackerEnv` hands them to an agent as Gymnasium steps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable
from typing import NamedTuple

import numpy as np

from learning.episodes import draw_length, episode_lengths
from vision.config import VisionConfig
from vision.devices import Devices
from vision.motion import Motion, direction
from vision.state import reward, state

__all__ = ["TRACKER_STREAMS", "Action", "Decision", "DecisionPoints", "Frame"]

#: The tracker's random streams, spawned from its seed in this order (learning.seeding):
#: the rig's devices, the §7 episode lengths of :class:`DecisionPoints`, the controller.
#: The tracker and its Gymnasium env both use them.
TRACKER_STREAMS = ("rig", "episodes", "controller")


class Action(NamedTuple):
    """An action taken at a decision point and awaiting its reward."""

    s: int
    """The state it was taken in (Alg. 1)."""
    a: Hashable
    """The action (the controller's label, or the env's index)."""
    t: float
    """When it was taken (s)."""


@dataclasses.dataclass(frozen=True, slots=True)
class Decision:
    """A decision point: where the target is, and the reward of the action before.

    Attributes:
        s: the Alg. 1 state of the centroid.
        r: its reward, Eq. 21 (or the exponential remedy).
        x: the centroid's column, inside the image.
        direction: the target's direction of motion (§9), ``RIGHT`` or ``LEFT``.
        rewarded: the action ``r`` rewards (None: none was waiting).
    """

    s: int
    r: float
    x: float
    direction: int
    rewarded: Action | None


class Frame(NamedTuple):
    """What one frame brought."""

    decision: Decision | None
    """A decision point, or None."""
    lost: Action | None
    """The action after which the target was lost (§14; only with a lost penalty)."""
    searched: bool
    """The camera was sent back to neutral to find the target."""


class DecisionPoints:
    """Decision points, lost targets, searches and episode ends of one tracker run.

    Args:
        cfg: the ``vision:`` section (its ``reward`` and ``episode`` settings).
        dev: the open devices (the servo is panned and centred through them).
        rng_episodes: the episode-length stream (§7).
    """

    def __init__(self, cfg: VisionConfig, dev: Devices, rng_episodes: np.random.Generator) -> None:
        self.dev = dev
        self.rc = cfg.reward
        e = cfg.episode
        self._lengths = episode_lengths(e.min_s, e.max_s, e.step_s)  # §7
        self._rng_episodes = rng_episodes
        self.xs: list[float] = []  # centroids of consecutive still-camera motion measurements
        self.pending: Action | None = None
        self.last_seen = self.last_decision = dev.env.now
        self.episode_end = dev.env.now

    # -- episodes (§7) ------------------------------------------------------------------
    def start_episode(self, now: float) -> None:
        """Start an episode at ``now`` (an action left without its reward is dropped)."""
        self.pending = None
        self.episode_end = now + draw_length(self._lengths, self._rng_episodes)

    def episode_over(self, now: float) -> bool:
        """Whether the episode has reached its length."""
        return now >= self.episode_end - 1e-9

    # -- frames ---------------------------------------------------------------------------
    def frame(self, now: float, m: Motion) -> Frame:
        """Take one frame's measurement: a decision point, a lost target, a search."""
        lost = None
        if m.seen:
            self.xs.append(m.x_bar)
            self.last_seen = now
        else:
            self.xs.clear()
            lost = self._lost(now, m)
        if len(self.xs) >= 2:
            return Frame(self._decide(now), None, False)
        return Frame(None, lost, self._search(now, m))

    def _lost(self, now: float, m: Motion) -> Action | None:
        p, rc = self.pending, self.rc
        if (
            p is None
            or m.camera_moving
            or rc.lost_penalty is None
            or now - max(p.t, self.last_seen) < rc.lost_after_s
        ):
            return None
        self.pending = None  # §14: the action after which the target was lost
        return p

    def _decide(self, now: float) -> Decision:
        x_ab, x_bc = self.xs[-2], self.xs[-1]
        dirn = direction(x_ab, x_bc)  # §9: three consecutive frames
        W = self.dev.W
        x = min(max(x_bc, 0.0), W - 1.0)
        s = state(x, W, dirn)  # Alg. 1
        r = reward(x, W, self.rc.kind, self.rc.k)  # Eq. 21 (or the exponential remedy)
        self.xs.clear()  # the next decision needs fresh frames from a still camera
        self.last_decision = now
        rewarded, self.pending = self.pending, None
        return Decision(s, r, x, dirn, rewarded)

    def _search(self, now: float, m: Motion) -> bool:
        servo = self.dev.servo
        if m.camera_moving or now - self.last_decision < self.rc.search_after_s:
            return False
        if servo.angle == 0.0:
            return False
        # Nothing to track for a while (the target out of view, or only its edge peeking
        # in): look where the target was first found.
        servo.neutral()
        self.dev.sync()
        self.last_decision = now
        self.xs.clear()
        return True

    # -- acting -----------------------------------------------------------------------------
    def act(self, d: Decision, action: Hashable, step_deg: float, now: float) -> None:
        """Pan ``step_deg`` in the target's direction; the action then awaits its reward."""
        servo = self.dev.servo
        servo.set_angle(servo.angle + self.dev.sign * d.direction * step_deg)
        self.dev.sync()
        self.pending = Action(d.s, action, now)
