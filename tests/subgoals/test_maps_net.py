"""The map-conditioned sub-goal network's pieces: the true move model read off the walls, and value iteration
over it, which is BFS."""

import numpy as np
import torch

from steerable.maps.generate import family_map
from steerable.maps.grid_map import GridMap
from steerable.planning.bfs import distance_field
from steerable.subgoals.maps_net import MapsSubgoalNet, true_moves


def test_the_true_move_model_leaves_every_cell_but_into_a_wall():
    grid_map = GridMap.from_rows([".#.", "..."])
    moves = true_moves(torch.from_numpy(grid_map.wall_mask[None]))
    assert moves.shape == (1, 4, 2, 3)
    # by hand, per action (up, down, left, right) and cell (rows y = 0, 1); off the map counts as leaving
    assert moves[0].int().tolist() == [
        [[1, 1, 1], [1, 0, 1]],  # up from (1, 1) runs into the wall
        [[1, 1, 1], [1, 1, 1]],
        [[1, 1, 0], [1, 1, 1]],  # left from (2, 0)
        [[0, 1, 1], [1, 1, 1]],  # right from (0, 0)
    ]


def test_planning_with_the_true_move_model_is_bfs():
    grid_map = family_map("maze-loops", 16, 16, 1, stream="heldout")
    walls = torch.from_numpy(grid_map.wall_mask[None])
    net = MapsSubgoalNet()
    logits = torch.where(true_moves(walls), 10.0, -10.0)
    net.move_logits = lambda _walls: logits  # type: ignore[method-assign]
    goal = grid_map.free_cells[-1]
    values, _, _ = net.plan(walls, torch.tensor([goal]))
    bfs = distance_field(grid_map, goal)
    free = ~grid_map.wall_mask
    assert np.array_equal(-values[0].numpy()[free], bfs[free].astype(np.float32))


def test_the_true_eight_move_model_forbids_cutting_corners():
    import torch

    from steerable.subgoals.maps_net import true_moves

    walls = torch.tensor([[[0, 0, 0], [0, 1, 0], [0, 0, 0]]], dtype=torch.bool)  # one wall in the middle
    leaves = true_moves(walls, 8)[0]
    up_left, up_right, down_left, down_right = 4, 5, 6, 7
    assert not leaves[down_right, 0, 0] and not leaves[down_left, 0, 2]  # into the wall's corners: cut
    assert not leaves[down_right, 0, 1] and not leaves[up_left, 2, 2]  # beside the wall: cut
    assert leaves[up_left, 0, 0] and leaves[up_right, 0, 2]  # off the map: leaves (the run ends)
    assert not leaves[down_right, 1, 0]  # [0, 1] to [1, 2]: the wall beside it
    assert not leaves[up_right, 2, 0] and leaves[down_right, 2, 0]  # [0, 2]: into the wall; off the map
    assert (true_moves(walls, 8)[:, :4] == true_moves(walls, 4)).all()  # the straight four as before
