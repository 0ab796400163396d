"""The frontier explorer, the yardstick for exploring a map one cannot see: it visits every cell its start
joins and no other, in few steps, decides only on what its moves told it, and gives the same walk each time."""

import numpy as np

from steerable.agent.frontier import frontier_explore
from steerable.maps.generate import generate_map
from steerable.maps.grid_map import GridMap
from steerable.planning.bfs import regions


def test_it_visits_every_cell_its_start_joins_and_stops():
    grid_map = generate_map("maze", 31, 31, 3, loops=0.2)
    start = grid_map.free_cells[0]
    found = frontier_explore(grid_map, start)
    labels, _ = regions(grid_map)
    joined = labels == labels[start[1], start[0]]
    assert found.done and ((found.first_visit >= 0) == joined).all()
    cells = int(joined.sum())
    assert found.steps <= 6 * cells  # each move tried once (its reverse known), plus the walks between
    assert found.coverage(np.array([0, found.steps]), cells).tolist() == [1 / cells, 1.0]


def test_a_pocket_is_never_entered_and_a_move_off_the_map_starts_again():
    grid_map = GridMap.from_rows(["..#..", "..#..", "..#.."])
    found = frontier_explore(grid_map, (0, 0))
    assert found.done and (found.first_visit[:, 3:] == -1).all() and (found.first_visit[:, :2] >= 0).all()
    assert found.resets == 0  # it knows the edges
    learning = frontier_explore(grid_map, (0, 0), edges=False)
    assert learning.done and (learning.first_visit >= 0).sum() == 6
    assert learning.resets == 2 + 3 + 2  # up from the top row, left from the first column, down from the bottom
    assert learning.steps > found.steps
    assert found.steps == frontier_explore(grid_map, (0, 0)).steps  # the same walk each time


def test_it_decides_on_what_it_sensed_not_on_the_walls():
    """Walls where it never went change nothing of its walk before it gets there."""
    grid_map = generate_map("rooms", 24, 24, 1)
    start = grid_map.free_cells[0]
    early = frontier_explore(grid_map, start, max_steps=60)
    unseen = [c for c in grid_map.free_cells if early.first_visit[c[1], c[0]] < 0]
    far = max(unseen, key=lambda c: abs(c[0] - start[0]) + abs(c[1] - start[1]))
    walled = GridMap(grid_map.width, grid_map.height, grid_map.walls | {far})
    assert (frontier_explore(walled, start, max_steps=60).first_visit == early.first_visit).all()
