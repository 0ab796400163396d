"""A belief written by walks: cells stood on, walls bumped into, nothing else; steering on it plans through the
unknown as free and plans again after each bump."""

import numpy as np
import pytest

from steerable.agent.belief import Belief
from steerable.agent.frontier import frontier_explore
from steerable.errors import InputError
from steerable.evaluation.controllers import MapController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.maps.generate import generate_map
from steerable.maps.grid_map import MOVES, GridMap
from steerable.subgoals.move_table import NUM_PATTERNS, MoveTable


def exact_table() -> MoveTable:
    """The move model that is right on every input: a move leaves its cell unless its target is a wall."""
    codes = np.arange(NUM_PATTERNS)
    target_bit = [1, 7, 3, 5]  # the 3 x 3 patch's cell above, below, left and right (row by row)
    return MoveTable(np.stack([(codes >> bit) & 1 == 0 for bit in target_bit], axis=1))


def test_a_scripted_walk_writes_what_it_sensed():
    # right, right (bump into the wall at [3, 0]), down, and up again
    path = np.array([[1, 0], [2, 0], [2, 0], [2, 1], [2, 0]])
    actions = np.array([3, 3, 1, 0])
    belief = Belief.of_walk(5, 2, path, actions)
    assert np.argwhere(belief.visited).tolist() == [[0, 1], [0, 2], [1, 2]]  # [y, x]
    assert np.argwhere(belief.sensed_walls).tolist() == [[0, 3]]
    assert belief.known.sum() == 4
    assert belief.grid_map().walls == {(3, 0)}  # every other cell, unknown ones included, taken for free
    assert set(belief.explored_map().free_cells) == {(1, 0), (2, 0), (2, 1)}


@pytest.mark.parametrize(
    ("path", "actions", "message"),
    [
        ([[0, 0], [1, 0]], [3, 3], "2 moves has 3 cells"),
        ([[0, 0], [9, 0]], [3], "off the"),
        ([[1, 0], [1, 0], [0, 0]], [2, 2], "bumped into a cell it also stood on"),
    ],
)
def test_a_walk_that_cannot_be_is_refused(path, actions, message):
    with pytest.raises(InputError, match=message):
        Belief.of_walk(3, 2, np.array(path), np.array(actions))


def test_the_frontier_walk_recorded_is_its_exploration_and_writes_the_true_walls_it_met():
    grid_map = generate_map("rooms", 20, 16, 3)
    found = frontier_explore(grid_map, grid_map.free_cells[0], record=True)
    assert found.done and len(found.path) == found.steps + 1 and len(found.actions) == found.steps
    steps = np.diff(found.path, axis=0)
    moved = (steps != 0).any(axis=1)
    assert (steps[moved] == np.array(MOVES)[found.actions[moved]]).all()  # each step is its move
    belief = Belief.of_walk(grid_map.width, grid_map.height, found.path, found.actions)
    assert np.array_equal(belief.visited, found.first_visit >= 0)
    walls = grid_map.wall_mask
    assert (walls[belief.sensed_walls]).all()  # nothing sensed is wrong
    near = np.zeros_like(walls)  # every wall beside a visited cell was bumped into (every move was tried)
    for dx, dy in MOVES:
        shifted = np.zeros_like(walls)
        ys, xs = np.nonzero(belief.visited)
        ok = (xs + dx >= 0) & (xs + dx < grid_map.width) & (ys + dy >= 0) & (ys + dy < grid_map.height)
        shifted[ys[ok] + dy, xs[ok] + dx] = True
        near |= shifted
    assert np.array_equal(belief.sensed_walls, near & walls)
    with pytest.raises(InputError, match="needs edges"):
        frontier_explore(grid_map, grid_map.free_cells[0], record=True, edges=False)


def test_steering_on_a_belief_plans_through_the_unknown_and_again_after_each_bump():
    truth = GridMap.from_rows(
        [
            ".......",
            ".#####.",
            ".......",
        ]
    )
    # the walk saw only the top-left corner: the wall row is unknown, and taken for free
    belief = Belief.of_walk(7, 3, np.array([[0, 0], [1, 0], [0, 0]]), np.array([3, 2]))
    assert not belief.sensed_walls.any()
    controller = MapController(exact_table(), belief.grid_map())
    assert controller.planned_path((3, 0), (3, 2)) == [(3, 0), (3, 1), (3, 2)]  # straight through the wall
    scenario_set = ScenarioSet((Scenario("across", (3, 0), (), (3, 2)),), truth, budget_per_subgoal=40)
    result = evaluate(controller, scenario_set).scenarios[0]
    assert result.success
    assert result.optimal_steps == 8  # round the wall's nearer end: 3 across, 2 down, 3 back
    assert result.steps > result.optimal_steps  # it paid for what it did not know: each bump is a step
    bumps = [i for i in range(result.steps) if result.path[i] == result.path[i + 1]]
    assert bumps  # it paid for what it did not know: each bump is a step
    for i in bumps:  # and believes every wall it felt from then on
        x, y = result.path[i]
        assert not controller.model[:, y, x].all()


def test_a_memory_of_transitions_writes_the_same_belief_as_the_walk_behind_it():
    from steerable.agent.belief import UNTRIED, remember

    grid_map = generate_map("maze", 15, 11, 2)
    start = grid_map.free_cells[0]
    found = frontier_explore(grid_map, start, record=True)
    width = grid_map.width
    known = np.full((width * grid_map.height, 4), UNTRIED)
    cells = found.path[:, 1] * width + found.path[:, 0]
    remember(known, cells[:-1], found.actions, cells[1:], cells[1:] == cells[:-1])
    by_walk = Belief.of_walk(width, grid_map.height, found.path, found.actions)
    by_memory = Belief.of_transitions(width, grid_map.height, known, start)
    assert np.array_equal(by_memory.visited, by_walk.visited)
    assert np.array_equal(by_memory.sensed_walls, by_walk.sensed_walls)
