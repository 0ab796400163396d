"""RND's bonus with the count term: a state's bonus falls with its entries, and the counts survive a checkpoint."""

import numpy as np

from steerable.agent.networks import RND, RunningMeanStd
from steerable.agent.rnd import IntrinsicReward
from steerable.seeding import seed_everything


def _reward(count_bonus: float) -> IntrinsicReward:
    seed_everything(0)
    inputs = np.random.default_rng(0).random((10, 2)).astype(np.float32)
    return IntrinsicReward(RND(2, 8, 4), RunningMeanStd(), inputs, num_envs=2, int_gamma=0.99, count_bonus=count_bonus)


def test_count_bonus_adds_one_over_the_square_root_of_entries():
    plain, counted = _reward(0.0), _reward(0.5)
    states = np.array([[3, 3], [3, 7]])  # (T=2, N=2): state 3 entered three times, state 7 once
    a, b = plain.bonus(states, logs=False), counted.bonus(states, logs=False)
    np.testing.assert_array_equal(counted.counts[[3, 7, 0]], [3, 1, 0])
    # the same RND error under both; normalised by the std of its own intrinsic returns
    raw = a.rewards * np.sqrt(plain.return_rms.var.item() + 1e-8)
    expected = raw + 0.5 / np.sqrt(np.array([[3, 3], [3, 1]]))
    np.testing.assert_allclose(b.rewards * np.sqrt(counted.return_rms.var.item() + 1e-8), expected, rtol=1e-5)
    assert b.rewards[1, 1] > b.rewards[1, 0]  # the state entered once earns more than the one entered thrice


def test_counts_are_saved_and_restored():
    counted = _reward(0.5)
    counted.bonus(np.array([[1, 2]]), logs=False)
    arrays, meta = counted.state()
    fresh = _reward(0.5)
    fresh.restore(arrays, meta)
    np.testing.assert_array_equal(fresh.counts, counted.counts)
    assert fresh.counts.sum() == 2
