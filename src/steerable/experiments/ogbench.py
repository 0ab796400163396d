"""`steerable reproduce ogbench`: OGBench's eight point-maze datasets, each made here by OGBench's own rule
(`steerable.envs.pointmaze.dataset`) with seeds of our own, learned offline by the point-maze method
(`steerable train ogbench`), and steered by OGBench's protocol (its five tasks, 50 episodes each), random start
and goal pairs and 4-goal tours, each episode beside the fair oracle's; giant-stitch also from a tenth of its
data. Every (dataset, seed) is one job on the runner (`run_all`): made, trained and measured in a process of
its own, so its peak memory is its own."""

from __future__ import annotations

import resource
import time
from typing import Any

import numpy as np

from steerable.envs.pointmaze.dataset import episode_plan, make_dataset
from steerable.envs.pointmaze.env import DATASETS, make_env, require_ogbench
from steerable.envs.pointmaze.protocol import pooled_ratio
from steerable.envs.pointmaze.published import published, published_row
from steerable.evaluation.points import evaluate_points, steer_points
from steerable.experiments.parallel import Budget, Log, Runner, results_of, run_all
from steerable.methods.ogbench.config import PointConfig
from steerable.methods.ogbench.train import train_points
from steerable.seeding import derive_seed

PAPER_DATASETS = (
    "pointmaze-medium-stitch-v0",
    "pointmaze-large-stitch-v0",
    "pointmaze-giant-stitch-v0",
    "pointmaze-teleport-navigate-v0",
)
"""Where the paper's sub-goal network is trained beside ours (on the first seed's data)."""

BUDGETS: dict[str, dict[str, Any]] = {
    "full": {
        "datasets": DATASETS,
        "seeds": 3,
        "data_share": 1.0,
        "episodes": 50,
        "pairs": 20,
        "tours": 5,
        "tour_goals": 4,
        "tenth": ("pointmaze-giant-stitch-v0",),
        "paper": PAPER_DATASETS,
        "paper_epochs": 15,
        "paper_episodes": 10,
    },
    "quick": {
        "datasets": DATASETS,
        "seeds": 1,
        "data_share": 0.1,
        "episodes": 4,
        "pairs": 6,
        "tours": 2,
        "tour_goals": 4,
        "tenth": (),
        "paper": ("pointmaze-medium-stitch-v0",),
        "paper_epochs": 3,
        "paper_episodes": 2,
    },
}
"""How much (`budget_of`): the datasets, seeds (each makes its own data), the share of each dataset's episodes
made, episodes a task, random pairs, tours of ``tour_goals`` goals, the datasets also learned from a tenth of
their episodes, and the paper's sub-goal network with its inverse module: the datasets it is trained on (on the
first seed's data, beside ours), its epochs and its episodes a task."""


def trial(job: dict[str, Any]) -> dict[str, Any]:
    """One job: make ``job["dataset"]``'s data with seed ``job["seed"]``, learn from ``job["fraction"]`` of
    it, and measure; plain data back."""
    name, seed, budget = job["dataset"], job["seed"], Budget(job["budget"])
    started = time.perf_counter()
    episodes = None if budget.data_share >= 1 else max(20, round(episode_plan(name)[0] * budget.data_share))
    data, _ = make_dataset(name, derive_seed(seed, f"data/{name}"), episodes=episodes)
    made = time.perf_counter() - started
    paper = job["fraction"] == 1 and seed == 0 and name in budget.paper
    config = PointConfig(seed=seed, fraction=job["fraction"], paper_epochs=budget.paper_epochs if paper else 0)
    run = train_points(config, data, name)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    evaluate_seed = derive_seed(seed, "evaluate")
    sizes = {key: budget[key] for key in ("episodes", "pairs", "tours", "tour_goals")}
    measured = evaluate_points(run.agent(), name, **sizes, seed=evaluate_seed)
    measured.pop("published")
    result = {
        "dataset": name,
        "seed": seed,
        "fraction": job["fraction"],
        "steps": len(data["terminals"]),
        "summary": run.summary,
        "data_seconds": round(made, 2),
        "train_seconds": run.summary["graph_seconds"],
        "peak_mb": round(peak, 1),
        **measured,
    }
    if paper:
        measured_paper = evaluate_points(run.agent("subgoal"), name, episodes=budget.paper_episodes, seed=evaluate_seed)
        result["paper"] = {**measured_paper["official"], "train_seconds": run.summary["train_seconds"]}
    if seed == 0 and job["fraction"] == 1.0:
        result["drawn"] = drawn(run, name, measured)
    return result


def drawn(run: Any, name: str, measured: dict[str, Any]) -> dict[str, Any]:
    """What the report draws of one run: its coverage, where it saw jumps, and its paths through the env's
    first task and through the first tour's goals (their cells' centres)."""
    env = make_env(name)
    maze = env.unwrapped
    env.close()
    task = maze.task_infos[0]
    paths = {"task": steer_points(run.agent(), name, [task["init_xy"], task["goal_xy"]])}
    if "tours" in measured:
        cells = measured["tours"]["tours"][0]
        paths["tour"] = steer_points(run.agent(), name, [maze.ij_to_xy(cell) for cell in cells])
    at, counts = run.coverage()
    chance = run.model.teleport_chance()
    return {
        "coverage": [np.round(at, 3).tolist(), counts.tolist()],
        "jump_sites": np.round(run.model.centres[chance > 0], 3).tolist(),
        **paths,
    }


def jobs_of(budget: Budget) -> list[dict[str, Any]]:
    """Every (dataset, seed) at its whole data, then the ``tenth`` datasets from a tenth of it."""
    fractions = [(name, 1.0) for name in budget.datasets] + [(name, 0.1) for name in budget.tenth]
    return [
        {"dataset": name, "seed": seed, "fraction": fraction, "budget": dict(budget)}
        for name, fraction in fractions
        for seed in range(budget.seeds)
    ]


def reproduce_ogbench(*, budget: Budget, runner: Runner | None = None, log: Log = print) -> dict[str, Any]:
    """Run every job of `jobs_of` and gather them: the results, with the published numbers beside."""
    require_ogbench("reproduce ogbench")
    started = time.perf_counter()
    jobs = jobs_of(budget)

    def landed(result: dict[str, Any]) -> None:
        official = result["official"]
        log(
            f"  {result['dataset']} seed {result['seed']} ({result['fraction']:.0%} of {result['steps']} steps): "
            f"official {official['success']:.0%}, trained in {result['train_seconds']:.1f} s"
        )

    trials = run_all(trial, jobs, runner=runner, log=landed, fresh_processes=True)
    return results_of(
        "ogbench",
        started,
        budget=dict(budget),
        trials=trials,
        rows=rows_of(trials),
        published={name: published_row(name) for name in budget.datasets},
        published_source=published()["source"],
        planners={
            k: {"title": v["title"], "protocol": v["protocol"], "read_from": v["read_from"]}
            for k, v in published()["planners"].items()
        },
    )


def rows_of(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per (dataset, fraction): success over seeds (mean and std of the seeds' rates) on the official
    tasks, pairs and tours, the step ratios, and the worst training time and memory."""
    rows = []
    keys = sorted({(t["dataset"], t["fraction"]) for t in trials}, key=lambda k: (DATASETS.index(k[0]), -k[1]))
    for name, fraction in keys:
        mine = [t for t in trials if t["dataset"] == name and t["fraction"] == fraction]
        official = [100 * t["official"]["success"] for t in mine]
        row: dict[str, Any] = {
            "dataset": name,
            "fraction": fraction,
            "seeds": len(mine),
            "official": [round(float(np.mean(official)), 1), round(float(np.std(official)), 1)],
            "official_ratio": pooled_ratio([s for t in mine for s in t["official"]["tasks"].values()]),
            "train_seconds": max(t["train_seconds"] for t in mine),
            "peak_mb": max(t["peak_mb"] for t in mine),
        }
        for what in ("pairs", "tours"):
            if all(what in t for t in mine):
                row[what] = round(100 * float(np.mean([t[what]["success"] for t in mine])), 1)
                row[f"{what}_ratio"] = pooled_ratio([t[what] for t in mine])
        papers = [t["paper"] for t in mine if "paper" in t]
        if papers:
            row["paper"] = round(100 * float(np.mean([p["success"] for p in papers])), 1)
            row["paper_ratio"] = pooled_ratio([s for p in papers for s in p["tasks"].values()])
        rows.append(row)
    return rows
