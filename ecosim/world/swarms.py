"""Swarms: formation, merging, dispersal, leaders and the knowledge that travels with bots.

Rules (App. A, DESIGN.md "The ecosystem"):

* Bots within sensor range of each other are linked; a connected group (pairs from a
  :func:`~ecosim.world.grid.neighbour_index` + :func:`components`, array
  hook-and-compress, rebuilt every tick for all bots at once) of at least ``min_size``
  bots is a swarm.  Only bots at the same level are linked (on the ground, or on
  wires); shut-down bots, bots climbing, and bots moving apart after a dispersal are not.
* A group holding several swarms merges into one; lone bots in a swarm's group join it.
* A group over ``max_size`` disperses: every swarm in it dissolves and its bots move
  apart for ``disperse_time`` seconds, joining nothing meanwhile.
* A swarm whose members drift into several groups keeps the leader's group; the others
  leave.  A swarm left with fewer than ``min_size`` members dissolves.
* The leader is the member that has survived longest (earliest birth; lowest id on a
  tie), re-elected whenever members join, leave or die.
* Knowledge lives with the leader: a new swarm's controller starts from a copy of the
  knowledge its leader carries (a fresh controller if it carries none); bots leaving a
  swarm (or left when it dissolves) each carry a copy of the swarm's knowledge; a bot
  joining a swarm drops its own copy, unless it becomes the leader, in which case the
  swarm takes on the knowledge it brings (§14: "new members can bring experience").
  On a merge, the swarm whose leader is oldest absorbs the others.

The registry holds no controllers: it reports each change as an event
(:mod:`ecosim.world.boundary`: Formed, Joined, Left, Ended, with bot uids) and whoever
keeps the learners (:class:`ecosim.world.agents.Controllers`) moves the knowledge.
Dead bots carry nothing, so they are left out of Left and Ended.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import attrgetter

import numpy as np

from ecosim.scenario.schema import SwarmRule
from ecosim.world.boundary import Ended, Event, Formed, InFlight, Joined, Left, Step
from ecosim.world.bots import TOWER, WIRE, Bots
from ecosim.world.grid import CellGrid, TreeIndex, arange, neighbour_index, ranges
from ecosim.world.records import NULL_LOG

__all__ = ["Roster", "Swarm", "SwarmRegistry", "gather"]

_ID = attrgetter("id")


def components(n: int, pairs: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """Connected components of ``n`` nodes joined by ``pairs`` (k x 2): (count, labels,
    each component's smallest node).

    Hook-and-shortcut on arrays: every edge hooks the larger of its two ends' pointers onto
    the smaller (the smallest when several hook one node), then pointers jump twice, so
    the cost is a few vectorised passes over the edges.  Pointers only ever point down, so
    a component's root is its smallest node, and labels are numbered in the order of those
    roots, as ``scipy.sparse.csgraph.connected_components`` numbers them, at a fraction of
    the cost of building a sparse matrix for a few hundred edges.
    """
    parent = np.arange(n)
    i, j = pairs[:, 0], pairs[:, 1]
    while len(i):
        pi, pj = parent.take(i), parent.take(j)
        lo, hi = np.minimum(pi, pj), np.maximum(pi, pj)
        # done when both ends of every edge point to one node: that node is then in the
        # component too, so it points to itself, the component's root
        if not np.count_nonzero(lo != hi):
            break
        # a minimum, not an assignment: an edge already settled (lo == hi) leaves its node
        # as it is, whatever the order of the edges; no pass to leave such edges out
        np.minimum.at(parent, hi, lo)
        # no full compression per hook (a convergence test per jump): the test above
        # finds what is left
        parent = parent.take(parent)
        parent = parent.take(parent)
    roots = (parent == arange(n)).nonzero()[0]
    rank = np.zeros(n, np.int64)
    rank[roots] = arange(len(roots))
    return len(roots), rank.take(parent), roots


def _centre(b: Bots, members: np.ndarray) -> tuple[float | None, float | None]:
    """Where a swarm is, for its events (no position once it has no members)."""
    if not len(members):
        return None, None
    return _mean(b.x[members]), _mean(b.y[members])


def _mean(v: np.ndarray) -> float:
    """``float(v.mean())`` without the method's overhead: the same sum, divided the same way."""
    return float(np.add.reduce(v) / len(v))


def _means(v: np.ndarray, start: np.ndarray, size: np.ndarray) -> np.ndarray:
    """:func:`_mean` of each run ``v[start : start + size]``.  numpy adds fewer than 8
    numbers in order (more pairwise), so runs that short are summed a position at a time,
    all together; longer ones one by one."""
    out = np.empty(len(size))
    short = (size < 8).nonzero()[0]
    at, n = start[short], size[short]
    acc = v[at]
    for j in range(1, int(n.max(initial=1))):
        more = (n > j).nonzero()[0]
        acc[more] += v[at[more] + j]
    out[short] = acc / n
    for i in (size >= 8).nonzero()[0].tolist():
        out[i] = _mean(v[start[i] : start[i] + size[i]])
    return out


class Roster:
    """Every swarm's members and leader by swarm id, the members in one flat array (each
    swarm's a run, ascending, from ``start[sid]``, ``size[sid]`` long): those of a list of
    swarms come out in a few array passes instead of one concatenation of their arrays.
    A swarm's new members go at the end; the runs are packed again when the array is full.
    """

    def __init__(self) -> None:
        self.flat = np.zeros(1024, np.int64)
        self.end = 0  # where the next run goes
        self.start = np.zeros(64, np.int64)
        self.size = np.zeros(64, np.int64)
        self.leader = np.full(64, -1, np.int64)

    def fit(self, n_ids: int) -> None:
        """Room for swarm ids below ``n_ids``."""
        if n_ids > len(self.size):
            add = max(n_ids, 2 * len(self.size)) - len(self.size)
            self.start = np.append(self.start, np.zeros(add, np.int64))
            self.size = np.append(self.size, np.zeros(add, np.int64))
            self.leader = np.append(self.leader, np.full(add, -1, np.int64))

    def put(self, sids: np.ndarray, members: np.ndarray, sizes: np.ndarray) -> None:
        """Swarms ``sids`` have the members ``members`` (their runs one after another, of
        ``sizes``)."""
        self.fit(int(sids.max()) + 1)
        self.size[sids] = 0  # the runs they had are dropped (packing leaves them out)
        if self.end + len(members) > len(self.flat):
            self._pack(len(members))
        self.flat[self.end : self.end + len(members)] = members
        self.start[sids] = self.end + sizes.cumsum() - sizes
        self.size[sids] = sizes
        self.end += len(members)

    def put_one(self, sid: int, members: np.ndarray) -> None:
        """:meth:`put` for one swarm (a swarm's members changed)."""
        n = len(members)
        self.fit(sid + 1)
        self.size[sid] = 0
        if self.end + n > len(self.flat):
            self._pack(n)
        self.flat[self.end : self.end + n] = members
        self.start[sid], self.size[sid] = self.end, n
        self.end += n

    def drop(self, sid: int) -> None:
        """Swarm ``sid`` is gone."""
        self.size[sid] = 0
        self.leader[sid] = -1

    def _pack(self, room: int) -> None:
        live = np.flatnonzero(self.size)
        _, at = ranges(self.start[live], self.size[live])
        kept = self.flat[at]
        self.flat = np.zeros(max(len(self.flat), 2 * (len(kept) + room)), np.int64)
        self.flat[: len(kept)] = kept
        self.start[live] = np.cumsum(self.size[live]) - self.size[live]
        self.end = len(kept)

    def gather(self, sids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(members one swarm after another, the position in ``sids`` of each one's swarm,
        each swarm's size, each swarm's leader) of swarms ``sids``."""
        size = self.size.take(sids)
        seg, at = ranges(self.start.take(sids), size)
        return self.flat.take(at), seg, size, self.leader.take(sids)


class Swarm:
    """One swarm: members and leader (its step in flight is in ``World.inflight``), also
    kept in its registry's :class:`Roster`."""

    __slots__ = ("_inflight", "_leader", "_members", "_roster", "busy", "formed", "id")

    def __init__(self, sid: int, members: np.ndarray, t: float, roster: Roster,
                 inflight: InFlight | None = None) -> None:
        self.id = sid
        self._members = np.asarray(members, np.int64)
        self._leader = -1
        self.busy = False
        self.formed = t
        self._inflight = inflight
        self._roster = roster  # the registry writes its first members and leader there

    @property
    def members(self) -> np.ndarray:
        """The member bots, ascending."""
        return self._members

    @members.setter
    def members(self, m: np.ndarray) -> None:
        self._members = m
        self._roster.put_one(self.id, m)

    @property
    def leader(self) -> int:
        """The leader bot (-1 before the first election)."""
        return self._leader

    @leader.setter
    def leader(self, bot: int) -> None:
        self._leader = bot
        self._roster.leader[self.id] = bot

    @property
    def step(self) -> Step | None:
        """The decision step awaiting its next state (a copy), or None."""
        return None if self._inflight is None else self._inflight.step(self.id)

    def __repr__(self) -> str:
        return f"Swarm(id={self.id}, members={self.members.tolist()}, leader={self.leader})"


def gather(swarms: list[Swarm], sids: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`Roster.gather` for swarms of one registry (in their order; ``sids``: their
    ids, when the caller has them already)."""
    if not swarms:
        return (np.zeros(0, np.int64),) * 4
    if sids is None:
        sids = np.fromiter(map(_ID, swarms), np.int64, len(swarms))
    return swarms[0]._roster.gather(sids)


class SwarmRegistry:
    """All swarms, and the per-tick membership update.

    Args:
        bots: the population.
        rule: min/max size and dispersal time.
        sensor_range: bots within this distance are linked.
        events: the world's event log; every change is appended to it.
        on_end: called with a swarm just before it ceases to exist (its step in flight
            ends there, in state 17).
    """

    def __init__(
        self,
        bots: Bots,
        rule: SwarmRule,
        sensor_range: float,
        events: list[Event],
        on_end: Callable[[Swarm], None],
    ) -> None:
        self.event_log = NULL_LOG
        self.bots = bots
        self.rule = rule
        self.range = float(sensor_range)
        self.events = events
        self.on_end = on_end
        #: every swarm's decision step in flight, by swarm id (the world fills it)
        self.inflight = InFlight()
        self.roster = Roster()
        self.swarms: dict[int, Swarm] = {}
        self._next_id = 0
        self.stats = {
            "swarms_formed": 0,
            "swarms_merged": 0,
            "swarms_dispersed": 0,
            "swarms_dissolved": 0,
            "members_left": 0,
            "members_joined": 0,
        }
        # this tick's grid over the linked bots (reused by the lone bots' search), the
        # linked bots (ascending) and the size of each one's group
        self.grid: CellGrid | TreeIndex | None = None
        self.grid_idx = np.zeros(0, np.int64)
        self.grid_group = np.zeros(0, np.int64)

    @property
    def ids_issued(self) -> int:
        """Swarm ids given out so far: every swarm's id is below this (ids only grow)."""
        return self._next_id

    # -- elementary changes -------------------------------------------------------------
    def elect(self, sw: Swarm) -> int:
        """Make the longest-surviving member leader; return the new leader."""
        m, old, b = sw.members, sw.leader, self.bots
        # the earliest birth, the lowest index on a tie: members are ascending, and argmin
        # names the first of the smallest
        sw.leader = int(m[np.argmin(b.born[m])])
        if 0 <= old != sw.leader:
            self.event_log.emit("leader_change", self.event_log.now(), b.x[sw.leader],
                                b.y[sw.leader], swarm=sw.id, leader=b.uid[sw.leader],
                                other=b.uid[old])
        return sw.leader

    def _uids(self, idx: np.ndarray) -> tuple[int, ...]:
        return tuple(self.bots.uid[idx].tolist())

    def _carriers(self, idx: np.ndarray) -> tuple[int, ...]:
        return self._uids(idx[self.bots.alive[idx]])

    def join(self, sw: Swarm, newcomers: np.ndarray) -> None:
        """Add bots to ``sw`` and re-elect; a newcomer that becomes leader brings its knowledge."""
        b = self.bots
        newcomers = np.asarray(newcomers, np.int64)
        sw.members = np.sort(np.concatenate((sw.members, newcomers)))  # newcomers: not members
        b.swarm[newcomers] = sw.id
        leader = self.elect(sw)
        self.events.append(Joined(sw.id, self._uids(newcomers), int(b.uid[leader])))
        self.stats["members_joined"] += len(newcomers)

    def leave(self, sw: Swarm, leavers: np.ndarray, t: float) -> None:
        """Bots leave ``sw`` carrying a copy of its knowledge; a swarm left too small dissolves."""
        b = self.bots
        leavers = np.asarray(leavers, np.int64)
        if not len(leavers):
            return
        stay = np.ones(len(sw.members), bool)
        stay[np.searchsorted(sw.members, leavers)] = False  # leavers: members (ascending)
        sw.members = sw.members[stay]
        self.events.append(Left(sw.id, self._carriers(leavers)))
        b.swarm[leavers] = -1
        self.stats["members_left"] += len(leavers)
        if len(sw.members) < self.rule.min_size:
            self.dissolve(sw, t)
        else:
            self.elect(sw)

    def dissolve(self, sw: Swarm, t: float, *, absorbed_by: Swarm | None = None,
                 dispersed: bool = False) -> None:
        """End ``sw``: its members go lone carrying its knowledge (or join ``absorbed_by``)."""
        b = self.bots
        kind = ("swarm_merged" if absorbed_by else "swarm_dispersed" if dispersed
                else "swarm_dissolved")
        self.event_log.emit(kind, t, *_centre(b, sw.members), swarm=sw.id, size=len(sw.members),
                         **({"other": absorbed_by.id} if absorbed_by else {}))
        self.on_end(sw)
        self.swarms.pop(sw.id, None)
        self.roster.drop(sw.id)
        members = sw.members
        into = None if absorbed_by is None else absorbed_by.id
        self.events.append(Ended(sw.id, self._carriers(members), into, t))
        b.swarm[members] = -1
        if absorbed_by is not None:
            self.join(absorbed_by, members)
            self.stats["swarms_merged"] += 1
            return
        self.stats["swarms_dissolved"] += 1

    # -- the per-tick update ------------------------------------------------------------
    def remove_lost(self, t: float) -> None:
        """Members that died or shut down leave their swarms (shut-down ones keep a copy)."""
        b = self.bots
        gone = ((b.swarm >= 0) & ~(b.alive & ~b.dormant)).nonzero()[0]
        if not len(gone):
            return
        sids = b.swarm[gone]
        for sid in np.unique(sids).tolist():
            sw = self.swarms.get(sid)
            if sw is not None:
                self.leave(sw, gone[sids == sid], t)

    def update(self, t: float) -> None:
        """Re-link all bots and form, merge, split and disperse swarms accordingly."""
        b = self.bots
        self.remove_lost(t)
        # members of a climbing (busy) swarm are all on a tower, so they are not linked
        linked = b.alive & ~b.dormant & (b.cooldown_until <= t) & (b.support != TOWER)
        idx = linked.nonzero()[0]
        self.grid_idx = idx
        if not len(idx):
            self.grid = None
            return
        # only bots at the same level are linked: the grid keeps ground and wires apart
        self.grid = neighbour_index(b.x.take(idx), b.y.take(idx), b.support.take(idx) == WIRE,
                                    self.range)
        ncomp, lab, first = components(len(idx), self.grid.pairs(self.range))
        size = np.bincount(lab, minlength=ncomp)
        self.grid_group = size.take(lab)  # size of each linked bot's group
        sw_of = b.swarm.take(idx)
        split = self._broken(sw_of, lab, linked)
        stable = self._stable(sw_of, lab, first, size, split)
        if stable.all():
            return
        for sid in split:
            self._split(self.swarms[sid], idx, lab, t)
        self._settle_unstable(idx, lab, size, stable, t)

    def _broken(self, sw_of: np.ndarray, lab: np.ndarray, linked: np.ndarray) -> list[int]:
        """Swarms spread over several groups, or with members missing from the graph
        (ascending ids; a swarm with no linked member at all is climbing, and left alone)."""
        in_sw = (sw_of >= 0).nonzero()[0]  # once, for both selections (a mask selects twice)
        if not len(in_sw):
            return []
        sids, labs = sw_of.take(in_sw), lab.take(in_sw)
        # any member's group will do as its swarm's: a member elsewhere breaks the swarm
        ref = np.empty(self._next_id, np.int64)
        ref[sids] = labs
        bad = sids[ref.take(sids) != labs]
        swarm = self.bots.swarm
        missing = swarm[(swarm >= 0) & ~linked]
        if len(missing):
            seen = np.zeros(self._next_id, bool)
            seen[sids] = True
            bad = np.concatenate((bad, missing[seen[missing]]))
        return sorted(set(bad.tolist())) if len(bad) else []

    def _stable(self, sw_of: np.ndarray, lab: np.ndarray, first: np.ndarray, size: np.ndarray,
                split: list[int]) -> np.ndarray:
        """Per group: nothing to do (exactly one whole swarm within bounds, or lone bots too
        few to form one)."""
        rule = self.rule
        ref = sw_of.take(first)  # the swarm of each group's smallest node (-1: lone)
        mixed = np.zeros(len(first), bool)
        mixed[lab[sw_of != ref.take(lab)]] = True
        stable = ~mixed & np.where(ref >= 0, size <= rule.max_size, size < rule.min_size)
        if split:
            stable &= ~np.isin(ref, split)
        return stable

    def _settle_unstable(self, idx: np.ndarray, lab: np.ndarray, size: np.ndarray,
                         stable: np.ndarray, t: float) -> None:
        """Settle the unstable groups in label order; groups of lone bots that make a swarm
        form it from data computed for all of them at once."""
        rule = self.rule
        # only the bots of unstable groups, grouped by label (ascending index within each)
        sel = (~stable.take(lab)).nonzero()[0]
        bots = idx.take(sel.take(lab.take(sel).argsort(kind="stable")))
        n_g = size[~stable]
        bounds = np.concatenate(([0], n_g.cumsum()))
        lo, hi = bounds[:-1], bounds[1:]
        lone = np.maximum.reduceat(self.bots.swarm[bots], lo) < 0  # after the splits
        forming = lone & (n_g >= rule.min_size) & (n_g <= rule.max_size)
        new = _NewSwarms(self, bots[forming.repeat(n_g)], n_g[forming], t)
        # runs of groups that form swarms alternate with runs of groups to settle
        edge = (np.diff(forming.astype(np.int8)).nonzero()[0] + 1).tolist()
        lo_, hi_, k = lo.tolist(), hi.tolist(), 0
        for a, z in zip([0, *edge], [*edge, len(forming)], strict=True):
            if forming[a]:
                new.create(k, k + z - a)
                k += z - a
                continue
            for g in range(a, z):
                self._settle(bots[lo_[g] : hi_[g]], t)

    def _split(self, sw: Swarm, idx: np.ndarray, lab: np.ndarray, t: float) -> None:
        pos = np.searchsorted(idx, sw.members)
        present = (pos < len(idx)) & (idx[np.minimum(pos, len(idx) - 1)] == sw.members)
        labels = np.where(present, lab[np.minimum(pos, len(idx) - 1)], -1)
        keep = (
            labels[sw.members == sw.leader][0]
            if sw.leader in set(sw.members.tolist())
            else labels[0]
        )
        self.leave(sw, sw.members[labels != keep], t)

    def _settle(self, group: np.ndarray, t: float) -> None:
        """One unstable group that holds a swarm, or too many or too few bots for one."""
        b, rule = self.bots, self.rule
        # sorted(set()) on a few ids: np.unique costs ~20x more on arrays this small
        sids = [s for s in sorted(set(b.swarm[group].tolist())) if s >= 0 and s in self.swarms]
        if len(group) > rule.max_size:
            for s in sids:
                self.dissolve(self.swarms[s], t, dispersed=True)
                self.stats["swarms_dispersed"] += 1
                self.stats["swarms_dissolved"] -= 1
            b.cooldown_until[group] = t + rule.disperse_time
            b.scatter_x[group] = b.x[group].mean()
            b.scatter_y[group] = b.y[group].mean()
            return
        if len(group) < rule.min_size:
            for s in sids:
                self.dissolve(self.swarms[s], t)
            return
        # merge: the swarm whose leader has survived longest absorbs the others
        keep = min((self.swarms[s] for s in sids), key=lambda s: (b.born[s.leader], s.leader))
        for s in sids:
            if s != keep.id:
                self.dissolve(self.swarms[s], t, absorbed_by=keep)
        lone = group[b.swarm[group] < 0]
        if len(lone):
            self.join(keep, lone)


class _NewSwarms:
    """The swarms one update forms from groups of lone bots, ``members`` (ascending within
    each group) in runs of ``sizes``: ids, leaders, uids and places for all of them at once;
    :meth:`create` then makes the k-th, in the update's order of groups."""

    def __init__(self, reg: SwarmRegistry, members: np.ndarray, sizes: np.ndarray,
                 t: float) -> None:
        b = reg.bots
        self.reg, self.members, self.t = reg, members, t
        n = len(sizes)
        group = arange(n).repeat(sizes)
        start = sizes.cumsum() - sizes
        # the leader, as SwarmRegistry.elect makes it: earliest birth, lowest index on a tie
        leader = members[np.lexsort((members, b.born[members], group))[start]]
        sids = np.arange(reg._next_id, reg._next_id + n)
        reg._next_id += n
        b.swarm[members] = sids.repeat(sizes)
        self.sid_at, self.start_at, self.size = sids, start, sizes
        self.leader_at = leader
        self.sids, self.leader = sids.tolist(), leader.tolist()
        self.start, self.end = start.tolist(), (start + sizes).tolist()
        self.uid = b.uid[members].tolist()
        self.leader_uid_at = b.uid[leader]
        self.leader_uid = self.leader_uid_at.tolist()
        self.x, self.y = b.x[members], b.y[members]

    def create(self, k0: int, k1: int) -> None:
        """Form new swarms ``k0 .. k1 - 1`` (one event row for their ``swarm_formed``); each
        learner starts from its leader's knowledge."""
        reg, t = self.reg, self.t
        uid, swarms, events, inflight, roster = (self.uid, reg.swarms, reg.events, reg.inflight,
                                                 reg.roster)
        for k in range(k0, k1):
            a, z, sid = self.start[k], self.end[k], self.sids[k]
            sw = Swarm(sid, self.members[a:z], t, roster, inflight)
            sw._leader = self.leader[k]
            events.append(Formed(sid, tuple(uid[a:z]), self.leader_uid[k], t))
            swarms[sid] = sw
        sids, size = self.sid_at[k0:k1], self.size[k0:k1]
        roster.put(sids, self.members[self.start[k0] : self.end[k1 - 1]], size)
        roster.leader[sids] = self.leader_at[k0:k1]
        if reg.event_log.enabled:
            at = self.start_at[k0:k1]
            reg.event_log.emit("swarm_formed", t, _means(self.x, at, size),
                               _means(self.y, at, size), swarm=sids, size=size,
                               leader=self.leader_uid_at[k0:k1])
        reg.stats["swarms_formed"] += k1 - k0
