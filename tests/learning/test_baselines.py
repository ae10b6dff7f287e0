"""The baselines through the protocol: optima reached, pure evaluation, parameters, knowledge."""

from __future__ import annotations

import ast

import numpy as np
import pytest

import learning
from learning.baselines import BASELINES
from learning.errors import ParameterError
from learning.problems import (
    Bandit,
    DynaMaze,
    GridWorld,
    greedy_policy,
    run_episode,
)


def _train(ctl, problem, episodes: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        run_episode(ctl, problem, rng)
    return problem.policy_return(greedy_policy(ctl, problem))


def test_baselines_are_registered() -> None:
    """Every baseline name resolves through learning.make."""
    assert set(BASELINES) <= set(learning.method_names())


@pytest.mark.parametrize("exploration", ["epsilon", "softmax"])
def test_q_learning_reaches_the_maze_optimum(exploration: str) -> None:
    """Q-learning (optimistic q0 = 1) is greedy-optimal on the distant-goal maze in 300 episodes."""
    m = DynaMaze()
    ctl = learning.make("q_learning", seed=1, gamma=m.gamma, exploration=exploration,
                        alpha=0.5, q0=1.0)
    assert _train(ctl, m, 300) == pytest.approx(m.optimal_return())


def test_sarsa_reaches_the_corridor_optimum() -> None:
    """SARSA's greedy policy is optimal on a 2 x 6 corridor within 300 episodes."""
    g = GridWorld(2, 6, start=(1, 0), goal=(0, 5), gamma=0.9, horizon=60)
    ctl = learning.make("sarsa", seed=2, gamma=g.gamma, alpha=0.5, q0=1.0)
    assert _train(ctl, g, 300) == pytest.approx(g.optimal_return())


def test_sarsa_finds_a_near_shortest_maze_path() -> None:
    """On the maze SARSA's greedy path is at most two moves longer than the shortest."""
    m = DynaMaze()
    ctl = learning.make("sarsa", seed=2, gamma=m.gamma, alpha=0.5, q0=1.0)
    assert _train(ctl, m, 300) >= m.gamma ** 2 * m.optimal_return() - 1e-12


def test_actor_critic_reaches_the_corridor_optimum() -> None:
    """The one-step actor-critic finds the way along a 2 x 6 corridor."""
    g = GridWorld(2, 6, start=(1, 0), goal=(0, 5), gamma=0.9, horizon=60)
    ctl = learning.make("ac_td", seed=3, gamma=g.gamma)
    assert _train(ctl, g, 300) == pytest.approx(g.optimal_return())


def test_mc_wis_reaches_a_slippery_cliff_optimum() -> None:
    """Off-policy MC with weighted IS gets within 1% of a small slippery cliff grid's optimum."""
    c = GridWorld(3, 4, start=(2, 0), goal=(2, 3), cliffs=[(2, 1), (2, 2)], slip=0.1,
                  gamma=0.9, horizon=50)
    ctl = learning.make("mc_wis", seed=0, gamma=c.gamma, epsilon=0.1)
    assert _train(ctl, c, 2000) >= 0.99 * c.optimal_return()


def test_gradient_bandit_finds_the_best_arm() -> None:
    """The gradient bandit's greedy arm is the best one after 1000 pulls."""
    b = Bandit(10, seed=0)
    ctl = learning.make("gradient_bandit", seed=5, alpha=0.1)
    assert _train(ctl, b, 1000) == pytest.approx(b.optimal_return())


# explore=False purity (also between act and observe) and save/load/copy round trips are
# checked for every baseline by learning.check_controller (tests/learning/test_method_protocol.py).


@pytest.mark.parametrize(
    ("name", "params", "message"),
    [
        ("q_learning", {"alpha": 0.0}, r"'alpha' must be in \(0, 1\] \(got 0.0\)"),
        ("sarsa", {"gamma": 1.5}, r"'gamma' must be in \[0, 1\] \(got 1.5\)"),
        ("q_learning", {"exploration": "boltzmann"}, r"'epsilon' or 'softmax' \(got 'boltzmann'\)"),
        ("sarsa", {"tau": 0}, r"'tau' must be in \(0, inf\)"),
        ("mc_wis", {"epsilon": 0.0}, r"'epsilon' must be in \(0, 1\] \(got 0.0\)"),
        ("ac_td", {"alpha_v": "fast"}, r"'alpha_v' must be a number in \(0, 1\] \(got 'fast'\)"),
        ("gradient_bandit", {"baseline": "yes"}, r"'baseline' must be true or false \(got 'yes'\)"),
        ("mc_wis", {"beta": 0.1},
         r"mc_wis: unknown parameter\(s\) 'beta'; known: epsilon, gamma, q0"),
    ],
)
def test_parameters_are_validated(name: str, params: dict, message: str) -> None:
    """Out-of-range, wrongly typed or unknown parameters are refused, naming the field."""
    with pytest.raises(ParameterError, match=message):
        learning.make(name, **params)


@pytest.mark.parametrize("name", BASELINES)
def test_actions_may_differ_per_state(name: str) -> None:
    """A state whose A(s) gains an action later gets a row entry for it."""
    ctl = learning.make(name, seed=8)
    ctl.observe("S", ctl.act("S", ("x",)), 1.0, "T")
    ctl.end_episode()
    a = ctl.act("S", ("x", "y"))
    ctl.observe("S", a, 1.0, "T")
    table = ctl.end_episode().to_pandas()
    assert set(table.a) == {"x", "y"} and table.d.sum() == 1


@pytest.mark.parametrize("name", BASELINES)
def test_one_row_per_available_action(name: str) -> None:
    """Each decision step expands into |A(s)| ethogram rows with finite p."""
    m = DynaMaze()
    ep = run_episode(learning.make(name, seed=9), m, np.random.default_rng(1), max_steps=20)
    df = ep.ethogram.to_pandas()
    assert len(df) == sum(len(m.actions(ast.literal_eval(s))) for s in df[df.d == 1].s)
    assert np.isfinite(df.p).all() and not df.r_ref.isna().any()
