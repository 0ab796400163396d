"""Moves played on the true walls in compiled code: a controller's planned moves, executed by the test
protocol without a Python call a step (`steerable.evaluation.protocol`).

Each move follows the rule of a move (`steerable.maps.moves.step_on`, which `GridMap.step` reads): off the
grid ends the walk where it stood, a wall or a cut corner (a diagonal with a wall beside it) stays put, anything
else moves. The walk stops after the first move that
leaves the grid, stays put, or lands on one of the ``stops`` (cells where the protocol has something to do:
a sub-goal not yet reached, the target).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from steerable.maps.grid_map import Pos
from steerable.maps.moves import MOVE_DX, MOVE_DY
from steerable.maps.moves import step_on as step_on


@numba.njit(cache=True, nogil=True)
def _play(
    walls: np.ndarray, x: int, y: int, actions: np.ndarray, stops: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> tuple[np.ndarray, bool]:  # pragma: no cover  (compiled)
    cells = np.empty((len(actions), 2), dtype=np.int64)
    for i in range(len(actions)):
        nx, ny, left = step_on(walls, x, y, dx[actions[i]], dy[actions[i]])
        cells[i, 0], cells[i, 1] = nx, ny
        if left or (nx == x and ny == y):
            return cells[: i + 1], left
        x, y = nx, ny
        for k in range(len(stops)):
            if stops[k, 0] == x and stops[k, 1] == y:
                return cells[: i + 1], False
    return cells, False


def play_moves(walls: np.ndarray, start: Pos, actions: np.ndarray, stops: Sequence[Pos]) -> tuple[list[Pos], bool]:
    """Play ``actions`` (indices of `MOVES_8`) from ``start`` on the wall mask (H, W) until one leaves the grid,
    stays put or lands on a stop. Returns the position after each move played, and whether the last left the
    grid."""
    stop_cells = np.array(stops, dtype=np.int64).reshape(-1, 2)
    played, left = _play(walls, start[0], start[1], np.asarray(actions, dtype=np.int64), stop_cells, MOVE_DX, MOVE_DY)
    return [(x, y) for x, y in played.tolist()], bool(left)
