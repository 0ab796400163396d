"""Stable-Baselines3's `VecEnv` over our batched tabulated task, so that SB3's learners step the env ours does.

`steerable bench` uses it to measure the learning loops alone: SB3 A2C and PPO on `TaskVecEnv` against ours on
`VectorTask`, the same tables underneath. Needs the ``bench`` extra (Stable-Baselines3); tests check it against
`steerable/Grid-v0` move for move.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from steerable.envs.vector import Task, VectorTask


class TaskVecEnv(VecEnv):
    """``num_envs`` copies of ``task`` as an SB3 `VecEnv`: observations are the env's (``task.obs``), rewards
    the env's own (unscaled), and a copy that ends restarts at the start, its last observation in
    ``infos[i]["terminal_observation"]`` and ``"TimeLimit.truncated"`` set as SB3's wrappers would."""

    render_mode = None

    def __init__(self, task: Task, *, num_envs: int, max_steps: int) -> None:
        self.task = task
        self.venv = VectorTask(task, num_envs=num_envs, max_steps=max_steps)
        obs_space = spaces.Box(0.0, 1.0, shape=(task.obs_dim,), dtype=np.float32)
        super().__init__(num_envs, obs_space, spaces.Discrete(task.next_state.shape[1]))
        self._actions = np.zeros(num_envs, dtype=np.int64)

    def reset(self) -> np.ndarray:
        return self.task.obs[self.venv.reset()].copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        step = self.venv.step(self._actions)
        dones = step.terminated | step.truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {
                "terminal_observation": self.task.obs[step.states[i]].copy(),
                "TimeLimit.truncated": bool(step.truncated[i]),
                "is_success": bool(step.success[i]),
            }
        return self.task.obs[self.venv.states].copy(), step.rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def _count(self, indices: VecEnvIndices) -> int:
        return len(list(self._get_indices(indices)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * self._count(indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"TaskVecEnv: copies share one table; cannot set {attr_name!r}")

    def env_method(self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any) -> list[Any]:
        raise AttributeError(f"TaskVecEnv: no per-copy env to call {method_name!r} on")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False] * self._count(indices)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        return [None] * self.num_envs  # deterministic: every copy starts at the task's start


class GoalOffsetExtractor(BaseFeaturesExtractor):
    """SB3 features of a goal env's dict observation as our sub-goal network sees a goal: the position, and the
    offset to the goal in cells, ``(desired_goal - achieved_goal) * scale`` (``scale``: W - 1 on the grid).

    Computed inside the network, so HER's relabelled goals reach it as they do the offset."""

    def __init__(self, observation_space: spaces.Dict, scale: float) -> None:
        dim = sum(int(np.prod(observation_space[key].shape or (1,))) for key in ("observation", "desired_goal"))
        super().__init__(observation_space, features_dim=dim)
        self.scale = scale

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        offset = (observations["desired_goal"] - observations["achieved_goal"]) * self.scale
        return torch.cat([observations["observation"], offset], dim=-1)
