"""Compiled Dijkstra from one cell over a boolean grid with 4 or 8 moves: the search behind
`steerable.planning.astar.cost_field`.

Cells are numbered ``y * width + x``; moves follow the rule of a move (`steerable.maps.moves`: a diagonal may not
cut a corner), inlined by hand. Costs are packed move counts (`steerable.planning.move_counts`) read as floats, so a
cell's cost is the same float as A*'s for the same pair. The open list is the planners' heap
(`steerable.planning.heap`), stale entries skipped. Memory per cell of the map: the int64 counts (8 bytes) and the
heap's rows (12 bytes each, about one a cell reached), both kept between queries (`steerable.planning.workspace`),
and the float64 answer (8 bytes).
"""

from __future__ import annotations

import numba
import numpy as np

from steerable.maps.moves import MOVE_DX, MOVE_DY
from steerable.planning.heap import grown, pop, sift_up
from steerable.planning.move_counts import DIAGONAL, STRAIGHT, counts_cost


@numba.njit(cache=True, nogil=True)
def fill_costs(
    free: np.ndarray,
    width: int,
    height: int,
    source: int,
    num_moves: int,
    dist: np.ndarray,
    counts: np.ndarray,
    heap_f: np.ndarray,
    heap_cell: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Fill ``dist`` (flat, all inf on entry) with the costs from ``source`` over the flat bool ``free``, with
    the first ``num_moves`` moves of `MOVES_8`; ``counts`` (int64 a cell) holds the packed move counts of the
    cells reached. Returns the heap's arrays, grown if the search needed more rows."""
    counts[source] = 0
    dist[source] = 0.0
    sift_up(0, 0.0, source, heap_f, heap_cell)
    size = 1
    while size > 0:
        here_f = heap_f[0]
        cell = pop(heap_f, heap_cell, size)
        size -= 1
        if here_f > dist[cell]:
            continue  # stale: its cost improved after this entry was pushed
        y = cell // width
        x = cell - y * width
        here = counts[cell]
        for move in range(num_moves):  # the rule of a move, inlined by hand
            dx, dy = MOVE_DX[move], MOVE_DY[move]
            nx, ny = x + dx, y + dy
            if nx < 0 or nx >= width or ny < 0 or ny >= height:
                continue
            nxt = cell + dy * width + dx
            if not free[nxt]:
                continue
            if dx != 0 and dy != 0:
                if not (free[cell + dx] and free[cell + dy * width]):
                    continue
                c = here + DIAGONAL
            else:
                c = here + STRAIGHT
            new_g = counts_cost(c)
            if new_g >= dist[nxt]:
                continue
            dist[nxt] = new_g
            counts[nxt] = c
            if size == heap_f.shape[0]:
                heap_f, heap_cell = grown(heap_f), grown(heap_cell)
            sift_up(size, new_g, nxt, heap_f, heap_cell)
            size += 1
    return heap_f, heap_cell
