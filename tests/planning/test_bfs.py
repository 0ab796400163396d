"""BFS: distances worked by hand, tie-breaks, unreachable cells, and the all-sources table against one source."""

import itertools
import random

import pytest

from steerable.envs import default_map
from steerable.errors import InputError
from steerable.maps.grid_map import GridMap
from steerable.planning.bfs import (
    UNREACHABLE,
    all_pairs_distances,
    distance,
    distance_field,
    next_action,
    shortest_path,
)
from tests.helpers import WALLED

# WALLED: S at (0, 0); the wall column x = 2 has one gap at y = 3.


def test_open_grid_distances_are_manhattan():
    grid_map = default_map()
    rng = random.Random(0)
    for _ in range(50):
        a = (rng.randrange(20), rng.randrange(20))
        b = (rng.randrange(20), rng.randrange(20))
        assert distance(grid_map, a, b) == abs(a[0] - b[0]) + abs(a[1] - b[1])


def test_walled_distances_worked_by_hand():
    # Around the wall through the gap at (2, 3).
    assert distance_field(WALLED, (0, 0)).tolist() == [
        [0, 1, -1, 9, 10],
        [1, 2, -1, 8, 9],
        [2, 3, -1, 7, 8],
        [3, 4, 5, 6, 7],
        [4, 5, -1, 7, 8],
    ]
    # Symmetric: the distance from every cell to a source is the field of that source.
    assert distance(WALLED, (4, 0), (0, 0)) == distance(WALLED, (0, 0), (4, 0)) == 10


def test_island_is_unreachable():
    grid_map = GridMap.from_rows(["S.#.", "..#.", "###."])
    assert distance(grid_map, (0, 0), (3, 0)) == UNREACHABLE
    with pytest.raises(InputError, match="cannot be reached"):
        next_action(grid_map, (0, 0), (3, 0))


def test_shortest_path_is_valid_and_tie_break_prefers_up_then_down_then_left():
    path = shortest_path(WALLED, (0, 0), (4, 4))
    assert len(path) - 1 == distance(WALLED, (0, 0), (4, 4)) == 8
    for a, b in itertools.pairwise(path):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 and b not in WALLED.walls
    # From (5, 5) to (3, 3) both up and left shorten the path: up wins.
    assert next_action(default_map(), (5, 5), (3, 3)) == 0
    assert next_action(default_map(), (5, 5), (3, 7)) == 1
    assert next_action(default_map(), (5, 5), (3, 5)) == 2
    assert next_action(default_map(), (5, 5), (9, 5)) == 3


@pytest.mark.parametrize("grid_map", [WALLED, GridMap.from_rows(["..#..", "..#..", "##.##", "..#..", "....."])])
def test_all_pairs_distances_are_each_sources_bfs(grid_map):
    """The all-sources BFS (one level per step for every source at once) against the one-source BFS, on maps
    with walls and with cells no path reaches; wall cells are unreachable as sources and as targets."""
    table = all_pairs_distances(grid_map)
    width = grid_map.width
    for y in range(grid_map.height):
        for x in range(width):
            row = table[y * width + x]
            if (x, y) in grid_map.walls:
                assert (row == UNREACHABLE).all()
            else:
                assert row.tolist() == distance_field(grid_map, (x, y)).ravel().tolist()
    assert (table == UNREACHABLE).any() and table.max() > 4


@pytest.mark.parametrize(
    "grid_map",
    [WALLED, GridMap.from_rows(["..#..", "..#..", "##.##", "..#..", "....."]), GridMap.from_rows(["#"]), default_map()],
)
def test_the_longest_shortest_path_is_the_all_pairs_tables_largest(grid_map):
    from steerable.planning.bfs import longest_shortest_path

    assert longest_shortest_path(grid_map) == max(0, int(all_pairs_distances(grid_map).max()))
