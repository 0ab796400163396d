"""The yardstick: BFS distances and shortest paths on any map, and the orders in which sub-goals are given.

Tie-breaks are deterministic everywhere:

- `next_action` and `shortest_path` take the first action, in `Actions` order (up, down, left, right),
  that brings the agent one step closer to the goal.
- `nearest_order` takes, among the nearest remaining sub-goals, the one listed first.
- `optimal_order` returns the lexicographically smallest order (by listed index) among all shortest tours.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Sequence
from enum import StrEnum
from functools import lru_cache

import numpy as np

from steerable.envs.maps import MOVES, Actions, GridMap, Pos
from steerable.errors import InputError

UNREACHABLE = -1
MAX_OPTIMAL_SUBGOALS = 12
"""`optimal_order` is exact (Held-Karp, O(2^n n^2)); beyond this many sub-goals it refuses."""


class Order(StrEnum):
    """In which order a scenario's sub-goals are given (SPEC, Test protocol)."""

    NEAREST = "nearest"
    """The remaining sub-goal nearest the agent (shortest-path distance), chosen anew after each one."""
    GIVEN = "given"
    """As listed in the scenario."""
    OPTIMAL = "optimal"
    """The order with the shortest total BFS distance from the start through all sub-goals to the target."""


@lru_cache(maxsize=8192)
def _field(grid_map: GridMap, source: Pos) -> np.ndarray:
    dist = np.full((grid_map.height, grid_map.width), UNREACHABLE, dtype=np.int64)
    if not grid_map.is_free(source):
        raise InputError(f"position {list(source)} is off the map or on a wall")
    dist[source[1], source[0]] = 0
    queue = deque([source])
    while queue:
        x, y = queue.popleft()
        here = dist[y, x]
        for dx, dy in MOVES:
            nx, ny = x + dx, y + dy
            if 0 <= nx < grid_map.width and 0 <= ny < grid_map.height and dist[ny, nx] == UNREACHABLE:
                if (nx, ny) in grid_map.walls:
                    continue
                dist[ny, nx] = here + 1
                queue.append((nx, ny))
    dist.setflags(write=False)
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


def distance(grid_map: GridMap, a: Pos, b: Pos) -> int:
    """Shortest number of moves from ``a`` to ``b`` (`UNREACHABLE` if walls separate them)."""
    return int(distance_field(grid_map, b)[a[1], a[0]])


def next_action(grid_map: GridMap, pos: Pos, goal: Pos) -> int:
    """The first action (up, down, left, right) that brings ``pos`` one step closer to ``goal``.

    At the goal it returns `Actions.UP` by convention; raises `InputError` if the goal is unreachable.
    """
    field = distance_field(grid_map, goal)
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


def nearest_index(grid_map: GridMap, pos: Pos, candidates: Sequence[Pos], pending: Sequence[int]) -> int:
    """Of the ``pending`` indices into ``candidates``, the nearest to ``pos``; ties go to the lowest index."""
    field = distance_field(grid_map, pos)

    def key(i: int) -> tuple[int, int]:
        d = int(field[candidates[i][1], candidates[i][0]])
        return (d if d != UNREACHABLE else np.iinfo(np.int64).max, i)

    return min(pending, key=key)


def nearest_order(grid_map: GridMap, start: Pos, subgoals: Sequence[Pos]) -> list[int]:
    """The paper's order: from the start, repeatedly the nearest remaining sub-goal (ties: listed first)."""
    order: list[int] = []
    pending = list(range(len(subgoals)))
    pos = start
    while pending:
        i = nearest_index(grid_map, pos, subgoals, pending)
        order.append(i)
        pending.remove(i)
        pos = subgoals[i]
    return order


def optimal_order(grid_map: GridMap, start: Pos, subgoals: Sequence[Pos], target: Pos) -> list[int]:
    """The order through all sub-goals with the shortest total distance from start to target (exact).

    Held-Karp dynamic programming; among equally short tours the lexicographically smallest order wins.
    """
    n = len(subgoals)
    if n > MAX_OPTIMAL_SUBGOALS:
        raise InputError(f"the optimal order is exact and takes at most {MAX_OPTIMAL_SUBGOALS} sub-goals, got {n}")
    if n == 0:
        return []
    inf = 10**18  # Python ints: sums of "unreachable" never overflow

    def d(a: Pos, b: Pos) -> int:
        value = distance(grid_map, a, b)
        return inf if value == UNREACHABLE else value

    between = [[d(a, b) for b in subgoals] for a in subgoals]
    to_target = [d(g, target) for g in subgoals]
    full = (1 << n) - 1
    # cost_to_go[mask][i]: shortest rest of the tour standing on sub-goal i with `mask` (which holds i) visited.
    cost_to_go = [[inf] * n for _ in range(1 << n)]
    cost_to_go[full] = to_target
    for mask in sorted(range(1 << n), key=lambda m: -m.bit_count()):
        if mask == full:
            continue
        for i in range(n):
            if mask >> i & 1:
                cost_to_go[mask][i] = min(
                    between[i][j] + cost_to_go[mask | 1 << j][j] for j in range(n) if not mask >> j & 1
                )
    order: list[int] = []
    mask, pos_cost = 0, [d(start, g) for g in subgoals]
    while mask != full:
        choices = [j for j in range(n) if not mask >> j & 1]
        best = min(choices, key=lambda j: (pos_cost[j] + cost_to_go[mask | 1 << j][j], j))
        order.append(best)
        mask |= 1 << best
        pos_cost = between[best]
    return order


def schedule(order: Order, grid_map: GridMap, start: Pos, subgoals: Sequence[Pos], target: Pos) -> list[int]:
    """The order in which the sub-goals are planned to be given, as indices into ``subgoals``."""
    if order is Order.NEAREST:
        return nearest_order(grid_map, start, subgoals)
    if order is Order.GIVEN:
        return list(range(len(subgoals)))
    return optimal_order(grid_map, start, subgoals, target)


def tour_steps(grid_map: GridMap, start: Pos, waypoints: Sequence[Pos], target: Pos) -> int:
    """Shortest number of moves from ``start`` through ``waypoints`` in that order to ``target``."""
    points = [start, *waypoints, target]
    total = 0
    for a, b in itertools.pairwise(points):
        step = distance(grid_map, a, b)
        if step == UNREACHABLE:
            raise InputError(f"{list(b)} cannot be reached from {list(a)}")
        total += step
    return total
