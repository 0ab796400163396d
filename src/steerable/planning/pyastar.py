"""pyastar2d, the compiled A* a user would pick instead of ours, behind a planner's signature: the yardstick
that `steerable bench planning` and `reproduce movingai` time ours beside (the `bench` extra)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from steerable.maps.grid_map import GridMap, Pos


def pyastar_planner(grid_map: GridMap, *, diagonal: bool = False) -> Callable[[Pos, Pos], float]:
    """pyastar2d on ``grid_map`` with 4 moves, weight 1 on free cells: a query's steps (inf with no path).
    ``diagonal``: its 8 moves, which are not the benchmark's (a diagonal costs 1 and may cut a corner), timed
    only beside our 8. `ImportError` without the `bench` extra."""
    import pyastar2d

    weights = np.where(grid_map.wall_mask, np.inf, 1.0).astype(np.float32)

    def plan(start: Pos, goal: Pos) -> float:
        path = pyastar2d.astar_path(weights, (start[1], start[0]), (goal[1], goal[0]), allow_diagonal=diagonal)
        return float("inf") if path is None else float(len(path) - 1)

    return plan
