"""The small problems: exact optima checked by hand, samplers against their models."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

import learning
from learning.errors import EcosimError
from learning.problems import (
    Bandit,
    CardGame,
    DynaMaze,
    GridWorld,
    SlipperyCliff,
    UnknownProblemError,
    greedy_policy,
    make_problem,
    problem_names,
    run_episode,
)
from learning.problems.cards import dealer_final_distribution


def test_corridor_optimum_by_hand() -> None:
    """A 1 x 3 corridor, goal two moves away, gamma 0.5: optimum 0 + 0.5 * 1."""
    g = GridWorld(1, 3, start=(0, 0), goal=(0, 2), gamma=0.5, horizon=10)
    assert g.optimal_return() == pytest.approx(0.5)


def test_slippery_corridor_optimum_by_hand() -> None:
    """slip 0.2 bumps the border (stay): V1 = 0.8 / 0.9, V0 = 0.4 V1 / 0.9 at gamma 0.5."""
    g = GridWorld(1, 3, start=(0, 0), goal=(0, 2), slip=0.2, gamma=0.5, horizon=200)
    v1 = 0.8 / 0.9
    assert g.optimal_return() == pytest.approx(0.4 * v1 / 0.9, rel=1e-12)


def test_horizon_cuts_the_episode() -> None:
    """With one step allowed, a goal two moves away is out of reach: optimum 0."""
    g = GridWorld(1, 3, start=(0, 0), goal=(0, 2), gamma=0.5, horizon=1)
    assert g.optimal_return() == 0.0


def test_cliff_fall_ends_the_episode_with_its_reward() -> None:
    """Stepping east from the start of the cliff grid falls (no slip): reward -1, done."""
    c = SlipperyCliff(slip=0.0)
    assert c.step((3, 0), "E", np.random.default_rng(0)) == (-1.0, "cliff", True)


def test_maze_optimum_is_the_14_move_path() -> None:
    """The Dyna maze's shortest path is 14 moves (S&B Fig. 8.2): optimum 0.95 ** 13."""
    m = DynaMaze()
    assert m.optimal_return() == pytest.approx(0.95 ** 13, rel=1e-12)


def test_maze_actions_exclude_walls() -> None:
    """A(s) of the maze holds only moves that leave the cell (the start cell has N, S, E)."""
    assert set(DynaMaze().actions((2, 0))) == {"N", "S", "E"}


def test_cliff_optimum_keeps_off_the_edge() -> None:
    """The greedy path along the cliff edge is worth less than the optimum one row up."""
    c = SlipperyCliff()
    edge = {s: ("E" if s[0] == 2 and s[1] < 7 else "S" if s[1] == 7 else "N") for s in c.states()}
    assert c.policy_return(edge) < c.optimal_return()


def test_bandit_optimum_is_the_best_mean() -> None:
    """The bandit's optimum is max_a mu_a and the random policy's value the mean of mu."""
    b = Bandit(5, seed=3)
    assert b.optimal_return() == pytest.approx(b.means.max())
    assert b.random_return() == pytest.approx(b.means.mean())


def test_dealer_distribution_sums_to_one() -> None:
    """The dealer's final-sum distribution is a probability distribution for every up card."""
    for up in range(1, 11):
        assert sum(dealer_final_distribution(up).values()) == pytest.approx(1.0)


def test_cards_at_21_only_stick() -> None:
    """At a player sum of 21 the only action is stick; below, hit and stick."""
    c = CardGame()
    assert c.actions((21, 5)) == ("stick",)
    assert c.actions((12, 5)) == ("hit", "stick")


@pytest.mark.parametrize(("problem", "s", "a", "outcome", "seed", "n"), [
    (CardGame(), (18, 7), "stick", 0, 11, 40_000),  # the reward: the dealer's play
    (SlipperyCliff(slip=0.3), (1, 3), "E", 1, 5, 30_000),  # the next state: slips
], ids=["cards-stick", "cliff-slip"])
def test_sampler_matches_model(problem, s, a, outcome: int, seed: int, n: int) -> None:
    """step draws each outcome (reward or next state) with the model's probability."""
    rng = np.random.default_rng(seed)
    counts = Counter(problem.step(s, a, rng)[outcome] for _ in range(n))
    for prob, *result in problem.transitions(s, a):  # (prob, r, s2, done)
        assert counts[result[outcome]] / n == pytest.approx(
            prob, abs=4 * math.sqrt(prob * (1 - prob) / n))


def test_random_return_matches_simulation() -> None:
    """The exact value of the uniform policy agrees with random play of the card game."""
    c = CardGame()
    ctl = learning.make("random", seed=1)
    rng = np.random.default_rng(2)
    rets = [run_episode(ctl, c, rng).ret for _ in range(20_000)]
    assert np.mean(rets) == pytest.approx(c.random_return(),
                                          abs=4 * np.std(rets) / math.sqrt(20_000))


def test_run_episode_records_every_step() -> None:
    """run_episode drives the protocol: one ethogram step per decision, rows per action."""
    m = DynaMaze()
    ctl = learning.make("random", seed=0)
    ep = run_episode(ctl, m, np.random.default_rng(0), max_steps=7)
    assert ep.steps == 7
    assert len(np.unique(ep.ethogram["t"])) == 7


def test_run_episode_without_exploration_records_nothing() -> None:
    """explore=False only asks for greedy actions: no ethogram, no episode counted."""
    ctl = learning.make("random", seed=0)
    ep = run_episode(ctl, DynaMaze(), np.random.default_rng(0), explore=False, max_steps=5)
    assert ep.ethogram is None
    assert ctl.ethogram.episode == 0 and len(ctl.ethogram) == 0


def test_greedy_policy_covers_every_state() -> None:
    """greedy_policy asks the controller once per state and returns an action of A(s)."""
    c = SlipperyCliff()
    pol = greedy_policy(learning.make("random", seed=0), c)
    assert set(pol) == set(c.states()) and all(pol[s] in c.actions(s) for s in pol)


def test_policy_return_refuses_unavailable_action() -> None:
    """A policy that picks an action outside A(s) is refused with the state named."""
    with pytest.raises(EcosimError, match=r"chose 'W' in \(0, 0\); A\(s\) = "):
        DynaMaze().policy_return(lambda s: "W")


def test_unknown_problem_is_refused() -> None:
    """make_problem names the unknown problem and lists the known ones."""
    with pytest.raises(UnknownProblemError,
                       match="unknown problem 'chess'; known problems: bandit"):
        make_problem("chess")


def test_every_problem_has_an_optimum_above_random() -> None:
    """Each registered problem's exact optimum beats its uniform random policy."""
    for name in problem_names():
        p = make_problem(name)
        assert p.optimal_return() > p.random_return()


def test_myopic_policy_ignores_delayed_reward() -> None:
    """In a corridor only the last move pays: the myopic policy bumps the wall at the start."""
    g = GridWorld(1, 3, start=(0, 0), goal=(0, 2), gamma=0.5, horizon=10)
    assert g.myopic_policy()[(0, 1)] == "E" and g.myopic_policy()[(0, 0)] == "N"
    assert g.myopic_return() == 0.0 < g.optimal_return()


def test_myopic_policy_is_optimal_on_a_bandit() -> None:
    """With one decision per episode the immediate reward is the whole return."""
    b = Bandit(6, seed=2)
    assert b.myopic_return() == pytest.approx(b.optimal_return())
