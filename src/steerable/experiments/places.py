"""`steerable reproduce places`: the paper's own setting on real maps. Dropped into a Moving AI map
it is not given, the agent learns the place by moving through it, then is steered anywhere.

Per map and seed, from a cell of the map's largest region (seed 0: its first, row by row): **coverage**
against env steps of ours (`MEMORY`), the paper's ASIL + RND and the frontier explorer; **steering** on what
the walks sensed (`steerable.agent.belief.Belief`) by a `train maps` run, beside the frontier's half walk;
and **the paper's sub-goal network** on `VARIANT_MAP`. The report's text (``data/reports/places.md``) says
how each is measured. Memory and time are linear in cells; nothing holds a cells x cells table.
"""

from __future__ import annotations

import itertools
import math
import resource
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from steerable.agent.belief import Belief
from steerable.agent.frontier import coverage_of, frontier_explore
from steerable.config import TrainConfig
from steerable.envs.vector import grid_task
from steerable.errors import InputError
from steerable.evaluation.controllers import MapController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import ScenarioSet, map_budget
from steerable.experiments.parallel import Budget, Log, Runner, results_of, run_all
from steerable.maps.grid_map import GridMap, Pos
from steerable.methods.maps.config import MapsConfig
from steerable.methods.maps.run import MapsRun
from steerable.methods.maps.train import train_maps
from steerable.methods.paper.controllers import SubgoalController
from steerable.methods.paper.train import train
from steerable.methods.registry import load_run, save_run
from steerable.planning.bfs import regions
from steerable.seeding import derive_seed
from steerable.subgoals.move_table import MoveTable

MAPS = ("room-64-64-8", "den312d", "maze-128-128-2", "lak303d", "Berlin_1_256")
"""The issue's five maps, smallest first (the bar is the first four; Berlin_1_256 is the aim)."""
VARIANT_MAP = "room-64-64-8"
"""Where the paper's own agent and sub-goal network are steered beside ours (its `paths` table of cells x
cells pairs fits here, and its walks are short enough)."""
FIGURE_MAPS = ("den312d", "maze-128-128-2", "Berlin_1_256")
MEMORY: dict[str, Any] = {
    "explore_memory": True,
    "stop_when_explored": True,
    "num_envs": 1,
    "max_steps": 4000,
    "episodes": 80,
    "editing": "none",
}
"""Ours: `train grid` exploring with memory, one copy, 4,000-step episodes (docs/places-diagnosis.md's rows),
ended when nothing is left to try."""
PAPER_BUDGET = 2.0
"""The paper's agent gets this many times the frontier explorer's steps to 95% coverage: the issue's goal."""
SHARES = (0.5, 0.9, 0.95)
TARGET_SHARE = 0.95


BUDGETS: dict[str, dict[str, Any]] = {
    "full": {"maps": MAPS, "seeds": 3, "scenarios": 100, "maps_episodes": MapsConfig().episodes, "variants": True},
    "quick": {"maps": ("room-64-64-8", "den312d"), "seeds": 1, "scenarios": 20, "maps_episodes": 700, "variants": True},
}
"""How much (`budget_of`): which maps, seeds per map, held-out scenarios per set, the `train maps` run's maps, and
whether to steer the paper's agent and its sub-goal network on `VARIANT_MAP` (when it is among the maps)."""


def start_of(labels: np.ndarray, region: int, seed: int) -> Pos:
    """Seed 0: the first cell (row by row) of ``region``; another seed: a cell of it drawn from the seed."""
    ys, xs = np.nonzero(labels == region)
    i = 0 if seed == 0 else int(np.random.default_rng(derive_seed(seed, "places-start")).integers(len(xs)))
    return int(xs[i]), int(ys[i])


def place_task(grid_map: GridMap, start: Pos) -> Any:
    """The training task of a place: ``grid_map``'s walls, ``start``, no target (no move is rewarded)."""
    return grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, None), 30.0)


def explore_with_memory(grid_map: GridMap, start: Pos, seed: int) -> tuple[Any, Belief, float]:
    """Ours: `train grid` exploring with memory from ``start``; its result, the belief its memory wrote
    (`Belief.of_transitions`), and the training seconds."""
    began = time.perf_counter()
    result = train(TrainConfig(**MEMORY, seed=seed), place_task(grid_map, start))
    seconds = time.perf_counter() - began
    assert result.transitions is not None
    return result, Belief.of_transitions(grid_map.width, grid_map.height, result.transitions, start), seconds


def coverage_curve(metrics: Sequence[dict[str, float]]) -> dict[str, list[float]]:
    """A run's coverage (``charts/coverage``: of its finished episodes) against its env steps, from its metrics."""
    return {
        "steps": [int(row["global_step"]) for row in metrics],
        "coverage": [float(row["charts/coverage"]) for row in metrics],
    }


def first_visit_curve(first_visit: np.ndarray, reachable: int, points: int = 200) -> dict[str, list[float]]:
    """Coverage against steps from each cell's first-visit step (-1 never), at ``points`` steps up to the last
    first visit."""
    steps = np.unique(np.linspace(0, int(first_visit.max()), points).astype(np.int64))
    return {"steps": steps.tolist(), "coverage": coverage_of(first_visit, steps, reachable).tolist()}


def steps_to(curve: dict[str, list[float]], share: float) -> int | None:
    """The first logged env step at which ``curve`` had ``share`` coverage (None: never)."""
    for steps, coverage in zip(curve["steps"], curve["coverage"], strict=True):
        if coverage >= share:
            return int(steps)
    return None


def steps_to_shares(first_visit: np.ndarray, reachable: int) -> dict[str, int | None]:
    """The steps until each share of `SHARES` of ``reachable`` cells was first visited (None: never)."""
    times = np.sort(first_visit[first_visit >= 0])
    needed = {share: math.ceil(share * reachable) for share in SHARES}
    return {str(share): int(times[n - 1]) if n <= len(times) else None for share, n in needed.items()}


def scenarios_in(
    grid_map: GridMap, region_map: GridMap, count: int, seed: int, keep: Callable[[Pos], bool]
) -> ScenarioSet:
    """``count`` random scenarios drawn on ``region_map`` (of four times as many) whose every cell ``keep``
    accepts, steered on ``grid_map`` (the true walls)."""
    drawn = random_scenarios(region_map, count=4 * count, seed=seed)
    chosen = [s for s in drawn.scenarios if all(keep(c) for c in (s.start, *s.subgoals, s.target))][:count]
    return ScenarioSet(tuple(chosen), grid_map, drawn.order, map_budget(grid_map), source=f"seed {seed}")


def steer_summary(controller: Any, scenario_set: ScenarioSet, *, paths: int = 0) -> dict[str, Any]:
    """Success, sub-goals reached and mean steps over the optimum (bumps counted) of ``controller`` on
    ``scenario_set``, with the first ``paths`` steered paths."""
    rows = evaluate(controller, scenario_set).scenarios
    ratios = [r.optimal_ratio for r in rows if r.success and r.optimal_ratio is not None]
    return {
        "scenarios": len(rows),
        "success": sum(r.success for r in rows) / max(1, len(rows)),
        "mean_steps_over_optimal": float(np.mean(ratios)) if ratios else None,
        "subgoals_reached": sum(r.subgoals_reached for r in rows) / max(1, sum(r.subgoals_total for r in rows)),
        "paths": [[list(p) for p in r.path] for r in rows[:paths]],
    }


def known_route_summary(run: Any, belief: Belief, scenario_set: ScenarioSet) -> dict[str, Any]:
    """The known-map route: ``run``'s planner over ``belief``'s explored part alone. A scenario with a cell the
    walk never stood on has no such route and counts as a failure, not steered."""
    visited = belief.visited
    seen = [s for s in scenario_set.scenarios if all(visited[c[1], c[0]] for c in (s.start, *s.subgoals, s.target))]
    known = steer_summary(
        MapController(run.move_table, belief.explored_map()), replace(scenario_set, scenarios=tuple(seen))
    )
    known["success"] *= len(seen) / max(1, len(scenario_set))
    known["scenarios"] = len(scenario_set)
    return known


def model_equals_belief(run: Any, belief: Belief) -> bool:
    """Whether ``run``'s move model, over ``belief``'s map, says exactly the moves the belief's walls do."""
    believed = belief.grid_map().wall_mask
    return bool(np.array_equal(run.move_table.believed(believed), MoveTable.rule(run.config.moves).believed(believed)))


def paper_agent(grid_map: GridMap, start: Pos, config: TrainConfig, env_steps: int) -> Any:
    """`train grid` with ``config`` (the paper's agent) from ``start``, stopped after ``env_steps`` env steps
    (its episodes end off the map or after 200 steps, so a budget in episodes would not say how many steps),
    its coverage logged at every update."""
    config = config.replace(episodes=10**9, log_every=1)
    return train(config, place_task(grid_map, start), callback=lambda steps, nets: steps >= env_steps, callback_every=1)


def measure_place(grid_map: GridMap, name: str, seed: int, run: Any, budget: Budget, log: Log) -> dict[str, Any]:
    """One map and seed: coverage of the three walkers, and steering on the beliefs (the module's doc)."""
    labels, sizes = regions(grid_map)
    region = int(np.argmax(sizes))
    reachable = int(sizes[region])
    in_region = labels == region
    start = start_of(labels, region, seed)
    entry: dict[str, Any] = {
        "map": name,
        "seed": seed,
        "size": [grid_map.width, grid_map.height],
        "reachable": reachable,
        "start": list(start),
    }
    found = frontier_explore(grid_map, start, record=True)
    entry["frontier"] = {
        **first_visit_curve(found.first_visit[in_region], reachable),
        "total_steps": found.steps,
        "steps_to": steps_to_shares(found.first_visit, reachable),
    }
    result, belief, seconds = explore_with_memory(grid_map, start, seed)
    first_visit = result.first_visit.reshape(grid_map.height, grid_map.width)
    curve = first_visit_curve(first_visit[in_region], reachable)
    entry["ours"] = {
        **curve,
        "env_steps": int(result.metrics[-1]["global_step"]),
        "steps_to": steps_to_shares(first_visit[in_region], reachable),
        "train_seconds": seconds,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "visited": float(belief.visited[in_region].mean()),
        "walls_sensed": int(belief.sensed_walls.sum()),
        "model_equals_belief": model_equals_belief(run, belief),
    }
    log(
        f"{name} seed {seed}: ours {entry['ours']['visited']:.1%} of {reachable:,} cells in {curve['steps'][-1]:,} "
        f"steps ({seconds:.0f} s), the frontier explorer's 95% at {entry['frontier']['steps_to']['0.95']:,}"
    )
    paper_steps = int(PAPER_BUDGET * entry["frontier"]["steps_to"][str(TARGET_SHARE)])
    began = time.perf_counter()
    paper = paper_agent(grid_map, start, TrainConfig(seed=seed, editing="none"), paper_steps)
    paper_curve = coverage_curve(paper.metrics)
    entry["paper"] = {
        **paper_curve,
        "budget_steps": paper_steps,
        "steps_to": {str(share): steps_to(paper_curve, share) for share in SHARES},
        "train_seconds": time.perf_counter() - began,
    }
    log(f"{name} seed {seed}: the paper's ASIL + RND {paper_curve['coverage'][-1]:.1%} in {paper_curve['steps'][-1]:,}")
    explored = scenarios_in(
        grid_map, belief.explored_map(), budget.scenarios, 1000 + seed, lambda c: bool(belief.visited[c[1], c[0]])
    )
    anywhere = scenarios_in(grid_map, grid_map, budget.scenarios, 2000 + seed, lambda c: bool(in_region[c[1], c[0]]))
    shown = 3 if name in FIGURE_MAPS and seed == 0 else 0
    believed = belief.grid_map()
    entry["steering"] = {
        "explored": steer_summary(MapController(run.move_table, believed), explored),
        "anywhere": steer_summary(MapController(run.move_table, believed), anywhere, paths=shown),
    }
    half = frontier_explore(grid_map, start, max_steps=entry["frontier"]["steps_to"]["0.5"] + 1, record=True)
    assert half.path is not None and half.actions is not None
    half_belief = Belief.of_walk(grid_map.width, grid_map.height, half.path, half.actions)
    entry["half_walk"] = {
        "steps": half.steps,
        "visited": float(half_belief.visited[in_region].mean()),
        "belief": steer_summary(MapController(run.move_table, half_belief.grid_map()), anywhere),
        "known_map_route": known_route_summary(run, half_belief, anywhere),
    }
    s, h = entry["steering"], entry["half_walk"]
    log(
        f"{name} seed {seed}: steered on ours' belief {s['explored']['success']:.0%} explored / "
        f"{s['anywhere']['success']:.0%} anywhere; on half the frontier's walk {h['belief']['success']:.0%}, its "
        f"known-map route {h['known_map_route']['success']:.0%}"
    )
    if budget.variants and name == VARIANT_MAP and seed == 0:
        entry["variants"] = paper_variants(grid_map, start, in_region, seed, paper_steps, anywhere, log)
    return entry


def paper_variants(
    grid_map: GridMap,
    start: Pos,
    in_region: np.ndarray,
    seed: int,
    paper_steps: int,
    scenario_set: ScenarioSet,
    log: Log,
) -> dict[str, Any]:
    """The paper's sub-goal network (SIL on bidirectionally edited walks) steered on ``scenario_set``: learned
    from the paper's own agent (ASIL + RND, ``paper_steps`` env steps) and from our memory's walks; visited
    shares are of the start's region ``in_region``."""
    configs = {
        "paper: ASIL + RND, SIL sub-goal network": TrainConfig(seed=seed, subgoal_objective="sil"),
        "ours' walks, SIL sub-goal network": TrainConfig(
            **{**MEMORY, "editing": "bidirectional"}, seed=seed, subgoal_objective="sil"
        ),
    }
    out = {}
    for label, config in configs.items():
        began = time.perf_counter()
        if config.explore_memory:
            result = train(config, place_task(grid_map, start))
        else:
            result = paper_agent(grid_map, start, config, paper_steps)
        row = steer_summary(SubgoalController(result.nets.subgoal, grid_map), scenario_set)
        visited = result.visits_all > 0 if result.first_visit is None else result.first_visit >= 0
        row["visited"] = float(visited.reshape(grid_map.height, grid_map.width)[in_region].mean())
        row["env_steps"] = int(result.metrics[-1]["global_step"])
        row["train_seconds"] = time.perf_counter() - began
        out[label] = row
        log(f"{label}: {row['success']:.0%} of {row['scenarios']} scenarios anywhere ({row['train_seconds']:.0f} s)")
    return out


def check_maps(maps_dir: Path, budget: Budget) -> None:
    """`InputError` naming the first map of ``budget`` that ``maps_dir`` lacks."""
    missing = [name for name in budget.maps if not (maps_dir / f"{name}.map").is_file()]
    if missing:
        raise InputError(f"{maps_dir}: no {missing[0]}.map (the places reproduction steers {', '.join(budget.maps)})")


def place_job(payload: dict[str, Any]) -> dict[str, Any]:
    """One map and seed in a worker process of its own (so its peak memory is its own): `measure_place` with
    the seed's `train maps` run, read from ``payload["run"]``; its log lines go to stderr."""
    grid_map = GridMap.from_file(payload["map_path"])
    budget = Budget(payload["budget"])
    run = load_run(payload["run"])
    return measure_place(
        grid_map, payload["name"], payload["seed"], run, budget, lambda line: print(line, file=sys.stderr, flush=True)
    )


def reproduce_places(
    maps_dir: str | Path,
    *,
    budget: Budget,
    runner: Runner | None = None,
    runs: Mapping[int, str | Path] | None = None,
    log: Log = lambda line: None,
) -> dict[str, Any]:
    """Every map of ``budget`` over its seeds (the module's doc), each map and seed a job on ``runner`` (default:
    two local worker processes); returns the ``results.json`` data. ``runs``: the `train maps` run (4 moves)
    that steers each seed, where one is given; the others are trained here."""
    maps_dir = Path(maps_dir)
    check_maps(maps_dir, budget)
    started = time.perf_counter()
    summaries: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="steerable-places-") as scratch:
        paths = {seed: str(path) for seed, path in (runs or {}).items()}
        for seed in range(budget.seeds):
            if seed in paths:
                continue
            trained = train_maps(MapsConfig(episodes=budget.maps_episodes, seed=seed))
            paths[seed] = str(save_run(MapsRun.of_result(trained), Path(scratch) / f"maps-{seed}"))
            summaries[str(seed)] = trained.summary
            log(f"trained the map-conditioned run, seed {seed}: {budget.maps_episodes} maps")
        jobs = [
            {
                "map_path": str(maps_dir / f"{name}.map"),
                "name": name,
                "seed": seed,
                "run": paths[seed],
                "budget": budget,
            }
            for name, seed in itertools.product(budget.maps, range(budget.seeds))
        ]
        landed = []

        def done(entry: dict[str, Any]) -> None:
            landed.append(entry)
            log(f"done: {entry['map']} seed {entry['seed']} ({len(landed)} of {len(jobs)})")

        places = run_all(place_job, jobs, log=done, runner=runner, fresh_processes=True)
    return results_of(
        "places",
        started,
        budget={
            "maps": list(budget.maps),
            **{key: budget[key] for key in ("seeds", "scenarios", "maps_episodes")},
            "memory": MEMORY,
            "paper_budget": PAPER_BUDGET,
        },
        places=places,
        train=summaries,
    )
