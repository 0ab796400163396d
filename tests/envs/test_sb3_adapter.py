"""`TaskVecEnv` (SB3's VecEnv over our tables) against `steerable/Grid-v0` in SB3's own DummyVecEnv."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import steerable  # noqa: F401  (registers the envs)
from steerable.envs.registry import GRID, default_map
from steerable.envs.sb3 import TaskVecEnv
from steerable.envs.vector import grid_task
from steerable.maps.grid_map import GridMap


def _pair(grid_map: GridMap, num_envs: int, max_steps: int) -> tuple[TaskVecEnv, DummyVecEnv]:
    ours = TaskVecEnv(grid_task(grid_map, GRID.goal_reward), num_envs=num_envs, max_steps=max_steps)
    theirs = DummyVecEnv(
        [lambda: gym.make("steerable/Grid-v0", grid_map=grid_map, max_steps=max_steps) for _ in range(num_envs)]
    )
    return ours, theirs


@pytest.mark.parametrize("grid_map", [default_map(), GridMap.open(4, 3, start=(3, 2), target=(0, 0))])
def test_same_transitions_as_the_python_env_move_for_move(grid_map: GridMap) -> None:
    num_envs, max_steps = 4, 12  # short episodes: truncations, goals and leaving the grid all happen
    ours, theirs = _pair(grid_map, num_envs, max_steps)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for _ in range(600):
        actions = rng.integers(4, size=num_envs)
        obs, rewards, dones, infos = ours.step(actions)
        obs2, rewards2, dones2, infos2 = theirs.step(actions)
        np.testing.assert_array_equal(obs, obs2)
        np.testing.assert_array_equal(rewards, rewards2)
        np.testing.assert_array_equal(dones, dones2)
        for i in np.flatnonzero(dones):
            np.testing.assert_array_equal(infos[i]["terminal_observation"], infos2[i]["terminal_observation"])
            assert infos[i]["TimeLimit.truncated"] == infos2[i]["TimeLimit.truncated"]
            ends["truncated" if infos[i]["TimeLimit.truncated"] else "terminated"] += 1
    assert ends["terminated"] > 0 and ends["truncated"] > 0


def test_sb3_learns_on_it() -> None:
    from stable_baselines3 import A2C

    ours = TaskVecEnv(grid_task(default_map(), GRID.goal_reward), num_envs=4, max_steps=50)
    model = A2C("MlpPolicy", ours, seed=0, device="cpu", n_steps=5)
    model.learn(total_timesteps=2000)
    assert model.num_timesteps >= 2000
