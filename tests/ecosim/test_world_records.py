"""What the world records for pictures: events and the richer trajectory, against its own counts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from test_world_simulation import busy, collect, frame

from ecosim.scenario.schema import Scenario
from ecosim.world import Simulation
from ecosim.world.records import EVENT_KINDS, EventLog


@pytest.fixture(scope="module")
def lively():
    sc = busy(seed=3, duration=60.0, lightning={"strike_rate": 2.0},
              bots={"count": 40, "spawn_area": "near_lines", "speed": {"tower": 5.0},
                    "arrival_rate": 0.2})
    sim, recs = collect(sc)
    return sim, recs, sim.take_records().to_pandas(), sim.trajectory().to_pandas()


def test_event_counts_match_the_world_counters(lively) -> None:
    """Storms, strikes, faults, attacks, deaths, arrivals, swarms, mounts and inspections."""
    sim, _, ev, _ = lively
    st = sim.stats
    n = ev["kind"].value_counts()
    assert set(n.index) <= set(EVENT_KINDS)
    assert n.get("storm_start", 0) == st["storms"] > 0
    assert n.get("strike", 0) == st["lightning_strikes"] > 0
    assert n.get("emf_fault", 0) == st["emf_faults"] > 0
    assert n.get("emf_reported", 0) == st["emf_reported"]
    assert n.get("attack", 0) == st["adversary_attacks"]
    assert n.get("arrival", 0) == st["bots_arrived"] > 0
    assert n.get("swarm_formed", 0) == st["swarms_formed"] > 0
    assert n.get("swarm_merged", 0) == st["swarms_merged"]
    assert n.get("swarm_dispersed", 0) == st["swarms_dispersed"]
    assert n.get("swarm_dissolved", 0) == st["swarms_dissolved"]
    assert n.get("mount", 0) == st["mounts"]
    assert n.get("blown_off", 0) == st["blown_off"]
    assert n.get("episode_end", 0) == st["episodes"]
    deaths = ev[ev["kind"] == "death"]["cause"].value_counts().to_dict()
    assert deaths == {k: v for k, v in st["bots_lost"].items() if v}
    insp = ev[ev["kind"] == "inspection"]
    assert (insp["t"] >= 0).sum() == st["towers_inspected"]
    assert (insp["t"] < 0).sum() == len(sim.geometry.tx)  # last inspections before the run
    assert insp.loc[insp["t"] >= 0, "swarm"].notna().all()


def test_events_carry_positions_and_ids(lively) -> None:
    """Strikes and attacks have positions on the plane; deaths name the bot; nulls are nulls."""
    sim, _, ev, _ = lively
    g = sim.geometry
    for kind in ("strike", "attack", "death", "emf_fault", "arrival"):
        rows = ev[ev["kind"] == kind]
        assert rows["x"].between(0, g.width).all() and rows["y"].between(0, g.height).all()
    assert ev.loc[ev["kind"] == "death", "bot"].notna().all()
    assert ev.loc[ev["kind"].isin(["storm_start", "storm_end"]), "x"].isna().all()
    run = ev[ev["t"] >= 0]
    assert run["t"].is_monotonic_increasing  # written in the order they happen


def test_trajectory_swarm_leader_state_action(lively) -> None:
    """Each swarm has one leader per sample; lone bots are state 17; a member's (s, a) was
    chosen."""
    _, recs, _, tr = lively
    bots = tr[tr["kind"] == "bot"]
    members = bots[bots["swarm"].notna()]
    leaders = members.groupby(["t", "swarm"])["leader"].sum()
    assert (leaders == 1).all()
    lone = bots[bots["swarm"].isna()]
    assert (lone["state"] == 17).all() and lone["action"].isin([1, 2, 3]).all()
    assert not lone["leader"].any()
    assert (lone.loc[lone["dormant"], "action"] == 2).all()
    eth = frame(recs)
    chosen = eth[eth["d"] == 1]
    decided = members.dropna(subset=["state"])
    assert len(decided) > 100
    pairs = set(zip(chosen["swarm"], chosen["s"], chosen["a"]))
    seen = set(zip(decided["swarm"].astype(int), decided["state"].astype(int),
                   decided["action"].astype(int)))
    assert seen <= pairs
    adv = tr[tr["kind"] != "bot"]
    assert adv["swarm"].isna().all() and adv["charge"].isna().all() and len(adv)


def test_records_do_not_change_the_ethograms() -> None:
    """The same run with events and trajectory off gives the same ethograms."""
    on = frame(collect(busy(seed=5, duration=20.0))[1])
    off_sc = busy(seed=5, duration=20.0, output={"trajectory_interval": 0, "events": False})
    sim, recs = collect(off_sc)
    pd.testing.assert_frame_equal(on, frame(recs))
    assert sim.take_records().num_rows == 0 and sim.trajectory().num_rows == 0


def test_event_log_refuses_unknown_kinds_and_fields() -> None:
    """A typo in a hook is an error, not a silent column."""
    log = EventLog()
    with pytest.raises(ValueError, match="unknown event kind 'strik'"):
        log.emit("strik", 1.0)
    with pytest.raises(ValueError, match="has no field"):
        log.emit("strike", 1.0, 2.0, 3.0, bot=4)
    log.emit("death", 2.0, np.array([1.0, 2.0]), np.array([3.0, 4.0]), bot=np.array([7, 8]),
             cause="wind", swarm=np.array([-1, 5]))
    t = log.take().to_pandas()
    assert t["bot"].tolist() == [7, 8] and t["cause"].tolist() == ["wind", "wind"]
    assert pd.isna(t["swarm"][0]) and t["swarm"][1] == 5


def test_scenario_default_records_on() -> None:
    """Events are written by default (output.events)."""
    assert Scenario().output.events is True
    assert Simulation(Scenario(duration=1.0)).world.event_log.enabled
