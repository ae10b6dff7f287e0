"""One run of a scenario: the run directory, the per-episode ethograms, the manifest.

A :class:`Run` drives a :class:`ecosim.world.Simulation` and records what it does::

    RUN/ (under output.dir, named <scenario>-seed<N>-<UTC time>[-k])
      manifest.json            scenario text and resolved values, seed, rng streams, method,
                               params, versions, start/end, status, counts, timings
      ethograms/episode-000000.parquet   one per finished episode (all swarms stacked)
      trajectories.parquet     sampled bots and adversaries (position, support, swarm,
                               leader, charge, state, action; adversaries' kind)
      events.parquet           one row per event (storms, strikes, faults, attacks,
                               deaths, swarm changes, inspections, ...)

Everything is written atomically (``learning.records``), so a run stopped at any moment
leaves only whole files; the writing itself happens in a helper process
(:mod:`ecosim.run_writer`) so the simulation does not wait for Parquet or fsync.
Ctrl-C (SIGINT) or SIGTERM sets a flag that the simulation's progress callback turns
into a clean stop: the episode in progress is dropped, finished episodes and the
trajectory so far are kept, and the manifest says ``interrupted``.  A second Ctrl-C
interrupts at once.  Any exception marks the manifest ``failed`` with the
reason and traceback, keeping the finished episodes.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import signal
import sys
import threading
import time
import traceback
from array import array
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pyarrow as pa

from ecosim.run_writer import start_writer
from ecosim.scenario import Scenario
from ecosim.world.tables import DANGER_STATES
from learning.ethogram import Ethogram
from learning.records import ETHOGRAM_DIR, Manifest, episodes_on_disk, new_run_dir

__all__ = ["EVENTS", "TRAJECTORIES", "Companion", "EpisodeSummary", "Run", "RunResult",
           "make_run_dir"]

TRAJECTORIES = "trajectories.parquet"
EVENTS = "events.parquet"
#: Simulated seconds between trajectory chunks handed to the writer (memory stays flat).
TRAJECTORY_CHUNK = 30.0
#: Trajectory rows a chunk holds at most, about: a big world's chunks come more often
#: (10,000 bots: every 5 s, not 30 s; the runner's peak RSS 263 -> ~240 MB).
TRAJECTORY_ROWS = 50_000


class Companion(Protocol):
    """A process started beside the simulation (the tracker): ``wait`` and ``stop``."""

    def wait(self, timeout: float | None = None) -> str: ...

    def stop(self) -> None: ...


class _EpisodeLog:
    """What the runner keeps per episode, in flat arrays (40 bytes an episode)."""

    def __init__(self) -> None:
        self._ints = array("q")  # index, rows
        self._floats = array("d")  # start, end, mean reward

    def __len__(self) -> int:
        return len(self._ints) // 2

    def append(self, e: EpisodeSummary) -> None:
        self._ints.extend((e.index, e.rows))
        self._floats.extend((e.start, e.end, e.mean_reward))

    def rows(self) -> int:
        return sum(self._ints[1::2])

    def mean_rewards(self) -> list[float]:
        return list(self._floats[2::3])

    def keep(self, indices: set[int]) -> None:
        """Forget the episodes not in ``indices`` (their files were never written)."""
        n = len(self)
        kept = [k for k in range(n) if self._ints[2 * k] in indices]
        if len(kept) == n:
            return
        ints, floats = array("q"), array("d")
        for k in kept:
            ints.extend(self._ints[2 * k:2 * k + 2])
            floats.extend(self._floats[3 * k:3 * k + 3])
        self._ints, self._floats = ints, floats

    def summaries(self) -> list[EpisodeSummary]:
        i, f = self._ints, self._floats
        return [EpisodeSummary(i[2 * k], f[3 * k], f[3 * k + 1], i[2 * k + 1], f[3 * k + 2])
                for k in range(len(self))]


class _Stop(Exception):
    """Raised from the progress callback to end the simulation after a signal."""


@dataclasses.dataclass(slots=True)
class EpisodeSummary:
    """What the runner keeps of a finished episode (never its ethogram)."""

    index: int
    start: float
    end: float
    rows: int
    mean_reward: float


@dataclasses.dataclass
class RunResult:
    """The outcome of :meth:`Run.execute`.

    Attributes:
        run_dir: where the files are.
        status: ``complete``, ``interrupted`` or ``failed``.
        episodes: summaries of the episodes written, in order.
        sim_time: simulated seconds covered.
        wall_time: wall-clock seconds of the simulation (setup excluded).
        write_time: wall-clock seconds the simulation's thread spent in the ethogram
            write path (sending each episode's columns to the writer process).
        stats: the simulation's counters (swarms formed, bots lost by cause, ...).
        reason: why the run failed or stopped, if it did.
        companions: status of each companion process (the tracker), by name.
        writer_time: seconds the writer process spent writing files (Arrow, Parquet,
            fsync, rename), beside the simulation.
        cpu_time: CPU seconds of the runner's process over the run.
        write_cpu_time: CPU seconds of the simulation's thread in the ethogram write path.
        writer_cpu_time: CPU seconds of the writer process.
    """

    run_dir: Path
    status: str
    episodes: list[EpisodeSummary]
    sim_time: float
    wall_time: float
    write_time: float
    stats: dict[str, Any]
    reason: str | None = None
    companions: dict[str, str] = dataclasses.field(default_factory=dict)
    writer_time: float = 0.0
    cpu_time: float = 0.0
    writer_cpu_time: float = 0.0
    write_cpu_time: float = 0.0
    state_steps: dict[int, int] = dataclasses.field(default_factory=dict)
    """Decision steps per state (Table 4 for the ecosystem), from the ethograms."""

    @property
    def mean_reward(self) -> float:
        """Mean over the episodes that had a decision of each one's mean reward (else NaN)."""
        vals = [e.mean_reward for e in self.episodes if math.isfinite(e.mean_reward)]
        return float(sum(vals) / len(vals)) if vals else float("nan")

    @property
    def episodes_without_reward(self) -> int:
        """Episodes with no decision, hence no mean reward (left out of :attr:`mean_reward`)."""
        return sum(1 for e in self.episodes if not math.isfinite(e.mean_reward))

    @property
    def speed(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def make_run_dir(parent: str | Path, scenario: Scenario, *,
                 now: _dt.datetime | None = None) -> Path:
    """Create and return a fresh run directory ``<name>-seed<N>-<UTC time>`` under ``parent``.

    A counter suffix (``-2``, ``-3``, ...) keeps two runs started in the same second apart
    (see :func:`learning.records.new_run_dir`).
    """
    return new_run_dir(parent, f"{scenario.name}-seed{scenario.seed}", now=now)


def _default_factory(scenario: Scenario):
    from ecosim.world import Simulation  # the world is imported only when a run starts

    return Simulation(scenario)


class Run:
    """One run of ``scenario``: build the world, simulate, record.

    Args:
        scenario: the validated scenario (``--seed``/``--duration``/``--method`` applied).
        scenario_text: the YAML text it came from (stored in the manifest).
        scenario_file: the file it came from, if any.
        out: parent folder of the run directory (default ``scenario.output.dir``).
        simulation_factory: builds the simulation from the scenario (default
            :class:`ecosim.world.Simulation`).
        companions: ``name -> start(run_dir) -> Companion``, started once the run
            directory exists and stopped when the simulation ends.
        on_episode: called with each :class:`EpisodeSummary` after its file is written.
        argv: the command line, for the manifest.
        overrides: the ``--set`` items already applied to ``scenario`` (for the manifest,
            beside the resolved scenario).
        writer: "process" (files written by a writer process; the default), "spawn" or
            "fork" (that process as a fresh interpreter or a fork, instead of by the
            world's size) or "inline" (in this process; sweeps use it); see
            :mod:`ecosim.run_writer`.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        scenario_text: str | None = None,
        scenario_file: str | Path | None = None,
        out: str | Path | None = None,
        simulation_factory: Callable[[Scenario], Any] | None = None,
        companions: dict[str, Callable[[Path], Companion]] | None = None,
        on_episode: Callable[[EpisodeSummary], None] | None = None,
        argv: list[str] | None = None,
        writer: str = "process",
        overrides: list[str] | None = None,
    ) -> None:
        self.scenario = scenario
        self.writer_kind = writer
        self.scenario_text = scenario_text
        self.scenario_file = None if scenario_file is None else str(scenario_file)
        self.out = Path(out if out is not None else scenario.output.dir)
        self.factory = simulation_factory or _default_factory
        self.companion_starters = dict(companions or {})
        self.on_episode_hook = on_episode
        self.argv = list(argv) if argv is not None else None
        self.overrides = list(overrides or [])
        self._stop_requested: str | None = None
        self._episodes = _EpisodeLog()
        self._pending_empty: list[int] = []
        self._schema: pa.Schema | None = None
        self._write_time = 0.0
        self._write_cpu = 0.0
        self._traj_time = 0.0
        self._sim_time = 0.0
        self._traj_chunk = _trajectory_chunk(scenario)
        self._next_traj = self._traj_chunk
        self._take_trajectory: Callable[[], pa.Table | dict[str, Any]] | None = None
        self._take_events: Callable[[], pa.Table] | None = None
        self._state_steps: dict[int, int] = {}
        self.run_dir: Path | None = None

    # -- metadata --------------------------------------------------------------------
    def file_metadata(self) -> dict[str, Any]:
        """What every ethogram file carries in its Parquet metadata."""
        sc = self.scenario
        return {
            "scenario": sc.name,
            "seed": sc.seed,
            "method": sc.controller.method,
            "params": sc.controller.params,
            "decide_by_reward": sc.controller.decide_by_reward,
            "danger_states": sorted(DANGER_STATES),  # Table 4, for analysis (no ecosim import)
        }

    # -- callbacks -------------------------------------------------------------------
    def _progress(self, outer: Callable[[float], None] | None) -> Callable[[float], None]:
        def on_progress(t: float) -> None:
            self._sim_time = max(self._sim_time, float(t))
            if self._stop_requested:
                raise _Stop(self._stop_requested)
            if outer is not None:
                outer(t)

        return on_progress

    def _write(self, index: int, table: pa.Table, meta: dict[str, Any]) -> None:
        self._writer.ethogram(index, table, {**self._metadata, **meta})

    def _on_episode(self, record: Any) -> None:
        if self._stop_requested:  # never start a file after Ctrl-C
            raise _Stop(self._stop_requested)
        ethogram: Ethogram = record.ethogram
        mean_reward = float(record.mean_reward)
        summary = EpisodeSummary(int(record.index), float(record.start), float(record.end),
                                 len(ethogram), mean_reward)
        self._sim_time = max(self._sim_time, summary.end)
        t0, c0 = time.perf_counter(), time.thread_time()
        if self.scenario.output.ethograms:
            meta = {"start": summary.start, "end": summary.end, "mean_reward": mean_reward}
            if len(ethogram) == 0 and self._schema is None:
                self._pending_empty.append(summary.index)  # written once a schema is known
            else:
                table = (ethogram if len(ethogram) or self._schema is None
                         else self._schema.empty_table())
                if self._schema is None:
                    self._schema = _arrow_schema(ethogram)
                    for i in self._pending_empty:
                        self._write(i, self._schema.empty_table(), {"empty": True})
                    self._pending_empty.clear()
                self._write(summary.index, table, meta)
        self._write_time += time.perf_counter() - t0
        self._write_cpu += time.thread_time() - c0
        if (self._take_trajectory or self._take_events) and summary.end >= self._next_traj:
            t0 = time.perf_counter()
            self._next_traj = summary.end + self._traj_chunk
            if self._take_trajectory is not None:
                self._writer.trajectory(self._take_trajectory())
            if self._take_events is not None:
                self._writer.events(self._take_events())
            self._traj_time += time.perf_counter() - t0
        self._episodes.append(summary)
        _count_states(ethogram, self._state_steps)
        if self.on_episode_hook is not None:
            self.on_episode_hook(summary)

    # -- signals ---------------------------------------------------------------------
    @contextmanager
    def _signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, _frame: Any) -> None:
            name = signal.Signals(signum).name
            if self._stop_requested:  # second signal: stop now
                raise KeyboardInterrupt
            self._stop_requested = f"stopped by {name}"

        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)

    # -- the run ---------------------------------------------------------------------
    def execute(self, on_progress: Callable[[float], None] | None = None) -> RunResult:
        """Build the simulation, create the run directory, simulate and record.

        The simulation is built before anything is written, so a scenario the world
        refuses leaves no directory behind.  Returns a :class:`RunResult` whatever the
        outcome; the manifest on disk says the same.  A Ctrl-C while the simulation is
        being built stops with KeyboardInterrupt, nothing written; from then on it stops
        the run cleanly.
        """
        with self._signals():
            return self._execute(on_progress)

    def _execute(self, on_progress: Callable[[float], None] | None) -> RunResult:
        # started before the world is built, so that a writer process's start-up overlaps it
        writer = start_writer(self.writer_kind, self.scenario.bots.count)
        try:
            sim = self.factory(self.scenario)
            if self._stop_requested:
                raise KeyboardInterrupt(self._stop_requested)
            self.run_dir = make_run_dir(self.out, self.scenario)
            manifest = self._manifest(sim)
        except BaseException:
            writer.discard()
            raise
        sc = self.scenario
        self._metadata = self.file_metadata()
        self._writer = writer.open(self.run_dir, TRAJECTORIES, self._metadata)
        keep_traj = sc.output.trajectory_interval > 0
        # the samples as columns where the world gives them so: the writer builds the table
        take = (getattr(sim, "take_trajectory_columns", None)
                or getattr(sim, "take_trajectory", None))
        self._take_trajectory = take if keep_traj else None
        self._take_events = getattr(sim, "take_records", None) if sc.output.events else None
        t0, c0 = time.perf_counter(), time.process_time()
        companions: dict[str, Companion] = {}
        status, reason, tb = self._simulate(sim, on_progress, companions)
        stats = _safe_stats(sim)
        problem = self._close_files(sim, keep_traj)
        if problem and status != "failed":
            status, reason = ("interrupted", "stopped by a second SIGINT") \
                if problem == "interrupted" else ("failed", problem)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        _remove_temporaries(self.run_dir)
        if sc.output.ethograms and (status != "complete" or problem):
            # a writer that failed or died: count only the files that exist
            self._episodes.keep(episodes_on_disk(self.run_dir) | set(self._pending_empty))
        companion_status = {  # after the timing: they run in real time
            name: _finish_companion(handle, stop=status != "complete",
                                    timeout=30.0 + sc.duration)
            for name, handle in companions.items()}
        result = RunResult(self.run_dir, status, self._episodes.summaries(), self._sim_time, wall,
                           self._write_time, stats, reason, companion_status,
                           writer_time=self._writer.busy_time, cpu_time=cpu,
                           write_cpu_time=self._write_cpu,
                           writer_cpu_time=self._writer.cpu_time,
                           state_steps=dict(sorted(self._state_steps.items())))
        self._finish_manifest(manifest, result, tb)
        return result

    def _dir(self) -> Path:
        """The run directory, which :meth:`execute` makes first."""
        if self.run_dir is None:
            raise RuntimeError("the run directory is made at the start of execute()")
        return self.run_dir

    def _manifest(self, sim: Any) -> Manifest:
        """The run's manifest, started: what was asked for (its outcome comes at the end)."""
        sc = self.scenario
        return Manifest(
            self._dir(),
            scenario=sc.name,
            scenario_file=self.scenario_file,
            scenario_text=self.scenario_text,
            scenario_resolved=sc.model_dump(mode="json"),
            overrides=self.overrides,
            seed=sc.seed,
            duration=sc.duration,
            method=sc.controller.method,
            params=sc.controller.params,
            rng_streams={k: list(v) for k, v in getattr(sim, "rng_streams", {}).items()},
            argv=self.argv,
            files={"ethograms": ETHOGRAM_DIR, "trajectories": TRAJECTORIES,
                   **({"events": EVENTS} if sc.output.events else {})},
        )

    def _simulate(self, sim: Any, on_progress: Callable[[float], None] | None,
                  companions: dict[str, Companion]) -> tuple[str, str | None, str | None]:
        """Start the companions (into ``companions``) and simulate: (status, reason,
        traceback)."""
        sc = self.scenario
        try:
            for name, start in self.companion_starters.items():
                companions[name] = start(self._dir())
            sim.run(until=sc.duration, on_episode=self._on_episode,
                    on_progress=self._progress(on_progress))
            self._sim_time = max(self._sim_time, float(sc.duration))
        except (_Stop, KeyboardInterrupt) as exc:
            return "interrupted", str(exc) or "stopped by SIGINT", None
        except Exception as exc:  # noqa: BLE001 - any failure is recorded, then reported
            return "failed", f"{type(exc).__name__}: {exc}", traceback.format_exc()
        return "complete", None, None

    def _finish_manifest(self, manifest: Manifest, result: RunResult, tb: str | None) -> None:
        """Write the manifest's outcome; a manifest that cannot be written fails ``result``."""
        fields = self._outcome(result)
        if tb is not None:
            fields["traceback"] = tb
        try:
            manifest.finish(result.status, reason=result.reason, **fields)
        except OSError as exc:  # a full disk: the files already written stay valid
            from ecosim.run_writer import describe_error

            reason = result.reason
            result.status = "failed"
            result.reason = (f"{reason + '; ' if reason else ''}the manifest could not be "
                             f"written: {describe_error(exc, result.run_dir)}")

    def _outcome(self, result: RunResult) -> dict[str, Any]:
        """The manifest's counts and timings of a finished run."""
        stats = result.stats
        return {
            "counts": {
                **stats,  # the world's own counters; "episodes" below is what was recorded
                **({"episodes_simulated": stats["episodes"]} if "episodes" in stats else {}),
                "episodes": len(self._episodes),
                "empty_episodes_unwritten": list(self._pending_empty),
                "rows": self._episodes.rows(),
                "sim_time": result.sim_time,
                "state_steps": {str(k): v for k, v in result.state_steps.items()},
            },
            "timing": {
                "wall_s": result.wall_time,
                "cpu_s": result.cpu_time,
                "sim_s_per_wall_s": result.speed,
                "ethogram_write_s": self._write_time,
                "ethogram_write_cpu_s": self._write_cpu,
                "trajectory_hand_over_s": self._traj_time,
                "writer_process_busy_s": self._writer.busy_time,
                "writer_process_cpu_s": self._writer.cpu_time,
            },
            "mean_reward_per_episode": self._episodes.mean_rewards(),  # null: no decision
            "mean_reward": result.mean_reward,
            "episodes_without_reward": result.episodes_without_reward,
            "companions": result.companions,
        }

    def _close_files(self, sim: Any, keep_traj: bool) -> str | None:
        """Queue the last trajectory rows and wait for every file; a problem, or None."""
        try:
            if keep_traj:
                last = self._take_trajectory() if self._take_trajectory else sim.trajectory()
                self._writer.trajectory(last, force=True)
            if self._take_events is not None:
                self._writer.events(self._take_events(), force=True)
        except Exception as exc:  # noqa: BLE001 - the ethograms already sent stay valid
            try:
                self._writer.close()
            except Exception:  # noqa: BLE001, S110 - the first problem is the one reported
                pass
            return f"taking the trajectory failed: {type(exc).__name__}: {exc}"
        try:
            self._writer.close()
        except KeyboardInterrupt:
            return "interrupted"
        except Exception as exc:  # noqa: BLE001
            return f"writing the run's files failed: {type(exc).__name__}: {exc}"
        return None


def _count_states(ethogram: Ethogram, counts: dict[int, int]) -> None:
    """Add the episode's decision steps per state to ``counts``.

    A step is the block of rows one agent wrote at one time (one row per action of A(s)),
    so steps are counted whatever ``d`` holds (``decide_by_reward`` changes d).
    """
    if not len(ethogram) or "s" not in ethogram.columns:
        return
    s = np.asarray(ethogram["s"])
    if s.dtype.kind not in "iu":
        return  # states that are not Table 4 codes (a user's environment)
    t, agent = np.asarray(ethogram["t"]), np.asarray(ethogram["agent"])
    first = np.ones(len(s), bool)
    first[1:] = (t[1:] != t[:-1]) | (agent[1:] != agent[:-1])
    states, n = np.unique(s[first], return_counts=True)
    for k, c in zip(states.tolist(), n.tolist(), strict=True):
        counts[k] = counts.get(k, 0) + c


def _trajectory_chunk(scenario: Scenario) -> float:
    """Simulated seconds between trajectory chunks: :data:`TRAJECTORY_CHUNK`, or less
    when that many samples of every bot would exceed :data:`TRAJECTORY_ROWS` rows."""
    interval = scenario.output.trajectory_interval
    if interval <= 0:
        return TRAJECTORY_CHUNK
    rows_per_s = max(scenario.bots.count, 1) / interval
    return min(TRAJECTORY_CHUNK, max(interval, TRAJECTORY_ROWS / rows_per_s))


def _arrow_schema(ethogram: Ethogram) -> pa.Schema:
    """The Arrow schema ``ethogram.to_arrow()`` will have, from one row (cheap)."""
    return Ethogram({k: v[:1] for k, v in ethogram.columns.items()}).to_arrow().schema


def _remove_temporaries(run_dir: Path) -> None:
    """Drop the temporary file of a write cut short by a second Ctrl-C (never a real file)."""
    for tmp in [*run_dir.glob(".*.tmp"), *(run_dir / ETHOGRAM_DIR).glob(".*.tmp")]:
        tmp.unlink(missing_ok=True)


def _safe_stats(sim: Any) -> dict[str, Any]:
    try:
        return dict(sim.stats)
    except Exception as exc:  # noqa: BLE001
        return {"stats_error": f"{type(exc).__name__}: {exc}"}


def _finish_companion(handle: Companion, *, stop: bool, timeout: float = 30.0) -> str:
    """Stop (if asked) and wait for a companion; its final status, never an exception."""
    try:
        if stop:
            handle.stop()
        return str(handle.wait(timeout=timeout))
    except Exception as exc:  # noqa: BLE001
        print(f"warning: companion failed: {exc}", file=sys.stderr)
        return f"failed: {type(exc).__name__}: {exc}"
