"""Steering on maps never seen (ours), as library functions that return plain data.

Each variant of `steerable train maps` trains on its stream of generated maps (squares of 7 to 12 cells), once
per seed, and is steered by the paper's protocol through random scenarios (1-3 sub-goals, a quarter round
trips) on held-out maps: rooms, mazes without and with loops and obstacle fields of 12 x 12, 24 x 16 and
32 x 32, from a seed stream no training map is drawn from, and Minigrid's FourRooms and MultiRoom layouts
(imported with `from_minigrid`, never trained on; only with the ``minigrid`` extra). The sub-goal budget is a
map's free-cell count: a leg of a 32 x 32 maze can be longer than the default 100 steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from importlib.util import find_spec
from typing import Any

import numpy as np
import torch

from steerable.evaluation.controllers import MapController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import ScenarioSet, map_budget, scenario_set_to_json
from steerable.experiments.parallel import Budget, Runner, over_runs, results_of, run_all, runs_of
from steerable.maps.generate import family_map
from steerable.maps.grid_map import GridMap
from steerable.methods.maps.config import MapsConfig, maps_config_from_dict
from steerable.methods.maps.train import train_maps
from steerable.subgoals.maps_net import MapsSubgoalNet, move_model_errors
from steerable.words import labels

VARIANTS: dict[str, dict[str, Any]] = {
    "ours": {},
    "forward_only": {"bidirectional": False},
    "sigmoid_gradient": {"move_gradient": "sigmoid"},
    "sil_shaped": {"loss": "sil", "shaping": True},
    "sil": {"loss": "sil"},
    "patch": {"network": "patch"},
}
VARIANT_LABELS = labels("unseen")["labels"]
"""What each variant is, in the reports' words."""
FAMILY_LABELS = labels("unseen")["families"]
"""Each kind of held-out map, in the reports' words."""
GENERATED = ("rooms", "maze", "maze-loops", "obstacles")
MINIGRID = ("MiniGrid-FourRooms-v0", "MiniGrid-MultiRoom-N6-v0")
HELD_OUT_SEED = 10_000
"""Held-out maps and their scenarios are drawn from seeds 10,000 on, on a stream of their own."""


BUDGETS: dict[str, dict[str, Any]] = {
    "full": {
        "episodes": MapsConfig().episodes,
        "seeds": 3,
        "sizes": [[12, 12], [24, 16], [32, 32]],
        "maps_per_size": 3,
        "scenarios_per_map": 10,
        "minigrid_maps": 5,
    },
    "quick": {
        "episodes": 400,
        "seeds": 1,
        "sizes": [[12, 12], [32, 32]],
        "maps_per_size": 1,
        "scenarios_per_map": 5,
        "minigrid_maps": 1,
    },
}
"""How big a reproduction is (`budget_of`): training maps, seeds, and the held-out maps and scenarios."""


def held_out_sets(budget: Budget) -> list[tuple[str, str, ScenarioSet]]:
    """``(family, map name, scenarios)`` of every held-out map; Minigrid's only with the ``minigrid`` extra."""
    generated = range(HELD_OUT_SEED, HELD_OUT_SEED + budget.maps_per_size)
    drawn = [
        (family, f"{family}-{width}x{height}-{seed}", family_map(family, width, height, seed, stream="heldout"), seed)
        for family in GENERATED
        for width, height in budget.sizes
        for seed in generated
    ]
    if find_spec("minigrid") is not None:
        from steerable.maps.minigrid_import import from_minigrid

        layouts = range(HELD_OUT_SEED, HELD_OUT_SEED + budget.minigrid_maps)
        drawn += [
            (env_id, f"{env_id}-{seed}", from_minigrid(env_id, seed), seed) for env_id in MINIGRID for seed in layouts
        ]
    return [(family, name, _scenarios(grid_map, budget, seed)) for family, name, grid_map, seed in drawn]


def _scenarios(grid_map: GridMap, budget: Budget, seed: int) -> ScenarioSet:
    drawn = random_scenarios(grid_map, count=budget.scenarios_per_map, seed=seed)
    return replace(drawn, budget_per_subgoal=map_budget(grid_map))


def unseen_trial(config: MapsConfig, budget: Budget) -> dict[str, Any]:
    """Train one variant for one seed and steer it on every held-out map."""
    result = train_maps(config)  # seeds everything, and sets torch to one thread
    sets = held_out_sets(budget)
    out: dict[str, Any] = {"train": result.summary, "sets": []}
    for family, name, scenario_set in sets:
        # the network's own value iteration, as each variant trained with: a variant whose move model is wrong
        # is measured by what it learned, and the committed results stay comparable (A* over a wrong model
        # moves their numbers both ways; over ours it walks paths as short)
        controller = MapController(result.net, scenario_set.grid_map, planner="value_iteration")
        started = time.perf_counter()
        report = evaluate(controller, scenario_set, controller_name="subgoal")
        seconds = (time.perf_counter() - started) / len(scenario_set)
        entry = {
            "family": family,
            "map": name,
            "size": [scenario_set.grid_map.width, scenario_set.grid_map.height],
            "seconds_per_scenario": seconds,
            "scenario_file": scenario_set_to_json(scenario_set),
            **report.to_json(),
        }
        if isinstance(result.net, MapsSubgoalNet):
            walls = torch.from_numpy(np.array(scenario_set.grid_map.wall_mask[None]))
            entry["move_model"] = move_model_errors(result.net, walls)
        out["sets"].append(entry)
    return out


def _job(payload: tuple[str, dict[str, Any], dict[str, Any]]) -> dict[str, Any]:
    name, config_data, budget_data = payload
    budget = Budget(budget_data)
    config = maps_config_from_dict(config_data)
    return {"variant": name, "seed": config.seed, **unseen_trial(config, budget)}


def reproduce_unseen(
    *,
    budget: Budget,
    base: MapsConfig | None = None,
    workers: int = 2,
    runner: Runner | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Every variant x seed in worker processes; returns the ``results.json`` data."""
    started = time.perf_counter()
    base = replace(base or MapsConfig(), episodes=budget.episodes)
    budget_data = {**budget, "sizes": [list(s) for s in budget.sizes]}
    payloads = [
        (name, replace(base, seed=seed, **overrides).to_dict(), budget_data)
        for name, overrides in VARIANTS.items()
        for seed in range(budget.seeds)
    ]

    def finished(trial: dict[str, Any]) -> None:
        rate = np.mean([s["summary"]["success_rate"] for s in trial["sets"]])
        seconds = trial["train"]["train_seconds"]
        log(f"{trial['variant']} seed {trial['seed']}: mean success {rate:.0%} ({seconds:.0f} s)")

    done = run_all(_job, payloads, workers=workers, log=finished, runner=runner)
    families = list(dict.fromkeys(s["family"] for s in done[0]["sets"]))
    return results_of(
        "unseen",
        started,
        budget=budget_data,
        config=base.to_dict(),
        variants={name: {**base.to_dict(), **VARIANTS[name]} for name in VARIANTS},
        families=families,
        summary=unseen_summary(done, families),
        trials=done,
    )


FAMILY_METRICS = ("success_rate", "mean_optimal_ratio", "scenarios", "max_seconds_per_scenario", "wall_moves_wrong")
"""What a summary keeps per seed of each variant on each kind of held-out map (`family_numbers`)."""


def unseen_summary(trials: list[dict[str, Any]], families: list[str]) -> dict[str, Any]:
    """``{VARIANT: {FAMILY: {metric: [per seed]}}}`` (`family_numbers`), and each variant's training time."""
    out: dict[str, Any] = {}
    for name in VARIANTS:
        runs = runs_of(trials, variant=name)
        out[name] = {"train_seconds": [t["train"]["train_seconds"] for t in runs]}
        for family in [*families, "all"]:
            out[name][family] = over_runs([family_numbers(t["sets"], family) for t in runs], FAMILY_METRICS)
    return out


def family_numbers(sets: list[dict[str, Any]], family: str) -> dict[str, Any]:
    """One trial on the held-out maps of ``family`` (``"all"``: every map): success over its scenarios,
    steps/optimal over its successful ones, the slowest steering of a scenario, and the move model's wrong wall
    moves."""
    sets = [s for s in sets if family in ("all", s["family"])]
    scenarios = [r for s in sets for r in s["scenarios"]]
    ratios = [r["steps"] / r["optimal_steps"] for r in scenarios if r["success"] and r["optimal_steps"]]
    models = [s["move_model"] for s in sets if "move_model" in s]
    wrong = [m["wall_moves_wrong"] / max(1, m["wall_moves"]) for m in models]
    return {
        "success_rate": float(np.mean([r["success"] for r in scenarios])),
        "mean_optimal_ratio": float(np.mean(ratios)) if ratios else None,
        "scenarios": len(scenarios),
        "max_seconds_per_scenario": max(s["seconds_per_scenario"] for s in sets),
        "wall_moves_wrong": float(np.mean(wrong)) if wrong else None,
    }
