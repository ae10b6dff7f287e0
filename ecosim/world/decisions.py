"""The decision step, for every deciding swarm at once: perceive (Table 4), apply the
chosen actions (Table 5), reward them (Table 6).  Choosing is not done here: the world
hands the perception out at its decision boundary (:mod:`ecosim.world.boundary`) and
takes the actions back.

Perception and effects are vectorised over swarms and their members.  Mounting and
dismounting take time (climbing at the tower speed, :mod:`ecosim.world.climbs`): the
swarm decides again after the climb ends.

Effects of the actions (Table 5), for a swarm on the ground / on a wire:

* 1 Recharge: stay; solar gain (``bots.solar_recharge`` x irradiance).
* 2 Shut down: stay; no drain, half the solar gain.
* 3 Search: crawl toward the nearest tower that needs inspection (on a wire: along it),
  wandering when none does.  4 Search rapid: the same, ``rapid_speed_factor`` faster at
  ``rapid_drain_factor`` times the drain.
* 5 Hide: stay; invisible to adversaries until the next decision.
* 6 Undesirable: wander in a random direction (crawling drain), achieving nothing.
* 7 Flee: crawl straight away from the nearest adversary (a random direction if none).
* 8 Shelter high winds: cling to the wire; no blow-off until the next decision.
* 9 Inspect tower: at a tower (on the wire, within ``tower_detect_range`` of it) that
  needs inspection, inspect it; otherwise nothing.
* 10 Report EMF: report an unreported fault within ``emf.detect_range``; else nothing.
* 11 Mount tower: walk to the detected tower's foot and climb onto its wire; it fails
  (nothing happens) in high winds.
* 12 Dismount tower: let down from the wire to the ground below, at the tower speed.

"Effective" (Table 6): inspect and report as above, mount when the climb starts, and the avoid
actions only in the danger they avoid: hide and flee under an adversary, shelter under
high winds, dismount under lightning (``tables.AVOIDS``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ecosim.scenario.schema import Scenario
from ecosim.world import tables as T
from ecosim.world.adversaries import Adversaries
from ecosim.world.bots import (
    GROUND, IDLE, MOVE, RAPID, RECHARGE, SHUTDOWN, TOWER, WIRE, Bots,
)
from ecosim.world.climbs import Climbs
from ecosim.world.geometry import Geometry, Towers, nearest_of
from ecosim.world.grid import filled
from ecosim.world.hazards import EmfFaults, LightningStrikes
from ecosim.world.records import NULL_LOG
from ecosim.world.swarms import Swarm, gather
from ecosim.world.weather import Weather

__all__ = ["DecisionStep", "Perception", "Senses"]


_ACTIVITY = np.full(13, IDLE, np.int8)
_ACTIVITY[[T.SEARCH, T.UNDESIRABLE, T.FLEE]] = MOVE
_ACTIVITY[T.SEARCH_RAPID] = RAPID
_ACTIVITY[T.RECHARGE] = RECHARGE
_ACTIVITY[T.SHUT_DOWN] = SHUTDOWN
# lookup tables instead of np.isin on a handful of codes (a tick makes many such tests)
IS_DANGER = np.zeros(len(T.PC), bool)
IS_DANGER[list(T.DANGER_PCS)] = True
_AVOIDED = np.zeros((13, len(T.PC)), bool)  # [action, pc]: the action avoids the danger
for _a, _pcs in T.AVOIDS.items():
    if _a != T.REPORT_EMF:
        _AVOIDED[_a, list(_pcs)] = True

# A swarm's part in the effects of its action (Table 5), by [mounted, action]; the three
# ground crawls are consecutive codes.  A member crawls only on its swarm's support.
_NONE, _G_SEARCH, _G_FLEE, _G_WANDER, _W_SEARCH = 0, 1, 2, 3, 4
_HIDE, _SHELTER, _INSPECT, _REPORT, _MOUNT, _DISMOUNT = 5, 6, 7, 8, 9, 10
_N_ROLES = 11
_SORT_MAX = 2048  # codes up to which one sort beats a scan per group
_ROLE = np.zeros((2, 13), np.int8)
_ROLE[0, list(T.SEARCHES)] = _G_SEARCH
_ROLE[0, T.FLEE] = _G_FLEE
_ROLE[0, T.UNDESIRABLE] = _G_WANDER
_ROLE[1, list(T.SEARCHES)] = _W_SEARCH
_ROLE[0, T.HIDE] = _HIDE
_ROLE[1, T.SHELTER] = _SHELTER
_ROLE[1, T.INSPECT] = _INSPECT
_ROLE[:, T.REPORT_EMF] = _REPORT
_ROLE[0, T.MOUNT] = _MOUNT
_ROLE[1, T.DISMOUNT] = _DISMOUNT
_MEMBER_ROLE = np.repeat(np.arange(_N_ROLES, dtype=np.int8)[:, None], 3, axis=1)  # [role, support]
_MEMBER_ROLE[_G_SEARCH : _G_WANDER + 1, [TOWER, WIRE]] = _NONE
_MEMBER_ROLE[_W_SEARCH, [GROUND, TOWER]] = _NONE


class Perception:
    """What a list of swarms perceives now (arrays over the swarms)."""

    swarms: list[Swarm]
    mem: np.ndarray  # members, one swarm after another
    seg: np.ndarray  # the swarm (position in ``swarms``) of each member
    size: np.ndarray
    leaders: np.ndarray
    charge: np.ndarray  # mean member charge
    cx: np.ndarray  # centroid
    cy: np.ndarray
    mounted: np.ndarray
    low: np.ndarray
    lightning: np.ndarray
    winds: np.ndarray
    adv_d: np.ndarray
    adv_j: np.ndarray
    tower_d: np.ndarray
    tower_j: np.ndarray
    emf: np.ndarray
    s: np.ndarray  # Table 4 state
    pc: np.ndarray  # its packed conditions

    __slots__ = (
        "adv_d",
        "adv_j",
        "charge",
        "cx",
        "cy",
        "emf",
        "leaders",
        "lightning",
        "low",
        "mem",
        "mounted",
        "pc",
        "s",
        "seg",
        "size",
        "swarms",
        "tower_d",
        "tower_j",
        "winds",
    )


@dataclass(frozen=True, slots=True)
class Senses:
    """The world parts a decision step reads and acts on (nothing else)."""

    bots: Bots
    geometry: Geometry
    towers: Towers
    weather: Weather
    lightning: LightningStrikes
    emf: EmfFaults
    adversaries: Adversaries
    climbs: Climbs


class DecisionStep:
    """Perceive, apply and reward one decision step for a list of swarms.

    Args:
        parts: the world parts it reads and acts on.
        scenario: thresholds, ranges and speeds.
        dt: the decision step (s).
    """

    def __init__(self, parts: Senses, scenario: Scenario, dt: float) -> None:
        self.event_log = NULL_LOG
        self.parts = parts
        self.cfg = scenario.bots
        self.detect_range = scenario.world.tower_detect_range
        self.dt = dt
        # crawl per step by action: Search rapid is rapid_speed_factor faster
        factor = np.where(np.arange(13) == T.SEARCH_RAPID, self.cfg.rapid_speed_factor, 1.0)
        self._ground_dist = self.cfg.speed.ground * dt * factor
        self._wire_step = self.cfg.speed.wire * dt * factor

    def perceive(self, swarms: list[Swarm], t: float, ids: np.ndarray | None = None) -> Perception:
        """Table 4 for every swarm in ``swarms`` at time ``t`` (``ids``: their ids, when the
        caller has them already)."""
        w, cfg = self.parts, self.cfg
        b = w.bots
        p = Perception()
        p.swarms = swarms
        k = len(swarms)
        # members one swarm after another, from the registry's roster (no array per swarm)
        p.mem, p.seg, p.size, p.leaders = gather(swarms, ids)
        n = np.maximum(p.size, 1)
        # gathers by take, here and below: a fraction of the cost of indexing by an array
        p.charge = np.bincount(p.seg, b.charge.take(p.mem), minlength=k) / n
        p.cx = np.bincount(p.seg, b.x.take(p.mem), minlength=k) / n
        p.cy = np.bincount(p.seg, b.y.take(p.mem), minlength=k) / n
        p.mounted = b.support.take(p.leaders) == WIRE
        p.low = p.charge < cfg.low_charge_threshold
        p.lightning = w.lightning.danger(p.cx, p.cy)
        p.winds = filled(k, w.weather.high_winds(t), bool)
        p.adv_d, p.adv_j = w.adversaries.nearest(p.cx, p.cy, cfg.sensor_range)
        if w.geometry.n_towers:
            # every use of the tower is within detect_range of it: search no further
            p.tower_d, p.tower_j = w.geometry.nearest_tower(p.cx, p.cy, self.detect_range)
        else:
            p.tower_d, p.tower_j = np.full(k, np.inf), np.zeros(k, np.int64)
        p.emf = w.emf.detect(p.cx, p.cy)
        p.s, p.pc = T.states_of(
            p.low,
            p.mounted,
            p.lightning,
            p.winds,
            p.adv_j >= 0,
            filled(k, w.weather.plenty_sun(t), bool),
            p.tower_d <= self.detect_range,
            p.emf >= 0,
        )
        return p

    def rewards(self, p: Perception, acts: np.ndarray, effective: np.ndarray) -> np.ndarray:
        """Table 6 for the steps just taken (after the tick's energy update)."""
        b = self.parts.bots
        k = len(p.swarms)
        charge = np.bincount(p.seg, b.charge.take(p.mem), minlength=k) / np.maximum(p.size, 1)
        low = charge < self.cfg.low_charge_threshold
        return T.rewards(low, acts, effective)

    def apply(self, p: Perception, acts: np.ndarray, t: float) -> np.ndarray:
        """Carry out the chosen actions; return which ones were effective (Table 6)."""
        w, dt = self.parts, self.dt
        b, g = w.bots, w.geometry
        # one grouping of the swarms and of their members by their part in the effects
        # (instead of a mask and its indices per effect); the members of a part are
        # looked up only when some swarm plays it (most ticks: the ground crawl alone)
        # [row, column] lookups by a flat take where cheaper than indexing by two arrays
        role = _ROLE.reshape(-1).take(acts + 13 * p.mounted)
        sw = _Groups(role, _N_ROLES)
        member_role = _MEMBER_ROLE.reshape(-1).take(role.take(p.seg) * 3 + b.support.take(p.mem))
        mem = _Groups(member_role, _N_ROLES, sort=False)
        b.activity[p.mem] = _ACTIVITY.take(acts.take(p.seg))
        # avoid-hazard actions are effective in the danger they avoid
        effective = _AVOIDED[acts, p.pc]
        # hide / shelter until the next decision (adversaries move between decisions)
        for until, role_ in ((b.hidden_until, _HIDE), (b.shelter_until, _SHELTER)):
            if len(sw[role_]) and len(members := mem[role_]):
                until[p.mem[members]] = t + dt
        needs = w.towers.needs(t) if g.n_towers else np.zeros(0, bool)
        # inspect: on the wire at a tower needing it (first swarm to a tower counts)
        if len(insp := sw[_INSPECT]):
            insp = insp[p.tower_d[insp] <= self.detect_range]
        if len(insp):
            j = p.tower_j[insp]
            ok = needs[j]
            insp, j = insp[ok], j[ok]
            j, first = np.unique(j, return_index=True)
            insp = insp[first]
            w.towers.inspect(j, t)
            self.event_log.emit("inspection", t, g.tx[j], g.ty[j], tower=j,
                                swarm=np.array([p.swarms[i].id for i in insp.tolist()]))
            effective[insp] = True
        # report EMF
        if len(rep := sw[_REPORT]):
            rep = rep[p.emf[rep] >= 0]
        if len(rep):
            w.emf.report(p.emf[rep], by=np.array([p.swarms[i].id for i in rep.tolist()]))
            effective[rep] = True
        due = needs.nonzero()[0]
        self._ground(p, acts, sw, mem, due)
        self._wire(p, acts, sw[_W_SEARCH], mem, needs, due)
        # mount / dismount start a climb; the swarm is busy until it ends.  A mount
        # succeeds when the climb can start: a tower detected and no high winds (nobody
        # climbs a tower in a gale; the winds would knock the bots off the wire at the top)
        if len(mount := sw[_MOUNT]):
            mount = mount[(p.tower_d[mount] <= self.detect_range) & ~p.winds[mount]]
            effective[mount] = True
        for i in mount.tolist():
            w.climbs.climb(p.swarms[i], int(p.tower_j[i]))
        for i in sw[_DISMOUNT].tolist():
            w.climbs.descend(p.swarms[i])
        return effective

    def _ground(self, p: Perception, acts: np.ndarray, sw: _Groups, mem: _Groups,
                due: np.ndarray) -> None:
        """Search, flee and wander on the ground: turn, then crawl the members on it."""
        w = self.parts
        b = w.bots
        # the swarms that crawl, in order (each draws its turn in that order)
        wander = np.sort(sw.union(_G_SEARCH, _G_WANDER))
        if not len(wander):
            return
        lead = p.leaders
        heading = b.heading.take(lead)
        ux, uy = np.cos(heading), np.sin(heading)
        dist = self._ground_dist.take(acts)
        if len(search := sw[_G_SEARCH]) and len(due):
            self._toward_due(p, search, due, ux, uy, dist)
        if len(fleeing := sw[_G_FLEE]):
            fleeing = fleeing[p.adv_j[fleeing] >= 0]
        if len(fleeing):
            adv = p.adv_j[fleeing]
            vx, vy = p.cx[fleeing] - w.adversaries.x[adv], p.cy[fleeing] - w.adversaries.y[adv]
            d = np.maximum(np.hypot(vx, vy), 1e-9)
            ux[fleeing], uy[fleeing] = vx / d, vy / d
        b.heading[lead[wander]] += b.rng.normal(0.0, 0.5, len(wander))
        movers = mem.union(_G_SEARCH, _G_WANDER)  # members on the ground (in any order)
        if len(movers):
            swarm_of = p.seg.take(movers)
            b.move_ground(p.mem.take(movers), ux.take(swarm_of), uy.take(swarm_of),
                          dist.take(swarm_of))

    def _toward_due(self, p: Perception, search: np.ndarray, due: np.ndarray, ux: np.ndarray,
                    uy: np.ndarray, dist: np.ndarray) -> None:
        """Head the searching swarms ``search`` for the nearest due tower, no further than it."""
        g = self.parts.geometry
        cx, cy = p.cx.take(search), p.cy.take(search)
        tx, ty = g.tx.take(due), g.ty.take(due)
        d, nearest = nearest_of(tx, ty, cx, cy)
        dx, dy = tx.take(nearest) - cx, ty.take(nearest) - cy
        dist[search] = np.minimum(dist.take(search), d)
        far = d > 1e-6
        if not far.all():  # at the tower: keep the heading
            search, dx, dy, d = search[far], dx[far], dy[far], d[far]
        ux[search], uy[search] = dx / d, dy / d

    def _wire(self, p: Perception, acts: np.ndarray, wire_search: np.ndarray,
              mem: _Groups, needs: np.ndarray, due: np.ndarray) -> None:
        """Search along the wire: toward the nearest due tower on the line, else ahead."""
        if not len(wire_search):
            return
        movers = mem[_W_SEARCH]
        b, g = self.parts.bots, self.parts.geometry
        lead = p.leaders[wire_search]
        line, arc = b.line[lead], b.arc[lead]
        sign = np.where(np.cos(b.heading[lead]) >= 0, 1.0, -1.0)
        step = self._wire_step[acts[wire_search]]
        if len(due):
            diff = g.nearest_due_on_line(line, arc, needs)
            has = np.isfinite(diff)
            sign = np.where(has, np.sign(diff), sign)
            step = np.where(has, np.minimum(step, np.abs(diff)), step)
        delta = sign * step
        to = arc + delta
        end = (to <= 0) | (to >= g.line_len[line])
        b.heading[lead[end]] += np.pi  # turn back at a line's end
        if len(movers):
            per_swarm = np.zeros(len(acts))
            per_swarm[wire_search] = delta
            b.move_wire(p.mem[movers], per_swarm[p.seg[movers]])


class _Groups:
    """Indices ``0..n-1`` grouped by a small code: ``groups[c]`` lists those of code ``c``
    in increasing order; ``groups.union(c0, c1)`` those of codes ``c0..c1`` (in any order).

    A short array is sorted once by code (numpy's radix sort); a long one, or one asked
    for few groups (``sort=False``), is scanned once per group asked for (sorting it
    costs more)."""

    __slots__ = ("bounds", "codes", "order")

    def __init__(self, codes: np.ndarray, n_codes: int, *, sort: bool = True) -> None:
        self.codes = codes
        self.order = None
        if sort and len(codes) <= _SORT_MAX:
            self.order = codes.argsort(kind="stable")
            self.bounds = [0, *np.bincount(codes, minlength=n_codes).cumsum().tolist()]

    def __getitem__(self, c: int) -> np.ndarray:
        if self.order is None:
            return (self.codes == c).nonzero()[0]
        return self.order[self.bounds[c] : self.bounds[c + 1]]

    def union(self, c0: int, c1: int) -> np.ndarray:
        if self.order is None:
            return ((self.codes >= c0) & (self.codes <= c1)).nonzero()[0]
        return self.order[self.bounds[c0] : self.bounds[c1 + 1]]
