"""The grid experiment as a library function: train, learn sub-goal variants from the same run, evaluate.

Returns plain data (JSON-ready dicts); `steerable.experiments.grid_report` turns it into tables and figures,
the CLI writes it.
One policy run per seed serves every sub-goal variant: each is learned afresh (`learn_subgoals`, seeded on a
stream of its own) from the same trajectories, so the variants differ only in how D_s was edited.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from steerable.config import TrainConfig
from steerable.evaluation.controllers import Controller, StageControllers
from steerable.evaluation.protocol import EvalReport, evaluate, greedy_rollout
from steerable.evaluation.results import mean_of
from steerable.evaluation.scenarios import ScenarioSet
from steerable.experiments.parallel import SUMMARY_METRICS, Budget, Runner, over_runs, results_of, run_all
from steerable.maps.grid_map import GridMap
from steerable.methods.paper.controllers import PolicyController, SubgoalController
from steerable.methods.paper.train import TrainResult, train
from steerable.subgoals.learn import learn_subgoals
from steerable.subgoals.walks import Trajectory
from steerable.words import labels

# name -> (objective, editing, shaping) of the sub-goal network: the paper's ablations (docs/protocol.md, Method,
# step 6), all SIL, and ours, the shortest paths of the walks' graph ("paths", `steerable.subgoals.paths`).
SUBGOAL_VARIANTS: dict[str, tuple[str, str, bool]] = {
    "forward": ("sil", "forward", False),
    "bidirectional": ("sil", "bidirectional", False),
    "bidirectional_shaped": ("sil", "bidirectional", True),
    "paths": ("paths", "bidirectional", False),
    "bidirectional_pair_inverse": ("sil", "bidirectional", False),
}
LATE_EPISODES = 300


def evaluate_sets(
    controller: Controller | StageControllers,
    scenario_sets: Mapping[str, Any],
    *,
    visits: np.ndarray | None = None,
    name: str,
    steer: Callable[..., EvalReport] = evaluate,
) -> dict[str, Any]:
    """``controller`` (named ``name``) steered through every scenario set by ``steer`` (`evaluate`, or
    `evaluate_keydoor` for key-door sets): each set's report, as JSON."""
    return {
        set_name: steer(controller, scenario_set, visit_counts=visits, controller_name=name).to_json()
        for set_name, scenario_set in scenario_sets.items()
    }


def unvisited_subgoals(report: dict[str, Any]) -> tuple[int, int]:
    """(sub-goals lying in cells never visited by the trajectories behind D_s, how many of those were reached)."""
    flags = [
        hit
        for result in report["scenarios"]
        for visited, hit in zip(result.get("subgoals_visited_in_training", []), result["reached"], strict=False)
        if not visited
    ]
    return len(flags), sum(flags)


def _subgoal_variant(
    name: str,
    trajectories: Sequence[Trajectory],
    result: TrainResult,
    config: TrainConfig,
    scenario_sets: dict[str, ScenarioSet],
) -> dict[str, Any]:
    objective, editing, shaping = SUBGOAL_VARIANTS[name.removesuffix("_all")]
    variant_config = config.replace(
        subgoal_objective=objective, editing=editing, shaping=shaping, subgoal_schedule="after"
    )
    grid_map = result.grid_map
    learner = learn_subgoals(trajectories, inverse=result.nets.inverse, config=variant_config, task=result.task)
    controller = SubgoalController(learner.net, grid_map)
    out = evaluate_sets(controller, scenario_sets, visits=learner.visits, name=name)
    _, reached = greedy_rollout(controller, grid_map, max_steps=config.max_steps)
    counts = [unvisited_subgoals(report) for report in out.values()]
    out.update(
        {
            "edit_stats": learner.stats,
            "train_target": {"success": reached},
            "episodes": len(trajectories),
            "cells_visited": int((learner.visits > 0).sum()),
            "unvisited_subgoals": sum(c[0] for c in counts),
            "unvisited_reached": sum(c[1] for c in counts),
        }
    )
    return out


def grid_seed(
    config: TrainConfig,
    grid_map: GridMap,
    scenario_sets: dict[str, ScenarioSet],
    *,
    late_episodes: int = LATE_EPISODES,
    shared: bool = True,
    progress: Callable[[dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Everything the grid experiment measures for one seed (``config.seed``).

    The sub-goal ablations (forward, bidirectional, bidirectional_shaped, paths) learn from the last
    ``late_episodes`` episodes, when the policy has converged and walks near-identical routes up and left (a
    window of our choosing: the paper gives 300 episodes for key-door only, and its Algorithm 1 edits every
    episode). ``*_all`` variants learn from every episode, exploration included, as Algorithm 1.
    """
    started = time.perf_counter()
    result: TrainResult = train(config.replace(editing="none"), grid_map, progress=progress)
    out: dict[str, Any] = {"seed": config.seed, "train": result.summary, "variants": {}}
    policy = PolicyController(result.nets.policy, grid_map)
    out["variants"]["policy"] = evaluate_sets(policy, scenario_sets, name="policy")
    late = result.trajectories[-late_episodes:]
    for name in (n for n in SUBGOAL_VARIANTS if n != "bidirectional_pair_inverse"):  # that one: its own run, below
        out["variants"][name] = _subgoal_variant(name, late, result, config, scenario_sets)
    for name in ("forward_all", "bidirectional_shaped_all", "paths_all"):
        out["variants"][name] = _subgoal_variant(name, result.trajectories, result, config, scenario_sets)
    out["cells_free"] = len(grid_map.free_cells)
    out["visits_all"] = result.visits_all.tolist()
    out["metrics"] = result.metrics
    # The ablation: one goal-conditioned policy network that also imitates D_s; and then with the dedicated
    # network's width, value coefficient, learning rate and clipping for its D_s updates, so that the sharing is
    # the only difference
    sharing = {"shared": {}, "shared_matched": {"shared_matched": True, "hidden": config.subgoal_hidden}}
    for name, changes in sharing.items() if shared else ():
        run = train(config.replace(shared=True, editing="bidirectional", subgoal_objective="sil", **changes), grid_map)
        out["variants"][name] = evaluate_sets(SubgoalController(run.nets.policy, grid_map), scenario_sets, name=name)
        out[f"{name}_train"] = run.summary
        if name == "shared":
            out["visits_shared"] = run.visits_all.tolist()
    # The paper's inverse inputs [s, s']: the run again with only the inverse module changed, which moves
    # nothing else (its own Adam moments, no clipping with the policy, the same random draws), so the walks
    # are the same and the reverse walks come from that module
    pair_run = train(config.replace(editing="none", inverse_inputs="pair"), grid_map)
    out["variants"]["bidirectional_pair_inverse"] = _subgoal_variant(
        "bidirectional_pair_inverse", pair_run.trajectories[-late_episodes:], pair_run, config, scenario_sets
    )
    out["inverse"] = {
        "offset_accuracy": result.summary["inverse_accuracy"],
        "pair_accuracy": pair_run.summary["inverse_accuracy"],
        "same_walks": len(result.trajectories) == len(pair_run.trajectories)
        and all(
            np.array_equal(a.positions, b.positions) and np.array_equal(a.actions, b.actions)
            for a, b in zip(result.trajectories, pair_run.trajectories, strict=True)
        ),
    }
    out["seconds"] = time.perf_counter() - started
    return out


SET_KEYS = {"grid-26": "grid26", "grid-20": "grid20"}

LABELS = labels("grid")["labels"]
"""What each ablation is, in the reports' words."""
ABLATIONS = tuple(LABELS)
"""Every ablation, in the order the reports show them (``labels.toml``'s)."""

PAPER_GRID = labels("grid")["paper"]
"""The protocol's table of the paper's claims (docs/protocol.md), printed beside ours."""


BUDGETS = {
    "full": {"episodes": 10_000, "subgoal_updates": 3000, "seeds": 3},
    "quick": {"episodes": 3000, "subgoal_updates": 1500, "seeds": 1},
}
"""How big a reproduction is (`budget_of`): the paper's budgets, or a quick run of the same shape."""


def _seed_job(payload: tuple[dict[str, Any], list[str], int]) -> dict[str, Any]:
    """One seed of the grid experiment, in a worker process (arguments and result are plain data)."""
    from steerable.config import config_from_dict
    from steerable.envs.registry import default_map
    from steerable.evaluation.scenarios import load_scenarios

    config_data, set_names, late = payload
    sets = {name: load_scenarios(name) for name in set_names}
    return grid_seed(config_from_dict(config_data), default_map(), sets, late_episodes=late)


def reproduce_grid(
    *,
    budget: Budget,
    base: TrainConfig | None = None,
    workers: int = 2,
    runner: Runner | None = None,
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """The paper's grid experiment over ``budget.seeds`` seeds, seeds in parallel worker processes.

    Returns the ``results.json`` data: per ablation the training-target check and the summary numbers on
    grid-26 and grid-20 (mean over seeds, with each seed's value), the late-episodes experiment, and per seed
    everything the figures need.
    """
    started = time.perf_counter()
    base = (base or TrainConfig()).replace(episodes=budget.episodes, subgoal_updates_after=budget.subgoal_updates)
    payloads = [(base.replace(seed=seed).to_dict(), list(SET_KEYS), LATE_EPISODES) for seed in range(budget.seeds)]

    def finished(result: dict[str, Any]) -> None:
        s = result["train"]
        log(
            f"seed {result['seed']}: {s['episodes']} episodes, policy reaches the target: "
            f"{'yes' if s['policy_reaches_target'] else 'no'}, {result['seconds']:.0f} s"
        )

    seed_results = run_all(_seed_job, payloads, workers=workers, log=finished, runner=runner)

    return results_of(
        "grid",
        started,
        budget={**budget, "late_episodes": LATE_EPISODES},
        config=base.to_dict(),
        ablations=ablation_table(seed_results),
        late=late_table(seed_results),
        paper=PAPER_GRID,
        seeds=seed_results,
    )


def _target_reached(seed: dict[str, Any], name: str) -> bool:
    if name == "policy":
        return bool(seed["train"]["policy_reaches_target"])
    if name in ("shared", "shared_matched"):
        return bool(seed[f"{name}_train"]["policy_reaches_target"])
    # A sub-goal network steered from the training start to the training target (no sub-goals).
    return bool(seed["variants"][name].get("train_target", {}).get("success", False))


def ablation_table(seed_results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``{NAME: {"train_target_reached", "grid26": {...}, "grid20": {...}}}``, means over seeds (results.json)."""
    table: dict[str, Any] = {}
    for name in ABLATIONS:
        if name not in seed_results[0]["variants"]:
            continue
        reached = [_target_reached(seed, name) for seed in seed_results]
        entry: dict[str, Any] = {"train_target_reached": all(reached), "train_target_reached_seeds": reached}
        for set_name, key in SET_KEYS.items():
            summaries = [seed["variants"][name][set_name]["summary"] for seed in seed_results]
            entry[key] = {}
            for metric, values in over_runs(summaries, SUMMARY_METRICS).items():
                entry[key] |= {metric: mean_of(values), f"{metric}_seeds": values}
        table[name] = entry
    return table


def late_table(seed_results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Sub-goals in cells the trajectories behind D_s never visited, and how many were reached."""
    out: dict[str, Any] = {"cells_free": seed_results[0]["cells_free"]}
    for name in ("bidirectional_shaped", "bidirectional_shaped_all"):
        entries = [seed["variants"][name] for seed in seed_results]
        seeds = over_runs(entries, ("cells_visited", "unvisited_subgoals", "unvisited_reached"))
        out[name] = {"episodes": entries[0]["episodes"], **{f"{key}_seeds": v for key, v in seeds.items()}}
    return out
