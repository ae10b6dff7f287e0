"""The ecosystem as a PettingZoo ParallelEnv: PettingZoo's own checks, the agent
lifecycle, masks, bad arguments, and equality with ``ecosim run``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from ecosim.env import EnvArgumentError, IllegalActionError, parallel_env
from ecosim.errors import ScenarioError
from ecosim.run import Run
from ecosim.scenario import load, override
from ecosim.world import tables as T
from ecosim.world.agents import Controllers

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ("storm", "calm", "predators", "thesis")


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_api_test(name: str) -> None:
    """PettingZoo's parallel_api_test passes for 1000 cycles."""
    parallel_api_test(parallel_env(ROOT / "scenarios" / f"{name}.yaml"), num_cycles=1000)


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_seed_test(name: str) -> None:
    """PettingZoo's parallel_seed_test passes (it samples without the mask: illegal
    actions are replaced by the first of A(s))."""
    parallel_seed_test(lambda: parallel_env(name, illegal_actions="first", max_time=60.0))


def _random_rollout(env, seed: int, steps: int = 400):
    """Uniform random masked actions; yields (obs, rewards, terms, truncs, infos) per step."""
    rng = np.random.default_rng(seed)
    obs, infos = env.reset()
    for _ in range(steps):
        if not env.agents:
            return
        actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        out = env.step(actions)
        obs, infos = out[0], out[4]
        yield (actions, *out)


def test_observations_follow_tables_4_and_7() -> None:
    """Every live agent's mask is A(s) of Table 7, or only the action in flight when busy."""
    env = parallel_env("storm", seed=1, max_time=120.0)
    busy_seen = 0
    for _, obs, _, _, _, infos in _random_rollout(env, 0):
        for a in env.agents:
            o = obs[a]
            assert env.observation_space(a).contains(o)
            allowed = [k + 1 for k in np.flatnonzero(o["action_mask"])]
            if infos[a]["busy"]:
                busy_seen += 1
                assert len(allowed) == 1 and allowed[0] in (T.MOUNT, T.DISMOUNT)
            else:
                assert allowed == list(T.ACTION_SETS[int(o["state"])])
    assert busy_seen > 0


def test_rewards_are_table_6_and_episodes_are_reported() -> None:
    """Rewards take Table 6 values; §7 episodes (2-4 s) end in infos."""
    env = parallel_env("storm", seed=2, max_time=30.0)
    rewards, ends = set(), []
    for _, _, rew, _, _, infos in _random_rollout(env, 1):
        rewards |= {round(r, 6) for r in rew.values()}
        for info in infos.values():
            ends.extend(e["index"] for e in info["episodes_ended"])
            break
    assert rewards <= {0.0, 0.1, 0.5, 1.0}
    assert sorted(set(ends)) == list(range(len(set(ends)))) and len(set(ends)) >= 7


def test_terminated_agents_never_return_and_truncation_at_max_time() -> None:
    """An agent that terminates is gone for good; at max_time every agent is truncated."""
    env = parallel_env("storm", seed=3, max_time=60.0)
    done, last = set(), None
    for _, _, _, terms, truncs, infos in _random_rollout(env, 2, steps=10_000):
        assert not (set(env.agents) & done)
        done |= {a for a, t in terms.items() if t}
        last = truncs
    assert env.agents == [] and last and all(last.values()) and done
    assert env.world.now == pytest.approx(60.0, abs=0.2)


def test_illegal_action_names_agent_state_and_action_set() -> None:
    """An action outside the mask is refused, naming the agent, the state and A(s)."""
    env = parallel_env("storm")
    obs, _ = env.reset()
    a = env.agents[0]
    s = int(obs[a]["state"])
    bad = next(k for k in range(12) if not obs[a]["action_mask"][k])
    acts = {x: int(np.flatnonzero(obs[x]["action_mask"])[0]) for x in env.agents}
    acts[a] = bad
    with pytest.raises(IllegalActionError, match=rf"{a}: .* state {s}; A\({s}\) = \["):
        env.step(acts)


def test_actions_must_be_integer_indices_for_live_agents() -> None:
    """A float action or an action for an agent that does not exist is refused."""
    env = parallel_env("storm")
    obs, _ = env.reset()
    legal = {x: int(np.flatnonzero(obs[x]["action_mask"])[0]) for x in env.agents}
    with pytest.raises(IllegalActionError, match=r"integer index 0-11 \(got 1.5\)"):
        env.step({**legal, env.agents[0]: 1.5})
    with pytest.raises(IllegalActionError, match="'swarm_999', which is not a live agent"):
        env.step({**legal, "swarm_999": 0})


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"seed": -1}, EnvArgumentError, "seed must be a non-negative integer"),
        ({"seed": 1.5}, EnvArgumentError, r"seed must be .* \(got 1.5\)"),
        ({"max_time": -2}, EnvArgumentError, "max_time must be a positive"),
        ({"render_mode": "human"}, EnvArgumentError, "render_mode 'human' is not available"),
        ({"illegal_actions": "skip"}, EnvArgumentError, "illegal_actions must be one of"),
        ({"speed": 3}, ScenarioError, "override speed: unknown scenario key"),
        ({"bots": {"cuont": 3}}, ScenarioError, "override bots.cuont: unknown key"),
        ({"bots.count": -1}, ScenarioError, r"override bots.count: expected a number >= 0"),
        ({"controller": {"method": "nope"}}, ScenarioError, "controller.method: expected one of"),
    ],
)
def test_bad_arguments_give_one_clear_error(kwargs, error, match) -> None:
    """Each bad argument is refused with one message naming it."""
    with pytest.raises(error, match=match):
        parallel_env("storm", **kwargs)


def test_unknown_scenario_lists_the_shipped_ones() -> None:
    """A scenario that is neither a file nor a shipped name is refused with the names."""
    with pytest.raises(EnvArgumentError, match="shipped scenarios: calm, "):
        parallel_env("stromy")


def test_overrides_reach_the_world() -> None:
    """Section overrides merge into the scenario; the seed argument replaces its seed."""
    env = parallel_env("storm", seed=11, bots={"count": 12}, duration=50.0)
    env.reset()
    assert env.world.scenario.bots.count == 12 and env.world.scenario.seed == 11
    assert env.max_time == 50.0 and env.world.scenario.bots.sensor_range == 30


def _drive(env, scenario) -> list[pd.DataFrame]:
    """Our own controllers (learning.make, through Controllers) on the env's API."""
    records = []
    obs, infos = env.reset()
    ctls = Controllers(scenario.controller, env.world.seed_sequence("swarms"))
    ctls.deliver(env.events, records.append)
    while env.agents:
        actions = {}
        for a in env.agents:
            allowed = tuple(int(k) + 1 for k in np.flatnonzero(obs[a]["action_mask"]))
            if infos[a]["deciding"]:
                ctl = ctls.controllers[int(a.removeprefix("swarm_"))]
                actions[a] = ctl.act(int(obs[a]["state"]), allowed) - 1
            else:
                actions[a] = allowed[0] - 1  # busy: carry on
        obs, rewards, _, _, infos = env.step(actions)
        ctls.deliver(env.events, records.append)
    return [r.ethogram.to_arrow().to_pandas() for r in records]


def test_env_with_our_controllers_equals_ecosim_run(tmp_path: Path) -> None:
    """storm.yaml, 120 s, seed 7: ecosim run and parallel_env driven by the same
    learning.make controllers give identical ethograms, table for table."""
    sc = override(load(ROOT / "scenarios" / "storm.yaml"), seed=7, duration=120.0)
    result = Run(sc, out=tmp_path, writer="inline").execute()
    assert result.status == "complete"
    files = sorted((result.run_dir / "ethograms").glob("episode-*.parquet"))
    run_tables = [pd.read_parquet(f) for f in files]
    env_tables = _drive(parallel_env(sc), sc)
    assert len(run_tables) == len(env_tables) > 30
    for i, (want, got) in enumerate(zip(run_tables, env_tables)):
        # columns a run adds to name itself (run, scenario, method, seed) are not behaviour
        assert set(want.columns) - set(got.columns) <= {"run", "scenario", "method", "seed"}
        pd.testing.assert_frame_equal(got, want[list(got.columns)], check_exact=True,
                                      obj=f"episode {i}")
