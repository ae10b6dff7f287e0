"""Actions absent from an episode's ethogram: the ``absent`` rule of RCRC, ACRC and EOE."""

from __future__ import annotations

import pytest

import learning
from learning.errors import ParameterError

# Episode 1 offers x and y; episode 2 offers only x, so y has no rows (no blocks) in it.
EPISODE_1 = [("s0", ("x", "y"), "x", 1.0), ("s1", ("x", "y"), "y", 0.0),
             ("s0", ("x", "y"), "y", 0.5), ("s1", ("x", "y"), "x", 0.25)]
EPISODE_2 = [("s0", ("x",), "x", 1.0), ("s1", ("x",), "x", 0.0), ("s0", ("x",), "x", 0.5)]


def play(ctl, steps):
    for s, actions, a, r in steps:
        ctl.act(s, actions)
        ctl.observe(s, a, r, "s0")
    return ctl.end_episode()


@pytest.mark.parametrize("name", ["rcrc", "acrc"])
class TestReference:
    """r̄ of an action without blocks in the last episode."""

    def test_keep_is_the_default(self, name):
        """By default y keeps the r̄ it had after episode 1."""
        ctl = learning.make(name, beta=0.5, seed=0)
        assert ctl.params.absent == "keep"
        play(ctl, EPISODE_1)
        before = ctl.reference("y")
        play(ctl, EPISODE_2)
        assert "y" in ctl.r_bar_a and ctl.reference("y") == before
        assert ctl.reference("y") != ctl.r_bar  # the fallback would differ here

    def test_overall_falls_back_to_the_episode_value(self, name):
        """``absent="overall"``: y takes episode 2's overall Eq. 26 value; x its own."""
        ctl = learning.make(name, beta=0.5, seed=0, absent="overall")
        play(ctl, EPISODE_1)
        keep = learning.make(name, beta=0.5, seed=0)
        play(keep, EPISODE_1)
        assert ctl.r_bar_a == keep.r_bar_a  # no difference while every action has rows
        play(ctl, EPISODE_2)
        play(keep, EPISODE_2)
        assert "y" not in ctl.r_bar_a
        assert ctl.reference("y") == ctl.r_bar
        assert ctl.reference("x") == keep.reference("x")

    def test_never_seen_action(self, name):
        """An action never seen: 0 (keep, Alg. 3's r̄ <- 0) or the overall value."""
        keep = learning.make(name, seed=0)
        over = learning.make(name, seed=0, absent="overall")
        assert keep.reference("z") == over.reference("z") == 0.0
        play(keep, EPISODE_1)
        play(over, EPISODE_1)
        assert keep.reference("z") == 0.0
        assert over.reference("z") == over.r_bar > 0.0

    def test_reference_overall_ignores_the_rule(self, name):
        """With ``reference="overall"`` every action uses the overall value anyway."""
        ctl = learning.make(name, seed=0, reference="overall", absent="overall")
        play(ctl, EPISODE_1)
        play(ctl, EPISODE_2)
        assert ctl.reference("y") == ctl.reference("x") == ctl.r_bar


class TestEOE:
    """ν̄ from the previous episode for an action absent from it."""

    def test_keep_is_the_default(self):
        """y keeps episode 1's ν̄ through episode 2; episode 3's weights use it."""
        ctl = learning.make("eoe", seed=0)
        assert ctl.params.absent == "keep"
        play(ctl, EPISODE_1)
        nu_y = ctl.nu_bar["y"]
        play(ctl, EPISODE_2)
        assert ctl.nu_bar["y"] == nu_y

    def test_overall_falls_back(self):
        """``absent="overall"``: y's ν̄ becomes the previous episode's overall value."""
        ctl = learning.make("eoe", seed=0, absent="overall")
        play(ctl, EPISODE_1)
        play(ctl, EPISODE_2)
        assert "y" not in ctl.nu_bar and ctl.nu_bar_overall > 0.0
        keep = learning.make("eoe", seed=0)
        play(keep, EPISODE_1)
        play(keep, EPISODE_2)
        assert keep.nu_bar["y"] != ctl.nu_bar_overall  # the two readings differ here

    def test_overall_uses_the_fallback_in_the_weights(self):
        """The r_ref EOE records for y in episode 3 is episode 2's overall ν̄."""
        ctl = learning.make("eoe", seed=0, absent="overall")
        play(ctl, EPISODE_1)
        play(ctl, EPISODE_2)
        overall = ctl.nu_bar_overall
        eth = play(ctl, [("s0", ("x", "y"), "y", 1.0)]).to_pandas()
        assert eth.loc[eth["a"].astype(str) == "y", "r_ref"].tolist() == [overall]

    def test_knowledge_travels(self):
        """nu_bar_overall is knowledge: copies carry it."""
        ctl = learning.make("eoe", seed=0, absent="overall")
        play(ctl, EPISODE_1)
        assert ctl.copy().nu_bar_overall == ctl.nu_bar_overall


@pytest.mark.parametrize("name", ["rcrc", "acrc", "eoe"])
def test_absent_is_checked(name):
    """An unknown rule is refused with the choices."""
    with pytest.raises(ParameterError, match="'absent' must be one of 'keep', 'overall'"):
        learning.make(name, absent="zero")
