"""Exploration by novelty: a walker that prefers the move whose last result is the least-visited cell.

It senses only where its moves took it (no map), as the paper's agent does: it remembers, per cell and move,
the cell the move led to last time, and counts its visits. The map-conditioned method (`steerable train maps`)
explores each training map with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steerable.maps.grid_map import GridMap


@dataclass
class Walk:
    """One exploration walk: transitions ``(x, y, action, x', y')`` and whether each left the map."""

    rows: np.ndarray
    off: np.ndarray
    visits: np.ndarray
    """(H, W) visit counts."""


def novelty_walk(
    grid_map: GridMap, steps: int, rng: np.random.Generator, epsilon: float, *, num_moves: int = 4
) -> Walk:
    """A novelty-seeking walk over ``num_moves`` moves (4, or the 8 of `MOVES_8`). Each move is scored by the
    visits of the cell it led to last time (a move never tried scores 0, one that stayed put or left the map
    scores high), and the least-scored is taken, ties at random; ``epsilon`` of the moves are drawn at random.
    The walk only remembers what it saw: no map."""
    free = grid_map.free_cells
    pos = free[int(rng.integers(len(free)))]
    width = grid_map.width
    outcome = np.full((grid_map.height * width, num_moves), -1, dtype=np.int64)  # cell a move led to; -1 untried
    visits = np.zeros((grid_map.height, grid_map.width), dtype=np.int64)
    flat = visits.reshape(-1)
    visits[pos[1], pos[0]] += 1
    rows = np.zeros((steps, 5), dtype=np.int64)
    off = np.zeros(steps, dtype=bool)
    stuck = steps + 1
    for t in range(steps):
        cell = pos[1] * width + pos[0]
        if rng.random() < epsilon:
            action = int(rng.integers(num_moves))
        else:
            led = outcome[cell]
            score = np.where(led < 0, 0, np.where(led == cell, stuck, flat[np.maximum(led, 0)]))
            least = np.flatnonzero(score == score.min())
            action = int(least[rng.integers(len(least))])
        nxt, left = grid_map.step(pos, action)
        outcome[cell, action] = nxt[1] * width + nxt[0]
        rows[t] = (pos[0], pos[1], action, nxt[0], nxt[1])
        off[t] = left
        pos = nxt
        visits[pos[1], pos[0]] += 1
    return Walk(rows, off, visits)
