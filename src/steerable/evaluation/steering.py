"""Steering, the product: a trained run (any `SteerableRun`) or the oracle steered through a scenario set
(`steer_scenarios`: what ``steerable evaluate``, ``steerable steer`` and the web page's ``POST /api/steer``
answer, from this one function) or through a Moving AI ``.scen`` file (`steer_queries`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from steerable.errors import InputError
from steerable.evaluation.controllers import Controller, OracleController
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import evaluate, evaluate_keydoor
from steerable.evaluation.results import EvalReport, RolloutSummary, mean_of, ratio_to_optimum
from steerable.evaluation.scenarios import (
    load_keydoor_scenarios,
    load_scenarios,
    parse_keydoor_scenarios,
    parse_scenarios,
    scenario_env,
)
from steerable.evaluation.steerable_run import CostSteering, StageSteering, steering_costs, steering_maps
from steerable.maps.grid_map import GridMap
from steerable.maps.stages import Stage, stages_or_default

if TYPE_CHECKING:
    import numpy as np

    from steerable.envs.world import World
    from steerable.evaluation.steerable_run import SteerableRun
    from steerable.maps.terrain import TerrainMap

ScenarioSource = str | Path | dict[str, Any]
"""A scenario file's path, a shipped set's name, or the file's parsed JSON."""


def source_env(source: ScenarioSource) -> str:
    """``grid`` or ``keydoor``: the env a scenario source is for."""
    if isinstance(source, dict):
        return str(source.get("env", "grid"))
    return scenario_env(source)


def refuse_controller(run: SteerableRun, which: str, *, flag: str = "controller") -> None:
    """Refuse a controller ``run`` does not have (a map-conditioned run has no policy network)."""
    if which not in run.controllers:
        names = {
            "subgoal": "sub-goal network",
            "policy": "policy network",
            "belief": "belief",
            "costs": "A* over its learned costs",
            "expected": "policy of least expected cost",
        }
        networks = " and ".join(names.get(name, name) for name in run.controllers)
        raise InputError(f"a {run.kind} run steers only by its {networks} ({flag} {'|'.join(run.controllers)})")


def steer_scenarios(
    source: ScenarioSource,
    *,
    run: SteerableRun | None = None,
    controller: str = "subgoal",
    order: str | None = None,
    map_file: str | Path | GridMap | None = None,
    stages: tuple[Stage, ...] | None = None,
    label: str = "<request>",
    world: World | None = None,
    weights: np.ndarray | None = None,
    moves: int = 4,
) -> EvalReport:
    """Steer every scenario of ``source`` with ``run``'s ``controller`` (or BFS with ``controller="oracle"``
    and no run, on ``map_file`` (a file, or a map already read) or the scenarios' own map, or key-door
    ``stages``); ``order`` overrides the file's. Bad input raises `InputError` with one line naming the file,
    scenario and field.

    On a terrain map (`steer_terrain`): ``world`` measures every path's cost against the optimum, and with no
    run the oracle plans over its true costs; ``weights`` (no run) plans exactly on given costs; ``moves`` is
    the oracle's."""
    if world is not None or weights is not None or steering_costs(run) is not None:
        if isinstance(map_file, GridMap):
            raise InputError(f"{label}: a terrain map is read from its file, not given as walls alone")
        return steer_terrain(
            source,
            run=run,
            controller=controller,
            order=order,
            map_file=map_file,
            world=world,
            weights=weights,
            moves=moves,
            label=label,
        )
    if (controller == "oracle") == (run is not None):
        raise InputError("steer either a run's network or the oracle (with no run)")
    if order is not None and order not in [o.value for o in Order]:  # a list: the order may be any JSON
        raise InputError(f"order must be one of {', '.join(o.value for o in Order)}, got {order!r}")
    if run is not None:
        refuse_controller(run, controller)
    if source_env(source) == "keydoor":
        if run is not None and not isinstance(run, StageSteering):
            raise InputError(
                f"{label}: key-door scenarios, but this is not a key-door run: a {run.kind} run steers on grid "
                f"maps, not key-door stages ({run.where})"
            )
        if stages is None and run is None:
            if isinstance(map_file, GridMap):
                raise InputError(f"{label}: key-door scenarios steer on key-door stages, not on a grid map")
            stages = stages_or_default(map_file)
        return _steer_keydoor(source, run=run, order=order, stages=stages, label=label, controller=controller)
    if run is not None and isinstance(run, StageSteering):
        raise InputError(f"{label}: grid scenarios, but the run was trained on key-door")
    run = steering_maps(run, label)
    grid_map = run.steering_map(map_file) if run is not None else GridMap.of(map_file) if map_file else None
    if isinstance(source, dict):
        scenario_set = parse_scenarios(source, source=label, grid_map=grid_map)
    else:
        scenario_set = load_scenarios(source, grid_map=grid_map)
    if run is None:
        return evaluate(
            OracleController(scenario_set.grid_map),
            scenario_set,
            order=Order(order) if order else None,
            controller_name=controller,
        )
    steerer = run.controller(controller, scenario_set.grid_map)
    if not scenario_set.budget_given:  # a long leg of a big maze can outrun the default 100 steps
        scenario_set = replace(scenario_set, budget_per_subgoal=run.default_budget(scenario_set.grid_map))
    return evaluate(
        steerer,
        scenario_set,
        order=Order(order) if order else None,
        controller_name=controller,
        visit_counts=run.visit_counts(controller),
    )


def steer_terrain(
    source: ScenarioSource,
    *,
    run: SteerableRun | None = None,
    controller: str = "costs",
    order: str | None = None,
    map_file: str | Path | None = None,
    world: World | None = None,
    weights: np.ndarray | None = None,
    moves: int = 4,
    label: str = "<request>",
) -> EvalReport:
    """Steer a scenario set on a terrain map (docs/protocol.md, Terrain): with a run that learned costs, by A*
    over them (on its own map, or ``map_file`` of the kinds it learned); with no run, the oracle over
    ``world``'s true costs, or over ``weights`` (a user's own costs: classical weighted planning), with
    ``moves``. With ``world``, every row gains ``cost``, ``optimal_cost`` and ``optimal_ratio``
    (`steerable.evaluation.terrain_costs`)."""
    from steerable.evaluation.controllers import WeightedController
    from steerable.evaluation.scenarios import map_budget
    from steerable.evaluation.terrain_costs import with_costs
    from steerable.maps.terrain import read_terrain

    if source_env(source) == "keydoor":
        raise InputError(f"{label}: key-door scenarios have no terrain; --world and --weights are for grid maps")
    if run is not None:
        if weights is not None:
            raise InputError("--weights plans on given costs with no run: give the weights or a run, not both")
        if not isinstance(run, CostSteering):
            raise InputError(f"--world measures a terrain run; a {run.kind} run learned no costs (train terrain)")
        refuse_controller(run, controller)
        terrain = run.terrain_map(map_file)
    else:
        if controller != "oracle":
            raise InputError("steer either a run's learned costs or the oracle (with no run)")
        if map_file is None or isinstance(map_file, GridMap):
            raise InputError("--world and --weights steer on a terrain map: give --map FILE")
        terrain = read_terrain(map_file, kinds=world.letters if world is not None else ())
    if moves not in (4, 8):
        raise InputError(f"moves are 4 or 8, got {moves}")
    true_costs = world.cell_costs(terrain) if world is not None else None
    if isinstance(source, dict):
        scenario_set = parse_scenarios(source, source=label, grid_map=terrain.grid_map)
    else:
        scenario_set = load_scenarios(source, grid_map=terrain.grid_map)
    grid_map = scenario_set.grid_map
    if run is not None:
        steerer = run.controller(controller, grid_map)
    else:
        planned = weights if weights is not None else true_costs
        if planned is None:
            raise InputError("the oracle on a terrain map needs --world (its true costs) or --weights")
        if planned.shape != (grid_map.height, grid_map.width):
            raise InputError(
                f"the weights are {planned.shape[1]} x {planned.shape[0]}, the map is {grid_map.width} x "
                f"{grid_map.height}"
            )
        steerer = WeightedController(grid_map, planned, moves)
    if not scenario_set.budget_given:
        scenario_set = replace(scenario_set, budget_per_subgoal=map_budget(grid_map))
    report = evaluate(
        steerer, scenario_set, order=Order(order) if order else None, controller_name=controller, yardstick=False
    )
    meta = {"map": terrain.describe(), "moves": steerer.num_moves, "world": world.name if world else None}
    report = replace(report, meta={**report.meta, **meta})
    return with_costs(report, true_costs, steerer.num_moves) if true_costs is not None else report


def _steer_keydoor(
    source: ScenarioSource,
    *,
    run: SteerableRun | None,
    order: str | None,
    stages: tuple[Stage, ...] | None,
    label: str,
    controller: str,
) -> EvalReport:
    from steerable.evaluation.controllers import oracle_stages

    if order and order != Order.GIVEN.value:
        raise InputError("key-door scenarios are steered in the given order only")
    if run is not None and controller != "subgoal":
        raise InputError("key-door scenarios steer the sub-goal network (controller subgoal)")
    assert run is None or isinstance(run, StageSteering)  # a run that steers grid maps was refused before
    on = run.stages if run is not None else stages
    if isinstance(source, dict):
        scenario_set = parse_keydoor_scenarios(source, source=label, stages=on)
    else:
        scenario_set = load_keydoor_scenarios(source, stages=on)
    if run is None:
        return evaluate_keydoor(oracle_stages(scenario_set.stages), scenario_set, controller_name="oracle")
    return evaluate_keydoor(
        run.stage_controllers(scenario_set.stages),
        scenario_set,
        visit_counts=run.visit_counts("subgoal"),
        controller_name="subgoal",
    )


def steer_queries(
    scen_file: str | Path,
    *,
    run: SteerableRun | None = None,
    controller: str = "subgoal",
    map_file: str | Path | None = None,
    limit: int | None = None,
    moves: int = 4,
    select: Sequence[int] | None = None,
) -> EvalReport:
    """Steer every query of a Moving AI ``.scen`` file, in the file's order (the first ``limit``), each a
    scenario from start to goal with no sub-goals, on ``map_file`` or the map the file names (found beside it).

    Each row keeps its path and adds ``cost`` (every move's cost), ``optimal_cost`` (with the benchmark's 8
    moves the file's length, with 4 BFS's) and ``optimal_ratio`` = cost / optimal_cost. A run steers with its
    own moves; the oracle with ``moves``. A query no path answers is no success with ``optimal_cost`` null and
    its reason."""
    from steerable.evaluation.scenarios import Scenario, ScenarioSet, map_budget
    from steerable.maps.movingai import check_queries_fit, read_scen, scen_map_path

    if (controller == "oracle") == (run is not None):
        raise InputError("steer either a run's network or the oracle (with no run)")
    if limit is not None and limit < 1:
        raise InputError(f"--limit must be 1 or more, got {limit}")
    scen = read_scen(scen_file)
    run = steering_maps(run, str(scen_file))
    if run is not None:
        refuse_controller(run, controller)
    map_path = map_file or scen_map_path(scen)
    grid_map = (run.steering_map(map_path) if run is not None else None) or GridMap.from_file(map_path)
    check_queries_fit(scen, grid_map)
    picked = list(select) if select is not None else list(range(len(scen.queries)))[:limit]
    queries = [scen.queries[i] for i in picked]
    scenarios = tuple(
        Scenario(f"line-{scen.line_of(i)}", q.start, (), q.goal) for i, q in zip(picked, queries, strict=True)
    )
    # the oracle gets the budget a map-conditioned run would: the map's free cells, at least the default
    budget = run.default_budget(grid_map) if run is not None else map_budget(grid_map)
    scenario_set = ScenarioSet(scenarios, grid_map, Order.GIVEN, budget, source=str(scen_file))
    if moves not in (4, 8):
        raise InputError(f"moves are 4 or 8, got {moves}")
    steerer = run.controller(controller, grid_map) if run is not None else OracleController(grid_map, moves)
    num_moves = steerer.num_moves
    # with 8 moves the file's lengths are the yardstick; with 4, the oracle's (BFS) walk
    report = evaluate(steerer, scenario_set, controller_name=controller, yardstick=num_moves == 4)
    rows = []
    for query, r in zip(queries, report.scenarios, strict=True):
        if r.reason is not None:  # no path
            rows.append(replace(r, cost=float(r.steps or 0), optimal_cost=None, optimal_ratio=None))
            continue
        cost = float(r.steps or 0) if num_moves == 4 else float(r.cost or 0.0)
        assert num_moves == 8 or r.optimal_steps is not None
        optimal = float(r.optimal_steps or 0) if num_moves == 4 else query.optimal
        rows.append(replace(r, cost=cost, optimal_cost=optimal, optimal_ratio=ratio_to_optimum(cost, optimal)))
    summary = replace(report.summary, mean_optimal_ratio=mean_of([r.optimal_ratio for r in rows if r.success]))
    meta = {"moves": num_moves, "map": grid_map.describe(), "queries": len(rows)}
    return replace(report, scenarios=rows, summary=summary, meta=meta)


def steer_rollouts(
    source: ScenarioSource,
    *,
    run: SteerableRun | None = None,
    controller: str | None = None,
    map_file: str | Path | TerrainMap | None = None,
    world: World,
    rollouts: int,
    seed: int = 0,
    moves: int = 4,
    label: str = "<request>",
) -> EvalReport[RolloutSummary]:
    """Play every scenario of ``source`` ``rollouts`` times in ``world``, with its chance
    (`steerable.evaluation.rollouts`): by a terrain run's ``controller`` (default: its policy where it learned
    what ground does, else A* over its costs), or with no run the optimal policy over the world's truth (the
    yardstick, ``moves``). The report's rows carry their plays, its summary is a `RolloutSummary`, and its
    ``meta`` says what they were measured on."""
    from steerable.evaluation.policies import ExpectedCostController
    from steerable.evaluation.rollouts import play_scenarios
    from steerable.maps.terrain import read_terrain

    if source_env(source) == "keydoor":
        raise InputError(f"{label}: key-door scenarios have no terrain; --rollouts is for terrain maps")
    if run is not None:
        if not isinstance(run, CostSteering):
            raise InputError(f"--rollouts measures a terrain run; a {run.kind} run learned no ground (train terrain)")
        which = controller or run.controllers[0]
        refuse_controller(run, which)
        terrain = run.terrain_map(map_file)
    else:
        which = "oracle"
        if map_file is None or isinstance(map_file, GridMap):
            raise InputError("--rollouts with --oracle steers on a terrain map: give --map FILE")
        terrain = read_terrain(map_file, kinds=world.letters)
    if isinstance(source, dict):
        scenario_set = parse_scenarios(source, source=label, grid_map=terrain.grid_map)
    else:
        scenario_set = load_scenarios(source, grid_map=terrain.grid_map)
    num_moves = run.moves if run is not None else moves
    truth = world.cell_effects(terrain, num_moves)
    grid_map = scenario_set.grid_map

    def make() -> Controller:
        if run is None:
            return ExpectedCostController(grid_map, truth)
        return run.controller(which, grid_map)

    rows = play_scenarios(make, truth, scenario_set, rollouts=rollouts, seed=seed)
    meta = {"controller": which, "map": terrain.describe(), "moves": num_moves, "world": world.name, "seed": seed}
    return EvalReport(rows, RolloutSummary.of(rows), which, Order.GIVEN.value, scenario_set.source, meta)
