"""The environments of steerable (registered with Gymnasium on ``import steerable``)."""

from steerable.envs.goal_grid import GoalGridEnv
from steerable.envs.grid import GridEnv
from steerable.envs.maps import Actions, GridMap, Pos
from steerable.envs.registry import ENVS, GRID, default_map, register_envs

__all__ = ["ENVS", "GRID", "Actions", "GoalGridEnv", "GridEnv", "GridMap", "Pos", "default_map", "register_envs"]
