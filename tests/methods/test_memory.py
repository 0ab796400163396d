"""What training keeps of its episodes: every stride-th episode's walks behind D_s (the last N of them), the
last episodes' walks, visit counts once per distinct cell a walk passed, and a checkpoint giving all back."""

import numpy as np
import pytest

from steerable.envs.vector import grid_task
from steerable.maps.grid_map import GridMap
from steerable.methods.paper.memory import EpisodeMemory
from steerable.subgoals.walks import Trajectory

TASK = grid_task(GridMap.from_rows(["S..", "...", "..G"]), 10.0)


def _walk(*cells, stage=0):
    """A walk through ``cells`` (x, y): actions are not read here, so any will do."""
    return Trajectory(np.array(cells), np.zeros(len(cells) - 1, np.int64), False, stage)


def _memory(stride=1, keep_episodes=0, keep_last=0):
    return EpisodeMemory(TASK, stride=stride, keep_episodes=keep_episodes, keep_last=keep_last)


def _ids(walks):
    return [int(w.positions[0, 0]) for w in walks]  # each test's walk k starts at x = k


def test_every_stride_th_episode_feeds_the_subgoals_the_last_n_of_them():
    memory = _memory(stride=2, keep_episodes=2)
    assert [memory.behind_subgoals(i) for i in range(5)] == [True, False, True, False, True]
    for index in range(6):  # episodes 0, 2 and 4 are behind D_s; the last 2 of them are kept
        memory.store(index, [_walk((index % 3, 0), (index % 3, 1))])
    assert _ids(memory.subgoal_walks) == [2, 1]  # episodes 2 and 4 start at x = 2 and x = 4 % 3 = 1


def test_with_no_limit_every_stride_th_episode_is_kept_with_all_its_walks():
    memory = _memory(stride=3)
    for index in range(7):
        memory.store(index, [_walk((0, 0), (1, 0)), _walk((2, 0), (2, 1))])
    assert len(memory.subgoal_walks) == 3 * 2  # episodes 0, 3, 6, two walks each
    assert _ids(memory.subgoal_walks) == [0, 2] * 3


@pytest.mark.parametrize(("keep_last", "expected"), [(0, []), (1, [2]), (2, [1, 2])])
def test_the_last_episodes_walks(keep_last, expected):
    memory = _memory(keep_last=keep_last)
    for index in range(3):
        memory.store(index, [_walk((index, 0), (index, 1))])
    assert _ids(memory.last_walks) == expected


def test_visits_count_each_distinct_cell_once_per_walk():
    memory = _memory()
    # (0,0) -> (1,0) -> (0,0) -> (0,1): (0,0) twice in one walk, counted once
    memory.store(0, [_walk((0, 0), (1, 0), (0, 0), (0, 1))])
    memory.store(1, [_walk((0, 0), (1, 0))])
    expected = np.zeros(9, np.int64)
    expected[[0, 1, 3]] = [2, 2, 1]  # cells y * 3 + x
    assert memory.visits.shape == (1, 9) and memory.visits[0].tolist() == expected.tolist()


def test_a_checkpoint_gives_back_the_walks_and_visits():
    memory = _memory(stride=2, keep_episodes=3, keep_last=2)
    for index in range(7):
        walks = [_walk((index % 3, 0), (index % 3, 1), (index % 3, 2))] + [_walk((1, 1), (2, 1))] * (index % 2)
        memory.store(index, walks)
    arrays, meta = memory.state()
    copy = _memory(stride=2, keep_episodes=3, keep_last=2)
    copy.restore(arrays, meta)
    assert (copy.visits == memory.visits).all() and copy.visits.sum() == memory.visits.sum() > 0
    for name in ("subgoal_walks", "last_walks"):
        ours, theirs = getattr(memory, name), getattr(copy, name)
        assert len(ours) == len(theirs) > 0
        for a, b in zip(ours, theirs, strict=True):
            assert (a.positions == b.positions).all() and (a.actions == b.actions).all()
            assert (a.left_grid, a.stage) == (b.left_grid, b.stage)
    assert [len(e) for e in copy.last] == [len(e) for e in memory.last] == [2, 1]  # episodes 5 and 6, apart
