"""The §7 episode-length rule, written once for both testbeds."""

from __future__ import annotations

import numpy as np
import pytest

from learning.episodes import draw_length, episode_lengths


def test_thesis_grid_is_2_to_4_s_in_200_ms():
    """§7: [2 s, 4 s] in 200 ms increments is 11 lengths, both ends included."""
    lengths = episode_lengths(2.0, 4.0, 0.2)
    assert len(lengths) == 11
    assert lengths[0] == 2.0 and lengths[-1] == pytest.approx(4.0)


@pytest.mark.parametrize(("lo", "hi", "step"), [(2.0, 4.0, 0.2), (1.0, 1.0, 0.5), (0.5, 3.3, 0.7)])
def test_draws_match_the_tracker_formula(lo, hi, step):
    """Each draw equals lo + step * k with k uniform in 0..n (the tracker's old formula)."""
    a, b = np.random.default_rng(4), np.random.default_rng(4)
    n = int(np.floor((hi - lo) / step + 1e-9))
    lengths = episode_lengths(lo, hi, step)
    for _ in range(50):
        assert draw_length(lengths, a) == lo + step * int(b.integers(n + 1))
