"""A map's walls held as its mask (`WallSet`: a set of positions in one byte a cell, what a Moving AI map
costs in memory) and a controller's moves played in compiled code (`play_moves`: `GridMap.step`, exactly)."""

import tracemalloc

import numpy as np
import pytest

from steerable.maps.grid_map import MOVES_8, GridMap
from steerable.maps.wallset import WallSet
from steerable.planning.walk import play_moves


def test_a_wall_set_answers_as_the_frozenset_of_its_positions():
    mask = np.array([[0, 1, 0], [1, 0, 0]], dtype=bool)
    walls, same = WallSet(mask), frozenset({(1, 0), (0, 1)})
    assert walls == same and same == walls and hash(walls) == hash(same) and len(walls) == 2
    assert (1, 0) in walls and (0, 0) not in walls and (5, 5) not in walls and (-1, 0) not in walls
    assert list(walls) == [(1, 0), (0, 1)]  # row by row
    assert walls != frozenset({(1, 0)}) and walls == WallSet(mask.copy()) and walls != WallSet(~mask)
    mask[0, 0] = True
    assert (0, 0) not in walls  # it keeps its own read-only copy


def write_map(path, walls):
    height, width = walls.shape
    rows = ["".join("@" if w else "." for w in row) for row in walls]
    path.write_text(f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n")


def test_a_real_map_costs_about_a_byte_a_cell(tmp_path):
    """1024 x 1024 with 30% walls: the frozenset of its 314,000 walls took about 40 MB, the map now its mask."""
    walls = np.random.default_rng(0).random((1024, 1024)) < 0.3
    write_map(tmp_path / "big.map", walls)
    tracemalloc.start()
    grid_map = GridMap.from_file(tmp_path / "big.map")
    _, peak = tracemalloc.get_traced_memory()
    held, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert isinstance(grid_map.walls, WallSet) and np.array_equal(grid_map.wall_mask, walls)
    assert held < 2 * walls.size, held  # the mask, and little else
    assert peak < 16 * walls.size, peak  # reading it: the text and a byte a cell of codes
    assert grid_map.to_rows()[0] == "".join("#" if w else "." for w in walls[0])


@pytest.mark.parametrize("seed", range(5))
def test_played_moves_are_the_steps_of_the_map(seed):
    rng = np.random.default_rng(seed)
    grid_map = GridMap(9, 7, frozenset(map(tuple, rng.integers(0, [9, 7], size=(20, 2)).tolist())))
    free = grid_map.free_cells
    start = free[int(rng.integers(len(free)))]
    actions = rng.integers(0, len(MOVES_8), size=40)
    stops = [free[int(i)] for i in rng.integers(len(free), size=2)]
    cells, left = play_moves(grid_map.wall_mask, start, actions, stops)
    pos, expected, off = start, [], False
    for action in actions:  # the same moves, one GridMap.step at a time, stopping where play_moves must
        before = pos
        pos, off = grid_map.step(pos, int(action))
        expected.append(pos)
        if off or pos == before or pos in stops:
            break
    assert (cells, left) == (expected, off)
