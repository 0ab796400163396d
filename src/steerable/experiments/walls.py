"""The walled-maps experiment (ours): steering where the straight line is wrong, as library functions.

On each shipped walled map (four rooms, 13 x 13; two rooms joined by one door, 20 x 20) and each seed, the
policy network trains once (`steerable train grid --map` defaults); sub-goal networks then learn from its
walks by our objective (the default, "paths") and by the paper's (SIL with and without shaping), and are
steered through random held-out scenarios (1-3 sub-goals, round trips included; a seed nobody tuned on) and,
on four rooms, the shipped set. Each network is diagnosed over every (cell, goal) pair; the supervised upper
bound is computed once per map. Everything returned is plain data.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from importlib import resources
from typing import Any

from steerable.config import TrainConfig
from steerable.evaluation.diagnostics import Pairs, diagnose, supervised_upper_bound
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import load_scenarios
from steerable.experiments.grid import evaluate_sets
from steerable.experiments.parallel import SUMMARY_METRICS, Budget, Runner, over_runs, results_of, run_all, runs_of
from steerable.maps.grid_map import GridMap
from steerable.methods.paper.controllers import SubgoalController
from steerable.methods.paper.train import train
from steerable.subgoals.learn import learn_subgoals
from steerable.words import labels

MAPS = ("four-rooms", "two-rooms")
"""Shipped maps (``steerable/data/maps/NAME.txt``); a shipped scenario set of the same name is steered too."""
HELD_OUT = {"count": 40, "seed": 1000}
"""The random held-out scenarios per map (`random_scenarios`): seed 1000, drawn once and tuned on by nobody."""
VARIANTS: dict[str, tuple[str, bool]] = {
    # name -> (sub-goal objective, shaping)
    "paths": ("paths", False),
    "sil_shaped": ("sil", True),
    "sil": ("sil", False),
}
VARIANT_LABELS = labels("walls")["labels"]
"""What each sub-goal variant is, in the reports' words."""
UPPER_BOUND_UPDATES = 6000
"""Batches of 512 the supervised upper bound trains for, on every map (epochs follow from its pairs)."""


def shipped_map(name: str) -> GridMap:
    """A map shipped with the package, by name (`MAPS`)."""
    return GridMap.from_file(str(resources.files("steerable") / "data" / "maps" / f"{name}.txt"))


BUDGETS = {"full": {"episodes": TrainConfig().episodes, "seeds": 3}, "quick": {"episodes": 3000, "seeds": 1}}
"""How big a reproduction is (`budget_of`): 3 seeds of `steerable train grid --map` defaults, or a quick run."""


def walls_seed(config: TrainConfig, map_name: str) -> dict[str, Any]:
    """Everything the experiment measures on one map for one seed (``config.seed``)."""
    started = time.perf_counter()
    grid_map = shipped_map(map_name)
    result = train(config.replace(editing="none"), grid_map)
    policy_seconds = time.perf_counter() - started
    sets = {"held_out": random_scenarios(grid_map, count=HELD_OUT["count"], seed=HELD_OUT["seed"])}
    if map_name == "four-rooms":
        sets["shipped"] = load_scenarios(map_name)
    out: dict[str, Any] = {
        "map": map_name,
        "seed": config.seed,
        "train": result.summary,
        "policy_seconds": policy_seconds,
        "variants": {},
    }
    for name, (objective, shaping) in VARIANTS.items():
        variant_started = time.perf_counter()
        variant_config = config.replace(subgoal_objective=objective, shaping=shaping)
        learner = learn_subgoals(result.trajectories, inverse=result.nets.inverse, config=variant_config, task=grid_map)
        seconds = time.perf_counter() - variant_started
        controller = SubgoalController(learner.net, grid_map)
        (diagnosis,) = diagnose(learner.net, [grid_map], subgoal_pairs=learner.pair_coverage())
        out["variants"][name] = {
            "subgoal_seconds": seconds,
            "diagnosis": diagnosis.to_json(),
            **evaluate_sets(controller, sets, visits=learner.visits, name=name),
        }
    out["seconds"] = time.perf_counter() - started
    return out


def upper_bound(map_name: str, hidden: int) -> dict[str, Any]:
    """The supervised upper bound of the default sub-goal network on a map (`supervised_upper_bound`)."""
    grid_map = shipped_map(map_name)
    epochs = math.ceil(UPPER_BOUND_UPDATES * 512 / len(Pairs.of(grid_map)))
    shortest, reached, _ = supervised_upper_bound(grid_map, hidden=hidden, epochs=epochs, cell_net=True)
    return {"map": map_name, "epochs": epochs, "greedy_shortest": shortest, "reached": reached}


def _job(payload: tuple[str, str, dict[str, Any]]) -> dict[str, Any]:
    """One job in a worker process: a (map, seed) or a map's upper bound (plain data in and out)."""
    from steerable.config import config_from_dict

    kind, map_name, config_data = payload
    config = config_from_dict(config_data)
    if kind == "bound":
        return upper_bound(map_name, config.subgoal_hidden)
    return walls_seed(config, map_name)


def reproduce_walls(
    *,
    budget: Budget,
    base: TrainConfig | None = None,
    workers: int = 2,
    runner: Runner | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """The walled-maps experiment: every (map, seed) and each map's upper bound, in parallel worker processes.
    Returns the ``results.json`` data: per map and variant the held-out and shipped numbers over seeds, and
    every seed's measurements."""
    started = time.perf_counter()
    base = (base or TrainConfig()).replace(episodes=budget.episodes)
    payloads = [("bound", name, base.to_dict()) for name in MAPS]
    payloads += [("seed", name, base.replace(seed=seed).to_dict()) for name in MAPS for seed in range(budget.seeds)]

    def finished(result: dict[str, Any]) -> None:
        if "variants" in result:
            held = ", ".join(
                f"{n} {v['held_out']['summary']['success_rate']:.0%}" for n, v in result["variants"].items()
            )
            log(f"{result['map']} seed {result['seed']}: held-out success {held} ({result['seconds']:.0f} s)")

    done = run_all(_job, payloads, workers=workers, log=finished, runner=runner)
    seeds = [r for r in done if "variants" in r]
    return results_of(
        "walls",
        started,
        budget=dict(budget),
        config=base.to_dict(),
        held_out=HELD_OUT,
        upper_bounds={r["map"]: r for r in done if "epochs" in r},
        summary=walls_summary(seeds),
        seeds=seeds,
    )


DIAGNOSIS_KEYS = ("greedy_shortest", "reached", "mean_ratio", "coverage", "shortest_coverage")
"""The diagnostic's numbers a summary keeps per seed."""


def walls_summary(seeds: list[dict[str, Any]]) -> dict[str, Any]:
    """``{MAP: {VARIANT: {SET: {metric: [per seed]}, "diagnosis": {...}, "train_seconds": [...]}}}``."""
    out: dict[str, Any] = {}
    for map_name in MAPS:
        runs = runs_of(seeds, map=map_name)
        if not runs:
            continue
        out[map_name] = {}
        for name in VARIANTS:
            entries = [r["variants"][name] for r in runs]
            out[map_name][name] = {
                "train_seconds": [
                    r["policy_seconds"] + e["subgoal_seconds"] for r, e in zip(runs, entries, strict=True)
                ],
                "diagnosis": over_runs([e["diagnosis"] for e in entries], DIAGNOSIS_KEYS),
                **{
                    set_name: over_runs([e[set_name]["summary"] for e in entries], SUMMARY_METRICS)
                    for set_name in ("held_out", "shipped")
                    if set_name in entries[0]
                },
            }
    return out
