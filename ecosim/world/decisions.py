"""One swarm decision step for every swarm at once: perceive (Table 4), choose from A(s)
(Table 7) through each swarm's Controller, apply the action (Table 5), reward (Table 6).

Perception and effects are vectorised over swarms and their members; only the
controllers' ``act``/``observe`` calls run per swarm.  A step is observed when the
swarm next decides (its next state is then known), at the episode's end, or when the
swarm ceases to exist (next state 17).  Mounting and dismounting take time (climbing at
the tower speed): the swarm decides again after the climb ends.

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

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from ecosim.world import tables as T
from ecosim.world.bots import GROUND, IDLE, MOVE, RAPID, RECHARGE, SHUTDOWN, TOWER, WIRE

if TYPE_CHECKING:
    from ecosim.world.simulation import Simulation
    from ecosim.world.swarms import Swarm

__all__ = ["Perception", "decide", "perceive"]

_ACTIVITY = np.full(13, IDLE, np.int8)
_ACTIVITY[[T.SEARCH, T.UNDESIRABLE, T.FLEE]] = MOVE
_ACTIVITY[T.SEARCH_RAPID] = RAPID
_ACTIVITY[T.RECHARGE] = RECHARGE
_ACTIVITY[T.SHUT_DOWN] = SHUTDOWN
_ACTION_SETS = {s: tuple(a) for s, a in T.ACTION_SETS.items()}
# lookup tables instead of np.isin on a handful of codes (a tick makes many such tests)
_IS_SEARCH = np.zeros(13, bool)
_IS_SEARCH[list(T.SEARCHES)] = True
_IS_MOVING = _IS_SEARCH.copy()
_IS_MOVING[[T.UNDESIRABLE, T.FLEE]] = True
_IS_DANGER = np.zeros(8, bool)
_IS_DANGER[[2, 3, 4]] = True
_AVOIDED = np.zeros((13, 8), bool)  # [action, pc]: the action avoids the danger
for _a, _pcs in T.AVOIDS.items():
    if _a != T.REPORT_EMF:
        _AVOIDED[_a, list(_pcs)] = True


class Perception:
    """What a list of swarms perceives now (arrays over the swarms)."""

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


def perceive(sim: Simulation, swarms: list[Swarm]) -> Perception:
    """Table 4 for every swarm in ``swarms``."""
    b, sc, t = sim.bots, sim.scenario, sim.env.now
    p = Perception()
    p.swarms = swarms
    k = len(swarms)
    sizes = np.fromiter((len(s.members) for s in swarms), np.int64, k)
    p.mem = np.concatenate([s.members for s in swarms]) if k else np.zeros(0, np.int64)
    p.seg = np.repeat(np.arange(k), sizes)
    p.size = sizes
    n = np.maximum(sizes, 1)
    p.charge = np.bincount(p.seg, b.charge[p.mem], minlength=k) / n
    p.cx = np.bincount(p.seg, b.x[p.mem], minlength=k) / n
    p.cy = np.bincount(p.seg, b.y[p.mem], minlength=k) / n
    p.leaders = np.fromiter((s.leader for s in swarms), np.int64, k)
    p.mounted = b.support[p.leaders] == WIRE
    p.low = p.charge < sc.bots.low_charge_threshold
    p.lightning = sim.lightning.danger(p.cx, p.cy)
    p.winds = np.full(k, sim.weather.high_winds(t))
    p.adv_d, p.adv_j = sim.adversaries.nearest(p.cx, p.cy, sc.bots.sensor_range)
    if sim.geometry.n_towers:
        p.tower_d, p.tower_j = sim.geometry.nearest_tower(p.cx, p.cy)
    else:
        p.tower_d, p.tower_j = np.full(k, np.inf), np.zeros(k, np.int64)
    p.emf = sim.emf.detect(p.cx, p.cy)
    p.s, p.pc = T.states_of(
        p.low,
        p.mounted,
        p.lightning,
        p.winds,
        p.adv_j >= 0,
        np.full(k, sim.weather.plenty_sun(t)),
        p.tower_d <= sc.world.tower_detect_range,
        p.emf >= 0,
    )
    return p


def decide(sim: Simulation, swarms: list[Swarm]) -> None:
    """One decision step for ``swarms`` (none of them busy)."""
    if not swarms:
        return
    b, t, dt = sim.bots, sim.env.now, sim.dt
    p = perceive(sim, swarms)
    k = len(swarms)
    states = p.s.tolist()
    pcs = p.pc.tolist()
    charges = p.charge.tolist()
    sizes = p.size.tolist()
    acts = np.empty(k, np.int64)
    leader_uid = b.uid[p.leaders].tolist()
    for i, sw in enumerate(swarms):
        s = states[i]
        if sw.pending is not None:
            ps, pa, pr, ppc, pt, pex = sw.pending
            sw.ctl.observe(ps, pa, pr, s, pc=ppc, t=pt, extra=pex)
        a = sw.ctl.act(s, _ACTION_SETS[s])
        acts[i] = a
        sw.pending = [
            s,
            a,
            0.0,
            pcs[i],
            t,
            {"swarm": sw.id, "leader": leader_uid[i], "size": sizes[i], "charge": charges[i]},
        ]
    sim.sampler.decided(np.fromiter((sw.id for sw in swarms), np.int64, k), p.s, acts)
    effective = _apply(sim, p, acts)
    # energy is spent in the world tick after this; rewards use the charge after the step
    sim.after_energy.append((p, acts, effective))
    sim.counters["decisions"] += k
    danger = _IS_DANGER[p.pc]
    sim.counters["time_in_danger"] += float(danger.sum()) * dt


def reward_steps(sim: Simulation, p: Perception, acts: np.ndarray, effective: np.ndarray) -> None:
    """Table 6 for the steps just taken (after the tick's energy update)."""
    b = sim.bots
    k = len(p.swarms)
    charge = np.bincount(p.seg, b.charge[p.mem], minlength=k) / np.maximum(p.size, 1)
    low = charge < sim.scenario.bots.low_charge_threshold
    r = T.rewards(low, acts, effective)
    for sw, ri in zip(p.swarms, r.tolist()):
        if sw.pending is not None:
            sw.pending[2] = ri


def _apply(sim: Simulation, p: Perception, acts: np.ndarray) -> np.ndarray:
    """Carry out the chosen actions; return which ones were effective (Table 6)."""
    b, sc, t, dt, g = sim.bots, sim.scenario, sim.env.now, sim.dt, sim.geometry
    k = len(acts)
    effective = np.zeros(k, bool)
    am = acts[p.seg]
    b.activity[p.mem] = _ACTIVITY[am]
    # avoid-hazard actions are effective in the danger they avoid
    effective |= _AVOIDED[acts, p.pc]
    # hide / shelter until the next decision (adversaries move between decisions)
    hide = np.flatnonzero((am == T.HIDE) & ~p.mounted[p.seg])
    b.hidden_until[p.mem[hide]] = t + dt
    shel = np.flatnonzero((am == T.SHELTER) & p.mounted[p.seg])
    b.shelter_until[p.mem[shel]] = t + dt
    needs = sim.towers.needs(t) if g.n_towers else np.zeros(0, bool)
    # inspect: on the wire at a tower needing it (first swarm to a tower counts)
    on_tower = p.mounted & (p.tower_d <= sc.world.tower_detect_range)
    insp = np.flatnonzero((acts == T.INSPECT) & on_tower)
    if len(insp):
        j = p.tower_j[insp]
        ok = needs[j]
        insp, j = insp[ok], j[ok]
        j, first = np.unique(j, return_index=True)
        insp = insp[first]
        sim.towers.inspect(j, t)
        sim.events.emit("inspection", t, g.tx[j], g.ty[j], tower=j,
                        swarm=np.array([p.swarms[i].id for i in insp.tolist()]))
        effective[insp] = True
    # report EMF
    rep = np.flatnonzero((acts == T.REPORT_EMF) & (p.emf >= 0))
    if len(rep):
        sim.emf.report(p.emf[rep], by=np.array([p.swarms[i].id for i in rep.tolist()]))
        effective[rep] = True
    _move(sim, p, acts, needs)
    # mount / dismount start a climb; the swarm is busy until it ends.  A mount succeeds
    # when the climb can start: a tower detected and no high winds (nobody climbs a tower
    # in a gale; the winds would knock the bots off the wire at the top)
    mount = (acts == T.MOUNT) & ~p.mounted & (p.tower_d <= sc.world.tower_detect_range) & ~p.winds
    effective |= mount
    for i in np.flatnonzero(mount).tolist():
        sim.climb(p.swarms[i], int(p.tower_j[i]))
    for i in np.flatnonzero((acts == T.DISMOUNT) & p.mounted).tolist():
        sim.descend(p.swarms[i])
    return effective


def _move(sim: Simulation, p: Perception, acts: np.ndarray, needs: np.ndarray) -> None:
    b, sc, dt, g = sim.bots, sim.scenario, sim.dt, sim.geometry
    sp = sc.bots.speed
    k = len(acts)
    rapid = np.where(acts == T.SEARCH_RAPID, sc.bots.rapid_speed_factor, 1.0)
    search = _IS_SEARCH[acts]
    lead = p.leaders
    # -- on the ground ------------------------------------------------------------------
    ground = ~p.mounted
    ux = np.cos(b.heading[lead])
    uy = np.sin(b.heading[lead])
    dist = np.full(k, sp.ground * dt) * rapid
    gs = np.flatnonzero(ground & search)
    if len(gs) and needs.any():
        tj = np.flatnonzero(needs)
        d, m = cKDTree(np.column_stack([g.tx[tj], g.ty[tj]])).query(
            np.column_stack([p.cx[gs], p.cy[gs]])
        )
        dx, dy = g.tx[tj[m]] - p.cx[gs], g.ty[tj[m]] - p.cy[gs]
        far = d > 1e-6
        ux[gs[far]] = dx[far] / d[far]
        uy[gs[far]] = dy[far] / d[far]
        dist[gs] = np.minimum(dist[gs], d)
    fl = np.flatnonzero(ground & (acts == T.FLEE) & (p.adv_j >= 0))
    if len(fl):
        ax, ay = sim.adversaries.x[p.adv_j[fl]], sim.adversaries.y[p.adv_j[fl]]
        vx, vy = p.cx[fl] - ax, p.cy[fl] - ay
        d = np.maximum(np.hypot(vx, vy), 1e-9)
        ux[fl], uy[fl] = vx / d, vy / d
    moving = ground & _IS_MOVING[acts]
    wander = np.flatnonzero(moving)
    if len(wander):
        b.heading[lead[wander]] += b.rng.normal(0.0, 0.5, len(wander))
    mm = np.flatnonzero(moving[p.seg] & (b.support[p.mem] == GROUND))
    if len(mm):
        sg = p.seg[mm]
        b.move_ground(p.mem[mm], ux[sg], uy[sg], dist[sg])
    # -- on a wire ----------------------------------------------------------------------
    ws = np.flatnonzero(p.mounted & search)
    if len(ws):
        la, larc = b.line[lead[ws]], b.arc[lead[ws]]
        sign = np.where(np.cos(b.heading[lead[ws]]) >= 0, 1.0, -1.0)
        step = sp.wire * dt * rapid[ws]
        if needs.any():
            diff = g.nearest_due_on_line(la, larc, needs)
            has = np.isfinite(diff)
            sign = np.where(has, np.sign(diff), sign)
            step = np.where(has, np.minimum(step, np.abs(diff)), step)
        end = ((larc + sign * step) <= 0) | ((larc + sign * step) >= g.line_len[la])
        b.heading[lead[ws[end]]] += np.pi  # turn back at a line's end
        delta = np.zeros(k)
        delta[ws] = sign * step
        in_ws = np.zeros(k, bool)
        in_ws[ws] = True
        mw = np.flatnonzero(in_ws[p.seg] & (b.support[p.mem] == WIRE))
        if len(mw):
            b.move_wire(p.mem[mw], delta[p.seg[mw]])


def lone_step(sim: Simulation) -> None:
    """State 17 for every lone bot: recharge when its charge is low, else search.

    A lone bot does not run a controller (App. A: its behaviour "is limited to searching
    for other bots or recharging"); shutting down (the third action of A(17)) happens when
    its charge reaches zero.  A low bot stays put recharging (waiting for the sun at
    night, when it gains nothing and drains ``idle_drain``).  Searching heads for the
    nearest other bot within sensor range (App. A: "a bot will search out any other
    bot(s) which it detects within its sensor range"; with ``min_size`` 2 a bot in range
    already forms a swarm, so this matters for larger minimum sizes), else it is a
    correlated random walk (on a wire: along it); bots moving apart after a dispersal
    head away from where the swarm was.
    """
    b, sc, t, dt = sim.bots, sim.scenario, sim.env.now, sim.dt
    lone = b.alive & ~b.dormant & (b.swarm < 0) & (b.support != TOWER)
    idx = np.flatnonzero(lone)
    if not len(idx):
        return
    recharge = (b.charge[idx] < sc.bots.low_charge_threshold) & (b.cooldown_until[idx] <= t)
    b.activity[idx] = np.where(recharge, RECHARGE, MOVE)
    mv = idx[~recharge]
    ux, uy = b.random_walk(mv, 0.4)
    _toward_bots(sim, mv, ux, uy)
    cool = b.cooldown_until[mv] > t
    if cool.any():
        vx = b.x[mv[cool]] - b.scatter_x[mv[cool]]
        vy = b.y[mv[cool]] - b.scatter_y[mv[cool]]
        d = np.hypot(vx, vy)
        ok = d > 1e-6
        ux[np.flatnonzero(cool)[ok]] = vx[ok] / d[ok]
        uy[np.flatnonzero(cool)[ok]] = vy[ok] / d[ok]
    gm = b.support[mv] == GROUND
    if gm.any():
        b.move_ground(mv[gm], ux[gm], uy[gm], np.full(int(gm.sum()), sc.bots.speed.ground * dt))
    wm = mv[~gm]
    if len(wm):
        sign = np.where(ux[~gm] >= 0, 1.0, -1.0)
        arc = b.arc[wm] + sign * sc.bots.speed.wire * dt
        end = (arc <= 0) | (arc >= sim.geometry.line_len[b.line[wm]])
        b.heading[wm[end]] += np.pi
        b.move_wire(wm, sign * sc.bots.speed.wire * dt)


def _toward_bots(sim: Simulation, mv: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> None:
    """Point lone searchers ``mv`` at the nearest other bot they detect (in place)."""
    reg, b = sim.registry, sim.bots
    if reg.tree is None or len(reg.tree_idx) < 2 or not len(mv):
        return
    pos = np.searchsorted(reg.tree_idx, mv)
    ok = (pos < len(reg.tree_idx)) & (reg.tree_idx[np.minimum(pos, len(reg.tree_idx) - 1)] == mv)
    # only a bot whose group holds others can detect one (a lone bot in a group of one sees
    # nobody in range: with min_size 2 that is every lone bot once swarms have formed)
    ok &= reg.tree_group[np.minimum(pos, len(reg.tree_idx) - 1)] >= 2
    if not ok.any():
        return
    rows = np.flatnonzero(ok)
    d, j = reg.tree.query(
        reg.tree.data[pos[rows]], k=2, distance_upper_bound=np.nextafter(reg.range, np.inf)
    )
    seen = np.isfinite(d[:, 1]) & (d[:, 1] > 1.0)
    if not seen.any():
        return
    rows, other = rows[seen], reg.tree_idx[j[seen, 1]]
    vx, vy = b.x[other] - b.x[mv[rows]], b.y[other] - b.y[mv[rows]]
    n = np.maximum(np.hypot(vx, vy), 1e-9)
    ux[rows], uy[rows] = vx / n, vy / n
