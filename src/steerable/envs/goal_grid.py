"""``steerable/GoalGrid-v0``: the grid as a goal-conditioned env, for peers such as Stable-Baselines3 HER."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from steerable.envs.grid import GridEnv
from steerable.envs.registry import GRID
from steerable.maps.grid_map import GridMap, Pos

# Goals are compared in normalised coordinates, where neighbouring cells differ by 1 / (W - 1) >> 1e-4.
_GOAL_TOLERANCE = 1e-4
REWARDS = ("sparse", "her")


class GoalGridEnv(gym.Env[dict[str, Any], np.int64]):
    """The grid of `GridEnv` with a random goal each episode.

    ## Description
    Same map, moves, truncation and leaving-the-grid rule as ``steerable/Grid-v0``; the target is drawn
    uniformly from the free cells other than the start at every reset (through ``self.np_random``).
    ``random_start=True`` draws the start too.

    ## Observation
    ``Dict(observation, achieved_goal, desired_goal)``, each float32 ``[x / (W - 1), y / (H - 1)]``;
    ``observation`` and ``achieved_goal`` are the agent's position.

    ## Rewards
    ``compute_reward(achieved_goal, desired_goal, info)``, vectorised over a leading batch axis as HER needs.
    ``reward="sparse"`` (default, as Grid-v0): ``goal_reward`` where they match, else 0. ``reward="her"``, the
    design HER is built for: -1 per step and 0 at the goal, and leaving the grid ``leave_penalty`` (default
    -100, about the return of never arriving at gamma 0.99) read from ``info["left_grid"]``, so that a
    relabelled transition that left the grid still costs more than any walk. (SB3's HER buffer keeps a stored
    transition's ``done`` when it relabels the goal, so rewards must not rely on the episode ending there.)

    ## Termination
    Reaching the goal, or leaving the grid; truncation after ``max_steps``.

    ## Options
    ``reset(options={"start": [x, y], "goal": [x, y]})`` fixes them for that episode.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}  # noqa: RUF012  (Gymnasium's API)

    def __init__(
        self,
        *,
        grid_map: GridMap | Sequence[str] | None = None,
        start: Pos | None = None,
        random_start: bool = False,
        max_steps: int = GRID.max_steps,
        goal_reward: float = GRID.goal_reward,
        reward: str = "sparse",
        leave_penalty: float = -100.0,
        render_mode: str | None = None,
    ) -> None:
        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(REWARDS)}, got {reward!r}")
        self.reward_design, self.leave_penalty = reward, leave_penalty
        # The target is re-drawn every episode, so the map's own G (or the default one) is only a placeholder.
        self.grid = GridEnv(
            grid_map=grid_map, start=start, max_steps=max_steps, goal_reward=goal_reward, render_mode=render_mode
        )
        self.grid_map = self.grid.grid_map
        self.random_start = random_start
        self.goal_reward = self.grid.goal_reward
        self.render_mode = render_mode
        self.action_space = self.grid.action_space
        box = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})

    def _obs(self, position_obs: np.ndarray) -> dict[str, np.ndarray]:
        goal = self.grid_map.normalise(self.grid.target)
        return {"observation": position_obs, "achieved_goal": position_obs.copy(), "desired_goal": goal}

    def _draw(self, exclude: Pos | None) -> Pos:
        cells = [c for c in self.grid_map.free_cells if c != exclude]
        return cells[int(self.np_random.integers(len(cells)))]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        start = options.get("start")
        if start is None and self.random_start:
            start = self._draw(None)
        start = start if start is not None else self.grid.start
        goal = options.get("goal")
        goal = goal if goal is not None else self._draw((int(start[0]), int(start[1])))
        obs, info = self.grid.reset(options={"start": start, "target": goal})
        return self._obs(obs), info

    def step(self, action: np.int64 | int) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.grid.step(action)
        out = self._obs(obs)
        if self.reward_design == "her":
            reward = float(self.compute_reward(out["achieved_goal"], out["desired_goal"], info))
        return out, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray | float:
        hit = np.all(np.abs(np.asarray(achieved_goal) - np.asarray(desired_goal)) < _GOAL_TOLERANCE, axis=-1)
        if self.reward_design == "her":
            infos = [info] if isinstance(info, dict) else list(np.asarray(info, dtype=object).reshape(-1))
            left = np.array([bool(i.get("left_grid", False)) for i in infos]).reshape(hit.shape)
            reward = np.where(hit, 0.0, np.where(left, self.leave_penalty, -1.0)).astype(np.float32)
        else:
            reward = np.where(hit, self.goal_reward, 0.0).astype(np.float32)
        return float(reward) if reward.ndim == 0 else reward

    def render(self) -> np.ndarray | str | None:
        return self.grid.render()
