"""A batched grid for training: many copies of `GridEnv` stepped at once with numpy.

The dynamics are `GridMap.step`, tabulated once per map: ``next_cell[cell, action]`` and
``leaves[cell, action]``; a test checks them against `GridEnv` move for move. Finished copies restart at the
start on the next step (auto-reset), and the step reports what ended.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from steerable.envs.maps import Actions, GridMap


class Transitions(NamedTuple):
    """The tabulated dynamics of a map; cells are numbered ``y * width + x``."""

    next_cell: np.ndarray
    """(num_cells, 4) int64: the cell after each action (the same cell for a wall bump or leaving)."""
    leaves: np.ndarray
    """(num_cells, 4) bool: the action leaves the grid."""
    obs: np.ndarray
    """(num_cells, 2) float32: the observation of each cell."""


@lru_cache(maxsize=64)
def tabulate(grid_map: GridMap) -> Transitions:
    """`Transitions` of ``grid_map``, from `GridMap.step` (cached per map, read-only)."""
    num_cells = grid_map.width * grid_map.height
    next_cell = np.zeros((num_cells, len(Actions)), dtype=np.int64)
    leaves = np.zeros((num_cells, len(Actions)), dtype=bool)
    obs = np.zeros((num_cells, 2), dtype=np.float32)
    for y in range(grid_map.height):
        for x in range(grid_map.width):
            cell = y * grid_map.width + x
            obs[cell] = grid_map.normalise((x, y))
            for action in Actions:
                (nx, ny), left = grid_map.step((x, y), action)
                next_cell[cell, action] = ny * grid_map.width + nx
                leaves[cell, action] = left
    for array in (next_cell, leaves, obs):
        array.setflags(write=False)
    return Transitions(next_cell, leaves, obs)


class VectorStep(NamedTuple):
    cells: np.ndarray
    """(N,) int64: the cell each copy reached (before any reset)."""
    rewards: np.ndarray
    """(N,) float32."""
    terminated: np.ndarray
    """(N,) bool: reached the target or left the grid."""
    truncated: np.ndarray
    """(N,) bool: ran out of steps."""
    left_grid: np.ndarray
    """(N,) bool."""


class VectorGrid:
    """``num_envs`` copies of the grid task, stepped together; copies that end restart at the start."""

    def __init__(self, grid_map: GridMap, *, num_envs: int, max_steps: int, goal_reward: float) -> None:
        if grid_map.start is None or grid_map.target is None:
            raise ValueError("the map needs a start and a target")
        self.grid_map = grid_map
        self.table = tabulate(grid_map)
        self.num_envs = num_envs
        self.max_steps = max_steps
        self.goal_reward = np.float32(goal_reward)
        self.start_cell = self.cell_of(grid_map.start)
        self.target_cell = self.cell_of(grid_map.target)
        self.cells = np.full(num_envs, self.start_cell, dtype=np.int64)
        self.num_steps = np.zeros(num_envs, dtype=np.int64)

    def cell_of(self, pos: tuple[int, int]) -> int:
        return pos[1] * self.grid_map.width + pos[0]

    def reset(self) -> np.ndarray:
        """Put every copy at the start; returns the cells."""
        self.cells[:] = self.start_cell
        self.num_steps[:] = 0
        return self.cells.copy()

    def step(self, actions: np.ndarray) -> VectorStep:
        """Move every copy; ended copies are back at the start in ``self.cells`` afterwards."""
        left = self.table.leaves[self.cells, actions]
        cells = self.table.next_cell[self.cells, actions]
        reached = (cells == self.target_cell) & ~left
        self.num_steps += 1
        terminated = reached | left
        truncated = ~terminated & (self.num_steps >= self.max_steps)
        rewards = np.where(reached, self.goal_reward, np.float32(0.0)).astype(np.float32)
        done = terminated | truncated
        self.cells = np.where(done, self.start_cell, cells)
        self.num_steps[done] = 0
        return VectorStep(cells, rewards, terminated, truncated, left)
