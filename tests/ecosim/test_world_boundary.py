"""The world's decision boundary: advance to a batch, apply actions, events in order."""

from __future__ import annotations

import numpy as np
import pytest
from handbuilt import quiet_scenario

from ecosim.world import World
from ecosim.world import tables as T
from ecosim.world.boundary import (
    ACTION_MASKS,
    Batch,
    EpisodeEnded,
    Formed,
    IllegalActionError,
    Step,
    Transition,
    Transitions,
    check_actions,
)


def pair_world() -> World:
    w = World(quiet_scenario(2, seed=4))
    w.bots.x[:] = [100.0, 110.0]
    w.bots.y[:] = 100.0
    return w


def test_batch_offers_table_7_masks_and_reports_formation_first() -> None:
    """The first batch names the new swarm after its Formed event, with A(s) as its mask."""
    w = pair_world()
    w.stop_at(5.0)
    batch = w.advance()
    assert [type(e) for e in batch.events] == [Formed]
    assert batch.swarms.tolist() == [0] and batch.t == 0.0
    s = int(batch.s[0])
    assert batch.mask[0].tolist() == ACTION_MASKS[s].tolist()
    assert [k + 1 for k in np.flatnonzero(batch.mask[0])] == list(T.ACTION_SETS[s])


def test_apply_returns_rewards_and_the_next_batch_closes_the_step() -> None:
    """apply() gives the Table 6 reward; the next batch opens with that step's Transition."""
    w = pair_world()
    w.stop_at(5.0)
    b = w.advance()
    (r,) = w.apply([T.RECHARGE]).tolist()
    sw = w.registry.swarms[0]
    assert isinstance(sw.step, Step) and sw.step.a == T.RECHARGE and sw.step.r == r
    nxt = w.advance()
    # the steps the world closes together come as one Transitions event (arrays)
    (tr,) = [row for e in nxt.events if isinstance(e, Transitions) for row in e.rows()]
    assert isinstance(tr, Transition)
    assert (tr.swarm, tr.s, tr.a, tr.r, tr.s_next) == (0, int(b.s[0]), T.RECHARGE, r, int(nxt.s[0]))
    assert nxt.t == pytest.approx(0.2)


def test_illegal_action_is_refused_and_nothing_is_applied() -> None:
    """An action outside A(s) raises, naming the swarm, the state and A(s); the batch stays."""
    w = pair_world()
    w.stop_at(5.0)
    b = w.advance()
    s = int(b.s[0])
    with pytest.raises(IllegalActionError, match=rf"swarm_0: action 12 .* state {s}; A\({s}\)"):
        w.apply([T.DISMOUNT])
    w.apply([T.SEARCH])  # the same decision step, still in flight


def test_calls_out_of_order_are_refused() -> None:
    """advance() while a batch waits for its actions, apply() with none handed out: errors."""
    w = pair_world()
    with pytest.raises(RuntimeError, match="no decision step in flight"):
        w.apply([])
    w.stop_at(1.0)
    w.advance()
    with pytest.raises(RuntimeError, match="apply"):
        w.advance()


def test_episode_end_is_handed_out_alone_and_the_run_stops_at_until() -> None:
    """An episode's end comes as an events-only batch; advance() returns None at the stop."""
    w = pair_world()
    w.stop_at(4.5)
    ends = []
    while (b := w.advance()) is not None:
        ends += [e for e in b.events if isinstance(e, EpisodeEnded)]
        if any(isinstance(e, EpisodeEnded) for e in b.events):
            assert len(b) == 0
        if len(b):
            w.apply([T.ACTION_SETS[int(s)][0] for s in b.s])
    assert ends and ends[0].index == 0 and 2.0 <= ends[0].end <= 4.0
    assert w.now == pytest.approx(4.5)


@pytest.mark.parametrize("n", [3, 40])
def test_check_actions_names_the_first_illegal_one(n: int) -> None:
    """Few or many deciding swarms: legal actions pass; the first illegal one (or one
    outside 1-12) is named with its swarm and state."""
    s = np.full(n, 2, np.int64)
    legal = min(T.ACTION_SETS[2])
    illegal = next(a for a in range(1, 13) if a not in T.ACTION_SETS[2])
    batch = Batch(0.0, [], np.arange(100, 100 + n), s, np.zeros(n, np.int64),
                  ACTION_MASKS[s], np.full(n, 2), np.full(n, 0.5))
    check_actions(batch, np.full(n, legal, np.int64))
    acts = np.full(n, legal, np.int64)
    acts[n - 1], acts[n - 2] = 99, illegal
    with pytest.raises(IllegalActionError, match=rf"swarm_{100 + n - 2}: action {illegal} "):
        check_actions(batch, acts)
    acts[n - 2] = legal
    with pytest.raises(IllegalActionError, match=rf"swarm_{100 + n - 1}: action 99 "):
        check_actions(batch, acts)
