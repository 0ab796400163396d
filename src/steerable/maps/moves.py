"""The rule of a move on a grid, written once: the moves, what each costs, and where a move from a cell leads.

Positions are ``(x, y)``, x the column and y the row (0 at the top). A move from ``(x, y)``:

- that leaves the grid stays where it was and says so (``left``);
- into a wall stays put, and so does a diagonal that would cut a corner (a wall on either cell beside it);
- else lands on the cell it points to, and costs its length (`move_cost`: 1 straight, sqrt 2 diagonal) times
  the cost of the cell entered, where cells have costs (1 each where they have none).

`step_on` is that rule, compiled and callable from Python (``step_on.py_func``) alike: `GridMap.step` (and so
the envs and the tabulated task), the walk on the true walls, the explorer and the effects of the ground
(`steerable.planning.effects`, which add slip, hazards and one-way cells on top of it) read it. The compiled
searches (A*, Dijkstra, BFS, the weighted ones) keep the rule inlined by hand in their inner loops, over flat
cells, since a shared helper measured slower there; ``tests/planning/test_move_rule.py`` holds every one of
them equal to `step_on` on every move of random worlds.
"""

from __future__ import annotations

import math

import numba
import numpy as np

MOVES: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))
"""(dx, dy) of the four moves (up, down, left, right), indexed by action."""

MOVES_8: tuple[tuple[int, int], ...] = (*MOVES, (-1, -1), (1, -1), (-1, 1), (1, 1))
"""The eight moves of the Moving AI benchmark: the four of `MOVES` (same indices), then up-left, up-right,
down-left, down-right. A diagonal costs sqrt 2 and may not cut a corner: both cells beside it must be free."""

DIAGONAL_COST = math.sqrt(2.0)

MOVE_DX = np.array([dx for dx, _ in MOVES_8], dtype=np.int64)
"""Each move's dx, by `MOVES_8` index (what compiled code reads)."""
MOVE_DY = np.array([dy for _, dy in MOVES_8], dtype=np.int64)
"""Each move's dy, by `MOVES_8` index."""


def move_cost(action: int) -> float:
    """1 for the four straight moves, sqrt 2 for a diagonal."""
    return 1.0 if action < 4 else DIAGONAL_COST


@numba.njit(cache=True, inline="always")
def step_on(walls: np.ndarray, x: int, y: int, dx: int, dy: int) -> tuple[int, int, bool]:  # pragma: no cover
    """The move ``(dx, dy)`` from ``(x, y)`` on the wall mask (height, width; True a wall): the position after
    it, and whether it left the grid (the position then stays, as it does into a wall or across a corner)."""
    height, width = walls.shape
    nx, ny = x + dx, y + dy
    if nx < 0 or nx >= width or ny < 0 or ny >= height:
        return x, y, True
    if walls[ny, nx] or (dx != 0 and dy != 0 and (walls[y, nx] or walls[ny, x])):
        return x, y, False
    return nx, ny, False
