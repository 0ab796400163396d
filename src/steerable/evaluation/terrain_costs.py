"""What a path costs in a world (docs/protocol.md, Terrain): every steered row's ``cost`` under the world's true
costs, its ``optimal_cost`` (A* over the true costs, leg by leg through the goals in the order they were given)
and ``optimal_ratio``. The world is read here to measure, never by what steers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from steerable.evaluation.protocol import EvalReport, ScenarioResult, mean_of, ratio_to_optimum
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
    """``row`` with its path's true cost, the optimum through the goals it was given, and their ratio."""
    if row.reason is not None or not row.path:
        return replace(row, cost=None, optimal_cost=None, optimal_ratio=None)
    grid = np.where(np.isfinite(costs), costs, 1.0)
    cost = path_cost(grid, np.asarray(row.path, dtype=np.int64))
    optimal = optimal_legs_cost(costs, row.path[0], list(row.goals_given), num_moves)
    ratio = ratio_to_optimum(cost, optimal) if row.success else None
    return replace(row, cost=cost, optimal_cost=optimal, optimal_ratio=ratio)


def with_costs(report: EvalReport, costs: np.ndarray, num_moves: int) -> EvalReport:
    """``report`` with every row costed (`costed_row`) and the summary's mean ratio the mean cost ratio."""
    rows = [costed_row(r, costs, num_moves) for r in report.scenarios]
    summary = replace(report.summary, mean_optimal_ratio=mean_of([r.optimal_ratio for r in rows if r.success]))
    return replace(report, scenarios=rows, summary=summary, meta={**(report.meta or {}), "moves": num_moves})
