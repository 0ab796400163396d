"""What a path costs in a world (docs/protocol.md, Terrain): every steered row's ``cost`` under the world's true
costs, its ``optimal_cost`` (A* over the true costs, leg by leg through the goals in the order they were given)
and ``optimal_ratio``; and `measured`, a controller's scenarios steered and summed up so. The world is read here
to measure, never by what steers."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from steerable.evaluation.controllers import Controller
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.results import EvalReport, ScenarioResult, mean_of, ratio_to_optimum
from steerable.evaluation.scenarios import ScenarioSet
from steerable.maps.grid_map import Pos
from steerable.planning.astar import astar_path
from steerable.planning.weighted import weighted_path_cost as path_cost


def optimal_legs_cost(costs: np.ndarray, start: Pos, goals: list[Pos], num_moves: int) -> float:
    """The least cost from ``start`` through ``goals`` in their order, over ``costs`` (inf on walls)."""
    passable = np.isfinite(costs)
    grid = np.where(passable, costs, 1.0)
    total, here = 0.0, start
    for goal in goals:
        total += astar_path(passable, here, goal, moves=num_moves, costs=grid).cost
        here = goal
    return total


def costed_row(row: ScenarioResult, costs: np.ndarray, num_moves: int) -> ScenarioResult:
    """``row`` with its path's true cost, the optimum through the goals it was given, and their ratio. A bump
    (the same cell twice) costs nothing, and a path that left the map is costed up to its edge."""
    if row.reason is not None or not row.path:
        return replace(row, cost=None, optimal_cost=None, optimal_ratio=None)
    grid = np.where(np.isfinite(costs), costs, 1.0)
    path = np.asarray(row.path, dtype=np.int64)
    height, width = grid.shape
    on_map = (path[:, 0] >= 0) & (path[:, 0] < width) & (path[:, 1] >= 0) & (path[:, 1] < height)
    path = path[: int(np.argmin(on_map)) if not on_map.all() else len(path)]  # up to where it left the map
    moved = np.concatenate([[True], np.any(path[1:] != path[:-1], axis=1)])  # a bump stays put, at no cost
    cost = path_cost(grid, path[moved])
    optimal = optimal_legs_cost(costs, row.path[0], list(row.goals_given), num_moves)
    ratio = ratio_to_optimum(cost, optimal) if row.success else None
    return replace(row, cost=cost, optimal_cost=optimal, optimal_ratio=ratio)


def with_costs(report: EvalReport, costs: np.ndarray, num_moves: int) -> EvalReport:
    """``report`` with every row costed (`costed_row`) and the summary's mean ratio the mean cost ratio."""
    rows = [costed_row(r, costs, num_moves) for r in report.scenarios]
    summary = replace(report.summary, mean_optimal_ratio=mean_of([r.optimal_ratio for r in rows if r.success]))
    return replace(report, scenarios=rows, summary=summary, meta={**(report.meta or {}), "moves": num_moves})


def measured(controller: Controller, scenario_set: ScenarioSet, costs: np.ndarray) -> dict[str, Any]:
    """Steer ``scenario_set`` and measure every path's true cost over the optimum (through the same goals)."""
    began = time.perf_counter()
    report = evaluate(controller, scenario_set, yardstick=False)
    seconds = time.perf_counter() - began
    report = with_costs(report, costs, controller.num_moves)
    ratios = [r.optimal_ratio for r in report.scenarios if r.success and r.optimal_ratio is not None]
    return {
        "scenarios": len(report.scenarios),
        "success": report.summary.success_rate,
        "mean_cost_ratio": float(np.mean(ratios)) if ratios else None,
        "within_1_02": float(np.mean([r <= 1.02 for r in ratios])) if ratios else None,
        "max_cost_ratio": float(np.max(ratios)) if ratios else None,
        "steer_ms_per_scenario": 1000 * seconds / max(len(report.scenarios), 1),
    }
