"""The fewest moves to the nearest of a set of cells (breadth-first, compiled): how an explorer goes where it
wants to learn something. Moves as everywhere (`steerable.maps.grid_map`): 4, or 8 with no corner cut."""

from __future__ import annotations

import numba
import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Pos
from steerable.planning.move_counts import MOVE_DX, MOVE_DY


@numba.njit(cache=True, nogil=True)
def _nearest(
    passable: np.ndarray,
    wanted: np.ndarray,
    width: int,
    height: int,
    start: int,
    moves: int,
    dx: np.ndarray,
    dy: np.ndarray,
    closed: np.ndarray,
) -> np.ndarray:  # pragma: no cover  (compiled)
    size = width * height
    parent = np.full(size, -1, dtype=np.int64)
    queue = np.empty(size, dtype=np.int64)
    parent[start] = start
    queue[0] = start
    head, tail, found = 0, 1, -1
    while head < tail and found < 0:
        cell = queue[head]
        head += 1
        x, y = cell % width, cell // width
        for m in range(moves):
            nx, ny = x + dx[m], y + dy[m]
            if nx < 0 or ny < 0 or nx >= width or ny >= height:
                continue
            nxt = ny * width + nx
            if not passable[nxt] or parent[nxt] >= 0:
                continue
            if m >= 4 and (not passable[y * width + nx] or not passable[ny * width + x]):
                continue
            if closed.size > 1 and (closed[cell] >> m) & 1:
                continue
            parent[nxt] = cell
            if wanted[nxt]:
                found = nxt
                break
            queue[tail] = nxt
            tail += 1
    if found < 0:
        return np.empty(0, dtype=np.int64)
    length = 1
    cell = found
    while cell != start:
        cell = parent[cell]
        length += 1
    path = np.empty(length, dtype=np.int64)
    cell = found
    for i in range(length - 1, -1, -1):
        path[i] = cell
        cell = parent[cell]
    return path


def path_to_nearest(
    passable: np.ndarray, start: Pos, wanted: np.ndarray, *, moves: int = 4, closed: np.ndarray | None = None
) -> np.ndarray:
    """The cells ``[x, y]`` (N, 2) of a path with the fewest moves from ``start`` to the nearest ``wanted`` cell
    other than ``start`` (both (height, width) bool), start included; (0, 2) when none can be reached.
    ``closed`` (height, width) uint8, bit m set: move m (`steerable.maps.grid_map.MOVES_8`) from that cell is
    closed too (a one-way cell's wrong way)."""
    grid = np.ascontiguousarray(passable, dtype=bool)
    want = np.ascontiguousarray(wanted, dtype=bool)
    if grid.ndim != 2 or want.shape != grid.shape or moves not in (4, 8):
        raise InputError(f"passable and wanted are one (height, width) shape, moves 4 or 8; got {want.shape}")
    height, width = grid.shape
    x, y = int(start[0]), int(start[1])
    if not (0 <= x < width and 0 <= y < height) or not grid[y, x]:
        raise InputError(f"the start {[x, y]} is off the map or on a wall")
    bits = np.zeros(1, dtype=np.uint8)
    if closed is not None:
        if np.shape(closed) != grid.shape:
            raise InputError(f"closed moves are one (height, width) array like the map, got {np.shape(closed)}")
        bits = np.ascontiguousarray(closed, dtype=np.uint8).reshape(-1)
    start_cell = y * width + x
    cells = _nearest(grid.reshape(-1), want.reshape(-1), width, height, start_cell, moves, MOVE_DX, MOVE_DY, bits)
    return np.stack([cells % width, cells // width], axis=1) if cells.size else np.zeros((0, 2), dtype=np.int64)
