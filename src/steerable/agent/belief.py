"""What an agent that cannot see the map believes about it, written by its walks (issue 26).

The paper's agent senses its position and where each move took it. A move that took it to another cell says
that cell is free; a move that left it where it stood says the cell the move pointed at is a wall (on a grid a
move is blocked by its target cell alone). That is all a `Belief` holds: the cells stood on, and the walls bumped
into. The rest of the map is unknown, and a planner that steers on the belief takes it for free (the freespace
assumption): `Belief.grid_map` is the map with the sensed walls only, which a map-conditioned run steers on
(`steerable.evaluation.controllers.MapController`), learning each wall it had taken for free when it bumps
into it. Memory: two booleans a cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steerable.envs.maps import MOVES, GridMap, Pos
from steerable.envs.wallset import WallSet
from steerable.errors import InputError


@dataclass(frozen=True)
class Belief:
    """A map as its walks sensed it."""

    visited: np.ndarray
    """(H, W) bool: cells the agent stood on, so known free."""
    sensed_walls: np.ndarray
    """(H, W) bool: cells a move bumped into, so known walls."""

    @classmethod
    def of_walk(cls, width: int, height: int, path: np.ndarray, actions: np.ndarray) -> Belief:
        """The belief written by one walk: ``path`` (N + 1, 2) ``[x, y]`` cells stood on, ``actions`` (N,) the
        moves (`MOVES`) between them; a move whose next cell is its own was a bump. Moves off the map (which end
        the paper's episodes) are not in a walk."""
        path = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        actions = np.asarray(actions, dtype=np.int64).reshape(-1)
        if len(path) != len(actions) + 1:
            raise InputError(f"a walk of {len(actions)} moves has {len(actions) + 1} cells, got {len(path)}")
        off = (path[:, 0] < 0) | (path[:, 0] >= width) | (path[:, 1] < 0) | (path[:, 1] >= height)
        if off.any():
            raise InputError(f"a walk's cell {path[int(np.argmax(off))].tolist()} is off the {width} x {height} map")
        visited = np.zeros((height, width), dtype=bool)
        visited[path[:, 1], path[:, 0]] = True
        sensed = np.zeros((height, width), dtype=bool)
        stayed = (path[1:] == path[:-1]).all(axis=1)
        offsets = np.array(MOVES, dtype=np.int64)
        targets = path[:-1][stayed] + offsets[actions[stayed]]
        inside = (targets[:, 0] >= 0) & (targets[:, 0] < width) & (targets[:, 1] >= 0) & (targets[:, 1] < height)
        sensed[targets[inside, 1], targets[inside, 0]] = True
        if (sensed & visited).any():
            raise InputError("a walk bumped into a cell it also stood on: not a walk on one map")
        return cls(visited, sensed)

    @property
    def known(self) -> np.ndarray:
        """(H, W) bool: cells whose kind the walks sensed."""
        return self.visited | self.sensed_walls

    def grid_map(self, start: Pos | None = None) -> GridMap:
        """The map to steer on: the sensed walls, every other cell free (unknown cells taken for free)."""
        height, width = self.visited.shape
        return GridMap(width, height, WallSet(self.sensed_walls), start, None)

    def explored_map(self) -> GridMap:
        """The cells stood on as the only free ones: the part a known-map route (BFS over what the walks saw)
        can use, and where held-out scenarios "in the explored part" are drawn."""
        height, width = self.visited.shape
        return GridMap(width, height, WallSet(~self.visited), None, None)
