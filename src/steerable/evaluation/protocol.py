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
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from steerable.evaluation.controllers import Controller, KeyAware, OracleController, StageControllers
from steerable.evaluation.planning import Order, optimal_order, tour_steps
from steerable.evaluation.scenarios import KeyDoorScenario, KeyDoorScenarioSet, Scenario, ScenarioSet
from steerable.maps.grid_map import DIAGONAL_COST, GridMap, Pos
from steerable.maps.stages import Stage
from steerable.planning.astar import astar_path
from steerable.planning.bfs import distance, regions
from steerable.planning.walk import play_moves


@dataclass(frozen=True)
class ScenarioResult:
    """One scenario steered by one controller."""

    name: str
    success: bool
    """Target reached, and every sub-goal reached on the way."""
    subgoals_reached: int
    subgoals_total: int
    steps: int
    optimal_steps: int | None
    """Steps of the BFS oracle under the same protocol and order: the physical limit through that order (None
    when no path answers the scenario)."""
    optimal_ratio: float | None
    """``steps / optimal_steps``; with 0 optimal steps, ``steps + 1``."""
    optimal_tour_steps: int | None
    """BFS length through the best order of sub-goals (with none, the oracle's steps: with 8 moves, those of
    its least-cost path)."""
    path: list[Pos]
    left_grid: bool
    reached: list[bool]
    """Per sub-goal, in listed order."""
    goals_given: list[Pos]
    """Every goal the controller was given, in order (the target last, if it was given)."""
    subgoals_visited_in_training: list[bool] | None = None
    """Per sub-goal: was the cell visited in the trajectories the controller learned from (None: unknown)."""
    reason: str | None = None
    """Why the scenario was not steered: no path joins its cells (None: it was steered)."""
    cost: float | None = None
    """A benchmark query's (`steerable evaluate --scen`): the path's cost, every move's cost added."""
    optimal_cost: float | None = None
    """A benchmark query's optimum: the scenario file's for 8 moves, BFS for 4 (None: no path)."""

    def to_json(self) -> dict[str, Any]:
        # field by field (asdict deep-copies every cell of a path: 0.4 s for 100 long benchmark paths)
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data["path"] = [list(p) for p in self.path]
        data["goals_given"] = [list(p) for p in self.goals_given]
        data["reached"] = list(self.reached)
        if self.subgoals_visited_in_training is not None:
            data["subgoals_visited_in_training"] = list(self.subgoals_visited_in_training)
        for key in ("reason", "cost", "optimal_cost"):
            if data[key] is None and not (key == "optimal_cost" and self.cost is not None):
                del data[key]  # only where they say something: other files stay as they were
        return data


@dataclass(frozen=True)
class EvalSummary:
    """Aggregates over the scenarios of one evaluation.

    ``mean_steps`` and ``mean_optimal_ratio`` average the successful scenarios only (None when none succeeded),
    since a run cut short by leaving the grid has few steps without being efficient.
    """

    n: int
    success_rate: float
    subgoal_hit_rate: float
    mean_steps: float | None
    mean_optimal_ratio: float | None

    @classmethod
    def of(cls, results: Sequence[ScenarioResult]) -> EvalSummary:
        wins = [r for r in results if r.success]
        total_subgoals = sum(r.subgoals_total for r in results)
        hits = sum(r.subgoals_reached for r in results)
        ratios = [r.optimal_ratio for r in wins if r.optimal_ratio is not None]  # none without the yardstick
        return cls(
            n=len(results),
            success_rate=len(wins) / len(results) if results else 0.0,
            subgoal_hit_rate=hits / total_subgoals if total_subgoals else 1.0,
            mean_steps=float(np.mean([r.steps for r in wins])) if wins else None,
            mean_optimal_ratio=float(np.mean(ratios)) if ratios else None,
        )


def mean_of(values: Sequence[float | None]) -> float | None:
    """The mean of the values that are there (None when none is: a seed that steered no scenario)."""
    known = [v for v in values if v is not None]
    return sum(known) / len(known) if known else None


@dataclass(frozen=True)
class EvalReport:
    """Every scenario's result and the summary; ``to_json`` is the ``evaluate --json`` file (docs/protocol.md)."""

    scenarios: list[ScenarioResult]
    summary: EvalSummary
    controller: str = ""
    order: str = Order.NEAREST.value
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "scenarios": [r.to_json() for r in self.scenarios],
            "summary": asdict(self.summary),
            "controller": self.controller,
            "order": self.order,
            "source": self.source,
            **({"meta": self.meta} if self.meta else {}),
        }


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


def ratio_to_optimum(steps: float, optimal_steps: float) -> float:
    """Steps (or costs) over the physical limit; a scenario with nothing to walk (0 optimal) counts steps + 1."""
    return steps / optimal_steps if optimal_steps else float(steps + 1)


def evaluate(
    controller: Controller,
    scenario_set: ScenarioSet,
    *,
    order: Order | None = None,
    visit_counts: np.ndarray | None = None,
    controller_name: str = "",
    yardstick: bool = True,
) -> EvalReport:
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


@dataclass(frozen=True)
class KeyDoorResult:
    """One key-door scenario: every stage steered by the protocol, one after the other."""

    name: str
    success: bool
    """Every stage cleared and every sub-goal (the user's and the keys) reached."""
    stages_cleared: int
    subgoals_reached: int
    subgoals_total: int
    """The user's sub-goals and the keys of all stages."""
    steps: int
    optimal_steps: int
    """Steps of the BFS oracle under the same protocol, all stages."""
    optimal_ratio: float
    stages: list[ScenarioResult]
    """The stages played (a stage not cleared is the last)."""

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["stages"] = [r.to_json() for r in self.stages]
        data["path"] = [[*p, k] for k, r in enumerate(self.stages) for p in r.path]  # [x, y, stage]
        return data


def run_keydoor_scenario(
    controllers: StageControllers,
    scenario: KeyDoorScenario,
    stages: Sequence[Stage],
    *,
    budget_per_subgoal: int = 100,
    visit_counts: np.ndarray | None = None,
) -> KeyDoorResult:
    """Steer through every stage in the given order (user sub-goals, key, door) until a stage is not cleared.

    ``optimal_steps`` is the BFS oracle's walk through every stage under the same protocol.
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
    steps = sum(r.steps for r in played)
    return KeyDoorResult(
        name=scenario.name,
        success=cleared == len(stages) and all(r.success for r in played),
        stages_cleared=cleared,
        subgoals_reached=sum(r.subgoals_reached for r in played),
        subgoals_total=sum(len(s.subgoals) for s in scenario.stages),
        steps=steps,
        optimal_steps=oracle,
        optimal_ratio=ratio_to_optimum(steps, oracle),
        stages=played,
    )


def evaluate_keydoor(
    controllers: StageControllers,
    scenario_set: KeyDoorScenarioSet,
    *,
    visit_counts: np.ndarray | None = None,
    controller_name: str = "",
) -> EvalReport:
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
        results,  # type: ignore[arg-type]
        EvalSummary.of(results),  # type: ignore[arg-type]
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
