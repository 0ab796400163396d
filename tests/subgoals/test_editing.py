"""Memory editing against samples and returns worked out by hand (gamma 0.9, r' = 10)."""

import numpy as np
import pytest

from steerable.maps.grid_map import Actions, GridMap, tabulate
from steerable.planning.bfs import all_pairs_distances
from steerable.subgoals.editing import (
    EditSettings,
    Segments,
    edit_episode,
    edit_pairs,
    edit_segment_pairs,
    reverse_segments,
    reverse_trajectory,
    sample_goal_pairs,
    trim_off_grid,
    wrong_moves,
)

U, D, L, R = Actions.UP, Actions.DOWN, Actions.LEFT, Actions.RIGHT
OPEN = GridMap.open(5, 5)
# (0,0) -R-> (1,0) -R-> (2,0) -L-> (1,0) -D-> (1,1): a loop that revisits (1, 0).
LOOP_POS = np.array([[0, 0], [1, 0], [2, 0], [1, 0], [1, 1]])
LOOP_ACT = np.array([R, R, L, D])


def _settings(shaping):
    return EditSettings(
        goals_per_step=4, near_fraction=0.5, near_window=4, gamma=0.9, subgoal_reward=10.0, shaping=shaping
    )


def _rows(samples):
    return [
        (tuple(p), tuple(g), int(a), round(float(r), 4))
        for p, g, a, r in zip(samples.positions, samples.goals, samples.actions, samples.returns, strict=True)
    ]


@pytest.mark.parametrize(
    ("shaping", "expected"),
    [
        (
            False,
            [
                ((0, 0), (1, 0), R, 10.0),  # (t, u) = (0, 1): one step
                ((0, 0), (1, 0), R, 10.0),  # (0, 3): p3 = (1, 0) is first reached at u* = 1
                ((0, 0), (1, 1), R, 7.29),  # (0, 4): 4 steps, 0.9^3 * 10
                ((1, 0), (2, 0), R, 10.0),  # (1, 2)
                ((2, 0), (1, 1), L, 9.0),  # (2, 4): 2 steps
            ],
        ),
        (
            True,
            [
                ((0, 0), (1, 0), R, 10.0),
                ((0, 0), (1, 0), R, 10.0),
                ((0, 0), (1, 1), R, 5.832),  # shortest 2, took 4: r_g = 10 + (2 - 4) = 8; 0.9^3 * 8
                ((1, 0), (2, 0), R, 10.0),
                ((2, 0), (1, 1), L, 9.0),  # took the shortest 2 steps: no penalty
            ],
        ),
    ],
)
def test_forward_editing_of_a_loop(shaping, expected):
    t = np.array([0, 0, 0, 1, 1, 2])
    u = np.array([1, 3, 4, 3, 2, 4])  # (1, 3): the goal (1, 0) is where the agent stands: dropped
    samples = edit_pairs(LOOP_POS, LOOP_ACT, t, u, grid_map=OPEN, settings=_settings(shaping))
    assert _rows(samples) == expected


def test_wall_bump_counts_as_a_step():
    walled = GridMap.from_rows([".#.", "...", "..."])
    positions = np.array([[0, 0], [0, 0], [0, 1]])  # bump right into the wall, then down
    actions = np.array([R, D])
    for shaping, first in ((False, 9.0), (True, 8.1)):  # 2 steps for a 1-step goal: 0.9 * (10 - 1)
        samples = edit_pairs(
            positions, actions, np.array([0, 1]), np.array([2, 2]), grid_map=walled, settings=_settings(shaping)
        )
        assert _rows(samples) == [((0, 0), (0, 1), R, first), ((0, 0), (0, 1), D, 10.0)]


def test_shaping_uses_bfs_distance_around_walls():
    walled = GridMap.from_rows(["...", "##.", "..."])
    # (0,0) to (0,2) is 6 steps around the wall; taking exactly those 6 costs nothing.
    path = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2]])
    actions = np.array([R, R, D, D, L, L])
    samples = edit_pairs(path, actions, np.array([0]), np.array([6]), grid_map=walled, settings=_settings(True))
    assert _rows(samples) == [((0, 0), (0, 2), R, round(0.9**5 * 10, 4))]


def test_off_grid_last_step_is_dropped():
    positions = np.array([[1, 0], [0, 0], [0, 0]])
    actions = np.array([L, U])  # up from (0, 0) leaves the grid
    kept_pos, kept_act = trim_off_grid(positions, actions, left_grid=True)
    assert kept_pos.tolist() == [[1, 0], [0, 0]] and kept_act.tolist() == [L]
    edit = edit_episode(
        positions,
        actions,
        left_grid=True,
        inverse_actions=np.array([R, D]),
        grid_map=OPEN,
        settings=_settings(False),
        rng=np.random.default_rng(0),
    )
    assert {tuple(g) for g in edit.samples.goals} == {(0, 0), (1, 0)}
    assert edit.reverse_steps == 1 and edit.wrong_reverse == 0


def test_reverse_of_the_loop_with_true_inverse_actions():
    inverse = np.array([L, L, R, U])  # undo R, R, L, D
    rev_pos, rev_act = reverse_trajectory(LOOP_POS, inverse)
    assert rev_pos.tolist() == [[1, 1], [1, 0], [2, 0], [1, 0], [0, 0]]
    assert rev_act.tolist() == [U, R, L, L]
    assert not wrong_moves(rev_pos, rev_act, OPEN).any()


def test_reverse_drops_steps_that_did_not_move_and_counts_wrong_actions():
    positions = np.array([[0, 0], [0, 0], [0, 1], [1, 1]])  # a wall bump, then down and right
    inverse = np.array([D, U, L])  # the bump's entry is meaningless and dropped
    rev_pos, rev_act = reverse_trajectory(positions, inverse)
    assert rev_pos.tolist() == [[1, 1], [0, 1], [0, 0]] and rev_act.tolist() == [L, U]
    assert wrong_moves(rev_pos, np.array([L, D]), OPEN).tolist() == [False, True]
    edit = edit_episode(
        positions,
        np.array([R, D, R]),
        left_grid=False,
        inverse_actions=np.array([D, D, L]),
        grid_map=OPEN,
        settings=_settings(False),
        rng=np.random.default_rng(0),
        drop_wrong_reverse=True,
    )
    assert edit.wrong_reverse == 1 and edit.reverse_steps == 2


def test_goal_sampling_stays_in_the_future_and_covers_the_near_future():
    settings = EditSettings(goals_per_step=8, near_fraction=0.5, near_window=2)
    _, t, u = sample_goal_pairs(np.array([30]), settings, np.random.default_rng(1))  # one walk of 30 steps
    assert len(t) == 240 and (u > t).all() and (u <= 30).all()
    assert ((u - t) <= 2).mean() > 0.45  # about half near, plus uniform draws that land near
    assert (u - t).max() > 10


def test_editing_never_crosses_an_episode():
    rng = np.random.default_rng(0)
    edit = edit_episode(
        LOOP_POS,
        LOOP_ACT,
        left_grid=False,
        inverse_actions=np.array([L, L, R, U]),
        grid_map=OPEN,
        settings=_settings(True),
        rng=rng,
    )
    visited = {tuple(p) for p in LOOP_POS}
    assert {tuple(g) for g in edit.samples.goals} <= visited
    assert {tuple(p) for p in edit.samples.positions} <= visited
    assert (edit.samples.returns <= 10.0).all()


def _random_walks(rng, count, grid_map):
    """Random walks with wall bumps, revisits and one that leaves the grid, as cells and actions."""
    table = tabulate(grid_map)
    walks = []
    for k in range(count):
        cell, cells, actions = int(rng.integers(grid_map.width * grid_map.height)), [], []
        cells.append(cell)
        for _ in range(int(rng.integers(0, 25))):
            action = int(rng.integers(4))
            if table.leaves[cell, action]:
                continue
            cell = int(table.next_cell[cell, action])
            cells.append(cell)
            actions.append(action)
        walks.append((np.array(cells), np.array(actions, dtype=np.int64), k % 3 == 0))
    return walks


def test_many_walks_at_once_edit_as_each_walk_alone():
    """`edit_segment_pairs` and `reverse_segments` on concatenated walks give each walk's own samples and
    reversal; u* is checked against its definition, the first return to p_u after t."""
    rng = np.random.default_rng(7)
    grid_map = GridMap.from_rows(["....#", "..#..", ".....", "#....", "....."])
    distances = all_pairs_distances(grid_map)
    walks = _random_walks(rng, 30, grid_map)
    segments = Segments.of([w[0] for w in walks], [w[1] for w in walks], [0] * len(walks))
    settings = _settings(True)
    walk, t, u = sample_goal_pairs(segments.lengths, settings, rng)
    batched = edit_segment_pairs(segments, walk, t, u, distances=distances[None], settings=settings)
    rows = [
        (int(a), int(b), int(c), float(d))
        for a, b, c, d in zip(batched.cells, batched.goals, batched.actions, batched.returns, strict=True)
    ]
    by_definition, alone = [], []
    for k, (cells, actions, _) in enumerate(walks):
        for tk, uk in zip(t[walk == k], u[walk == k], strict=True):
            u_star = next(i for i in range(tk + 1, uk + 1) if cells[i] == cells[uk])
            if cells[u_star] != cells[tk]:
                shaped = 10.0 + distances[cells[tk], cells[u_star]] - (u_star - tk)
                by_definition.append(
                    (cells[tk], cells[u_star], actions[tk], float(np.float32(0.9 ** (u_star - tk - 1) * shaped)))
                )
        own = edit_pairs(
            grid_map.positions_of(cells), actions, t[walk == k], u[walk == k], grid_map=grid_map, settings=settings
        )
        own_cells = zip(
            grid_map.cells_of(own.positions), grid_map.cells_of(own.goals), own.actions, own.returns, strict=True
        )
        alone += [(int(a), int(b), int(c), float(d)) for a, b, c, d in own_cells]
    assert len(rows) > 100
    assert rows == by_definition == alone
    inverse = rng.integers(4, size=len(segments.actions))
    reverse = reverse_segments(segments, inverse)
    at = np.cumsum(reverse.lengths + 1) - (reverse.lengths + 1)
    steps_at = np.cumsum(reverse.lengths) - reverse.lengths
    for k, (cells, _, _) in enumerate(walks):
        own = segments.action_start[k]
        rev_pos, rev_act = reverse_trajectory(grid_map.positions_of(cells), inverse[own : own + len(cells) - 1])
        n = reverse.lengths[k]
        assert grid_map.cells_of(rev_pos).tolist() == reverse.cells[at[k] : at[k] + n + 1].tolist()
        assert rev_act.tolist() == reverse.actions[steps_at[k] : steps_at[k] + n].tolist()


def test_edit_settings_default_to_the_train_configs_and_take_a_configs_values():
    from steerable.config import TrainConfig

    config = TrainConfig(near_fraction=0.25, goals_per_step=7, shaping=False)
    assert EditSettings() == EditSettings.of(TrainConfig())
    assert EditSettings.of(config) == EditSettings(
        7, 0.25, config.near_window, config.gamma, config.subgoal_reward, False
    )
