"""The training loop, as the paper's Algorithm 1: simulate a batched rollout; store each finished episode in D
(SIL), as real moves for the inverse module and as walks behind D_s; edit them into D_s; learn: A2C with RND,
the inverse module, SIL on D and the sub-goal network (during training, or after it from the walks kept).

Each step is a call into the piece that owns its state (`steerable.agent`, `steerable.subgoals`,
`steerable.methods.paper.rollout`, ``.memory``, ``.log``, ``.checkpoint``). `train` returns data (`TrainResult`);
writing a run directory is `steerable.methods.paper.run`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from steerable.agent.networks import Networks, build_networks
from steerable.config import TrainConfig
from steerable.envs.vector import Task, as_task
from steerable.errors import InputError
from steerable.maps.grid_map import GridMap
from steerable.methods.log import ProgressFn
from steerable.methods.paper.checkpoint import Checkpointing, load_checkpoint, save_checkpoint
from steerable.methods.paper.pieces import Pieces, build_pieces, edits_during
from steerable.methods.paper.rollout import greedy_task_rollout, split_stages
from steerable.seeding import seed_everything
from steerable.subgoals.learn import SubgoalLearning, learn_subgoals
from steerable.subgoals.learner import stage_visits
from steerable.subgoals.walks import Trajectory


@dataclass
class TrainResult:
    """What a training run produced: the networks, its metrics rows and a summary."""

    config: TrainConfig
    task: Task
    nets: Networks
    metrics: list[dict[str, float]]
    summary: dict[str, Any]
    visits_all: np.ndarray
    """(H, W) visit counts of every training episode; (stages, H, W) on a task of several stages."""
    visits_subgoal: np.ndarray
    """Visit counts of the trajectories behind D_s, shaped as ``visits_all``."""
    trajectories: list[Trajectory]
    """The trajectories behind D_s, one per stage an episode played (for learning other sub-goal variants
    from the same policy run)."""
    last_trajectories: list[Trajectory] = field(default_factory=list)
    """With ``train(keep_last=N)``: the walks of the last N episodes."""
    subgoal_pairs: np.ndarray | None = None
    """The (cell, goal) pairs D_s held (`SubgoalLearner.pair_coverage`); None without D_s."""
    transitions: np.ndarray | None = None
    """With `TrainConfig.explore_memory`: the memory's table (cells, 4) of where each move led
    (`steerable.agent.belief`), which writes a belief (`Belief.of_transitions`)."""
    first_visit: np.ndarray | None = None
    """(states,) the env steps (all copies') before each state was first stood on, -1 never: the exploration's
    coverage, step by step (on the grid a state is a cell)."""

    @property
    def grid_map(self) -> GridMap:
        return self.task.grid_map


def train(
    config: TrainConfig,
    task: Task | GridMap,
    *,
    progress: ProgressFn | None = None,
    nets: Networks | None = None,
    callback: Callable[[int, Networks], bool] | None = None,
    callback_every: int = 100,
    keep_last: int = 0,
    checkpoint: Checkpointing | None = None,
) -> TrainResult:
    """Train the policy network for ``config.episodes`` episodes and the sub-goal network from D_s.

    ``progress`` is called after every update with episodes done, success rate and steps/s. ``callback`` is
    called every ``callback_every`` updates with the env steps so far and the networks; returning True stops
    training there (benchmarks use it to stop at a success threshold). ``keep_last`` keeps the walks of the
    last N episodes apart from D_s's (`TrainResult.last_trajectories`), for experiments that compare both.
    ``checkpoint`` saves the training state every so many episodes and resumes from it (`Checkpointing`).
    """
    task = as_task(task)
    refuse_paths_on_large_maps(config, task)
    if checkpoint is not None and edits_during(config):
        raise ValueError("checkpoints need the 'after' sub-goal schedule")
    rng = seed_everything(config.seed, torch_threads=config.torch_threads)
    nets = nets or build_networks(config, task)
    pieces = build_pieces(config, task, nets, rng, keep_last=keep_last)
    rollout, a2c, intrinsic, optimizer, shared_steps, sil, inverse, learner, memory, log, state = pieces
    if checkpoint is not None and checkpoint.path.exists():
        load_checkpoint(checkpoint.path, config, state)
    next_checkpoint = checkpoint.next_after(log.num_episodes) if checkpoint is not None else 0

    stopped = False
    while not log.done and not stopped:
        # --- simulate; store each episode as it ends: in D, as real moves for the inverse module, as walks
        for episode in rollout.collect(rng, budget=config.episodes - log.num_episodes):
            sil.store(episode.states, episode.actions, episode.rewards)
            walks = split_stages(task, episode)  # one walk per stage it played
            for walk in walks:
                inverse.store(walk.positions, walk.actions, rng)
                if learner is not None and memory.behind_subgoals(log.num_episodes):
                    learner.add_walks([walk])  # --- edit into D_s now, with the 'during' schedule
            memory.store(log.num_episodes, walks, novel=episode.novel)
            log.episode(success=episode.success, length=len(episode.actions), stage=walks[-1].stage)
        log.global_step += rollout.steps_per_rollout
        logs = log.logs_now() or (config.stop_when_explored and rollout.explored)  # the last update logs too
        sil.flush()
        inverse.flush()

        # --- learn: A2C with RND and the inverse module in one step, then SIL on D, then the sub-goal network
        step = a2c.gradients(rollout.batch, logs=logs)
        inverse_grads, inverse_loss = inverse.gradients(rng, logs=logs)
        optimizer.step_a2c(step.policy_grads, step.rnd_grads, inverse_grads)
        if intrinsic is not None:
            intrinsic.update_normaliser(rollout.batch.next_states)
        sil_value = sil.update(optimizer, rng, logs=logs)
        if learner is not None and config.shared and len(learner) >= config.sil_batch:
            sil.imitate_subgoals(learner.sample, shared_steps)
        if learner is not None and not config.shared and len(learner) >= config.subgoal_batch:
            for _ in range(config.subgoal_updates_during):
                learner.update()

        log.update += 1
        if logs:
            losses = {"losses/inverse": inverse_loss, "losses/sil_value": sil_value}
            coverage = memory.coverage()  # of the cells the start joins: exploration, as the frontier yardstick's
            log.record({**step.metrics, **losses, "inverse/accuracy": inverse.accuracy(), "charts/coverage": coverage})
        if checkpoint is not None and next_checkpoint <= log.num_episodes < config.episodes:
            save_checkpoint(checkpoint.path, config, state)
            next_checkpoint = checkpoint.next_after(log.num_episodes)
        if callback is not None and log.update % callback_every == 0:
            stopped = bool(callback(log.global_step, nets))
        if config.stop_when_explored and rollout.explored:
            stopped = True
        if progress is not None:
            progress(log.progress())
    return _finish(config, task, nets, pieces, policy_seconds=log.elapsed())


def refuse_paths_on_large_maps(config: TrainConfig, task: Task) -> None:
    """`InputError` before training where the ``paths`` objective's cells x cells tables would not fit."""
    from steerable.subgoals.paths import PATHS_MEMORY_LIMIT, paths_memory

    if config.editing == "none" or config.subgoal_objective != "paths":
        return
    grid_map = task.grid_map
    needed = paths_memory(grid_map.width * grid_map.height, task.num_stages)
    if needed > PATHS_MEMORY_LIMIT:
        raise InputError(
            f"the paths sub-goal objective holds cells x cells tables, {needed / 1024**3:.1f} GB on this "
            f"{grid_map.width} x {grid_map.height} map (limit {PATHS_MEMORY_LIMIT / 1024**3:.0f} GB): on a map this "
            "large explore with memory and steer on the belief (--config places), or set "
            "subgoal_objective 'sil' or editing 'none'"
        )


def _finish(config: TrainConfig, task: Task, nets: Networks, pieces: Pieces, *, policy_seconds: float) -> TrainResult:
    """The sub-goal network after policy training, from the walks kept for D_s (or finishing 'during'); the
    run's summary and result."""
    subgoal_started = time.perf_counter()
    learner: SubgoalLearning | None = pieces.learner
    memory = pieces.memory
    if config.editing != "none":
        if learner is None:
            learner = learn_subgoals(memory.subgoal_walks, inverse=nets.inverse, config=config, task=task)
            nets.subgoal = learner.net
        elif len(learner) and not config.shared:
            for _ in range(config.subgoal_updates_after):
                learner.update()
    summary = _summary(config, task, nets, pieces, learner, policy_seconds, subgoal_started)
    visits = memory.visits.reshape(task.num_stages, task.grid_map.height, task.grid_map.width)
    return TrainResult(
        config,
        task,
        nets,
        pieces.log.metrics,
        summary,
        stage_visits(task, visits),
        learner.visits if learner is not None else stage_visits(task, np.zeros_like(visits)),
        memory.subgoal_walks,
        memory.last_walks,
        learner.pair_coverage() if learner is not None else None,
        pieces.rollout.known,
        pieces.rollout.first_visit,
    )


def _summary(
    config: TrainConfig,
    task: Task,
    nets: Networks,
    pieces: Pieces,
    learner: SubgoalLearning | None,
    policy_seconds: float,
    subgoal_started: float,
) -> dict[str, Any]:
    """A run's summary: the greedy policy on the training task, counts and timings, the inverse module, D_s and
    editing."""
    log, inverse = pieces.log, pieces.inverse
    greedy = greedy_task_rollout(nets.policy, pieces.rollout.policy_in, task, max_steps=config.max_steps)
    summary: dict[str, Any] = {
        "policy_reaches_target": greedy.success,
        "policy_greedy_steps": greedy.steps,
        "episodes": log.num_episodes,
        "env_steps": log.global_step,
        "updates": log.update,
        "policy_seconds": policy_seconds,
        "subgoal_seconds": time.perf_counter() - subgoal_started,
        "edit_seconds": learner.edit_seconds if learner is not None else 0.0,
        "train_seconds": log.elapsed(),
        "env_steps_per_second": log.global_step / max(policy_seconds, 1e-9),
        "final_success_rate": log.mean("success"),
        "inverse_accuracy": inverse.accuracy(),
        "inverse_holdout_size": inverse.holdout.size,
        "subgoal_samples": len(learner) if learner is not None else 0,
        **(learner.stats if learner is not None else {}),
    }
    if task.num_stages > 1:
        summary.update(
            {
                "policy_greedy_stages_cleared": greedy.stages_cleared,
                "max_stage_reached": log.max_stage,
                "episodes_cleared": log.cleared_episodes,
                "first_cleared_episode": log.first_cleared,
                "stage_first_steps": stage_first_steps(task, pieces.rollout.first_visit),
            }
        )
    return summary


def stage_first_steps(task: Task, first_visit: np.ndarray) -> list[int | None]:
    """Per stage, the env steps (all copies') before a walk first stood in it; None for a stage never reached."""
    stage = task.stage_of(np.arange(task.num_states))
    out: list[int | None] = []
    for k in range(task.num_stages):
        times = first_visit[(stage == k) & (first_visit >= 0)]
        out.append(int(times.min()) if times.size else None)
    return out
