"""A* and Dijkstra on boolean grids with 4 or 8 moves, compiled: the exact planner for real maps (Moving AI
sizes, 2048 x 2048 and beyond) and the yardstick that evaluations measure by. This module is their Python face:
it checks the input, takes this thread's workspace and calls the kernels (`steerable.planning.astar_kernels`
for A*, `steerable.planning.dijkstra` for `cost_field`), whose moves follow the rule of a move
(`steerable.maps.moves`). Given ``costs`` (one a cell), `astar_path` and `cost_field` hand over to the weighted
kernels (`steerable.planning.weighted`: a move costs its length times the cost of the cell it enters); without,
the unit-cost kernels answer. `PathResult` lives there too.

Positions are ``(x, y)``: x the column, y the row (0 at the top), as in `steerable.maps.grid_map`. Moves are
`MOVES` (4, each costing 1) or `MOVES_8` (8, in that order): a diagonal costs sqrt 2 and may not cut a
corner, so it needs both cells beside it passable, as in the Moving AI benchmark. A* is optimal (Manhattan h
for 4 moves, octile for 8); among equal f it expands the cell added last. A cost is summed from whole counts
of straight and diagonal moves (`steerable.planning.move_counts`), so `cost_field` and `astar_path` give the
same float for the same pair.

The kernels are compiled by numba with ``cache=True`` (the first calls in a fresh environment, A* with 4 and 8
moves and Dijkstra, compile for about 6 s on a 2-core machine and write the machine code to numba's cache; later
processes load it in about 0.2 s) and ``nogil``, so threads search at once, each in its own workspace
(`steerable.planning.workspace`).

Memory, per cell of the map (nothing holds a cells x cells table), in the workspace that each thread keeps
between queries, sized for the largest map it has searched: about 37 bytes a cell for A* with 8 moves and 25
with 4 (up to 61 and 33 with the open lists' rows doubled), counting the caller's ``passable`` (1 byte; copied
only if it is not a C-ordered bool array) or the move model packed one byte a cell (`pack_moves`): 155 MB for
2048 x 2048 at 8 moves, of which a query writes only what it reaches. `cost_field` keeps int64 counts a cell (8
bytes, shared with 8-move A*) and the heap's rows (12 bytes each, about one a cell reached), and returns a
float64 answer (8 bytes).
"""

from __future__ import annotations

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Pos
from steerable.planning.astar_kernels import FULL, astar4, astar8
from steerable.planning.dijkstra import fill_costs
from steerable.planning.weighted import PathResult, weighted_cost_field, weighted_path
from steerable.planning.workspace import thread_workspace


def _checked_grid(passable: np.ndarray, moves: int) -> np.ndarray:
    """``passable`` as a C-ordered 2-D bool array (no copy when it is one already)."""
    if moves not in (4, 8):
        raise InputError(f"moves are 4 or 8, got {moves}")
    grid = np.asarray(passable)
    if grid.ndim != 2 or grid.size == 0:
        raise InputError(f"a passable grid is a non-empty (height, width) array, got shape {grid.shape}")
    if grid.size >= 2**31:
        raise InputError(f"a grid has fewer than 2**31 cells, got {grid.size}")
    return np.ascontiguousarray(grid, dtype=bool)


def _checked_cell(grid: np.ndarray, pos: Pos, label: str) -> int:
    """The cell number ``y * width + x`` of a free position."""
    height, width = grid.shape
    x, y = int(pos[0]), int(pos[1])
    if not (0 <= x < width and 0 <= y < height) or not grid[y, x]:
        raise InputError(f"the {label} {[x, y]} is off the map or on a wall")
    return y * width + x


def astar_path(
    passable: np.ndarray, start: Pos, goal: Pos, *, moves: int = 8, costs: np.ndarray | None = None
) -> PathResult:
    """A shortest path from ``start`` to ``goal`` (``(x, y)``) over ``passable`` (height, width; True free).

    ``moves`` is 4 (`MOVES`, cost 1) or 8 (`MOVES_8`: diagonals cost sqrt 2, no corner cutting). Raises
    `InputError` for a start or goal off the map or on a wall; no path is an answer (``cost`` inf). With
    ``costs`` (height, width), the least-cost path under their rule (`steerable.planning.weighted.weighted_path`).
    """
    if costs is not None:
        return weighted_path(passable, costs, start, goal, moves=moves)
    grid = _checked_grid(passable, moves)
    height, width = grid.shape
    start_cell = _checked_cell(grid, start, "start")
    goal_cell = _checked_cell(grid, goal, "goal")
    return _search(grid.reshape(-1), _NO_MODEL, width, height, start_cell, goal_cell, moves)


def _search(
    free: np.ndarray, model: np.ndarray, width: int, height: int, start: int, goal: int, moves: int
) -> PathResult:
    """One A* search on this thread's workspace: over ``free`` cells, or over ``model``'s moves if it has any."""
    work = thread_workspace(width * height)
    while True:
        if moves == 4:
            cost, path, expanded = astar4(
                free, model, width, height, start, goal, work.nodes, work.take_base4(), work.heads, work.entries4
            )
        else:
            cost, path, expanded = astar8(
                free,
                model,
                width,
                height,
                start,
                goal,
                work.stamps,
                work.counts,
                work.take_base(),
                work.ring,
                work.entries8,
                work.band_f,
                work.band_top,
            )
        if expanded != FULL:
            return PathResult(float(cost), path, int(expanded))
        work.grow(moves)


_NO_MODEL = np.zeros(0, dtype=np.uint8)
"""No learned move model: moves are read off the passable grid."""


def pack_moves(open_moves: np.ndarray) -> np.ndarray:
    """A move model (M, height, width) bool as one byte a cell (height, width) uint8: bit m says move m leaves
    the cell. What `astar_path_over` searches: one load a cell expanded, not M."""
    model = np.asarray(open_moves, dtype=bool)
    if model.ndim != 3 or model.shape[0] not in (4, 8) or model.shape[1] * model.shape[2] == 0:
        raise InputError(f"a move model is (4 or 8, height, width), got shape {model.shape}")
    packed = np.zeros(model.shape[1:], dtype=np.uint8)
    for move in range(model.shape[0]):
        packed |= model[move].astype(np.uint8) << move
    return packed


def astar_path_over(open_moves: np.ndarray, start: Pos, goal: Pos, *, num_moves: int | None = None) -> PathResult:
    """A shortest path over a move model: ``open_moves`` (M, height, width) bool says which of the M (4 or 8)
    moves leave each cell, where the rest bump; or the same packed by `pack_moves` (height, width) uint8, with
    ``num_moves``. This is what a map-conditioned run plans on: the moves its network believes open
    (`steerable.subgoals.maps_net`), not the true walls. Costs and order as `astar_path`'s; start and goal
    need only be on the map."""
    if np.asarray(open_moves).ndim == 3:
        packed, num_moves = pack_moves(open_moves), np.asarray(open_moves).shape[0]
    else:
        packed = np.ascontiguousarray(open_moves, dtype=np.uint8)
        if packed.ndim != 2 or packed.size == 0 or num_moves not in (4, 8):
            raise InputError(f"a packed move model is (height, width) with num_moves 4 or 8, got {packed.shape}")
    height, width = packed.shape
    cells = []
    for label, pos in (("start", start), ("goal", goal)):
        x, y = int(pos[0]), int(pos[1])
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"the {label} {[x, y]} is off the {width} x {height} map")
        cells.append(y * width + x)
    return _search(np.ones(0, dtype=bool), packed.reshape(-1), width, height, cells[0], cells[1], num_moves)


def cost_field(passable: np.ndarray, goal: Pos, *, moves: int = 8, costs: np.ndarray | None = None) -> np.ndarray:
    """Costs from every cell to ``goal`` (Dijkstra), shape (height, width) float64, inf where no path reaches.

    Moves are symmetric (a diagonal's corner rule reads the same two cells both ways), so this is also the
    cost from ``goal`` to every cell, and equal to `astar_path`'s cost as a float. Same ``moves`` and
    errors as `astar_path`. With ``costs``, the least cost from every cell to ``goal`` under their rule, which
    is not the cost from ``goal`` (`steerable.planning.weighted.weighted_cost_field`).
    """
    if costs is not None:
        return weighted_cost_field(passable, costs, goal, moves=moves)
    grid = _checked_grid(passable, moves)
    height, width = grid.shape
    goal_cell = _checked_cell(grid, goal, "goal")
    dist = np.full(grid.size, np.inf)
    work = thread_workspace(grid.size)
    work.heap_f, work.heap_cell = fill_costs(
        grid.reshape(-1), width, height, goal_cell, moves, dist, work.counts, work.heap_f, work.heap_cell
    )
    return dist.reshape(height, width)
