"""Swarm actions (Table 5) have real effects, and earn Table 6 rewards only when effective."""

from __future__ import annotations

import numpy as np
import pytest
from handbuilt import Always, quiet_scenario

from ecosim.world import Simulation
from ecosim.world import tables as T
from ecosim.world.bots import GROUND, WIRE


def world(n: int = 2, action: int = T.RECHARGE, **over) -> Simulation:
    """``n`` bots in a quiet world whose swarms always choose ``action`` when offered."""
    sim = Simulation(quiet_scenario(n, seed=9, bots=over.pop("bots", None), **over))
    sim.controllers.make_controller = lambda sid, knowledge: Always(action, sid)
    return sim


def on_ground(sim: Simulation, x: float, y: float) -> None:
    sim.bots.x[:] = x + np.arange(sim.bots.n) * 2.0
    sim.bots.y[:] = y


def on_wire(sim: Simulation, arc: float, line: int = 0) -> None:
    b = sim.bots
    idx = np.arange(b.n)
    b.support[:] = WIRE
    b.line[:] = line
    b.arc[:] = arc + idx * 0.5
    b.sync_wire(idx)


def step(sim: Simulation, until: float = 0.1):
    sim.run(until=until)
    (sw,) = sim.registry.swarms.values()
    return sw


def test_inspect_tower_that_needs_it():
    """Inspecting at a due tower records the inspection and earns 1; again at once earns 0."""
    sim = world(action=T.INSPECT)
    g = sim.geometry
    on_wire(sim, g.tarc[2])
    sim.towers.last[:] = -1000.0
    sw = step(sim)
    assert sw.step.s == 10 and sw.step.a == T.INSPECT and sw.step.r == 1.0
    assert sim.towers.last[2] == 0.0 and sim.stats["towers_inspected"] == 1
    sw = step(sim, 0.3)
    assert sw.step.r == 0.0 and sim.stats["towers_inspected"] == 1


def test_inspect_away_from_tower_earns_nothing():
    """Inspecting mid-span (no tower detected) does nothing and earns 0."""
    sim = world(action=T.INSPECT)
    on_wire(sim, sim.geometry.tarc[1] + 70.0)
    sim.towers.last[:] = -1000.0
    sw = step(sim)
    assert sw.step.s == 11 and sw.step.r == 0.0 and sim.stats["towers_inspected"] == 0


def test_mount_tower_succeeds_and_climbs_onto_the_wire():
    """Mount from state 13 earns 1 and climbs onto the wire; the swarm is busy meanwhile."""
    sim = world(action=T.MOUNT, bots={"speed": {"ground": 1.0, "tower": 10.0}})
    g = sim.geometry
    on_ground(sim, g.tx[0] + 5.0, g.ty[0])
    sw = step(sim)
    assert sw.step.s == 13 and sw.step.a == T.MOUNT and sw.busy and sw.step.r == 1.0
    sim.run(until=10.5)  # 7 m walk at 1 m/s + 30 m at 10 m/s
    assert (sim.bots.support == WIRE).all() and sim.stats["mounts"] == 1 and not sw.busy


def test_climb_spanning_an_episode_end_is_recorded_in_full():
    """A mount whose climb outlasts the episode is observed at the episode's end, with A(13)."""
    sim = world(action=T.MOUNT, bots={"speed": {"ground": 1.0, "tower": 0.5}})
    g = sim.geometry
    on_ground(sim, g.tx[0] + 5.0, g.ty[0])
    recs = []
    sim.run(until=4.5, on_episode=recs.append)
    e = recs[0].ethogram
    assert sorted(e["a"].tolist()) == sorted(T.ACTION_SETS[13])
    assert e["r"][e["d"] == 1].tolist() == [1.0] and e["a"][e["d"] == 1].tolist() == [T.MOUNT]


def test_mount_fails_in_high_winds():
    """In high winds (on the ground: state 13 still) the climb does not start and earns 0."""
    sim = world(action=T.MOUNT, wind={"mean": 30.0})
    g = sim.geometry
    on_ground(sim, g.tx[0] + 5.0, g.ty[0])
    sw = step(sim)
    assert sw.step.s == 13 and sw.step.r == 0.0 and not sw.busy
    assert (sim.bots.support == GROUND).all()


def test_mount_without_tower_is_not_offered():
    """Away from towers (state 12) Mount tower is not in A(s); the swarm stays on the ground."""
    sim = world(action=T.MOUNT)
    on_ground(sim, 500.0, 500.0)
    sw = step(sim)
    assert sw.step.s == 12 and sw.step.a != T.MOUNT
    assert (sim.bots.support == GROUND).all()


def test_hide_from_adversary_earns_and_protects():
    """Hiding with an adversary in range (state 14) earns 1 and makes the bots invisible."""
    sim = world(
        action=T.HIDE,
        adversaries=[{"count": 1, "speed": 0.0, "kill_chance": 0.0, "attack_range": 50.0}],
    )
    on_ground(sim, 500.0, 500.0)
    sim.adversaries.x[0], sim.adversaries.y[0] = 510.0, 500.0
    sw = step(sim, 0.15)
    assert sw.step.s == 14 and sw.step.r == 1.0
    assert sim.adversaries.attacks == 0


def test_hide_without_danger_earns_nothing():
    """Hiding when no adversary is near (state 12) earns 0."""
    sim = world(action=T.HIDE)
    on_ground(sim, 500.0, 500.0)
    sw = step(sim)
    assert sw.step.s == 12 and sw.step.r == 0.0


def test_flee_moves_away_from_adversary():
    """Fleeing increases the distance to the adversary and earns 1 in danger."""
    sim = world(action=T.FLEE, adversaries=[{"count": 1, "speed": 0.0, "kill_chance": 0.0}])
    on_ground(sim, 500.0, 500.0)
    sim.adversaries.x[0], sim.adversaries.y[0] = 480.0, 500.0
    d0 = np.hypot(sim.bots.x - 480.0, sim.bots.y - 500.0).min()
    sw = step(sim, 4.0)  # 20 steps of 0.2 s at 1.5 m/s
    assert np.hypot(sim.bots.x - 480.0, sim.bots.y - 500.0).min() == pytest.approx(d0 + 6.0)
    assert sw.step.r == 1.0


def test_search_heads_for_a_tower_that_needs_inspection():
    """Searching on the ground crawls toward the nearest due tower and earns 0.5."""
    sim = world(action=T.SEARCH)
    g = sim.geometry
    sim.towers.last[:] = 0.0
    sim.towers.last[3] = -1000.0
    on_ground(sim, g.tx[3] - 100.0, g.ty[3] + 100.0)
    d0 = np.hypot(sim.bots.x - g.tx[3], sim.bots.y - g.ty[3]).mean()
    sw = step(sim, 2.0)
    assert np.hypot(sim.bots.x - g.tx[3], sim.bots.y - g.ty[3]).mean() == pytest.approx(
        d0 - 3.0, abs=0.05
    )
    assert sw.step.r == 0.5


def test_search_along_the_wire():
    """Searching on a wire crawls along it toward the due tower."""
    sim = world(action=T.SEARCH)
    g = sim.geometry
    sim.towers.last[:] = 0.0
    sim.towers.last[2] = -1000.0
    on_wire(sim, g.tarc[1] + 10.0)
    step(sim, 1.0)
    assert (sim.bots.support == WIRE).all()
    assert sim.bots.arc.min() == pytest.approx(g.tarc[1] + 10.0 + 1.0)  # 1 s at 1 m/s


def test_search_rapid_is_faster_and_costlier():
    """Search rapid covers more ground and drains more than search."""
    out = {}
    for a in (T.SEARCH, T.SEARCH_RAPID):
        sim = world(action=a, bots={"move_drain": 0.01}, sunlight={"start_phase": 0.0})
        sim.towers.last[:] = -1000.0
        on_ground(sim, 500.0, 500.0)
        x0, y0 = sim.bots.x.copy(), sim.bots.y.copy()
        step(sim, 1.0)
        out[a] = (np.hypot(sim.bots.x - x0, sim.bots.y - y0).mean(), 0.8 - sim.bots.charge.mean())
    assert out[T.SEARCH_RAPID][0] > 1.5 * out[T.SEARCH][0]
    assert out[T.SEARCH_RAPID][1] > 2.5 * out[T.SEARCH][1]


def test_recharge_raises_charge_in_sunlight():
    """A swarm recharging at noon gains charge; Table 6 gives 0 (everything else)."""
    sim = world(action=T.RECHARGE, bots={"solar_recharge": 0.05})
    on_ground(sim, 500.0, 500.0)
    sw = step(sim, 1.0)
    assert sim.bots.charge.mean() > 0.8 + 0.04 and sw.step.r == 0.0


def test_low_charge_reward_outranks_search():
    """With average charge under the threshold every action earns 0.1 (state 2/3)."""
    sim = world(action=T.SEARCH, bots={"initial_charge": 0.2})
    on_ground(sim, 500.0, 500.0)
    sw = step(sim)
    assert sw.step.s == 3 and sw.step.r == 0.1


def test_shelter_under_high_winds():
    """Sheltering on a wire in high winds (state 16) earns 1 and nobody is blown off."""
    sim = world(action=T.SHELTER, wind={"mean": 30.0, "blow_off_chance": 1.0})
    on_wire(sim, 40.0)
    sw = step(sim, 1.0)
    assert sw.step.s == 16 and sw.step.r == 1.0
    assert (sim.bots.support == WIRE).all() and sim.stats["blown_off"] == 0


def test_dismount_under_lightning():
    """Dismounting while a strike builds (state 15) earns 1 and takes the swarm to the ground."""
    sim = world(action=T.DISMOUNT, bots={"speed": {"tower": 100.0}})
    on_wire(sim, 40.0)
    sim.lightning.zones.append((float(sim.bots.x[0]), float(sim.bots.y[0]), 5.0))
    sw = step(sim)
    assert sw.step.s == 15 and sw.step.r == 1.0 and sw.busy
    sim.run(until=1.0)
    assert (sim.bots.support == GROUND).all() and not sw.busy


def test_dismount_without_danger_earns_nothing():
    """Dismounting in calm weather (state 11) earns 0."""
    sim = world(action=T.DISMOUNT)
    on_wire(sim, 40.0)
    sw = step(sim)
    assert sw.step.s == 11 and sw.step.r == 0.0


def test_report_emf():
    """Reporting a fault within range earns 1 (pc EMF) and marks it reported."""
    sim = world(action=T.REPORT_EMF)
    on_wire(sim, 40.0)
    sim.emf.x, sim.emf.y = np.array([sim.bots.x[0] + 5.0]), np.array([sim.bots.y[0]])
    sim.emf.reported, sim.emf._ids = np.array([False]), np.array([0])
    sw = step(sim)
    assert sw.step.pc == T.PC["emf"] and sw.step.r == 1.0 and sim.stats["emf_reported"] == 1


def test_shut_down_saves_charge():
    """A swarm that shuts down at night spends nothing, one that idles (hides) drains."""
    out = {}
    for a in (T.SHUT_DOWN, T.HIDE):
        sim = world(action=a, bots={"idle_drain": 0.01}, sunlight={"start_phase": 0.0})
        on_ground(sim, 500.0, 500.0)
        sw = step(sim, 1.0)
        out[a] = sim.bots.charge.mean()
        assert sw.step.r == 0.0
    assert out[T.SHUT_DOWN] == pytest.approx(0.8) and out[T.HIDE] == pytest.approx(0.79)
