"""The seven methods behind the Controller protocol: evaluation mode, knowledge, long episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import learning

SEVEN = ["irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe"]
STATES = list(range(6))
ACTIONS = (0, 1, 2, 3)


def train(ctl, episodes: int = 5, steps: int = 30, seed: int = 0):
    """A few episodes of a random problem (reward depends on s and a)."""
    rng = np.random.default_rng(seed)
    s = 0
    for _ in range(episodes):
        for _ in range(steps):
            a = ctl.act(s, ACTIONS)
            s2 = int(rng.integers(len(STATES)))
            ctl.observe(s, a, float((s + a) % 3) + rng.normal(0, 0.1), s2)
            s = s2
        ctl.end_episode()
    return ctl


def finite_values(obj) -> list[float]:
    """Every float in a controller's knowledge (nested dicts of numbers)."""
    out = []
    for v in obj.values() if isinstance(obj, dict) else [obj]:
        if isinstance(v, dict):
            out += finite_values(v)
        elif isinstance(v, float):
            out.append(v)
    return out


@pytest.mark.parametrize("name", learning.method_names())
def test_keeps_the_protocol(name):
    """The shipped checker passes for every method: act in A(s), observe, the ethogram's
    core columns, explore=False greedy and pure, copy/save/load round trips."""
    learning.check_controller(learning.make(name, seed=1))


@pytest.mark.parametrize("name", SEVEN)
class TestEvaluationMode:
    """What the checker cannot know: which action is greedy for each method."""

    def test_greedy_action(self, name):
        """The action is argmax p(s, ·) (IRC/RCRC/AC/ACRC) or π(s) (MC/TOE/EOE)."""
        ctl = train(learning.make(name, seed=2))
        for s in STATES:
            got = ctl.act(s, ACTIONS, explore=False)
            if name in ("mc", "toe", "eoe"):
                assert got == ctl.pi[s]
            else:
                prefs = [ctl.p.get((s, a), 0.0) for a in ACTIONS]
                assert got == ACTIONS[int(np.argmax(prefs))]

    def test_unseen_state(self, name):
        """A state never seen gets a deterministic answer without being learned."""
        ctl = learning.make(name, seed=3)
        assert ctl.act("new", ACTIONS, explore=False) == ctl.act("new", ACTIONS, explore=False)
        assert ctl.knowledge() == learning.make(name, seed=3).knowledge()


@pytest.mark.parametrize("name", SEVEN)
def test_knowledge_is_not_empty(name):
    """After training the knowledge holds learned values (and the copy changes on its own)."""
    ctl = train(learning.make(name, seed=6))
    assert any(v != 0 for v in finite_values(ctl.knowledge()))
    twin = train(ctl.copy(), episodes=2, seed=8)
    assert twin.knowledge() != ctl.knowledge()


@pytest.mark.parametrize("name", SEVEN)
def test_ten_thousand_step_episode_stays_finite(name):
    """A 10,000-step episode produces no inf or NaN in knowledge, weights or ethogram.

    For the Monte Carlo methods the episode deviates from π once, at its start, and then
    follows π: the product of 1/π' over the tail is then about e^4700, far beyond float64.
    """
    mc = name in ("mc", "toe", "eoe")
    ctl = learning.make(name, seed=7, **({"epsilon": 0.5} if mc else {}))
    rng = np.random.default_rng(0)
    s = 0
    for t in range(10_000):
        a = ctl.act(s, ACTIONS)
        if mc:
            greedy = ctl.act(s, ACTIONS, explore=False)
            a = greedy if t else ACTIONS[(ACTIONS.index(greedy) + 1) % len(ACTIONS)]
        s2 = int(rng.integers(len(STATES)))
        ctl.observe(s, a, float(rng.normal(1.0, 1.0)), s2)
        s = s2
    eth = ctl.end_episode()
    assert len(eth) == 40_000
    values = finite_values(ctl.knowledge())
    assert values and all(math.isfinite(v) for v in values)
    if mc:
        assert max(ctl.log_W.values()) > 710  # W itself would overflow a float64
        assert np.isfinite(eth["q"]).all()
    for col in ("p", "r"):
        assert np.isfinite(eth[col]).all()
    assert not np.isinf(eth["r_ref"]).any()


@pytest.mark.parametrize("name", SEVEN)
def test_ethogram_columns(name):
    """p, q and r_ref are filled as each method defines them (docs/learning.md)."""
    ctl = learning.make(name, seed=8)
    a = ctl.act("s", ACTIONS)
    ctl.observe("s", a, 1.0, "s", pc=3, t=0.2, extra={"size": 4})
    eth = ctl.end_episode()
    assert eth["d"].tolist() == [int(b == a) for b in ACTIONS]
    assert eth["pc"].tolist() == [3] * 4 and eth["size"].tolist() == [4] * 4
    has_q = name in ("mc", "toe", "eoe")
    assert np.isnan(eth["q"]).all() != has_q
    if has_q:
        assert eth["p"].tolist() == eth["q"].tolist()  # both Q(s, a) at decision time
    else:  # the preferences the choice was drawn from (Table 1), all 0 before learning
        assert eth["p"].tolist() == [0.0] * 4
        assert ctl.p[("s", a)] != 0.0
    assert np.isnan(eth["r_ref"]).all() == (name in ("ac", "mc"))


@pytest.mark.parametrize("name", SEVEN)
def test_same_seed_same_run(name):
    """Fully determined by the seed."""
    a = train(learning.make(name, seed=11))
    b = train(learning.make(name, seed=11))
    assert a.knowledge() == b.knowledge()


@pytest.mark.parametrize("name", ["mc", "toe", "eoe"])
def test_forced_action_with_epsilon_zero_stays_finite(name):
    """With ε = 0 an action the caller forces has π' = 0; weights stay finite anyway."""
    ctl = learning.make(name, epsilon=0.0, seed=12)
    for _ in range(3):
        for s in range(4):
            greedy = ctl.act(s, ACTIONS)
            forced = ACTIONS[(ACTIONS.index(greedy) + 1) % len(ACTIONS)]
            ctl.observe(s, forced, 1.0, s + 1)
        ctl.end_episode()
    values = finite_values(ctl.knowledge())
    assert values and all(math.isfinite(v) for v in values)
