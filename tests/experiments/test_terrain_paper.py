"""The paper's agent on terrain: the task's step costs, the editing's returns with costs worked by hand (the
reversed steps costed as the paper assumes and as observed), and the experiment end to end on a small map."""

import numpy as np
import pytest

from steerable.envs.registry import GRID
from steerable.envs.vector import grid_task, terrain_task
from steerable.envs.world import world_of
from steerable.experiments.terrain import scenarios_on
from steerable.experiments.terrain_paper import reverse_cost_error, terrain_paper
from steerable.maps.grid_map import Actions, GridMap
from steerable.maps.terrain import read_terrain
from steerable.subgoals.editing import EditSettings, Segments, edit_segment_pairs, reverse_segments, reverse_step_costs
from steerable.subgoals.walks import Trajectory

U, D, L, R = Actions.UP, Actions.DOWN, Actions.LEFT, Actions.RIGHT
# A 4 x 1 strip whose cells cost 1, 2, 4, 8; the walk (0,0) -R-> (1,0) -R-> (2,0) -R-> (3,0).
STRIP = GridMap.open(4, 1)
COSTS = np.array([[1.0, 2.0, 4.0, 8.0]])
POSITIONS = np.array([[0, 0], [1, 0], [2, 0], [3, 0]])
ACTIONS = np.array([R, R, R])


def _segments():
    return Segments.of([STRIP.cells_of(POSITIONS)], [ACTIONS], [0])


def test_a_terrain_task_takes_the_entered_cells_cost_off_the_reward_and_a_bump_is_free():
    grid_map = GridMap.open(4, 1, start=(0, 0), target=(3, 0))
    plain, task = grid_task(grid_map, GRID.goal_reward), terrain_task(grid_map, COSTS, GRID.goal_reward)
    assert task.step_cost[0, R] == 2.0 and task.step_cost[2, R] == 8.0 and task.step_cost[1, L] == 1.0
    assert task.step_cost[0, U] == 0.0 and task.step_cost[0, L] == 0.0  # off the map: ends, costs nothing
    np.testing.assert_array_equal(task.reward, plain.reward - task.step_cost)
    assert task.reward[2, R] == GRID.goal_reward - 8.0
    assert grid_task(grid_map, GRID.goal_reward).step_cost is None


def test_reversed_steps_cost_the_forward_step_under_the_papers_rule_and_the_entered_cell_under_ours():
    segments = _segments()
    forward_costs = np.array([2.0, 4.0, 8.0])  # each step pays the cell it enters
    # reversed: (3,0) -> (2,0) -> (1,0) -> (0,0), entering cells costing 4, 2 and 1
    paper = reverse_step_costs(segments, forward_costs, EditSettings(reverse_cost="forward"))
    ours = reverse_step_costs(segments, forward_costs, EditSettings(reverse_cost="entered"))
    np.testing.assert_array_equal(paper, [8.0, 4.0, 2.0])
    np.testing.assert_array_equal(ours[:2], [4.0, 2.0])
    assert np.isnan(ours[2])  # the walk's first cell was never entered: its cost is unknown


def test_the_entered_cost_skips_bumps_and_keeps_to_its_walk():
    # (0,0) -R-> (1,0) -U (bump, stays)-> (1,0) -R-> (2,0): reversed, (2,0) -> (1,0) -> (0,0)
    positions, actions = np.array([[0, 0], [1, 0], [1, 0], [2, 0]]), np.array([R, U, R])
    second = Segments.of([STRIP.cells_of(POSITIONS), STRIP.cells_of(positions)], [ACTIONS, actions], [0, 0])
    costs = np.array([2.0, 4.0, 8.0, 2.0, 0.0, 4.0])
    ours = reverse_step_costs(second, costs, EditSettings(reverse_cost="entered"))
    # walk 0 reversed: 4, 2, nan; walk 1 reversed (its bump dropped): into (1,0) = 2, into (0,0) unknown
    np.testing.assert_array_equal(ours[[0, 1, 3]], [4.0, 2.0, 2.0])
    assert np.isnan(ours[2]) and np.isnan(ours[4]) and len(ours) == 5


def test_a_samples_return_loses_its_segments_cost_and_unknown_costs_drop_it():
    settings = EditSettings(goals_per_step=1, gamma=0.9, subgoal_reward=10.0, shaping=False)
    segments = _segments()
    walk, t, u = np.array([0, 0]), np.array([0, 1]), np.array([3, 2])
    edited = edit_segment_pairs(segments, walk, t, u, distances=None, settings=settings, step_costs=[2.0, 4.0, 8.0])
    # (0,0) to (3,0): 3 steps costing 14, R = 0.9^2 (10 - 14); (1,0) to (2,0): 1 step costing 4, R = 10 - 4
    np.testing.assert_allclose(edited.returns, [0.81 * (10 - 14), 6.0], rtol=1e-6)
    reverse = reverse_segments(segments, np.array([L, L, L]))
    costs = reverse_step_costs(segments, np.array([2.0, 4.0, 8.0]), EditSettings(reverse_cost="entered"))
    edited = edit_segment_pairs(
        reverse,
        np.array([0, 0]),
        np.array([0, 1]),
        np.array([2, 3]),
        distances=None,
        settings=settings,
        step_costs=costs,
    )
    # (3,0) to (1,0) costs 4 + 2; (2,0) to (0,0) holds the step into the unknown first cell: dropped
    np.testing.assert_allclose(edited.returns, [0.9 * (10 - 6)], rtol=1e-6)
    free = edit_segment_pairs(segments, walk, t, u, distances=None, settings=settings)
    np.testing.assert_allclose(free.returns, [0.81 * 10, 10.0], rtol=1e-6)  # no costs: the returns of before


def test_the_reverse_cost_error_counts_the_papers_wrong_steps():
    walk = Trajectory(POSITIONS, ACTIONS, left_grid=False)
    error = reverse_cost_error([walk], STRIP, COSTS)
    assert error["reversed_steps"] == 3
    assert error["forward_wrong_share"] == 1.0  # every reversed step enters a cheaper cell than it is costed
    assert error["forward_mean_abs_error"] == pytest.approx((4 + 2 + 1) / 3)
    assert error["entered_wrong_share"] == 0.0 and error["entered_unknown_share"] == pytest.approx(1 / 3)


SMALL = [
    "..........",
    ".FFF..WW..",
    ".FFF..WW..",
    "...##.....",
    "..........",
    ".RR...FF..",
]


def test_the_paper_beside_ours_on_a_small_terrain_map(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text("\n".join(SMALL) + "\n")
    terrain = read_terrain(path)
    world = world_of(
        {"terrain": {".": {"cost": 1}, "F": {"cost": 3}, "W": {"cost": 6}, "R": {"cost": 4}}}, source="small"
    )
    out = terrain_paper(terrain, world, (4, 4), (9, 0), scenarios_on(terrain.grid_map, 10), episodes=300, seed=0)
    assert set(out["variants"]) == {"paper", "entered", "forward_only"}
    assert out["ours"]["success"] == 1.0 and out["ours"]["mean_cost_ratio"] <= 1.01
    assert out["blind"]["mean_cost_ratio"] > 1.0
    assert out["reverse_cost_error"]["forward_wrong_share"] > 0.0
    assert out["reverse_cost_error"]["entered_wrong_share"] == 0.0
    assert out["variants"]["forward_only"]["edit_stats"]["reverse_steps"] == 0
    assert out["variants"]["paper"]["edit_stats"]["reverse_steps"] > 0
    for variant in out["variants"].values():
        assert 0.0 <= variant["success"] <= 1.0 and variant["scenarios"] == 10
