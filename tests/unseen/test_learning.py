"""`train_maps` learns to steer on maps it never saw (small config, fixed seed, a success threshold), the same
seed gives the same network, and the measured ablation (the paper's SIL loss) stays measurably worse."""

import numpy as np
import pytest
import torch

from steerable.envs.generate import family_map
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.scenarios import random_scenarios
from steerable.unseen.net import MapPlanner, move_model_errors, true_moves
from steerable.unseen.runs import MapController
from steerable.unseen.train import MapsConfig, explore, hindsight_returns, train_maps

SMALL = MapsConfig(episodes=300, seed=0)


@pytest.fixture(scope="module")
def trained():
    return train_maps(SMALL)


def _held_out(families=("rooms", "maze", "maze-loops", "obstacles"), size=(24, 20)):
    for k, family in enumerate(families):
        grid_map = family_map(family, *size, 500 + k, stream="heldout")
        yield family, random_scenarios(grid_map, count=5, seed=500 + k)


def test_steers_on_held_out_maps_of_every_kind(trained):
    for family, scenario_set in _held_out():
        scenario_set = scenario_set.__class__(
            scenario_set.scenarios, scenario_set.grid_map, budget_per_subgoal=len(scenario_set.grid_map.free_cells)
        )
        report = evaluate(MapController(trained.net, scenario_set.grid_map), scenario_set)
        assert report.summary.success_rate >= 0.9, family
        assert report.summary.mean_optimal_ratio <= 1.05, family


def test_the_move_model_has_learned_the_walls_of_unseen_maps(trained):
    for _family, scenario_set in _held_out(size=(32, 32)):
        errors = move_model_errors(trained.net, torch.from_numpy(scenario_set.grid_map.wall_mask[None]))
        assert errors["wall_moves_wrong"] <= 0.01 * errors["wall_moves"]
        assert errors["open_moves_wrong"] <= 0.01 * errors["open_moves"]


def test_the_papers_lower_bound_loss_leaves_walls_open():
    result = train_maps(MapsConfig(episodes=150, seed=0, loss="sil"))
    grid_map = family_map("maze", 20, 20, 3, stream="heldout")
    errors = move_model_errors(result.net, torch.from_numpy(grid_map.wall_mask[None]))
    assert errors["wall_moves_wrong"] > 0.2 * errors["wall_moves"]


def test_same_seed_same_network_other_seed_other():
    def weights(seed):
        net = train_maps(MapsConfig(episodes=20, seed=seed)).net
        return torch.cat([p.detach().flatten() for p in net.parameters()])

    assert torch.equal(weights(3), weights(3))
    assert not torch.equal(weights(3), weights(4))


def test_planning_with_the_true_move_model_is_bfs():
    grid_map = family_map("maze-loops", 16, 16, 1, stream="heldout")
    walls = torch.from_numpy(grid_map.wall_mask[None])
    net = MapPlanner()
    logits = torch.where(true_moves(walls), 10.0, -10.0)
    net.move_logits = lambda _walls: logits  # type: ignore[method-assign]
    goal = grid_map.free_cells[-1]
    values, _, _ = net.plan(walls, torch.tensor([goal]))
    from steerable.envs.distances import distance_field

    bfs = distance_field(grid_map, goal)
    free = ~grid_map.wall_mask
    assert np.array_equal(-values[0].numpy()[free], bfs[free].astype(np.float32))


def test_the_explorer_remembers_only_what_it_saw_and_covers_most_of_a_room():
    grid_map = family_map("rooms", 12, 12, 2, stream="heldout")
    walk = explore(grid_map, 4 * len(grid_map.free_cells), np.random.default_rng(0), 0.1)
    for x, y, a, nx, ny in walk.rows[:50]:
        assert grid_map.step((int(x), int(y)), int(a))[0] == (int(nx), int(ny))
    assert (walk.visits > 0).sum() >= 0.8 * len(grid_map.free_cells)


def test_hindsight_returns_count_steps_to_the_first_arrival():
    rows = np.array([[0, 0, 3, 1, 0], [1, 0, 3, 2, 0], [2, 0, 2, 1, 0], [1, 0, 3, 2, 0]])  # 0 -> 1 -> 2 -> 1 -> 2
    samples = hindsight_returns(rows, np.random.default_rng(0), 8)
    path = [(0, 0), (1, 0), (2, 0), (1, 0), (2, 0)]
    assert len(samples) > 8
    for x, y, a, gx, gy, ret in samples:
        candidates = [
            -(next(u for u in range(t + 1, 5) if path[u] == (gx, gy)) - t)
            for t in range(4)
            if path[t] == (x, y) and rows[t][2] == a and (gx, gy) in path[t + 1 :]
        ]
        assert ret in candidates


def test_shaping_charges_each_step_beyond_the_shortest_path():
    from steerable.envs.maps import GridMap
    from steerable.unseen.train import shaped_returns

    grid_map = GridMap.from_rows(["...", "...", "..."])
    samples = np.array([[0, 0, 3, 2, 0, -2], [0, 0, 1, 2, 0, -6]])  # a shortest walk of 2, a detour of 6
    assert shaped_returns(samples, grid_map)[:, 5].tolist() == [-2, -10]
