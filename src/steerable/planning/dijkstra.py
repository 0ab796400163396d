"""Compiled Dijkstra from one cell over a boolean grid with 4 or 8 moves, on a binary heap with decrease-key:
the search behind `steerable.planning.astar.cost_field`, and the heap that only it uses.

Cells are numbered ``y * width + x``; a diagonal may not cut a corner. Costs are packed move counts
(`steerable.planning.move_counts`) read as floats, so a cell's cost is the same float as A*'s for the same
pair. The heap orders by smaller f, then larger g. Memory per cell of the map: the table's int64 stamp and
counts (16 bytes), the heap's float64 (f, g, cell) (24 bytes, at most one entry a cell), both kept between
queries (`steerable.planning.workspace`), and the float64 answer (8 bytes).
"""

from __future__ import annotations

import numba
import numpy as np

from steerable.planning.move_counts import DIAGONAL, STRAIGHT, counts_cost

TABLE_STAMP, TABLE_COUNTS = 0, 1
"""Columns of the cell table: a stamp (below the search's base not reached, the base closed, base + k + 1 on
the heap at position k) and the packed move counts."""

# Columns of the heap.
_F, _G, _CELL = 0, 1, 2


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
        table[int(heap[pos, _CELL]), TABLE_STAMP] = base + pos + 1
        pos = parent
    heap[pos, _F] = f
    heap[pos, _G] = g
    heap[pos, _CELL] = cell
    table[cell, TABLE_STAMP] = base + pos + 1


@numba.njit(cache=True, inline="always")
def _pop(heap: np.ndarray, table: np.ndarray, base: int, size: int) -> int:
    """Remove the first cell of a heap of ``size`` > 0, stamp it closed (``base``) and return it.

    The hole that it leaves goes down to a leaf by the lesser child (one comparison a level), and the last
    entry fills it from there upwards: it belongs near the bottom, so this compares less than sifting it down.
    """
    top = int(heap[0, _CELL])
    table[top, TABLE_STAMP] = base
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
        table[int(heap[pos, _CELL]), TABLE_STAMP] = base + pos + 1
        pos = child
        child = 2 * pos + 1
    _sift_up(pos, heap[size, _F], heap[size, _G], int(heap[size, _CELL]), heap, table, base)
    return top


@numba.njit(cache=True, nogil=True)
def fill_costs(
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
    """Fill ``dist`` (flat, all inf on entry) with the costs from ``source`` over the flat bool ``free``, with
    the first ``num_moves`` of the moves ``(move_dx, move_dy)``; ``table`` (`TABLE_STAMP`, `TABLE_COUNTS`) and
    ``heap`` are the search's, ``base`` its stamp base."""
    table[source, TABLE_COUNTS] = 0
    dist[source] = 0.0
    size = 1
    _sift_up(0, 0.0, 0.0, source, heap, table, base)
    while size > 0:
        cell = _pop(heap, table, base, size)
        size -= 1
        y = cell // width
        x = cell - y * width
        here = table[cell, TABLE_COUNTS]
        for move in range(num_moves):
            dx, dy = move_dx[move], move_dy[move]
            nx, ny = x + dx, y + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nxt = cell + dy * width + dx
            if not free[nxt]:
                continue
            stamp = table[nxt, TABLE_STAMP]
            if stamp == base:
                continue
            if dx != 0 and dy != 0:
                if not (free[cell + dx] and free[cell + dy * width]):
                    continue
                counts = here + DIAGONAL
            else:
                counts = here + STRAIGHT
            new_g = counts_cost(counts)
            if new_g >= dist[nxt]:
                continue
            dist[nxt] = new_g
            table[nxt, TABLE_COUNTS] = counts
            if stamp > base:
                pos = stamp - base - 1
            else:
                pos = size
                size += 1
            _sift_up(pos, new_g, new_g, nxt, heap, table, base)
