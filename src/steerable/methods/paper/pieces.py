"""The training loop's pieces, built for a config: each owns its state, and those that carry state from one
update to the next are named for the checkpoint."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from steerable.agent.a2c import A2C
from steerable.agent.inverse import InverseLearner
from steerable.agent.networks import Networks, SubgoalNet, policy_inputs, rnd_input
from steerable.agent.numpy_nets import NumpyActorCritic
from steerable.agent.optimizer import PolicyOptimizer, SharedSubgoalSteps
from steerable.agent.rnd import IntrinsicReward
from steerable.agent.sil import SelfImitation
from steerable.config import TrainConfig
from steerable.envs.vector import Task
from steerable.methods.log import TrainingLog
from steerable.methods.paper.checkpoint import Modules, RandomStream, Stateful
from steerable.methods.paper.memory import EpisodeMemory
from steerable.methods.paper.rollout import Rollout
from steerable.subgoals.learner import SubgoalLearner


class Pieces(NamedTuple):
    rollout: Rollout
    """Simulation: the batched env, stepped by the policy network."""
    a2c: A2C
    """The policy network's A2C update (with RND's advantage when ``intrinsic`` is on)."""
    intrinsic: IntrinsicReward | None
    """RND's bonus (None with ``use_rnd`` off)."""
    optimizer: PolicyOptimizer
    """The one Adam that A2C, RND's predictor, the inverse module and SIL step."""
    shared_steps: PolicyOptimizer | SharedSubgoalSteps
    """What steps the shared ablation's D_s updates: ``optimizer``, or with ``shared_matched`` an Adam of their
    own at the sub-goal network's settings."""
    sil: SelfImitation
    """D, and SIL's updates on it."""
    inverse: InverseLearner
    """The inverse module's moves and updates."""
    learner: SubgoalLearner | None
    """D_s and the sub-goal network, during training (None: it is learned after, from ``memory``)."""
    memory: EpisodeMemory
    """The walks behind D_s, the last episodes' walks, visit counts."""
    log: TrainingLog
    """Counters, the last 100 episodes, metrics rows."""
    state: dict[str, Stateful]
    """What a checkpoint saves, by name."""


def edits_during(config: TrainConfig) -> bool:
    """Whether D_s is filled and learned from during policy training ('during', and the shared ablation)."""
    return config.editing != "none" and (config.subgoal_schedule == "during" or config.shared)


def build_pieces(
    config: TrainConfig, task: Task, nets: Networks, rng: np.random.Generator, *, keep_last: int
) -> Pieces:
    """The pieces of a run of ``config`` on ``task``, updating ``nets`` and drawing from ``rng``."""
    # The updates run in numpy on views of the modules' tensors (`steerable.agent.numpy_nets`): for networks this
    # small torch's per-operation overhead, not arithmetic, was the cost. The optimizer comes first: it moves
    # the parameters into the flat arrays those views must see.
    optimizer = PolicyOptimizer(
        nets.policy, nets.rnd, nets.inverse, learning_rate=config.learning_rate, max_grad_norm=config.max_grad_norm
    )
    actor = NumpyActorCritic(nets.policy)
    policy_in = policy_inputs(config, task)
    intrinsic = None
    if config.use_rnd:
        intrinsic = IntrinsicReward(
            nets.rnd,
            nets.int_return_rms,
            rnd_input(config, task),
            num_envs=config.num_envs,
            int_gamma=config.int_gamma,
            count_bonus=config.count_bonus,
        )
    sil = SelfImitation(actor, policy_in, config)
    shared_steps: PolicyOptimizer | SharedSubgoalSteps = optimizer
    if config.shared_matched:
        shared_steps = SharedSubgoalSteps(
            optimizer, learning_rate=config.subgoal_learning_rate, max_grad_norm=config.subgoal_max_grad_norm
        )
    inverse = InverseLearner(
        nets.inverse,
        task.cell_xy,
        task.grid_map,
        capacity=config.inverse_capacity,
        holdout_share=config.inverse_holdout,
        batch_size=config.inverse_batch,
    )
    learner = None
    if edits_during(config):
        assert isinstance(nets.subgoal, SubgoalNet), "td and paths learn after policy training"
        learner = SubgoalLearner(nets.subgoal, config, task, nets.inverse, rng)
    memory = EpisodeMemory(
        task,
        stride=config.subgoal_episode_stride,
        keep_episodes=config.subgoal_last_episodes,
        keep_last=keep_last,
        keep_novel=config.subgoal_novel_episodes,
    )
    log = TrainingLog(episodes=config.episodes, log_every=config.log_every)
    if intrinsic is not None:  # RND's observation normaliser starts from random-policy observations
        intrinsic.warm_up(config.obs_norm_warmup * config.num_steps * config.num_envs, rng)
    rollout = Rollout(
        task,
        actor.logits,
        policy_in,
        num_envs=config.num_envs,
        num_steps=config.num_steps,
        max_steps=config.max_steps,
        reward_scale=config.reward_scale,
        memory=config.explore_memory,
    )
    state: dict[str, Stateful] = {
        "net": Modules(nets.modules()),
        "adam": optimizer,
        **({"shared_adam": shared_steps} if shared_steps is not optimizer else {}),
        "log": log,
        "memory": memory,
        "rollout": rollout,
        "sil": sil,
        "inverse": inverse,
        **({"rnd": intrinsic} if intrinsic is not None else {}),
        "rng": RandomStream(rng),
    }
    a2c = A2C(actor, policy_in, config, intrinsic)
    return Pieces(rollout, a2c, intrinsic, optimizer, shared_steps, sil, inverse, learner, memory, log, state)
