"""Tables 4-7 of the thesis, state by state, as encoded in ecosim.world.tables."""

from __future__ import annotations

import numpy as np
import pytest

from ecosim.world import tables as T

# Table 4, one row per state: the conditions as printed, and the state they give.
TABLE_4 = [
    ({"low": True, "mounted": True, "plenty_sun": False}, 0),
    ({"low": True, "mounted": True, "plenty_sun": True}, 1),
    ({"low": True, "mounted": False, "plenty_sun": False}, 2),
    ({"low": True, "mounted": False, "plenty_sun": True}, 3),
    ({"low": True, "mounted": False, "adversary": True, "plenty_sun": False}, 4),
    ({"low": True, "mounted": False, "adversary": True, "plenty_sun": True}, 5),
    ({"low": True, "mounted": True, "lightning": True, "plenty_sun": False}, 6),
    ({"low": True, "mounted": True, "lightning": True, "plenty_sun": True}, 7),
    ({"low": True, "mounted": True, "high_winds": True, "plenty_sun": False}, 8),
    ({"low": True, "mounted": True, "high_winds": True, "plenty_sun": True}, 9),
    ({"low": False, "mounted": True, "tower": True}, 10),
    ({"low": False, "mounted": True, "tower": False}, 11),
    ({"low": False, "mounted": False, "tower": False}, 12),
    ({"low": False, "mounted": False, "tower": True}, 13),
    ({"low": False, "mounted": False, "adversary": True}, 14),
    ({"low": False, "mounted": True, "lightning": True}, 15),
    ({"low": False, "mounted": True, "high_winds": True}, 16),
    ({"in_swarm": False}, 17),
]


@pytest.mark.parametrize(("conditions", "state"), TABLE_4, ids=[f"s{s:02d}" for _, s in TABLE_4])
def test_table_4_state(conditions, state):
    """Each row of Table 4: its conditions give its state."""
    assert T.state_of(**conditions)[0] == state


def test_table_4_has_18_states():
    """Table 4 lists 18 states, 0..17."""
    assert sorted(T.STATES) == list(range(18)) and T.N_STATES == 18


def test_not_in_swarm_outranks_everything():
    """A lone bot is in state 17 whatever the conditions (first priority)."""
    assert T.state_of(in_swarm=False, low=True, mounted=True, lightning=True) == (17, T.PC["alone"])


def test_lightning_outranks_high_winds():
    """On a wire in a storm with both hazards, lightning determines the state."""
    assert T.state_of(low=False, mounted=True, lightning=True, high_winds=True) == (
        15,
        T.PC["lightning"],
    )
    assert (
        T.state_of(low=True, mounted=True, lightning=True, high_winds=True, plenty_sun=False)[0]
        == 6
    )


def test_danger_outranks_tower_detection():
    """High energy: a danger state comes before 'tower detected'."""
    assert T.state_of(mounted=True, tower=True, high_winds=True)[0] == 16
    assert T.state_of(mounted=False, tower=True, adversary=True)[0] == 14


def test_dangers_need_their_support():
    """Lightning and winds need a wire; an adversary needs the ground (no such state otherwise)."""
    assert T.state_of(mounted=False, lightning=True, high_winds=True)[0] == 12
    assert T.state_of(mounted=True, adversary=True, tower=False)[0] == 11


def test_sunlight_matters_only_at_low_energy():
    """High-energy states do not depend on sunlight; low-energy ones do."""
    assert (
        T.state_of(low=False, mounted=True, plenty_sun=False)[0]
        == T.state_of(low=False, mounted=True, plenty_sun=True)[0]
        == 11
    )
    assert T.state_of(low=True, mounted=False, plenty_sun=False)[0] == 2


def test_proximate_causes():
    """pc names the condition that determined the state."""
    assert T.state_of(low=True, mounted=False)[1] == T.PC["low energy"]
    assert T.state_of(mounted=False, tower=True)[1] == T.PC["tower"]
    assert T.state_of(mounted=False)[1] == T.PC["none"]
    assert T.state_of(mounted=True, high_winds=True)[1] == T.PC["high winds"]
    assert T.state_of(mounted=False, adversary=True)[1] == T.PC["adversary"]
    assert T.state_of(mounted=True, emf=True, tower=True) == (10, T.PC["emf"])


def test_vectorised_states_match_scalar():
    """states_of over every combination agrees with state_of."""
    combos = np.array(np.meshgrid(*[[0, 1]] * 8)).reshape(8, -1).astype(bool)
    s, pc = T.states_of(*combos)
    names = ("low", "mounted", "lightning", "high_winds", "adversary", "plenty_sun", "tower", "emf")
    for i in range(combos.shape[1]):
        assert (s[i], pc[i]) == T.state_of(**{n: bool(combos[k, i]) for k, n in enumerate(names)})
    assert set(s.tolist()) == set(range(17))


TABLE_7 = {
    0: {1, 2, 3, 4, 8, 9, 10, 12},
    1: {1, 2, 3, 4, 8, 9, 10, 12},
    2: {1, 2, 3, 4, 5, 6, 7},
    3: {1, 2, 3, 4, 5, 6, 7},
    4: {1, 2, 3, 4, 5, 6, 7},
    5: {1, 2, 3, 4, 5, 6, 7},
    6: {1, 2, 3, 4, 8, 9, 10, 12},
    7: {1, 2, 3, 4, 8, 9, 10, 12},
    8: {1, 2, 3, 4, 8, 9, 10, 12},
    9: {1, 2, 3, 4, 8, 9, 10, 12},
    10: {1, 2, 3, 4, 8, 9, 10, 12},
    11: {1, 2, 3, 4, 8, 9, 10, 12},
    12: {1, 2, 3, 4, 5, 6, 7},
    13: {1, 2, 3, 4, 5, 6, 7, 11},
    14: {1, 2, 3, 4, 5, 6, 7},
    15: {1, 2, 3, 4, 8, 9, 10, 12},
    16: {1, 2, 3, 4, 8, 9, 10, 12},
    17: {1, 2, 3},
}


@pytest.mark.parametrize("state", range(18), ids=[f"A({s:02d})" for s in range(18)])
def test_table_7_action_set(state):
    """A(s) is exactly Table 7's set, without repeats and without the error action 0."""
    a = T.ACTION_SETS[state]
    assert set(a) == TABLE_7[state] and len(a) == len(set(a)) and 0 not in a


def test_table_5_actions():
    """Table 5: 13 actions, 0 the error action, names in the thesis's order."""
    assert list(T.ACTIONS) == list(range(13))
    assert (
        T.ACTIONS[9] == "inspect tower"
        and T.ACTIONS[11] == "mount tower"
        and T.ACTIONS[12] == "dismount tower"
    )


@pytest.mark.parametrize(
    ("low", "action", "effective", "expected"),
    [
        (True, T.INSPECT, True, 0.1),  # priority 1: low charge beats everything
        (True, T.SEARCH, False, 0.1),
        (False, T.SEARCH, False, 0.5),  # priority 2: search
        (False, T.SEARCH_RAPID, False, 0.5),
        (False, T.INSPECT, True, 1.0),  # priority 3: an effective inspection
        (False, T.INSPECT, False, 0.0),  #   ineffective: everything else
        (False, T.MOUNT, True, 1.0),  # priority 4: a mount that succeeded
        (False, T.MOUNT, False, 0.0),
        (False, T.HIDE, True, 1.0),  # priority 5: avoid hazards, in their danger
        (False, T.FLEE, True, 1.0),
        (False, T.SHELTER, True, 1.0),
        (False, T.DISMOUNT, True, 1.0),
        (False, T.REPORT_EMF, True, 1.0),
        (False, T.HIDE, False, 0.0),
        (False, T.RECHARGE, True, 0.0),  # everything else
        (False, T.SHUT_DOWN, False, 0.0),
        (False, T.UNDESIRABLE, True, 0.0),
    ],
)
def test_table_6_reward(low, action, effective, expected):
    """Table 6 in priority order, reward only for effective inspect/mount/avoid."""
    assert T.reward(low=low, action=action, effective=effective) == expected


def test_table_6_values():
    """Table 6's numbers, in its order."""
    assert [r for _, r in T.REWARDS] == [0.1, 0.5, 1.0, 1.0, 1.0, 0.0]


def test_pc_is_an_intenum_looked_up_by_label():
    """PC members are the §6.1 codes; PC["high winds"] is PC.HIGH_WINDS."""
    assert T.PC["high winds"] is T.PC.HIGH_WINDS == 3
    assert [int(p) for p in T.PC] == list(range(8))
    assert T.DANGER_PCS == (T.PC.LIGHTNING, T.PC.HIGH_WINDS, T.PC.ADVERSARY)


def test_danger_states_derive_from_table_4():
    """DANGER_STATES are the Table 4 rows with a danger; analysis counts the same set."""
    from analysis.metrics import DANGER_STATES

    assert sorted(T.DANGER_STATES) == [4, 5, 6, 7, 8, 9, 14, 15, 16]
    assert DANGER_STATES == T.DANGER_STATES
    assert T.State.ALONE == 17 and len(T.State) == T.N_STATES
