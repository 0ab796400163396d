import itertools
import random

import pytest

from steerable.envs import default_map
from steerable.errors import InputError
from steerable.evaluation.planning import Order, nearest_order, optimal_order, schedule, tour_steps
from steerable.maps.grid_map import GridMap
from tests.helpers import WALLED


def test_nearest_order_hand_worked():
    grid_map = default_map()
    # From (0, 0): (2, 0) is 2 away, then (2, 5) is 5 from it, (9, 9) last.
    assert nearest_order(grid_map, (0, 0), [(9, 9), (2, 5), (2, 0)]) == [2, 1, 0]


def test_nearest_order_ties_go_to_the_sub_goal_listed_first():
    grid_map = default_map()
    # (10, 7) and (7, 10) are both 3 from (10, 10): listed first wins, in either listing.
    assert nearest_order(grid_map, (10, 10), [(10, 7), (7, 10)]) == [0, 1]
    assert nearest_order(grid_map, (10, 10), [(7, 10), (10, 7)]) == [0, 1]
    # After a tie is taken, distances are measured from the new position.
    assert nearest_order(grid_map, (10, 10), [(13, 10), (10, 13), (10, 16)]) == [0, 1, 2]


def test_nearest_order_uses_bfs_not_manhattan():
    # (3, 0) is 3 away by Manhattan but 9 around the wall; (0, 3) is 3 away either way.
    assert nearest_order(WALLED, (0, 0), [(3, 0), (0, 3)]) == [1, 0]


def _brute_force(grid_map, start, subgoals, target):
    best = None
    for perm in itertools.permutations(range(len(subgoals))):
        cost = tour_steps(grid_map, start, [subgoals[i] for i in perm], target)
        if best is None or (cost, list(perm)) < best:
            best = (cost, list(perm))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_optimal_order_matches_brute_force_including_tie_break(seed):
    rng = random.Random(seed)
    grid_map = WALLED if seed % 2 else GridMap.open(7, 7)
    cells = grid_map.free_cells
    subgoals = [rng.choice(cells) for _ in range(rng.randrange(1, 6))]
    start, target = rng.choice(cells), rng.choice(cells)
    order = optimal_order(grid_map, start, subgoals, target)
    cost, perm = _brute_force(grid_map, start, subgoals, target)
    assert order == perm
    assert tour_steps(grid_map, start, [subgoals[i] for i in order], target) == cost


def test_optimal_is_never_longer_than_nearest():
    grid_map = default_map()
    start, target = (0, 0), (0, 0)
    subgoals = [(10, 0), (19, 19), (11, 0), (0, 19)]
    near = [subgoals[i] for i in nearest_order(grid_map, start, subgoals)]
    best = [subgoals[i] for i in optimal_order(grid_map, start, subgoals, target)]
    assert tour_steps(grid_map, start, best, target) <= tour_steps(grid_map, start, near, target)


def test_schedule_dispatches_every_order():
    grid_map = default_map()
    subgoals = [(9, 9), (1, 0)]
    assert schedule(Order.GIVEN, grid_map, (0, 0), subgoals, (0, 0)) == [0, 1]
    assert schedule(Order.NEAREST, grid_map, (0, 0), subgoals, (0, 0)) == [1, 0]
    assert schedule(Order.OPTIMAL, grid_map, (0, 0), subgoals, (0, 0)) == [0, 1]


def test_optimal_refuses_too_many_subgoals():
    with pytest.raises(InputError, match="at most"):
        optimal_order(default_map(), (0, 0), [(i, 1) for i in range(13)], (0, 0))
