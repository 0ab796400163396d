"""What an agent that cannot see the map believes about it, written by its walks.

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

import numba
import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import MOVES, GridMap, Pos
from steerable.maps.wallset import WallSet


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

    @classmethod
    def of_transitions(cls, width: int, height: int, known: np.ndarray, start: Pos) -> Belief:
        """The belief of a transitions table (cells, 4) that `remember` wrote (a grid's cells numbered
        ``y * width + x``): the start and every cell a move led to, stood on; the cell each blocked move pointed
        at, a wall (a move off the map points at no cell)."""
        cells = np.arange(width * height)
        visited = np.zeros(width * height, dtype=bool)
        visited[known[known >= 0]] = True
        visited[start[1] * width + start[0]] = True
        sensed = np.zeros((height, width), dtype=bool)
        for action, (dx, dy) in enumerate(MOVES):
            x, y = cells % width + dx, cells // width + dy
            inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
            bumped = (known[:, action] == BLOCKED) & inside & visited
            sensed[y[bumped], x[bumped]] = True
        return cls(visited.reshape(height, width), sensed)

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


UNTRIED, BLOCKED, ENDED = -1, -2, -3
"""A transitions table's entries (`route_into`): a move not tried yet, and one that went nowhere (a
bump, or off the map); else the state it led to. ``ENDED`` fills the row of a state where the episode ends
(the goal, key-door's last door): no walk ever acts from it, so its moves are neither to try nor to take."""


REVERSE = np.array([1, 0, 3, 2], dtype=np.int64)
"""The move back of each of `MOVES`: up and down, left and right."""


def remember(
    known: np.ndarray,
    states: np.ndarray,
    actions: np.ndarray,
    entered: np.ndarray,
    stayed: np.ndarray,
    reversible: np.ndarray | bool = True,
) -> None:
    """Write moves into the transitions table ``known`` (S, A) of a task's states: from ``states`` by ``actions``
    into ``entered``, or `BLOCKED` where ``stayed`` (a bump, or a move off the map). A move that went somewhere
    also tells the move back (moves on a grid reverse, what the paper's inverse module learns), so that is
    written too where ``reversible``: on key-door only a move within one state group (stage and key), since
    taking the key or passing a door is not undone by stepping back."""
    known[states, actions] = np.where(stayed, BLOCKED, entered)
    moved = ~stayed & reversible
    known[entered[moved], REVERSE[actions[moved]]] = states[moved]


@numba.njit(cache=True)
def route_into(
    known: np.ndarray,
    start: int,
    seen: np.ndarray,
    stamp: int,
    parent: np.ndarray,
    via: np.ndarray,
    queue: np.ndarray,
    route: np.ndarray,
) -> int:  # pragma: no cover  (compiled)
    """The frontier rule's next route, written into ``route``: the moves from ``start`` to the nearest state (by
    moves known to lead there, in BFS order) that has a move not tried yet, and that move last. Returns its
    length, 0 when no state it can reach has one. ``seen`` (S,) holds BFS stamps, below ``stamp`` for a state
    not reached in this search; ``parent``, ``via``, ``queue`` and ``route`` are (S,) workspaces."""
    num_actions = known.shape[1]
    seen[start] = stamp
    queue[0], head, tail = start, 0, 1
    while head < tail:
        state = queue[head]
        head += 1
        for action in range(num_actions):
            if known[state, action] == UNTRIED:  # the nearest state with a move not tried: go there, try it
                length = 0
                s = state
                while s != start:
                    length += 1
                    s = parent[s]
                route[length] = action
                s = state
                for i in range(length - 1, -1, -1):
                    route[i] = via[s]
                    s = parent[s]
                return length + 1
        for action in range(num_actions):
            nxt = known[state, action]
            if nxt >= 0 and seen[nxt] != stamp:
                seen[nxt], parent[nxt], via[nxt] = stamp, state, action
                queue[tail] = nxt
                tail += 1
    return 0


class FrontierRoutes:
    """`route_into` for the copies of a rollout, on workspaces of ``num_states`` kept between routes."""

    def __init__(self, num_states: int) -> None:
        self.seen = np.zeros(num_states, dtype=np.int64)
        self.parent = np.empty(num_states, dtype=np.int64)
        self.via = np.empty(num_states, dtype=np.int64)
        self.queue = np.empty(num_states, dtype=np.int64)
        self.route = np.empty(num_states, dtype=np.int64)
        self.stamp = 0

    def route_to_frontier(self, known: np.ndarray, state: int) -> list[int]:
        """The moves from ``state`` to the nearest state with a move not tried yet, and that move last (the
        frontier explorer's rule, `steerable.agent.frontier`, on a transitions table ``known`` (S, A) of what
        the agent's own moves told it); empty when no state it can reach has one."""
        self.stamp += 1
        length = route_into(known, int(state), self.seen, self.stamp, self.parent, self.via, self.queue, self.route)
        return self.route[:length].tolist()
