"""The grid experiment as a library function: train, learn sub-goal variants from the same run, evaluate.

Returns plain data (JSON-ready dicts); `steerable.report` turns it into tables and figures, the CLI writes it.
One policy run per seed serves every sub-goal variant: each is learned afresh (`learn_subgoals`, seeded on a
stream of its own) from the same trajectories, so the variants differ only in how D_s was edited.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from steerable.config import TrainConfig
from steerable.controllers import PolicyController, SubgoalController
from steerable.envs.maps import GridMap
from steerable.evaluate import Controller, EvalReport, evaluate
from steerable.scenarios import ScenarioSet
from steerable.train import TrainResult, Trajectory, learn_subgoals, train

# name -> (editing, shaping) of the sub-goal network, the paper's ablations (SPEC, method step 6).
SUBGOAL_VARIANTS: dict[str, tuple[str, bool]] = {
    "forward": ("forward", False),
    "bidirectional": ("bidirectional", False),
    "bidirectional_shaped": ("bidirectional", True),
}
LATE_EPISODES = 300


@dataclass(frozen=True)
class VariantResult:
    """One controller evaluated on every scenario set."""

    reports: dict[str, EvalReport]

    def to_json(self) -> dict[str, Any]:
        return {name: report.to_json() for name, report in self.reports.items()}


def evaluate_sets(
    controller: Controller, scenario_sets: dict[str, ScenarioSet], visits: np.ndarray | None, name: str
) -> VariantResult:
    return VariantResult(
        {
            set_name: evaluate(controller, scenario_set, visit_counts=visits, controller_name=name)
            for set_name, scenario_set in scenario_sets.items()
        }
    )


def unvisited_subgoals(report: EvalReport) -> tuple[int, int]:
    """(sub-goals lying in cells never visited by the trajectories behind D_s, how many of those were reached)."""
    total = reached = 0
    for result in report.scenarios:
        for visited, hit in zip(result.subgoals_visited_in_training or [], result.reached, strict=False):
            if not visited:
                total += 1
                reached += int(hit)
    return total, reached


def late_subset(trajectories: Sequence[Trajectory], count: int) -> list[Trajectory]:
    return list(trajectories[-count:])


def grid_seed(
    config: TrainConfig,
    grid_map: GridMap,
    scenario_sets: dict[str, ScenarioSet],
    *,
    variants: Sequence[str] = tuple(SUBGOAL_VARIANTS),
    late_episodes: int = LATE_EPISODES,
    progress: Callable[[dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Everything the grid experiment measures for one seed (``config.seed``)."""
    started = time.perf_counter()
    result: TrainResult = train(config, grid_map, progress=progress)
    out: dict[str, Any] = {"seed": config.seed, "train": result.summary, "variants": {}}
    policy = PolicyController(result.nets.policy, grid_map)
    out["variants"]["policy"] = evaluate_sets(policy, scenario_sets, None, "policy").to_json()
    inverse = result.nets.inverse
    for name in variants:
        editing, shaping = SUBGOAL_VARIANTS[name]
        variant_config = config.replace(editing=editing, shaping=shaping, subgoal_schedule="after")
        learner = learn_subgoals(result.trajectories, inverse=inverse, config=variant_config, grid_map=grid_map)
        controller = SubgoalController(learner.net, grid_map)
        out["variants"][name] = evaluate_sets(controller, scenario_sets, learner.visits, name).to_json()
        out["variants"][name]["edit_stats"] = learner.stats
    # The sub-goal network from late episodes only (the policy has converged: narrow, near-identical routes).
    late = late_subset(result.trajectories, late_episodes)
    learner = learn_subgoals(late, inverse=inverse, config=config.replace(subgoal_schedule="after"), grid_map=grid_map)
    late_eval = evaluate_sets(SubgoalController(learner.net, grid_map), scenario_sets, learner.visits, "late")
    counts = [unvisited_subgoals(report) for report in late_eval.reports.values()]
    out["late"] = {
        "episodes": len(late),
        "cells_visited": int((learner.visits > 0).sum()),
        "cells_free": len(grid_map.free_cells),
        "unvisited_subgoals": sum(c[0] for c in counts),
        "unvisited_reached": sum(c[1] for c in counts),
        **late_eval.to_json(),
    }
    out["visits_all"] = result.visits_all.tolist()
    out["seconds"] = time.perf_counter() - started
    return out


def summarise(seed_results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean and spread over seeds of every variant's summary numbers, per scenario set."""
    table: dict[str, Any] = {}
    names = [n for n in seed_results[0]["variants"]]
    for name in [*names, "late"]:
        per_set: dict[str, Any] = {}

        def source(r: dict[str, Any], n: str = name) -> dict[str, Any]:
            return r["late"] if n == "late" else r["variants"][n]

        for set_name, first in source(seed_results[0]).items():
            if not isinstance(first, dict) or "summary" not in first:
                continue
            stats = {}
            for key in ("success_rate", "subgoal_hit_rate", "mean_steps", "mean_optimal_ratio"):
                values = [source(r)[set_name]["summary"][key] for r in seed_results]
                known = [v for v in values if v is not None]
                stats[key] = {
                    "mean": float(np.mean(known)) if known else None,
                    "min": float(np.min(known)) if known else None,
                    "max": float(np.max(known)) if known else None,
                    "values": values,
                }
            per_set[set_name] = stats
        table[name] = per_set
    return table
