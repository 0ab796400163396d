"""Compiled A* and Dijkstra on boolean grids with 4 or 8 moves: the exact planner for real maps (Moving AI
sizes, 2048 x 2048 and beyond) and the yardstick that evaluations measure by.

Positions are ``(x, y)``: x the column, y the row (0 at the top), as in `steerable.maps.grid_map`. Moves are
`MOVES` (4, each costing 1) or `MOVES_8` (8, in that order): a diagonal costs sqrt 2 and may not cut a
corner, so it needs both cells beside it passable, as in the Moving AI benchmark.

The search loops are compiled with numba (``cache=True``: the first call in a fresh environment compiles
for about two seconds and writes the machine code to numba's cache; later processes load it in about 0.15 s;
``nogil``, so threads search at once, each in its own workspace). Heuristics: Manhattan for 4 moves, octile
for 8; both are admissible and consistent, so f never falls along a search and a cell's cost is final when it
is expanded. The open list is therefore a list of stacks taken in order: one per value of f (`_astar4`: with
4 moves f takes the values h(start) + 2k), or one per 1/16 of f on a ring of 64 (an open cell's f lies within
2 sqrt 2 of the one being expanded) with the band being expanded split by exact f (`_astar8`). Within one f
the cell added last comes first, which on open ground keeps the search on one path: 286 cells expanded for a
286-cell path across an empty 300 x 200 map. A cell whose cost improves is pushed again and its old entry
skipped when it comes up, so nothing is unlinked or sifted; and with 8 moves a new neighbour whose f equals
its cell's is expanded next without the list (it is a least one). On 1024 x 1024 mazes this measured 7 x (4
moves) and 3 x (8) faster than the binary heap with decrease-key it replaced, over the same cells; and the
8-move search's ring of sixteenths, its int32 stamps apart from its counts, and its moves read as one byte a
cell measured 1.45 to 1.7 x faster again than the stacks per unit of f and int64 (stamp, counts) rows before
them, on the four 1024 x 1024 maps of `scripts/evaluate_bench.py` (BENCHMARKS.md).

A cost is kept as whole counts of straight and diagonal moves and read as ``straight + sqrt 2 * diagonal``
in float64, so that equal costs are equal floats whatever order their moves were added in (float sums of
1 and sqrt 2 are not: summed, the ties above break at random and the empty map expands 7,000 cells), and
`cost_field` and `astar_path` give the same float for the same pair.

Memory, per cell of the map (nothing holds a cells x cells table), in a workspace that each thread keeps
between queries, sized for the largest map it has searched, so that a query neither allocates nor clears
(first touches of fresh pages cost a fault each: about half a query's time on a 1491 x 656 map):

- the cell's state: with 4 moves an int32 search stamp (open, closed, or not reached in this search) and
  int32 g (8 bytes); with 8, an int32 stamp and int64 move counts (12 bytes);
- the open list: with 4 moves an int32 stack top per value of f, twice the cells at most (8 bytes); with 8,
  a ring of 64; and a row per push (8 bytes with 4 moves, 24 with 8; about one a cell reached), grown by
  doubling from 65,536 rows (so up to twice what a search needs);
- the caller's ``passable`` (1 byte; copied only if it is not a C-ordered bool array), or the move model,
  packed one byte a cell (`pack_moves`).

That is about 37 bytes a cell for A* with 8 moves and 25 with 4 (up to 61 and 33 with the rows doubled),
155 MB for 2048 x 2048 at 8 moves, of which a query writes only what it reaches (the workspace keeps what its
queries touched). `cost_field` (Dijkstra) keeps its own: an int64 stamp and counts, and a binary heap of
float64 f, g and cell (40 bytes a cell), and returns a float64 answer (8 bytes).
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numba
import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import MOVES_8, Pos

SQRT2 = math.sqrt(2.0)

_MOVE_DX = np.array([dx for dx, _ in MOVES_8], dtype=np.int64)
_MOVE_DY = np.array([dy for _, dy in MOVES_8], dtype=np.int64)

# A cost's move counts packed in one int64: straight moves in the high 32 bits, diagonal ones in the low.
_STRAIGHT = 1 << 32
_DIAGONAL = 1
_LOW = (1 << 32) - 1

# A search's ``expanded`` when its open list ran out of rows, or of stack tops (the caller gives it more and
# searches again).
_FULL, _NO_HEADS = -1, -2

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
        return (open_moves[cell] >> move) & 1 != 0
    if not free[nxt]:
        return False
    if dx != 0 and dy != 0:
        return free[cell + dx] and free[cell + dy * width]  # a diagonal may not cut a corner
    return True


@numba.njit(cache=True)
def _band_insert(
    f: float, row: int, entries: np.ndarray, band_f: np.ndarray, band_top: np.ndarray, lo: int, hi: int
) -> int:
    """Put ``entries`` row ``row`` (f ``f``) on the band: on the stack of its f, made where f has none, keeping
    ``band_f[lo:hi]`` ascending. Returns the new ``hi``, or -1 when ``band_f`` is full."""
    i = hi - 1
    while i >= lo and band_f[i] > f:
        i -= 1
    if i >= lo and band_f[i] == f:
        entries[row, 1] = band_top[i]
        band_top[i] = row
        return hi
    if hi == band_f.shape[0]:
        return -1
    for k in range(hi, i + 1, -1):
        band_f[k] = band_f[k - 1]
        band_top[k] = band_top[k - 1]
    band_f[i + 1] = f
    entries[row, 1] = -1
    band_top[i + 1] = row
    return hi + 1


_RING = 64
"""The 8-move search's ring of waiting stacks: one per 1/`_STEPS_PER_UNIT` of f. Every cell waiting has f below
the band's f + 2 sqrt 2 (a move adds at most sqrt 2 to g, and, h being consistent, at most as much to h), so
its stack lies fewer than 2 sqrt 2 * 16 + 1 < 47 stacks past the band's, and 64 of them wrap around safely."""
_STEPS_PER_UNIT = 16.0

# The moves (bits of a packed cell) that leave the map from a cell in its left column, right column, top row
# and bottom row (`MOVES_8`: up, down, left, right, up-left, up-right, down-left, down-right).
_OFF_LEFT, _OFF_RIGHT, _OFF_TOP, _OFF_BOTTOM = 0b01010100, 0b10101000, 0b00110001, 0b11000010


@numba.njit(cache=True, nogil=True)
def _astar8(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    start: int,
    goal: int,
    stamps: np.ndarray,
    counts: np.ndarray,
    base: int,
    ring: np.ndarray,
    entries: np.ndarray,
    band_f: np.ndarray,
    band_top: np.ndarray,
) -> tuple[float, np.ndarray, int]:
    """A* from cell ``start`` to cell ``goal`` (numbered ``y * width + x``) with the benchmark's 8 moves, over
    the flat bool ``free``, or over ``open_moves`` where it has cells (a packed move model). Returns (cost, path
    (N, 2) of [x, y], expanded).

    The open list has two levels of stacks. f only grows (h is consistent), so open cells wait on one stack per
    1/16 of f above the start's (a ring of `_RING` tops, ``ring[k % _RING]``, each the top of a chain of
    ``entries`` rows: a cell, the next row, the cell's counts then), and only the band being expanded is
    ordered: one stack per exact f in it, their f ascending in ``band_f[lo:hi]`` (tops in ``band_top``). Within
    one f the cell added last comes first. A cell whose g improves is pushed again and its old row skipped
    (stale: the cell closed, or its counts changed), so nothing is ever unlinked. ``stamps[c]`` (int32) below
    ``base`` is a cell not reached in this search, ``base`` closed, ``base + 1`` open; ``counts[c]`` its packed
    move counts. A cell's open moves are read as a byte, off the model or off ``free`` by the corner rule, and
    only a cell on the map's edge checks its moves against the edge. ``expanded`` is `_FULL` if ``entries`` or
    ``band_f`` ran out."""
    goal_x, goal_y = goal % width, goal // width
    offsets = np.empty(8, dtype=np.int64)
    for move in range(8):
        offsets[move] = _MOVE_DY[move] * width + _MOVE_DX[move]
    f_start = _f_cost(0, start % width, start // width, goal_x, goal_y, True)
    stamps[start] = base + 1
    counts[start] = 0
    ring[:] = -1
    entries[0, 0] = start
    entries[0, 2] = 0
    lo, hi = 0, _band_insert(f_start, 0, entries, band_f, band_top, 0, 0)
    num_entries = 1
    waiting = 0  # rows on the ring
    level = 0  # the band's stack: f - f_start in [level / 16, (level + 1) / 16)
    expanded = 0
    found = False
    bypass = -1  # a cell to expand next without the open list
    model = open_moves.shape[0] > 0
    while True:
        if bypass >= 0:
            cell, bypass = bypass, -1
        elif lo < hi:
            row = band_top[lo]
            band_top[lo] = entries[row, 1]
            if band_top[lo] < 0:
                lo += 1
            cell = entries[row, 0]
            if stamps[cell] == base or counts[cell] != entries[row, 2]:
                continue  # stale
        else:  # the band is done: the next stack on the ring that holds rows becomes the band
            if waiting == 0:
                break
            level += 1
            while ring[level % _RING] < 0:
                level += 1
            row = ring[level % _RING]
            ring[level % _RING] = -1
            lo = hi = 0
            while row >= 0:
                waiting -= 1
                cell, c, after = entries[row, 0], entries[row, 2], entries[row, 1]
                if stamps[cell] != base and counts[cell] == c:
                    y = cell // width
                    f = _f_cost(c, cell - y * width, y, goal_x, goal_y, True)
                    hi = _band_insert(f, row, entries, band_f, band_top, lo, hi)
                    if hi < 0:
                        return math.inf, np.empty((0, 2), dtype=np.int64), _FULL
                row = after
            continue
        stamps[cell] = base
        expanded += 1
        if cell == goal:
            found = True
            break
        y = cell // width
        x = cell - y * width
        if model:
            bits = np.int64(open_moves[cell])
            if x == 0:
                bits &= ~_OFF_LEFT
            elif x == width - 1:
                bits &= ~_OFF_RIGHT
            if y == 0:
                bits &= ~_OFF_TOP
            elif y == height - 1:
                bits &= ~_OFF_BOTTOM
        else:  # the same byte from the grid: a diagonal needs both cells beside it free (no corner cutting)
            up = y > 0 and free[cell - width]
            down = y < height - 1 and free[cell + width]
            left = x > 0 and free[cell - 1]
            right = x < width - 1 and free[cell + 1]
            bits = np.int64(up) | np.int64(down) << 1 | np.int64(left) << 2 | np.int64(right) << 3
            if up and left and free[cell - width - 1]:
                bits |= 16
            if up and right and free[cell - width + 1]:
                bits |= 32
            if down and left and free[cell + width - 1]:
                bits |= 64
            if down and right and free[cell + width + 1]:
                bits |= 128
        here = counts[cell]
        f_here = _f_cost(here, x, y, goal_x, goal_y, True)
        for move in range(8):
            if not (bits >> move) & 1:
                continue
            nxt = cell + offsets[move]
            stamp = stamps[nxt]
            if stamp == base:
                continue
            c = here + (_DIAGONAL if move >= 4 else _STRAIGHT)
            if stamp == base + 1 and _cost(c) >= _cost(counts[nxt]):
                continue
            f = _f_cost(c, x + _MOVE_DX[move], y + _MOVE_DY[move], goal_x, goal_y, True)
            counts[nxt] = c
            if bypass < 0 and stamp != base + 1 and f == f_here:
                # f never falls below the cell's own (h is consistent), so this new cell is a least one on the
                # open list and its cost is final: it is expanded next, and closed now, without the open list.
                stamps[nxt] = base
                bypass = nxt
                continue
            stamps[nxt] = base + 1
            if num_entries == entries.shape[0]:
                return math.inf, np.empty((0, 2), dtype=np.int64), _FULL
            entries[num_entries, 0] = nxt
            entries[num_entries, 2] = c
            step = int((f - f_start) * _STEPS_PER_UNIT)  # float arithmetic is monotone: a larger f never lands lower
            if step <= level:
                if lo == hi:
                    lo = hi = 0
                hi = _band_insert(f, num_entries, entries, band_f, band_top, lo, hi)
                if hi < 0:
                    return math.inf, np.empty((0, 2), dtype=np.int64), _FULL
            else:
                entries[num_entries, 1] = ring[step % _RING]
                ring[step % _RING] = num_entries
                waiting += 1
            num_entries += 1
    if not found:
        return math.inf, np.empty((0, 2), dtype=np.int64), expanded
    c = counts[goal]
    path = _trace(free, open_moves, width, height, goal, 8, stamps, counts, base, (c >> 32) + (c & _LOW), _STRAIGHT)
    return _cost(c), path, expanded


# Columns of the 4-move search's node table: int32 stamp and g, side by side.
_N_STAMP, _N_G = 0, 1


@numba.njit(cache=True, nogil=True)
def _astar4(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    start: int,
    goal: int,
    nodes: np.ndarray,
    base: int,
    heads: np.ndarray,
    entries: np.ndarray,
) -> tuple[float, np.ndarray, int]:
    """`_astar8` with the 4 moves, on a bucket queue: every move costs 1 and changes the
    Manhattan h by one, so f = g + h only takes the values h(start) + 2k, and the open list is one stack of
    cells per k, taken in order (f never falls below the cell being expanded, h being consistent). Within a
    stack the cell added last comes first (on open ground, the one straight ahead).

    ``nodes[c]`` is cell c's int32 (stamp, g): the stamp below ``base`` for a cell not reached in this search,
    ``base`` closed, ``base + 1`` open. A stack is a chain of ``entries`` rows (cell, next row), its top
    ``heads[k]``. A cell whose g improves is pushed again on its new stack and its old entry left behind: an
    entry is stale when its cell is closed or its f now belongs to a lower stack, and is skipped. (Lists that
    unlinked such a cell instead cost six times as long a cell, measured on a 1024 x 1024 maze.) ``expanded``
    is `_FULL` if ``entries`` ran out."""
    goal_x, goal_y = goal % width, goal // width
    h_start = abs(start % width - goal_x) + abs(start // width - goal_y)
    nodes[start, _N_G] = 0
    nodes[start, _N_STAMP] = base + 1
    entries[0, 0] = start
    entries[0, 1] = -1
    heads[0] = 0
    num_entries = 1
    used = 1  # stacks 0 .. used - 1 exist
    level = 0
    expanded = 0
    found = False
    while level < used:
        top = heads[level]
        if top < 0:
            level += 1
            continue
        heads[level] = entries[top, 1]
        cell = entries[top, 0]
        if nodes[cell, _N_STAMP] == base:
            continue  # closed already: a stale entry
        y = cell // width
        x = cell - y * width
        g = nodes[cell, _N_G]
        if (g + abs(x - goal_x) + abs(y - goal_y) - h_start) >> 1 != level:
            continue  # its g improved since: it waits on a lower stack too (expanded from there)
        nodes[cell, _N_STAMP] = base
        expanded += 1
        if cell == goal:
            found = True
            break
        g += 1  # every neighbour's g through this cell
        for move in range(4):  # MOVES: up, down, left, right
            if move == 0:
                if y == 0:
                    continue
                dx, dy = 0, -1
            elif move == 1:
                if y == height - 1:
                    continue
                dx, dy = 0, 1
            elif move == 2:
                if x == 0:
                    continue
                dx, dy = -1, 0
            else:
                if x == width - 1:
                    continue
                dx, dy = 1, 0
            nxt = cell + dy * width + dx
            if open_moves.shape[0] > 0:  # a learned model's bit, else the grid
                if not (open_moves[cell] >> move) & 1:
                    continue
            elif not free[nxt]:
                continue
            stamp = nodes[nxt, _N_STAMP]
            if stamp == base or (stamp == base + 1 and g >= nodes[nxt, _N_G]):
                continue
            if num_entries == entries.shape[0]:
                return math.inf, np.empty((0, 2), dtype=np.int64), _FULL
            nodes[nxt, _N_G] = g
            nodes[nxt, _N_STAMP] = base + 1
            bucket = (g + abs(x + dx - goal_x) + abs(y + dy - goal_y) - h_start) >> 1
            while used <= bucket:
                heads[used] = -1
                used += 1
            entries[num_entries, 0] = nxt
            entries[num_entries, 1] = heads[bucket]
            heads[bucket] = num_entries
            num_entries += 1
    if not found:
        return math.inf, np.empty((0, 2), dtype=np.int64), expanded
    moves = nodes[goal, _N_G]
    path = _trace(free, open_moves, width, height, goal, 4, nodes[:, _N_STAMP], nodes[:, _N_G], base, moves, 1)
    return float(nodes[goal, _N_G]), path, expanded


@numba.njit(cache=True, nogil=True)
def _trace(
    free: np.ndarray,
    open_moves: np.ndarray,
    width: int,
    height: int,
    goal: int,
    num_moves: int,
    stamps: np.ndarray,
    costs: np.ndarray,
    base: int,
    moves: int,
    straight: int,
) -> np.ndarray:
    """The path to ``goal`` as (N, 2) [x, y], N = ``moves`` + 1, walked back through cells reached in this
    search (``stamps`` at least ``base``) whose cost is one move fewer: ``costs`` are whole numbers (`_astar4`'s
    g, `_astar8`'s packed counts, where a straight move adds ``straight`` and a diagonal 1). The cell that set
    a cell's cost was closed then, and closed costs never change; the start is the only reached cell at 0."""
    path = np.empty((moves + 1, 2), dtype=np.int64)
    cell = goal
    cost = costs[goal]
    for i in range(moves, -1, -1):
        y = cell // width
        x = cell - y * width
        path[i, 0] = x
        path[i, 1] = y
        if i == 0:
            break
        for move in range(num_moves):
            dx, dy = _MOVE_DX[move], _MOVE_DY[move]
            previous = cell - dy * width - dx  # the cell from which ``move`` leads here
            px, py = x - dx, y - dy
            if px < 0 or px >= width or py < 0 or py >= height or stamps[previous] < base:
                continue
            if costs[previous] != cost - (1 if dx != 0 and dy != 0 else straight):
                continue
            if not _opens(free, open_moves, previous, cell, move, dx, dy, width):
                continue
            cell, cost = previous, costs[previous]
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
    """Fill ``dist`` (flat, all inf on entry) with costs from ``source``, on a binary heap with decrease-key
    (``table[c]``: stamp and counts; stamps below ``base`` not reached, ``base`` closed, ``base + k + 1`` on the
    heap at k)."""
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
    """One thread's search arrays for maps of up to ``capacity`` cells, kept between queries. The per-cell ones
    are made on a search's first need; the open lists' rows start small and double when a search runs out."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._table: np.ndarray | None = None
        self._heap: np.ndarray | None = None
        self._nodes: np.ndarray | None = None
        self._stamps8: np.ndarray | None = None
        self._counts8: np.ndarray | None = None
        self._heads: np.ndarray | None = None
        rows = min(capacity + 16, 1 << 16)
        self.entries4 = np.empty((rows, 2), dtype=np.int32)
        self.entries8 = np.empty((rows, 3), dtype=np.int64)
        self.ring = np.empty(_RING, dtype=np.int32)
        self.band_f = np.empty(1024, dtype=np.float64)
        self.band_top = np.empty(1024, dtype=np.int64)
        self.next_base = 1
        self.next_base4 = 1
        self.next_base8 = 1

    @property
    def table(self) -> np.ndarray:
        """(stamp, packed move counts) int64 a cell: Dijkstra's (a stamp also places its cell on the heap)."""
        if self._table is None:
            self._table = np.zeros((self.capacity, 2), dtype=np.int64)  # stamps start below every base
        return self._table

    @property
    def heap(self) -> np.ndarray:
        """Dijkstra's heap: (f, g, cell) float64, at most one entry a cell."""
        if self._heap is None:
            self._heap = np.empty((self.capacity, 3), dtype=np.float64)
        return self._heap

    @property
    def nodes(self) -> np.ndarray:
        """(stamp, g) int32 a cell: the 4-move search's."""
        if self._nodes is None:
            self._nodes = np.zeros((self.capacity, 2), dtype=np.int32)
        return self._nodes

    @property
    def heads(self) -> np.ndarray:
        """The 4-move search's stack tops, one per value of f: at most twice the cells."""
        if self._heads is None:
            self._heads = np.empty(2 * self.capacity + 4, dtype=np.int32)
        return self._heads

    @property
    def stamps8(self) -> np.ndarray:
        """The 8-move search's int32 stamps, apart from its counts: the one array every neighbour reads."""
        if self._stamps8 is None:
            self._stamps8 = np.zeros(self.capacity, dtype=np.int32)
        return self._stamps8

    @property
    def counts8(self) -> np.ndarray:
        """The 8-move search's packed move counts, int64 a cell."""
        if self._counts8 is None:
            self._counts8 = np.zeros(self.capacity, dtype=np.int64)
        return self._counts8

    def grow(self, moves: int) -> None:
        """Double the open list's rows of the search with ``moves`` (it ran out of them); the other's stay."""
        if moves == 4:
            self.entries4 = np.empty((2 * len(self.entries4), 2), dtype=np.int32)
            return
        self.entries8 = np.empty((2 * len(self.entries8), 3), dtype=np.int64)
        self.band_f = np.empty(2 * len(self.band_f), dtype=np.float64)
        self.band_top = np.empty(2 * len(self.band_top), dtype=np.int64)

    def grow_heads(self) -> None:
        """Double the 4-move search's stack tops (a search ran out of them)."""
        self._heads = np.empty(2 * len(self.heads), dtype=np.int32)

    def take_base(self) -> int:
        """A stamp base above every stamp so far, for Dijkstra: it stamps its cells from its own base up."""
        if self.next_base > 2**62:
            self.table[:, _STAMP] = 0
            self.next_base = 1
        base = self.next_base
        self.next_base += self.capacity + 2
        return base

    def take_base4(self) -> int:
        """The same for the 4-move search, whose stamps are int32 and take two values a search."""
        base, self.next_base4 = _int32_base(self.nodes[:, _N_STAMP], self.next_base4)
        return base

    def take_base8(self) -> int:
        """The same for the 8-move search's int32 stamps."""
        base, self.next_base8 = _int32_base(self.stamps8, self.next_base8)
        return base


def _int32_base(stamps: np.ndarray, next_base: int) -> tuple[int, int]:
    """A search's base for int32 ``stamps`` that take two values a search, and the next search's: ``next_base``,
    or 1 with the stamps cleared where int32 would run out."""
    if next_base > 2**31 - 4:
        stamps[:] = 0
        next_base = 1
    return next_base, next_base + 2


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


def astar_path(passable: np.ndarray, start: Pos, goal: Pos, *, moves: int = 8) -> PathResult:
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
    while True:
        if moves == 4:
            cost, path, expanded = _astar4(
                free, model, width, height, start, goal, work.nodes, work.take_base4(), work.heads, work.entries4
            )
        else:
            cost, path, expanded = _astar8(
                free,
                model,
                width,
                height,
                start,
                goal,
                work.stamps8,
                work.counts8,
                work.take_base8(),
                work.ring,
                work.entries8,
                work.band_f,
                work.band_top,
            )
        if expanded == _NO_HEADS:
            work.grow_heads()
        elif expanded == _FULL:
            work.grow(moves)
        else:
            break
    return PathResult(float(cost), path, int(expanded))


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


def cost_field(passable: np.ndarray, goal: Pos, *, moves: int = 8) -> np.ndarray:
    """Costs from every cell to ``goal`` (Dijkstra), shape (height, width) float64, inf where no path reaches.

    Moves are symmetric (a diagonal's corner rule reads the same two cells both ways), so this is also the
    cost from ``goal`` to every cell, and equal to `astar_path`'s cost as a float. Same ``moves`` and
    errors as `astar_path`.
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
