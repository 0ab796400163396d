"""SIL's loss, replay and returns, RND's normaliser, and the n-step returns, on numbers worked by hand."""

import math

import numpy as np
import pytest
import torch

from steerable.agent.a2c import nstep_returns
from steerable.agent.networks import RunningMeanStd
from steerable.agent.replay import SILReplay, SumTree
from steerable.agent.sil import discounted_returns, sil_loss


def test_sil_loss_hand_numbers():
    logits = torch.zeros(2, 4)  # uniform: log pi(a) = -ln 4
    values = torch.tensor([0.5, 2.0])
    returns = torch.tensor([1.5, 1.0])  # (R - V)+ = [1.0, 0.0]
    loss = sil_loss(logits, values, torch.tensor([1, 3]), returns, value_coef=0.1)
    assert math.isclose(float(loss.policy), math.log(4) / 2, rel_tol=1e-6)
    assert math.isclose(float(loss.value), 0.25, rel_tol=1e-6)  # 0.5 * (1^2 + 0^2) / 2
    assert math.isclose(float(loss.total), math.log(4) / 2 + 0.025, rel_tol=1e-6)
    assert loss.clipped_advantages.tolist() == [1.0, 0.0]


def test_sil_loss_ignores_worse_than_expected_and_clips():
    logits = torch.zeros(1, 4, requires_grad=True)
    values = torch.tensor([3.0], requires_grad=True)
    loss = sil_loss(logits, values, torch.tensor([0]), torch.tensor([1.0]), value_coef=1.0)
    loss.total.backward()
    assert float(loss.total.detach()) == 0.0 and logits.grad.abs().sum() == 0 and values.grad.abs().sum() == 0
    clipped = sil_loss(
        torch.zeros(1, 4),
        torch.tensor([0.0]),
        torch.tensor([0]),
        torch.tensor([5.0]),
        value_coef=1.0,
        max_advantage=1.0,
    )
    assert clipped.clipped_advantages.tolist() == [1.0]


def test_discounted_and_nstep_returns():
    assert discounted_returns(np.array([0.0, 0.0, 1.0]), 0.5).tolist() == [0.25, 0.5, 1.0]
    rewards = np.array([[0.0], [1.0], [0.0]], dtype=np.float32)
    dones = np.array([[0.0], [1.0], [0.0]], dtype=np.float32)
    out = nstep_returns(rewards, dones, np.zeros_like(rewards), np.array([2.0]), 0.5)
    # t=2 bootstraps 0.5 * 2; t=1 ends its episode: 1; t=0: 0 + 0.5 * 1.
    assert out[:, 0].tolist() == [0.5, 1.0, 1.0]


def test_running_mean_std_matches_the_whole_stream():
    rms = RunningMeanStd(())
    rms.update(torch.tensor([1.0, 2.0, 3.0]))
    rms.update(torch.tensor([4.0, 5.0]))
    assert math.isclose(float(rms.mean), 3.0, rel_tol=1e-4)
    assert math.isclose(float(rms.var), 2.0, rel_tol=1e-3)  # population variance of 1..5
    assert math.isclose(float(rms.count), 5.0, rel_tol=1e-4)


def test_sum_tree_samples_in_proportion():
    tree = SumTree(5)
    tree.set(np.arange(5), np.array([1.0, 2.0, 3.0, 4.0, 0.0]))
    assert tree.total == 10.0
    assert tree.find(np.array([0.0, 0.99, 1.0, 2.99, 3.0, 5.99, 6.0, 9.99])).tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    tree.set(np.array([4, 4]), np.array([10.0, 10.0]))
    assert tree.total == 20.0 and tree.find(np.array([10.5])).tolist() == [4]


@pytest.mark.parametrize("batch", [1, 7, 300, 5000])
def test_sum_tree_sums_and_finds_like_a_cumulative_sum(batch):
    """Every inner node is the sum of its leaves however many leaves one call sets (small calls walk the changed
    paths, large ones recompute whole levels), and `find` agrees with a search of the cumulative sum."""
    rng = np.random.default_rng(batch)
    tree = SumTree(3000)
    leaves = np.zeros(tree.leaves)
    for _ in range(5):
        indices = rng.integers(3000, size=batch)
        weights = rng.random(batch)
        tree.set(indices, weights)
        for i, w in zip(indices, weights, strict=True):  # the last write of a repeated index wins
            leaves[i] = w
        level = leaves
        for depth in range(tree.depth - 1, -1, -1):
            level = level[0::2] + level[1::2]
            np.testing.assert_allclose(tree.tree[1 << depth : 2 << depth], level, rtol=1e-12)
    values = rng.random(1000) * tree.total
    expected = np.searchsorted(np.cumsum(leaves), values, side="right")
    assert (tree.find(values) == expected).mean() > 0.999  # only float ties at interval edges may differ


def test_replay_prioritises_and_wraps():
    replay = SILReplay(4, 1, alpha=1.0, beta=0.1)
    replay.add(np.arange(6)[:, None], np.arange(6) % 4, np.ones(6, dtype=np.float32))
    assert len(replay) == 4 and sorted(replay.keys[:, 0].tolist()) == [2, 3, 4, 5]
    replay.update_priorities(np.array([0, 1, 2, 3]), np.array([0.0, 0.0, 0.0, 1.0]))
    batch = replay.sample(50, np.random.default_rng(0))
    assert set(batch.indices.tolist()) == {3}
    uniform = SILReplay(4, 1, alpha=0.0)
    uniform.add(np.arange(4)[:, None], np.zeros(4, dtype=np.int64), np.ones(4, dtype=np.float32))
    assert set(uniform.sample(200, np.random.default_rng(0)).indices.tolist()) == {0, 1, 2, 3}


def test_discounted_returns_round_as_the_step_by_step_recursion():
    """The stretch-wise cumulative products give the recursion's float64 roundings exactly."""

    def step_by_step(rewards, gamma):
        out, running = np.zeros(len(rewards), dtype=np.float32), 0.0
        for t in range(len(rewards) - 1, -1, -1):
            running = float(rewards[t]) + gamma * running
            out[t] = running
        return out

    rng = np.random.default_rng(3)
    for length in (1, 2, 7, 40, 400):
        for density in (0.0, 0.02, 0.3, 1.0):
            rewards = np.where(rng.random(length) < density, rng.normal(size=length), 0.0).astype(np.float32)
            rewards[-1] = rng.choice([0.0, 1.0])
            for gamma in (0.99, 0.5):
                ours, theirs = discounted_returns(rewards, gamma), step_by_step(rewards, gamma)
                assert ours.tobytes() == theirs.tobytes(), (length, density, gamma)
