"""The map-conditioned sub-goal network's pieces: the true move model read off the walls, and value iteration
over it, which is BFS."""

import numpy as np
import torch

from steerable.envs.distances import distance_field
from steerable.envs.generate import family_map
from steerable.envs.maps import GridMap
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
