"""The tracker as a Gymnasium Env: importing this module registers ``"ecosim/Tracker-v0"``.

::

    import gymnasium, vision.env
    env = gymnasium.make("ecosim/Tracker-v0", camera="synthetic", servo="emulated",
                         faster_than_real_time=True, render_mode="rgb_array")
    s, info = env.reset(seed=0)
    s, r, terminated, truncated, info = env.step(env.action_space.sample())

It runs the tracker's own parts (:mod:`vision.devices`: camera, servo, motion detector)
frame by frame on a SimPy clock, through the tracker's own decision points
(:mod:`vision.decisions`), and stops at each (§9-10): two motion measurements in a row
with the camera still.  Then

* the **observation** is the Alg. 1 state of the centroid, ``Discrete(W + 1)``: states
  ``0 ... W - 1``, and ``W`` for "no target" (nothing tracked yet in the episode, or the
  target lost, §14);
* the **reward** of the previous action is Eq. 21 (or the exponential remedy, or
  ``-lost_penalty`` when the target is lost, as configured);
* the **action** is an index into the pan step sizes ``actions_deg`` (``Discrete``); the
  direction of the pan comes from the target's motion (§9).  An action in the "no target"
  state pans nothing (the tracker waits, and looks back to the centre after
  ``search_after_s``, as the tracker does).

An episode is one of the tracker's episodes (2-4 s in 200 ms steps, drawn from the
``episodes`` stream); at its end the step returns ``truncated=True``.  ``terminated`` is
never set: tracking has no terminal state.  With ``faster_than_real_time=True`` time is
simulated (synthetic or file camera, emulated servo); with a real camera and servo the
same env runs on ``simpy.rt.RealtimeEnvironment``, tied to the wall clock.
``render_mode="rgb_array"`` returns the last camera frame (RGB) with the centroid and
the direction drawn on it (:func:`vision.draw.draw_tracking`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, cast

import cv2
import gymnasium
import numpy as np
import simpy.rt
from gymnasium import spaces

from learning import seeding
from vision.config import VisionConfig, parse_vision
from vision.decisions import TRACKER_STREAMS, Decision, DecisionPoints, Frame
from vision.devices import Devices, open_devices
from vision.draw import draw_tracking
from vision.errors import ConfigError, VisionError
from vision.motion import Motion

__all__ = ["ENV_ID", "TrackerEnv"]

ENV_ID = "ecosim/Tracker-v0"


class TrackerEnv(gymnasium.Env):
    """The monocular tracker of §8-10 as a Gymnasium Env (see the module).

    Args:
        camera: ``synthetic``, ``file:PATH`` or ``device:N``.
        servo: ``emulated`` or a serial port / pyserial URL of a real controller.
        faster_than_real_time: simulated time (needs a synthetic or file camera and the
            emulated servo); False ties the env to the wall clock.
        render_mode: None or ``"rgb_array"``.
        config: the tracker's settings: a ``vision:`` mapping, a
            :class:`~vision.config.VisionConfig`, or a scenario file with a ``vision:``
            section (default: the tracker defaults, as scenarios/metronome.yaml).

    Raises:
        ConfigError: an unknown camera or a bad setting (one message naming the key).
        VisionError: faster than real time with a real camera or servo.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        camera: str = "synthetic",
        servo: str = "emulated",
        faster_than_real_time: bool = True,
        render_mode: str | None = None,
        config: dict[str, Any] | VisionConfig | str | Path | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ConfigError([f"render_mode must be None or 'rgb_array' (got {render_mode!r})"])
        section = _section(config)
        section = {**section, "camera": {**section.get("camera", {}), "source": camera},
                   "servo": {**section.get("servo", {}), "port": servo}}
        self.cfg = parse_vision(section)
        self.ftrt = bool(faster_than_real_time)
        self.render_mode = render_mode
        self.actions = tuple(float(a) for a in self.cfg.actions_deg)
        self._dev: Devices | None = None
        self._open(0)
        self.W = self._devices().W
        self.LOST = self.W
        self.observation_space = spaces.Discrete(self.W + 1)
        self.action_space = spaces.Discrete(len(self.actions))
        self.metadata = {**self.metadata, "render_fps": int(round(self.cfg.camera.fps))}

    # -- devices and clock --------------------------------------------------------------
    def _devices(self) -> Devices:
        """The open devices (``reset`` opens them again after ``close``)."""
        if self._dev is None:
            raise RuntimeError("the env is closed: call reset() first")
        return self._dev

    def _open(self, seed: int) -> None:
        """(Re)open the devices with every stream spawned from ``seed`` (as the tracker)."""
        if self._dev is not None:
            self._close_devices()
        rng = seeding.streams(seed, TRACKER_STREAMS)
        self._dev = d = open_devices(self.cfg, faster_than_real_time=self.ftrt, rng=rng["rig"])
        self._points = DecisionPoints(self.cfg, d, rng["episodes"])
        self._period = 1.0 / d.camera.fps
        self._prev = d.camera.read(d.env.now)
        self._frame = self._prev
        self._m: Motion | None = None
        self._s: int  # the last decision point's state, set by reset()
        self._decision: Decision | None = None  # the decision point the next action acts on
        self._dir = 0
        self._x = math.nan
        self._episode = -1
        if not self.ftrt:  # a real-time clock
            cast(simpy.rt.RealtimeEnvironment, d.env).sync()

    def _close_devices(self) -> None:
        d, self._dev = self._dev, None
        if d is None:
            return
        try:
            d.servo.neutral()
        except VisionError:
            pass
        d.close()

    def _tick(self) -> Frame:
        """One frame: wait for it (simulated or wall clock), measure motion (Eq. 19-20)."""
        d = self._devices()
        env = d.env
        env.run(until=env.now + self._period)
        frame = d.camera.read(env.now)
        self._m = m = d.detector.measure(self._prev, frame)
        self._prev = self._frame = frame
        return self._points.frame(env.now, m)

    # -- the decision points ----------------------------------------------------------
    def _run_to_decision(self) -> tuple[int, float | None, bool]:
        """Frames until a decision point, the target lost, or the episode's end:
        (state, reward or None, episode over)."""
        while True:
            if self._points.episode_over(self._devices().env.now):
                return self.LOST if math.isnan(self._x) else self._s, None, True
            f = self._tick()
            if f.decision is not None:
                self._decision = d = f.decision
                self._dir, self._x, self._s = d.direction, d.x, d.s
                return d.s, d.r, False  # Alg. 1 state, Eq. 21 reward
            if f.lost is not None:
                self._decision, self._x, self._dir = None, math.nan, 0
                penalty = self.cfg.reward.lost_penalty
                if penalty is None:  # DecisionPoints reports a loss only with a lost_penalty
                    raise RuntimeError("a lost target with no reward.lost_penalty")
                return self.LOST, -penalty, False  # §14: target lost

    # -- Gymnasium ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start the next tracker episode (``seed`` reopens the devices and every stream)."""
        super().reset(seed=seed)
        if seed is not None or self._dev is None:
            self._open(0 if seed is None else int(seed))
        self._episode += 1
        self._points.start_episode(self._devices().env.now)
        self._decision, self._x, self._dir, self._s = None, math.nan, 0, self.LOST
        s, _, _ = self._run_to_decision()
        return np.int64(s), self._info(lost=False)

    def step(self, action: Any):
        """Pan by ``actions_deg[action]`` toward the target's motion; run to the next
        decision point; the Eq. 21 reward of the action."""
        if self._dev is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ConfigError(
                [f"action must be an index 0-{len(self.actions) - 1} into actions_deg"
                 f" {list(self.actions)} (got {action!r})"]
            )
        if self._decision is not None:  # no target: nothing to pan toward
            i = int(action)
            self._points.act(self._decision, i, self.actions[i], self._devices().env.now)
        s, r, over = self._run_to_decision()
        lost = s == self.LOST and r is not None
        return np.int64(s), float(r or 0.0), False, over, self._info(lost=lost)

    def _info(self, *, lost: bool) -> dict[str, Any]:
        d = self._devices()
        return {
            "t": float(d.env.now),
            "episode": self._episode,
            "x_bar": float(self._x),
            "direction": int(self._dir),
            "pan_deg": float(d.servo.angle),
            "lost": bool(lost),
        }

    def render(self) -> np.ndarray | None:
        """The last frame, RGB, with the centroid and the direction drawn on it."""
        if self.render_mode != "rgb_array":
            return None
        frame = self._frame
        x = None if math.isnan(self._x) else self._x
        y = None if self._m is None else self._m.y_bar
        cap = f"s={int(self._s)} pan={self._devices().servo.angle:+.1f}"
        out = draw_tracking(frame, x, y, self._dir or None, caption=cap)
        return cv2.cvtColor(out, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        """Send the servo to neutral and close the devices."""
        if self._dev is not None:
            self._close_devices()


def _section(config: Any) -> dict[str, Any]:
    if config is None:
        return {}
    if isinstance(config, VisionConfig):
        return config.model_dump()
    if isinstance(config, dict):
        return dict(config)
    if isinstance(config, (str, Path)):
        import yaml

        try:
            data = yaml.safe_load(Path(config).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError([f"config {str(config)!r}: cannot read it ({exc})"]) from None
        if not isinstance(data, dict) or not isinstance(data.get("vision"), dict):
            raise ConfigError([f"config {str(config)!r}: no vision: section"])
        return dict(data["vision"])
    raise ConfigError(
        ["config must be a vision: mapping, a VisionConfig or a file"
         f" (got {type(config).__name__})"]
    )


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="vision.env:TrackerEnv")
