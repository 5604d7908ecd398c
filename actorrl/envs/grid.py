"""Grid worlds, by default the four-room 7x7 grid of the dist-UCRL paper.

A layout is a list of equal-length strings: ``#`` is wall, ``.`` a free cell and ``G``
the single goal cell. States are the free cells (goal included) numbered row-major, so
for :data:`FOUR_ROOMS` state 0 is cell (1, 1), state 19 the goal (5, 5)::

    #######
    #.....#     row 1: (1,1)=0  (1,2)=1  (1,3)=2  (1,4)=3  (1,5)=4
    #..#..#     row 2: (2,1)=5  (2,2)=6  (2,4)=7  (2,5)=8
    #.##.##     row 3: (3,1)=9  (3,4)=10
    #.....#     row 4: (4,1)=11 (4,2)=12 (4,3)=13 (4,4)=14 (4,5)=15
    #..#.G#     row 5: (5,1)=16 (5,2)=17 (5,4)=18 (5,5)=19 (goal)
    #######

Cells are ``(row, column)`` with ``(0, 0)`` the top-left corner. Actions are
``up, down, left, right``. An action moves in its direction w.p. ``1 - 3 slip``, in each
perpendicular direction w.p. ``slip`` and stays w.p. ``slip``; a move into a wall stays.
At the goal every action earns reward 1 and restarts the agent uniformly over the
non-goal cells, where it also starts. All other rewards are 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from actorrl.envs.mdp import TabularMDP, _policy_array

#: The four-room 7x7 grid: border walls, a wall cross through row 3 and column 3 with
#: doorways at (3, 1), (3, 4), (1, 3) and (4, 3); goal (5, 5). 20 free cells.
FOUR_ROOMS: tuple[str, ...] = (
    "#######",
    "#.....#",
    "#..#..#",
    "#.##.##",
    "#.....#",
    "#..#.G#",
    "#######",
)

ACTIONS: tuple[str, ...] = ("up", "down", "left", "right")
_MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
_PERPENDICULAR = ((2, 3), (2, 3), (0, 1), (0, 1))
_ARROWS = "^v<>"


@dataclass(frozen=True, eq=False, repr=False, kw_only=True)
class GridWorldMDP(TabularMDP):
    """A :class:`TabularMDP` that remembers its grid: ``layout``, ``cells`` and ``goal``.

    ``cells[s]`` is state ``s``'s ``(row, column)``; ``goal`` is the goal's state index.
    """

    layout: tuple[str, ...]
    cells: tuple[tuple[int, int], ...]
    goal: int

    def state_of(self, row: int, column: int) -> int:
        """The state index of free cell ``(row, column)``."""
        try:
            return self.cells.index((row, column))
        except ValueError:
            raise ValueError(f"({row}, {column}) is not a free cell of this grid") from None

    def render(self, policy: Sequence[int] | np.ndarray | None = None) -> str:
        """The ASCII map (``#`` wall, ``.`` free, ``G`` goal); with ``policy``, arrows."""
        rows = [list(line) for line in self.layout]
        if policy is not None:
            actions = _policy_array(policy, self.n_states, self.n_actions)
            for s, (i, j) in enumerate(self.cells):
                if s != self.goal:
                    rows[i][j] = _ARROWS[actions[s]]
        return "\n".join("".join(row) for row in rows)


def _parse(layout: Sequence[str]) -> tuple[tuple[str, ...], list[tuple[int, int]], int]:
    rows = tuple(layout)
    if isinstance(layout, str) or not rows or len({len(r) for r in rows}) != 1:
        raise ValueError("layout must be a non-empty sequence of equal-length strings")
    cells: list[tuple[int, int]] = []
    goals = []
    for i, row in enumerate(rows):
        for j, ch in enumerate(row):
            if ch not in "#.G":
                raise ValueError(
                    f"layout[{i}][{j}] = {ch!r}: use '#' for wall, '.' for free, 'G' for goal"
                )
            if ch != "#":
                if i in (0, len(rows) - 1) or j in (0, len(row) - 1):
                    raise ValueError(
                        f"layout cell ({i}, {j}) is free but on the border: surround the "
                        "grid with walls '#'"
                    )
                if ch == "G":
                    goals.append(len(cells))
                cells.append((i, j))
    if len(goals) != 1:
        raise ValueError(f"layout must have exactly one goal 'G', found {len(goals)}")
    if len(cells) < 2:
        raise ValueError("layout needs at least one free cell besides the goal")
    return rows, cells, goals[0]


def gridworld(
    slip: float = 0.1,
    *,
    layout: Sequence[str] = FOUR_ROOMS,
    deterministic_rewards: bool = False,
    name: str = "gridworld",
) -> GridWorldMDP:
    """The four-room grid world (or any ``layout``) with slip probability ``slip``.

    ``slip`` must lie in ``[0, 1/3]``: the intended move has probability ``1 - 3 slip``.
    Rewards are 1 at the goal and 0 elsewhere, so Bernoulli draws equal the means.
    """
    if not 0.0 <= slip <= 1.0 / 3.0:
        raise ValueError(f"slip = {slip!r} must lie in [0, 1/3] (intended move w.p. 1 - 3 slip)")
    rows, cells, goal = _parse(layout)
    index = {cell: s for s, cell in enumerate(cells)}
    n = len(cells)

    def target(s: int, move: int) -> int:
        i, j = cells[s]
        di, dj = _MOVES[move]
        return index.get((i + di, j + dj), s)

    p = np.zeros((n, 4, n))
    for s in range(n):
        if s == goal:
            continue
        for a in range(4):
            p[s, a, target(s, a)] += 1.0 - 3.0 * slip
            for b in _PERPENDICULAR[a]:
                p[s, a, target(s, b)] += slip
            p[s, a, s] += slip
    restart = np.full(n, 1.0 / (n - 1))
    restart[goal] = 0.0
    p[goal, :, :] = restart
    r = np.zeros((n, 4))
    r[goal, :] = 1.0
    return GridWorldMDP(
        p,
        r,
        restart,
        deterministic_rewards=deterministic_rewards,
        name=name,
        state_names=tuple(f"({i},{j})" for i, j in cells),
        action_names=ACTIONS,
        layout=rows,
        cells=tuple(cells),
        goal=goal,
    )
