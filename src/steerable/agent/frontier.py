"""The frontier explorer: the classical yardstick for exploring a map one cannot see.

It senses what the paper's agent senses: its position, and where each move took it (another cell, or the same
cell after a bump). Its position comes as the paper's observation does, scaled by the map's size, so it knows
the map's edges and never tries a move off them (the paper's agent learns them by leaving, which ends an
episode; ``edges=False`` makes the explorer learn them so too: back to the start each time). It keeps what it
learned: per cell and move, untried, the cell it led to, or blocked. Its rule: try an untried move where it
stands; when none is left there, walk by BFS over the moves it knows to the nearest known cell that still has
one (Yamauchi's frontier exploration, 1997, on a grid with a sensor of range zero). Moves are reversible on a
grid, so a move from a to b also tells it the reverse move from b to a, as the paper's inverse module does.
It stops when no known cell has an untried move: every cell it can reach is visited.

The env and the explorer are two functions: `_env_step` reads the walls, `_explore` only what `_env_step`
answered. Compiled (numba): a 256 x 256 map is explored in well under a second.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from steerable.agent.belief import BLOCKED as _BLOCKED
from steerable.agent.belief import REVERSE as _REVERSE
from steerable.agent.belief import UNTRIED as _UNTRIED
from steerable.agent.belief import route_into
from steerable.errors import InputError
from steerable.maps.grid_map import MOVES, GridMap, Pos
from steerable.planning.walk import step_on

_DX = np.array([dx for dx, _ in MOVES], dtype=np.int64)
_DY = np.array([dy for _, dy in MOVES], dtype=np.int64)


class Exploration(NamedTuple):
    """A frontier exploration: when each cell was first visited, and the steps it took in all."""

    first_visit: np.ndarray
    """(H, W) int64: the step (moves and bumps counted, from 0 at the start) a cell was first stood on; -1 never."""
    steps: int
    """Moves made, bumps and moves off the map included."""
    resets: int
    """Moves off the map: each ended an episode and put the explorer back at the start."""
    done: bool
    """No known cell has an untried move left (every reachable cell visited), within the step budget."""
    path: np.ndarray | None = None
    """With ``record``: (steps + 1, 2) int64 ``[x, y]``, where it stood before its first move and after each."""
    actions: np.ndarray | None = None
    """With ``record``: (steps,) int64, each move (`MOVES`); one that left it where it stood was a bump."""

    def coverage(self, steps: np.ndarray, reachable: int) -> np.ndarray:
        """The share of ``reachable`` cells visited after each number of ``steps``."""
        return coverage_of(self.first_visit, steps, reachable)


def coverage_of(first_visit: np.ndarray, steps: np.ndarray, reachable: int) -> np.ndarray:
    """The share of ``reachable`` cells visited after each number of ``steps``, from each cell's first-visit
    step (-1 never): a frontier exploration's, or a training run's (`TrainResult.first_visit`)."""
    times = np.sort(first_visit[first_visit >= 0])
    return np.searchsorted(times, np.asarray(steps), side="right") / reachable


@numba.njit(cache=True)
def _env_step(walls: np.ndarray, x: int, y: int, move: int) -> tuple[int, int, bool]:  # pragma: no cover
    """The env's answer to one of the 4 moves (`steerable.planning.walk.step_on`, which is `GridMap.step`): the new
    position, and whether it left the map."""
    return step_on(walls, x, y, _DX[move], _DY[move])


@numba.njit(cache=True)
def _record(walk: np.ndarray, steps: int, x: int, y: int, move: int) -> np.ndarray:  # pragma: no cover
    """Row ``steps`` of the walk (x, y after the move, the move), the array doubled when full."""
    if steps >= len(walk):
        grown = np.empty((2 * len(walk), 3), dtype=np.int64)
        grown[: len(walk)] = walk
        walk = grown
    walk[steps, 0], walk[steps, 1], walk[steps, 2] = x, y, move
    return walk


@numba.njit(cache=True)
def _explore(
    walls: np.ndarray, start_x: int, start_y: int, max_steps: int, edges: bool, record: bool
) -> tuple[np.ndarray, int, int, bool, np.ndarray]:  # pragma: no cover  (compiled)
    height, width = walls.shape
    cells = height * width
    known = np.full((cells, 4), _UNTRIED, dtype=np.int64)  # what the explorer learned: all it decides on
    if edges:  # its position tells it where the map ends
        for x in range(width):
            known[x, 0] = _BLOCKED
            known[(height - 1) * width + x, 1] = _BLOCKED
        for y in range(height):
            known[y * width, 2] = _BLOCKED
            known[y * width + width - 1, 3] = _BLOCKED
    first = np.full(cells, -1, dtype=np.int64)
    seen = np.zeros(cells, dtype=np.int64)  # BFS stamps
    parent = np.empty(cells, dtype=np.int64)
    via = np.empty(cells, dtype=np.int64)
    queue = np.empty(cells, dtype=np.int64)
    route = np.empty(cells, dtype=np.int64)
    x, y = start_x, start_y
    first[y * width + x] = 0
    walk = np.empty((1024 if record else 1, 3), dtype=np.int64)  # row k: where step k left it, and the move
    if record:
        walk = _record(walk, 0, x, y, -1)
    steps = resets = 0
    stamp = 0
    while steps < max_steps:
        stamp += 1
        length = route_into(known, y * width + x, seen, stamp, parent, via, queue, route)
        if length == 0:
            return first, steps, resets, True, walk[: steps + 1]  # nothing left to try
        for i in range(length - 1):  # walk to it: every move is known to lead where it is planned to
            if steps >= max_steps:
                break
            x, y, _ = _env_step(walls, x, y, route[i])
            steps += 1
            if record:
                walk = _record(walk, steps, x, y, route[i])
        if steps >= max_steps:
            break
        cell, move = y * width + x, route[length - 1]  # try the untried move
        nx, ny, left = _env_step(walls, x, y, move)
        steps += 1
        if record:
            walk = _record(walk, steps, nx, ny, move)
        if left:
            known[cell, move] = _BLOCKED
            resets += 1
            x, y = start_x, start_y
        elif nx == x and ny == y:
            known[cell, move] = _BLOCKED
        else:
            there = ny * width + nx
            known[cell, move] = there
            known[there, _REVERSE[move]] = cell
            if first[there] < 0:
                first[there] = steps
            x, y = nx, ny
    return first, steps, resets, False, walk[: steps + 1]


def frontier_explore(
    grid_map: GridMap, start: Pos, *, max_steps: int | None = None, edges: bool = True, record: bool = False
) -> Exploration:
    """Explore ``grid_map`` from ``start`` by the frontier rule (see the module's doc), for at most
    ``max_steps`` moves (default: until nothing is left to try); ``edges``: it knows where the map ends;
    ``record``: keep the walk (`Exploration.path` and ``actions``, 24 bytes a step), which writes a belief
    (`steerable.agent.belief.Belief.of_walk`). A walk that leaves the map jumps back to the start, so
    ``record`` needs ``edges``."""
    if record and not edges:
        raise InputError("frontier_explore: a recorded walk needs edges (a move off the map restarts it)")
    walls = np.ascontiguousarray(grid_map.wall_mask, dtype=bool)
    budget = max_steps if max_steps is not None else 16 * grid_map.width * grid_map.height + 16
    first, steps, resets, done, walk = _explore(
        walls, int(start[0]), int(start[1]), int(budget), bool(edges), bool(record)
    )
    found = Exploration(first.reshape(grid_map.height, grid_map.width), int(steps), int(resets), bool(done))
    if not record:
        return found
    return found._replace(path=walk[:, :2].copy(), actions=walk[1:, 2].copy())
