"""Steer a run (or the BFS oracle) through a scenario set: what ``steerable evaluate`` and the web page's
``POST /api/steer`` both answer, from this one function."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from steerable.envs.keydoor import Stage, stages_or_default
from steerable.envs.maps import GridMap
from steerable.errors import InputError
from steerable.evaluation.controllers import Controller, OracleController
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import EvalReport, evaluate, evaluate_keydoor
from steerable.evaluation.scenarios import (
    load_keydoor_scenarios,
    load_scenarios,
    parse_keydoor_scenarios,
    parse_scenarios,
    scenario_env,
)

if TYPE_CHECKING:
    from steerable.training.runs import Run
    from steerable.unseen.runs import MapsRun

CONTROLLERS = ("subgoal", "policy", "oracle")
"""Who steers: the sub-goal network, the policy network (goal-blind), or BFS."""

ScenarioSource = str | Path | dict[str, Any]
"""A scenario file's path, a shipped set's name, or the file's parsed JSON."""


def source_env(source: ScenarioSource) -> str:
    """``grid`` or ``keydoor``: the env a scenario source is for."""
    if isinstance(source, dict):
        return str(source.get("env", "grid"))
    return scenario_env(source)


def run_controller(run: Run, which: str) -> Controller:
    """A trained run's network as a controller: ``subgoal`` (steerable) or ``policy`` (goal-blind)."""
    from steerable.evaluation.controllers import PolicyController, SubgoalController

    if which == "policy":
        return PolicyController(run.nets.policy, run.grid_map)
    return SubgoalController(run.nets.subgoal, run.grid_map)


def steer_scenarios(
    source: ScenarioSource,
    *,
    run: Run | MapsRun | None = None,
    controller: str = "subgoal",
    order: str | None = None,
    map_file: str | Path | None = None,
    stages: tuple[Stage, ...] | None = None,
    label: str = "<request>",
) -> EvalReport:
    """Steer every scenario of ``source`` with ``run``'s ``controller`` (or BFS with ``controller="oracle"``
    and no run, on ``map_file`` or the scenarios' own map, or key-door ``stages``); ``order`` overrides the
    file's. Bad input raises `InputError` with one line naming the file, scenario and field."""
    if controller not in CONTROLLERS:
        raise InputError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    if (controller == "oracle") == (run is not None):
        raise InputError("steer either a run's network or the oracle (with no run)")
    if order is not None and order not in [o.value for o in Order]:  # a list: the order may be any JSON
        raise InputError(f"order must be one of {', '.join(o.value for o in Order)}, got {order!r}")
    from steerable.unseen.runs import MapsRun

    if isinstance(run, MapsRun):
        return _steer_on_any_map(source, run, controller=controller, order=order, map_file=map_file, label=label)
    if source_env(source) == "keydoor":
        if stages is None and run is None:
            stages = stages_or_default(map_file)
        return _steer_keydoor(source, run=run, order=order, stages=stages, label=label, controller=controller)
    grid_map = None
    if run is not None and run.config.task == "keydoor":
        raise InputError(f"{label}: grid scenarios, but the run was trained on key-door")
    if run is not None:
        if map_file and not GridMap.from_file(map_file).same_layout(run.grid_map):
            raise InputError(f"{map_file}: not the map the run was trained on ({run.grid_map.describe()})")
        grid_map = run.grid_map
    elif map_file:
        grid_map = GridMap.from_file(map_file)
    if isinstance(source, dict):
        scenario_set = parse_scenarios(source, source=label, grid_map=grid_map)
    else:
        scenario_set = load_scenarios(source, grid_map=grid_map)
    visits = None
    if run is None:
        steerer: Controller = OracleController(scenario_set.grid_map)
    else:
        steerer = run_controller(run, controller)
        visits = run.visits_subgoal if controller == "subgoal" else None
    return evaluate(
        steerer,
        scenario_set,
        order=Order(order) if order else None,
        controller_name=controller,
        visit_counts=visits,
    )


def _steer_on_any_map(
    source: ScenarioSource, run: MapsRun, *, controller: str, order: str | None, map_file: str | Path | None, label: str
) -> EvalReport:
    """A train-maps run steers on the scenarios' own map (or ``map_file``), which it need not have seen."""
    from steerable.unseen.runs import check_map_size, default_budget

    if controller != "subgoal":
        raise InputError("a train-maps run steers its sub-goal network (controller subgoal)")
    if source_env(source) != "grid":
        raise InputError(f"{label}: a train-maps run steers on grid maps, not key-door stages")
    grid_map = GridMap.from_file(map_file) if map_file else None
    if isinstance(source, dict):
        scenario_set = parse_scenarios(source, source=label, grid_map=grid_map)
    else:
        scenario_set = load_scenarios(source, grid_map=grid_map)
    check_map_size(scenario_set.grid_map)
    if not scenario_set.budget_given:  # a long leg of a big maze can outrun the default 100 steps
        scenario_set = replace(scenario_set, budget_per_subgoal=default_budget(scenario_set.grid_map))
    return evaluate(
        run.controller(scenario_set.grid_map),
        scenario_set,
        order=Order(order) if order else None,
        controller_name=controller,
    )


def _steer_keydoor(
    source: ScenarioSource,
    *,
    run: Run | None,
    order: str | None,
    stages: tuple[Stage, ...] | None,
    label: str,
    controller: str,
) -> EvalReport:
    from steerable.evaluation.controllers import oracle_stages, subgoal_stages

    if order and order != Order.GIVEN.value:
        raise InputError("key-door scenarios are steered in the given order only")
    if run is not None and controller != "subgoal":
        raise InputError("key-door scenarios steer the sub-goal network (controller subgoal)")
    on = run.stages if run is not None else stages
    if isinstance(source, dict):
        scenario_set = parse_keydoor_scenarios(source, source=label, stages=on)
    else:
        scenario_set = load_keydoor_scenarios(source, stages=on)
    if run is None:
        return evaluate_keydoor(oracle_stages(scenario_set.stages), scenario_set, controller_name="oracle")
    return evaluate_keydoor(
        subgoal_stages(run.nets.subgoal, scenario_set.stages),
        scenario_set,
        visit_counts=run.visits_subgoal,
        controller_name="subgoal",
    )
