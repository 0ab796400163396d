"""The rollout: episodes handed on as they end, walks that follow the env's dynamics, the batch A2C reads."""

import numpy as np

from steerable.envs import default_map
from steerable.envs.registry import GRID
from steerable.envs.vector import grid_task
from steerable.methods.paper.rollout import Rollout, sample_actions

TASK = grid_task(default_map(), GRID.goal_reward)


def _rollout(num_envs=4, num_steps=30, max_steps=10):
    uniform = lambda x: np.zeros((len(x), 4), dtype=np.float32)  # noqa: E731
    return Rollout(
        TASK,
        uniform,
        np.asarray(TASK.obs),
        num_envs=num_envs,
        num_steps=num_steps,
        max_steps=max_steps,
        reward_scale=2.0,
    )


def test_episodes_follow_the_dynamics_and_the_batch_holds_every_step():
    rollout = _rollout()
    episodes = list(rollout.collect(np.random.default_rng(0), budget=1000))
    assert len(episodes) >= 4 * 3, "30 steps of at most 10 per episode: at least 3 finished per copy"
    for ep in episodes:
        assert ep.states[0] == TASK.start_state and 1 <= len(ep.actions) <= 10
        assert len(ep.states) == len(ep.entered) == len(ep.actions) == len(ep.rewards)
        nxt = TASK.next_state[ep.states, ep.actions]
        np.testing.assert_array_equal(nxt[:-1], ep.states[1:])
        np.testing.assert_array_equal(ep.rewards, TASK.reward[ep.states, ep.actions] * 2.0)
        assert ep.success == bool(TASK.success[ep.states[-1], ep.actions[-1]])
        assert ep.left_grid == bool(TASK.leaves[ep.states[-1], ep.actions[-1]])
    batch = rollout.batch
    assert batch.states.shape == batch.actions.shape == batch.dones.shape == (30, 4)
    np.testing.assert_array_equal(batch.next_states, TASK.next_state[batch.states, batch.actions])
    assert int(batch.dones.sum()) == len(episodes)
    np.testing.assert_array_equal(batch.last_states, rollout.venv.states)
    assert sum(len(ep.actions) for ep in episodes) + rollout.lengths.sum() == batch.states.size


def test_the_budget_caps_the_episodes_handed_on_and_the_same_seed_gives_the_same_walks():
    first = list(_rollout().collect(np.random.default_rng(1), budget=3))
    again = list(_rollout().collect(np.random.default_rng(1), budget=3))
    assert len(first) == 3
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.actions, b.actions)


def test_sampled_actions_follow_the_softmax():
    logits = np.log(np.array([[0.1, 0.2, 0.3, 0.4]] * 20_000, dtype=np.float32))
    counts = np.bincount(sample_actions(logits, np.random.default_rng(0)), minlength=4) / 20_000
    np.testing.assert_allclose(counts, [0.1, 0.2, 0.3, 0.4], atol=0.01)
