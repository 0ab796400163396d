"""D_s as transitions, for the map-conditioned method: a walk in both directions, and its hindsight returns.

Forward, the walk's own moves ``(x, y, a, x', y')``; backward, the reverse of every real move, its action named
by the inverse module (`reversed_moves`). Bellman backups learn from these transitions directly (``loss="td"``,
ours); the paper's SIL loss learns from hindsight returns edited from the walk in both directions
(`hindsight_returns`, the "future" strategy, and `shaped_returns`, the paper's shaping). The same editing of
one map's walks into return-labelled samples is `steerable.subgoals.editing`, which the paper's method uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steerable.agent.inverse import CrossMapInverseLearner
from steerable.maps.generate import MAX_SIDE
from steerable.maps.grid_map import GridMap
from steerable.subgoals.editing import Segments, first_arrivals


@dataclass
class MapSamples:
    """D_s's samples on one map."""

    walls: np.ndarray
    transitions: np.ndarray
    """(N, 5) ``x, y, action, x', y'``: the walk's own and, bi-directional, the reversed moves."""
    off: np.ndarray
    goals: np.ndarray
    """(G, 2) hindsight sub-goals: the cells the walk visited."""
    returns: np.ndarray | None
    """``sil``: (M, 6) ``x, y, action, gx, gy, R`` with R = -(steps to the first arrival at g)."""


def hindsight_returns(rows: np.ndarray, rng: np.random.Generator, per_step: int) -> np.ndarray:
    """Forward editing of one walk (``rows`` as in `Walk`), the "future" strategy: for each step t, sub-goals
    g = p_u (u > t) and R = -(u* - t), u* the first arrival at g after t (`editing.first_arrivals`, the
    paper's method's editing code); a goal where the agent stands is dropped."""
    if not len(rows):
        return np.zeros((0, 6), dtype=np.int64)
    cells = np.concatenate([rows[:, :2], rows[-1:, 3:5]])  # p_0 .. p_T
    keys = cells[:, 1] * (MAX_SIDE + 1) + cells[:, 0]
    steps = len(rows)
    t = np.repeat(np.arange(steps), per_step)
    u = np.concatenate([rng.integers(s + 1, steps + 1, size=per_step) for s in range(steps)])
    here, first = first_arrivals(Segments.of([keys], [rows[:, 2]], [0]), np.zeros(len(t), dtype=np.int64), t, u)
    keep = keys[first] != keys[here]
    out = np.column_stack([rows[t, :3], cells[first], -(first - t)])[keep]
    return out.astype(np.int64).reshape(-1, 6)


def shaped_returns(returns: np.ndarray, grid_map: GridMap) -> np.ndarray:
    """The paper's shaping of hindsight returns ``(x, y, a, gx, gy, R)``, R = -steps: one more step's penalty
    for every step beyond the BFS shortest path from (x, y) to the sub-goal, ``R + (dist_short - steps)``."""
    from steerable.planning.bfs import all_pairs_distances

    if not len(returns):
        return returns
    distances = all_pairs_distances(grid_map)
    here = grid_map.cells_of(returns[:, :2])
    goal = grid_map.cells_of(returns[:, 3:5])
    shaped = returns.copy()
    shaped[:, 5] = returns[:, 5] + (distances[here, goal] + returns[:, 5])
    return shaped


def reversed_moves(rows: np.ndarray, inverse: CrossMapInverseLearner) -> np.ndarray:
    """The reverse (s', a_hat, s) of every real move (s, a, s'), a_hat = argmax f(s', s)."""
    if not len(rows):
        return rows
    actions = inverse.predict(rows[:, 3:5], rows[:, :2])
    return np.column_stack([rows[:, 3:5], actions, rows[:, :2]])


def wrong_reverse_moves(rows: np.ndarray, grid_map: GridMap) -> int:
    """How many reversed moves ``(x, y, a, x', y')`` the map says do not lead where they claim."""
    return sum(grid_map.step((int(r[0]), int(r[1])), int(r[2]))[0] != (int(r[3]), int(r[4])) for r in rows)
