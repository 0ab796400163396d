"""The orders in which a scenario's sub-goals are given, and the shortest tours they are measured against
(distances are BFS, `steerable.planning.bfs`).

Tie-breaks are deterministic: `nearest_order` takes, among the nearest remaining sub-goals, the one listed
first; `optimal_order` returns the lexicographically smallest order (by listed index) among all shortest tours.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from enum import StrEnum

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import GridMap, Pos
from steerable.planning.bfs import UNREACHABLE, distance, distance_field

MAX_OPTIMAL_SUBGOALS = 12
"""`optimal_order` is exact (Held-Karp, O(2^n n^2)); beyond this many sub-goals it refuses."""


class Order(StrEnum):
    """In which order a scenario's sub-goals are given (docs/protocol.md, Test protocol)."""

    NEAREST = "nearest"
    """The remaining sub-goal nearest the agent (shortest-path distance), chosen anew after each one."""
    GIVEN = "given"
    """As listed in the scenario."""
    OPTIMAL = "optimal"
    """The order with the shortest total BFS distance from the start through all sub-goals to the target."""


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
