"""Every method is known to make() and validates its parameters with a clear message."""

from __future__ import annotations

import pytest

import learning
from learning import ParameterError

SEVEN = ["irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe"]


def test_make_knows_the_seven_methods():
    """learning.make accepts every name of §11-13."""
    assert set(SEVEN) <= set(learning.method_names())
    for name in SEVEN:
        assert learning.make(name, seed=0).name == name


@pytest.mark.parametrize(
    ("name", "param", "bad", "interval"),
    [
        ("irc", "beta", 0.0, r"\(0, 1\]"),
        ("irc", "beta", 1.5, r"\(0, 1\]"),
        ("irc", "alpha", 0.0, r"\(0, 1\]"),
        ("rcrc", "beta", -0.1, r"\(0, 1\]"),
        ("ac", "gamma", 1.01, r"\[0, 1\]"),
        ("acrc", "gamma", -0.5, r"\[0, 1\]"),
        ("acrc", "beta", 2, r"\(0, 1\]"),
        ("mc", "epsilon", 1.2, r"\[0, 1\]"),
        ("mc", "gamma", -1, r"\[0, 1\]"),
        ("toe", "epsilon", -0.01, r"\[0, 1\]"),
        ("eoe", "epsilon", 3, r"\[0, 1\]"),
    ],
)
def test_out_of_range(name, param, bad, interval):
    """An out-of-range value is refused, naming the parameter, the interval and the value."""
    with pytest.raises(ParameterError, match=rf"'{param}' must be in {interval} \(got {bad!r}\)"):
        learning.make(name, **{param: bad})


def test_boundaries_accepted():
    """β = α = 1, γ = 0 and 1, ε = 0 and 1 are in range."""
    learning.make("irc", beta=1.0, alpha=1.0, seed=0)
    learning.make("ac", gamma=0.0, seed=0)
    learning.make("acrc", gamma=1.0, seed=0)
    learning.make("mc", epsilon=0.0, seed=0)
    learning.make("toe", epsilon=1.0, seed=0)


def test_not_a_number():
    """A string for a step size is refused."""
    with pytest.raises(ParameterError, match=r"'beta' must be a number in \(0, 1\] \(got 'big'\)"):
        learning.make("rcrc", beta="big")


def test_unknown_parameter_lists_known_ones():
    """make refuses a name the method does not have and lists the ones it has."""
    msg = r"irc: unknown parameter\(s\) 'gamma'; known: alpha, beta"
    with pytest.raises(ParameterError, match=msg):
        learning.make("irc", gamma=0.5)


def test_alpha_is_not_an_rcrc_parameter():
    """RCRC (Alg. 3) has no α: its r̄ comes from rough coverage."""
    with pytest.raises(ParameterError, match="unknown parameter"):
        learning.make("rcrc", alpha=0.1)


def test_bad_reference_mode():
    """reference must be 'action' or 'overall'."""
    msg = r"'reference' must be one of 'action', 'overall' \(got 'mean'\)"
    with pytest.raises(ParameterError, match=msg):
        learning.make("acrc", reference="mean")


def test_bad_attributes():
    """attributes must be a non-empty list of column names."""
    with pytest.raises(ParameterError, match="'attributes' must be a non-empty list"):
        learning.make("toe", attributes=())
    with pytest.raises(ParameterError, match="'attributes' must be a non-empty list"):
        learning.make("rcrc", attributes="s")


def test_empty_action_set():
    """act with no actions names the state."""
    for name in SEVEN:
        with pytest.raises(learning.EcosimError, match="no actions available in state 'x'"):
            learning.make(name, seed=0).act("x", ())


def test_attributes_list_becomes_tuple():
    """A list of attributes (as YAML gives it) is stored as a tuple."""
    assert learning.make("eoe", attributes=["s", "a"], seed=0).params.attributes == ("s", "a")
