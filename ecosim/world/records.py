"""What the world records for pictures: trajectory samples and the event log.

Two parts, each with its own small interface, so that a hook in the world is one call:

* :class:`EventLog` -- ``events.emit(kind, t, x=None, y=None, **fields)`` adds one row
  (or one row per element when ``x``/``y``/a field is an array) to ``events.parquet``.
  :data:`EVENT_KINDS` lists every kind and the fields it carries; an unknown kind or
  field is a programming error (``ValueError``), so a typo never writes a silent column.
* :class:`TrajectorySampler` -- a SimPy process that samples every bot and adversary
  every ``interval`` seconds (long format, one row per body per sample) with what a
  picture needs: position, support, swarm, leader flag, charge, Table 4 state and the
  last action; for adversaries, their kind.

Both hand out what they hold as a pyarrow table and forget it (``take()``), so the run
writes them in pieces (memory stays flat) with the same atomic rules as the ethograms;
the sampler also hands out its samples as columns (``take_columns()``) for the run's
writer process to lay out as the same table (:mod:`ecosim.trajectory_table`).
The columns are documented in docs/ecosystem.md ("What a run records").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import simpy

from ecosim.trajectory_table import TRAJECTORY_SCHEMA, trajectory_table
from ecosim.world.grid import ranges
from ecosim.world.tables import State

if TYPE_CHECKING:
    from ecosim.world.adversaries import Adversaries
    from ecosim.world.bots import Bots
    from ecosim.world.swarms import SwarmRegistry

__all__ = [
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "LONE_STATE",
    "NULL_LOG",
    "TRAJECTORY_SCHEMA",
    "EventLog",
    "TrajectorySampler",
]

LONE_STATE = int(State.ALONE)  # Table 4: not in a swarm (17)

#: Event columns beyond ``t``, ``kind``, ``x``, ``y`` (all nullable), with their types.
EVENT_COLUMNS: dict[str, pa.DataType] = {
    "bot": pa.int64(),  # bot uid (the trajectory's id)
    "swarm": pa.int64(),  # swarm id (the trajectory's swarm, the ethogram's swarm)
    "other": pa.int64(),  # the other swarm (merged into), or the previous leader uid
    "leader": pa.int64(),  # leader uid
    "size": pa.int32(),  # members
    "tower": pa.int32(),  # tower index (in the order of the scenario's lines)
    "fault": pa.int32(),  # EMF fault id
    "adversary": pa.int32(),  # adversary index (the trajectory's id for adversaries)
    "victims": pa.int32(),  # bots hurt
    "killed": pa.int32(),  # bots destroyed
    "dismounted": pa.int32(),  # swarms forced off their wire
    "episode": pa.int32(),
    "steps": pa.int32(),  # decision steps observed in the episode
    "reward": pa.float64(),  # sum of their rewards
    "cause": pa.string(),  # cause of death: adversary, lightning, wind, dormant
}

#: kind -> the fields it carries (besides t, and x, y where it has a position).
EVENT_KINDS: dict[str, tuple[str, ...]] = {
    "storm_start": (),
    "storm_end": (),
    "strike": ("victims", "killed", "dismounted"),
    "emf_fault": ("fault",),
    "emf_reported": ("fault", "swarm"),
    "emf_end": ("fault",),
    "attack": ("adversary", "victims", "killed"),
    "death": ("bot", "cause", "swarm"),
    "arrival": ("bot",),
    "swarm_formed": ("swarm", "size", "leader"),
    "swarm_merged": ("swarm", "other", "size"),
    "swarm_dispersed": ("swarm", "size"),
    "swarm_dissolved": ("swarm", "size"),
    "leader_change": ("swarm", "leader", "other"),
    "inspection": ("tower", "swarm"),
    "mount": ("swarm", "tower", "size"),
    "dismount": ("swarm", "size"),
    "blown_off": ("bot", "swarm"),
    "episode_end": ("episode", "steps", "reward"),
}

_BASE = {"t": pa.float64(), "kind": pa.string(), "x": pa.float32(), "y": pa.float32()}
EVENT_SCHEMA = pa.schema([*_BASE.items(), *EVENT_COLUMNS.items()])



#: Identifier columns: a negative value (the world's "none", e.g. swarm -1) is written null.
_ID_COLUMNS = ("bot", "swarm", "other", "leader", "tower", "fault", "adversary")


class EventLog:
    """Rows of ``events.parquet``, kept until :meth:`take`.

    Args:
        clock: returns the simulated time now (for :meth:`now`).
        enabled: when False, :meth:`emit` records nothing (``output.events: false``).
    """

    def __init__(self, clock: Callable[[], float] = lambda: 0.0, *, enabled: bool = True) -> None:
        self._rows: list[tuple[str, Any, Any, Any, dict[str, Any]]] = []
        self._clock = clock
        self.enabled = enabled
        self.count = 0

    def now(self) -> float:
        """Simulated time now (for parts that do not hold the environment)."""
        return float(self._clock())

    def __len__(self) -> int:
        return len(self._rows)

    def emit(self, kind: str, t: float | np.ndarray, x: Any = None, y: Any = None,
             **fields: Any) -> None:
        """Record an event of ``kind`` at time ``t`` (at ``(x, y)`` if it has a position).

        Arrays (``t``, ``x``, ``y`` or any field) make one row per element; scalars are
        repeated.

        Raises:
            ValueError: an unknown kind, or a field the kind does not carry.
        """
        allowed = EVENT_KINDS.get(kind)
        if allowed is None:
            raise ValueError(f"unknown event kind {kind!r} (known: {', '.join(EVENT_KINDS)})")
        extra = set(fields) - set(allowed)
        if extra:
            raise ValueError(f"event {kind!r} has no field(s) {sorted(extra)} (it has {allowed})")
        if self.enabled:
            self._rows.append((kind, t if isinstance(t, np.ndarray) else float(t), x, y, fields))

    def recent(self, since: float) -> EventLog:
        """A log of the rows kept from time ``since`` on (for a live picture; nothing taken)."""
        out = EventLog(self._clock)
        for row in reversed(self._rows):
            t = row[1]
            if not isinstance(t, np.ndarray) and t < since:
                break
            out._rows.append(row)
        out._rows.reverse()
        return out

    def take(self) -> pa.Table:
        """The rows so far as a table (schema :data:`EVENT_SCHEMA`); then forget them."""
        rows, self._rows = self._rows, []
        cols: dict[str, list] = {name: [] for name in EVENT_SCHEMA.names}
        for kind, t, x, y, fields in rows:
            n = _length(t, x, y, *fields.values())
            cols["kind"].extend([kind] * n)
            cols["t"].extend(_spread(t, n))
            cols["x"].extend(_spread(x, n))
            cols["y"].extend(_spread(y, n))
            for name, col in cols.items():
                if name in _BASE:
                    continue
                v = fields.get(name)
                if v is None:  # most columns of most rows: no work but the padding
                    col.extend([None] * n)
                    continue
                vals = _spread(v, n)
                if name in _ID_COLUMNS:
                    vals = [None if u is None or u < 0 else u for u in vals]
                col.extend(vals)
        self.count += len(cols["t"])
        return pa.table({k: pa.array(v, type=EVENT_SCHEMA.field(k).type) for k, v in cols.items()},
                        schema=EVENT_SCHEMA)


#: What a part holds before the simulation gives it the run's log (records nothing).
NULL_LOG = EventLog(enabled=False)


def _length(*values: Any) -> int:
    n = 1
    for v in values:
        if isinstance(v, (np.ndarray, list, tuple)):
            n = len(v)
    return n


def _spread(v: Any, n: int) -> list:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return list(v)
    if isinstance(v, np.generic):
        v = v.item()
    return [v] * n


class TrajectorySampler:
    """Samples bots and adversaries every ``interval`` seconds (a SimPy process).

    Args:
        env: the simulation environment.
        bots, registry, adversaries: the parts sampled.
        interval: seconds between samples (0: no samples; :meth:`decided` still works).

    The swarm's Table 4 state and action come from :meth:`decided`, called by the
    decision step; a lone bot is in state 17 and its action is its rule's (recharge,
    search, or shut down when dormant).
    """

    def __init__(self, env: simpy.Environment, bots: Bots, registry: SwarmRegistry,
                 adversaries: Adversaries, interval: float) -> None:
        self.env = env
        self.bots = bots
        self.registry = registry
        self.adversaries = adversaries
        self.interval = float(interval)
        self.kinds = ["bot", *adversaries.kinds]
        # by swarm id; the last entry stays -1 (a swarm that has not decided yet)
        self._state = np.full(64, -1, np.int8)
        self._action = np.full(64, -1, np.int8)
        self._chunks: list = []  # raw samples (tuples of arrays), or one built table
        self._decided: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        if self.interval > 0:
            env.process(self._run())

    def decided(self, swarm_ids: np.ndarray, s: np.ndarray, a: np.ndarray) -> None:
        """The swarms ``swarm_ids`` are in states ``s`` and chose actions ``a`` (kept as
        given and folded in at the next sample: a tick pays only for an append)."""
        self._decided.append((swarm_ids, s, a))
        if len(self._decided) > 64:  # no sample for a while (sampling off): stay bounded
            self._fold()

    def _fold(self) -> None:
        """Apply the decisions since the last sample in order, so the latest per swarm
        wins (a swarm decides at most once per call of :meth:`decided`)."""
        if not self._decided:
            return
        # the largest id given out bounds the ids decided (no pass over them: a max of
        # each was half a sample's cost)
        top = self.registry.ids_issued - 1
        if top >= len(self._state) - 1:
            grow = max(top + 2, 2 * len(self._state)) - len(self._state)
            self._state = np.concatenate([self._state, np.full(grow, -1, np.int8)])
            self._action = np.concatenate([self._action, np.full(grow, -1, np.int8)])
        state, action = self._state, self._action
        for ids, s, a in self._decided:
            state[ids] = s
            action[ids] = a
        self._decided.clear()

    def _run(self):
        k = 0
        while True:
            self.sample(float(self.env.now))
            k += 1
            yield self.env.timeout(k * self.interval - self.env.now)

    def sample(self, t: float) -> None:
        """Record every living bot and every adversary at time ``t``.

        Only whole-array copies here (a sample is ~17 numpy calls, a few microseconds
        each): which bots are alive, who leads, and the lone bots' states and actions
        are worked out once per :meth:`take`, over all the samples it hands out (done
        per sample, with fancy indexing, that was ~30 calls and 1.5-2 % of the
        simulation's CPU in a storm.yaml run).
        """
        self._fold()
        b, a = self.bots, self.adversaries
        sw = b.swarm.copy()
        # the decided state and action of each bot's swarm now (a non-member's entry is
        # any, replaced by its lone state and action when the table is built; an id past
        # the table clips to the last entry, the -1 of a swarm that has not decided)
        self._chunks.append((
            t, b.alive.copy(), b.uid.copy(), b.x.copy(), b.y.copy(), b.z.copy(),
            b.support.copy(), sw, self.registry.roster.leader.take(sw, mode="wrap"),
            b.charge.copy(), self._state.take(sw, mode="clip"),
            self._action.take(sw, mode="clip"), b.activity.copy(), b.dormant.copy(),
            a.pop.copy(), a.x.copy(), a.y.copy(),
        ))

    def peek(self) -> pa.Table:
        """The samples so far as one table (kept)."""
        if not self._chunks:
            return TRAJECTORY_SCHEMA.empty_table()
        if not isinstance(self._chunks[0], pa.Table) or len(self._chunks) > 1:
            self._chunks = [self._table(self._chunks)]
        return self._chunks[0]

    def _table(self, chunks: list) -> pa.Table:
        tables = [c for c in chunks if isinstance(c, pa.Table)]
        raw = [c for c in chunks if not isinstance(c, pa.Table)]
        if raw:
            tables.append(trajectory_table(self._gather(raw)))
        return pa.concat_tables(tables).combine_chunks() if len(tables) > 1 else tables[0]

    def _gather(self, raw: list[tuple]) -> dict[str, Any]:
        """The raw samples as the columns :func:`~ecosim.trajectory_table.trajectory_table`
        lays out: the living bots' (with who leads, and the lone bots' state and action)
        and the adversaries', each over all the samples."""
        from ecosim.world.bots import RECHARGE, SHUTDOWN, SUPPORT_NAMES  # bots import us

        cat = np.concatenate
        alive = cat([c[1] for c in raw])

        def living(k: int) -> np.ndarray:  # column k of the samples' living bots
            return cat([c[k] for c in raw])[alive]

        # each bot's index in its sample (a leader is the bot the roster names)
        sizes = np.array([len(c[1]) for c in raw])
        index = ranges(np.zeros(len(raw), np.int64), sizes)[1][alive]
        sw, act, dormant = living(7), living(12), living(13)
        member = sw >= 0
        lone_action = np.where(dormant | (act == SHUTDOWN), 2, np.where(act == RECHARGE, 1, 3))
        n_a = np.array([len(c[14]) for c in raw])
        na = int(n_a.sum())
        return {
            "t_s": np.array([c[0] for c in raw], float),
            "n_b": np.array([np.count_nonzero(c[1]) for c in raw]), "n_a": n_a,
            "id": living(2), "x": living(3), "y": living(4), "z": living(5),
            "support": living(6), "swarm": sw, "leader": member & (living(8) == index),
            "charge": living(9), "state": np.where(member, living(10), LONE_STATE),
            "action": np.where(member, living(11), lone_action), "dormant": dormant,
            "adv_id": cat([np.arange(len(c[14])) for c in raw]) if na else np.zeros(0, np.int64),
            "adv_x": cat([c[15] for c in raw]) if na else np.zeros(0),
            "adv_y": cat([c[16] for c in raw]) if na else np.zeros(0),
            "adv_kind": 1 + (cat([c[14] for c in raw]) if na else np.zeros(0, np.int64)),
            "kinds": self.kinds, "support_names": list(SUPPORT_NAMES),
        }

    def snapshot(self, t: float) -> pa.Table:
        """One sample of the world at ``t``, as a table (the samples kept are untouched)."""
        kept, self._chunks = self._chunks, []
        try:
            self.sample(t)
            return self.take()
        finally:
            self._chunks = kept

    def take(self) -> pa.Table:
        """The samples so far as one table; then forget them."""
        table, self._chunks = self.peek(), []
        return table

    def take_columns(self) -> dict[str, Any] | pa.Table:
        """The samples so far as the columns :func:`~ecosim.trajectory_table.trajectory_table`
        builds the same table from (for the writer process to build it); then forget them.
        A table when :meth:`peek` has built one already."""
        chunks, self._chunks = self._chunks, []
        if not chunks:
            return TRAJECTORY_SCHEMA.empty_table()
        if any(isinstance(c, pa.Table) for c in chunks):
            return self._table(chunks)
        return self._gather(chunks)
