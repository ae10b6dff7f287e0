"""A short card game: blackjack without aces-as-eleven, solved exactly by dynamic programming.

Rules (a simplification of Sutton & Barto Example 5.1): cards come from an infinite deck,
1..9 with probability 1/13 each and 10 with probability 4/13 (ten, jack, queen, king); an
ace always counts 1.  The player is dealt two cards and sees one dealer card.  The state
is ``(player_sum, dealer_card)``.  The player may ``"hit"`` (draw a card; over 21 loses,
reward -1, terminal ``"bust"``) or ``"stick"``; at 21 only ``"stick"`` is available.  On
``"stick"`` the dealer draws until their sum is 17 or more: a dealer over 21 loses (+1),
otherwise the larger sum wins (+1 / -1) and equal sums draw (0); terminal ``"end"``.
Rewards come only at the end of the game; gamma = 1.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Hashable, Sequence
from functools import cache
from typing import Any

import numpy as np

from learning.problems.base import Problem, Transition

__all__ = ["CARD_PROBS", "CardGame", "dealer_final_distribution"]

#: probability of each card value in the infinite deck.
CARD_PROBS: dict[int, float] = {**{v: 1 / 13 for v in range(1, 10)}, 10: 4 / 13}
_VALUES = tuple(CARD_PROBS)
_CUM = tuple(np.cumsum(list(CARD_PROBS.values())).tolist()[:-1])  # the last bin takes the rest
BUST = 22  # dealer outcome code for "over 21"
DEALER_STICKS = 17  # the dealer draws until their sum reaches this


@cache
def _dealer_from(total: int) -> tuple[tuple[int, float], ...]:
    if total >= DEALER_STICKS:
        return ((min(total, BUST), 1.0),)
    acc: dict[int, float] = {}
    for card, pc in CARD_PROBS.items():
        for final, pf in _dealer_from(total + card):
            acc[final] = acc.get(final, 0.0) + pc * pf
    return tuple(sorted(acc.items()))


def dealer_final_distribution(up_card: int) -> dict[int, float]:
    """P(dealer's final sum) for 17..21 and 22 (= over 21), given the dealer's up card."""
    return dict(_dealer_from(int(up_card)))


def _draw(rng: np.random.Generator) -> int:
    return _VALUES[bisect_right(_CUM, rng.random())]


class CardGame(Problem):
    """The card game of the module docstring (``name = "cards"``)."""

    name = "cards"
    gamma = 1.0
    horizon = 21  # at most 19 hits from a sum of 2, plus the stick: never cut

    def __init__(self) -> None:
        self._states = tuple((p, d) for p in range(2, 22) for d in range(1, 11))

    def states(self) -> tuple[Hashable, ...]:
        return self._states

    def actions(self, state: Any) -> tuple[Hashable, ...]:
        return ("stick",) if state[0] >= 21 else ("hit", "stick")

    def start_distribution(self) -> Sequence[tuple[float, Hashable]]:
        dist: dict[tuple[int, int], float] = {}
        for c1, p1 in CARD_PROBS.items():
            for c2, p2 in CARD_PROBS.items():
                for d, pd in CARD_PROBS.items():
                    key = (c1 + c2, d)
                    dist[key] = dist.get(key, 0.0) + p1 * p2 * pd
        return tuple((p, s) for s, p in sorted(dist.items()))

    @staticmethod
    def _stick_outcomes(player: int, dealer_card: int) -> dict[float, float]:
        out: dict[float, float] = {}
        for final, pf in dealer_final_distribution(dealer_card).items():
            r = 1.0 if final == BUST or player > final else 0.0 if player == final else -1.0
            out[r] = out.get(r, 0.0) + pf
        return out

    def transitions(self, state: Any, action: Any) -> Sequence[Transition]:
        player, dealer = state
        if action == "stick":
            outcomes = self._stick_outcomes(player, dealer)
            return tuple((p, r, "end", True) for r, p in outcomes.items())
        out: list[Transition] = []
        bust = 0.0
        for card, pc in CARD_PROBS.items():
            if player + card > 21:
                bust += pc
            else:
                out.append((pc, 0.0, (player + card, dealer), False))
        if bust:
            out.append((bust, -1.0, "bust", True))
        return tuple(out)

    def reset(self, rng: np.random.Generator) -> Hashable:
        return (_draw(rng) + _draw(rng), _draw(rng))

    def step(self, state: Any, action: Any, rng: np.random.Generator):
        self._outcomes(state, action)  # validates the state and the action
        player, dealer = state
        if action == "hit":
            player += _draw(rng)
            return (-1.0, "bust", True) if player > 21 else (0.0, (player, dealer), False)
        total = dealer
        while total < DEALER_STICKS:  # the dealer's hidden card, then hits to 17
            total += _draw(rng)
        if total > 21 or player > total:
            return 1.0, "end", True
        return (0.0 if player == total else -1.0), "end", True
