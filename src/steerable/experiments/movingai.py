"""`steerable reproduce movingai`: the Moving AI benchmark steered by the map-conditioned method.

Two ``train maps`` runs, one with the paper's 4 moves and one with the benchmark's 8, learn on generated maps
of 7 to 12 cells a side and never see a benchmark map. A third, the ablation, learns 8 moves with the move
model taught by the Bellman error alone (``MapsConfig.move_supervision = 0``, as it was before the move model
had a loss of its own): on every map the report counts the moves each model gets wrong, which is why it
falls short. Each then steers queries of every ``.scen`` file in
the folder (spread over the file, its longest bucket included), by A* over the move model it learned. A query
is optimal when its cost equals the optimum: the file's length to its tolerance with 8 moves, BFS's with 4.
Every path is checked move by move (`illegal_moves`). Time per query: `steerable evaluate --scen` as a whole
(the yardstick's walk included), and pyastar2d on the same query (the `bench` extra; 4 moves, the
problem it solves: its diagonals cut corners).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from steerable.errors import InputError
from steerable.experiments.parallel import Budget, results_of
from steerable.maps.grid_map import MOVES_8, GridMap
from steerable.maps.movingai import read_scen, scen_map_path
from steerable.methods.maps.config import MapsConfig
from steerable.methods.maps.run import MapsRun
from steerable.methods.maps.train import train_maps
from steerable.subgoals.maps_net import MapsSubgoalNet, move_model_errors

FAMILIES = ("game", "street", "maze", "room", "random", "warehouse", "empty")
VARIANTS = {"moves_8": (8, 1.0), "moves_4": (4, 1.0), "moves_8_bellman": (8, 0.0)}
"""Each run of the reproduction: its moves and its ``move_supervision`` (the last is the ablation)."""
FIGURE_MAPS = ("den312d", "Berlin_1_256", "maze-128-128-2")


BUDGETS = {"full": {"episodes": 1500, "queries": 100}, "quick": {"episodes": 700, "queries": 20}}
"""How much of the benchmark (`budget_of`): training maps per run and queries per scenario file."""


PREFIXES = {
    **{"berlin": "street", "boston": "street", "paris": "street", "32room": "room"},
    **{family: family for family in ("maze", "room", "random", "warehouse", "empty")},
}
"""The family of a map whose name begins so (a game map's name says none)."""


def family_of(map_name: str) -> str:
    """The benchmark family of a map, from its name."""
    return next((family for prefix, family in PREFIXES.items() if map_name.lower().startswith(prefix)), "game")


def spread_queries(count: int, wanted: int) -> list[int]:
    """``wanted`` query indices spread evenly over a file of ``count`` (sorted by bucket, so the last, the
    longest bucket's, is always among them)."""
    return sorted({int(i) for i in np.linspace(0, count - 1, min(wanted, count))})


def illegal_moves(grid_map: GridMap, path: list[list[int]], num_moves: int) -> int:
    """Steps of ``path`` that are not one legal move (of the first ``num_moves`` of `MOVES_8`) to a new cell."""
    bad = 0
    for (x, y), (nx, ny) in itertools.pairwise(path):
        offset = (nx - x, ny - y)
        if offset == (0, 0):
            continue  # a bump stays put: legal, and counted in the cost as nothing
        if offset not in MOVES_8[:num_moves] or grid_map.step((x, y), MOVES_8.index(offset)) != ((nx, ny), False):
            bad += 1
    return bad


def reproduce_movingai(
    maps_dir: str | Path, *, budget: Budget, log: Callable[[str], None] = lambda line: None
) -> dict[str, Any]:
    """Train the two runs, steer every scenario file of ``maps_dir``; returns the ``results.json`` data."""
    from steerable.evaluation.steering import steer_queries

    maps_dir = Path(maps_dir)
    scens = sorted(maps_dir.glob("*.scen"))
    if not scens:
        raise InputError(f"{maps_dir}: no .scen files (the Moving AI maps and their scenario files)")
    started = time.perf_counter()
    runs = {}
    for key, (moves, supervision) in VARIANTS.items():
        config = MapsConfig(episodes=budget.episodes, moves=moves, seed=0, move_supervision=supervision)
        result = train_maps(config)
        runs[key] = MapsRun.of_result(result)
        log(f"trained {key} on {budget.episodes} maps in {result.summary['train_seconds']:.0f} s")
    files = []
    for scen_path in scens:
        scen = read_scen(scen_path)
        map_path = scen_map_path(scen)
        grid_map = GridMap.from_file(map_path)
        picked = spread_queries(len(scen.queries), budget.queries)
        entry: dict[str, Any] = {
            "scen": scen_path.name,
            "map": map_path.stem,
            "family": family_of(map_path.stem),
            "size": [grid_map.width, grid_map.height],
            "queries": len(picked),
        }
        for key, run in runs.items():
            moves = run.config.moves
            began = time.perf_counter()
            report = steer_queries(scen_path, run=run, select=picked)
            seconds = time.perf_counter() - began
            rows = [r.to_json() for r in report.scenarios]
            assert isinstance(run.net, MapsSubgoalNet)
            entry[key] = {
                "optimal": sum(
                    _optimal(r, scen.tolerance_of(scen.queries[i].optimal)) for r, i in zip(rows, picked, strict=True)
                ),
                "success": sum(r["success"] for r in rows),
                "illegal_moves": sum(illegal_moves(grid_map, r["path"], moves) for r in rows),
                "seconds_per_query": seconds / len(rows),
                "paths": [r["path"] for r in rows[-3:]] if map_path.stem in FIGURE_MAPS and key == "moves_8" else [],
                "model_errors": move_model_errors(run.net, torch.from_numpy(np.array(grid_map.wall_mask[None]))),
            }
        chosen = [scen.queries[i] for i in picked]
        entry["pyastar2d_seconds_per_query"] = _pyastar_seconds(grid_map, chosen)
        entry["pyastar2d_diagonal_seconds_per_query"] = _pyastar_seconds(grid_map, chosen, diagonal=True)
        files.append(entry)
        log(
            f"{scen_path.name}: 8 moves {entry['moves_8']['optimal']}/{len(picked)} optimal, "
            f"4 moves {entry['moves_4']['optimal']}/{len(picked)}, "
            f"8 moves by the Bellman error alone {entry['moves_8_bellman']['optimal']}/{len(picked)}"
        )
    return results_of(
        "movingai",
        started,
        budget={"episodes": budget.episodes, "queries": budget.queries},
        files=files,
        train={key: run.summary for key, run in runs.items()},
    )


def _optimal(row: dict[str, Any], tolerance: float) -> bool:
    """Cost equal to the optimum (the file's with 8 moves, to its tolerance; BFS's with 4, exactly)."""
    if not row["success"] or row.get("optimal_cost") is None:
        return False
    return abs(row["cost"] - row["optimal_cost"]) <= tolerance


def _pyastar_seconds(grid_map: GridMap, queries: list[Any], *, diagonal: bool = False) -> float | None:
    from steerable.planning.pyastar import pyastar_planner

    try:
        plan = pyastar_planner(grid_map, diagonal=diagonal)
    except ImportError:
        return None
    began = time.perf_counter()
    for q in queries:
        plan(q.start, q.goal)
    return (time.perf_counter() - began) / len(queries)
