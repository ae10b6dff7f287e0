"""Episode lengths (§7): drawn uniformly from min, min + step, ..., max.

§7: "the length of each episode was chosen randomly from the interval [2 s, 4 s] in
200 ms increments".  Both testbeds (the ecosystem's episode clock and the tracker) use
this one rule, so the grid and the draw are written once.
"""

from __future__ import annotations

import math

import numpy as np

from learning.checks import at_least

__all__ = ["SECTION_7", "check_order", "draw_length", "episode_lengths"]

#: §7's rule, the default of both testbeds: (min, max, step) in seconds.
SECTION_7 = (2.0, 4.0, 0.2)


def check_order(lo: float, hi: float, *, names: tuple[str, str] = ("min", "max")) -> None:
    """Refuse a rule whose longest episode is shorter than its shortest.

    Raises:
        ValueError: ``"<max name>: expected at least <min name> (lo) (got hi)"`` (a
            pydantic validator turns it into a positioned problem).
    """
    at_least(names[1], hi, names[0], lo)


def episode_lengths(lo: float, hi: float, step: float) -> np.ndarray:
    """The possible episode lengths lo, lo + step, ..., up to hi (§7), as float64.

    Element k is ``lo + step * k`` (the same float as the scalar expression).
    """
    n = math.floor((hi - lo) / step + 1e-9) + 1  # 1e-9: 4.0 - 2.0 is 10 steps of 0.2
    return lo + step * np.arange(n)


def draw_length(lengths: np.ndarray, rng: np.random.Generator) -> float:
    """One episode length, uniform over ``lengths`` (one ``rng.integers`` draw)."""
    return float(lengths[rng.integers(len(lengths))])
