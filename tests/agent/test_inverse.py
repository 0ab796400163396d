"""The inverse module's data and updates: the move ring, held-out accuracy, the learner on one map (moves
stored, then flushed in order, a share held out; its gradients teach the module), and the learner across maps
(it learns the four moves and names the reverse of a move)."""

import numpy as np
import pytest
import torch

from steerable.agent.inverse import CrossMapInverseLearner, InverseLearner, TransitionBuffer, holdout_accuracy
from steerable.agent.networks import InverseModule
from steerable.agent.numpy_nets import Adam, flat, flatten_parameters
from steerable.maps.grid_map import Actions, GridMap, tabulate
from tests.helpers import REVERSE, all_moves

R, L, D, U = Actions.RIGHT, Actions.LEFT, Actions.DOWN, Actions.UP


def _rows(*numbers):
    return np.array([[n, n + 1, n % 4] for n in numbers], dtype=np.int64)


def test_the_ring_fills_then_wraps_around_over_its_oldest_rows():
    ring = TransitionBuffer(4)
    assert (ring.size, ring.cursor) == (0, 0)
    ring.add(_rows(0, 1, 2))
    assert (ring.size, ring.cursor) == (3, 3) and ring.data[:3].tolist() == _rows(0, 1, 2).tolist()
    ring.add(_rows(3, 4, 5))  # slots 3, 0, 1: rows 0 and 1 are overwritten
    assert (ring.size, ring.cursor) == (4, 2)
    assert ring.data.tolist() == _rows(4, 5, 2, 3).tolist()


def test_more_rows_than_the_ring_holds_keep_the_last_ones():
    ring = TransitionBuffer(4)
    ring.add(_rows(9))
    ring.add(_rows(0, 1, 2, 3, 4, 5))  # the last four, from slot 1 on
    assert (ring.size, ring.cursor) == (4, 1)
    assert ring.data.tolist() == _rows(5, 2, 3, 4).tolist()


def test_sampling_draws_only_filled_rows():
    ring = TransitionBuffer(10)
    ring.add(_rows(7, 8))
    drawn = ring.sample(200, np.random.default_rng(0))
    assert drawn.shape == (200, 3)
    assert {tuple(r) for r in drawn.tolist()} == {tuple(r) for r in _rows(7, 8).tolist()}  # never an empty slot


class _AlwaysRight:
    def predict(self, here, there):
        return np.full(len(here), int(R))


def test_holdout_accuracy_is_the_share_named_right():
    holdout = TransitionBuffer(8)
    assert np.isnan(holdout_accuracy(_AlwaysRight(), holdout))
    holdout.add(np.array([[0, 1, R], [1, 2, R], [2, 1, L], [1, 4, D]]))
    assert holdout_accuracy(_AlwaysRight(), holdout) == 0.5  # 2 of 4 moves go right
    holdout.add(np.array([[4, 5, R], [5, 4, L], [4, 1, U], [0, 1, R], [2, 5, D]]))
    # the ring of 8 wraps: the last row (a down) overwrites the first (a right), leaving 3 rights of 8
    assert holdout_accuracy(_AlwaysRight(), holdout) == 3 / 8


# A 3 x 3 map with a wall at (2, 0); cells are numbered y * 3 + x.
CORNER = GridMap.from_rows(["..#", "...", "..."])


def _learner(holdout_share=0.0, **changes):
    torch.manual_seed(0)
    inverse = InverseModule(2, 16, diff_scale=2.0)
    settings = {"capacity": 100, "holdout_share": holdout_share, "batch_size": 32, **changes}
    return InverseLearner(inverse, tabulate(CORNER).obs, CORNER, **settings)


def test_store_keeps_only_moves_and_flush_adds_them_in_order():
    learner = _learner()
    rng = np.random.default_rng(0)
    # (0,0) right (1,0), right into the wall: stays, down (1,1); then (1,1) left (0,1), left off the grid: stays
    learner.store(np.array([[0, 0], [1, 0], [1, 0], [1, 1]]), np.array([R, R, D]), rng)
    learner.store(np.array([[1, 1], [0, 1], [0, 1]]), np.array([L, L]), rng)
    assert learner.train.size == learner.holdout.size == 0  # nothing reaches the buffers before a flush
    learner.flush()
    assert learner.train.data[: learner.train.size].tolist() == [[0, 1, R], [1, 4, D], [4, 3, L]]
    assert learner.holdout.size == 0 and learner.pending == []
    learner.flush()  # nothing pending: nothing added
    assert learner.train.size == 3


@pytest.mark.parametrize("share", [0.0, 0.25, 1.0])
def test_a_share_of_the_moves_is_held_out(share):
    learner = _learner(holdout_share=share, capacity=5000)
    rng = np.random.default_rng(1)
    positions = np.array([[0, 1], [1, 1]] * 1001)  # 2001 moves back and forth
    learner.store(positions, np.array([R, L] * 1000 + [R]), rng)
    learner.flush()
    assert learner.train.size + learner.holdout.size == 2001
    assert learner.holdout.size / 2001 == pytest.approx(share, abs=0.03)
    held = learner.holdout.data[: learner.holdout.size]
    assert ((held[:, 2] == R) == (held[:, 0] == 3)).all()  # the rows stay whole: right from cell 3, left from 4


def test_gradients_wait_for_a_move_and_then_teach_every_move_of_the_map():
    torch.manual_seed(0)
    inverse = InverseModule(2, 16, diff_scale=2.0)
    adam = Adam([flatten_parameters(list(inverse.net.parameters()))], lr=1e-2)  # before the numpy view
    learner = InverseLearner(inverse, tabulate(CORNER).obs, CORNER, capacity=100, holdout_share=0.0, batch_size=64)
    rng = np.random.default_rng(0)
    assert learner.gradients(rng, logs=True) == (None, 0.0)
    real = all_moves(CORNER)
    moves = np.column_stack([CORNER.cells_of(real[:, :2]), CORNER.cells_of(real[:, 3:5]), real[:, 2]])
    assert len(moves) == 20  # 10 edges between free cells (5 across, 5 down), each a move both ways
    learner.train.add(moves)
    grads, loss = learner.gradients(rng, logs=True)
    assert [g.shape for g in grads] == [tuple(p.shape) for p in inverse.net.parameters()]
    assert loss > 0.5  # an untrained module spreads its guesses over the four moves
    assert np.isnan(learner.gradients(rng, logs=False)[1])
    for _ in range(300):
        adam.step([flat(learner.gradients(rng, logs=False)[0])])
    learner.holdout.add(moves)
    assert learner.accuracy() == 1.0


def test_state_and_restore_give_back_both_buffers():
    learner = _learner(holdout_share=0.5)
    learner.store(np.array([[0, 1], [1, 1]] * 20), np.array([R, L] * 19 + [R]), np.random.default_rng(2))
    learner.flush()
    arrays, meta = learner.state()
    copy = _learner()
    copy.restore(arrays, meta)
    for name in ("train", "holdout"):
        ours, theirs = getattr(learner, name), getattr(copy, name)
        assert (theirs.size, theirs.cursor) == (ours.size, ours.cursor) and ours.size > 0
        assert (theirs.data == ours.data).all()


def test_across_maps_it_learns_the_four_moves(cross_map_inverse):
    _, moves, learner = cross_map_inverse
    assert np.isnan(CrossMapInverseLearner(hidden=32).accuracy())  # nothing held out yet
    assert set(moves[:, 2].tolist()) == {0, 1, 2, 3}
    assert learner.accuracy() >= 0.95  # on the held-out tenth
    assert (learner.predict(moves[:, :2], moves[:, 3:5]) == moves[:, 2]).mean() >= 0.95


def test_across_maps_it_names_the_reverse_of_a_move(cross_map_inverse):
    _, moves, learner = cross_map_inverse
    reverse = learner.predict(moves[:, 3:5], moves[:, :2])  # from where the move ended back to where it began
    assert (reverse == np.array(REVERSE)[moves[:, 2]]).mean() >= 0.95
    # one move by hand: from (4, 5) down to (4, 6) is undone by up
    assert learner.predict(np.array([[4, 6]]), np.array([[4, 5]])).tolist() == [U]


def test_across_maps_it_keeps_the_recent_maps_moves():
    torch.manual_seed(0)
    learner = CrossMapInverseLearner(hidden=8)
    rng = np.random.default_rng(0)
    one_move = np.array([[0, 0, R, 1, 0]] * 20)
    loss = learner.learn(one_move, rng, updates=0)
    assert np.isnan(loss)  # no update, no loss
    for _ in range(60):
        learner.learn(one_move, rng, updates=0)
    assert len(learner.train_rows) == 50 and len(learner.holdout) == 20  # the last 50 maps' moves, 20 held out
    assert sum(len(h) for h in learner.holdout) + sum(len(t) for t in learner.train_rows[-20:]) == 20 * 20
    assert np.isfinite(learner.learn(one_move, rng, updates=1))
