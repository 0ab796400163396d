"""steerable: train a path-planning agent once, then steer it through any waypoints you choose."""

from steerable.envs import register_envs

__version__ = "0.1.0"

register_envs()
