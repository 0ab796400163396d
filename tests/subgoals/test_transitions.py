"""D_s as transitions (the map-conditioned method): hindsight returns counted to the first arrival, the paper's
shaping, reversed moves named by the inverse module, and the count of reverses the map contradicts."""

import numpy as np

from steerable.maps.grid_map import Actions, GridMap
from steerable.subgoals.transitions import hindsight_returns, reversed_moves, shaped_returns, wrong_reverse_moves
from tests.helpers import REVERSE

R, L, D, U = Actions.RIGHT, Actions.LEFT, Actions.DOWN, Actions.UP

# A 4-step walk along a row: (0,0) -> (1,0) -> (2,0) -> (1,0) -> (2,0).
WALK = np.array([[0, 0, R, 1, 0], [1, 0, R, 2, 0], [2, 0, L, 1, 0], [1, 0, R, 2, 0]])


def test_hindsight_returns_are_minus_the_steps_to_the_first_arrival():
    # By hand, for each step t and each later position p_u (u > t) that is not p_t, R = -(first arrival - t):
    #   t = 0 at (0,0): g = (1,0) first at 1, R = -1; g = (2,0) first at 2, R = -2
    #   t = 1 at (1,0): g = (2,0) first at 2 (p_4 too, but first at 2), R = -1; p_3 = (1,0) is where it stands
    #   t = 2 at (2,0): g = (1,0) first at 3, R = -1; p_4 = (2,0) is where it stands
    #   t = 3 at (1,0): g = (2,0) at 4, R = -1
    expected = {(0, 0, R, 1, 0, -1), (0, 0, R, 2, 0, -2), (1, 0, R, 2, 0, -1), (2, 0, L, 1, 0, -1)}
    samples = hindsight_returns(WALK, np.random.default_rng(0), per_step=40)
    assert samples.shape[1] == 6 and samples.dtype == np.int64
    assert {tuple(int(v) for v in row) for row in samples} == expected  # 40 draws a step: every one appears
    # each step draws per_step goals and drops those where it already stands: t = 0 and t = 3 keep all 40,
    # t = 2 (goals p_3, p_4) drops about half, t = 1 (p_2, p_3, p_4) about a third
    starts = samples[:, :3].tolist()
    assert starts.count([0, 0, R]) == 40 and 0 < starts.count([2, 0, L]) < 40
    assert 40 < starts.count([1, 0, R]) < 80 and len(samples) == sum(
        map(starts.count, ([0, 0, R], [1, 0, R], [2, 0, L]))
    )


def test_hindsight_returns_of_an_empty_walk_and_a_one_step_walk():
    assert hindsight_returns(np.zeros((0, 5), np.int64), np.random.default_rng(0), 4).shape == (0, 6)
    one = hindsight_returns(WALK[:1], np.random.default_rng(0), 3)
    assert one.tolist() == [[0, 0, R, 1, 0, -1]] * 3  # the only later position, three times


def test_shaping_charges_each_step_beyond_the_shortest_path():
    grid_map = GridMap.from_rows(["...", "...", "..."])
    samples = np.array([[0, 0, 3, 2, 0, -2], [0, 0, 1, 2, 0, -6]])  # a shortest walk of 2, a detour of 6
    assert shaped_returns(samples, grid_map)[:, 5].tolist() == [-2, -10]


def test_shaping_counts_distance_around_a_wall():
    grid_map = GridMap.from_rows([".#.", "...", "..."])
    # (0,0) to (2,0): around the wall, 4 steps; a walk of 4 keeps R = -4, one of 7 is charged 3 more
    samples = np.array([[0, 0, D, 2, 0, -4], [0, 0, D, 2, 0, -7]])
    shaped = shaped_returns(samples, grid_map)
    assert shaped[:, 5].tolist() == [-4, -10] and (shaped[:, :5] == samples[:, :5]).all()
    assert shaped_returns(np.zeros((0, 6), np.int64), grid_map).shape == (0, 6)


def test_reversed_moves_swap_the_cells_and_take_the_inverse_modules_action(cross_map_inverse):
    grid_map, moves, inverse = cross_map_inverse
    back = reversed_moves(moves, inverse)
    assert (back[:, :2] == moves[:, 3:5]).all() and (back[:, 3:5] == moves[:, :2]).all()
    assert (back[:, 2] == inverse.predict(moves[:, 3:5], moves[:, :2])).all()
    right = back[:, 2] == np.array(REVERSE)[moves[:, 2]]
    assert right.mean() >= 0.95
    assert wrong_reverse_moves(back, grid_map) == (~right).sum()  # the map contradicts exactly the wrong ones
    assert reversed_moves(moves[:0], inverse).shape == (0, 5)


def test_wrong_reverse_moves_counts_what_the_map_contradicts():
    grid_map = GridMap.from_rows([".#.", "..."])
    rows = [
        [0, 1, U, 0, 0],  # right: up from (0,1) is (0,0)
        [1, 1, U, 1, 0],  # wrong: (1,0) is a wall, up from (1,1) stays put
        [2, 1, L, 1, 1],  # right
        [0, 1, R, 0, 0],  # wrong: right from (0,1) is (1,1)
        [2, 0, U, 2, -1],  # wrong: up from (2,0) leaves the map and stays put
    ]
    assert wrong_reverse_moves(np.array(rows), grid_map) == 3
    assert wrong_reverse_moves(np.array(rows)[[0, 2]], grid_map) == 0
