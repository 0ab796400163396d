"""The planners' one heap: a 4-ary min-heap of (f, cell) in two flat arrays, compiled, for Dijkstra and the
weighted A* (`steerable.planning.dijkstra`, `steerable.planning.weighted`).

A search that finds a cheaper way to a cell pushes it again and skips the old entry when it comes up (stale),
so nothing is unlinked or sifted up in place. The four children of a position share a cache line: half the
levels of a binary heap. 12 bytes a row (float64 f, int32 cell); the rows live in the thread's workspace
(`steerable.planning.workspace`) and a search that runs out doubles them (`grown`).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def sift_up(pos: int, f: float, cell: int, heap_f: np.ndarray, heap_cell: np.ndarray) -> None:
    """Place ``(f, cell)`` at position ``pos`` of the heap or above (the parent of k is (k - 1) // 4)."""
    while pos > 0:
        parent = (pos - 1) >> 2
        if heap_f[parent] <= f:
            break
        heap_f[pos] = heap_f[parent]
        heap_cell[pos] = heap_cell[parent]
        pos = parent
    heap_f[pos] = f
    heap_cell[pos] = cell


@numba.njit(cache=True, inline="always")
def pop(heap_f: np.ndarray, heap_cell: np.ndarray, size: int) -> int:
    """Remove the first cell of a heap of ``size`` > 0 and return it: the last entry sifts down from the top by
    the least of each four children."""
    top = heap_cell[0]
    size -= 1
    if size == 0:
        return top
    last_f, last_cell = heap_f[size], heap_cell[size]
    pos = 0
    while True:
        first = 4 * pos + 1
        if first >= size:
            break
        least, least_f = first, heap_f[first]
        for child in range(first + 1, min(first + 4, size)):
            if heap_f[child] < least_f:
                least, least_f = child, heap_f[child]
        if least_f >= last_f:
            break
        heap_f[pos] = least_f
        heap_cell[pos] = heap_cell[least]
        pos = least
    heap_f[pos] = last_f
    heap_cell[pos] = last_cell
    return top


@numba.njit(cache=True)
def grown(heap: np.ndarray) -> np.ndarray:
    """A heap array of twice the rows, its entries copied."""
    bigger = np.empty(2 * heap.shape[0], dtype=heap.dtype)
    bigger[: heap.shape[0]] = heap
    return bigger
