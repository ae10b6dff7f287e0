"""The trajectory table (``trajectories.parquet``) from a chunk of samples' columns.

The simulation gathers its samples into columns
(:meth:`~ecosim.world.records.TrajectorySampler.take_columns`: which bots were alive,
who led, the lone bots' states and actions) and the writer process lays them out as
this table: one row per body per sample, each sample's bots then its adversaries,
typed and masked as :data:`TRAJECTORY_SCHEMA` says.  So the ~1.2 ms a 30-sample chunk
costs to build (storm.yaml, ~12 ms a 300 s run) falls on the writer beside the
simulation, not on the simulation.  A module of its own, on numpy and pyarrow only: a
writer started as a fresh interpreter imports it without the world (SimPy, SciPy).

The columns (a dict; numpy arrays unless said):

* ``t_s`` the samples' times; ``n_b``, ``n_a`` the living bots and adversaries in each.
* per living bot, samples in order (``n_b.sum()`` values): ``id``, ``x``, ``y``, ``z``,
  ``support`` (index into ``support_names``), ``swarm`` (-1: none), ``leader`` (bool),
  ``charge``, ``state`` (-1: not decided yet), ``action``, ``dormant`` (bool).
* per adversary (``n_a.sum()`` values): ``adv_id``, ``adv_x``, ``adv_y``, ``adv_kind``
  (index into ``kinds``, where 0 is ``"bot"``).
* ``kinds``, ``support_names``: lists of names.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

__all__ = ["TRAJECTORY_SCHEMA", "trajectory_rows", "trajectory_table"]

#: The trajectory's columns: the first seven are those of earlier runs.
TRAJECTORY_SCHEMA = pa.schema([
    ("t", pa.float64()),
    ("kind", pa.string()),  # "bot" or the adversary population's kind
    ("id", pa.int32()),  # bot uid / adversary index
    ("x", pa.float32()),
    ("y", pa.float32()),
    ("z", pa.float32()),
    ("support", pa.string()),  # ground / tower / wire (adversaries: ground)
    ("swarm", pa.int32()),  # null: not in a swarm (and for adversaries)
    ("leader", pa.bool_()),  # null for adversaries
    ("charge", pa.float32()),  # null for adversaries
    ("state", pa.int8()),  # Table 4 state in force (17 lone); null: not decided yet
    ("action", pa.int8()),  # Table 5 action in force; null: not decided yet
    ("dormant", pa.bool_()),  # shut down; null for adversaries
])


def trajectory_rows(cols: dict[str, Any]) -> int:
    """Rows of the table :func:`trajectory_table` builds from ``cols``."""
    return int(cols["n_b"].sum()) + int(cols["n_a"].sum())


def trajectory_table(cols: dict[str, Any]) -> pa.Table:
    """The chunk's rows: per sample, its bots, then its adversaries."""
    cat = np.concatenate
    t_s, n_b, n_a = cols["t_s"], cols["n_b"], cols["n_a"]
    n = len(t_s)
    bot_t, adv_t = np.repeat(t_s, n_b), np.repeat(t_s, n_a)
    nb, na = int(n_b.sum()), int(n_a.sum())
    order = np.argsort(cat((np.repeat(np.arange(n), n_b) * 2,
                            np.repeat(np.arange(n), n_a) * 2 + 1)), kind="stable")

    def col(name: str, dtype: Any, adv: str | None = None) -> np.ndarray:
        bots = cols[name].astype(dtype, copy=False) if nb else np.zeros(0, dtype)
        other = np.zeros(na, dtype) if adv is None else cols[adv].astype(dtype, copy=False)
        return cat((bots, other))[order]

    is_adv = cat((np.zeros(nb, bool), np.ones(na, bool)))[order]
    state = col("state", np.int8)
    undecided = (state < 0) | is_adv
    swarm = col("swarm", np.int32)
    kind = cat((np.zeros(nb, np.int32), cols["adv_kind"].astype(np.int32)))[order]

    def masked(v: np.ndarray, mask: np.ndarray) -> pa.Array:
        return pa.array(v, mask=mask)

    return pa.table({
        "t": pa.array(cat((bot_t, adv_t))[order]),
        "kind": pa.array(cols["kinds"]).take(pa.array(kind)),
        "id": pa.array(col("id", np.int32, "adv_id")),
        "x": pa.array(col("x", np.float32, "adv_x")),
        "y": pa.array(col("y", np.float32, "adv_y")),
        "z": pa.array(col("z", np.float32)),
        "support": pa.array(list(cols["support_names"])).take(
            pa.array(col("support", np.int32))),
        "swarm": masked(swarm, (swarm < 0) | is_adv),
        "leader": masked(col("leader", bool), is_adv),
        "charge": masked(col("charge", np.float32), is_adv),
        "state": masked(state, undecided),
        "action": masked(col("action", np.int8), undecided),
        "dormant": masked(col("dormant", bool), is_adv),
    }, schema=TRAJECTORY_SCHEMA)
