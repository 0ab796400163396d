"""The training loop's pieces for a config: which exist (RND, the shared ablation's Adam, D_s during training),
what a checkpoint saves of them, and that the numpy views the updates run on see the optimizer's steps."""

import numpy as np
import pytest
import torch

from steerable.agent.networks import build_networks
from steerable.agent.optimizer import PolicyOptimizer, SharedSubgoalSteps
from steerable.config import TrainConfig
from steerable.envs.vector import grid_task
from steerable.maps.grid_map import GridMap
from steerable.methods.paper.pieces import build_pieces, edits_during
from steerable.subgoals.learner import SubgoalLearner

TASK = grid_task(GridMap.from_rows(["S...", "....", "...G"]), 30.0)
SMALL = TrainConfig(episodes=10, num_envs=2, num_steps=4, max_steps=12, hidden=8, inverse_hidden=8, rnd_hidden=8)
ALWAYS = {"net", "adam", "log", "memory", "rollout", "sil", "inverse", "rng"}


def _pieces(keep_last=0, **changes):
    config = SMALL.replace(**changes)
    torch.manual_seed(0)
    return config, build_pieces(
        config, TASK, build_networks(config, TASK), np.random.default_rng(0), keep_last=keep_last
    )


@pytest.mark.parametrize(
    ("changes", "during"),
    [
        ({}, False),  # the default objective (paths) learns after policy training
        ({"subgoal_objective": "sil", "subgoal_schedule": "during"}, True),
        ({"subgoal_objective": "sil", "subgoal_schedule": "during", "editing": "none"}, False),
        ({"subgoal_objective": "sil", "shared": True}, True),  # the shared ablation imitates D_s while it trains
        ({"subgoal_objective": "sil", "shared": True, "editing": "none"}, False),
    ],
)
def test_edits_during_policy_training(changes, during):
    assert edits_during(SMALL.replace(**changes)) is during


def test_the_default_pieces_and_what_a_checkpoint_saves():
    config, pieces = _pieces()
    assert set(pieces.state) == ALWAYS | {"rnd"}
    assert pieces.intrinsic is not None and pieces.state["rnd"] is pieces.intrinsic
    assert pieces.shared_steps is pieces.optimizer and pieces.state["adam"] is pieces.optimizer
    assert pieces.learner is None  # D_s is learned after, from the memory
    assert pieces.state["memory"] is pieces.memory and pieces.state["inverse"] is pieces.inverse
    assert (pieces.memory.stride, pieces.memory.keep_last) == (config.subgoal_episode_stride, 0)
    assert pieces.inverse.train.data.shape == (config.inverse_capacity, 3)
    assert pieces.inverse.holdout_share == config.inverse_holdout and pieces.inverse.batch_size == config.inverse_batch
    assert pieces.rollout.venv.num_envs == 2 and pieces.rollout.num_steps == 4


def test_without_rnd_there_is_no_intrinsic_reward_to_save():
    _, pieces = _pieces(use_rnd=False)
    assert pieces.intrinsic is None and set(pieces.state) == ALWAYS


def test_the_shared_ablation_learns_during_training_and_matched_has_an_adam_of_its_own():
    _, shared = _pieces(subgoal_objective="sil", shared=True)
    assert isinstance(shared.learner, SubgoalLearner) and shared.shared_steps is shared.optimizer
    _, matched = _pieces(subgoal_objective="sil", shared=True, shared_matched=True)
    assert isinstance(matched.shared_steps, SharedSubgoalSteps) and isinstance(matched.optimizer, PolicyOptimizer)
    assert matched.state["shared_adam"] is matched.shared_steps and set(matched.state) == ALWAYS | {
        "rnd",
        "shared_adam",
    }


def test_the_last_episodes_are_kept_when_asked():
    _, pieces = _pieces(keep_last=3)
    assert pieces.memory.keep_last == 3 and pieces.memory.last.maxlen == 3


def test_every_update_sees_the_optimizers_steps():
    """The optimizer moves the parameters into flat arrays before the numpy views are built, so the rollout, A2C
    and SIL act with the parameters Adam steps, as the torch modules do."""
    _, pieces = _pieces()
    nets_policy = pieces.state["net"].modules["policy"]
    assert pieces.a2c.actor is pieces.sil.actor is pieces.rollout.policy_logits.__self__
    obs = TASK.obs[:5]
    before = pieces.rollout.policy_logits(obs).copy()
    pieces.optimizer.step_sil([np.ones(tuple(p.shape), np.float32) for p in nets_policy.parameters()])
    after = pieces.rollout.policy_logits(obs)
    with torch.no_grad():
        torch_logits = nets_policy(torch.from_numpy(obs.copy()))[0].numpy()
    assert not np.allclose(before, after)
    np.testing.assert_allclose(after, torch_logits, rtol=1e-5, atol=1e-6)
