"""Measuring over many rollouts, with the world's chance (docs/protocol.md, Effects).

Each scenario is played ``rollouts`` times: its sub-goals in the file's order, then its target, each leg a
budget of steps; every move drawn from the world's truth (`steerable.planning.effects`: its slips from this
module's own generator, seeded by ``seed``), the controller told nothing but where it landed and, on a bump,
that it bumped. A rollout succeeds when it reaches every goal in order with no hazard entered; one that meets a
hazard ends on the hazard's cell, and one that stays on one cell `STUCK` moves in a row fails there. Its cost
is the true cost of its moves (no observation noise: what the moves cost). Beside them, the physical limit:
the least expected cost over the true world (value iteration, leg by leg, `optimal_expected_cost`) and
whether that policy is sure to arrive (``optimal_success``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from steerable.errors import InputError
from steerable.evaluation.controllers import Controller
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.maps.grid_map import Pos
from steerable.planning.effects import Effects, leg_policy
from steerable.seeding import derive_seed

STUCK = 50
"""A rollout that stays on one cell this many moves in a row (bumping into a ledge's wrong way, say) is stuck:
it fails there."""


@dataclass(frozen=True)
class Rollout:
    """One play of a scenario: every cell stood on (a bump: the same cell twice), whether it succeeded, its true
    cost, and the hazard it ended on, if one."""

    path: list[Pos]
    success: bool
    cost: float
    hazard: bool

    def to_json(self) -> dict[str, Any]:
        return {"path": [list(p) for p in self.path], "success": self.success, "cost": self.cost}


def optimal_expected(truth: Effects, scenario: Scenario) -> tuple[float | None, bool]:
    """The least expected cost through the scenario's goals in order over ``truth``, and whether the optimal
    policy is sure to arrive (where it is not, no expected cost is given: None)."""
    total, here, sure = 0.0, scenario.start, True
    for goal in (*scenario.subgoals, scenario.target):
        if goal == here:
            continue
        found = leg_policy(truth, here, goal)
        value = found.value(here)
        sure &= found.sure and math.isfinite(value)
        total += value
        here = goal
    return (total if sure else None), sure


def play(
    controller: Controller, truth: Effects, scenario: Scenario, rng: np.random.Generator, *, budget_per_leg: int
) -> Rollout:
    """One rollout of ``scenario`` (the module's doc)."""
    position, path, cost = scenario.start, [scenario.start], 0.0
    for goal in (*scenario.subgoals, scenario.target):
        steps, still = 0, 0
        while position != goal:
            if steps >= budget_per_leg or still >= STUCK:
                return Rollout(path, False, cost, False)
            try:
                action = controller.act(position, goal)
            except InputError:
                return Rollout(path, False, cost, False)
            out, bumped = truth.sample(position, action, rng)
            cost += out.cost
            steps += 1
            path.append(out.landed)
            if out.hazard:
                return Rollout(path, False, cost, True)
            if bumped:
                controller.bumped(position, action)
            still = still + 1 if out.landed == position else 0
            position = out.landed
    return Rollout(path, True, cost, False)


def rollout_rows(
    make_controller: Callable[[], Controller],
    truth: Effects,
    scenario_set: ScenarioSet,
    *,
    rollouts: int,
    seed: int = 0,
    budget_per_leg: int | None = None,
    optima: list[tuple[float | None, bool]] | None = None,
) -> list[dict[str, Any]]:
    """Every scenario of ``scenario_set`` played ``rollouts`` times by a fresh controller each time (what one
    rollout learned from a bump does not carry to the next), its row as `evaluate --rollouts` writes it;
    ``optima``: each scenario's `optimal_expected`, where the caller has them already."""
    if rollouts < 1:
        raise InputError(f"rollouts must be 1 or more, got {rollouts}")
    if truth.shape != (scenario_set.grid_map.height, scenario_set.grid_map.width):
        raise InputError("the world's map and the scenarios' map differ in size")
    grid = scenario_set.grid_map
    budget = budget_per_leg or max(scenario_set.budget_per_subgoal, 4 * (grid.width + grid.height))
    rows = []
    for number, scenario in enumerate(scenario_set.scenarios):
        for goal in (scenario.start, *scenario.subgoals, scenario.target):
            if truth.hazard[goal[1], goal[0]]:
                raise InputError(f"{scenario.name}: {list(goal)} is a hazard: entering it ends the run")
        rng = np.random.default_rng(derive_seed(seed, f"rollouts/{number}"))
        played = [play(make_controller(), truth, scenario, rng, budget_per_leg=budget) for _ in range(rollouts)]
        costs = np.array([r.cost for r in played if r.success])
        optimal, sure = optima[number] if optima is not None else optimal_expected(truth, scenario)
        mean = float(costs.mean()) if len(costs) else None
        steps = [len(r.path) - 1 for r in played if r.success]
        goals = [list(g) for g in (*scenario.subgoals, scenario.target)]
        rows.append(
            {
                "name": scenario.name,
                "success": all(r.success for r in played),
                "subgoals_total": len(scenario.subgoals),
                "steps": float(np.mean(steps)) if steps else None,
                "goals_given": goals,
                "start": list(scenario.start),
                "goals": goals,
                "success_share": sum(r.success for r in played) / rollouts,
                "hazard_share": sum(r.hazard for r in played) / rollouts,
                "mean_cost": mean,
                "cost_std": float(costs.std()) if len(costs) else None,
                "optimal_expected_cost": optimal,
                "optimal_success": sure,
                "cost_ratio": mean / optimal if mean is not None and optimal else None,
                "rollouts": [r.to_json() for r in played],
            }
        )
    return rows


def rollout_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Over the rows: the mean success share, on the scenarios whose optimal policy is sure to arrive; and the
    mean of their mean cost over the optimal expected cost."""
    sure = [r for r in rows if r["optimal_success"]]
    ratios = [r["cost_ratio"] for r in sure if r["cost_ratio"] is not None]
    return {
        "scenarios": len(rows),
        "sure_scenarios": len(sure),
        "success_share": float(np.mean([r["success_share"] for r in sure])) if sure else None,
        "hazard_share": float(np.mean([r["hazard_share"] for r in rows])) if rows else None,
        "mean_cost_ratio": float(np.mean(ratios)) if ratios else None,
        "max_cost_ratio": float(np.max(ratios)) if ratios else None,
    }
