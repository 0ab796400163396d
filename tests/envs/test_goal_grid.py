import gymnasium as gym
import numpy as np
import pytest

import steerable  # noqa: F401
from steerable.envs.goal_grid import GoalGridEnv


def test_sb3_check_env_passes():
    from stable_baselines3.common.env_checker import check_env

    check_env(GoalGridEnv(), warn=True)


def test_goal_is_drawn_from_np_random_and_never_the_start():
    env = GoalGridEnv()
    goals = []
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        assert info["position"] == (19, 19)
        goals.append(tuple(obs["desired_goal"].tolist()))
        assert goals[-1] != (1.0, 1.0)
    assert len(set(goals)) > 20
    again = [tuple(env.reset(seed=seed)[0]["desired_goal"].tolist()) for seed in range(40)]
    assert again == goals


def test_step_reward_matches_compute_reward():
    env = GoalGridEnv()
    obs, _ = env.reset(options={"start": [3, 3], "goal": [4, 3]})
    obs, reward, terminated, _, info = env.step(3)
    assert (reward, terminated) == (30.0, True)
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == 30.0
    batch = env.compute_reward(
        np.array([[0.0, 0.0], [0.5, 0.5]], dtype=np.float32),
        np.array([[0.0, 0.0], [0.0, 0.5]], dtype=np.float32),
        [{}, {}],
    )
    assert batch.tolist() == [30.0, 0.0]


def test_random_start_and_custom_map():
    env = gym.make("steerable/GoalGrid-v0", grid_map=["S..", ".#.", "..G"], random_start=True).unwrapped
    seen = set()
    for seed in range(30):
        _, info = env.reset(seed=seed)
        assert info["position"] != (1, 1)
        seen.add(info["position"])
    assert len(seen) >= 5


@pytest.mark.parametrize("action", [0, 3])
def test_leaving_the_grid_terminates(action):
    env = GoalGridEnv()
    env.reset(options={"start": [19, 0], "goal": [0, 0]})
    _, reward, terminated, _, info = env.step(action)
    assert (reward, terminated, info["left_grid"]) == (0.0, True, True)


def test_her_reward_design_is_minus_one_per_step_zero_at_the_goal_and_leaving_costs_most():
    env = GoalGridEnv(reward="her")
    env.reset(options={"start": [3, 3], "goal": [5, 3]})
    assert env.step(3)[1:3] == (-1.0, False)
    assert env.step(3)[1:3] == (0.0, True)
    env.reset(options={"start": [0, 3], "goal": [5, 3]})
    _, reward, terminated, _, info = env.step(2)  # off the grid
    assert (reward, terminated, info["left_grid"]) == (-100.0, True, True)
    # vectorised, with the infos HER stores: a relabelled move that left the grid keeps its penalty
    batch = env.compute_reward(
        np.array([[0.0, 0.0], [0.5, 0.5], [0.5, 0.5]], dtype=np.float32),
        np.array([[0.0, 0.0], [0.0, 0.5], [0.0, 0.5]], dtype=np.float32),
        np.array([{"left_grid": False}, {"left_grid": False}, {"left_grid": True}], dtype=object),
    )
    assert batch.tolist() == [0.0, -1.0, -100.0]
    with pytest.raises(ValueError, match="reward must be one of"):
        GoalGridEnv(reward="dense")
