"""The thesis's decision tables as data: states (Table 4), actions (Table 5), rewards
(Table 6) and action sets (Table 7), plus the vectorised rules that apply them.

Table 4 and Table 6 list their conditions in priority order (App. A: "the conditions are
listed in order of priority").  For Table 4 that order is: in a swarm or not (17), then
energy (low = average swarm charge below the threshold), then danger, then sunlight
(low energy) or tower detection (high energy).  Dangers exist by support: lightning and
high winds only for a swarm mounted on a sky wire, an adversary only for a swarm that is
not mounted (adversaries hunt bots on the ground).  Lightning outranks high winds
(storms bring both; the table lists lightning first).

Proximate causes (``pc`` column, §6.1), the condition that determined the state:

==== ==================================================================
code meaning
==== ==================================================================
0    no danger, nothing detected (high energy, no tower in range)
1    low energy, no danger
2    danger: lightning (a strike is building within the danger radius)
3    danger: high winds (on a wire)
4    danger: adversary (an animal within sensor range, not mounted)
5    tower detected (high energy, no danger)
6    EMF fault detected within range (no other danger; Table 4 has no EMF state)
7    not in a swarm (state 17)
==== ==================================================================
"""

from __future__ import annotations

from enum import EnumType, IntEnum
from typing import Any

import numpy as np

__all__ = [
    "ACTIONS",
    "ACTION_SETS",
    "AVOIDS",
    "DANGER_PCS",
    "DANGER_STATES",
    "N_STATES",
    "PC",
    "REWARDS",
    "STATES",
    "State",
    "reward",
    "rewards",
    "state_of",
    "states_of",
]

N_STATES = 18


class State(IntEnum):
    """Table 4's state codes, named by their conditions (low energy first, as printed)."""

    LOW_WEAK_MOUNTED = 0
    LOW_PLENTY_MOUNTED = 1
    LOW_WEAK_GROUND = 2
    LOW_PLENTY_GROUND = 3
    LOW_ADVERSARY_WEAK = 4
    LOW_ADVERSARY_PLENTY = 5
    LOW_LIGHTNING_WEAK = 6
    LOW_LIGHTNING_PLENTY = 7
    LOW_WINDS_WEAK = 8
    LOW_WINDS_PLENTY = 9
    MOUNTED_TOWER = 10
    MOUNTED = 11
    GROUND = 12
    GROUND_TOWER = 13
    ADVERSARY = 14
    LIGHTNING = 15
    HIGH_WINDS = 16
    ALONE = 17  # not in a swarm


#: Table 4: state code -> (low energy, danger, sunlight, mounted, tower detected); None = any.
STATES: dict[int, tuple[bool | None, str | None, str | None, bool | None, bool | None]] = {
    0: (True, None, "weak", True, None),
    1: (True, None, "plenty", True, None),
    2: (True, None, "weak", False, None),
    3: (True, None, "plenty", False, None),
    4: (True, "adversary", "weak", False, None),
    5: (True, "adversary", "plenty", False, None),
    6: (True, "lightning", "weak", True, None),
    7: (True, "lightning", "plenty", True, None),
    8: (True, "high winds", "weak", True, None),
    9: (True, "high winds", "plenty", True, None),
    10: (False, None, None, True, True),
    11: (False, None, None, True, False),
    12: (False, None, None, False, False),
    13: (False, None, None, False, True),
    14: (False, "adversary", None, False, None),
    15: (False, "lightning", None, True, None),
    16: (False, "high winds", None, True, None),
    17: (None, None, None, None, None),  # not in a swarm
}
#: The Table 4 states with a danger condition (lightning, high winds or an adversary).
DANGER_STATES: frozenset[int] = frozenset(s for s, row in STATES.items() if row[1] is not None)

#: Table 5: action code -> name.
ACTIONS: dict[int, str] = {
    0: "error",  # "only used in the code"; never offered
    1: "recharge",
    2: "shut down",
    3: "search",
    4: "search rapid",
    5: "hide",
    6: "undesirable",
    7: "flee",
    8: "shelter high winds",
    9: "inspect tower",
    10: "report emf",
    11: "mount tower",
    12: "dismount tower",
}
RECHARGE, SHUT_DOWN, SEARCH, SEARCH_RAPID, HIDE, UNDESIRABLE, FLEE = 1, 2, 3, 4, 5, 6, 7
SHELTER, INSPECT, REPORT_EMF, MOUNT, DISMOUNT = 8, 9, 10, 11, 12

_MOUNTED = (1, 2, 3, 4, 8, 9, 10, 12)
_GROUND = (1, 2, 3, 4, 5, 6, 7)
#: Table 7: A(s) for every state, exactly as printed.
ACTION_SETS: dict[int, tuple[int, ...]] = {
    0: _MOUNTED,
    1: _MOUNTED,
    2: _GROUND,
    3: _GROUND,
    4: _GROUND,
    5: _GROUND,
    6: _MOUNTED,
    7: _MOUNTED,
    8: _MOUNTED,
    9: _MOUNTED,
    10: _MOUNTED,
    11: _MOUNTED,
    12: _GROUND,
    13: (*_GROUND, 11),
    14: _GROUND,
    15: _MOUNTED,
    16: _MOUNTED,
    17: (1, 2, 3),
}

#: Table 6 in priority order: (condition, reward).
REWARDS: tuple[tuple[str, float], ...] = (
    ("average swarm charge < threshold", 0.1),
    ("action = search", 0.5),
    ("action = inspect tower", 1.0),
    ("action = mount tower", 1.0),
    ("action = avoid hazards", 1.0),
    ("everything else", 0.0),
)
R_LOW, R_SEARCH, R_INSPECT, R_MOUNT, R_AVOID, R_ELSE = (r for _, r in REWARDS)


class _ByLabel(EnumType):
    """Enum lookup by §6.1's label too: ``PC["high winds"] is PC.HIGH_WINDS``."""

    def __getitem__(cls, name: Any) -> Any:
        return super().__getitem__(str(name).upper().replace(" ", "_"))


class PC(IntEnum, metaclass=_ByLabel):
    """Proximate causes (the ``pc`` column, §6.1; the table in the module docstring)."""

    NONE = 0
    LOW_ENERGY = 1
    LIGHTNING = 2
    HIGH_WINDS = 3
    ADVERSARY = 4
    TOWER = 5
    EMF = 6
    ALONE = 7


#: The proximate causes that are a Table 4 danger.
DANGER_PCS: tuple[PC, ...] = (PC.LIGHTNING, PC.HIGH_WINDS, PC.ADVERSARY)

#: The "avoid hazards" actions and the hazard (pc code) each one avoids.  Report EMF
#: avoids an EMF fault, which Table 4 has no state for; its danger is the pc code 6.
AVOIDS: dict[int, tuple[int, ...]] = {
    HIDE: (PC.ADVERSARY,),
    FLEE: (PC.ADVERSARY,),
    SHELTER: (PC.HIGH_WINDS,),
    DISMOUNT: (PC.LIGHTNING,),
    REPORT_EMF: (PC.EMF,),
}
#: Search and search rapid are both "search" for Table 6.
SEARCHES = (SEARCH, SEARCH_RAPID)
# Table 6 below the low-charge condition, as a lookup [action, effective]: search, then
# inspect, mount and avoid when effective, else nothing
_REWARD = np.full((len(ACTIONS), 2), R_ELSE)
_REWARD[list(AVOIDS), 1] = R_AVOID
_REWARD[[INSPECT, MOUNT], 1] = R_INSPECT, R_MOUNT
_REWARD[list(SEARCHES)] = R_SEARCH

# Lookup: [low, mounted, danger(0 none, 1 lightning, 2 winds, 3 adversary), plenty, tower]
_LUT = np.full((2, 2, 4, 2, 2), -1, dtype=np.int64)
for _s, (_low, _danger, _sun, _mnt, _tower) in STATES.items():
    if _s == State.ALONE:
        continue
    _d = {None: 0, "lightning": 1, "high winds": 2, "adversary": 3}[_danger]
    for _pl in (0, 1) if _sun is None else ((1,) if _sun == "plenty" else (0,)):
        for _tw in (0, 1) if _tower is None else ((1,) if _tower else (0,)):
            _LUT[int(bool(_low)), int(bool(_mnt)), _d, _pl, _tw] = _s  # None only for ALONE


# plain ints for the hot path (an IntEnum member in np.where is converted on every call)
_PC_OF_DANGER = np.array([PC.NONE, PC.LIGHTNING, PC.HIGH_WINDS, PC.ADVERSARY], np.int64)
_PC_EMF, _PC_LOW, _PC_TOWER = int(PC.EMF), int(PC.LOW_ENERGY), int(PC.TOWER)


def _table4(low, mounted, lightning, high_winds, adversary, plenty_sun, tower, emf):
    """Table 4 over boolean arrays of the eight conditions: (state codes, pc codes).

    Dangers that cannot hold for the swarm's support are ignored (lightning and winds
    need a wire, an adversary needs the ground), and lightning outranks high winds.
    """
    light = mounted & lightning
    winds = mounted & ~light & high_winds
    adv = ~mounted & adversary
    danger = np.where(light, 1, np.where(winds, 2, np.where(adv, 3, 0)))
    s = _LUT[low.astype(np.int64), mounted.astype(np.int64), danger,
             plenty_sun.astype(np.int64), tower.astype(np.int64)]
    pc = _PC_OF_DANGER[danger]
    quiet = danger == 0
    pc = np.where(quiet & emf, _PC_EMF, pc)
    quiet = quiet & ~emf
    pc = np.where(quiet & low, _PC_LOW, np.where(quiet & tower, _PC_TOWER, pc))
    return s, pc


# Table 4 for every combination of the eight conditions, by a code whose bit i is the
# i-th condition (as states_of takes them): one lookup per swarm instead of some twenty
# array operations
_CODE_BITS = ((np.arange(256) >> np.arange(8)[:, None]) & 1).astype(bool)
_S_OF_CODE, _PC_OF_CODE = _table4(*_CODE_BITS)
_BIT_WEIGHTS = np.ldexp(1.0, np.arange(8))  # 1, 2, 4, .. 128: condition i is bit i


def states_of(
    low: np.ndarray,
    mounted: np.ndarray,
    lightning: np.ndarray,
    high_winds: np.ndarray,
    adversary: np.ndarray,
    plenty_sun: np.ndarray,
    tower: np.ndarray,
    emf: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Table 4 for many swarms at once: (state codes, proximate-cause codes), as
    :func:`_table4` gives them, looked up by the code of the conditions."""
    if emf is None:
        emf = np.zeros(np.shape(low), bool)
    conds = np.concatenate([low, mounted, lightning, high_winds, adversary, plenty_sun, tower,
                            emf]).reshape(8, -1)
    # the code as the bits' weights dotted with the conditions (sums of distinct powers of
    # two below 256: exact in floats), a fraction of the cost of packbits along an axis
    code = _BIT_WEIGHTS.dot(conds).astype(np.intp)
    return _S_OF_CODE.take(code), _PC_OF_CODE.take(code)


def state_of(
    *,
    in_swarm: bool = True,
    low: bool = False,
    mounted: bool = False,
    lightning: bool = False,
    high_winds: bool = False,
    adversary: bool = False,
    plenty_sun: bool = True,
    tower: bool = False,
    emf: bool = False,
) -> tuple[int, int]:
    """Table 4 for one swarm (or a lone bot, ``in_swarm=False``): (state, pc)."""
    if not in_swarm:
        return int(State.ALONE), int(PC.ALONE)
    s, pc = states_of(
        *(
            np.array([v])
            for v in (low, mounted, lightning, high_winds, adversary, plenty_sun, tower, emf)
        )
    )
    return int(s[0]), int(pc[0])


def rewards(low: np.ndarray, action: np.ndarray, effective: np.ndarray) -> np.ndarray:
    """Table 6, conditions in priority order, for many steps at once.

    Args:
        low: average swarm charge below the threshold after the step.
        action: Table 5 codes.
        effective: the action did what it is for (inspected a tower that needed it,
            mounted, or avoided the hazard of the swarm's danger state).  Ignored for
            search and the "everything else" actions.
    """
    eff = np.asarray(effective, bool).astype(np.intp)
    return np.where(np.asarray(low, bool), R_LOW, _REWARD[np.asarray(action), eff])


def reward(*, low: bool, action: int, effective: bool) -> float:
    """Table 6 for one step."""
    return float(rewards(np.array([low]), np.array([action]), np.array([effective]))[0])
