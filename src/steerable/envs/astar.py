"""Compiled A* and Dijkstra on boolean grids with 4 or 8 moves: the exact planner for real maps (Moving AI
sizes, 2048 x 2048 and beyond) and the yardstick that evaluations measure by.

Positions are ``(x, y)``: x the column, y the row (0 at the top), as in `steerable.envs.maps`. Moves are
`MOVES` (4, each costing 1) or `MOVES_8` (8, in that order): a diagonal costs sqrt 2 and may not cut a
corner, so it needs both cells beside it passable, as in the Moving AI benchmark.

The search loops are compiled with numba (``cache=True``: the first call in a fresh environment compiles
for about two seconds and writes the machine code to numba's cache; later processes load it in about 0.15 s;
``nogil``, so threads search at once, each in its own workspace). The open list is a binary heap over one
flat array with decrease-key, so a cell is on it at most once. Heuristics: Manhattan for 4 moves, octile for
8; both are admissible and consistent, so no cell is expanded twice and a cell's cost is final when it is
expanded. Ties on f go to the larger g (the cell nearer the goal), which on open ground keeps the search on
one path: 211 cells expanded for a 211-cell path across an empty 512 x 512 map. A new neighbour whose f
equals its cell's is expanded next without the heap (f never falls below its cell's, so it is a least one).

A cost is kept as whole counts of straight and diagonal moves and read as ``straight + sqrt 2 * diagonal``
in float64, so that equal costs are equal floats whatever order their moves were added in (float sums of
1 and sqrt 2 are not: summed, the ties above break at random and the empty map expands 7,000 cells), and
`distance_field` and `shortest_path` give the same float for the same pair.

Memory, per cell of the map (nothing holds a cells x cells table), in a workspace that each thread keeps
between queries, sized for the largest map it has searched, so that a query neither allocates nor clears
(first touches of fresh pages cost a fault each: about half a query's time on a 1491 x 656 map):

- the cell's state: int64 search stamp (open at a heap position, closed, or not reached in this search) and
  int64 move counts, side by side (16 bytes);
- the open list: float64 f, g and cell (24 bytes, for cells on it only; at most one entry a cell), or with 4
  moves the bucket queue's lists: int32 previous and next a cell, and an int32 head a bucket (12 bytes);
- the caller's ``passable`` (1 byte; copied only if it is not a C-ordered bool array).

That is at most 53 bytes a cell, 222 MB for 2048 x 2048, of which a query writes only what it reaches (the
workspace keeps what its queries touched); `distance_field` adds its float64 answer (8 bytes a cell).
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numba
import numpy as np

from steerable.envs.maps import MOVES_8, Pos
from steerable.errors import InputError

SQRT2 = math.sqrt(2.0)

_MOVE_DX = np.array([dx for dx, _ in MOVES_8], dtype=np.int64)
_MOVE_DY = np.array([dy for _, dy in MOVES_8], dtype=np.int64)

# A cost's move counts packed in one int64: straight moves in the high 32 bits, diagonal ones in the low.
_STRAIGHT = 1 << 32
_DIAGONAL = 1
_LOW = (1 << 32) - 1

# Columns of the workspace's cell table and heap.
_STAMP, _COUNTS = 0, 1
_F, _G, _CELL = 0, 1, 2


class PathResult(NamedTuple):
    """One query's answer."""

    cost: float
    """Sum of the moves' costs; ``math.inf`` when no path joins start and goal."""
    path: np.ndarray
    """(N, 2) int64 ``[x, y]`` cells from start to goal, both included; (0, 2) when there is no path."""
    expanded: int
    """Cells expanded (closed, their neighbours offered), the start and the goal included."""


@numba.njit(cache=True, inline="always")
def _cost(counts: int) -> float:
    """The float cost of packed move counts."""
    return (counts >> 32) + SQRT2 * (counts & _LOW)


@numba.njit(cache=True, inline="always")
def _f_cost(counts: int, x: int, y: int, goal_x: int, goal_y: int, octile: bool) -> float:
    """g + h from whole counts, so that equal sums give equal floats. h is Manhattan, or octile: ``|dx - dy|``
    straight and ``min(dx, dy)`` diagonal moves."""
    dx, dy = abs(x - goal_x), abs(y - goal_y)
    if octile:
        return ((counts >> 32) + abs(dx - dy)) + SQRT2 * ((counts & _LOW) + min(dx, dy))
    return float((counts >> 32) + dx + dy)


@numba.njit(cache=True, inline="always")
def _before(f_a: float, g_a: float, f_b: float, g_b: float) -> bool:
    """Heap order: smaller f first, then larger g."""
    return f_a < f_b or (f_a == f_b and g_a > g_b)


@numba.njit(cache=True, inline="always")
def _sift_up(pos: int, f: float, g: float, cell: int, heap: np.ndarray, table: np.ndarray, base: int) -> None:
    """Place ``(f, g, cell)`` at heap position ``pos`` or above; a cell's stamp is ``base`` + its position + 1."""
    while pos > 0:
        parent = (pos - 1) >> 1
        if not _before(f, g, heap[parent, _F], heap[parent, _G]):
            break
        heap[pos, _F] = heap[parent, _F]
        heap[pos, _G] = heap[parent, _G]
        heap[pos, _CELL] = heap[parent, _CELL]
        table[int(heap[pos, _CELL]), _STAMP] = base + pos + 1
        pos = parent
    heap[pos, _F] = f
    heap[pos, _G] = g
    heap[pos, _CELL] = cell
    table[cell, _STAMP] = base + pos + 1


@numba.njit(cache=True, inline="always")
def _pop(heap: np.ndarray, table: np.ndarray, base: int, size: int) -> int:
    """Remove the first cell of a heap of ``size`` > 0, stamp it closed (``base``) and return it.

    The hole that it leaves goes down to a leaf by the lesser child (one comparison a level), and the last
    entry fills it from there upwards: it belongs near the bottom, so this compares less than sifting it down.
    """
    top = int(heap[0, _CELL])
    table[top, _STAMP] = base
    size -= 1
    if size == 0:
        return top
    pos = 0
    child = 1
    while child < size:
        if child + 1 < size and _before(heap[child + 1, _F], heap[child + 1, _G], heap[child, _F], heap[child, _G]):
            child += 1
        heap[pos, _F] = heap[child, _F]
        heap[pos, _G] = heap[child, _G]
        heap[pos, _CELL] = heap[child, _CELL]
        table[int(heap[pos, _CELL]), _STAMP] = base + pos + 1
        pos = child
        child = 2 * pos + 1
    _sift_up(pos, heap[size, _F], heap[size, _G], int(heap[size, _CELL]), heap, table, base)
    return top


@numba.njit(cache=True, inline="always")
def _opens(
    free: np.ndarray, open_moves: np.ndarray, cell: int, nxt: int, move: int, dx: int, dy: int, width: int
) -> bool:
    """Whether ``move`` takes ``cell`` to ``nxt`` (on the map): as ``open_moves`` says where it is given (a
    learned move model), else by ``free`` and the corner rule."""
    if open_moves.shape[0] > 0:
        return open_moves[move, cell]
    if not free[nxt]:
        return False
    if dx != 0 and dy != 0:
        return free[cell + dx] and free[cell + dy * width]  # a diagonal may not cut a corner
    return True


@numba.njit(cache=True, inline="always")
def _step_to(
    free: np.ndarray,
    open_moves: np.ndarray,
    cell: int,
    x: int,
    y: int,
    move: int,
    move_dx: np.ndarray,
    move_dy: np.ndarray,
    width: int,
    height: int,
) -> int:
    """The cell that ``move`` takes ``cell`` (at ``x``, ``y``) to, or -1: off the map, or a move that bumps."""
    dx, dy = move_dx[move], move_dy[move]
    nx, ny = x + dx, y + dy
    if nx < 0 or nx >= width or ny < 0 or ny >= height:
        return -1
    nxt = cell + dy * width + dx
    if not _opens(free, open_moves, cell, nxt, move, dx, dy, width):
        return -1
    return nxt


@numba.njit(cache=True, nogil=True)
def _astar(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    start: int,
    goal: int,
    num_moves: int,
    move_dx: np.ndarray,
    move_dy: np.ndarray,
    table: np.ndarray,
    base: int,
    heap: np.ndarray,
) -> tuple[float, np.ndarray, int]:
    """A* from cell ``start`` to cell ``goal`` (numbered ``y * width + x``) over the flat bool ``free``.

    ``table[c]`` is cell c's (stamp, packed move counts). Stamps count from ``base``, which is larger than every
    stamp on entry: below ``base`` not reached in this search, ``base`` closed, ``base + k + 1`` on the heap at
    k; counts are read only where the stamp says reached. Returns (cost, path (N, 2) of [x, y], expanded).
    """
    octile = num_moves == 8
    goal_x, goal_y = goal % width, goal // width
    table[start, _COUNTS] = 0
    size = 1
    _sift_up(0, _f_cost(0, start % width, start // width, goal_x, goal_y, octile), 0.0, start, heap, table, base)
    expanded = 0
    found = False
    bypass = -1  # a cell to expand next without the heap
    while True:
        if bypass >= 0:
            cell, bypass = bypass, -1
        elif size > 0:
            cell = _pop(heap, table, base, size)
            size -= 1
        else:
            break
        expanded += 1
        if cell == goal:
            found = True
            break
        y = cell // width
        x = cell - y * width
        here = table[cell, _COUNTS]
        f_here = _f_cost(here, x, y, goal_x, goal_y, octile)
        for move in range(num_moves):
            nxt = _step_to(free, open_moves, cell, x, y, move, move_dx, move_dy, width, height)
            if nxt < 0:
                continue
            stamp = table[nxt, _STAMP]
            if stamp == base:
                continue
            nx, ny = x + move_dx[move], y + move_dy[move]
            counts = here + (_DIAGONAL if move >= 4 else _STRAIGHT)  # MOVES_8: the diagonals come last
            new_g = _cost(counts)
            if stamp > base:
                if new_g >= _cost(table[nxt, _COUNTS]):
                    continue
                pos = stamp - base - 1
            else:
                pos = size
            f = _f_cost(counts, nx, ny, goal_x, goal_y, octile)
            table[nxt, _COUNTS] = counts
            if bypass < 0 and stamp < base and f == f_here:
                # f never falls below the cell's own (h is consistent), so this new cell is a least one on the
                # open list and its cost is final: it is expanded next, and closed now, without a heap push/pop.
                table[nxt, _STAMP] = base
                bypass = nxt
                continue
            if stamp < base:
                size += 1
            _sift_up(pos, f, new_g, nxt, heap, table, base)
    if not found:
        return math.inf, np.empty((0, 2), dtype=np.int64), expanded
    return (
        _cost(table[goal, _COUNTS]),
        _trace(free, open_moves, width, height, goal, num_moves, move_dx, move_dy, table, base),
        expanded,
    )


@numba.njit(cache=True, inline="always")
def _unlink(cell: int, bucket: int, links: np.ndarray, heads: np.ndarray) -> None:
    """Take ``cell`` out of ``bucket``'s list (``links[c]`` is c's previous and next entry, -1 at the ends)."""
    before, after = links[cell, 0], links[cell, 1]
    if before >= 0:
        links[before, 1] = after
    else:
        heads[bucket] = after
    if after >= 0:
        links[after, 0] = before


@numba.njit(cache=True, nogil=True)
def _astar4(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    start: int,
    goal: int,
    move_dx: np.ndarray,
    move_dy: np.ndarray,
    table: np.ndarray,
    base: int,
    links: np.ndarray,
    heads: np.ndarray,
) -> tuple[float, np.ndarray, int]:
    """`_astar` with the 4 moves, on a bucket queue instead of a heap: every move costs 1 and changes the
    Manhattan h by one, so f = g + h only takes the values h(start) + 2k, and the open list is one list of
    cells per k, taken in order (f never falls below the cell being expanded, h being consistent). Within a
    list the cell added last comes first (on open ground, the one straight ahead). A cell whose g improves
    moves to its new list. Stamps as in `_astar`, with ``base + 1`` for a cell on a list."""
    goal_x, goal_y = goal % width, goal // width
    h_start = abs(start % width - goal_x) + abs(start // width - goal_y)
    table[start, _COUNTS] = 0
    table[start, _STAMP] = base + 1
    links[start, 0] = -1
    links[start, 1] = -1
    heads[0] = start
    used = 1  # lists 0 .. used - 1 exist
    level = 0
    expanded = 0
    found = False
    while level < used:
        cell = heads[level]
        if cell < 0:
            level += 1
            continue
        after = links[cell, 1]
        heads[level] = after
        if after >= 0:
            links[after, 0] = -1
        table[cell, _STAMP] = base
        expanded += 1
        if cell == goal:
            found = True
            break
        y = cell // width
        x = cell - y * width
        g = table[cell, _COUNTS] >> 32
        for move in range(4):
            nxt = _step_to(free, open_moves, cell, x, y, move, move_dx, move_dy, width, height)
            if nxt < 0:
                continue
            stamp = table[nxt, _STAMP]
            if stamp == base:
                continue
            h = abs(x + move_dx[move] - goal_x) + abs(y + move_dy[move] - goal_y)
            if stamp == base + 1:
                old_g = table[nxt, _COUNTS] >> 32
                if g + 1 >= old_g:
                    continue
                _unlink(nxt, (old_g + h - h_start) >> 1, links, heads)
            table[nxt, _COUNTS] = (g + 1) << 32
            table[nxt, _STAMP] = base + 1
            bucket = (g + 1 + h - h_start) >> 1
            while used <= bucket:
                heads[used] = -1
                used += 1
            first = heads[bucket]
            links[nxt, 0] = -1
            links[nxt, 1] = first
            if first >= 0:
                links[first, 0] = nxt
            heads[bucket] = nxt
    if not found:
        return math.inf, np.empty((0, 2), dtype=np.int64), expanded
    return (
        _cost(table[goal, _COUNTS]),
        _trace(free, open_moves, width, height, goal, 4, move_dx, move_dy, table, base),
        expanded,
    )


@numba.njit(cache=True, nogil=True)
def _trace(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    goal: int,
    num_moves: int,
    move_dx: np.ndarray,
    move_dy: np.ndarray,
    table: np.ndarray,
    base: int,
) -> np.ndarray:
    """The path to ``goal`` as (N, 2) [x, y], walked back through cells reached in this search whose counts
    are one move fewer (the cell that set a cell's counts was closed then, and closed counts never change; the
    start is the only reached cell with no moves). N is the number of moves + 1, known from the counts."""
    counts = table[goal, _COUNTS]
    length = (counts >> 32) + (counts & _LOW) + 1
    path = np.empty((length, 2), dtype=np.int64)
    cell = goal
    for i in range(length - 1, -1, -1):
        y = cell // width
        x = cell - y * width
        path[i, 0] = x
        path[i, 1] = y
        if i == 0:
            break
        for move in range(num_moves):
            dx, dy = move_dx[move], move_dy[move]
            previous = cell - dy * width - dx  # the cell from which ``move`` leads here
            px, py = x - dx, y - dy
            if px < 0 or px >= width or py < 0 or py >= height or table[previous, _STAMP] < base:
                continue
            diagonal = dx != 0 and dy != 0
            if table[previous, _COUNTS] != counts - (_DIAGONAL if diagonal else _STRAIGHT):
                continue
            if not _opens(free, open_moves, previous, cell, move, dx, dy, width):
                continue
            cell, counts = previous, table[previous, _COUNTS]
            break
    return path


@numba.njit(cache=True, nogil=True)
def _dijkstra(
    free: np.ndarray,
    width: int,
    height: int,
    source: int,
    num_moves: int,
    move_dx: np.ndarray,
    move_dy: np.ndarray,
    dist: np.ndarray,
    table: np.ndarray,
    base: int,
    heap: np.ndarray,
) -> None:
    """Fill ``dist`` (flat, all inf on entry) with costs from ``source``; the rest as in `_astar`."""
    table[source, _COUNTS] = 0
    dist[source] = 0.0
    size = 1
    _sift_up(0, 0.0, 0.0, source, heap, table, base)
    while size > 0:
        cell = _pop(heap, table, base, size)
        size -= 1
        y = cell // width
        x = cell - y * width
        here = table[cell, _COUNTS]
        for move in range(num_moves):
            dx, dy = move_dx[move], move_dy[move]
            nx, ny = x + dx, y + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nxt = cell + dy * width + dx
            if not free[nxt]:
                continue
            stamp = table[nxt, _STAMP]
            if stamp == base:
                continue
            if dx != 0 and dy != 0:
                if not (free[cell + dx] and free[cell + dy * width]):
                    continue
                counts = here + _DIAGONAL
            else:
                counts = here + _STRAIGHT
            new_g = _cost(counts)
            if new_g >= dist[nxt]:
                continue
            dist[nxt] = new_g
            table[nxt, _COUNTS] = counts
            if stamp > base:
                pos = stamp - base - 1
            else:
                pos = size
                size += 1
            _sift_up(pos, new_g, new_g, nxt, heap, table, base)


class _Workspace:
    """One thread's search arrays for maps of up to ``capacity`` cells, kept between queries."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.table = np.zeros((capacity, 2), dtype=np.int64)  # stamps start below every base
        self.heap = np.empty((capacity, 3), dtype=np.float64)
        self.links = np.empty((capacity, 2), dtype=np.int32)  # the 4-move search's lists
        self.heads = np.empty(capacity + 1, dtype=np.int32)
        self.next_base = 1

    def take_base(self) -> int:
        """A stamp base above every stamp so far: a search stamps its cells from its own base up."""
        if self.next_base > 2**62:
            self.table[:, _STAMP] = 0
            self.next_base = 1
        base = self.next_base
        self.next_base += self.capacity + 2
        return base


_local = threading.local()


def _workspace(num_cells: int) -> _Workspace:
    """This thread's workspace, replaced by a larger one when a map has more cells."""
    workspace: _Workspace | None = getattr(_local, "workspace", None)
    if workspace is None or workspace.capacity < num_cells:
        workspace = _Workspace(num_cells)
        _local.workspace = workspace
    return workspace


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


def shortest_path(passable: np.ndarray, start: Pos, goal: Pos, *, moves: int = 8) -> PathResult:
    """A shortest path from ``start`` to ``goal`` (``(x, y)``) over ``passable`` (height, width; True free).

    ``moves`` is 4 (`MOVES`, cost 1) or 8 (`MOVES_8`: diagonals cost sqrt 2, no corner cutting). Raises
    `InputError` for a start or goal off the map or on a wall; no path is an answer (``cost`` inf).
    """
    grid = _checked_grid(passable, moves)
    height, width = grid.shape
    start_cell = _checked_cell(grid, start, "start")
    goal_cell = _checked_cell(grid, goal, "goal")
    return _search(grid.reshape(-1), _NO_MODEL, width, height, start_cell, goal_cell, moves)


def _search(
    free: np.ndarray, model: np.ndarray, width: int, height: int, start: int, goal: int, moves: int
) -> PathResult:
    """One A* search on this thread's workspace: over ``free`` cells, or over ``model``'s moves if it has any."""
    work = _workspace(width * height)
    if moves == 4:
        cost, path, expanded = _astar4(
            free,
            model,
            width,
            height,
            start,
            goal,
            _MOVE_DX,
            _MOVE_DY,
            work.table,
            work.take_base(),
            work.links,
            work.heads,
        )
    else:
        cost, path, expanded = _astar(
            free, model, width, height, start, goal, moves, _MOVE_DX, _MOVE_DY, work.table, work.take_base(), work.heap
        )
    return PathResult(float(cost), path, int(expanded))


_NO_MODEL = np.zeros((0, 0), dtype=bool)
"""No learned move model: moves are read off the passable grid."""


def shortest_path_over(open_moves: np.ndarray, start: Pos, goal: Pos) -> PathResult:
    """A shortest path over a move model: ``open_moves`` (M, height, width) bool says which of the M (4 or 8)
    moves leave each cell, where the rest bump. This is what a map-conditioned run plans on: the moves its
    network believes open (`steerable.subgoals.maps_net`), not the true walls. Costs and order as
    `shortest_path`'s; start and goal need only be on the map."""
    model = np.ascontiguousarray(open_moves, dtype=bool)
    if model.ndim != 3 or model.shape[0] not in (4, 8) or model.shape[1] * model.shape[2] == 0:
        raise InputError(f"a move model is (4 or 8, height, width), got shape {model.shape}")
    num_moves, height, width = model.shape
    cells = []
    for label, pos in (("start", start), ("goal", goal)):
        x, y = int(pos[0]), int(pos[1])
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"the {label} {[x, y]} is off the {width} x {height} map")
        cells.append(y * width + x)
    return _search(np.ones(0, dtype=bool), model.reshape(num_moves, -1), width, height, cells[0], cells[1], num_moves)


def distance_field(passable: np.ndarray, goal: Pos, *, moves: int = 8) -> np.ndarray:
    """Costs from every cell to ``goal`` (Dijkstra), shape (height, width) float64, inf where no path reaches.

    Moves are symmetric (a diagonal's corner rule reads the same two cells both ways), so this is also the
    cost from ``goal`` to every cell, and equal to `shortest_path`'s cost as a float. Same ``moves`` and
    errors as `shortest_path`.
    """
    grid = _checked_grid(passable, moves)
    height, width = grid.shape
    goal_cell = _checked_cell(grid, goal, "goal")
    dist = np.full(grid.size, np.inf)
    work = _workspace(grid.size)
    _dijkstra(
        grid.reshape(-1),
        width,
        height,
        goal_cell,
        moves,
        _MOVE_DX,
        _MOVE_DY,
        dist,
        work.table,
        work.take_base(),
        work.heap,
    )
    return dist.reshape(height, width)
