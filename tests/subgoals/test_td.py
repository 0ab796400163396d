"""The "td" sub-goal objective: transitions with bumps kept, reversed walks cut where the env disagrees, and
learning to steer through a door on a small walled map (beyond the paper's SIL there)."""

import numpy as np
import pytest

from steerable.agent.networks import InverseModule, SubgoalQNet
from steerable.config import TrainConfig
from steerable.envs import GridMap
from steerable.envs.vector import tabulate
from steerable.evaluation.diagnostics import diagnose
from steerable.subgoals.td import TDSubgoalLearner
from steerable.subgoals.walks import Trajectory
from steerable.training.loop import train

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
    config = TrainConfig(subgoal_objective="td", subgoal_hidden=16, subgoal_batch=8, **changes)
    net = SubgoalQNet(grid_map.width, grid_map.height, 16)
    learner = TDSubgoalLearner(net, config, grid_map, InverseModule(2, 8), np.random.default_rng(0))
    learner.inverse_view = inverse or _Inverse(grid_map)
    return learner


# right, right (into the wall at (2, 0): a bump), down
WALK = Trajectory(np.array([[0, 0], [1, 0], [1, 0], [1, 1]]), np.array([3, 3, 1]), left_grid=False)


def test_forward_walks_keep_their_bumps_and_reversed_ones_undo_each_move():
    learner = _learner(WALL)
    learner.add_walks([WALK])
    (forward, backward) = learner.walk_cells
    assert forward.tolist() == [0, 1, 1, 5] and learner.walk_actions[0].tolist() == [3, 3, 1]
    assert backward.tolist() == [5, 1, 1, 0]
    assert learner.walk_actions[1].tolist() == [0, 3, 2], "up, the bump as it was, left"
    assert learner.stats["reverse_steps"] == 2 and learner.stats["wrong_reverse"] == 0
    assert len(learner.replay) == 6


def test_a_reversed_walk_is_cut_at_its_first_step_the_env_contradicts():
    learner = _learner(WALL, inverse=_Inverse(WALL, fixed=0))  # always "up": right for (1, 1) -> (1, 0) only
    learner.add_walks([WALK])
    assert learner.walk_cells[1].tolist() == [5, 1, 1], "up is right, the bump stays, then 'up' for a left move"
    assert learner.stats["wrong_reverse"] == 1


def test_updates_relabel_goals_from_the_walks_and_coverage_names_the_pairs_they_form():
    learner = _learner(WALL, subgoal_updates_after=5)
    learner.add_walks([WALK])
    losses = [learner.update()["losses/subgoal_td"] for _ in range(5)]
    assert all(np.isfinite(losses)) and learner.stats["subgoal_updates"] == 5
    flags = learner.pair_coverage()[0]
    assert flags[0, 5] and flags[5, 0] and not flags[0, 3], "pairs of each walk, nothing it never reached"


@pytest.mark.slow
def test_td_steers_through_the_door_where_sil_does_not():
    """On two rooms joined by one door, from one policy run: the td objective's greedy moves are shortest and
    reach the goal for nearly every (cell, goal) pair; the paper's SIL, on the same walks, for far fewer."""
    config = TrainConfig(episodes=1500, max_steps=60, seed=0, subgoal_updates_after=3000, subgoal_hidden=64)
    sil = train(config, ROOMS)
    td = train(config.replace(subgoal_objective="td", subgoal_learning_rate=5e-4, subgoal_updates_after=6000), ROOMS)
    (d_sil,) = diagnose(sil.nets.subgoal, [ROOMS])
    (d_td,) = diagnose(td.nets.subgoal, [ROOMS])
    assert d_td.reached >= 0.88 and d_td.greedy_shortest >= 0.93
    assert d_td.reached >= d_sil.reached + 0.2


def test_the_numpy_passes_match_autograd():
    import torch

    from steerable.agent.networks import goal_features
    from steerable.agent.numpy_nets import flat
    from steerable.subgoals.td import NumpyQ

    torch.manual_seed(0)
    net = SubgoalQNet(5, 4, 8, num_stages=2)
    view = NumpyQ(net)
    rng = np.random.default_rng(0)
    positions, goals = rng.integers(0, 4, size=(16, 2)), rng.integers(0, 4, size=(16, 2))
    x = goal_features(positions, goals, 5, 4, cells=True, stages=rng.integers(0, 2, 16), num_stages=2)
    q, cache = view.forward(x)
    q_torch = net(torch.from_numpy(x))[0]
    np.testing.assert_allclose(q, q_torch.detach().numpy(), atol=1e-6)
    g = rng.standard_normal(q.shape).astype(np.float32)
    (q_torch * torch.from_numpy(g)).sum().backward()
    np.testing.assert_allclose(view.backward(cache, g), flat([p.grad.numpy() for p in net.parameters()]), atol=1e-5)


def test_the_shipped_td_config_loads_as_the_settings_the_walls_note_measured():
    from pathlib import Path

    from steerable.config import load_config

    config = load_config(Path(__file__).resolve().parents[2] / "configs" / "td-walls.json")
    assert (config.subgoal_objective, config.subgoal_hidden, config.subgoal_updates_after) == ("td", 256, 40_000)
