"""``steerable/Grid-v0``: the paper's simple 2D grid."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from steerable.envs.registry import GRID, check_env_args, default_map
from steerable.envs.render import render_ansi, render_rgb
from steerable.errors import InputError
from steerable.maps.grid_map import Actions, GridMap, Pos, as_pos


def resolve_map(grid_map: GridMap | Sequence[str] | None, start: Pos | None, target: Pos | None) -> GridMap:
    """A map with a start and a target: the default grid, a `GridMap` or ASCII rows, marks overridden."""
    if grid_map is None:
        grid_map = default_map()
    elif not isinstance(grid_map, GridMap):
        grid_map = GridMap.from_rows(grid_map)
    start = as_pos(start) if start is not None else grid_map.start
    target = as_pos(target) if target is not None else grid_map.target
    if start is None or target is None:
        raise InputError("the map needs a start (S) and a target (G), or pass start= and target=")
    return GridMap(grid_map.width, grid_map.height, grid_map.walls, start, target)


class GridEnv(gym.Env[np.ndarray, np.int64]):
    """Walk from the start to the target of a grid map.

    ## Description
    The paper's training task: a fixed start and target on an open 20 x 20 grid by default; any ASCII map
    (``.`` free, ``#`` wall, ``S`` start, ``G`` target) can be given instead.

    ## Action Space
    ``Discrete(4)``: 0 up (y - 1), 1 down (y + 1), 2 left (x - 1), 3 right (x + 1); see `Actions`.

    ## Observation
    float32 ``[x / (W - 1), y / (H - 1)]`` in [0, 1].

    ## Rewards
    ``goal_reward`` (30) on reaching the target, 0 otherwise.

    ## Termination
    Reaching the target, or a move off the grid (reward 0, ``info["left_grid"] = True``). A move into a wall
    leaves the agent where it is. Truncation after ``max_steps`` (200) steps.

    ## Options
    ``reset(options={"start": [x, y], "target": [x, y]})`` changes them for that episode.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}  # noqa: RUF012  (Gymnasium's API)

    def __init__(
        self,
        *,
        grid_map: GridMap | Sequence[str] | None = None,
        start: Pos | None = None,
        target: Pos | None = None,
        max_steps: int = GRID.max_steps,
        goal_reward: float = GRID.goal_reward,
        render_mode: str | None = None,
    ) -> None:
        check_env_args(render_mode, max_steps, self.metadata["render_modes"])
        self.grid_map = resolve_map(grid_map, start, target)
        self.max_steps = max_steps
        self.goal_reward = float(goal_reward)
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(Actions))
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.position: Pos = self.start
        self.target: Pos = self.grid_map.target  # type: ignore[assignment]
        self.num_steps = 0

    @property
    def start(self) -> Pos:
        return self.grid_map.start  # type: ignore[return-value]

    def _checked(self, options: dict[str, Any] | None, key: str, default: Pos) -> Pos:
        if not options or options.get(key) is None:
            return default
        pos = as_pos(options[key])
        if not self.grid_map.is_free(pos):
            raise InputError(f"the {key} {list(pos)} is off the map or on a wall")
        return pos

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.position = self._checked(options, "start", self.start)
        self.target = self._checked(options, "target", self.grid_map.target)  # type: ignore[arg-type]
        self.num_steps = 0
        return self.grid_map.normalise(self.position), {"position": self.position, "left_grid": False}

    def step(self, action: np.int64 | int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.position, left_grid = self.grid_map.step(self.position, int(action))
        self.num_steps += 1
        reached = not left_grid and self.position == self.target
        terminated = left_grid or reached
        truncated = not terminated and self.num_steps >= self.max_steps
        info = {"position": self.position, "left_grid": left_grid, "is_success": reached}
        reward = self.goal_reward if reached else 0.0
        return self.grid_map.normalise(self.position), reward, terminated, truncated, info

    def render(self) -> np.ndarray | str | None:
        if self.render_mode == "rgb_array":
            return render_rgb(self.grid_map, self.position, goal=self.target)
        if self.render_mode == "ansi":
            return render_ansi(self.grid_map, self.position, goal=self.target)
        return None
