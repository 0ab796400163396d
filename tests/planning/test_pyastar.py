"""pyastar2d behind a planner's signature answers what our A* answers with 4 moves, and inf where no path is."""

import numpy as np

from steerable.maps.generate import generate_map
from steerable.maps.grid_map import GridMap
from steerable.planning.astar import astar_path
from steerable.planning.pyastar import pyastar_planner


def test_pyastar_planner_matches_our_astar_with_4_moves():
    grid_map = generate_map("maze", 15, 11, seed=3, loops=0.3)
    plan = pyastar_planner(grid_map)
    cells = grid_map.free_cells
    rng = np.random.default_rng(0)
    for a, b in rng.integers(len(cells), size=(40, 2)):
        start, goal = cells[a], cells[b]
        assert plan(start, goal) == astar_path(~grid_map.wall_mask, start, goal, moves=4).cost


def test_pyastar_planner_says_inf_without_a_path():
    grid_map = GridMap.from_rows(["..#..", "..#..", "..#.."])
    assert plan_cost(grid_map, (0, 0), (4, 2)) == float("inf")
    assert plan_cost(grid_map, (0, 0), (1, 2)) == 3.0


def plan_cost(grid_map: GridMap, start: tuple[int, int], goal: tuple[int, int]) -> float:
    return pyastar_planner(grid_map)(start, goal)
