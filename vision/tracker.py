"""The tracker: a SimPy process that takes frames, decides pan steps and learns (§8-10).

Each frame tick (at the camera's rate) the tracker measures motion between the last two
frames (Eq. 19-20).  When two measurements in a row show motion with the camera still,
the three frames a, b, c behind them give the target's direction (§9); the centroid of
(b, c) gives the state (Alg. 1) and the reward (Eq. 21) of the previous action, which
the controller observes, and the controller chooses the next pan step size, applied in
the direction the target moves (:mod:`vision.decisions`, shared with the Gymnasium env).
Learning happens only then: when motion is seen and the camera is still.  Episodes last
2-4 s in 200 ms steps; each writes one Parquet ethogram.

Real time: a ``simpy.rt.RealtimeEnvironment`` ties ticks to the wall clock; the lateness
of every tick (wake-up time minus its due time) and the deadlines missed (a tick whose
work ended after the next tick was due) go in the manifest.  Faster than real time: a
plain ``simpy.Environment``, for sweeps (synthetic rig and emulated servo only).
"""

from __future__ import annotations

import gc
import logging
import math
import os
import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import pyarrow as pa
import simpy
import simpy.rt

import learning
from learning import seeding
from learning.records import Manifest, write_ethogram
from vision.config import VisionConfig, parse_vision
from vision.decisions import TRACKER_STREAMS, Decision, DecisionPoints
from vision.devices import Devices, open_devices
from vision.emulator import EmulatedController
from vision.errors import ServoError
from vision.recording import TrackerRecorder
from vision.state import LOST, linear_reward

__all__ = ["TRACKER_STREAMS", "Tracker", "run_tracker"]  # TRACKER_STREAMS: vision.decisions

_log = logging.getLogger("vision.tracker")

_CORE_TYPES = {
    "episode": pa.int64(),
    "t": pa.float64(),
    "agent": pa.string(),
    "s": pa.int64(),
    "pc": pa.int64(),
    "a": pa.int64(),
    "p": pa.float64(),
    "q": pa.float64(),
    "r": pa.float64(),
    "d": pa.int8(),
    "r_ref": pa.float64(),
    "x_bar": pa.float64(),
    "pan": pa.float64(),
}


class _Writer:
    """Writes finished episodes' ethograms off the real-time loop (pyarrow drops the GIL)."""

    def __init__(self, run_dir: Path, metadata: dict[str, Any]) -> None:
        self.run_dir, self.metadata = run_dir, metadata
        self.empty_types = dict(_CORE_TYPES)
        self.q: queue.Queue = queue.Queue()
        self.error: Exception | None = None
        self._thread = threading.Thread(target=self._work, name="ethogram-writer", daemon=True)
        self._thread.start()

    def put(self, episode: int, ethogram: learning.Ethogram) -> None:
        self.q.put((episode, ethogram))

    def _work(self) -> None:
        while (item := self.q.get()) is not None:
            episode, eth = item
            try:
                table = (
                    eth.to_arrow()
                    if len(eth)
                    else pa.table({k: pa.array([], type=v) for k, v in self.empty_types.items()})
                )
                write_ethogram(self.run_dir, episode, table, self.metadata)
            except Exception as exc:  # noqa: BLE001 - reported by close()
                self.error = exc

    def close(self) -> None:
        self.q.put(None)
        self._thread.join()


class Tracker:
    """One tracker run: camera, servo, controller and the SimPy loop that ties them.

    Args:
        config: the ``vision:`` section.
        run_dir: the run directory (manifest, ``ethograms/``).
        seed: seed of the run; the rig, the episode clock and the controller each get a
            stream spawned from it.
        faster_than_real_time: plain SimPy Environment instead of the real-time one.
        scenario: scenario name for the records.
        scenario_text: the scenario file's text, kept in the manifest.
        progress: called about twice a simulated second with a dict of counters.
        stop: an event (threading or multiprocessing); when set the run ends "interrupted".
        record: write the annotated camera frames to this ``.mp4``
            (:mod:`vision.recording`).
    """

    def __init__(
        self,
        config: VisionConfig | dict,
        run_dir: str | Path,
        *,
        seed: int = 0,
        faster_than_real_time: bool = False,
        scenario: str = "tracker",
        scenario_text: str | None = None,
        progress: Callable[[dict[str, Any]], None] | None = None,
        stop: Any = None,
        record: str | Path | None = None,
    ) -> None:
        self.cfg = parse_vision(config)
        self.record = record
        self.recorder: TrackerRecorder | None = None
        self.run_dir = Path(run_dir)
        self.seed = int(seed)
        self.ftrt = bool(faster_than_real_time)
        self.scenario = scenario
        self.progress = progress
        self.stop = stop
        c = self.cfg
        seqs = seeding.sequences(self.seed, TRACKER_STREAMS)
        rng = seeding.generators(seqs)
        self.rng_rig, self.rng_episodes, self.rng_ctl = (rng[k] for k in TRACKER_STREAMS)
        self.W = c.camera.width
        self.manifest = Manifest(
            self.run_dir,
            testbed="vision",
            scenario=scenario,
            scenario_text=scenario_text,
            seed=self.seed,
            method=c.method,
            params=c.params,
            vision=c.model_dump(),
            mode="faster-than-real-time" if self.ftrt else "real-time",
            rng_streams=seeding.spawn_keys(seqs),
        )
        self.dev: Devices | None = None
        self.emulator: EmulatedController | None = None
        self.counts = dict.fromkeys(
            ("frames", "motion_frames", "camera_moving_frames", "decisions", "episodes", "lost",
             "searches"), 0)
        self.rewards: list[tuple[float, float]] = []  # (t, r) of every observed step
        self.truth_rewards: list[float] = []
        self.truth_in_view = 0
        self.lateness = np.zeros(0)  # s, one per real-time tick (preallocated by the loop)
        self._n_late = 0
        self.missed = 0
        self._writer: _Writer | None = None
        self._gc_off = False

    # -- set-up ---------------------------------------------------------------------------
    def _open(self) -> None:
        c = self.cfg
        self.dev = d = open_devices(c, faster_than_real_time=self.ftrt, rng=self.rng_rig)
        self.emulator = d.emulator
        self.W, self.detector = d.W, d.detector
        self.points = DecisionPoints(c, d, self.rng_episodes)
        self.ctl = learning.make(c.method, rng=self.rng_ctl, agent="tracker", **c.params)
        if self.record is not None:
            self.recorder = TrackerRecorder(self.record, d.camera.fps, self.W,
                                            c.camera.height)
        # Whole-degree steps are int labels (int64 in the ethogram); others are written as text.
        self.actions = tuple(int(a) if float(a).is_integer() else float(a) for a in c.actions_deg)

    def _devices(self) -> Devices:
        """The open devices (``_open`` opens them before the loop runs)."""
        if self.dev is None:
            raise RuntimeError("the tracker's devices are not open")
        return self.dev

    def _scheduler(self) -> str:
        """Ask for SCHED_FIFO (threads started later inherit it); where refused, nice -10;
        else keep the default and say so in one logged line."""
        prio = self.cfg.realtime_priority
        if not prio:
            return "default"
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            return f"SCHED_FIFO {prio}"
        except (AttributeError, OSError) as exc:
            refused = f"SCHED_FIFO {prio} refused: {exc}"
        try:
            os.setpriority(os.PRIO_PROCESS, 0, -10)
            return f"nice -10 ({refused})"
        except (AttributeError, OSError) as exc:
            msg = f"default ({refused}; nice -10 refused: {exc})"
        _log.warning("tracker: real-time loop runs with the %s", msg)
        return msg

    # -- the loop -------------------------------------------------------------------------
    def _loop(self, env: simpy.Environment, duration: float, writer: _Writer):
        """Frame ticks at the camera's rate until ``duration``; each finished episode to
        ``writer``."""
        cam, rt = self._devices().camera, not self.ftrt
        period = 1.0 / cam.fps
        n_ticks = int(math.floor(duration * cam.fps + 1e-9))
        self._disconnect_at = self.cfg.servo.disconnect_after_s if self.emulator else None
        self._prev = cam.read(env.now)
        self.counts["frames"] += 1
        self.points.start_episode(env.now)
        next_progress = 0.0
        if rt:  # preallocated: the loop allocates nothing that the collector must chase
            self.lateness = np.zeros(max(n_ticks, 1))
            if hasattr(cam, "reuse_frames"):
                cam.reuse_frames = True  # the loop keeps only the previous frame
        for _tick in range(1, n_ticks):
            yield env.timeout(period)
            now = env.now
            # rt: open_devices made a RealtimeEnvironment
            due = self._note_lateness(cast(simpy.rt.RealtimeEnvironment, env)) if rt else 0.0
            if self.stop is not None and self.stop.is_set():
                raise KeyboardInterrupt
            self._inject_fault(now)
            self._on_frame(now)
            if self.points.episode_over(now):
                self._end_episode(now, writer)
            if self.progress is not None and now >= next_progress:
                self.progress(self._progress(now, duration))
                next_progress = now + 0.5
            if rt and time.monotonic() > due + period:
                self.missed += 1
        # The run's end closes the last episode (a fault leaves it unwritten).
        if len(self.ctl.ethogram):
            writer.put(self.counts["episodes"], self.ctl.end_episode())
            self.counts["episodes"] += 1

    def _note_lateness(self, env: simpy.rt.RealtimeEnvironment) -> float:
        """Record how late this tick woke (wall clock); return when it was due."""
        due = env.real_start + (env.now - env.env_start)
        self.lateness[self._n_late] = time.monotonic() - due
        self._n_late += 1
        return due

    def _inject_fault(self, now: float) -> None:
        if (self._disconnect_at is not None and now >= self._disconnect_at
                and self.emulator is not None):  # _disconnect_at is set only with an emulator
            self.emulator.disconnect()
            self._disconnect_at = None

    def _on_frame(self, now: float) -> None:
        """One frame: measure motion (Eq. 19-20), then act on what the frame brought."""
        d = self._devices()
        frame = d.camera.read(now)
        m = self.detector.measure(self._prev, frame)
        self._prev = frame
        self.counts["frames"] += 1
        self._watch_truth()
        if m.camera_moving:
            self.counts["camera_moving_frames"] += 1
        if m.seen:
            self.counts["motion_frames"] += 1
        angle = d.servo.angle  # before this frame's pan or search
        f = self.points.frame(now, m)
        if f.lost is not None:  # §14: punish the action after which the target was lost
            penalty = self.cfg.reward.lost_penalty
            if penalty is None:  # DecisionPoints reports a loss only with a lost_penalty
                raise RuntimeError("a lost target with no reward.lost_penalty")
            self.ctl.observe(f.lost.s, f.lost.a, -penalty, LOST, t=f.lost.t)
            self.rewards.append((now, -penalty))
            self.counts["lost"] += 1
        if self.recorder is not None:
            dirn = None if f.decision is None else f.decision.direction
            self.recorder.add(frame, self.detector.j3(), m, dirn, angle)
        if f.decision is not None:
            self._decide(now, f.decision)
        elif f.searched:
            self.counts["searches"] += 1

    def _watch_truth(self) -> None:
        """The synthetic rig's true target position: in view, and its Eq. 21 reward."""
        truth = self._devices().camera.truth()
        if truth is None:
            return
        tx, W = truth[0], self.W
        inside = 0 <= tx < W
        self.truth_in_view += inside
        self.truth_rewards.append(max(0.0, linear_reward(tx, W)) if inside else 0.0)  # Eq. 21

    def _decide(self, now: float, d: Decision) -> None:
        """A decision point: the previous action learns its reward; the next pan step."""
        if d.rewarded is not None:
            p = d.rewarded
            extra = {"x_bar": d.x, "pan": self._devices().servo.angle}
            self.ctl.observe(p.s, p.a, d.r, d.s, t=p.t, extra=extra)
            self.rewards.append((now, d.r))
        a = self.ctl.act(d.s, self.actions)
        # a: the step in degrees (one of self.actions, int or float), as its label
        self.points.act(d, a, float(cast(float, a)), now)
        self.counts["decisions"] += 1

    def _end_episode(self, now: float, writer: _Writer) -> None:
        writer.put(self.counts["episodes"], self.ctl.end_episode())
        self.counts["episodes"] += 1
        self.points.start_episode(now)
        if not self.ftrt:
            gc.collect()  # between episodes; the collector is off inside them

    def _progress(self, now: float, duration: float) -> dict[str, Any]:
        rs = [r for _, r in self.rewards]
        return {
            "t": now,
            "duration": duration,
            **self.counts,
            "mean_reward": float(np.mean(rs)) if rs else math.nan,
        }

    # -- running ----------------------------------------------------------------------------
    def run(self, duration: float | None = None) -> dict[str, Any]:
        """Run for ``duration`` seconds (the config's by default); return the summary.

        Faults (camera, servo, serial line) end the run with status ``failed`` and the
        reason; the servo is sent to neutral if the line still works, and every finished
        episode's ethogram is kept.  The summary's ``status`` says how the run ended.
        """
        duration = float(self.cfg.duration if duration is None else duration)
        status, reason = "complete", None
        load0 = os.getloadavg()
        try:
            self._start_and_run(duration)
        except learning.EcosimError as exc:  # VisionError among them
            status, reason = "failed", str(exc)
        except KeyboardInterrupt:
            status, reason = "interrupted", "stopped before the end"
        except Exception as exc:  # noqa: BLE001 - never leave the manifest saying "running"
            import traceback

            status, reason = "failed", f"{type(exc).__name__}: {exc}"
            self.manifest.update(traceback=traceback.format_exc())
        finally:
            status, reason = self._shut_down(status, reason)
        summary = self.summary(duration, status, reason, load0)
        self.manifest.finish(
            status,
            reason=reason,
            counts=dict(self.counts),
            lateness=summary["lateness"],
            summary=summary,
        )
        return summary

    def _start_and_run(self, duration: float) -> None:
        if not self.ftrt:
            self.manifest.update(scheduler=self._scheduler())
        self._open()
        self._writer = writer = _Writer(
            self.run_dir,
            {
                "scenario": self.scenario,
                "seed": self.seed,
                "method": self.cfg.method,
                "params": self.cfg.params,
                "testbed": "vision",
            },
        )
        if not all(isinstance(a, int) for a in self.actions):
            writer.empty_types["a"] = pa.string()
        env = self._devices().env
        proc = env.process(self._loop(env, duration, writer))
        if not self.ftrt:
            # start-up objects are frozen out of the collector's reach, and the cyclic
            # collector runs only between episodes (no pause of it lands on a tick)
            gc.collect()
            gc.freeze()
            gc.disable()
            self._gc_off = True
            cast(simpy.rt.RealtimeEnvironment, env).sync()  # not ftrt: a real-time clock
        env.run(until=proc)

    def _shut_down(self, status: str, reason: str | None) -> tuple[str, str | None]:
        """Collector back on, servo to neutral, every device and file closed; a fault
        found here fails a run that had none."""
        if self._gc_off:
            gc.enable()
            gc.unfreeze()
            self._gc_off = False
        if self.dev is not None:
            try:
                self.dev.servo.neutral()
            except ServoError as exc:
                if reason is None:
                    status, reason = "failed", str(exc)
            self.dev.close()
        if self.recorder is not None:
            self.recorder.close()
        w = self._writer
        if w is not None:
            w.close()
            if w.error is not None and status == "complete":
                status, reason = "failed", f"writing an ethogram failed: {w.error}"
        return status, reason

    def summary(
        self, duration: float, status: str, reason: str | None, load0: tuple[float, float, float]
    ) -> dict[str, Any]:
        """The counters and figures of the run (also written in the manifest)."""
        rs = np.array([r for _, r in self.rewards])
        late_half = np.array([r for t, r in self.rewards if t >= duration / 2])
        n = max(self.counts["frames"] - 1, 1)
        lat = self.lateness[: self._n_late] * 1e3
        lateness = None
        if lat.size:
            lateness = {
                "mean_ms": float(lat.mean()),
                "p99_ms": float(np.percentile(lat, 99)),
                "max_ms": float(lat.max()),
                "missed_deadlines": int(self.missed),
                "ticks": int(lat.size),
                "period_ms": 1e3 / self.cfg.camera.fps,
                "loadavg_start": list(load0),
                "loadavg_end": list(os.getloadavg()),
            }
        return {
            "status": status,
            "reason": reason,
            "run_dir": str(self.run_dir),
            "method": self.cfg.method,
            "seed": self.seed,
            "duration": duration,
            **self.counts,
            "mean_reward": float(rs.mean()) if rs.size else math.nan,
            "mean_reward_last_half": float(late_half.mean()) if late_half.size else math.nan,
            "time_on_target": self.counts["motion_frames"] / n,
            "truth_mean_reward": float(np.mean(self.truth_rewards)) if self.truth_rewards else None,
            "truth_in_view": self.truth_in_view / n if self.truth_rewards else None,
            "lateness": lateness,
            "record": None if self.recorder is None else {
                "file": str(self.recorder.path), "frames": self.recorder.frames},
        }


def run_tracker(
    config: VisionConfig | dict,
    run_dir: str | Path,
    *,
    faster_than_real_time: bool = True,
    duration: float | None = None,
    seed: int = 0,
    scenario: str = "tracker",
    scenario_text: str | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    stop: Any = None,
    record: str | Path | None = None,
) -> dict[str, Any]:
    """Run the tracker in this process and return its summary (for sweeps and tests).

    Args:
        config: the ``vision:`` section (a mapping or a :class:`VisionConfig`).
        run_dir: where the manifest and the ethograms go.
        faster_than_real_time: plain SimPy Environment (default) or the real-time one.
        duration: seconds to run (the config's ``duration`` when None).
        seed: seed of the run.
        scenario: scenario name for the records.
        scenario_text: the scenario file's text, for the manifest.
        progress: callback receiving progress counters.
        stop: an event that ends the run early (status ``interrupted``).
        record: write the annotated camera frames to this ``.mp4``.

    Returns:
        The summary: ``status`` (``complete``/``failed``/``interrupted``), ``reason``,
        counts, ``mean_reward``, ``mean_reward_last_half``, ``time_on_target``, the
        synthetic rig's ground truth, and ``lateness`` in real time.
    """
    return Tracker(
        config,
        run_dir,
        seed=seed,
        faster_than_real_time=faster_than_real_time,
        scenario=scenario,
        scenario_text=scenario_text,
        progress=progress,
        stop=stop,
        record=record,
    ).run(duration)
