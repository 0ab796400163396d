"""The compiled A* searches behind `steerable.planning.astar`: `astar8` with the benchmark's 8 moves, `astar4`
with 4, and the walk back from the goal that both end with.

Cells are numbered ``y * width + x``. A search reads the flat bool ``free`` or, where ``open_moves`` has cells,
a move model packed one byte a cell (bit m: move m of `MOVES_8` leaves the cell). Heuristics: Manhattan for 4
moves, octile for 8; both are admissible and consistent, so f never falls along a search and a cell's cost is
final when it is expanded. The open list is therefore a list of stacks taken in order of f, and within one f
the cell added last comes first, which on open ground keeps the search on one path (across an empty 300 x 200
map it expands only the path's 286 cells). A cell whose cost improves is pushed again and its old row skipped
when it comes up (stale), so nothing is unlinked or sifted. A search stamps its cells from its own ``base``:
a stamp below it is a cell not reached in this search, ``base`` closed, ``base + 1`` open, so a query neither
allocates nor clears (`steerable.planning.workspace` keeps the arrays between queries).

Memory per cell of the map, in the caller's arrays, besides the grid or the packed model (1 byte):

- 8 moves: an int32 stamp and int64 packed move counts (`steerable.planning.move_counts`): 12 bytes; a row
  of ``entries`` a push (int64 cell, next row, counts: 24 bytes; about one a cell reached); the ring's 64 tops
  and the band's stacks (1,024 to start with);
- 4 moves: an int32 (stamp, g): 8 bytes; an int32 stack top per value of f, twice the cells at most: 8 bytes;
  a row a push (int32 cell, next row: 8 bytes).

When its ``entries`` (or, with 8 moves, its band) run out, a search answers `FULL` for ``expanded`` and the
caller gives it more.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from steerable.planning.move_counts import DIAGONAL, LOW, MOVE_DX, MOVE_DY, SQRT2, STRAIGHT, counts_cost

FULL = -1
"""A search's ``expanded`` when its open list ran out of rows (the caller gives it more and searches again)."""

NODE_STAMP, NODE_G = 0, 1
"""Columns of the 4-move search's node table: int32 stamp and g, side by side."""

RING = 64
"""The 8-move search's ring of waiting stacks: one per 1/`_STEPS_PER_UNIT` of f. Every cell waiting has f below
the band's f + 2 sqrt 2 (a move adds at most sqrt 2 to g, and, h being consistent, at most as much to h), so
its stack lies fewer than 2 sqrt 2 * 16 + 1 < 47 stacks past the band's, and 64 of them wrap around safely."""
_STEPS_PER_UNIT = 16.0

# The moves (bits of a packed cell) that leave the map from a cell in its left column, right column, top row
# and bottom row (`MOVES_8`: up, down, left, right, up-left, up-right, down-left, down-right).
_OFF_LEFT, _OFF_RIGHT, _OFF_TOP, _OFF_BOTTOM = 0b01010100, 0b10101000, 0b00110001, 0b11000010


@numba.njit(cache=True, inline="always")
def _no_path(expanded: int) -> tuple[float, np.ndarray, int]:
    """A search's answer without a path: cost inf, a (0, 2) path, and ``expanded`` (or `FULL`)."""
    return math.inf, np.empty((0, 2), dtype=np.int64), expanded


@numba.njit(cache=True, inline="always")
def _f_octile(counts: int, x: int, y: int, goal_x: int, goal_y: int) -> float:
    """g + h from whole counts, so that equal sums give equal floats. The octile h is ``|dx - dy|`` straight
    and ``min(dx, dy)`` diagonal moves."""
    dx, dy = abs(x - goal_x), abs(y - goal_y)
    return ((counts >> 32) + abs(dx - dy)) + SQRT2 * ((counts & LOW) + min(dx, dy))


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


@numba.njit(cache=True, nogil=True)
def astar8(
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
    """A* from ``start`` to ``goal`` with the 8 moves: (cost, path (N, 2) of [x, y], expanded). ``stamps``
    (int32) and ``counts`` (packed move counts) are the cells' state.

    Open cells wait on one stack per 1/16 of f above the start's: a ring of `RING` tops (``ring[k % RING]``),
    each the top of a chain of ``entries`` rows (cell, next row, the cell's counts then). Only the band being
    expanded is ordered: one stack per exact f in it, their f ascending in ``band_f[lo:hi]``, their tops in
    ``band_top``. A new neighbour whose f equals its cell's is a least one and is expanded next, off the list.
    A cell's moves are read as one byte, off the packed model (only a cell on the map's edge checks them against
    the edge) or off ``free``.

    Kept whole, as split it measured slower: CPU time a query over the whole kernel's, over the true walls and
    over their packed model, 100 queries on each of the four 1024 x 1024 maps of `scripts/evaluate_bench.py`,
    the kernels taking turns query by query, was 1.05 to 1.09 x with a cell's byte read in an inlined helper,
    1.31 to 1.36 x with the push onto the open list in one, and 1.00 to 1.02 x with the turn to the next band."""
    goal_x, goal_y = goal % width, goal // width
    offsets = np.empty(8, dtype=np.int64)
    for move in range(8):
        offsets[move] = MOVE_DY[move] * width + MOVE_DX[move]
    f_start = _f_octile(0, start % width, start // width, goal_x, goal_y)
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
    bypass = -1  # a cell to expand next without the open list
    found = False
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
                continue  # stale: the cell closed, or its counts changed
        elif waiting == 0:
            break
        else:  # the band is done: the next stack on the ring that holds rows becomes the band
            level += 1
            while ring[level % RING] < 0:
                level += 1
            row = ring[level % RING]
            ring[level % RING] = -1
            lo = hi = 0
            while row >= 0:
                waiting -= 1
                cell, c, after = entries[row, 0], entries[row, 2], entries[row, 1]
                if stamps[cell] != base and counts[cell] == c:
                    y = cell // width
                    f = _f_octile(c, cell - y * width, y, goal_x, goal_y)
                    hi = _band_insert(f, row, entries, band_f, band_top, lo, hi)
                    if hi < 0:
                        return _no_path(FULL)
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
        f_here = _f_octile(here, x, y, goal_x, goal_y)
        for move in range(8):
            if not (bits >> move) & 1:
                continue
            nxt = cell + offsets[move]
            stamp = stamps[nxt]
            if stamp == base:
                continue
            c = here + (DIAGONAL if move >= 4 else STRAIGHT)
            if stamp == base + 1 and counts_cost(c) >= counts_cost(counts[nxt]):
                continue
            f = _f_octile(c, x + MOVE_DX[move], y + MOVE_DY[move], goal_x, goal_y)
            counts[nxt] = c
            if bypass < 0 and stamp != base + 1 and f == f_here:
                stamps[nxt] = base  # f never falls (h is consistent): its cost is final, it is closed now
                bypass = nxt
                continue
            stamps[nxt] = base + 1
            if num_entries == entries.shape[0]:
                return _no_path(FULL)
            entries[num_entries, 0] = nxt
            entries[num_entries, 2] = c
            step = int((f - f_start) * _STEPS_PER_UNIT)  # float arithmetic is monotone: a larger f never lands lower
            if step <= level:
                if lo == hi:
                    lo = hi = 0
                hi = _band_insert(f, num_entries, entries, band_f, band_top, lo, hi)
                if hi < 0:
                    return _no_path(FULL)
            else:
                entries[num_entries, 1] = ring[step % RING]
                ring[step % RING] = num_entries
                waiting += 1
            num_entries += 1
    if not found:
        return _no_path(expanded)
    c = counts[goal]
    path = _trace(free, open_moves, width, height, goal, 8, stamps, counts, base, (c >> 32) + (c & LOW), STRAIGHT)
    return counts_cost(c), path, expanded


@numba.njit(cache=True, inline="always")
def _step4(move: int, x: int, y: int, width: int, height: int) -> tuple[int, int]:
    """Move ``move`` of `MOVES` (up, down, left, right) from ``(x, y)`` as ``(dx, dy)``; ``(0, 0)`` where it
    leaves the map."""
    if move == 0:
        if y > 0:
            return 0, -1
    elif move == 1:
        if y < height - 1:
            return 0, 1
    elif move == 2:
        if x > 0:
            return -1, 0
    elif x < width - 1:
        return 1, 0
    return 0, 0


@numba.njit(cache=True, nogil=True)
def astar4(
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
    """`astar8` with the 4 moves, each costing 1, on a bucket queue: a move changes the Manhattan h by one, so
    f = g + h only takes the values h(start) + 2k, and the open list is one stack of cells per k, taken in
    order. ``nodes[c]`` is cell c's int32 (stamp, g); a stack is a chain of ``entries`` rows (cell, next row),
    its top ``heads[k]``. An entry is stale when its cell is closed or its f now belongs to a lower stack."""
    goal_x, goal_y = goal % width, goal // width
    h_start = abs(start % width - goal_x) + abs(start // width - goal_y)
    nodes[start, NODE_G] = 0
    nodes[start, NODE_STAMP] = base + 1
    entries[0, 0] = start
    entries[0, 1] = -1
    heads[0] = 0
    num_entries = 1
    used = 1  # stacks 0 .. used - 1 exist
    level = 0
    expanded = 0
    while level < used:
        top = heads[level]
        if top < 0:
            level += 1
            continue
        heads[level] = entries[top, 1]
        cell = entries[top, 0]
        if nodes[cell, NODE_STAMP] == base:
            continue  # closed already: a stale entry
        y = cell // width
        x = cell - y * width
        g = nodes[cell, NODE_G]
        if (g + abs(x - goal_x) + abs(y - goal_y) - h_start) >> 1 != level:
            continue  # its g improved since: it waits on a lower stack too (expanded from there)
        nodes[cell, NODE_STAMP] = base
        expanded += 1
        if cell == goal:
            path = _trace(free, open_moves, width, height, goal, 4, nodes[:, NODE_STAMP], nodes[:, NODE_G], base, g, 1)
            return float(g), path, expanded
        g += 1  # every neighbour's g through this cell
        for move in range(4):
            dx, dy = _step4(move, x, y, width, height)
            if dx == 0 and dy == 0:
                continue  # off the map
            nxt = cell + dy * width + dx
            if open_moves.shape[0] > 0:  # a learned model's bit, else the grid
                if not (open_moves[cell] >> move) & 1:
                    continue
            elif not free[nxt]:
                continue
            stamp = nodes[nxt, NODE_STAMP]
            if stamp == base or (stamp == base + 1 and g >= nodes[nxt, NODE_G]):
                continue
            if num_entries == entries.shape[0]:
                return _no_path(FULL)
            nodes[nxt, NODE_G] = g
            nodes[nxt, NODE_STAMP] = base + 1
            bucket = (g + abs(x + dx - goal_x) + abs(y + dy - goal_y) - h_start) >> 1
            while used <= bucket:
                heads[used] = -1
                used += 1
            entries[num_entries, 0] = nxt
            entries[num_entries, 1] = heads[bucket]
            heads[bucket] = num_entries
            num_entries += 1
    return _no_path(expanded)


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
    search (``stamps`` at least ``base``) whose cost is one move fewer: ``costs`` are whole numbers (`astar4`'s
    g, `astar8`'s packed counts, where a straight move adds ``straight`` and a diagonal 1). The cell that set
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
            dx, dy = MOVE_DX[move], MOVE_DY[move]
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
