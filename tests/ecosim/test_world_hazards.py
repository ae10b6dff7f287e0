"""Hazards and energy in small hand-built worlds: lightning, wind, adversaries, sunlight,
shut-down and removal of dormant bots."""

from __future__ import annotations

import numpy as np
import pytest
from handbuilt import Always, quiet_scenario

from ecosim.scenario.schema import Scenario
from ecosim.world import Simulation
from ecosim.world.bots import GROUND, RECHARGE, SHUTDOWN, TOWER, WIRE


def quiet(n: int, **over) -> Scenario:
    """A world with no hazards unless asked, no adversaries, no crawling drain."""
    return quiet_scenario(n, seed=5, bots=over.pop("bots", None), **over)


def mount(sim: Simulation, bots, line: int = 0, arc: float = 10.0) -> None:
    b = sim.bots
    idx = np.asarray(bots)
    b.support[idx] = WIRE
    b.line[idx] = line
    b.arc[idx] = arc + np.arange(len(idx))
    b.sync_wire(idx)


def test_lightning_forces_mounted_swarm_off_the_wire():
    """A strike near a swarm on a wire drops every member to the ground and hurts them."""
    sim = Simulation(quiet(3, lightning={"kill_chance": 0.0, "damage": 0.3}))
    mount(sim, [0, 1])
    sim.bots.x[2], sim.bots.y[2] = 900.0, 900.0
    sim.registry.update(0.0)
    assert len(sim.registry.swarms) == 1
    x, y = sim.bots.x[0], sim.bots.y[0]
    sim.strikes.strike(float(x), float(y) + 10.0)
    assert (sim.bots.support[:2] == GROUND).all() and (sim.bots.z[:2] == 0).all()
    assert sim.bots.charge[:2] == pytest.approx([0.5, 0.5])
    assert sim.bots.charge[2] == pytest.approx(0.8)
    assert sim.stats["forced_dismounts"] == 1


def test_lightning_spares_bots_on_the_ground():
    """Bots on the ground inside the radius are neither moved nor hurt."""
    sim = Simulation(quiet(2))
    sim.bots.x[:], sim.bots.y[:] = 100.0, 360.0
    sim.strikes.strike(100.0, 350.0)
    assert sim.bots.charge.tolist() == pytest.approx([0.8, 0.8])


def test_lightning_can_destroy_bots_on_wires():
    """With kill chance 1 every bot on a wire inside the radius is lost to lightning."""
    sim = Simulation(quiet(2, lightning={"kill_chance": 1.0}))
    mount(sim, [0, 1])
    sim.strikes.strike(float(sim.bots.x[0]), float(sim.bots.y[0]))
    assert not sim.bots.alive.any() and sim.stats["bots_lost"] == {"lightning": 2}


def test_storm_lightning_process_forces_swarms_down():
    """In a long storm with frequent strikes near a mounted swarm, it is forced off (process)."""
    sc = quiet(
        2,
        storms={"rate": 100.0, "duration": 1000.0},
        controller={"method": "random"},
        lightning={"strike_rate": 20.0, "danger_radius": 2000.0, "kill_chance": 0.0, "damage": 0.0},
        bots={"speed": {"tower": 1e-3}},
    )
    sim = Simulation(sc)
    sim.controllers.make_controller = lambda sid, knowledge: Always(9, sid)  # inspect: stay up
    mount(sim, [0, 1])
    sim.run(until=3.0)
    assert sim.stats["lightning_strikes"] > 0 and sim.stats["forced_dismounts"] > 0
    assert not (sim.bots.support == WIRE).any()


def test_lightning_zone_is_a_danger_state():
    """While a strike builds near a mounted swarm, the swarm perceives state 15 (pc lightning)."""

    sim = Simulation(quiet(2))
    mount(sim, [0, 1])
    sim.registry.update(0.0)
    sim.lightning.zones.append((float(sim.bots.x[0]), float(sim.bots.y[0]), 1.0))
    p = sim.decisions.perceive(list(sim.registry.swarms.values()), sim.now)
    assert p.s.tolist() == [15] and p.pc.tolist() == [2]


def test_high_winds_blow_unsheltered_bots_off_wires():
    """High winds knock bots off a wire unless they shelter."""
    sc = quiet(
        40,
        wind={"mean": 30.0, "blow_off_chance": 1.0, "fall_kill_chance": 0.0},
        bots={"sensor_range": 0.1},
    )
    sim = Simulation(sc)
    mount(sim, range(40), arc=0.0)
    sim.bots.arc[:] = np.arange(40) * 2.0
    sim.bots.sync_wire(np.arange(40))
    sim.bots.shelter_until[:20] = np.inf
    sim._wind(0.0)
    assert (sim.bots.support[:20] == WIRE).all()
    assert (sim.bots.support[20:] == GROUND).all() and sim.stats["blown_off"] == 20


def test_wind_is_high_only_over_threshold():
    """Wind = mean + storm intensity; high winds at the threshold."""
    sim = Simulation(
        quiet(1, wind={"mean": 10.0, "high_threshold": 14.0}, storms={"intensity": 5.0})
    )
    assert not sim.weather.high_winds()
    sim.weather.storm = True
    assert sim.weather.wind() == 15.0 and sim.weather.high_winds()


def test_adversary_hunts_a_bot_on_the_ground():
    """A fox moves toward a ground bot in its sensor range and drains it on attack."""
    sc = quiet(
        1,
        adversaries=[
            {
                "count": 1,
                "speed": 3.0,
                "sensor_range": 50.0,
                "attack_range": 3.0,
                "attack_drain": 0.1,
                "kill_chance": 0.0,
                "attack_interval": 0.5,
            }
        ],
        bots={"speed": {"ground": 1e-6}},
        sunlight={"start_phase": 0.0},
    )
    sim = Simulation(sc)
    sim.bots.x[0], sim.bots.y[0] = 500.0, 500.0
    sim.adversaries.x[0], sim.adversaries.y[0] = 470.0, 500.0
    sim.run(until=12.0)
    assert abs(sim.adversaries.x[0] - 500.0) < 3.0
    assert sim.bots.charge[0] < 0.8 - 0.2 and sim.stats["adversary_attacks"] >= 2


def test_adversary_ignores_bots_on_wires_and_out_of_range():
    """Bots up on a wire, or beyond the sensor range, are not hunted."""
    sc = quiet(2, adversaries=[{"count": 1, "sensor_range": 50.0, "kill_chance": 0.0}])
    sim = Simulation(sc)
    mount(sim, [0])
    sim.bots.x[1], sim.bots.y[1] = 900.0, 100.0
    sim.adversaries.x[0], sim.adversaries.y[0] = float(sim.bots.x[0]), float(sim.bots.y[0])
    sim.adversaries.step(0.2)
    assert sim.adversaries.attacks == 0
    assert sim.bots.charge.tolist() == pytest.approx([0.8, 0.8])


def test_adversary_can_destroy_bots():
    """With kill chance 1 an attack destroys the bot."""
    sc = quiet(1, adversaries=[{"count": 1, "kill_chance": 1.0}])
    sim = Simulation(sc)
    sim.adversaries.x[0], sim.adversaries.y[0] = float(sim.bots.x[0]), float(sim.bots.y[0])
    sim.adversaries.step(0.2)
    assert sim.stats["bots_lost"] == {"adversary": 1}


def test_hidden_bots_are_invisible_to_adversaries():
    """A bot hiding until after the adversary's step is not attacked."""
    sc = quiet(1, adversaries=[{"count": 1, "kill_chance": 0.0}])
    sim = Simulation(sc)
    sim.bots.hidden_until[0] = 1.0
    sim.adversaries.x[0], sim.adversaries.y[0] = float(sim.bots.x[0]), float(sim.bots.y[0])
    sim.adversaries.step(0.2)
    assert sim.adversaries.attacks == 0


def test_solar_recharge_in_sunlight_only():
    """Recharging raises charge at noon by solar_recharge x irradiance, not at midnight."""
    for phase, gain in ((0.5, 0.02), (0.0, 0.0)):
        sim = Simulation(quiet(1, bots={"solar_recharge": 0.02}, sunlight={"start_phase": phase}))
        sim.bots.activity[0] = RECHARGE
        sim.bots.energy(1.0, sim.weather.irradiance(0.0), 0.0)
        assert sim.bots.charge[0] == pytest.approx(0.8 + gain)


def test_clouds_weaken_sunlight():
    """Overcast skies reduce irradiance (Kasten-Czeplak) and make sunlight weak."""
    sim = Simulation(quiet(1, sunlight={"cloud_mean": 1.0}))
    assert sim.weather.irradiance() == pytest.approx(0.25)
    assert not sim.weather.plenty_sun()


def test_activity_drains_charge():
    """Crawling drains move_drain, rapid crawling more, shut-down nothing."""
    sim = Simulation(
        quiet(
            4,
            bots={"idle_drain": 0.01, "move_drain": 0.02, "rapid_drain_factor": 3.0},
            sunlight={"start_phase": 0.0},
        )
    )
    sim.bots.activity[:] = [0, 1, 2, SHUTDOWN]
    sim.bots.energy(1.0, 0.0, 0.0)
    assert sim.bots.charge.tolist() == pytest.approx([0.79, 0.78, 0.74, 0.8])


def test_shut_down_at_zero_and_removal_when_dormant():
    """At zero charge a bot shuts down and leaves its swarm; still dormant later, it is removed."""
    sc = quiet(
        2, bots={"dormant_removal": 5.0}, sunlight={"start_phase": 0.0, "day_length": 1000.0}
    )
    sim = Simulation(sc)
    sim.bots.x[:], sim.bots.y[:] = [100.0, 110.0], [100.0, 100.0]
    sim.registry.update(0.0)
    sim.bots.charge[0] = 0.0
    sim.bots.energy(0.2, 0.0, 0.2)
    assert sim.bots.dormant[0] and sim.bots.alive[0]
    sim.registry.update(0.4)
    assert sim.bots.swarm[0] == -1 and len(sim.registry.swarms) == 0
    sim.bots.energy(0.2, 0.0, 5.2)
    assert not sim.bots.alive[0] and sim.stats["bots_lost"] == {"dormant": 1}


def test_dormant_bot_wakes_in_sunlight():
    """A shut-down bot recharging in sunlight wakes at wake_charge and is not removed."""
    sim = Simulation(quiet(1, bots={"wake_charge": 0.1, "solar_recharge": 0.1}))
    sim.bots.charge[0] = 0.0
    # shuts down in the dark (in sunlight its cells would keep it up)
    sim.bots.energy(0.1, 0.0, 0.0)
    assert sim.bots.dormant[0]
    for k in range(1, 40):
        sim.bots.energy(0.1, 1.0, 0.1 * k)
    assert sim.bots.alive[0] and not sim.bots.dormant[0] and sim.bots.charge[0] >= 0.1


def test_emf_fault_detected_within_range():
    """An EMF fault is detected within detect_range and reported once."""
    sim = Simulation(quiet(1, emf={"detect_range": 40.0}))
    sim.emf.x, sim.emf.y = np.array([100.0]), np.array([350.0])
    sim.emf.reported = np.array([False])
    sim.emf._ids = np.array([0])
    assert sim.emf.detect(np.array([130.0, 150.0]), np.array([350.0, 350.0])).tolist() == [0, -1]
    sim.emf.report(np.array([0, 0]))
    assert sim.emf.reports == 1 and sim.emf.detect(
        np.array([130.0]), np.array([350.0])
    ).tolist() == [-1]


def test_towers_remember_inspections():
    """A tower inspected at t needs inspection again after inspection_interval."""
    sim = Simulation(quiet(1, world={"inspection_interval": 60.0}))
    sim.towers.inspect(np.array([0]), 10.0)
    assert not sim.towers.needs(69.9)[0] and sim.towers.needs(70.0)[0]


def test_climb_puts_swarm_on_the_wire():
    """Mounting walks to the tower and climbs at the tower speed; the swarm is busy meanwhile."""
    sc = quiet(2, bots={"speed": {"ground": 1.0, "tower": 10.0}})
    sim = Simulation(sc)
    g = sim.geometry
    sim.bots.x[:], sim.bots.y[:] = [g.tx[1] - 10.0, g.tx[1] - 5.0], [g.ty[1]] * 2
    sim.registry.update(0.0)
    (sw,) = sim.registry.swarms.values()
    sim.climbs.climb(sw, 1)
    assert sw.busy and (sim.bots.support == TOWER).all()
    sim.env.run(until=12.9)  # 10 m walk + 30 m / 10 m/s = 13 s
    assert sw.busy
    sim.env.run(until=13.1)
    assert not sw.busy and (sim.bots.support == WIRE).all()
    assert sim.bots.arc.tolist() == pytest.approx([g.tarc[1]] * 2)
    assert sim.bots.z.tolist() == pytest.approx([g.th[1]] * 2)


def test_towers_fall_due_and_count_waiting_time():
    """The towers' process notices each tower falling due; overdue tower-seconds add up."""
    sim = Simulation(quiet(0, world={"inspection_interval": 10.0}))
    n = sim.geometry.n_towers
    sim.towers.last[:] = -5.0
    sim.towers.last[0] = -8.0  # due at t = 2, the others at t = 5
    sim.run(until=4.0)
    assert sim.towers.overdue_time == pytest.approx(2.0)
    sim.towers.inspect(np.array([0]), 4.0)
    sim.run(until=6.0)
    assert sim.towers.overdue_time == pytest.approx(2.0 + (n - 1) * 1.0)
    assert sim.stats["tower_overdue_time"] == pytest.approx(2.0 + (n - 1) * 1.0)


def test_new_bots_arrive_and_reuse_slots():
    """With an arrival rate, bots arrive (born later, new ids); removed bots' slots are reused."""
    sim = Simulation(quiet(3, bots={"arrival_rate": 2.0}, output={"trajectory_interval": 1.0}))
    sim.bots.kill(np.array([0]), "test")
    sim.run(until=5.0)
    b = sim.bots
    assert sim.stats["bots_arrived"] > 3 and b.alive[0] and b.born[0] > 0
    assert len(set(b.uid[b.alive].tolist())) == int(b.alive.sum()) and b.uid[0] >= 3
    assert sim.stats["bots_alive"] == 3 - 1 + sim.stats["bots_arrived"]
    ids = set(sim.trajectory().to_pandas().query("kind == 'bot'")["id"])
    assert ids >= {1, 2} and 0 not in ids and max(ids) >= 3  # 0 was removed before the first sample


def test_ranges_are_inclusive():
    """A fault, a strike zone or an adversary exactly at the range counts as within it."""
    sim = Simulation(
        quiet(
            1,
            emf={"detect_range": 40.0},
            lightning={"danger_radius": 60.0},
            adversaries=[{"count": 1}],
        )
    )
    sim.emf.x, sim.emf.y = np.array([100.0]), np.array([350.0])
    sim.emf.reported, sim.emf._ids = np.array([False]), np.array([0])
    assert sim.emf.detect(np.array([140.0]), np.array([350.0])).tolist() == [0]
    sim.lightning.zones.append((100.0, 350.0, 1.0))
    assert sim.lightning.danger(np.array([160.0, 160.1]), np.array([350.0, 350.0])).tolist() == [
        True,
        False,
    ]
    sim.adversaries.x[0], sim.adversaries.y[0] = 0.0, 0.0
    assert sim.adversaries.nearest(np.array([30.0]), np.array([0.0]), 30.0)[1].tolist() == [0]


def test_gusts_add_to_the_wind_while_they_last():
    """Each gust adds its strength until it ends, whatever order gusts end in."""
    sim = Simulation(quiet(1, wind={"mean": 2.0}))
    sim.weather._gusts = [(5.0, 3.0), (9.0, 4.0)]
    sim.weather._gusts.insert(0, (1.0, 10.0))
    sim.weather._gusts.sort()
    assert sim.weather.wind(0.5) == 19.0
    assert sim.weather.wind(2.0) == 9.0
    assert sim.weather.wind(6.0) == 6.0
    assert sim.weather.wind(10.0) == 2.0


def test_gust_process_counts_only_gusts_in_progress():
    """After many Poisson gusts, the wind is the mean plus exactly the gusts still going on."""
    sim = Simulation(quiet(1, wind={"mean": 2.0, "gust_rate": 5.0, "gust_duration": 1.0}))
    sim.run(until=3.0)
    gusts = list(sim.weather._gusts)
    t = sim.now
    assert sim.weather.wind() == pytest.approx(2.0 + sum(s for end, s in gusts if end > t))
    assert [g[0] for g in gusts] == sorted(g[0] for g in gusts)
