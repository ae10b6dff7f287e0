"""Swarms in small hand-built worlds: forming, electing, merging, dispersing, losing members,
and knowledge travelling with bots."""

from __future__ import annotations

import numpy as np
import pytest
from handbuilt import quiet_scenario

from ecosim.scenario.schema import Scenario
from ecosim.world import Simulation


def quiet(n: int, **over) -> Scenario:
    """A world with no hazards, no adversaries and frozen-slow bots."""
    bots = {
        "sensor_range": 30.0,
        "speed": {"ground": 1e-6, "tower": 1.0, "wire": 1e-6},
        "swarm": {"min_size": 2, "max_size": 4, "disperse_time": 3.0},
        **over.pop("bots", {}),
    }
    return quiet_scenario(n, seed=3, method="irc", bots=bots, **over)


def place(sim: Simulation, xy) -> None:
    xy = np.asarray(xy, float)
    sim.bots.x[:] = xy[:, 0]
    sim.bots.y[:] = xy[:, 1]


def swarm_sets(sim: Simulation) -> list[set[int]]:
    return sorted((set(s.members.tolist()) for s in sim.registry.swarms.values()), key=min)


def test_two_bots_in_range_form_a_swarm():
    """Two bots within sensor range form one swarm; a third far away stays alone."""
    sim = Simulation(quiet(3))
    place(sim, [(100, 100), (120, 100), (600, 600)])
    sim.registry.update(0.0)
    assert swarm_sets(sim) == [{0, 1}]
    assert sim.bots.swarm[2] == -1 and sim.stats["swarms_formed"] == 1


def test_bots_out_of_range_stay_alone():
    """Bots farther apart than the sensor range form nothing."""
    sim = Simulation(quiet(2))
    place(sim, [(100, 100), (131, 100)])
    sim.registry.update(0.0)
    assert swarm_sets(sim) == []


def test_min_size_three():
    """With min_size 3 a pair is not a swarm, a trio is."""
    sim = Simulation(quiet(5, bots={"swarm": {"min_size": 3, "max_size": 5}}))
    place(sim, [(100, 100), (110, 100), (500, 500), (510, 500), (520, 500)])
    sim.registry.update(0.0)
    assert swarm_sets(sim) == [{2, 3, 4}]


def test_leader_is_longest_survivor():
    """The member born earliest leads; ties go to the lowest id."""
    sim = Simulation(quiet(3))
    place(sim, [(100, 100), (110, 100), (120, 100)])
    sim.bots.born[:] = [5.0, -2.0, 1.0]
    sim.registry.update(0.0)
    (sw,) = sim.registry.swarms.values()
    assert sw.leader == 1


def test_reelection_when_leader_dies():
    """When the leader dies the longest survivor among the rest takes over."""
    sim = Simulation(quiet(3))
    place(sim, [(100, 100), (110, 100), (120, 100)])
    sim.bots.born[:] = [0.0, -2.0, -1.0]
    sim.registry.update(0.0)
    (sw,) = sim.registry.swarms.values()
    sim.bots.kill(np.array([1]), "test")
    sim.registry.update(0.2)
    assert sw.leader == 2 and set(sw.members.tolist()) == {0, 2}
    assert sim.stats["bots_lost"] == {"test": 1}


def test_reelection_when_older_bot_joins():
    """A joining bot that survived longer becomes leader."""
    sim = Simulation(quiet(3))
    place(sim, [(100, 100), (110, 100), (300, 100)])
    sim.bots.born[:] = [0.0, 1.0, -5.0]
    sim.registry.update(0.0)
    (sw,) = sim.registry.swarms.values()
    assert sw.leader == 0
    sim.bots.x[2] = 125.0
    sim.registry.update(0.2)
    assert sw.leader == 2 and set(sw.members.tolist()) == {0, 1, 2}


def test_swarm_of_two_losing_a_member_dissolves():
    """A pair losing one bot dissolves; the survivor is alone again."""
    sim = Simulation(quiet(2))
    place(sim, [(100, 100), (110, 100)])
    sim.registry.update(0.0)
    sim.bots.kill(np.array([0]), "test")
    sim.registry.update(0.2)
    assert swarm_sets(sim) == [] and sim.bots.swarm[1] == -1
    assert sim.stats["swarms_dissolved"] == 1


def test_swarms_merge():
    """Two swarms coming into range merge; the one with the older leader absorbs the other."""
    sim = Simulation(quiet(4))
    place(sim, [(100, 100), (110, 100), (300, 100), (310, 100)])
    sim.bots.born[:] = [0.0, 0.0, -3.0, 0.0]
    sim.registry.update(0.0)
    older = sim.bots.swarm[2]
    sim.bots.x[2:] = [125.0, 135.0]
    sim.registry.update(0.2)
    assert swarm_sets(sim) == [{0, 1, 2, 3}]
    (sw,) = sim.registry.swarms.values()
    assert sw.id == older and sw.leader == 2 and sim.stats["swarms_merged"] == 1


def test_swarm_over_max_size_disperses():
    """A group over max_size disperses: no swarm; the bots move apart and join nothing a while."""
    sim = Simulation(quiet(5))  # max_size 4
    place(sim, [(100, 100), (110, 100), (120, 100), (130, 100), (300, 300)])
    sim.registry.update(0.0)
    assert swarm_sets(sim) == [{0, 1, 2, 3}]
    sim.bots.x[4], sim.bots.y[4] = 140.0, 100.0
    sim.registry.update(0.2)
    assert swarm_sets(sim) == [] and sim.stats["swarms_dispersed"] == 1
    assert sim.bots.cooldown_until.tolist() == pytest.approx([3.2] * 5)
    sim.registry.update(1.0)
    assert swarm_sets(sim) == []  # still moving apart


def test_dispersed_bots_move_apart():
    """During the dispersal time lone bots head away from where the swarm was."""
    sc = quiet(5, bots={"speed": {"ground": 1.5}})
    sim = Simulation(sc)
    place(sim, [(100, 100), (110, 100), (120, 100), (130, 100), (140, 100)])
    spread0 = np.ptp(sim.bots.x)
    sim.run(until=2.0)
    assert np.ptp(sim.bots.x) > spread0 + 2.0
    assert swarm_sets(sim) == []


def test_split_keeps_the_leaders_group():
    """Members that drift out of range leave; the leader's group remains the swarm."""
    sim = Simulation(quiet(4))
    place(sim, [(100, 100), (110, 100), (120, 100), (130, 100)])
    sim.bots.born[:] = [0.0, 0.0, 0.0, -1.0]
    sim.registry.update(0.0)
    (sw,) = sim.registry.swarms.values()
    sim.bots.x[:2] = [20.0, 30.0]  # 0 and 1 drift away together
    sim.registry.update(0.2)
    assert set(sw.members.tolist()) == {2, 3} and sw.leader == 3
    assert swarm_sets(sim) == [{0, 1}, {2, 3}]  # the leavers form their own swarm
    assert sim.registry.swarms[sim.bots.swarm[0]].id != sw.id


def test_ground_and_wire_bots_do_not_link():
    """A bot on a wire and one on the ground below it are not one swarm."""
    sim = Simulation(quiet(2))
    g = sim.geometry
    sim.bots.support[0] = 2
    sim.bots.line[0], sim.bots.arc[0] = 0, 10.0
    sim.bots.sync_wire(np.array([0]))
    sim.bots.x[1], sim.bots.y[1] = sim.bots.x[0], sim.bots.y[0]
    sim.registry.update(0.0)
    assert swarm_sets(sim) == [] and g.n_towers > 0


def update(sim: Simulation, t: float) -> None:
    """Re-link the swarms by hand and let the learners follow (knowledge travels)."""
    sim.registry.update(t)
    sim.controllers.deliver(sim.world.take_events())


def ctl(sim: Simulation, sw):
    return sim.controllers.controllers[sw.id]


def _teach(sim: Simulation, sw, value: float) -> None:
    ctl(sim, sw).p[(12, 3)] = value


def test_leavers_carry_a_copy_of_the_knowledge():
    """Bots leaving a swarm carry what it knew; a swarm they form starts from it."""
    sim = Simulation(quiet(4))
    place(sim, [(100, 100), (110, 100), (120, 100), (130, 100)])
    sim.bots.born[:] = [0.0, 0.0, 0.0, -1.0]
    update(sim, 0.0)
    (sw,) = sim.registry.swarms.values()
    _teach(sim, sw, 0.75)
    sim.bots.x[:2] = [20.0, 30.0]
    update(sim, 0.2)
    new = sim.registry.swarms[sim.bots.swarm[0]]
    assert ctl(sim, new) is not ctl(sim, sw) and ctl(sim, new).p[(12, 3)] == 0.75
    _teach(sim, new, 0.1)  # copies, not shared
    assert ctl(sim, sw).p[(12, 3)] == 0.75


def test_new_swarm_starts_from_its_leaders_knowledge():
    """Of two lone bots carrying different knowledge, the leader's is the one used."""
    sim = Simulation(quiet(4))
    place(sim, [(100, 100), (110, 100), (500, 500), (510, 500)])
    sim.bots.born[:] = [0.0, 0.0, 0.0, 0.0]
    update(sim, 0.0)
    a, b = list(sim.registry.swarms.values())
    _teach(sim, a, 0.3)
    _teach(sim, b, 0.9)
    sim.bots.kill(np.array([1, 3]), "test")  # both pairs dissolve; 0 and 2 carry copies
    update(sim, 0.2)
    sim.bots.born[:] = [0.0, 0.0, -1.0, 0.0]  # bot 2 has survived longer
    sim.bots.x[0], sim.bots.y[0] = 490.0, 500.0
    update(sim, 0.4)
    (c,) = sim.registry.swarms.values()
    assert c.leader == 2 and ctl(sim, c).p[(12, 3)] == 0.9


def test_dissolved_swarm_rows_stay_in_the_episode():
    """A swarm that dissolves mid-episode keeps its rows in that episode's record."""
    sim = Simulation(quiet(2, controller={"method": "random"}))
    place(sim, [(100, 100), (110, 100)])
    recs = []
    sim.run(until=1.0)
    (sw,) = sim.registry.swarms.values()
    sid = sw.id
    sim.bots.kill(np.array([0]), "test")
    sim.run(until=4.5, on_episode=recs.append)
    rows = recs[0].ethogram
    assert len(rows) and set(rows["swarm"].tolist()) == {sid}
    assert (rows["t"] <= 1.0 + 1e-9).all()


def test_components_match_scipy():
    """The vectorised connected components give scipy.sparse.csgraph's labels, and each
    component's smallest node."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from ecosim.world.swarms import components

    rng = np.random.default_rng(1)
    for n, r in ((1, 1.0), (50, 0.0), (300, 30.0), (2000, 40.0), (500, 200.0)):
        pairs = cKDTree(rng.uniform(0, 1000, (n, 2))).query_pairs(r, output_type="ndarray")
        k, lab, first = components(n, pairs)
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        k2, lab2 = connected_components(g, directed=False)
        assert k == k2 and lab.tolist() == lab2.tolist()
        assert first.tolist() == [int(np.flatnonzero(lab2 == c)[0]) for c in range(k2)]


def test_means_of_runs_are_each_runs_own_mean():
    """The centres of swarms formed together are those each one's ``_mean`` gives, bit for
    bit, for runs short (summed together) and long (one by one)."""
    from ecosim.world.swarms import _mean, _means

    rng = np.random.default_rng(5)
    size = rng.integers(1, 12, 400)
    v = rng.uniform(0, 1e4, size.sum()) ** rng.uniform(0.5, 1.5, size.sum())
    start = np.cumsum(size) - size
    assert _means(v, start, size).tolist() == [_mean(v[a : a + n]) for a, n in zip(start, size)]


def test_lone_bot_searches_out_a_bot_in_range():
    """A lone bot heads for another bot it detects (min_size 3, so the pair is no swarm)."""
    sim = Simulation(
        quiet(2, bots={"speed": {"ground": 1.5}, "swarm": {"min_size": 3, "max_size": 4}})
    )
    place(sim, [(100, 100), (125, 100)])
    sim.run(until=2.0)
    assert sim.bots.x[1] - sim.bots.x[0] < 25.0 - 2 * 2.5


def test_lone_bot_rests_when_low():
    """A lone bot with low charge stays put (recharging)."""
    sim = Simulation(quiet(1, bots={"speed": {"ground": 1.5}, "initial_charge": 0.1}))
    place(sim, [(100, 100)])
    sim.run(until=2.0)
    assert (sim.bots.x[0], sim.bots.y[0]) == (100.0, 100.0)


def test_swarms_formed_in_one_update_in_group_order():
    """Groups of lone bots formed at once get ids in the order of their smallest bot, the
    leader elect would choose (earliest birth, then lowest index), and their events and
    centres in that order."""
    from ecosim.world.boundary import Formed

    sim = Simulation(quiet(9))
    place(sim, [(500, 100), (100, 100), (120, 100), (300, 100), (310, 100), (320, 100),
                (700, 100), (720, 100), (510, 100)])
    sim.bots.born[:] = [0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    reg = sim.registry
    reg.update(0.0)
    formed = [e for e in sim.world.take_events() if isinstance(e, Formed)]
    assert [(e.swarm, e.members, e.leader) for e in formed] == [
        (0, (0, 8), 0), (1, (1, 2), 1), (2, (3, 4, 5), 4), (3, (6, 7), 6)]
    assert [(s.id, s.leader, s.members.tolist()) for s in reg.swarms.values()] == [
        (0, 0, [0, 8]), (1, 1, [1, 2]), (2, 4, [3, 4, 5]), (3, 6, [6, 7])]
    log = sim.world.event_log.take().to_pylist()
    assert [(r["swarm"], r["x"]) for r in log if r["kind"] == "swarm_formed"] == [
        (0, 505.0), (1, 110.0), (2, 310.0), (3, 710.0)]
    assert sim.bots.swarm.tolist() == [0, 1, 1, 2, 2, 2, 3, 3, 0]


def test_arrivals_grow_the_arrays_by_an_eighth_into_the_lowest_free_slots():
    """A full population grows by an eighth for an arrival; freed slots are taken first."""
    sim = Simulation(quiet(16))
    b = sim.bots
    assert b.add(1, 1.0).tolist() == [16] and b.n == 18
    assert b.add(2, 1.0).tolist() == [17, 18] and b.n == 20
    b.kill(np.array([3]), "test")
    assert b.add(1, 2.0).tolist() == [3] and b.uid[3] == 19


def test_roster_gives_each_swarms_members_and_leader_through_packing():
    """The roster's runs stay each swarm's members (in any order of swarms asked for) while
    members change, swarms go and the flat array is packed and grown."""
    from ecosim.world.swarms import Roster

    rng = np.random.default_rng(2)
    roster, ref = Roster(), {}
    for _ in range(400):
        sids = rng.choice(300, rng.integers(1, 6), replace=False)
        for sid in sids.tolist():
            if sid in ref and rng.random() < 0.3:
                roster.drop(sid)
                del ref[sid]
        fresh = [s for s in sids.tolist() if s not in ref or rng.random() < 0.5]
        if fresh:
            members = [np.sort(rng.choice(10_000, rng.integers(1, 40), replace=False))
                       for _ in fresh]
            roster.put(np.array(fresh), np.concatenate(members), np.array(list(map(len, members))))
            roster.leader[fresh] = [int(m[0]) for m in members]
            ref.update(zip(fresh, members))
        ask = rng.permutation(list(ref))
        mem, seg, size, leader = roster.gather(ask)
        want = [ref[s] for s in ask.tolist()]
        assert mem.tolist() == np.concatenate(want).tolist()
        assert seg.tolist() == np.repeat(np.arange(len(ask)), size).tolist()
        assert size.tolist() == list(map(len, want)) and leader.tolist() == [w[0] for w in want]
    assert len(roster.flat) > 1024  # it was packed and grown
