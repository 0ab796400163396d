"""Tabulated tasks and the batched env the training loop steps.

Every task steerable trains on is small and discrete, so its dynamics are tabulated once: a `Task` numbers its
states (``group * cells + cell``; the grid has one group, key-door one per stage and key held) and holds, per
state and action, the next state, the cell entered, the reward and how the step ends. The tables are built
by stepping the Gymnasium envs themselves (`grid_task`, `keydoor_task`), so the two cannot disagree; tests
check `VectorTask` against the envs move for move. Finished copies restart at the start (auto-reset).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from steerable.envs.registry import GRID
from steerable.maps.grid_map import Actions, GridMap, freeze_arrays, tabulate


@dataclass(frozen=True, eq=False)
class Task:
    """A tabulated task: states ``group * num_cells + cell``, each group on one stage's map."""

    maps: tuple[GridMap, ...]
    """The map of every stage (walls; the grid has one stage), all the same size."""
    group_stage: np.ndarray
    """(groups,) int64: the stage of each state group."""
    next_state: np.ndarray
    """(S, 4) int64: the state after each action (after a stage change: the next stage's start)."""
    entered: np.ndarray
    """(S, 4) int64: the cell the action leads to on the current stage's map (the door, on a stage change)."""
    reward: np.ndarray
    """(S, 4) float32."""
    success: np.ndarray
    """(S, 4) bool: the action completes the task (ends the episode)."""
    leaves: np.ndarray
    """(S, 4) bool: the action leaves the grid (ends the episode)."""
    obs: np.ndarray
    """(S, obs_dim) float32: the env's observation of each state."""
    start_state: int
    step_cost: np.ndarray | None = None
    """(S, 4) float32: the cost each step is observed to take on a terrain map (`terrain_task`; already taken
    off ``reward``), or None where every move is free."""

    @property
    def grid_map(self) -> GridMap:
        """The first stage's map (the grid's only one)."""
        return self.maps[0]

    @property
    def num_cells(self) -> int:
        return self.grid_map.width * self.grid_map.height

    @property
    def num_states(self) -> int:
        return len(self.next_state)

    @property
    def num_stages(self) -> int:
        return len(self.maps)

    @property
    def obs_dim(self) -> int:
        return self.obs.shape[1]

    def cell_of(self, states: np.ndarray) -> np.ndarray:
        return np.asarray(states) % self.num_cells

    def stage_of(self, states: np.ndarray) -> np.ndarray:
        return self.group_stage[np.asarray(states) // self.num_cells]

    def one_hot(self) -> np.ndarray:
        """(S, W + H + groups) float32: one-hot column, row and state group (stage and key) of each state, an
        encoding in which no state resembles another (RND's input on key-door)."""
        states = np.arange(self.num_states)
        cells = self.cell_of(states)
        width, height = self.grid_map.width, self.grid_map.height
        groups = len(self.group_stage)
        out = np.zeros((self.num_states, width + height + groups), dtype=np.float32)
        out[states, cells % width] = 1.0
        out[states, width + cells // width] = 1.0
        out[states, width + height + states // self.num_cells] = 1.0
        return out

    @property
    def cell_xy(self) -> np.ndarray:
        """(num_cells, 2) float32: ``[x / (W - 1), y / (H - 1)]`` of each cell (the inverse module's input)."""
        return tabulate(self.grid_map).obs


def grid_task(grid_map: GridMap, goal_reward: float) -> Task:
    """The grid task (`steerable/Grid-v0`): reaching the target ends the episode with ``goal_reward``. A map
    with no target is a place to explore: no move ends an episode but one off the map (or the step limit), and
    no move is rewarded (what the agent learns then, it learns from its intrinsic reward and its walks)."""
    if grid_map.start is None:
        raise ValueError("the map needs a start")
    table = tabulate(grid_map)
    if grid_map.target is None:
        success = np.zeros_like(table.leaves)
    else:
        target = grid_map.cells_of(np.asarray(grid_map.target))
        success = (table.next_cell == target) & ~table.leaves
    reward = np.where(success, np.float32(goal_reward), np.float32(0.0)).astype(np.float32)
    freeze_arrays(success, reward)
    return Task(
        maps=(grid_map,),
        group_stage=np.zeros(1, dtype=np.int64),
        next_state=table.next_cell,
        entered=table.next_cell,
        reward=reward,
        success=success,
        leaves=table.leaves,
        obs=table.obs,
        start_state=int(grid_map.cells_of(np.asarray(grid_map.start))),
    )


def terrain_task(grid_map: GridMap, cell_costs: np.ndarray, goal_reward: float) -> Task:
    """The grid task on a terrain map, for the paper's agent: `grid_task`'s rewards minus each step's cost, the
    cost of the cell it enters (a bump, or a move off the map, costs nothing, as in `steerable/Terrain-v0`). 4
    moves; the costs are the world's expected ones (its noise averaged out)."""
    task = grid_task(grid_map, goal_reward)
    costs = np.asarray(cell_costs, dtype=np.float64).reshape(-1)
    cells = np.arange(task.num_states)[:, None]
    moved = (task.entered != cells) & ~task.leaves
    step_cost = np.where(moved, costs[np.where(moved, task.entered, 0)], 0.0).astype(np.float32)
    reward = (task.reward - step_cost).astype(np.float32)
    freeze_arrays(step_cost, reward)
    return dataclasses.replace(task, reward=reward, step_cost=step_cost)


def as_task(task: Task | GridMap) -> Task:
    """A grid map means the grid task on it (`steerable/Grid-v0`'s rewards)."""
    return task if isinstance(task, Task) else grid_task(task, GRID.goal_reward)


def keydoor_task(stages: Sequence[object] | None = None) -> Task:
    """The key-door task (`steerable/KeyDoor-v0`), tabulated by stepping the env from every state.

    State groups are ``stage * 2 + has_key``.
    """
    from steerable.envs.keydoor import KeyDoorEnv  # the env imports this module's neighbours

    env = KeyDoorEnv(stages=stages)  # type: ignore[arg-type]
    maps = tuple(s.grid_map for s in env.stages)
    width, num_cells = maps[0].width, maps[0].width * maps[0].height
    groups = 2 * len(maps)
    shape = (groups * num_cells, len(Actions))
    next_state, entered = np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=np.int64)
    reward, success, leaves = np.zeros(shape, dtype=np.float32), np.zeros(shape, bool), np.zeros(shape, bool)
    obs = np.zeros((groups * num_cells, len(env._obs())), dtype=np.float32)
    env.reset()
    for group in range(groups):
        for cell in range(num_cells):
            state = group * num_cells + cell
            stage, has_key, pos = group // 2, bool(group % 2), (cell % width, cell // width)
            env.stage, env.has_key, env.position = stage, has_key, pos
            obs[state] = env._obs()
            for action in Actions:
                env.stage, env.has_key, env.position, env.num_steps = stage, has_key, pos, 0
                _, r, _, _, info = env.step(action)
                next_group = 2 * info["stage"] + int(info["has_key"])
                next_state[state, action] = next_group * num_cells + maps[0].cells_of(np.asarray(info["position"]))
                entered[state, action] = maps[stage].cells_of(np.asarray(maps[stage].step(pos, action)[0]))
                reward[state, action] = r
                success[state, action] = info["is_success"]
                leaves[state, action] = info["left_grid"]
    freeze_arrays(next_state, entered, reward, success, leaves, obs)
    return Task(
        maps=maps,
        group_stage=np.arange(groups, dtype=np.int64) // 2,
        next_state=next_state,
        entered=entered,
        reward=reward,
        success=success,
        leaves=leaves,
        obs=obs,
        start_state=int(maps[0].cells_of(np.asarray(env.stages[0].start))),
    )


class VectorStep(NamedTuple):
    states: np.ndarray
    """(N,) int64: the state each copy reached (before any reset)."""
    entered: np.ndarray
    """(N,) int64: the cell each copy moved to on its stage's map (see `Task.entered`)."""
    rewards: np.ndarray
    """(N,) float32."""
    terminated: np.ndarray
    """(N,) bool: completed the task or left the grid."""
    truncated: np.ndarray
    """(N,) bool: ran out of steps."""
    left_grid: np.ndarray
    """(N,) bool."""
    success: np.ndarray
    """(N,) bool: completed the task."""


class VectorTask:
    """``num_envs`` copies of a `Task`, stepped together; copies that end restart at the start."""

    def __init__(self, task: Task, *, num_envs: int, max_steps: int) -> None:
        self.task = task
        self.num_envs = num_envs
        self.max_steps = max_steps
        self.start_state = task.start_state
        self.states = np.full(num_envs, self.start_state, dtype=np.int64)
        self.num_steps = np.zeros(num_envs, dtype=np.int64)
        # The tables flat, indexed by ``state * actions + action``: one index per step for all of them.
        self.num_actions = task.next_state.shape[1]
        ends = task.success | task.leaves
        self._tables = tuple(
            np.ascontiguousarray(table).ravel()
            for table in (task.next_state, task.entered, task.reward, ends, task.leaves, task.success)
        )

    def reset(self) -> np.ndarray:
        """Put every copy at the start; returns the states."""
        self.states[:] = self.start_state
        self.num_steps[:] = 0
        return self.states.copy()

    def step(self, actions: np.ndarray) -> VectorStep:
        """Move every copy; ended copies are back at the start in ``self.states`` afterwards."""
        at = self.states * self.num_actions + actions
        next_state, entered, reward, terminated, left, success = (table.take(at) for table in self._tables)
        self.num_steps += 1
        truncated = ~terminated & (self.num_steps >= self.max_steps)
        done = terminated | truncated
        out = VectorStep(next_state, entered, reward, terminated, truncated, left, success)
        self.states = np.where(done, self.start_state, next_state)
        self.num_steps[done] = 0
        return out
