"""Each method's update lines checked against steps computed by hand from the thesis."""

from __future__ import annotations

import math

import pandas as pd
import pytest

import learning
from learning import roughsets as rs

B = ["s", "pc", "a", "p", "r"]
A = ("x", "y")


def play(ctl, steps, actions=A):
    """Feed scripted (s, a, r, s') steps through act + observe (act's own choice is ignored)."""
    for s, a, r, s2 in steps:
        ctl.act(s, actions)
        ctl.observe(s, a, r, s2)


def coverage_by_action(eth) -> dict:
    """ν̄_ac of an ethogram through the DataFrame API (independent of the methods' fast path)."""
    df = rs.discretize(eth.to_pandas(), ["p", "r"])
    return rs.average_coverage(df, B, by_action=True).to_dict()


class TestIRC:
    """Alg. 2: Eq. 22 then Eq. 23."""

    def test_three_steps(self):
        """β = 0.5, α = 0.25: p and r̄ follow Eq. 22-23 step by step."""
        ctl = learning.make("irc", beta=0.5, alpha=0.25, seed=0)
        play(ctl, [("s0", "x", 1.0, "s1"), ("s1", "y", 0.0, "s0"), ("s0", "x", 2.0, "s1")])
        assert ctl.p[("s0", "x")] == pytest.approx(0.5 + 0.5 * (2.0 - 0.1875))
        assert ctl.p[("s1", "y")] == pytest.approx(-0.125)
        assert ctl.r_bar == pytest.approx(0.1875 + 0.25 * (2.0 - 0.1875))
        eth = ctl.end_episode()
        assert eth["r_ref"][::2].tolist() == pytest.approx([0.0, 0.25, 0.1875])

    def test_reference_is_shared_by_all_states(self):
        """r̄ is one average over rewards in all states (§11)."""
        ctl = learning.make("irc", alpha=1.0, seed=0)
        play(ctl, [("s0", "x", 3.0, "s1")])
        assert ctl.r_bar == 3.0
        play(ctl, [("s9", "y", 3.0, "s1")])
        assert ctl.p[("s9", "y")] == 0.0


class TestRCRC:
    """Alg. 3: r̄ from Eq. 26 on the discretised ethogram, recomputed each episode."""

    EPISODE = (("s0", "x", 1.0, "s1"), ("s1", "y", 0.0, "s0"), ("s0", "y", 2.0, "s1"),
               ("s1", "x", 0.5, "s0"))

    def test_first_episode_compares_with_zero(self):
        """Alg. 3 starts with r̄ = 0, so p = β r in the first episode."""
        ctl = learning.make("rcrc", beta=0.5, seed=0)
        play(ctl, self.EPISODE)
        assert ctl.p[("s0", "y")] == 1.0

    def test_reference_is_action_coverage_of_last_episode(self):
        """After an episode, p(s, a) += β (r - ν̄_a) with ν̄_a from that episode's ethogram."""
        ctl = learning.make("rcrc", beta=0.5, seed=0)
        play(ctl, self.EPISODE)
        nu = coverage_by_action(ctl.end_episode())
        assert ctl.r_bar_a == pytest.approx(nu)
        before = ctl.p[("s0", "x")]
        play(ctl, [("s0", "x", 1.0, "s1")])
        assert ctl.p[("s0", "x")] == pytest.approx(before + 0.5 * (1.0 - nu["x"]))

    def test_overall_option(self):
        """reference='overall' compares with Eq. 26 over all blocks."""
        ctl = learning.make("rcrc", beta=0.5, reference="overall", seed=0)
        play(ctl, self.EPISODE)
        df = rs.discretize(ctl.end_episode().to_pandas(), ["p", "r"])
        assert ctl.r_bar == pytest.approx(rs.average_coverage(df, B))
        before = ctl.p[("s1", "y")]
        play(ctl, [("s1", "y", 1.0, "s0")])
        assert ctl.p[("s1", "y")] == pytest.approx(before + 0.5 * (1.0 - ctl.r_bar))

    def test_changing_d_changes_r_bar(self):
        """The same episode with D decided by reward (d = 1 when r ≥ r_ref) gives another r̄."""
        episode = [("s0", "x", 1.0, "s0"), ("s0", "x", -1.0, "s0"), ("s0", "y", 2.0, "s1"),
                   ("s1", "x", -0.5, "s0")]
        by_choice = learning.make("rcrc", seed=0)
        by_reward = learning.make("rcrc", seed=0, decide_by_reward=True)
        play(by_choice, episode)
        play(by_reward, episode)
        e1, e2 = by_choice.end_episode(), by_reward.end_episode()
        assert e1["d"].tolist() != e2["d"].tolist()
        assert by_choice.r_bar_a != pytest.approx(by_reward.r_bar_a)
        assert by_choice.r_bar_a == pytest.approx(coverage_by_action(e1))
        assert by_reward.r_bar_a == pytest.approx(coverage_by_action(e2))

    def test_attributes_parameter_is_used(self):
        """B = {s, a} instead of Table 1's B changes the blocks and so r̄."""
        a = learning.make("rcrc", seed=0)
        b = learning.make("rcrc", seed=0, attributes=("s", "a"))
        play(a, self.EPISODE)
        play(b, self.EPISODE)
        a.end_episode()
        eth = b.end_episode()
        expected = rs.average_coverage(eth.to_pandas(), ["s", "a"], by_action=True).to_dict()
        assert b.r_bar_a == pytest.approx(expected)
        assert a.r_bar_a != pytest.approx(b.r_bar_a)


class TestAC:
    """Alg. 4: Count(s), V(s) incremental mean, Eq. 27, Eq. 28."""

    def test_three_steps(self):
        """β = 0.5, γ = 0.5, worked by hand."""
        ctl = learning.make("ac", beta=0.5, gamma=0.5, seed=0)
        play(ctl, [("s0", "x", 1.0, "s1")])
        assert (ctl.V["s0"], ctl.p[("s0", "x")]) == (1.0, 0.0)  # delta = 1 + 0.5*0 - 1
        play(ctl, [("s1", "y", 2.0, "s0")])
        assert ctl.p[("s1", "y")] == pytest.approx(0.5 * (2.0 + 0.5 * 1.0 - 2.0))
        play(ctl, [("s0", "x", 3.0, "s1")])
        assert ctl.count["s0"] == 2 and ctl.V["s0"] == 2.0
        assert ctl.p[("s0", "x")] == pytest.approx(0.5 * (3.0 + 0.5 * 2.0 - 2.0))


class TestACRC:
    """Alg. 5: Eq. 29 with the coverage reference reward."""

    def test_delta_minus_reference(self):
        """In the second episode p += β (δ - ν̄_a)."""
        ctl = learning.make("acrc", beta=0.5, gamma=0.5, seed=0)
        play(ctl, [("s0", "x", 1.0, "s1"), ("s1", "y", 2.0, "s0")])
        nu = coverage_by_action(ctl.end_episode())
        p0, v0, v1 = ctl.p[("s0", "x")], ctl.V["s0"], ctl.V["s1"]
        play(ctl, [("s0", "x", 3.0, "s1")])
        v0_new = v0 + (3.0 - v0) / 2
        delta = 3.0 + 0.5 * v1 - v0_new
        assert ctl.p[("s0", "x")] == pytest.approx(p0 + 0.5 * (delta - nu["x"]))


def _mc(name, **kw):
    ctl = learning.make(name, epsilon=0.5, seed=0, **kw)
    ctl.pi.update({"s0": "x", "s1": "x", "s2": "x"})
    return ctl


class TestMC:
    """Alg. 6: τ the latest deviation, Eq. 12 returns, Alg. 6 weights (k = t + 1), Eq. 18."""

    def test_first_episode(self):
        """Q = R_t of each first visit from τ on (W starts at 0, so Q = N/D = R)."""
        ctl = _mc("mc", gamma=0.5)
        play(ctl, [("s0", "y", 1.0, "s1"), ("s1", "x", 2.0, "s2"), ("s2", "x", 3.0, "end")])
        ctl.end_episode()
        assert ctl.Q[("s2", "x")] == 3.0
        assert ctl.Q[("s1", "x")] == 3.5  # 2 + 0.5 * 3
        assert ctl.Q[("s0", "y")] == 2.75  # 1 + 0.5 * 3.5
        assert ctl.pi["s0"] == "y"  # pi(s) <- argmax_a Q(s, a)

    def test_weighted_average_over_episodes(self):
        """Two episodes: Q is Σ w R / Σ w with w = Π_{k>t} 1/π' (Eq. 16, 36)."""
        ctl = _mc("mc", gamma=1.0)
        play(ctl, [("s0", "y", 1.0, "s1"), ("s1", "x", 0.0, "s2"), ("s2", "x", 1.0, "end")])
        ctl.end_episode()
        # pi(s0) is now y; pi(s1), pi(s2) stay x.  Episode 2 deviates at s1 (y).
        play(ctl, [("s0", "y", 0.0, "s1"), ("s1", "y", 4.0, "s2"), ("s2", "x", 0.0, "end")])
        ctl.end_episode()
        # tau = 1: (s0, y) is not updated in episode 2.
        assert ctl.Q[("s0", "y")] == 2.0
        # (s2, x): R = 1 then 0, both weights 1 (empty product).
        assert ctl.Q[("s2", "x")] == pytest.approx(0.5)
        # (s1, y): first seen at t = 1 of episode 2: R = 4, w = 1/0.75.
        assert ctl.Q[("s1", "y")] == pytest.approx(4.0)
        assert math.exp(ctl.log_W[("s1", "y")]) == pytest.approx(1 / 0.75)

    def test_only_pairs_at_or_after_latest_deviation(self):
        """Pairs before τ are left alone."""
        ctl = _mc("mc")
        play(ctl, [("s0", "y", 5.0, "s1"), ("s1", "y", 1.0, "s2"), ("s2", "x", 1.0, "end")])
        ctl.end_episode()
        assert ("s0", "y") not in ctl.Q and ("s0", "y") not in ctl.log_W
        assert ctl.Q[("s1", "y")] == 2.0
        w = math.exp(ctl.log_W[("s1", "y")])
        # Alg. 6: product over k = t+1 .. T-1 (Eq. 36 would start at k = t)
        assert w == pytest.approx(1 / 0.75)


class TestTOE:
    """Alg. 7: τ the first deviation, R(s, a) immediate-reward means, Eq. 39 weights."""

    EPISODE = (("s0", "x", 1.0, "s1"), ("s1", "y", 2.0, "s2"), ("s2", "x", 3.0, "s1"),
               ("s1", "y", 4.0, "end"))
    PI = (0.75, 0.25, 0.75, 0.25)  # pi'(s_t, a_t) under Eq. 35 with epsilon = 0.5

    def test_one_episode_by_hand(self):
        """Every update of Alg. 7 for t = τ..T-1 with ν̄ of this episode's ethogram."""
        ctl = _mc("toe")
        play(ctl, self.EPISODE)
        eth = ctl.end_episode()
        nu = coverage_by_action(eth)
        prod = lambda t: math.prod(1 / p for p in self.PI[t:])
        w1 = (1 + nu["y"]) * prod(1)
        q1 = w1 / (1 + w1) * 2.0
        w3 = (1 + nu["y"]) * prod(3)
        q_s1y = q1 + w3 / (1 + w1 + w3) * (3.0 - q1)  # R(s1, y) = mean(2, 4) = 3
        w2 = (1 + nu["x"]) * prod(2)
        assert ctl.Q[("s1", "y")] == pytest.approx(q_s1y)
        assert ctl.Q[("s2", "x")] == pytest.approx(w2 / (1 + w2) * 3.0)
        assert ("s0", "x") not in ctl.Q  # before the first deviation
        assert math.exp(ctl.log_W[("s1", "y")]) == pytest.approx(1 + w1 + w3)

    def test_r_ref_holds_nu_bar_of_each_row(self):
        """The ethogram's r_ref is the ν̄_ac each row's action had in this episode."""
        ctl = _mc("toe")
        play(ctl, self.EPISODE)
        eth = ctl.end_episode()
        nu = coverage_by_action(eth)
        assert eth["r_ref"].tolist() == pytest.approx([nu[a] for a in eth["a"]])


class TestEOE:
    """§13.4: as Alg. 7 but with ν̄ from the previous episode."""

    def test_first_episode_uses_zero_coverage(self):
        """Without a previous episode ν̄ = 0 and w = Π 1/π'."""
        ctl = _mc("eoe")
        play(ctl, TestTOE.EPISODE)
        ctl.end_episode()
        w2 = 1 / (0.75 * 0.25)
        assert ctl.Q[("s2", "x")] == pytest.approx(w2 / (1 + w2) * 3.0)

    def test_second_episode_uses_previous_coverage(self):
        """Episode 2's weight carries (1 + ν̄) of episode 1's ethogram."""
        ctl = _mc("eoe")
        play(ctl, TestTOE.EPISODE)
        nu1 = coverage_by_action(ctl.end_episode())
        assert ctl.nu_bar == pytest.approx(nu1)
        q, W = ctl.Q[("s2", "x")], math.exp(ctl.log_W[("s2", "x")])
        assert ctl.pi["s2"] == "x"
        play(ctl, [("s2", "x", 5.0, "end")])  # greedy, so tau = 0
        eth2 = ctl.end_episode()
        w = (1 + nu1["x"]) / 0.75
        assert ctl.Q[("s2", "x")] == pytest.approx(q + w / (W + w) * (5.0 - q))
        assert eth2["r_ref"].tolist() == pytest.approx([nu1["x"], nu1["y"]])
        assert ctl.nu_bar == pytest.approx({**nu1, **coverage_by_action(eth2)})


def test_string_labels_round_trip_through_coverage():
    """Tuple states and string actions: r̄ keys are the original action labels."""
    ctl = learning.make("rcrc", seed=0)
    play(ctl, [((0, 1), "E", 1.0, (0, 2)), ((0, 2), "W", 0.0, (0, 1))], actions=("E", "W"))
    ctl.end_episode()
    assert set(ctl.r_bar_a) == {"E", "W"}
    assert isinstance(pd.Series(ctl.r_bar_a).sum(), float)


@pytest.mark.parametrize("name", ["toe", "eoe"])
def test_tuple_action_labels_keep_their_coverage(name):
    """Actions that the ethogram stores as strings still find their ν̄ (r_ref per row)."""
    ctl = learning.make(name, epsilon=0.5, seed=0)
    acts = (("go", 1), ("go", 2))
    for _ in range(2):
        previous = dict(getattr(ctl, "nu_bar", {}))
        for s in range(6):
            a = ctl.act(s, acts)
            ctl.observe(s, a, float(a[1] == 1), s + 1)
        eth = ctl.end_episode()
    nu = previous if name == "eoe" else coverage_by_action(eth)
    by_text = {str(k): v for k, v in nu.items()}
    expected = [by_text[a] for a in eth["a"]]
    assert eth["r_ref"].tolist() == pytest.approx(expected)
    assert any(v > 0 for v in expected)


@pytest.mark.parametrize("name", ["acrc", "toe", "eoe"])
def test_changing_d_changes_the_coverage_used(name):
    """Deciding D by reward instead of by choice changes the ν̄ each rough method uses."""
    episode = [("s0", "x", 1.0, "s0"), ("s0", "x", -1.0, "s0"), ("s0", "y", 2.0, "s1"),
               ("s1", "x", -0.5, "s0")]
    used = []
    for by_reward in (False, True):
        ctl = learning.make(name, seed=0, decide_by_reward=by_reward)
        play(ctl, episode)
        eth = ctl.end_episode()
        nu = coverage_by_action(eth)  # from this ethogram's own d column
        if name == "acrc":
            got = ctl.r_bar_a
        elif name == "toe":
            got = dict(zip(eth["a"].tolist(), eth["r_ref"].tolist()))
        else:
            got = ctl.nu_bar
        assert got == pytest.approx(nu)
        used.append(got)
    assert used[0] != pytest.approx(used[1])
