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
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from steerable.errors import InputError
from steerable.evaluation.controllers import Controller
from steerable.evaluation.results import RolloutPlay, RolloutStats, RolloutSummary, ScenarioResult
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.planning.effects import Effects, leg_policy
from steerable.seeding import derive_seed

STUCK = 50
"""A rollout that stays on one cell this many moves in a row (bumping into a ledge's wrong way, say) is stuck:
it fails there."""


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
) -> RolloutPlay:
    """One rollout of ``scenario`` (the module's doc)."""
    position, path, cost = scenario.start, [scenario.start], 0.0
    for leg, goal in enumerate((*scenario.subgoals, scenario.target)):
        steps, still = 0, 0
        while position != goal:
            if steps >= budget_per_leg or still >= STUCK:
                return RolloutPlay(path, False, cost, False, leg)
            try:
                action = controller.act(position, goal)
            except InputError:
                return RolloutPlay(path, False, cost, False, leg)
            out, bumped = truth.sample(position, action, rng)
            cost += out.cost
            steps += 1
            path.append(out.landed)
            if out.hazard:
                return RolloutPlay(path, False, cost, True, leg)
            if bumped:
                controller.bumped(position, action)
            still = still + 1 if out.landed == position else 0
            position = out.landed
    return RolloutPlay(path, True, cost, False, len(scenario.subgoals))


def play_scenarios(
    make_controller: Callable[[], Controller],
    truth: Effects,
    scenario_set: ScenarioSet,
    *,
    rollouts: int,
    seed: int = 0,
    budget_per_leg: int | None = None,
    optima: list[tuple[float | None, bool]] | None = None,
) -> list[ScenarioResult]:
    """Every scenario of ``scenario_set`` played ``rollouts`` times by a fresh controller each time (what one
    rollout learned from a bump does not carry to the next): a result each, with its plays (``rollouts``);
    ``optima``: each scenario's `optimal_expected`, where the caller has them already."""
    if rollouts < 1:
        raise InputError(f"rollouts must be 1 or more, got {rollouts}")
    if truth.shape != (scenario_set.grid_map.height, scenario_set.grid_map.width):
        raise InputError("the world's map and the scenarios' map differ in size")
    grid = scenario_set.grid_map
    budget = budget_per_leg or max(scenario_set.budget_per_subgoal, 4 * (grid.width + grid.height))
    results = []
    for number, scenario in enumerate(scenario_set.scenarios):
        for goal in (scenario.start, *scenario.subgoals, scenario.target):
            if truth.hazard[goal[1], goal[0]]:
                raise InputError(f"{scenario.name}: {list(goal)} is a hazard: entering it ends the run")
        rng = np.random.default_rng(derive_seed(seed, f"rollouts/{number}"))
        played = [play(make_controller(), truth, scenario, rng, budget_per_leg=budget) for _ in range(rollouts)]
        optimal, sure = optima[number] if optima is not None else optimal_expected(truth, scenario)
        costs = np.array([r.cost for r in played if r.success])
        mean = float(costs.mean()) if len(costs) else None
        steps = [len(r.path) - 1 for r in played if r.success]
        every = min(r.subgoals_reached for r in played)  # the sub-goals every play reached
        results.append(
            ScenarioResult(
                name=scenario.name,
                success=all(r.success for r in played),
                subgoals_reached=every,
                subgoals_total=len(scenario.subgoals),
                steps=float(np.mean(steps)) if steps else None,
                optimal_steps=None,
                optimal_ratio=mean / optimal if mean is not None and optimal else None,
                optimal_tour_steps=None,
                path=[scenario.start],
                left_grid=False,
                reached=[i < every for i in range(len(scenario.subgoals))],
                goals_given=[*scenario.subgoals, scenario.target],
                cost=mean,
                optimal_cost=optimal,
                rollouts=RolloutStats(played, optimal_success=sure),
            )
        )
    return results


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
    """`play_scenarios`' results as the JSON rows ``evaluate --rollouts`` writes."""
    played = play_scenarios(
        make_controller, truth, scenario_set, rollouts=rollouts, seed=seed, budget_per_leg=budget_per_leg, optima=optima
    )
    return [r.to_json() for r in played]


def rollout_summary(results: Sequence[ScenarioResult]) -> dict[str, Any]:
    """`RolloutSummary` over ``results`` as JSON."""
    return asdict(RolloutSummary.of(results))
