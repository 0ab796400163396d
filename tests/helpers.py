"""Helpers that tests in several folders import: where the Moving AI maps are, a walled map worked by hand,
connectivity, every real move of a map, and the web API's one-line errors. Fixtures live in `tests/conftest.py`."""

import os
from pathlib import Path

import numpy as np
import pytest

from steerable.maps.grid_map import GridMap
from steerable.maps.movingai import MAPS_ENV
from steerable.planning.bfs import UNREACHABLE, distance_field

MOVINGAI = Path(os.environ[MAPS_ENV]) if os.environ.get(MAPS_ENV) else None
"""The Moving AI benchmark's maps and scenario files, where `MAPS_ENV` names their folder (`.ci/run` sets it)."""
NO_MOVINGAI = f"set {MAPS_ENV} to the folder of the Moving AI benchmark's .map and .scen files"
needs_movingai = pytest.mark.skipif(MOVINGAI is None or not MOVINGAI.is_dir(), reason=NO_MOVINGAI)


def movingai(name: str) -> Path:
    """A file of the benchmark's folder (in a test marked `needs_movingai`)."""
    assert MOVINGAI is not None, NO_MOVINGAI
    return MOVINGAI / name


# S at (0, 0); the wall column x = 2 has one gap at y = 3.
WALLED = GridMap.from_rows(
    [
        "S.#..",
        "..#..",
        "..#..",
        ".....",
        "..#.G",
    ]
)

REVERSE = (1, 0, 3, 2)
"""The action that undoes each action: up and down, left and right."""


def connected(grid_map: GridMap) -> bool:
    """Whether every free cell is reachable from the first."""
    field = distance_field(grid_map, grid_map.free_cells[0])
    return all(field[y, x] != UNREACHABLE for x, y in grid_map.free_cells)


def all_moves(grid_map: GridMap) -> np.ndarray:
    """Every real move of ``grid_map``, (N, 5) ``x, y, action, x', y'``: each free cell and action that changes
    the position (no bump into a wall, no step off the grid)."""
    rows = []
    for x, y in grid_map.free_cells:
        for action in range(4):
            (nx, ny), _ = grid_map.step((x, y), action)
            if (nx, ny) != (x, y):
                rows.append((x, y, action, nx, ny))
    return np.array(rows, dtype=np.int64)


def one_line_error(response, status: int) -> str:
    """The web API's refusal: ``status``, and a JSON ``error`` of one line with no traceback; returns it."""
    assert response.status_code == status, response.text
    message = response.json()["error"]
    assert message and "\n" not in message and "Traceback" not in message
    return message
