"""Grid worlds: a deterministic maze with a distant goal, and a slippery grid with a cliff.

Cells are ``(row, col)`` tuples, row 0 at the top.  Moves are ``"N" "S" "E" "W"``.  A move
into the border or a wall leaves the agent where it is.  Entering the goal ends the
episode with ``goal_reward``; entering a cliff cell ends it with ``cliff_reward`` (label
``"cliff"``); every other step pays ``step_reward``.  With ``slip > 0`` a move goes in the
intended direction with probability 1 - slip and in each of the two perpendicular
directions with probability slip / 2.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from typing import Any

from learning.controller import check_range
from learning.errors import ParameterError
from learning.problems.base import Problem, Transition

__all__ = ["DynaMaze", "GridWorld", "SlipperyCliff"]

MOVES: dict[str, tuple[int, int]] = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}
PERPENDICULAR: dict[str, tuple[str, str]] = {
    "N": ("E", "W"), "S": ("E", "W"), "E": ("N", "S"), "W": ("N", "S")
}
GOAL = "goal"
CLIFF = "cliff"


class GridWorld(Problem):
    """A rectangular grid world (see the module docstring).

    Args:
        rows, cols: size of the grid.
        start: the start cell.
        goal: the goal cell (terminal).
        walls: cells that cannot be entered.
        cliffs: cells whose entry ends the episode with ``cliff_reward``.
        slip: probability that a move goes sideways instead (split evenly).
        step_reward, goal_reward, cliff_reward: the rewards.
        gamma: discount of the objective.
        horizon: an episode is cut after this many steps.
        free_moves_only: if true, A(s) holds only the moves that leave the cell
            (deterministic mazes: no bumping into walls); else all four moves.
        name: the problem's name.
    """

    def __init__(
        self,
        rows: int,
        cols: int,
        *,
        start: tuple[int, int],
        goal: tuple[int, int],
        walls: Iterable[tuple[int, int]] = (),
        cliffs: Iterable[tuple[int, int]] = (),
        slip: float = 0.0,
        step_reward: float = 0.0,
        goal_reward: float = 1.0,
        cliff_reward: float = -1.0,
        gamma: float = 0.95,
        horizon: int = 100,
        free_moves_only: bool = False,
        name: str = "grid",
    ) -> None:
        self.rows, self.cols = int(rows), int(cols)
        self.walls = frozenset(map(tuple, walls))
        self.cliffs = frozenset(map(tuple, cliffs))
        self.start, self.goal = tuple(start), tuple(goal)
        for label, cell in (("start", self.start), ("goal", self.goal)):
            if not self._inside(cell) or cell in self.walls or cell in self.cliffs:
                raise ParameterError(f"{name}: {label} {cell!r} must be a free cell of the grid")
        self.slip = check_range("slip", slip, 0.0, 1.0, hi_open=True)
        self.gamma = check_range("gamma", gamma, 0.0, 1.0, lo_open=True)
        if int(horizon) < 1:
            raise ParameterError(f"{name}: 'horizon' must be >= 1 (got {horizon!r})")
        self.horizon = int(horizon)
        self.step_reward, self.goal_reward, self.cliff_reward = (
            float(step_reward), float(goal_reward), float(cliff_reward))
        self.free_moves_only = free_moves_only
        self.name = name
        self._cells = tuple(
            (r, c) for r in range(self.rows) for c in range(self.cols)
            if (r, c) not in self.walls and (r, c) not in self.cliffs and (r, c) != self.goal
        )
        self._actions = {s: self._available(s) for s in self._cells}

    def _inside(self, cell: tuple[int, ...]) -> bool:
        return 0 <= cell[0] < self.rows and 0 <= cell[1] < self.cols

    def _move(self, cell: tuple[int, int], move: str) -> tuple[int, int]:
        dr, dc = MOVES[move]
        nxt = (cell[0] + dr, cell[1] + dc)
        return nxt if self._inside(nxt) and nxt not in self.walls else cell

    def _available(self, cell: tuple[int, int]) -> tuple[str, ...]:
        if not self.free_moves_only:
            return tuple(MOVES)
        return tuple(m for m in MOVES if self._move(cell, m) != cell)

    def _land(self, cell: tuple[int, int]) -> tuple[float, Hashable, bool]:
        if cell == self.goal:
            return self.goal_reward, GOAL, True
        if cell in self.cliffs:
            return self.cliff_reward, CLIFF, True
        return self.step_reward, cell, False

    # -- the model -------------------------------------------------------------------
    def states(self) -> tuple[Hashable, ...]:
        return self._cells

    def actions(self, state: Any) -> tuple[Hashable, ...]:
        return self._actions[state]

    def start_distribution(self) -> Sequence[tuple[float, Hashable]]:
        return ((1.0, self.start),)

    def transitions(self, state: Any, action: Any) -> Sequence[Transition]:
        outcomes: dict[tuple[float, Hashable, bool], float] = {}
        dirs = [(1.0 - self.slip, action)]
        if self.slip > 0:
            dirs += [(self.slip / 2, m) for m in PERPENDICULAR[action]]
        for prob, m in dirs:
            key = self._land(self._move(state, m))
            outcomes[key] = outcomes.get(key, 0.0) + prob
        return tuple((prob, r, s2, done) for (r, s2, done), prob in outcomes.items())

    def render(self) -> str:
        """The grid as text: S start, G goal, # wall, C cliff, . free."""
        rows = []
        for r in range(self.rows):
            row = ""
            for c in range(self.cols):
                cell = (r, c)
                row += ("S" if cell == self.start else "G" if cell == self.goal else
                        "#" if cell in self.walls else "C" if cell in self.cliffs else ".")
            rows.append(row)
        return "\n".join(rows)


class DynaMaze(GridWorld):
    """The deterministic 6 x 9 maze of Sutton & Barto Fig. 8.2: a distant goal, reward only there.

    Start (2, 0), goal (0, 8); reward +1 on entering the goal and 0 otherwise; gamma = 0.95;
    A(s) holds only the moves that leave the cell.  The shortest path takes 14 moves, so
    the optimum is 0.95 ** 13.
    """

    WALLS = ((1, 2), (2, 2), (3, 2), (4, 5), (0, 7), (1, 7), (2, 7))

    def __init__(self, *, gamma: float = 0.95, horizon: int = 100) -> None:
        super().__init__(
            6, 9, start=(2, 0), goal=(0, 8), walls=self.WALLS, slip=0.0,
            step_reward=0.0, goal_reward=1.0, gamma=gamma, horizon=horizon,
            free_moves_only=True, name="maze",
        )


class SlipperyCliff(GridWorld):
    """A 4 x 8 grid with a cliff along the bottom edge and slippery moves.

    Start (3, 0), goal (3, 7), cliff cells (3, 1) .. (3, 6).  A move slips sideways with
    probability ``slip`` (0.1).  Reward +1 on the goal, -1 on falling off the cliff (both
    end the episode), 0 otherwise; gamma = 0.95; cut after 100 steps.  The shortest path
    along the cliff edge risks a fall at each step, so the optimal policy keeps a row away.
    """

    def __init__(self, *, slip: float = 0.1, gamma: float = 0.95, horizon: int = 100) -> None:
        super().__init__(
            4, 8, start=(3, 0), goal=(3, 7), cliffs=[(3, c) for c in range(1, 7)],
            slip=slip, step_reward=0.0, goal_reward=1.0, cliff_reward=-1.0,
            gamma=gamma, horizon=horizon, free_moves_only=False, name="cliff",
        )
