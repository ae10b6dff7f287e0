"""The world's batched learners give exactly the per-object learners' ethograms.

``Simulation`` runs a built-in method as one population (``learning.batched``); with
``batched=False`` it runs one controller object per swarm, the reference.  Both run the
storm scenario (swarms forming, merging, splitting, dissolving: knowledge travelling with
bots) and every episode's ethogram must be the same, column for column, for every
method with a population.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ecosim.scenario import load
from ecosim.world import Simulation
from ecosim.world.batched_agents import BatchedControllers
from ecosim.world.agents import Controllers

ROOT = Path(__file__).resolve().parents[2]
FAST = ["irc", "toe"]
OTHERS = ["rcrc", "ac", "acrc", "mc", "eoe", "q_learning", "sarsa", "mc_wis", "gradient_bandit",
          "ac_td"]


def _episodes(method: str, batched: bool, seconds: float):
    sc = load(ROOT / "scenarios" / "storm.yaml")
    sc.controller.method = method
    sc.controller.params = {}
    sc.bots.count = 120
    sim = Simulation(sc, batched=batched)
    assert isinstance(sim.controllers, BatchedControllers) is batched
    out = []
    sim.run(until=seconds, on_episode=out.append)
    return out, sim.stats


def _check(method: str, seconds: float) -> None:
    ref, st_ref = _episodes(method, False, seconds)
    got, st_got = _episodes(method, True, seconds)
    assert st_ref == st_got
    assert len(ref) == len(got) >= 3
    # swarms form, merge (joins) and disperse (knowledge carried by the bots that go)
    assert st_ref["swarms_formed"] > 5 and st_ref["members_joined"] > 0
    assert st_ref["swarms_merged"] + st_ref["swarms_dispersed"] > 0
    for a, b in zip(ref, got):
        assert (a.index, a.mean_reward, a.decisions) == (b.index, b.mean_reward, b.decisions)
        ea, eb = a.ethogram, b.ethogram
        assert ea.column_names == eb.column_names
        for c in ea.column_names:
            assert ea[c].dtype == eb[c].dtype, c
            if ea[c].dtype.kind == "f":
                assert np.array_equal(ea[c], eb[c], equal_nan=True), (method, a.index, c)
            else:
                assert (ea[c] == eb[c]).all(), (method, a.index, c)


@pytest.mark.parametrize("method", FAST)
def test_batched_world_matches_per_object(method):
    _check(method, 20.0)


@pytest.mark.slow
@pytest.mark.parametrize("method", OTHERS)
def test_batched_world_matches_per_object_every_method(method):
    _check(method, 20.0)


def test_a_replaced_factory_keeps_the_per_object_path():
    sc = load(ROOT / "scenarios" / "storm.yaml")
    sc.bots.count = 60
    sim = Simulation(sc)
    made = []

    def factory(sid, knowledge):
        c = sim.controllers._make(sid, knowledge)
        made.append(c)
        return c

    sim.controllers.make_controller = factory
    sim.run(until=5.0)
    assert made and set(sim.controllers.controllers.values()) <= set(made)
    assert isinstance(Simulation(sc, batched=False).controllers, Controllers)
