"""The key-door experiment as library functions: trials of ours and of ASIL + RND, sub-goal networks, steering.

Each trial runs ours (`steerable train keydoor`: exploring with memory over cell, stage and key, ended when no
move is left to try, the ``paths`` sub-goal network from every walk that taught the memory something) and the
paper's agent (the preset ``keydoor-paper``: the policy network, A2C + SIL + RND, on the four stages for the
paper's budget), learns the paper's sub-goal networks from the latter's last 300 episodes (the paper's setting)
and every 10th, and steers each through the shipped scenarios (per stage user sub-goals, the key, the door, in
that order) and held-out ones. Trials run in worker processes; each writes its folder
``trials/trial-K/`` as it goes (a checkpoint of its training every tenth of the episodes, then the policy run
and the trajectories behind D_s, then ``result.json``), so a killed reproduction resumes from what is on disk
with the numbers an uninterrupted run gives. Everything returned is plain data.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from steerable.agent.networks import InverseModule, Networks
from steerable.config import TrainConfig, default_config, read_settings_file
from steerable.envs.vector import Task, keydoor_task
from steerable.evaluation.diagnostics import diagnose
from steerable.evaluation.protocol import evaluate_keydoor
from steerable.evaluation.random_scenarios import random_keydoor_scenarios
from steerable.evaluation.scenarios import load_keydoor_scenarios
from steerable.experiments.grid import evaluate_sets
from steerable.experiments.parallel import Budget, Runner, over_runs, results_of, run_jobs
from steerable.files import write_json_atomic
from steerable.maps.stages import Stage, default_stages
from steerable.methods.paper.checkpoint import Checkpointing
from steerable.methods.paper.controllers import subgoal_stages
from steerable.methods.paper.rollout import greedy_task_rollout
from steerable.methods.paper.train import train
from steerable.subgoals.learn import SubgoalLearning, learn_subgoals
from steerable.subgoals.walks import Trajectory, read_walks, write_walks
from steerable.words import labels

SCENARIOS = "keydoor"
"""The shipped scenario set (`steerable/data/scenarios/keydoor.json`)."""
LATE_EPISODES = 300
HELD_OUT = {"count": 40, "seed": 1000}
"""The held-out key-door scenarios (`random_keydoor_scenarios`): seed 1000 was drawn once and tuned on by
nobody (the development set was seed 7)."""
CHECKPOINT = "checkpoint.safetensors"
"""A trial's training state, saved every tenth of its episodes while it trains (removed when it is done)."""
POLICY_RUN, RESULT = "policy", "result.json"
WALK_FILES = {"late": "trajectories-late.safetensors", "sampled": "trajectories-sampled.safetensors"}
"""The walks behind each D_s of a trial, by which episodes they come from."""
SAMPLE_STRIDE = 10
"""Our variant's D_s: every 10th episode of the whole run (exploration included), 5,000 of 50,000."""
PAPER_AGENT = read_settings_file("keydoor-paper")
"""What the paper's agent changes in `train keydoor`'s defaults: no memory (ASIL + RND with the count bonus)."""
VARIANTS = {
    # name -> (objective, shaping, trajectories, wall mask at test time)
    "memory": ("paths", False, "memory", False),
    "last300": ("sil", True, "late", False),
    "last300_masked": ("sil", True, "late", True),
    "last300_unshaped": ("sil", False, "late", False),
    "sampled_masked": ("sil", True, "sampled", True),
    "paths_last300": ("paths", False, "late", False),
    "paths": ("paths", False, "sampled", False),
}
VARIANT_LABELS = labels("keydoor")["labels"]
"""What each sub-goal variant is, in the reports' words."""
PAPER_KEYDOOR = labels("keydoor")["paper"]
"""The paper's key-door claims, printed beside ours."""


BUDGETS = {
    "full": {"trials": 10, "episodes": 50_000, "subgoal_updates": 3000, "held_out": HELD_OUT["count"]},
    "quick": {"trials": 2, "episodes": 3000, "subgoal_updates": 1500, "held_out": HELD_OUT["count"]},
}
"""How big a reproduction is (`budget_of`): the paper's (10 trials x 50,000 episodes) or a quick run of the same
shape; ``held_out``: the held-out scenarios (`HELD_OUT`'s seed) each trial is steered through."""


def trial_training(config: TrainConfig, folder: Path) -> tuple[TrainConfig, Checkpointing]:
    """How a trial trains the paper's agent (`PAPER_AGENT`): D_s's walks from every 10th episode kept,
    checkpoints in ``folder`` every tenth of the episodes."""
    policy_config = config.replace(
        **PAPER_AGENT, editing="none", subgoal_last_episodes=0, subgoal_episode_stride=SAMPLE_STRIDE
    )
    return policy_config, Checkpointing(folder / CHECKPOINT, every=max(config.episodes // 10, 1))


def keydoor_trial(
    config: TrainConfig,
    folder: Path,
    *,
    stages: Sequence[Stage] | None = None,
    late_episodes: int = LATE_EPISODES,
    held_out: int = HELD_OUT["count"],
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """One trial (``config.seed``): ours (`train keydoor` with ``config``: seconds, run afresh every time), then
    the paper's agent (resuming from a checkpoint in ``folder``, or reusing the policy run already there); then
    sub-goal networks from ours' walks, and from the paper's agent's last ``late_episodes`` episodes and every
    10th episode (`VARIANTS`), steered through the shipped scenarios and ``held_out`` held-out ones."""
    stages = tuple(stages or default_stages())
    task = keydoor_task(stages)
    ours = train(config.replace(editing="none"), task)
    log(
        f"trial {config.seed}: ours explored every stage it can reach in {ours.summary['env_steps']:,} env steps "
        f"({ours.summary['episodes']} episodes, {ours.summary['train_seconds']:.0f} s)"
    )
    nets, summary, walks, reused = _trial_policy(config, folder, task, stages, late_episodes=late_episodes, log=log)
    walks = {**walks, "memory": ours.trajectories}
    inverses = {"memory": ours.nets.inverse, "late": nets.inverse, "sampled": nets.inverse}
    greedy = greedy_task_rollout(nets.policy, np.asarray(task.obs), task, max_steps=config.max_steps)
    states = np.asarray(greedy.states)
    positions = task.grid_map.positions_of(task.cell_of(states))
    out = {
        "trial": config.seed,
        "ours_train": {k: v for k, v in ours.summary.items() if not isinstance(v, dict)},
        "train": summary,
        "cleared_all": bool(summary["policy_reaches_target"]),
        "policy_reused": reused,
        "greedy_policy": {
            "stages_cleared": greedy.stages_cleared,
            "steps": greedy.steps,
            "path": [[int(x), int(y), int(k)] for (x, y), k in zip(positions, task.stage_of(states), strict=True)],
        },
        "variants": _trial_variants(config, task, stages, inverses, walks, held_out=held_out),
    }
    write_json_atomic(folder / RESULT, out)
    return out


def _trial_policy(
    config: TrainConfig,
    folder: Path,
    task: Task,
    stages: tuple[Stage, ...],
    *,
    late_episodes: int,
    log: Callable[[str], None],
) -> tuple[Networks, dict[str, Any], dict[str, list[Trajectory]], bool]:
    """A trial's policy run: its networks, summary and walks (`WALK_FILES`), and whether it was on disk."""
    from steerable.methods.paper.run import paper_run, read_paper_run
    from steerable.methods.registry import save_run
    from steerable.methods.run_files import CONFIG_FILE, read_header

    run_dir = folder / POLICY_RUN
    files = {name: folder / file for name, file in WALK_FILES.items()}
    if (run_dir / CONFIG_FILE).exists() and all(f.exists() for f in files.values()):
        run = read_paper_run(run_dir, read_header(run_dir))  # this trial's own run of the paper's method
        log(f"trial {config.seed}: policy run found on disk, reused")
        return run.nets, run.summary, {name: read_walks(f) for name, f in files.items()}, True
    started = time.perf_counter()
    policy_config, saved = trial_training(config, folder)
    next_mark = [saved.every]

    def progress(info: dict[str, float]) -> None:  # a line every tenth of the episodes
        done = int(info["episodes"])
        if done >= next_mark[0]:
            next_mark[0] = (done // saved.every + 1) * saved.every
            log(
                f"trial {config.seed}: {done:,}/{config.episodes:,} episodes, stage reached "
                f"{info.get('max_stage', 0) + 1:.0f}, {info['sps']:,.0f} steps/s, "
                f"{time.perf_counter() - started:.0f} s"
            )

    if saved.path.exists():
        log(f"trial {config.seed}: resuming its training from {saved.path}")
    result = train(policy_config, task, progress=progress, keep_last=late_episodes, checkpoint=saved)
    if run_dir.exists():  # a run directory left half-written by a killed trial
        shutil.rmtree(run_dir)
    walks = {"late": result.last_trajectories, "sampled": result.trajectories}
    for name, f in files.items():
        write_walks(f, walks[name])
    save_run(paper_run(result, stages), run_dir)  # last: its config.json marks the trial's policy as done
    saved.path.unlink(missing_ok=True)
    return result.nets, result.summary, walks, False


def _trial_variants(
    config: TrainConfig,
    task: Task,
    stages: tuple[Stage, ...],
    inverses: dict[str, InverseModule],
    walks: dict[str, list[Trajectory]],
    *,
    held_out: int,
) -> dict[str, Any]:
    """Each sub-goal variant (`VARIANTS`) learned from its walks (with the inverse module of the run that walked
    them), steered through the shipped scenarios and the held-out ones, and diagnosed over every pair of each
    stage."""
    scenario_sets = {
        "shipped": load_keydoor_scenarios(SCENARIOS, stages=stages),
        "held_out": random_keydoor_scenarios(stages, count=held_out, seed=HELD_OUT["seed"]),
    }
    learners: dict[tuple[str, bool, str], tuple[SubgoalLearning, np.ndarray]] = {}  # with its pair coverage
    variants = {}
    for name, (objective, shaping, data, mask) in VARIANTS.items():
        key = (objective, shaping, data)
        if key not in learners:  # the masked variants steer the same network as their unmasked twin
            variant_config = config.replace(subgoal_objective=objective, shaping=shaping)
            learner = learn_subgoals(walks[data], inverse=inverses[data], config=variant_config, task=task)
            learners[key] = learner, learner.pair_coverage()
        learner, coverage = learners[key]
        controller = subgoal_stages(learner.net, stages, mask_walls=mask)
        reports = evaluate_sets(controller, scenario_sets, visits=learner.visits, name=name, steer=evaluate_keydoor)
        variants[name] = {
            "walks": len(walks[data]),
            "stages_in_data": sorted({w.stage for w in walks[data]}),
            "edit_stats": learner.stats,
            "evaluation": reports.pop("shipped"),
            **reports,
            "diagnosis": [
                d.to_json()
                for d in diagnose(learner.net, [s.grid_map for s in stages], subgoal_pairs=coverage, mask_walls=mask)
            ],
        }
    return variants


def _trial_job(payload: tuple[dict[str, Any], str, int]) -> dict[str, Any]:
    """One trial in a worker process (plain data in and out; progress lines on stderr)."""
    import sys

    from steerable.config import config_from_dict

    config_data, folder, held_out = payload
    return keydoor_trial(
        config_from_dict(config_data),
        Path(folder),
        held_out=held_out,
        log=lambda line: print(line, file=sys.stderr, flush=True),
    )


def reproduce_keydoor(
    out: Path,
    *,
    budget: Budget,
    base: TrainConfig | None = None,
    workers: int = 2,
    runner: Runner | None = None,
    resume: bool = False,
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """The paper's key-door experiment: ``budget.trials`` trials in parallel worker processes.

    Trial folders already finished (``result.json``) are read back with ``resume``; returns the
    ``results.json`` data.
    """
    started = time.perf_counter()
    base = (base or default_config("keydoor")).replace(
        episodes=budget.episodes, subgoal_updates_after=budget.subgoal_updates
    )
    load_keydoor_scenarios(SCENARIOS)  # a broken scenario file fails now, not after hours of training
    trials_dir = out / "trials"
    results: list[dict[str, Any] | None] = [None] * budget.trials
    jobs = []
    for k in range(budget.trials):
        folder = trials_dir / f"trial-{k}"
        done = folder / RESULT
        if resume and done.exists():
            try:
                results[k] = json.loads(done.read_text("utf-8"))
            except json.JSONDecodeError:
                results[k] = None
            else:
                log(f"trial {k}: finished earlier, read from {done}")
                continue
        folder.mkdir(parents=True, exist_ok=True)
        if not resume:
            _clear_trial(folder)
        jobs.append((k, (base.replace(seed=k).to_dict(), str(folder), budget.held_out)))

    def finished(k: int, result: dict[str, Any]) -> None:
        results[k] = result
        cleared = result["greedy_policy"]["stages_cleared"]
        rates = ", ".join(
            f"{n} {v['evaluation']['summary']['success_rate']:.0%}" for n, v in result["variants"].items()
        )
        log(
            f"trial {k}: done, policy cleared {cleared} of 4 stages; sub-goal networks steered {rates} of the scenarios"
        )

    run_jobs(_trial_job, jobs, workers=workers, on_done=finished, runner=runner)
    trials = [r for r in results if r is not None]
    return results_of(
        "keydoor",
        started,
        budget=dict(budget),
        config=base.to_dict(),
        resumed_trials=budget.trials - len(jobs),
        reused_policy_runs=sum(1 for t in trials if t.get("policy_reused")),
        summary=keydoor_summary(trials),
        paper=PAPER_KEYDOOR,
        trials=trials,
    )


def _clear_trial(folder: Path) -> None:
    for name in (POLICY_RUN, *WALK_FILES.values(), CHECKPOINT, RESULT):
        target = folder / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


SHIPPED_METRICS = ("success_rate", "subgoal_hit_rate", "mean_optimal_ratio", "mean_steps")
"""The numbers of the shipped scenarios' summary that `keydoor_summary` keeps per trial."""
DIAGNOSIS_KEYS = ("reached", "coverage", "shortest_coverage", "mean_ratio")
"""The diagnostic's numbers that `keydoor_summary` keeps per stage and trial."""


def keydoor_summary(trials: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The numbers the paper reports, over trials: how many cleared all four stages, and each sub-goal variant
    (the shipped scenarios, the held-out ones where the trials have them, and the diagnostic per stage)."""
    variants: dict[str, Any] = {}
    failed = [t["trial"] for t in trials if t["greedy_policy"]["stages_cleared"] < 4]
    stages = len(default_stages())
    reached = [t["trial"] for t in trials if int(t["train"]["max_stage_reached"]) + 1 == stages]
    for name in VARIANTS:
        if not trials or name not in trials[0]["variants"]:
            continue
        entries = [t["variants"][name] for t in trials]
        evaluations = [e["evaluation"] for e in entries]
        steered = [{s["name"]: s for s in e["scenarios"]} for e in evaluations]  # each trial's, by scenario
        both = {t["trial"]: all(s["success"] for s in e["scenarios"]) for t, e in zip(trials, evaluations, strict=True)}
        entry: dict[str, Any] = {
            **over_runs([e["summary"] for e in evaluations], SHIPPED_METRICS),
            "all_scenarios_trials": sum(both.values()),
            "all_scenarios_in_failed_trials": sum(both[k] for k in failed),
            "all_scenarios_in_reached_trials": sum(both[k] for k in reached),
            "scenarios": {
                n: {
                    "success_trials": sum(trial[n]["success"] for trial in steered),
                    "final_door_trials": sum(trial[n]["stages_cleared"] == 4 for trial in steered),
                    "stages_cleared": [trial[n]["stages_cleared"] for trial in steered],
                }
                for n in steered[0]
            },
        }
        if "held_out" in entries[0]:
            held = over_runs([e["held_out"]["summary"] for e in entries], ("success_rate", "subgoal_hit_rate"))
            entry |= {f"held_out_{key}": values for key, values in held.items()}
        if "diagnosis" in entries[0]:  # per stage
            per_stage = zip(*(e["diagnosis"] for e in entries), strict=True)
            entry["diagnosis"] = [over_runs(stage, DIAGNOSIS_KEYS) for stage in per_stage]
        variants[name] = entry
    ours = [t.get("ours_train", {}) for t in trials]
    return {
        "trials": len(trials),
        "policy_cleared_all": sum(1 for t in trials if t["cleared_all"]),
        "policy_failed_trials": failed,
        "reached_all_stages_trials": reached,
        "policy_stages_cleared": [t["greedy_policy"]["stages_cleared"] for t in trials],
        "max_stage_reached": [int(t["train"]["max_stage_reached"]) + 1 for t in trials],
        "episodes_cleared": [int(t["train"]["episodes_cleared"]) for t in trials],
        "stage_first_steps": [t["train"].get("stage_first_steps") for t in trials],
        **{f"ours_{key}": [o.get(key) for o in ours] for key in ("stage_first_steps", "env_steps", "train_seconds")},
        "variants": variants,
    }
