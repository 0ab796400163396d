"""Our A* with per-cell costs (`steerable.planning.weighted.weighted_path`) beside pyastar2d's on the same
queries, one process, the two taking turns query by query; and the maps it is measured on.

pyastar2d's rule is ours with 4 moves (a move costs the weight of the cell it enters), but it needs weights of
at least 1 and walls as inf, in float32: its weights are the costs over their least, so its costs are ours over
the least cost (to float32 rounding of the weights), which `bench_weighted` checks on every query. Its 8 moves
are not ours (a diagonal pays the cell's weight and may cut a corner): with 8 moves both are timed and the
costs not compared. pyastar2d takes ``(row, column)``; ours ``(x, y)``.

The maps: Moving AI maps of at least 512 a side tiled to `SIDE` x `SIDE` (`tiled_passable`), with smooth random
costs in [1, 6] (`smooth_costs`: white noise blurred by boxes, stretched to the range) and queries between
cells of the largest region (`steerable.bench.planners.random_queries`). `bench_shared_maps` runs it over
the shared maps and prints the summary as JSON:

    flock /tmp/cpu.lock python -m steerable.bench.weighted   # maps from $STEERABLE_MAPS
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from steerable.bench.planners import random_queries
from steerable.errors import require_extra
from steerable.machine import machine
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.wallset import WallSet
from steerable.planning.weighted import weighted_path, weighted_path_cost

SIDE = 1024
MIN_SIDE = 512
"""A shared map is tiled to `SIDE` only if it is at least this large on both sides (tiles of small maps would
make a map of repeats)."""


def bench_weighted(
    passable: np.ndarray, costs: np.ndarray, queries: Sequence[tuple[Pos, Pos]], *, moves: int = 4
) -> dict[str, Any]:
    """Time `weighted_path` and ``pyastar2d.astar_path`` on each ``(start, goal)`` (``(x, y)``) in turn, after
    one untimed query each (numba compiles once per environment). Returns per query the seconds of each and
    our cost, and the median and mean ms a query of each with ours over pyastar2d's. With 4 moves, raises
    `RuntimeError` where pyastar2d's cost (its path's, over its weights) differs from ours over the least cost."""
    require_extra("pyastar2d", "bench", "bench_weighted (pyastar2d is its yardstick)")
    import pyastar2d

    grid = np.asarray(passable, dtype=bool)
    cell_costs = np.asarray(costs, dtype=np.float64)
    least = float(cell_costs[grid].min())
    weights = np.where(grid, cell_costs / least, np.inf).astype(np.float32)
    checked_weights = np.where(grid, weights, 1.0).astype(np.float64)
    diagonal = moves == 8

    def ours(start: Pos, goal: Pos) -> float:
        return weighted_path(grid, cell_costs, start, goal, moves=moves).cost

    def theirs(start: Pos, goal: Pos) -> np.ndarray | None:
        return pyastar2d.astar_path(weights, (start[1], start[0]), (goal[1], goal[0]), allow_diagonal=diagonal)

    ours(*queries[0])
    theirs(*queries[0])
    rows: list[dict[str, Any]] = []
    ours_ms, their_ms = [], []
    for start, goal in queries:
        began = time.perf_counter()
        cost = ours(start, goal)
        ours_seconds = time.perf_counter() - began
        began = time.perf_counter()
        their_path = theirs(start, goal)
        their_seconds = time.perf_counter() - began
        if not diagonal:
            their_cost = math.inf if their_path is None else weighted_path_cost(checked_weights, their_path[:, ::-1])
            if not math.isclose(cost / least, their_cost, rel_tol=1e-6):
                raise RuntimeError(f"from {start} to {goal} our cost {cost} / {least} is not pyastar2d's {their_cost}")
        rows.append(
            {"start": list(start), "goal": list(goal), "cost": cost, "ours": ours_seconds, "pyastar2d": their_seconds}
        )
        ours_ms.append(1000 * ours_seconds)
        their_ms.append(1000 * their_seconds)
    return _summary(rows, np.array(ours_ms), np.array(their_ms), grid.shape, moves)


def _summary(
    rows: list[dict[str, Any]], ours_ms: np.ndarray, their_ms: np.ndarray, shape: tuple[int, ...], moves: int
) -> dict[str, Any]:
    """`bench_weighted`'s answer: the rows and the medians, means and ratios."""
    return {
        "height": shape[0],
        "width": shape[1],
        "moves": moves,
        "costs_compared": moves == 4,
        "queries": rows,
        "ours_median_ms": float(np.median(ours_ms)),
        "ours_mean_ms": float(ours_ms.mean()),
        "pyastar2d_median_ms": float(np.median(their_ms)),
        "pyastar2d_mean_ms": float(their_ms.mean()),
        "ratio_median": float(np.median(ours_ms) / np.median(their_ms)),
        "ratio_mean": float(ours_ms.mean() / their_ms.mean()),
        "ratio_per_query_median": float(np.median(ours_ms / their_ms)),
    }


def weighted_table(data: dict[str, Any]) -> str:
    """`bench_weighted`'s summary as lines to print."""
    compared = (
        "every cost equal to pyastar2d's" if data["costs_compared"] else "costs not compared (its 8 moves differ)"
    )
    return "\n".join(
        [
            f"{data.get('map', 'map')} ({data['width']} x {data['height']}): {len(data['queries'])} queries, "
            f"{data['moves']} moves, over {data.get('planned', 'costs')}; {compared}",
            f"{'planner':<12} {'median ms':>10} {'mean ms':>9}",
            f"{'ours':<12} {data['ours_median_ms']:>10.3f} {data['ours_mean_ms']:>9.3f}",
            f"{'pyastar2d':<12} {data['pyastar2d_median_ms']:>10.3f} {data['pyastar2d_mean_ms']:>9.3f}",
            f"ours / pyastar2d: {data['ratio_mean']:.2f} x (mean), {data['ratio_per_query_median']:.2f} x "
            "(median of per-query ratios)",
        ]
    )


def tiled_passable(path: Path, side: int = SIDE) -> np.ndarray:
    """A Moving AI map's free cells tiled to ``side`` x ``side`` (cut where the tiles overrun)."""
    walls = GridMap.from_file(path).wall_mask
    times = (math.ceil(side / walls.shape[0]), math.ceil(side / walls.shape[1]))
    return ~np.tile(walls, times)[:side, :side]


def smooth_costs(
    shape: tuple[int, int], seed: int, *, low: float = 1.0, high: float = 6.0, radius: int = 16
) -> np.ndarray:
    """Costs in [``low``, ``high``] that change smoothly: uniform noise blurred three times by a box of
    2 ``radius`` + 1 cells along each axis, then stretched so its least is ``low`` and its most ``high``."""
    noise = np.random.default_rng(seed).random(shape)
    for _ in range(3):
        for axis in (0, 1):
            noise = _box_blur(noise, radius, axis)
    return low + (high - low) * (noise - noise.min()) / (noise.max() - noise.min())


def _box_blur(values: np.ndarray, radius: int, axis: int) -> np.ndarray:
    """The mean over a box of 2 ``radius`` + 1 cells along ``axis``, the edges repeated."""
    padded = np.pad(values, [(radius, radius) if a == axis else (0, 0) for a in range(2)], mode="edge")
    sums = np.cumsum(padded, axis=axis)
    sums = np.insert(sums, 0, 0.0, axis=axis)
    n = values.shape[axis]
    width = 2 * radius + 1
    return (np.take(sums, range(width, width + n), axis=axis) - np.take(sums, range(n), axis=axis)) / width


def bench_shared_maps() -> None:
    """The benchmark over every shared map of at least `MIN_SIDE` a side, 100 queries each (seed 1), 4 moves."""
    from steerable.maps.movingai import benchmark_folder

    folder = benchmark_folder(None)
    results = {}
    for path in sorted(folder.glob("*.map")):
        found = GridMap.from_file(path)
        if min(found.width, found.height) < MIN_SIDE:
            continue
        passable = tiled_passable(path)
        grid_map = GridMap(SIDE, SIDE, walls=WallSet(~passable))
        data = bench_weighted(passable, smooth_costs(passable.shape, 0), random_queries(grid_map, 100, 1))
        results[path.stem] = {k: v for k, v in data.items() if k != "queries"}
        print(path.stem, json.dumps(results[path.stem]), flush=True)
    print(json.dumps({"maps": results, "machine": machine()}, indent=1))


if __name__ == "__main__":
    bench_shared_maps()
