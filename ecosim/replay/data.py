"""A run's records, read back for pictures: the world, the trajectory, the events.

:func:`load` reads a run directory (``manifest.json``, ``trajectories.parquet``,
``events.parquet``) into a :class:`RunRecords` of flat numpy arrays, sorted by time, so
that drawing the world at time ``t`` is a few ``searchsorted`` calls.  The same object
can be built from tables in memory (:meth:`RunRecords.from_tables`), which is how the
tests make synthetic runs and how a live world draws itself.

Older runs (before events and the richer trajectory) load too: missing trajectory
columns read as "unknown" (no swarm, no state) and a missing events file as no events;
:attr:`RunRecords.notes` says what was missing.  A run without a trajectory, or without a
manifest, is a :class:`ReplayError`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ecosim.run import EVENTS, TRAJECTORIES
from ecosim.world.records import EVENT_SCHEMA, TRAJECTORY_SCHEMA
from learning.errors import EcosimError

__all__ = ["ReplayError", "RunRecords", "WorldView", "load"]

MANIFEST = "manifest.json"
SUPPORTS = ("ground", "tower", "wire")


class ReplayError(EcosimError):
    """A run directory cannot be replayed (the message says why and what to do)."""


@dataclasses.dataclass
class WorldView:
    """The static world and the scenario values a picture needs."""

    width: float
    height: float
    tx: np.ndarray  # tower feet (m)
    ty: np.ndarray
    th: np.ndarray  # apex heights
    tline: np.ndarray  # line of each tower
    line_names: list[str]
    inspection_interval: float
    sensor_range: float
    danger_radius: float
    adversary_kinds: list[str]
    adversary_sensor: dict[str, float]
    day_length: float = 120.0
    start_phase: float = 0.25
    duration: float = 0.0
    name: str = ""
    seed: int = 0
    method: str = ""

    @classmethod
    def from_scenario(cls, sc: dict[str, Any]) -> WorldView:
        """From a resolved scenario (``manifest["scenario_resolved"]`` or ``model_dump()``)."""
        w = sc.get("world", {})
        tx, ty, th, tl, names = [], [], [], [], []
        for li, line in enumerate(w.get("lines", [])):
            names.append(line.get("name") or f"line {li}")
            for t in line["towers"]:
                tx.append(t["x"])
                ty.append(t["y"])
                th.append(t.get("height", 30.0))
                tl.append(li)
        advs = sc.get("adversaries", [])
        sun = sc.get("sunlight", {})
        return cls(
            width=float(w.get("width", 1000.0)), height=float(w.get("height", 1000.0)),
            tx=np.asarray(tx, float), ty=np.asarray(ty, float), th=np.asarray(th, float),
            tline=np.asarray(tl, np.int64), line_names=names,
            inspection_interval=float(w.get("inspection_interval", 60.0)),
            sensor_range=float(sc.get("bots", {}).get("sensor_range", 30.0)),
            danger_radius=float(sc.get("lightning", {}).get("danger_radius", 60.0)),
            adversary_kinds=[a.get("kind", "fox") for a in advs],
            adversary_sensor={a.get("kind", "fox"): float(a.get("sensor_range", 50.0))
                              for a in advs},
            day_length=float(sun.get("day_length", 120.0)),
            start_phase=float(sun.get("start_phase", 0.25)),
            duration=float(sc.get("duration", 0.0)), name=str(sc.get("name", "")),
            seed=int(sc.get("seed", 0)),
            method=str(sc.get("controller", {}).get("method", "")),
        )

    def daylight(self, t: np.ndarray | float) -> np.ndarray:
        """Clear-sky sunlight factor 0..1 at ``t`` (the weather's day cycle, no clouds)."""
        phase = self.start_phase + np.asarray(t, float) / self.day_length
        return np.maximum(0.0, -np.cos(2.0 * np.pi * phase))


@dataclasses.dataclass
class RunRecords:
    """Everything a frame is drawn from, as flat arrays sorted by time.

    Trajectory (one row per body per sample; ``times`` are the sample times and rows
    ``starts[k]:starts[k + 1]`` belong to sample ``k``): ``kind`` (0 bot, 1 + population
    index for adversaries), ``ids``, ``x``, ``y``, ``z``, ``support`` (0 ground, 1 tower,
    2 wire), ``swarm`` (-1 none), ``leader``, ``charge`` (NaN unknown), ``state`` and
    ``action`` (-1 unknown), ``dormant``.  Events: ``ev_t``, ``ev_kind`` (strings),
    ``ev_x``, ``ev_y`` and the other event columns in ``ev`` (NaN / -1 for null).
    """

    world: WorldView
    times: np.ndarray
    starts: np.ndarray
    kind: np.ndarray
    ids: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    support: np.ndarray
    swarm: np.ndarray
    leader: np.ndarray
    charge: np.ndarray
    state: np.ndarray
    action: np.ndarray
    dormant: np.ndarray
    ev_t: np.ndarray
    ev_kind: np.ndarray
    ev_x: np.ndarray
    ev_y: np.ndarray
    ev: dict[str, np.ndarray]
    status: str = "complete"
    notes: list[str] = dataclasses.field(default_factory=list)
    has_events: bool = True
    #: counts that override those counted from the events (a live world's picture)
    counters: dict[str, Any] | None = None

    # -- building -------------------------------------------------------------------
    @classmethod
    def from_tables(cls, world: WorldView, trajectory: pa.Table,
                    events: pa.Table | None = None, *, status: str = "complete") -> RunRecords:
        """Build from a trajectory table and an events table (``None``: an older run)."""
        notes: list[str] = []
        traj = _conform(trajectory, TRAJECTORY_SCHEMA, notes, "trajectories")
        order = np.lexsort((_np(traj, "id", 0), _kind_codes(traj, world),
                            _np(traj, "t", 0.0)))
        t = _np(traj, "t", 0.0)[order]
        times, starts = np.unique(t, return_index=True)
        starts = np.append(starts, len(t)).astype(np.int64)
        sup_names = traj.column("support").to_pylist() if traj.num_rows else []
        sup = np.array([SUPPORTS.index(s) if s in SUPPORTS else 0 for s in sup_names],
                       np.int8)[order] if len(sup_names) else np.zeros(0, np.int8)
        kind = _kind_codes(traj, world)[order]
        has_events = events is not None
        if events is None:
            notes.append(f"no {EVENTS} (a run from before events were recorded): "
                         "no hazards, deaths or inspections are shown")
            events = EVENT_SCHEMA.empty_table()
        ev = _conform(events, EVENT_SCHEMA, notes, "events")
        eo = np.argsort(_np(ev, "t", 0.0), kind="stable")
        extra = {}
        for name in EVENT_SCHEMA.names[4:]:
            typ = EVENT_SCHEMA.field(name).type
            if pa.types.is_string(typ):
                extra[name] = np.array(ev.column(name).to_pylist(), dtype=object)[eo]
            else:
                fill = np.nan if pa.types.is_floating(typ) else -1
                extra[name] = _np(ev, name, fill)[eo]
        return cls(
            world=world, times=times.astype(float), starts=starts, kind=kind,
            ids=_np(traj, "id", -1)[order].astype(np.int64),
            x=_np(traj, "x", np.nan)[order].astype(np.float32),
            y=_np(traj, "y", np.nan)[order].astype(np.float32),
            z=_np(traj, "z", 0.0)[order].astype(np.float32), support=sup,
            swarm=_np(traj, "swarm", -1)[order].astype(np.int64),
            leader=_np(traj, "leader", False)[order].astype(bool),
            charge=_np(traj, "charge", np.nan)[order].astype(np.float32),
            state=_np(traj, "state", -1)[order].astype(np.int16),
            action=_np(traj, "action", -1)[order].astype(np.int16),
            dormant=_np(traj, "dormant", False)[order].astype(bool),
            ev_t=_np(ev, "t", 0.0)[eo], ev_kind=np.array(ev.column("kind").to_pylist(),
                                                         dtype=object)[eo],
            ev_x=_np(ev, "x", np.nan)[eo].astype(float),
            ev_y=_np(ev, "y", np.nan)[eo].astype(float),
            ev=extra, status=status, notes=notes, has_events=has_events,
        )

    # -- queries ----------------------------------------------------------------------
    @property
    def start(self) -> float:
        return float(self.times[0]) if len(self.times) else 0.0

    @property
    def end(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def sample_at(self, t: float) -> int:
        """Index of the last sample at or before ``t`` (the first one before the start)."""
        k = int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1
        return max(0, min(k, len(self.times) - 1))

    def rows_at(self, t: float) -> slice:
        """Trajectory rows of the sample in force at ``t``."""
        k = self.sample_at(t)
        return slice(int(self.starts[k]), int(self.starts[k + 1]))

    def events_of(self, kind: str) -> np.ndarray:
        """Row indices of the events of ``kind``, in time order."""
        return np.flatnonzero(self.ev_kind == kind)

    def bot_at(self, bot_id: int, t: float) -> dict[str, Any] | None:
        """What the records say about bot ``bot_id`` at ``t`` (``None``: not alive then)."""
        r = self.rows_at(t)
        hit = np.flatnonzero((self.kind[r] == 0) & (self.ids[r] == bot_id))
        if not len(hit):
            return None
        i = r.start + int(hit[0])
        return {
            "id": int(self.ids[i]), "t": float(self.times[self.sample_at(t)]),
            "x": float(self.x[i]), "y": float(self.y[i]),
            "support": SUPPORTS[int(self.support[i])],
            "swarm": None if self.swarm[i] < 0 else int(self.swarm[i]),
            "leader": bool(self.leader[i]), "charge": float(self.charge[i]),
            "state": None if self.state[i] < 0 else int(self.state[i]),
            "action": None if self.action[i] < 0 else int(self.action[i]),
            "dormant": bool(self.dormant[i]),
        }


def load(run_dir: str | Path) -> RunRecords:
    """Read a run directory for replay.

    Raises:
        ReplayError: no such directory, no manifest, or no trajectory (a run with
            ``output.trajectory_interval: 0``, or one stopped before its files closed).
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise ReplayError(f"{root}: no such run directory")
    try:
        manifest = json.loads((root / MANIFEST).read_text())
    except FileNotFoundError:
        raise ReplayError(f"{root}: no {MANIFEST}: not a run directory of `ecosim run`") from None
    except (OSError, ValueError) as exc:
        raise ReplayError(f"{root / MANIFEST}: unreadable ({exc})") from None
    sc = manifest.get("scenario_resolved") or {}
    world = WorldView.from_scenario(sc)
    traj_path = root / TRAJECTORIES
    if not traj_path.exists():
        status = manifest.get("status", "?")
        why = ("the run is still going or was killed before it closed its files"
               if status == "running" else
               "the scenario had output.trajectory_interval: 0" if
               sc.get("output", {}).get("trajectory_interval", 1) == 0 else
               f"the run ended {status} without writing it")
        raise ReplayError(f"{root}: no {TRAJECTORIES} ({why}); nothing to replay")
    try:
        traj = pq.read_table(traj_path)
        ev_path = root / EVENTS
        events = pq.read_table(ev_path) if ev_path.exists() else None
    except (OSError, pa.ArrowException) as exc:
        raise ReplayError(f"{root}: unreadable records ({type(exc).__name__}: {exc})") from None
    rec = RunRecords.from_tables(world, traj, events, status=str(manifest.get("status", "?")))
    if not len(rec.times):
        raise ReplayError(f"{traj_path}: no samples; nothing to replay")
    if rec.status == "running":
        rec.notes.append("the manifest says running: the run is still going or its process was "
                         f"killed; replaying the {rec.end:g} s it recorded")
    elif rec.status != "complete":
        rec.notes.append(f"the run is {rec.status} ({manifest.get('reason') or 'no reason given'}):"
                         f" replaying the {rec.end:g} s it recorded")
    return rec


# -- helpers ------------------------------------------------------------------------------
def _conform(table: pa.Table, schema: pa.Schema, notes: list[str], what: str) -> pa.Table:
    """``table`` with every column of ``schema`` (missing ones null), cast to its types."""
    missing = [f.name for f in schema if f.name not in table.column_names]
    if missing and table.num_rows:
        notes.append(f"{what} without column(s) {', '.join(missing)} (an older run): "
                     "shown as unknown")
    cols = []
    for f in schema:
        if f.name in table.column_names:
            col = table.column(f.name)
            cols.append(col.cast(f.type) if col.type != f.type else col)
        else:
            cols.append(pa.nulls(table.num_rows, f.type))
    return pa.table(cols, schema=schema)


def _np(table: pa.Table, name: str, fill: Any) -> np.ndarray:
    col = table.column(name)
    if col.null_count:
        col = col.fill_null(fill)
    return col.to_numpy(zero_copy_only=False)


def _kind_codes(traj: pa.Table, world: WorldView) -> np.ndarray:
    names = traj.column("kind").to_pylist() if traj.num_rows else []
    codes = {"bot": 0, **{k: 1 + i for i, k in enumerate(world.adversary_kinds)}}
    return np.array([codes.setdefault(k, len(codes)) for k in names], np.int64)
