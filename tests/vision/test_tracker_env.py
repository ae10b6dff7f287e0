"""The tracker as a Gymnasium Env: Gymnasium's own checker, Alg. 1 / Eq. 21, render,
bad arguments, and the same env on the wall clock."""

from __future__ import annotations

import os

import gymnasium
import numpy as np
import pandas as pd
import pytest
import simpy.rt
from gymnasium.utils.env_checker import check_env

import vision.env  # noqa: F401 - registers ecosim/Tracker-v0
from vision.draw import draw_tracking
from vision.env import ENV_ID, TrackerEnv
from vision.errors import ConfigError, VisionError
from vision.state import LEFT, RIGHT, linear_reward


@pytest.fixture
def env():
    e = gymnasium.make(ENV_ID, camera="synthetic", servo="emulated",
                       faster_than_real_time=True, render_mode="rgb_array")
    yield e
    e.close()


def test_check_env_passes(env) -> None:
    """gymnasium.utils.env_checker.check_env accepts the unwrapped env."""
    check_env(env.unwrapped)


def test_spaces_are_alg1_states_and_pan_steps(env) -> None:
    """Discrete(W + 1) states (W: no target) and one Discrete action per pan step size."""
    u = env.unwrapped
    assert u.observation_space == gymnasium.spaces.Discrete(352 + 1)
    assert u.action_space == gymnasium.spaces.Discrete(5) and u.actions == (0, 1, 2, 4, 8)


def test_rewards_are_eq21_of_the_centroid(env) -> None:
    """Every decision step's reward is Eq. 21 of the centroid it reports."""
    s, info = env.reset(seed=3)
    decisions = 0
    for _ in range(60):
        s, r, terminated, truncated, info = env.step(2)
        assert not terminated
        if truncated:
            env.reset()
            continue
        if s != env.unwrapped.LOST:
            decisions += 1
            assert r == pytest.approx(linear_reward(info["x_bar"], 352))
            assert 0 <= s < 352 and info["direction"] in (RIGHT, LEFT)
    assert decisions > 30


def test_episodes_end_as_truncations_of_two_to_four_seconds(env) -> None:
    """An episode ends after 2-4 s of tracker time with truncated=True."""
    env.reset(seed=5)
    starts, t0 = [], env.unwrapped._dev.env.now
    for _ in range(300):
        *_, truncated, info = env.step(1)
        if truncated:
            starts.append(info["t"] - t0)
            env.reset()
            t0 = info["t"]
            if len(starts) == 3:
                break
    assert len(starts) == 3 and all(2.0 - 0.05 <= d <= 4.0 + 0.05 for d in starts)


def test_render_draws_centroid_and_direction(env) -> None:
    """rgb_array is the camera frame (RGB) with the overlay at the centroid."""
    env.reset(seed=1)
    env.step(0)
    img = env.render()
    u = env.unwrapped
    raw = u._frame[:, :, ::-1]
    assert img.shape == (288, 352, 3) and img.dtype == np.uint8
    x, y = int(round(u._x)), int(round(u._m.y_bar))
    assert (img != raw).any(axis=2)[max(y - 8, 0):y + 9, max(x - 8, 0):x + 9].any()


def test_draw_tracking_leaves_the_input_alone() -> None:
    """draw_tracking returns an annotated copy; without a centroid only the centre line."""
    frame = np.zeros((60, 80, 3), np.uint8)
    out = draw_tracking(frame, 20.0, 30.0, RIGHT, caption="s=3")
    assert not frame.any() and out[30, 20:40].any()
    bare = draw_tracking(frame, None)
    assert bare[:, 40].any() and not bare[:, :38].any()
    with pytest.raises(ValueError, match="H x W x 3 uint8"):
        draw_tracking(frame[:, :, 0], 1.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"camera": "webcam"}, ConfigError, "vision.camera.source: expected 'synthetic'"),
        ({"camera": "device:0"}, VisionError, "needs a synthetic or file camera"),
        ({"servo": "/dev/ttyACM9"}, VisionError, "needs a synthetic or file camera"),
        ({"render_mode": "ansi"}, ConfigError, "render_mode must be None or 'rgb_array'"),
        ({"config": {"actions_deg": []}}, ConfigError, "vision.actions_deg"),
    ],
)
def test_bad_arguments_give_one_clear_error(kwargs, error, match) -> None:
    """Each bad argument to gymnasium.make is refused with one message naming it."""
    with pytest.raises(error, match=match):
        TrackerEnv(**kwargs)


def test_bad_action_is_refused(env) -> None:
    """An action index outside the pan steps is refused with the list of steps."""
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"index 0-4 into actions_deg \[0.0, 1.0"):
        env.unwrapped.step(7)


def test_real_time_mode_runs_on_the_wall_clock() -> None:
    """faster_than_real_time=False: the same env on a RealtimeEnvironment."""
    e = TrackerEnv(faster_than_real_time=False)
    try:
        e.reset(seed=0)
        assert isinstance(e._dev.env, simpy.rt.RealtimeEnvironment)
        e.step(1)
    finally:
        e.close()


@pytest.mark.hardware
def test_real_camera_and_servo() -> None:
    """A real webcam (device:0) and servo (ECOSIM_SERVO_PORT) through the same env."""
    port = os.environ.get("ECOSIM_SERVO_PORT", "/dev/ttyACM0")
    e = gymnasium.make(ENV_ID, camera="device:0", servo=port, faster_than_real_time=False,
                       render_mode="rgb_array")
    try:
        s, _ = e.reset(seed=0)
        for _ in range(5):
            s, r, _, truncated, _ = e.step(1)
            assert e.observation_space.contains(s)
        assert e.render().ndim == 3
    finally:
        e.close()


def _tracker_and_env_runs(tmp_path, cfg: dict, seed: int, duration: float):
    """The tracker's decision steps, and the env's, driven by the same controller stream.

    Each is a list of (t of the action, Alg. 1 state, action index, reward) for every
    action whose reward came, plus the (t, reward) of every reward in arrival order.
    """
    import learning
    from vision.tracker import Tracker

    tr = Tracker(cfg, tmp_path, seed=seed, faster_than_real_time=True)
    rng = np.random.default_rng()
    rng.bit_generator.state = tr.rng_ctl.bit_generator.state  # the tracker's controller draws
    tr.run(duration)
    df = pd.concat(pd.read_parquet(p) for p in sorted((tmp_path / "ethograms").glob("*.parquet")))
    steps = df[df["d"] == 1][["t", "s", "a", "r"]].astype(object).to_numpy().tolist()
    index = {a: i for i, a in enumerate(cfg["actions_deg"])}
    tracker = ([(t, s, index[a], r) for t, s, a, r in steps], tr.rewards)

    env = TrackerEnv(config=cfg)
    ctl = learning.make(cfg["method"], rng=rng)
    last_tick = (int(duration * 30 + 1e-9) - 1) / 30  # the tracker's last frame
    steps, rewards = [], []
    s, info = env.reset(seed=seed)
    try:
        while info["t"] <= last_tick + 1e-9:
            t, s0 = info["t"], int(s)
            a = int(ctl.act(s0, range(len(env.actions)))) if s0 != env.LOST else 0
            s, r, _, truncated, info = env.step(a)
            if truncated:  # the action left without a reward at the boundary is dropped
                s, info = env.reset()
            elif s0 != env.LOST and info["t"] <= last_tick + 1e-9:
                steps.append((t, s0, a, r))
                rewards.append((info["t"], r))
    finally:
        env.close()
    return tracker, (steps, rewards)


@pytest.mark.parametrize(
    ("cfg", "seed"),
    [
        ({"method": "random", "actions_deg": [0, 1, 2, 4, 8]}, 2),
        ({"method": "random", "actions_deg": [0, 2, 10, 25],
          "reward": {"lost_penalty": 0.5, "lost_after_s": 0.3}}, 3),
        # here the camera looks back to the centre on the very frame the target is lost
        ({"method": "random", "actions_deg": [0, 3, 40],
          "reward": {"lost_penalty": 0.5, "lost_after_s": 0.3, "search_after_s": 0.5}}, 3),
    ],
)
def test_env_and_tracker_take_the_same_decision_steps(tmp_path, cfg, seed) -> None:
    """Same seed, same actions: the env's states, rewards and times are the tracker's own
    (Alg. 1, Eq. 21, §14's lost penalty, searches and the §7 episodes), step by step."""
    (t_steps, t_rewards), (e_steps, e_rewards) = _tracker_and_env_runs(tmp_path, cfg, seed, 20)
    assert len(t_steps) > 50 and e_steps == t_steps
    assert e_rewards == t_rewards
    if "reward" in cfg:  # the target was lost, and found again, several times
        assert sum(r == -0.5 for _, r in t_rewards) >= 3
