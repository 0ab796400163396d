"""The "paths" sub-goal objective: the walks' graph (bumps kept, reversed walks cut where the env disagrees), its
shortest-path labels, and learning to steer through a door on a small walled map where the paper's SIL fails."""

import numpy as np
import pytest

from steerable.agent.networks import InverseModule, SubgoalCellNet
from steerable.config import TrainConfig
from steerable.evaluation.diagnostics import diagnose
from steerable.maps.grid_map import GridMap, tabulate
from steerable.methods.paper.train import train
from steerable.planning.bfs import all_pairs_distances
from steerable.subgoals.paths import (
    UNREACHED,
    PathsSubgoalLearner,
    assume_free,
    graph_distances,
    shortest_labels,
    walk_graph,
)
from steerable.subgoals.walks import Trajectory

WALL = GridMap.from_rows(["S.#.", "....", "...G"])
# Two rooms joined by one door at (3, 2): the straight line is wrong across the wall.
ROOMS = GridMap.from_rows(["...#...", "...#...", ".......", "...#...", "S..#..G"])


class _Inverse:
    """An inverse module that names the move between two cells exactly (or always ``fixed``)."""

    def __init__(self, grid_map, fixed=None):
        self.next_cell, self.fixed = tabulate(grid_map).next_cell, fixed

    def predict(self, here, there):
        if self.fixed is not None:
            return np.full(len(here), self.fixed)
        return np.array([int(np.flatnonzero(self.next_cell[h] == t)[0]) for h, t in zip(here, there, strict=True)])


def _learner(grid_map, inverse=None, **changes):
    config = TrainConfig(subgoal_hidden=16, subgoal_batch=8, **changes)
    net = SubgoalCellNet(grid_map.width, grid_map.height, 16)
    learner = PathsSubgoalLearner(net, config, grid_map, InverseModule(2, 8), np.random.default_rng(0))
    learner.inverse_view = inverse or _Inverse(grid_map)
    return learner


# right, right (into the wall at (2, 0): a bump), down
WALK = Trajectory(np.array([[0, 0], [1, 0], [1, 0], [1, 1]]), np.array([3, 3, 1]), left_grid=False)


def test_forward_walks_keep_their_bumps_and_reversed_ones_undo_each_move():
    learner = _learner(WALL)
    learner.add_walks([WALK])
    (forward, backward) = learner.moves
    assert forward[0].tolist() == [0, 1, 1] and forward[1].tolist() == [3, 3, 1] and forward[2].tolist() == [1, 1, 5]
    assert backward[0].tolist() == [5, 1, 1] and backward[2].tolist() == [1, 1, 0]
    assert backward[1].tolist() == [0, 3, 2], "up, the bump as it was, left"
    assert learner.stats["reverse_steps"] == 2 and learner.stats["wrong_reverse"] == 0
    assert len(learner) == 6


def test_a_reversed_walk_is_cut_at_its_first_step_the_env_contradicts():
    learner = _learner(WALL, inverse=_Inverse(WALL, fixed=0))  # always "up": right for (1, 1) -> (1, 0) only
    learner.add_walks([WALK])
    assert learner.moves[1][0].tolist() == [5, 1], "up is right, the bump stays, then 'up' for a left move"
    assert learner.stats["wrong_reverse"] == 1


def test_graph_distances_equal_bfs_where_the_walks_made_every_move():
    table = tabulate(ROOMS)
    cells = np.repeat(np.arange(len(table.next_cell)), 4)
    actions = np.tile(np.arange(4), len(table.next_cell))
    free = np.array([ROOMS.cells_of(np.array([p]))[0] for p in ROOMS.free_cells])
    keep = np.isin(cells, free)
    moves = walk_graph(cells[keep], actions[keep], table.next_cell[cells[keep], actions[keep]], len(table.next_cell))
    ours, bfs = graph_distances(moves)[np.ix_(free, free)], all_pairs_distances(ROOMS)[np.ix_(free, free)]
    assert (ours == bfs).all()


def test_labels_join_two_walks_and_name_only_moves_the_walks_made():
    # two walks on a 1 x 4 corridor, 0 -> 1 -> 2 and 2 -> 3: the graph goes 0 to 3, no walk does
    moves = walk_graph(np.array([0, 1, 2]), np.array([3, 3, 3]), np.array([1, 2, 3]), 4)
    distances = graph_distances(moves)
    assert distances[0, 3] == 3 and distances[3, 0] == UNREACHED, "no walk moved left"
    cells, goals, labels = shortest_labels(moves, distances)
    pairs = {(int(c), int(g)): labels[k].tolist() for k, (c, g) in enumerate(zip(cells, goals, strict=True))}
    assert pairs[(0, 3)] == [False, False, False, True] and (3, 0) not in pairs and len(pairs) == 6


def test_unknown_moves_are_assumed_free_but_not_off_the_grid_or_into_a_bumped_wall():
    # the walk's moves on WALL (4 x 3): right to cell 1, a bump against the wall at cell 2, down to cell 5
    moves = walk_graph(np.array([0, 1, 1]), np.array([3, 3, 1]), np.array([1, 1, 5]), 12)
    free = assume_free(moves, 4, 3)
    assert free[1, 3] == 1, "the bump stays a bump"
    assert free[6, 0] == -1 and free[3, 2] == -1, "into the bumped wall (cell 2) from below or beside: no move"
    assert (free[2] == -1).all(), "nothing leaves a known wall"
    assert free[0, 0] == -1 and free[0, 2] == -1, "off the grid"
    assert free[4, 3] == 5 and free[11, 0] == 7, "moves no walk made go where they point"
    assert graph_distances(free)[0, 11] == 5, "the far corner, never visited, is 5 moves away"


def test_updates_learn_the_labels_and_coverage_names_the_labelled_pairs():
    learner = _learner(WALL, subgoal_updates_after=5, paths_assume_free=False)
    learner.add_walks([WALK])
    losses = [learner.update()["losses/subgoal_paths"] for _ in range(5)]
    assert all(np.isfinite(losses)) and learner.stats["subgoal_updates"] == 5 and learner.stats["labelled_pairs"] == 6
    flags = learner.pair_coverage()[0]
    assert flags[0, 5] and flags[5, 0] and not flags[0, 3], "pairs the graph joins, nothing it never reached"
    free = _learner(WALL, paths_assume_free=True)
    free.add_walks([WALK])
    assert free.labels()["labels"].shape == (11 * 10, 4), "every pair of the 11 cells not known to be walls"
    assert free.pair_coverage()[0][0, 3], "a goal no walk reached, believed reachable"


def test_the_numpy_passes_match_autograd():
    import torch

    from steerable.agent.networks import goal_features
    from steerable.agent.numpy_nets import NumpyCellNet, flat

    torch.manual_seed(0)
    net = SubgoalCellNet(5, 4, 8, num_stages=2)
    view = NumpyCellNet(net)
    rng = np.random.default_rng(0)
    positions, goals = rng.integers(0, 4, size=(16, 2)), rng.integers(0, 4, size=(16, 2))
    x = goal_features(positions, goals, 5, 4, cells=True, stages=rng.integers(0, 2, 16), num_stages=2)
    out, cache = view.forward(x)
    out_torch = net(torch.from_numpy(x))[0]
    np.testing.assert_allclose(out, out_torch.detach().numpy(), atol=1e-6)
    g = rng.standard_normal(out.shape).astype(np.float32)
    (out_torch * torch.from_numpy(g)).sum().backward()
    np.testing.assert_allclose(view.backward(cache, g), flat([p.grad.numpy() for p in net.parameters()]), atol=1e-5)


@pytest.mark.slow
def test_paths_steer_through_the_door_where_sil_does_not():
    """On two rooms joined by one door, from one policy run: the default objective's greedy moves are shortest
    and reach the goal for nearly every (cell, goal) pair; the paper's SIL, on the same walks, for far fewer."""
    config = TrainConfig(episodes=1500, max_steps=60, seed=0, subgoal_updates_after=1500, subgoal_hidden=64)
    paths = train(config, ROOMS)
    sil = train(config.replace(subgoal_objective="sil", subgoal_updates_after=3000), ROOMS)
    (d_paths,) = diagnose(paths.nets.subgoal, [ROOMS])
    (d_sil,) = diagnose(sil.nets.subgoal, [ROOMS])
    assert d_paths.reached >= 0.95 and d_paths.greedy_shortest >= 0.95
    assert d_paths.reached >= d_sil.reached + 0.2
