"""The environments of steerable (registered with Gymnasium by ``import steerable``).

The env classes are loaded on first use, with Gymnasium: steering and evaluating read maps and planners
(`steerable.maps`, `steerable.planning`), and never an env.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from steerable.envs.registry import ENVS, GRID, default_map, register_envs

if TYPE_CHECKING:
    from steerable.envs.goal_grid import GoalGridEnv
    from steerable.envs.grid import GridEnv

_ENV_CLASSES = {"GoalGridEnv": "steerable.envs.goal_grid", "GridEnv": "steerable.envs.grid"}

__all__ = ["ENVS", "GRID", "GoalGridEnv", "GridEnv", "default_map", "register_envs"]


def __getattr__(name: str) -> Any:
    if name not in _ENV_CLASSES:
        raise AttributeError(f"module 'steerable.envs' has no attribute {name!r}")
    return getattr(importlib.import_module(_ENV_CLASSES[name]), name)
