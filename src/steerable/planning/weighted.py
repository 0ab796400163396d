"""A* and Dijkstra on grids whose cells have costs, compiled beside the unit-cost kernels
(`steerable.planning.astar_kernels`, `steerable.planning.dijkstra`), and `PathResult`, every A*'s answer.

The cost rule: a move costs its length (1 straight, sqrt 2 diagonal) times the cost of the cell it enters; the
start cell is never paid. Costs are positive finite floats on passable cells (below 1 allowed); a wall's value
is never read. Because the cell entered pays, the cost from a to b is in general not the cost from b to a. Moves
are `steerable.maps.grid_map.MOVES` (4) or `MOVES_8` (8); a diagonal may not cut a corner (both cells beside it
passable), as in the unit-cost A*. Positions are ``(x, y)``, cells ``y * width + x``.

`weighted_path` is A* with h = Manhattan (4 moves) or octile (8) distance times the least cost of a passable
cell: every move costs at least its length times that, so h is admissible and consistent and the path optimal
even where costs fall below 1. `weighted_cost_field` is Dijkstra backwards from the goal: the cost from every
cell to it. Costs are float sums taken in path order, so A* (forwards) and the field (backwards) agree to
rounding, and `weighted_path_cost` of A*'s path gives A*'s cost exactly.

Moves follow the rule of a move (`steerable.maps.moves`), inlined by hand in each search (a shared helper
measured slower; ``tests/planning/test_move_rule.py`` holds them to the rule). Both search on the planners' heap
(`steerable.planning.heap`), stale entries skipped. Memory, per cell of the largest map a thread has searched,
kept between queries in its workspace (`steerable.planning.workspace`): an int32 stamp, a float64 g and an
int32 parent (16 bytes; a search stamps its cells from its own base, so a query neither allocates nor clears,
and writes only what it reaches); the heap's rows, 12 bytes each, from 65,536 and doubled inside a search that
runs out. The field returns a float64 answer (8 bytes a cell). Each query also
reads every cell once to find the least cost and refuse bad ones (0.6 ms on a million cells), as pyastar2d's
wrapper does to check its weights. The kernels compile on their first calls in a fresh environment (``cache=True``
keeps the machine code for later processes) and release the GIL (``nogil``): threads search at once, each in its
own workspace.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Pos
from steerable.planning.heap import grown, pop, sift_up
from steerable.planning.move_counts import MOVE_DX, MOVE_DY, SQRT2
from steerable.planning.workspace import thread_workspace


class PathResult(NamedTuple):
    """One query's answer."""

    cost: float
    """Sum of the moves' costs; ``math.inf`` when no path joins start and goal."""
    path: np.ndarray
    """(N, 2) int64 ``[x, y]`` cells from start to goal, both included; (0, 2) when there is no path."""
    expanded: int
    """Cells expanded (closed, their neighbours offered), the start and the goal included."""


@numba.njit(cache=True, inline="always")
def _move_tables(width: int) -> tuple[np.ndarray, np.ndarray]:
    """Each move's offset in cells and its length."""
    offsets = np.empty(8, dtype=np.int64)
    lengths = np.empty(8, dtype=np.float64)
    for move in range(8):
        offsets[move] = MOVE_DY[move] * width + MOVE_DX[move]
        lengths[move] = 1.0 if move < 4 else SQRT2
    return offsets, lengths


@numba.njit(cache=True, inline="always")
def _h(x: int, y: int, goal_x: int, goal_y: int, num_moves: int, least: float) -> float:
    """Manhattan (4 moves) or octile (8) distance to the goal times the least cost."""
    dx, dy = abs(x - goal_x), abs(y - goal_y)
    if num_moves == 4:
        return least * (dx + dy)
    return least * (abs(dx - dy) + SQRT2 * min(dx, dy))


@numba.njit(cache=True, nogil=True)
def _astar(
    free: np.ndarray,
    costs: np.ndarray,
    width: int,
    height: int,
    start: int,
    goal: int,
    num_moves: int,
    least: float,
    stamps: np.ndarray,
    g: np.ndarray,
    parents: np.ndarray,
    base: int,
    heap_f: np.ndarray,
    heap_cell: np.ndarray,
) -> tuple[float, np.ndarray, int, np.ndarray, np.ndarray]:
    """A* from ``start`` to ``goal``: (cost, path (N, 2) of [x, y], expanded, and the heap's arrays, grown if
    the search needed more rows). A stamp below ``base`` is a cell not reached, ``base`` open (its g and
    parent set), ``base + 1`` closed."""
    closed = base + 1
    goal_x, goal_y = goal % width, goal // width
    offsets, lengths = _move_tables(width)
    stamps[start] = base
    g[start] = 0.0
    parents[start] = start
    sift_up(0, _h(start % width, start // width, goal_x, goal_y, num_moves, least), start, heap_f, heap_cell)
    size = 1
    expanded = 0
    found = False
    while size > 0:
        cell = pop(heap_f, heap_cell, size)
        size -= 1
        if stamps[cell] == closed:
            continue  # stale: its cost improved after this entry was pushed
        stamps[cell] = closed
        expanded += 1
        if cell == goal:
            found = True
            break
        y = cell // width
        x = cell - y * width
        here = g[cell]
        for move in range(num_moves):  # the rule of a move (`entered`), inlined by hand: it measured faster
            dx, dy = MOVE_DX[move], MOVE_DY[move]
            nx, ny = x + dx, y + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nxt = cell + offsets[move]
            if not free[nxt]:
                continue
            stamp = stamps[nxt]
            if stamp == closed:
                continue
            if move >= 4 and not (free[cell + dx] and free[cell + dy * width]):
                continue
            new_g = here + lengths[move] * costs[nxt]
            if stamp == base and new_g >= g[nxt]:
                continue
            stamps[nxt] = base
            g[nxt] = new_g
            parents[nxt] = cell
            if size == heap_f.shape[0]:
                heap_f, heap_cell = grown(heap_f), grown(heap_cell)
            f = new_g + _h(nx, ny, goal_x, goal_y, num_moves, least)
            sift_up(size, f, nxt, heap_f, heap_cell)
            size += 1
    if not found:
        return math.inf, np.empty((0, 2), dtype=np.int64), expanded, heap_f, heap_cell
    steps = 1
    cell = goal
    while cell != start:
        cell = parents[cell]
        steps += 1
    path = np.empty((steps, 2), dtype=np.int64)
    cell = goal
    for k in range(steps - 1, -1, -1):
        path[k, 0] = cell % width
        path[k, 1] = cell // width
        cell = parents[cell]
    return g[goal], path, expanded, heap_f, heap_cell


@numba.njit(cache=True, nogil=True)
def _fill_to_goal(
    free: np.ndarray,
    costs: np.ndarray,
    width: int,
    height: int,
    goal: int,
    num_moves: int,
    dist: np.ndarray,
    heap_f: np.ndarray,
    heap_cell: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Fill ``dist`` (flat, all inf on entry) with the costs from every cell to ``goal``: Dijkstra over the
    moves reversed, a predecessor p of a cell u paying the move's length times ``costs[u]``. Returns the heap's
    arrays, grown if it needed more rows."""
    offsets, lengths = _move_tables(width)
    dist[goal] = 0.0
    sift_up(0, 0.0, goal, heap_f, heap_cell)
    size = 1
    while size > 0:
        here = heap_f[0]
        cell = pop(heap_f, heap_cell, size)
        size -= 1
        if here > dist[cell]:
            continue  # stale
        y = cell // width
        x = cell - y * width
        paid = costs[cell]
        for move in range(num_moves):  # the rule of a move, inlined by hand as in `_astar`
            dx, dy = MOVE_DX[move], MOVE_DY[move]
            px, py = x + dx, y + dy
            if px < 0 or px >= width or py < 0 or py >= height:
                continue
            prev = cell + offsets[move]
            if not free[prev]:
                continue
            if move >= 4 and not (free[cell + dx] and free[cell + dy * width]):
                continue  # the two cells beside a diagonal are the same both ways
            new_d = here + lengths[move] * paid
            if new_d >= dist[prev]:
                continue
            dist[prev] = new_d
            if size == heap_f.shape[0]:
                heap_f, heap_cell = grown(heap_f), grown(heap_cell)
            sift_up(size, new_d, prev, heap_f, heap_cell)
            size += 1
    return heap_f, heap_cell


_INF_BITS = int(np.array(np.inf).view(np.int64))
"""inf's bits as an int64: a float64's bits read as an int64 lie in (0, `_INF_BITS`) exactly when it is positive
and finite, and order such floats as the floats order."""


@numba.njit(cache=True, nogil=True)
def _least_cost_bits(free: np.ndarray, bits: np.ndarray) -> tuple[int, bool]:
    """The least bits (the least cost, read as int64) over the passable cells, and whether any passable cell's
    cost is not positive and finite. Integer compares and selects only, so the loop vectorises (it runs on
    every query: 0.7 ms on a million cells, where the same in floats with branches took 3.3 ms)."""
    least = _INF_BITS
    bad = False
    for cell in range(free.shape[0]):
        here = bits[cell] if free[cell] else 1
        bad |= (here <= 0) | (here >= _INF_BITS)
        least = min(least, bits[cell] if free[cell] else _INF_BITS)
    return least, bad


def _checked(passable: np.ndarray, costs: np.ndarray, moves: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``passable`` as a C-ordered bool grid and ``costs`` as C-ordered float64 (no copies when they are),
    and the least cost of a passable cell; `InputError` for a bad shape or a bad cost."""
    if moves not in (4, 8):
        raise InputError(f"moves are 4 or 8, got {moves}")
    grid = np.asarray(passable)
    if grid.ndim != 2 or grid.size == 0:
        raise InputError(f"a passable grid is a non-empty (height, width) array, got shape {grid.shape}")
    if grid.size >= 2**31:
        raise InputError(f"a grid has fewer than 2**31 cells, got {grid.size}")
    grid = np.ascontiguousarray(grid, dtype=bool)
    cell_costs = np.ascontiguousarray(costs, dtype=np.float64)
    if cell_costs.shape != grid.shape:
        raise InputError(f"costs have the passable grid's shape {grid.shape}, got {cell_costs.shape}")
    least_bits, bad = _least_cost_bits(grid.reshape(-1), cell_costs.reshape(-1).view(np.int64))
    if bad:
        y, x = np.argwhere(grid & ~((cell_costs > 0) & (cell_costs < np.inf)))[0]
        raise InputError(f"a passable cell's cost is positive and finite, got {cell_costs[y, x]} at {[int(x), int(y)]}")
    least = float(np.int64(least_bits).view(np.float64))
    return grid, cell_costs, least


def _checked_cell(grid: np.ndarray, pos: Pos, label: str) -> int:
    """The cell number ``y * width + x`` of a free position."""
    height, width = grid.shape
    x, y = int(pos[0]), int(pos[1])
    if not (0 <= x < width and 0 <= y < height) or not grid[y, x]:
        raise InputError(f"the {label} {[x, y]} is off the map or on a wall")
    return y * width + x


def weighted_path(passable: np.ndarray, costs: np.ndarray, start: Pos, goal: Pos, *, moves: int = 8) -> PathResult:
    """A least-cost path from ``start`` to ``goal`` (``(x, y)``) over ``passable`` (height, width; True free)
    with ``costs`` (height, width) on the cells, under the module's rule. ``moves`` is 4 or 8. Raises
    `InputError` for a start or goal off the map or on a wall, or a passable cell's cost not positive and
    finite; no path is an answer (``cost`` inf)."""
    grid, cell_costs, least = _checked(passable, costs, moves)
    height, width = grid.shape
    start_cell = _checked_cell(grid, start, "start")
    goal_cell = _checked_cell(grid, goal, "goal")
    work = thread_workspace(grid.size)
    cost, path, expanded, work.heap_f, work.heap_cell = _astar(
        grid.reshape(-1),
        cell_costs.reshape(-1),
        width,
        height,
        start_cell,
        goal_cell,
        moves,
        least,
        work.stamps,
        work.g,
        work.parents,
        work.take_base(),
        work.heap_f,
        work.heap_cell,
    )
    return PathResult(float(cost), path, int(expanded))


def weighted_cost_field(passable: np.ndarray, costs: np.ndarray, goal: Pos, *, moves: int = 8) -> np.ndarray:
    """The least cost from every cell to ``goal`` (height, width) float64, inf where no path reaches (walls
    too); its value at a start is `weighted_path`'s cost to rounding. Same arguments and errors."""
    grid, cell_costs, _ = _checked(passable, costs, moves)
    height, width = grid.shape
    goal_cell = _checked_cell(grid, goal, "goal")
    dist = np.full(grid.size, np.inf)
    work = thread_workspace(grid.size)
    work.heap_f, work.heap_cell = _fill_to_goal(
        grid.reshape(-1), cell_costs.reshape(-1), width, height, goal_cell, moves, dist, work.heap_f, work.heap_cell
    )
    return dist.reshape(height, width)


def weighted_path_cost(costs: np.ndarray, path: np.ndarray) -> float:
    """The cost of ``path`` ((N, 2) ``[x, y]``, each step one of the 8 moves) under the module's rule: the sum,
    in path order, of each step's length times the cost of the cell it enters. 0 for one cell, inf for none
    (no path). Neither walls nor corners are checked: only the costs are given. `InputError` for a step that
    is not a single move or a cell off the costs' map."""
    cells = np.asarray(path)
    if cells.ndim != 2 or cells.shape[1] != 2:
        raise InputError(f"a path is (N, 2) [x, y] cells, got shape {cells.shape}")
    if len(cells) == 0:
        return math.inf
    grid = np.asarray(costs, dtype=np.float64)
    height, width = grid.shape
    xs, ys = cells[:, 0].astype(np.int64), cells[:, 1].astype(np.int64)
    off = (xs < 0) | (xs >= width) | (ys < 0) | (ys >= height)
    if off.any():
        k = int(np.argmax(off))
        raise InputError(f"the path's cell {[int(xs[k]), int(ys[k])]} is off the {width} x {height} map")
    dx, dy = np.abs(np.diff(xs)), np.abs(np.diff(ys))
    bad = (dx > 1) | (dy > 1) | ((dx == 0) & (dy == 0))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"the path's step {k} from {[int(xs[k]), int(ys[k])]} is not a single move")
    total = 0.0
    for k in range(1, len(cells)):
        length = SQRT2 if dx[k - 1] and dy[k - 1] else 1.0
        total += length * float(grid[ys[k], xs[k]])
    return total
