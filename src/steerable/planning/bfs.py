"""BFS on any map: distances between cells and shortest paths, the yardstick every evaluation and the
shaping of memory editing measure by (walls count).

Tie-break: `next_action` and `shortest_path` take the first action, in `Actions` order (up, down, left,
right), that brings the agent one step closer to the goal.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from functools import lru_cache

import numba
import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Actions, GridMap, Pos, tabulate

UNREACHABLE = -1


@numba.njit(cache=True)
def _bfs(walls: np.ndarray, x: int, y: int) -> np.ndarray:  # pragma: no cover  (compiled)
    """BFS distances (H, W) from ``(x, y)`` over the four moves, `UNREACHABLE` on walls and other regions."""
    height, width = walls.shape
    dist = np.full((height, width), -1, dtype=np.int64)
    queue = np.empty(height * width, dtype=np.int64)
    dist[y, x] = 0
    queue[0], head, tail = y * width + x, 0, 1
    while head < tail:
        cy, cx = divmod(queue[head], width)
        head += 1
        for dx, dy in ((0, -1), (0, 1), (-1, 0), (1, 0)):  # MOVES
            nx, ny = cx + dx, cy + dy
            if 0 <= nx < width and 0 <= ny < height and dist[ny, nx] == -1 and not walls[ny, nx]:
                dist[ny, nx] = dist[cy, cx] + 1
                queue[tail] = ny * width + nx
                tail += 1
    return dist


@numba.njit(cache=True)
def _longest(walls: np.ndarray) -> int:  # pragma: no cover  (compiled)
    """The longest BFS distance between two joined free cells: a BFS from every free cell."""
    height, width = walls.shape
    longest = 0
    for y in range(height):
        for x in range(width):
            if not walls[y, x]:
                longest = max(longest, _bfs(walls, x, y).max())
    return longest


def longest_shortest_path(grid_map: GridMap) -> int:
    """The most BFS steps between any two cells a path joins (0 with none): memory linear in cells, time
    cells squared (a 64 x 64 map in about 0.1 s). `all_pairs_distances` gives the same number from its table."""
    return int(_longest(np.ascontiguousarray(grid_map.wall_mask, dtype=bool)))


def bfs_distances(walls: np.ndarray, source: Pos) -> np.ndarray:
    """BFS distances (H, W) over the four moves from ``source`` on a wall mask, uncached (`distance_field`
    caches per map); `UNREACHABLE` on walls and other regions."""
    return _bfs(np.ascontiguousarray(walls, dtype=bool), int(source[0]), int(source[1]))


FIELD_CACHE_BYTES = 256 * 2**20
"""What the cache of BFS fields may hold: 256 MB, the fields of most recent use first. A 20 x 20 map's field
is 3.2 KB, so a reproduction keeps every one it asks for; a 1024 x 1024 map's is 8 MB, so 32 of them."""

_fields: OrderedDict[tuple[GridMap, Pos], np.ndarray] = OrderedDict()
_fields_held = [0]  # their bytes
_fields_lock = threading.Lock()


def _field(grid_map: GridMap, source: Pos) -> np.ndarray:
    key = (grid_map, source)
    with _fields_lock:
        if key in _fields:
            _fields.move_to_end(key)
            return _fields[key]
    if not grid_map.is_free(source):
        raise InputError(f"position {list(source)} is off the map or on a wall")
    dist = _bfs(grid_map.wall_mask, source[0], source[1])
    dist.setflags(write=False)
    with _fields_lock:
        if key not in _fields:
            _fields[key] = dist
            _fields_held[0] += dist.nbytes
        while _fields_held[0] > FIELD_CACHE_BYTES and len(_fields) > 1:
            _fields_held[0] -= _fields.popitem(last=False)[1].nbytes
    return dist


def distance_field(grid_map: GridMap, source: Pos) -> np.ndarray:
    """BFS distances from ``source`` to every cell, shape (height, width); `UNREACHABLE` on walls and islands.

    Moves are symmetric on a grid, so this is also the distance from every cell to ``source``. Cached per map.
    """
    return _field(grid_map, (int(source[0]), int(source[1])))


@lru_cache(maxsize=16)
def all_pairs_distances(grid_map: GridMap) -> np.ndarray:
    """(num_cells, num_cells) BFS distances between cells numbered ``y * width + x`` (read-only, cached).

    Every source's BFS at once, one level per step: moves are symmetric on a grid, so a cell is one step past
    the frontier when one of its neighbours is on it.
    """
    width, num_cells = grid_map.width, grid_map.width * grid_map.height
    free = np.zeros(num_cells, dtype=bool)
    neighbours = np.repeat(np.arange(num_cells)[:, None], len(Actions), axis=1)  # blocked moves stay
    for x, y in grid_map.free_cells:
        free[y * width + x] = True
        for action in Actions:
            (nx, ny), left = grid_map.step((x, y), action)
            if not left:
                neighbours[y * width + x, action] = ny * width + nx
    reached = np.diag(free)
    table = np.where(reached, 0, UNREACHABLE).astype(np.int64)
    frontier, steps = reached.copy(), 0
    while frontier.any():
        steps += 1
        frontier = frontier[:, neighbours].any(axis=2) & ~reached & free
        table[frontier] = steps
        reached |= frontier
    table.setflags(write=False)
    return table


@lru_cache(maxsize=16)
def regions(grid_map: GridMap) -> tuple[np.ndarray, np.ndarray]:
    """The map's joined regions: labels (H, W) int64, ``-1`` on walls, regions numbered in the order of their
    first cell row by row; and each region's size. Real maps have pockets no path joins. With 8 moves and no
    corner cutting the regions are the same (a diagonal move needs both straight ones free)."""
    labels, sizes, count = _flood(np.ascontiguousarray(grid_map.wall_mask))
    labels.setflags(write=False)
    return labels, sizes[:count].copy()


@numba.njit(cache=True, inline="always")
def _root(parent: np.ndarray, label: int) -> int:  # pragma: no cover  (compiled)
    """The label a provisional label was merged into, halving the path on the way."""
    while parent[label] != label:
        parent[label] = parent[parent[label]]
        label = parent[label]
    return label


@numba.njit(cache=True)
def _flood(walls: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover  (compiled)
    """Region labels (-1 on walls), regions numbered in the order of their first cell row by row, and their
    sizes; ``walls`` C-ordered. Two passes in row order over the four moves: a provisional label from the cell
    above or to the left (merged, the smaller kept, where both are free), then each cell's merged label,
    renumbered. A BFS a region measured 2.5 x as long (27 ms for 1024 x 1024): its queue visits cells out of
    order, and each takes a division for its column."""
    height, width = walls.shape
    n = height * width
    wall = walls.reshape(n)
    provisional = np.empty(n, dtype=np.int32)
    # a new label starts only beside a wall or the edge on its left: at most every other cell of a row
    parent = np.empty((width + 1) // 2 * height, dtype=np.int32)
    made = 0
    for y in range(height):
        for x in range(width):
            cell = y * width + x
            if wall[cell]:
                continue
            up = provisional[cell - width] if y > 0 and not wall[cell - width] else -1
            left = provisional[cell - 1] if x > 0 and not wall[cell - 1] else -1
            if up < 0 and left < 0:
                parent[made] = made
                provisional[cell] = made
                made += 1
            elif up < 0:
                provisional[cell] = left
            elif left < 0:
                provisional[cell] = up
            else:
                a, b = _root(parent, up), _root(parent, left)
                parent[max(a, b)] = min(a, b)
                provisional[cell] = min(a, b)
    final = np.full(made, -1, dtype=np.int64)
    labels = np.full(n, -1, dtype=np.int64)
    sizes = np.zeros(made, dtype=np.int64)
    count = 0
    for cell in range(n):
        if wall[cell]:
            continue
        root = _root(parent, provisional[cell])
        if final[root] < 0:
            final[root] = count
            count += 1
        labels[cell] = final[root]
        sizes[final[root]] += 1
    return labels.reshape(height, width), sizes, count


def distance(grid_map: GridMap, a: Pos, b: Pos) -> int:
    """Shortest number of moves from ``a`` to ``b`` (`UNREACHABLE` if walls separate them)."""
    return int(distance_field(grid_map, b)[a[1], a[0]])


def next_action(grid_map: GridMap, pos: Pos, goal: Pos) -> int:
    """The first action (up, down, left, right) that brings ``pos`` one step closer to ``goal``.

    At the goal it returns `Actions.UP` by convention; raises `InputError` if the goal is unreachable.
    """
    return descend(grid_map, distance_field(grid_map, goal), pos, goal)


def descend(grid_map: GridMap, field: np.ndarray, pos: Pos, goal: Pos) -> int:
    """`next_action` on ``goal``'s BFS ``field`` already in hand (an oracle walking many steps to one goal)."""
    here = field[pos[1], pos[0]]
    if here == UNREACHABLE:
        raise InputError(f"{list(goal)} cannot be reached from {list(pos)}")
    if here == 0:
        return int(Actions.UP)
    for action in Actions:
        nxt, left = grid_map.step(pos, action)
        if not left and field[nxt[1], nxt[0]] == here - 1:
            return int(action)
    raise AssertionError("BFS field without a descending neighbour")  # cannot happen on a consistent field


def shortest_path(grid_map: GridMap, a: Pos, b: Pos) -> list[Pos]:
    """A shortest path from ``a`` to ``b``, both included, by the tie-break of `next_action`."""
    path = [a]
    while path[-1] != b:
        nxt, _ = grid_map.step(path[-1], next_action(grid_map, path[-1], b))
        path.append(nxt)
    return path


def shortest_moves(grid_map: GridMap, cells: np.ndarray, goals: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Whether each action takes its cell one BFS step closer to its goal (cells numbered ``y * width + x``;
    the arrays broadcast, so ``actions`` (1, 4) against ``cells[:, None]`` asks of every action at once)."""
    table = all_pairs_distances(grid_map)
    return table[tabulate(grid_map).next_cell[cells, actions], goals] == table[cells, goals] - 1
