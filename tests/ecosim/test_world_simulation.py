"""The Simulation contract: episodes, reproducibility, streams, trajectories, errors."""

from __future__ import annotations

import gc
import itertools
from pathlib import Path

import numpy as np
import pytest

from ecosim.scenario.schema import Scenario
from ecosim.world import COMPONENTS, Simulation
from learning import CORE_COLUMNS, UnknownMethodError

ROOT = Path(__file__).resolve().parents[2]


def busy(seed: int = 11, method: str = "irc", **over) -> Scenario:
    """A small lively world: 40 bots near the lines, storms, foxes, EMF."""
    d = {
        "seed": seed,
        "duration": 20.0,
        "bots": {"count": 40, "spawn_area": "near_lines", "speed": {"tower": 5.0}},
        "storms": {"rate": 0.2, "duration": 10.0},
        "adversaries": [{"count": 4}],
        "emf": {"fault_rate": 0.2},
        "controller": {"method": method},
        "output": {"trajectory_interval": 1.0},
    }
    d.update(over)
    return Scenario.model_validate(d)


def collect(sc: Scenario, until: float | None = None):
    sim = Simulation(sc)
    recs = []
    sim.run(until=until, on_episode=recs.append)
    return sim, recs


def frame(recs):
    import pandas as pd

    return pd.concat([r.ethogram.to_pandas() for r in recs], ignore_index=True)


def test_same_seed_same_ethograms():
    """The same scenario and seed give identical ethograms, twice."""
    _, a = collect(busy(seed=4))
    _, b = collect(busy(seed=4))
    fa, fb = frame(a), frame(b)
    assert len(fa) > 100
    assert fa.equals(fb)


def test_different_seed_differs():
    """Another seed gives other ethograms."""
    _, a = collect(busy(seed=4))
    _, b = collect(busy(seed=5))
    fa, fb = frame(a), frame(b)
    assert len(fa) != len(fb) or not fa.equals(fb)


def test_episode_lengths_follow_the_rule():
    """Episodes tile time, each 2.0, 2.2, ..., 4.0 s long, and several lengths occur."""
    _, recs = collect(busy(duration=60.0))
    lengths = np.round([r.end - r.start for r in recs], 6)
    assert set(lengths) <= {round(2.0 + 0.2 * k, 6) for k in range(11)} and len(set(lengths)) > 3
    assert [r.index for r in recs] == list(range(len(recs)))
    assert all(a.end == b.start for a, b in itertools.pairwise(recs))


def test_episode_record_columns_and_rows():
    """A record stacks every swarm's rows: the core columns plus swarm, leader, size, charge."""
    _, recs = collect(busy())
    rec = next(r for r in recs if len(r.ethogram))
    cols = rec.ethogram.column_names
    assert cols[: len(CORE_COLUMNS)] == list(CORE_COLUMNS)
    assert set(cols[len(CORE_COLUMNS) :]) == {"swarm", "leader", "size", "charge"}
    e = rec.ethogram
    assert (e["episode"] == rec.index).all()
    for r in recs:  # every step stays in the episode it was taken in
        if len(r.ethogram):
            assert ((r.ethogram["t"] >= r.start - 1e-9) & (r.ethogram["t"] < r.end)).all()
    assert (e["agent"] == e["swarm"]).all() and (e["size"] >= 2).all()
    assert ((e["charge"] >= 0) & (e["charge"] <= 1)).all()
    # one chosen row per decision step
    steps = {(ag, t) for ag, t in zip(e["agent"].tolist(), e["t"].tolist())}
    assert int(e["d"].sum()) == len(steps)


def test_mean_reward_is_per_decision():
    """mean_reward is the episode's reward sum over its decision steps."""
    _, recs = collect(busy())
    for r in recs:
        if r.decisions:
            assert r.mean_reward == pytest.approx(r.ethogram["r"].sum() / r.decisions)
            assert r.decisions == int(r.ethogram["d"].sum())


def test_rng_streams_one_per_component():
    """Every component has its own spawn key under the scenario seed."""
    sim = Simulation(busy())
    assert list(sim.rng_streams) == list(COMPONENTS)
    assert sorted(tuple(v) for v in sim.rng_streams.values()) == [
        (i,) for i in range(len(COMPONENTS))
    ]


def test_trajectory_table():
    """Bots and adversaries, sampled every trajectory_interval, in long format."""
    sim, _ = collect(busy(duration=5.0))
    tab = sim.trajectory()
    assert tab.column_names == ["t", "kind", "id", "x", "y", "z", "support", "swarm", "leader",
                                "charge", "state", "action", "dormant"]
    df = tab.to_pandas()
    assert sorted(df["t"].unique()) == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert set(df["kind"]) == {"bot", "fox"}
    assert set(df["support"]) <= {"ground", "tower", "wire"}
    assert df[(df["kind"] == "bot") & (df["t"] == 0.0)]["id"].tolist() == list(range(40))


def test_stats():
    """Stats count swarms, losses by cause, inspections, decisions and danger time."""
    # 2 s episodes tile the 30 s: every decision taken is in a delivered ethogram
    sim, recs = collect(busy(duration=30.0, episode={"min": 2.0, "max": 2.0, "step": 0.2}))
    st = sim.stats
    assert st["swarms_formed"] > 0 and st["decisions"] > 0
    assert st["episodes"] == len(recs)
    assert (
        isinstance(st["bots_lost"], dict) and st["bots_alive"] + sum(st["bots_lost"].values()) == 40
    )
    from ecosim.world.tables import DANGER_STATES

    steps = frame(recs).groupby(["agent", "t"])["s"].first()  # one row per decision step
    in_danger = int(steps.isin(DANGER_STATES).sum())  # Table 4's danger states
    assert st["decisions"] == len(steps) and in_danger > 0  # storms and foxes: not 0 == 0
    assert st["time_in_danger"] == pytest.approx(in_danger * sim.scenario.decision_step)


def test_unknown_method_is_refused_before_running():
    """An unknown controller method fails when the Simulation is built."""
    with pytest.raises(UnknownMethodError, match="nope"):
        Simulation(busy(method="nope"))


@pytest.mark.parametrize("method", ["random", "irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe"])
def test_every_thesis_method_runs(method):
    """Any method learning.make knows drives the swarms."""
    import learning

    if method not in learning.method_names():
        pytest.skip(f"{method} not registered yet")
    _, recs = collect(busy(method=method, duration=8.0))
    assert sum(len(r.ethogram) for r in recs) > 0


def test_exception_in_a_process_propagates():
    """An error inside a simulation process comes out of run()."""
    sim = Simulation(busy())

    def boom(t):
        if t > 1.0:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        sim.run(on_progress=boom)


def test_keyboard_interrupt_propagates_and_episodes_stay_valid():
    """Ctrl-C inside a callback propagates; the episodes delivered before are complete."""
    sim = Simulation(busy(duration=60.0))
    recs = []

    def on_episode(r):
        recs.append(r)
        if len(recs) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.run(on_episode=on_episode)
    assert len(recs) == 3 and all(len(r.ethogram["t"]) == len(r.ethogram["a"]) for r in recs)


def test_start_up_objects_are_frozen_during_the_loop_and_thawed_after():
    """The loop runs with the objects built before it frozen out of the collector's
    passes, thawed at the end (even when it fails), and a heap the caller froze stays
    theirs: run() then leaves the freeze alone."""
    seen = []
    sim = Simulation(busy(duration=4.0))
    sim.run(on_progress=lambda t: seen.append(gc.get_freeze_count()))
    assert seen and min(seen) > 0
    assert gc.get_freeze_count() == 0

    def boom(t):
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        Simulation(busy(duration=4.0)).run(on_progress=boom)
    assert gc.get_freeze_count() == 0

    gc.freeze()
    try:
        ours, seen = gc.get_freeze_count(), []
        Simulation(busy(duration=4.0)).run(on_progress=lambda t: seen.append(gc.get_freeze_count()))
        assert max(seen) <= ours and gc.get_freeze_count() > 0  # nothing added, theirs kept
    finally:
        gc.unfreeze()


def test_run_continues():
    """run() can be called again to go further."""
    sim = Simulation(busy(duration=10.0))
    sim.run(until=4.0)
    sim.run(until=8.0)
    assert sim.now == 8.0


def test_shipped_storm_scenario_runs():
    """scenarios/storm.yaml builds and runs a few simulated seconds."""
    from ecosim.scenario import load

    sc = load(ROOT / "scenarios" / "storm.yaml")
    sim, recs = collect(sc, until=10.0)
    n = len(recs)
    sim.run(until=10.0 + sc.episode.max, on_episode=recs.append)  # the next episode ends
    # run(until=10) delivered exactly the episodes that end by 10 s, tiling time from 0
    assert [r.index for r in recs] == list(range(len(recs))) and recs[0].start == 0.0
    assert all(a.end == b.start for a, b in itertools.pairwise(recs))
    assert recs[n - 1].end <= 10.0 < recs[n].end


def test_episode_ending_at_until_is_delivered():
    """With 2 s episodes, a 10 s run delivers five episodes, the last ending at 10 s."""
    sim = Simulation(busy(duration=10.0, episode={"min": 2.0, "max": 2.0, "step": 0.2}))
    recs = []
    sim.run(on_episode=recs.append)
    assert [r.end for r in recs] == pytest.approx([2.0, 4.0, 6.0, 8.0, 10.0])
    assert sim.now == 10.0
    sim.run(until=11.0, on_episode=recs.append)
    assert len(recs) == 5


def test_take_trajectory_hands_over_samples_once():
    """take_trajectory returns the samples so far and forgets them; pieces add up."""
    sim = Simulation(busy(duration=6.0))
    sim.run(until=3.0)
    first = sim.take_trajectory()
    sim.run(until=6.0)
    second = sim.take_trajectory()
    assert sorted(set(first["t"].to_pylist())) == [0.0, 1.0, 2.0]
    assert sorted(set(second["t"].to_pylist())) == [3.0, 4.0, 5.0]
    assert sim.trajectory().num_rows == 0


def test_ethogram_steps_follow_tables_5_to_7():
    """In a lively run every step offers exactly A(s) of Table 7 and earns a Table 6 value."""
    from ecosim.world import tables as T

    _, recs = collect(busy(method="random", duration=30.0))
    df = frame(recs)
    assert len(df) > 500
    for (_, _, s), g in df.groupby(["agent", "t", "s"]):
        assert sorted(g["a"]) == sorted(T.ACTION_SETS[s]) and g["d"].sum() == 1
    chosen = df[df["d"] == 1]
    assert set(chosen["r"].round(6)) <= {0.0, 0.1, 0.5, 1.0}
    assert set(df.loc[df["d"] == 0, "r"]) == {0.0}
    search = chosen[chosen["a"].isin(T.SEARCHES)]
    assert set(search["r"].round(6)) <= {0.1, 0.5} and len(search)
    assert set(chosen.loc[chosen["r"] == 1.0, "a"]) <= {T.INSPECT, T.MOUNT, *T.AVOIDS}
    assert set(df["s"]) <= set(range(17)) and set(df["pc"]) <= set(range(7))


def test_tower_is_due_at_the_instant_its_watcher_wakes():
    """A tower inspected at 23 * 0.2 s is due at last + interval although
    (t0 + 60) - t0 < 60 in floats."""
    sim = Simulation(Scenario(adversaries=[], storms={"rate": 0}, emf={"fault_rate": 0}))
    t0 = 23 * 0.2
    assert (t0 + 60.0) - t0 < 60.0  # the rounding that made the watcher spin forever
    sim.towers.inspect(np.array([0]), t0)
    assert sim.towers.needs(t0 + 60.0)[0]
    sim.run(until=t0 + 61.0)  # the watcher passes that instant (it used to loop there)
    assert sim.now == pytest.approx(t0 + 61.0)
