"""The paper's test protocol (docs/protocol.md, Test protocol) for any controller, and its metrics.

A controller maps the agent's position and the goal given at that moment to an action. The evaluator gives
one goal at a time: the pending sub-goal chosen by the order (nearest to the agent by default), then the final
target. A goal is given until it is reached or its step budget runs out. A pending sub-goal counts as reached
whenever the agent stands on it (also one given up on after its budget ran out); the target counts only when
it is the given goal. Leaving the grid ends the run.

A scenario that no path can answer (a sub-goal or the target in another region of the map: real maps have
pockets) is not steered: its result says so (`ScenarioResult.reason`), it is no success, and it has no optimum.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from steerable.evaluation.controllers import Controller, KeyAware, OracleController, StageControllers
from steerable.evaluation.planning import Order, optimal_order, tour_steps
from steerable.evaluation.results import EvalReport, EvalSummary, ScenarioResult, ratio_to_optimum
from steerable.evaluation.results import mean_of as mean_of  # where the reports read it
from steerable.evaluation.scenarios import KeyDoorScenario, KeyDoorScenarioSet, Scenario, ScenarioSet
from steerable.maps.grid_map import DIAGONAL_COST, GridMap, Pos
from steerable.maps.stages import Stage
from steerable.planning.astar import astar_path
from steerable.planning.bfs import distance, regions
from steerable.planning.walk import play_moves


@dataclass
class _Walk:
    path: list[Pos]
    reached: list[bool]
    goals_given: list[Pos]
    left_grid: bool = False
    target_reached: bool = False


def _steer(
    controller: Controller,
    scenario: Scenario,
    grid_map: GridMap,
    order: Order,
    budget: int,
    *,
    door_needs: int | None = None,
) -> _Walk:
    """The protocol itself: give one goal at a time until the target is reached or the run ends.

    ``door_needs`` makes the target a key-door door: floor until sub-goal ``door_needs`` (the key) has been
    stood on, then entering it ends the walk whether or not it is the given goal (the env moves on to the next
    stage).
    """
    subgoals = scenario.subgoals
    pos = scenario.start
    walk = _Walk(path=[pos], reached=[g == pos for g in subgoals], goals_given=[])
    planned = optimal_order(grid_map, pos, subgoals, scenario.target) if order is Order.OPTIMAL else []
    pending = [i for i in range(len(subgoals)) if not walk.reached[i]]

    def next_goal() -> int | None:
        if not pending:
            return None
        if order is Order.NEAREST:
            # Nearest to where the agent stands now; ties to the sub-goal listed first.
            return min(pending, key=lambda i: (distance(grid_map, pos, subgoals[i]), i))
        ranking = planned if order is Order.OPTIMAL else range(len(subgoals))
        return next(i for i in ranking if i in pending)

    while not (walk.left_grid or walk.target_reached):
        index = next_goal()
        goal = scenario.target if index is None else subgoals[index]
        walk.goals_given.append(goal)
        if index is None and pos == scenario.target and door_needs is None:
            walk.target_reached = True  # given while already standing on it
            break
        steps_left = budget
        while steps_left > 0:
            before = pos
            ahead = controller.plan_ahead(pos, goal)
            if ahead is not None and len(ahead):
                # the controller's moves until one surprises it, played in compiled code: it stops on a cell
                # where something happens (a sub-goal not yet reached, the target), so nothing is skipped
                stops = [g for i, g in enumerate(subgoals) if not walk.reached[i]] + [scenario.target]
                cells, walk.left_grid = play_moves(grid_map.wall_mask, pos, ahead[:steps_left], stops)
                before = cells[-2] if len(cells) > 1 else pos
                action, pos = int(ahead[len(cells) - 1]), cells[-1]
                walk.path.extend(cells)
                steps_left -= len(cells)
            else:
                action = controller.act(pos, goal)
                pos, walk.left_grid = grid_map.step(pos, action)
                walk.path.append(pos)
                steps_left -= 1
            if walk.left_grid:
                break
            if pos == before:
                controller.bumped(pos, action)
            for i, g in enumerate(subgoals):
                if g == pos and not walk.reached[i]:  # given up on before still counts when stood on
                    walk.reached[i] = True
                    if i in pending:
                        pending.remove(i)
                    if i == door_needs and isinstance(controller, KeyAware):
                        controller.took_key(scenario.target)  # the door now ends the stage
            if door_needs is None:
                walk.target_reached = index is None and pos == scenario.target
            else:
                walk.target_reached = pos == scenario.target and walk.reached[door_needs]
            if walk.target_reached or (index is not None and walk.reached[index]):
                break
        else:
            if index is None:
                break  # the target's budget ran out
            pending.remove(index)  # give up on this sub-goal; the next one is given
    return walk


def run_scenario(
    controller: Controller,
    scenario: Scenario,
    *,
    grid_map: GridMap,
    order: Order = Order.NEAREST,
    budget_per_subgoal: int = 100,
    visit_counts: np.ndarray | None = None,
    yardstick: bool = True,
) -> ScenarioResult:
    """Steer ``controller`` through one scenario by the test protocol and measure it against BFS.

    ``yardstick=False`` leaves the oracle out (``optimal_steps``, ``optimal_ratio`` and ``optimal_tour_steps``
    None): for a caller that knows the optimum already (a benchmark query's, from its scenario file)."""
    unanswered = no_path(grid_map, scenario)
    if unanswered is not None:
        return ScenarioResult(
            scenario.name,
            success=False,
            subgoals_reached=0,
            subgoals_total=len(scenario.subgoals),
            steps=0,
            optimal_steps=None,
            optimal_ratio=None,
            optimal_tour_steps=None,
            path=[scenario.start],
            left_grid=False,
            reached=[g == scenario.start for g in scenario.subgoals],
            goals_given=[],
            reason=unanswered,
        )
    walk = _steer(controller, scenario, grid_map, order, budget_per_subgoal)
    num_moves = controller.num_moves
    if not yardstick:
        unmeasured = _result(scenario, walk, None, None, visit_counts)
        return unmeasured if num_moves == 4 else replace(unmeasured, cost=path_cost(walk.path))
    # The physical limit through the same order: the oracle under the same protocol, with the controller's
    # moves and a budget no shortest path can exhaust (so it also counts pending sub-goals it happens to pass).
    if scenario.subgoals:
        oracle = OracleController(grid_map, num_moves)
        limit = _steer(oracle, scenario, grid_map, order, grid_map.width * grid_map.height)
        best_order = optimal_order(grid_map, scenario.start, scenario.subgoals, scenario.target)
        best = [scenario.subgoals[i] for i in best_order]
        tour = tour_steps(grid_map, scenario.start, best, scenario.target)
    else:  # the oracle's walk is a shortest path to the target, found at A*'s speed (a benchmark query's case)
        found = astar_path(~grid_map.wall_mask, scenario.start, scenario.target, moves=num_moves)
        path = [(int(x), int(y)) for x, y in found.path.tolist()]
        limit = _Walk(path=path, reached=[], goals_given=[scenario.target], target_reached=True)
        tour = len(path) - 1
    result = _result(scenario, walk, limit, tour, visit_counts)
    if num_moves == 4:
        return result
    # Moves differ in cost: the ratio is of costs (orders of sub-goals are still chosen by BFS distance)
    cost, optimal = path_cost(walk.path), path_cost(limit.path)
    return replace(result, cost=cost, optimal_cost=optimal, optimal_ratio=ratio_to_optimum(cost, optimal))


def path_cost(path: Sequence[Pos]) -> float:
    """Every move's cost along ``path`` added: 1 straight, sqrt 2 diagonal (staying put costs nothing here:
    the protocol counts steps for that)."""
    straight = diagonal = 0
    for (x, y), (nx, ny) in itertools.pairwise(path):
        if nx != x:
            if ny != y:
                diagonal += 1
            else:
                straight += 1
        elif ny != y:
            straight += 1
    return straight + diagonal * DIAGONAL_COST


def no_path(grid_map: GridMap, scenario: Scenario) -> str | None:
    """Why no path answers ``scenario`` (a cell of it in a region the start's does not join), or None."""
    labels, _ = regions(grid_map)
    home = labels[scenario.start[1], scenario.start[0]]
    for name, cell in [
        *((f"sub-goal {list(g)}", g) for g in scenario.subgoals),
        (f"target {list(scenario.target)}", scenario.target),
    ]:
        if labels[cell[1], cell[0]] != home:
            return f"no path: the {name} lies in a region the start {list(scenario.start)} does not join"
    return None


def _result(
    scenario: Scenario,
    walk: _Walk,
    limit: _Walk | None,
    optimal_tour_steps: int | None,
    visit_counts: np.ndarray | None,
) -> ScenarioResult:
    """A scenario's walk measured against the oracle's walk ``limit`` under the same protocol (None: not
    measured); ``visit_counts`` (H, W) of the trajectories the controller learned from, if known."""
    steps = len(walk.path) - 1
    optimal_steps = len(limit.path) - 1 if limit is not None else None
    visited = None
    if visit_counts is not None:
        visited = [bool(visit_counts[g[1], g[0]] > 0) for g in scenario.subgoals]
    return ScenarioResult(
        name=scenario.name,
        success=walk.target_reached and all(walk.reached),
        subgoals_reached=sum(walk.reached),
        subgoals_total=len(scenario.subgoals),
        steps=steps,
        optimal_steps=optimal_steps,
        optimal_ratio=ratio_to_optimum(steps, optimal_steps) if optimal_steps is not None else None,
        optimal_tour_steps=optimal_tour_steps,
        path=walk.path,
        left_grid=walk.left_grid,
        reached=walk.reached,
        goals_given=walk.goals_given,
        subgoals_visited_in_training=visited,
    )


def evaluate(
    controller: Controller,
    scenario_set: ScenarioSet,
    *,
    order: Order | None = None,
    visit_counts: np.ndarray | None = None,
    controller_name: str = "",
    yardstick: bool = True,
) -> EvalReport[EvalSummary]:
    """Run every scenario of ``scenario_set``; ``order`` overrides the file's order (``yardstick``: see
    `run_scenario`)."""
    order = order or scenario_set.order
    results = [
        run_scenario(
            controller,
            s,
            grid_map=scenario_set.grid_map,
            order=order,
            budget_per_subgoal=scenario_set.budget_per_subgoal,
            visit_counts=visit_counts,
            yardstick=yardstick,
        )
        for s in scenario_set.scenarios
    ]
    return EvalReport(results, EvalSummary.of(results), controller_name, order.value, scenario_set.source)


def run_keydoor_scenario(
    controllers: StageControllers,
    scenario: KeyDoorScenario,
    stages: Sequence[Stage],
    *,
    budget_per_subgoal: int = 100,
    visit_counts: np.ndarray | None = None,
) -> ScenarioResult:
    """Steer through every stage in the given order (user sub-goals, key, door) until a stage is not cleared:
    a result with ``stages``, one a stage played, its sub-goals every stage's (the user's and the keys).

    ``optimal_steps`` is the BFS oracle's walk through every stage under the same protocol (the order is given:
    it is also the tour's).
    """

    def walk_stage(controller: Controller, k: int, budget: int) -> _Walk:
        stage_scenario, grid_map = scenario.stages[k], stages[k].grid_map
        key = len(stage_scenario.subgoals) - 1  # the key is the last sub-goal of a stage
        return _steer(controller, stage_scenario, grid_map, Order.GIVEN, budget, door_needs=key)

    limits = [
        walk_stage(OracleController(st.grid_map), k, st.grid_map.width * st.grid_map.height)
        for k, st in enumerate(stages)
    ]
    played: list[ScenarioResult] = []
    cleared = 0
    for k, stage_scenario in enumerate(scenario.stages):
        walk = walk_stage(controllers(k), k, budget_per_subgoal)
        optimal = len(limits[k].path) - 1  # the order is given: no better order to compare with
        counts = None if visit_counts is None else visit_counts[k]
        played.append(_result(stage_scenario, walk, limits[k], optimal, counts))
        if not walk.target_reached:
            break
        cleared += 1
    oracle = sum(len(limit.path) - 1 for limit in limits)
    steps = sum(len(r.path) - 1 for r in played)
    unplayed = [False for s in scenario.stages[len(played) :] for _ in s.subgoals]
    return ScenarioResult(
        name=scenario.name,
        success=cleared == len(stages) and all(r.success for r in played),
        subgoals_reached=sum(r.subgoals_reached for r in played),
        subgoals_total=sum(len(s.subgoals) for s in scenario.stages),
        steps=steps,
        optimal_steps=oracle,
        optimal_ratio=ratio_to_optimum(steps, oracle),
        optimal_tour_steps=oracle,
        path=[p for r in played for p in r.path],
        left_grid=any(r.left_grid for r in played),
        reached=[hit for r in played for hit in r.reached] + unplayed,
        goals_given=[g for r in played for g in r.goals_given],
        stages=played,
        stages_cleared=cleared,
    )


def evaluate_keydoor(
    controllers: StageControllers,
    scenario_set: KeyDoorScenarioSet,
    *,
    visit_counts: np.ndarray | None = None,
    controller_name: str = "",
) -> EvalReport[EvalSummary]:
    """Run every key-door scenario; the report's summary counts the user's sub-goals and the keys."""
    results = [
        run_keydoor_scenario(
            controllers,
            s,
            scenario_set.stages,
            budget_per_subgoal=scenario_set.budget_per_subgoal,
            visit_counts=visit_counts,
        )
        for s in scenario_set.scenarios
    ]
    return EvalReport(
        results,
        EvalSummary.of(results),
        controller_name,
        Order.GIVEN.value,
        scenario_set.source,
    )


def greedy_rollout(controller: Controller, grid_map: GridMap, *, max_steps: int) -> tuple[list[Pos], bool]:
    """A controller's greedy path from the map's start with the target as goal; whether it got there."""
    assert grid_map.start is not None and grid_map.target is not None
    pos = grid_map.start
    path = [pos]
    for _ in range(max_steps):
        pos, left = grid_map.step(pos, controller.act(pos, grid_map.target))
        if left:
            return path, False
        path.append(pos)
        if pos == grid_map.target:
            return path, True
    return path, False
