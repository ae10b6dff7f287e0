"""The decision boundary as data: the step in flight, the world's events, the batch.

The world (:class:`ecosim.world.world.World`) never calls a controller.  It runs SimPy up
to the next decision step and hands out a :class:`Batch`: the swarms that decide now,
their Table 4 state, proximate cause, Table 7 mask and observations, and every
:data:`Event` since the previous batch, in the order they happened.  Whoever drives the
world (our controllers through :class:`ecosim.world.agents.Controllers`, an outside
agent through :func:`ecosim.env.parallel_env`) answers with one Table 5 action per
deciding swarm; the world applies them and reports the Table 6 rewards.

Events carry bot ``uid`` values (never array slots, which are reused).  A driver that
keeps per-swarm learners replays them in order: the knowledge a bot carries (App. A)
travels with :class:`Left` and :class:`Ended` and arrives with :class:`Formed` and
:class:`Joined`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np

from ecosim.errors import EcosimError
from ecosim.world import tables as T

__all__ = [
    "ACTION_MASKS",
    "Batch",
    "EpisodeEnded",
    "Ended",
    "Event",
    "Formed",
    "IllegalActionError",
    "InFlight",
    "Joined",
    "Left",
    "Step",
    "Transition",
    "Transitions",
]

#: Table 7 as masks: ``ACTION_MASKS[s, k - 1]`` is 1 when action ``k`` is in A(s).
ACTION_MASKS = np.zeros((T.N_STATES, 12), np.int8)
for _s, _acts in T.ACTION_SETS.items():
    ACTION_MASKS[_s, [a - 1 for a in _acts]] = 1


_LEGAL = {s: frozenset(a) for s, a in T.ACTION_SETS.items()}
# [s, a]: action a is in A(s), for a = 0 .. 12 and any code outside them clipped to 13
_OUTSIDE = ACTION_MASKS.shape[1] + 1
_IS_LEGAL = np.zeros((T.N_STATES, _OUTSIDE + 1), bool)
_IS_LEGAL[:, 1:_OUTSIDE] = ACTION_MASKS == 1


class IllegalActionError(EcosimError, ValueError):
    """An action outside A(s) (Table 7) was given to a deciding swarm.

    One of the project's errors (:class:`~ecosim.errors.EcosimError`), and a
    ``ValueError`` as before, for callers that catch that."""


@dataclasses.dataclass(slots=True)
class Step:
    """The decision step in flight for one swarm, until its next state is known.

    Attributes:
        s: Table 4 state at the decision.
        a: Table 5 action chosen.
        r: Table 6 reward (set once the step's energy has been spent; 0 until then).
        pc: proximate cause of ``s`` (``tables.PC``).
        t: simulated time of the decision (s).
        extra: the ethogram's ecosystem columns: swarm, leader (uid), size, charge.
    """

    s: int
    a: int
    r: float
    pc: int
    t: float
    extra: dict[str, Any]


class Transition(NamedTuple):
    """A step is complete: ``observe(s, a, r, s_next, pc=pc, t=t, extra=extra)``."""

    swarm: int
    s: int
    a: int
    r: float
    s_next: int
    pc: int
    t: float
    extra: dict[str, Any]


class Transitions(NamedTuple):
    """Steps complete for several swarms at once, as arrays (one row per swarm, in the
    order the world closed them); :meth:`rows` gives them as :class:`Transition` s."""

    swarm: np.ndarray
    s: np.ndarray
    a: np.ndarray
    r: np.ndarray
    s_next: np.ndarray
    pc: np.ndarray
    t: np.ndarray
    leader: np.ndarray
    size: np.ndarray
    charge: np.ndarray

    def __len__(self) -> int:
        return len(self.swarm)

    def rows(self):
        """Each row as a :class:`Transition` (Python scalars, ``extra`` as the ethogram's)."""
        cols = zip(self.swarm.tolist(), self.s.tolist(), self.a.tolist(), self.r.tolist(),
                   self.s_next.tolist(), self.pc.tolist(), self.t.tolist(),
                   self.leader.tolist(), self.size.tolist(), self.charge.tolist())
        for sw, s, a, r, s2, pc, t, leader, size, charge in cols:
            yield Transition(sw, s, a, r, s2, pc, t,
                             {"swarm": sw, "leader": leader, "size": size, "charge": charge})


class Formed(NamedTuple):
    """A swarm formed from lone bots (uids); its learner starts from the leader's knowledge."""

    swarm: int
    members: tuple[int, ...]
    leader: int
    t: float


class Joined(NamedTuple):
    """Bots joined a swarm; a newcomer that became leader brings the knowledge it carries."""

    swarm: int
    newcomers: tuple[int, ...]
    leader: int


class Left(NamedTuple):
    """Bots left a swarm, each carrying a copy of the swarm's knowledge as it is now."""

    swarm: int
    leavers: tuple[int, ...]


class Ended(NamedTuple):
    """A swarm ceased to exist (its last step, if any, came just before as a Transition).

    Its learner ends its episode here; when not ``absorbed_by`` another swarm (a merge,
    followed by a :class:`Joined`), its remaining ``members`` carry its knowledge.
    """

    swarm: int
    members: tuple[int, ...]
    absorbed_by: int | None
    t: float


class EpisodeEnded(NamedTuple):
    """A §7 episode ended: every live learner ends its episode (steps in flight came just
    before as Transitions); ``mean_reward`` and ``decisions`` count the steps observed."""

    index: int  # type: ignore[assignment]  # the field shadows tuple.index, by design
    start: float
    end: float
    mean_reward: float
    decisions: int


Event = Transition | Transitions | Formed | Joined | Left | Ended | EpisodeEnded


@dataclasses.dataclass(slots=True)
class Batch:
    """What the world hands out when it stops at a decision step (arrays over ``swarms``).

    Attributes:
        t: simulated time (s).
        events: everything that happened since the previous batch, in order.
        swarms: ids of the swarms that decide now (empty when the world stopped only to
            deliver events, e.g. at an episode's end).
        s: Table 4 states.
        pc: proximate causes.
        mask: Table 7 masks, ``mask[i, k - 1] == 1`` when action ``k`` is in A(s[i]).
        size: members per swarm.
        charge: mean member charge per swarm.

    The swarms that exist but are climbing (busy, no decision) are those of
    ``world.registry.swarms`` with ``busy`` set.
    """

    t: float
    events: list[Event]
    swarms: np.ndarray
    s: np.ndarray
    pc: np.ndarray
    mask: np.ndarray
    size: np.ndarray
    charge: np.ndarray

    def __len__(self) -> int:
        return len(self.swarms)


def check_actions(batch: Batch, actions: np.ndarray) -> None:
    """Raise :class:`IllegalActionError` naming the first swarm whose action is not in A(s)."""
    if actions.shape != (len(batch),):
        raise IllegalActionError(
            f"expected {len(batch)} actions (one per deciding swarm), got shape {actions.shape}"
        )
    if len(actions) > 16:  # many swarms: one table lookup finds any illegal action
        legal = _IS_LEGAL[batch.s, np.minimum(np.maximum(actions, 0), _OUTSIDE)]
        if np.count_nonzero(legal) == len(legal):
            return
    for i, (s, a) in enumerate(zip(batch.s.tolist(), actions.tolist())):
        if a not in _LEGAL[s]:
            raise IllegalActionError(
                f"swarm_{int(batch.swarms[i])}: action {a} is not available in state {s};"
                f" A({s}) = {list(T.ACTION_SETS[s])} (Table 7)"
            )


class InFlight:
    """The decision step in flight of every swarm, as arrays indexed by swarm id
    (``has[sid]``: swarm ``sid`` has a step awaiting its next state).

    One array per field: a tick opens (closes) its steps with one scatter (gather) of
    each, which costs less than one over the rows of a 2-D array (numpy indexes a whole
    row set through its general, slower path)."""

    _FIELDS = {"s": np.int64, "a": np.int64, "pc": np.int64, "leader": np.int64,
               "size": np.int64, "r": np.float64, "t": np.float64, "charge": np.float64}
    s: np.ndarray
    a: np.ndarray
    pc: np.ndarray
    leader: np.ndarray
    size: np.ndarray
    r: np.ndarray
    t: np.ndarray
    charge: np.ndarray

    def __init__(self) -> None:
        self.has = np.zeros(0, bool)
        for name, dtype in self._FIELDS.items():
            setattr(self, name, np.zeros(0, dtype))

    def fit(self, n: int) -> None:
        """Room for swarm ids below ``n``."""
        if n <= len(self.has):
            return
        cap = max(n, 2 * len(self.has), 64)
        for name in ("has", *self._FIELDS):
            old = getattr(self, name)
            grown = np.zeros(cap, old.dtype)
            grown[: len(old)] = old
            setattr(self, name, grown)

    def open(self, ids, s, a, pc, t, leader, size, charge) -> None:
        """Steps start for swarms ``ids`` (reward 0 until the energy is spent)."""
        self.fit(int(ids.max()) + 1)
        self.has[ids] = True
        self.s[ids], self.a[ids], self.pc[ids] = s, a, pc
        self.leader[ids], self.size[ids] = leader, size
        self.r[ids], self.t[ids], self.charge[ids] = 0.0, t, charge

    def step(self, sid: int) -> Step | None:
        """Swarm ``sid``'s step in flight as a :class:`Step` (a copy), or None."""
        if sid >= len(self.has) or not self.has[sid]:
            return None
        return Step(int(self.s[sid]), int(self.a[sid]), float(self.r[sid]), int(self.pc[sid]),
                    float(self.t[sid]), {"swarm": sid, "leader": int(self.leader[sid]),
                                         "size": int(self.size[sid]),
                                         "charge": float(self.charge[sid])})

    def close(self, ids: np.ndarray, s_next: np.ndarray) -> Transitions:
        """The steps of ``ids`` end in ``s_next``: one Transitions event."""
        self.has[ids] = False
        # gathers by take: a fraction of the cost of indexing by an array
        return Transitions(ids.copy(), self.s.take(ids), self.a.take(ids), self.r.take(ids),
                           np.asarray(s_next, np.int64).copy(), self.pc.take(ids),
                           self.t.take(ids), self.leader.take(ids), self.size.take(ids),
                           self.charge.take(ids))
