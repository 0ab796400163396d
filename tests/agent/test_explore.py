"""The novelty walker: its moves are the map's own, one chain, counted in its visits, and it covers a room."""

import numpy as np
import pytest

from steerable.agent.explore import novelty_walk
from steerable.maps.generate import family_map
from steerable.maps.grid_map import GridMap


def test_the_explorer_remembers_only_what_it_saw_and_covers_most_of_a_room():
    grid_map = family_map("rooms", 12, 12, 2, stream="heldout")
    walk = novelty_walk(grid_map, 4 * len(grid_map.free_cells), np.random.default_rng(0), 0.1)
    for x, y, a, nx, ny in walk.rows[:50]:
        assert grid_map.step((int(x), int(y)), int(a))[0] == (int(nx), int(ny))
    assert (walk.visits > 0).sum() >= 0.8 * len(grid_map.free_cells)


@pytest.mark.parametrize("epsilon", [0.0, 1.0])
def test_the_walk_is_one_chain_of_real_moves_and_its_visits_count_every_arrival(epsilon):
    grid_map = GridMap.from_rows(["..#", "...", "#.."])
    walk = novelty_walk(grid_map, 30, np.random.default_rng(1), epsilon)
    assert walk.rows.shape == (30, 5) and walk.off.shape == (30,)
    assert (walk.rows[1:, :2] == walk.rows[:-1, 3:5]).all()  # each move starts where the last one ended
    for (x, y, a, nx, ny), off in zip(walk.rows.tolist(), walk.off.tolist(), strict=True):
        assert grid_map.step((x, y), a) == ((nx, ny), off)
    assert walk.visits.sum() == 30 + 1  # the start and every arrival, staying put included
    assert (walk.visits[grid_map.wall_mask] == 0).all()


def test_without_random_moves_it_tries_each_cells_untried_moves_first():
    # An untried move scores 0 and a tried one at least 1 (a visited cell's count, or high if it stayed put),
    # so from each cell the first four moves are the four actions, each once.
    grid_map = GridMap.from_rows(["...", ".#.", "..."])
    walk = novelty_walk(grid_map, 60, np.random.default_rng(2), 0.0)
    taken: dict[tuple[int, int], list[int]] = {}
    for x, y, a, _, _ in walk.rows.tolist():
        taken.setdefault((x, y), []).append(a)
    assert set(taken) == set(grid_map.free_cells)
    for actions in taken.values():
        first = actions[:4]
        assert len(set(first)) == len(first)
