"""`steerable bench planning`: one query's cost on a real map, ours beside the tools a user would pick instead.

Per query, on the same start and goal, each planner timed over all the queries in turn:

- ``ours``: A* over the move model a ``train maps`` run learned (`MapsSubgoalNet.move_table`, looked up once
  per map and reported apart as ``model_seconds``: it is amortised over every query on the map);
- ``astar``: the same A* over the true walls (`steerable.planning.astar.astar_path`), the planner alone;
- ``pyastar2d``: compiled A* (the `bench` extra), weight 1 on free cells: with 4 moves the same problem; with
  8 its own (a diagonal costs 1 and may cut a corner), so its costs are not compared, only its time;
- ``bfs``: a whole-map BFS from the goal with 4 moves (`steerable.planning.bfs.bfs_distances`), Dijkstra
  with 8 (`steerable.planning.astar.cost_field`): what a yardstick for every cell costs;
- ``value_iteration``: the run's value iteration to its fixed point, the planner of `reproduce unseen`: every
  query on maps up to `VALUE_ITERATION_MAX_SIDE` a side, the first `ITERATION_QUERIES` up to
  `ITERATION_MAX_SIDE`, none beyond (it grows with cells x path length: 0.5 s a goal at 256 x 256).

Costs are checked equal where both answer. The moves are the run's, 4 or the benchmark's 8.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from steerable.errors import InputError, require_extra
from steerable.evaluation.controllers import VALUE_ITERATION_MAX_SIDE
from steerable.machine import machine
from steerable.maps.grid_map import GridMap, Pos
from steerable.planning.astar import astar_path, astar_path_over, cost_field
from steerable.planning.bfs import UNREACHABLE, bfs_distances, regions
from steerable.planning.pyastar import pyastar_planner
from steerable.subgoals.maps_net import MapsSubgoalNet

PLANNERS = ("ours", "astar", "pyastar2d", "bfs", "value_iteration")
ITERATION_QUERIES, ITERATION_MAX_SIDE = 10, 256


def random_queries(grid_map: GridMap, count: int, seed: int) -> list[tuple[Pos, Pos]]:
    """``count`` start-goal pairs inside the map's largest region, seeded."""
    labels, sizes = regions(grid_map)
    if not len(sizes):
        raise InputError(f"bench planning: the {grid_map.describe()} has no free cell")
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(cells), size=(count, 2))
    return [(_pos(cells[a]), _pos(cells[b])) for a, b in picks]


def _pos(yx: np.ndarray) -> Pos:
    return int(yx[1]), int(yx[0])


def _timed(planner: Callable[[Pos, Pos], float], start: Pos, goal: Pos) -> tuple[float, float]:
    began = time.perf_counter()
    cost = planner(start, goal)
    return time.perf_counter() - began, cost


def bench_planning(net: MapsSubgoalNet, grid_map: GridMap, queries: Sequence[tuple[Pos, Pos]]) -> dict[str, Any]:
    """Time every planner of `PLANNERS` on each query (after one warm-up query each: numba compiles once per
    environment). Returns the ``--json`` data: per query the seconds and cost of each, and a summary."""
    require_extra("pyastar2d", "bench", "steerable bench planning (pyastar2d is its yardstick)")

    torch.set_num_threads(1)
    moves = net.num_moves
    walls = grid_map.wall_mask
    passable = ~walls
    started = time.perf_counter()
    model = net.move_table().packed(walls)
    model_seconds = time.perf_counter() - started
    side = max(grid_map.width, grid_map.height)
    iterated = (
        len(queries) if side <= VALUE_ITERATION_MAX_SIDE else ITERATION_QUERIES if side <= ITERATION_MAX_SIDE else 0
    )
    walls_t = torch.from_numpy(np.array(walls[None]))

    def iterate(start: Pos, goal: Pos) -> float:
        values, _, _ = net.plan(walls_t, torch.tensor([goal]))
        value = float(values[0, start[1], start[0]])
        return float("inf") if value <= net.floor(walls_t) + 0.5 else -value

    def bfs(start: Pos, goal: Pos) -> float:
        if moves == 8:
            return float(cost_field(passable, goal, moves=8)[start[1], start[0]])
        step = int(bfs_distances(walls, goal)[start[1], start[0]])  # uncached: each query pays its BFS
        return float("inf") if step == UNREACHABLE else float(step)

    planners: dict[str, Callable[[Pos, Pos], float]] = {
        "ours": lambda s, g: astar_path_over(model, s, g, num_moves=moves).cost,
        "astar": lambda s, g: astar_path(passable, s, g, moves=moves).cost,
        "pyastar2d": pyastar_planner(grid_map, diagonal=moves == 8),
        "bfs": bfs,
    }
    if iterated:
        planners["value_iteration"] = iterate
    for name, planner in planners.items():  # warm up: compile
        if name != "value_iteration":
            planner(*queries[0])
    for start, goal in queries:  # and fault in the pages of the A* workspace that ours and A* share
        planners["ours"](start, goal)
    # each planner over all the queries in turn, as a user's process runs one: interleaved, each would start
    # on caches the one before it had filled (a whole-map BFS evicts A*'s workspace)
    rows: list[dict[str, Any]] = [{"start": list(start), "goal": list(goal)} for start, goal in queries]
    for name, planner in planners.items():
        for k, (start, goal) in enumerate(queries):
            if name == "value_iteration" and k >= iterated:
                continue
            seconds, cost = _timed(planner, start, goal)
            rows[k][name] = {"seconds": seconds, "cost": cost if np.isfinite(cost) else None}
    return {
        "map": grid_map.describe(),
        "width": grid_map.width,
        "height": grid_map.height,
        "moves": moves,
        "model_seconds": model_seconds,
        "value_iteration": f"on {iterated} of {len(queries)} queries"
        + ("" if iterated else f" (over {ITERATION_MAX_SIDE} a side it takes seconds a goal)"),
        "queries": rows,
        "summary": planning_summary(rows, list(planners), moves=moves),
        "machine": machine(),
    }


def planning_summary(rows: Sequence[dict[str, Any]], names: Sequence[str], *, moves: int = 4) -> dict[str, Any]:
    """Per planner the median and mean ms a query, ours over pyastar2d, and how many costs agree with A*'s
    (None for pyastar2d with 8 moves: its rule is not the benchmark's)."""
    out: dict[str, Any] = {}
    for name in names:
        timed = [r for r in rows if name in r]
        ms = [1000 * r[name]["seconds"] for r in timed]
        agree = sum(_same_cost(r[name]["cost"], r["astar"]["cost"]) for r in timed)
        out[name] = {
            "median_ms": float(np.median(ms)),
            "mean_ms": float(np.mean(ms)),
            "costs_equal_astar": None if name == "pyastar2d" and moves == 8 else agree,
            "queries": len(timed),
        }
    out["ours_over_pyastar2d"] = out["ours"]["mean_ms"] / out["pyastar2d"]["mean_ms"]
    out["queries"] = len(rows)
    return out


def _same_cost(a: float | None, b: float | None) -> bool:
    """Equal costs; float sums of sqrt 2 (value iteration's, Dijkstra's) to 1e-6."""
    return a == b or (a is not None and b is not None and abs(a - b) <= 1e-6 * max(1.0, abs(b)))


def planning_table(data: dict[str, Any]) -> str:
    """The summary as lines to print."""
    s = data["summary"]
    lines = [
        f"{data['map']}: {s['queries']} queries, {data.get('moves', 4)} moves; the move model took "
        f"{data['model_seconds'] * 1000:.0f} ms once; value iteration {data['value_iteration']}",
        f"{'planner':<16} {'median ms':>10} {'mean ms':>9} {'cost = A*':>10}",
    ]
    for name in PLANNERS:
        if name in s:
            equal = s[name]["costs_equal_astar"]
            row, agree = s[name], "-" if equal is None else f"{equal}/{s[name]['queries']}"
            lines.append(f"{name:<16} {row['median_ms']:>10.3f} {row['mean_ms']:>9.3f} {agree:>10}")
    lines.append(f"ours / pyastar2d (mean): {s['ours_over_pyastar2d']:.2f} x")
    return "\n".join(lines)
