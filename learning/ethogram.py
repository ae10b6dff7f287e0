"""The ethogram: the decision table a controller keeps for the current episode (§7).

Each decision step adds one row per action of A(s): the chosen action with ``d = 1`` and
each rejected action with ``d = 0`` (§7: "decisions (actions chosen and actions rejected)";
Table 1 shows such pairs).  Recording must not slow ``act``/``observe`` down, so a step is
stored as one tuple and expanded into columns only when the episode ends.

Columns (DESIGN.md, Ethograms):

======== =====================================================================
episode  episode number (0-based) of the controller
t        time of the decision (simulated seconds; the step index if none given)
agent    id of the deciding agent (swarm id, tracker id)
s        state
pc       proximate cause (§6.1); ``-1`` when the environment gives none
a        action (one row per action of A(s))
p        preference p(s, a) in force when the decision was made (Table 1; the
         preference methods' ``record_p="updated"`` records it after the step's
         update instead), or the action value for the Monte Carlo methods
q        state-action value estimate where the method has one, NaN otherwise
r        reward received (0 on rejected rows)
d        decision: 1 chosen, 0 rejected (or by reward, see ``decide_by_reward``)
r_ref    reference reward in force at the step (NaN where the method has none)
======== =====================================================================

Callers may add per-step columns (the ecosystem adds ``leader``, ``size``, ``charge``)
through the ``extra`` mapping of :meth:`EthogramRecorder.record`.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pandas only when asked for: the run's writer process imports this
    import pandas as pd  # module and writes Arrow tables, so it never loads pandas (~40 MB)

__all__ = ["CORE_COLUMNS", "Ethogram", "EthogramRecorder"]

CORE_COLUMNS: tuple[str, ...] = (
    "episode", "t", "agent", "s", "pc", "a", "p", "q", "r", "d", "r_ref",
)


def _label_array(values: list[Hashable]) -> np.ndarray:
    """Integer labels stay integers; anything else becomes strings (Parquet needs one type)."""
    # the same test as per value, made once per distinct type (ethograms are long)
    types = set(map(type, values))
    if all(issubclass(t, (int, np.integer)) and not issubclass(t, bool) for t in types):
        return np.asarray(values, dtype=np.int64)
    return np.asarray([str(v) for v in values], dtype=object)


@dataclass
class Ethogram:
    """A finished ethogram: named, equal-length numpy columns.

    Cheap to build (no pandas until asked), and convertible with :meth:`to_pandas` and
    :meth:`to_arrow`.  ``learning.roughsets`` accepts the DataFrame form.
    """

    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return 0 if not self.columns else len(next(iter(self.columns.values())))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    @property
    def column_names(self) -> list[str]:
        return list(self.columns)

    def to_pandas(self) -> pd.DataFrame:
        """The ethogram as a DataFrame with a default RangeIndex (rows x0, x1, ...)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def to_arrow(self):  # -> pyarrow.Table; imported lazily, see learning/records.py
        import pyarrow as pa

        return pa.table({k: pa.array(v) for k, v in self.columns.items()})

    @classmethod
    def concat(cls, parts: Sequence[Ethogram]) -> Ethogram:
        """Stack ethograms that share their columns (e.g. every swarm's, for one file)."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls({})
        if len(parts) == 1:  # nothing to stack: the same columns (no copy)
            return cls(dict(parts[0].columns))
        names = parts[0].column_names
        for p in parts[1:]:
            if p.column_names != names:
                raise ValueError(
                    f"cannot concatenate ethograms with columns {names} and {p.column_names}"
                )
        return cls({n: np.concatenate([p.columns[n] for p in parts]) for n in names})


class EthogramRecorder:
    """Collects decision steps during an episode and expands them at its end.

    Args:
        agent: id written in the ``agent`` column.
        decide_by_reward: if true, ``d = 1`` on every row whose reward reaches the
            reference reward in force (``r >= r_ref``) instead of marking the chosen
            action (DESIGN.md: an option for experiments on the acceptance rule).
    """

    __slots__ = ("agent", "decide_by_reward", "episode", "_steps", "_extra_names")

    def __init__(self, agent: Hashable = 0, *, decide_by_reward: bool = False) -> None:
        self.agent = agent
        self.decide_by_reward = decide_by_reward
        self.episode = 0
        self._steps: list[tuple] = []
        self._extra_names: list[str] = []

    def __len__(self) -> int:
        """Number of decision steps recorded so far in this episode."""
        return len(self._steps)

    def record(
        self,
        t: float | None,
        s: Hashable,
        pc: Hashable | None,
        actions: Sequence[Hashable],
        chosen: int,
        p: Sequence[float],
        q: Sequence[float] | None,
        r: float,
        r_ref: float,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        """Store one decision step; ``chosen`` is the index of the action taken in ``actions``."""
        if extra:
            for k in extra:
                if k not in self._extra_names:
                    self._extra_names.append(k)
        self._steps.append(
            (len(self._steps) if t is None else t, s, -1 if pc is None else pc,
             tuple(actions), chosen, tuple(p), None if q is None else tuple(q),
             float(r), float(r_ref), extra)
        )

    def steps(self) -> list[tuple]:
        """The raw step tuples of the current episode (for methods that learn at its end)."""
        return self._steps

    def finish(self) -> Ethogram:
        """Expand the episode's steps into an :class:`Ethogram`, then start the next episode."""
        steps, self._steps = self._steps, []
        episode = self.episode
        self.episode += 1
        if not steps:
            return Ethogram({})
        n_per = np.fromiter((len(st[3]) for st in steps), dtype=np.int64, count=len(steps))
        n = int(n_per.sum())
        t = np.repeat(np.fromiter((st[0] for st in steps), float, len(steps)), n_per)
        s_rep = [st[1] for st in steps for _ in st[3]]
        pc_rep = [st[2] for st in steps for _ in st[3]]
        a = [x for st in steps for x in st[3]]
        p = np.fromiter((x for st in steps for x in st[5]), float, n)
        q = np.fromiter(
            (x for st in steps for x in (st[6] if st[6] is not None else (np.nan,) * len(st[3]))),
            float, n,
        )
        starts = np.concatenate(([0], np.cumsum(n_per)[:-1]))
        chosen_rows = starts + np.fromiter((st[4] for st in steps), np.int64, len(steps))
        r_step = np.fromiter((st[7] for st in steps), float, len(steps))
        r = np.zeros(n)
        r[chosen_rows] = r_step
        r_ref = np.repeat(np.fromiter((st[8] for st in steps), float, len(steps)), n_per)
        if self.decide_by_reward:
            d = (r >= np.nan_to_num(r_ref, nan=-np.inf)).astype(np.int8)
        else:
            d = np.zeros(n, dtype=np.int8)
            d[chosen_rows] = 1
        cols: dict[str, np.ndarray] = {
            "episode": np.full(n, episode, dtype=np.int64),
            "t": t,
            "agent": _label_array([self.agent]).repeat(n),
            "s": _label_array(s_rep),
            "pc": _label_array(pc_rep),
            "a": _label_array(a),
            "p": p,
            "q": q,
            "r": r,
            "d": d,
            "r_ref": r_ref,
        }
        for name in self._extra_names:
            vals = [(st[9] or {}).get(name) for st in steps]
            types = set(map(type, vals))
            if all(issubclass(t, (int, float, np.number)) for t in types):
                cols[name] = np.repeat(np.asarray(vals, dtype=float if any(
                    issubclass(t, (float, np.floating)) for t in types) else np.int64), n_per)
            else:
                cols[name] = np.repeat(np.asarray([None if v is None else str(v) for v in vals],
                                                  dtype=object), n_per)
        return Ethogram(cols)
