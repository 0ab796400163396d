"""The diagnostic: BFS-shortest moves of every pair, D_s coverage, and the supervised upper bound, checked where
the answer is known (a network trained on BFS labels scores about 1; an untrained one does not)."""

import json

import numpy as np
import pytest
import torch

from steerable.agent.networks import SubgoalNet
from steerable.cli import main
from steerable.config import TrainConfig
from steerable.evaluation.diagnostics import Pairs, diagnose, ds_coverage, supervised_upper_bound
from steerable.maps.grid_map import GridMap
from steerable.methods.registry import load_run
from steerable.planning.bfs import distance
from steerable.subgoals.learner import HELD, SHORTEST, SubgoalLearner
from tests.helpers import WALLED

# Two rooms joined by one door at (3, 2): the straight line is wrong across the wall.
ROOMS = GridMap.from_rows(["...#...", "...#...", ".......", "...#...", "S..#..G"])


def test_pairs_and_their_shortest_moves_match_bfs():
    pairs = Pairs.of(WALLED)
    free = WALLED.free_cells
    assert len(pairs) == len(free) * (len(free) - 1)  # every cell reaches every other
    for k in range(0, len(pairs), 7):
        here, goal = WALLED.positions_of(pairs.cells[k]), WALLED.positions_of(pairs.goals[k])
        here, goal = (int(here[0]), int(here[1])), (int(goal[0]), int(goal[1]))
        assert pairs.distances[k] == distance(WALLED, here, goal)
        for action in range(4):
            after, left = WALLED.step(here, action)
            assert pairs.shortest[k, action] == (not left and distance(WALLED, after, goal) == pairs.distances[k] - 1)


def test_a_network_trained_on_bfs_labels_scores_about_one_and_an_untrained_one_does_not():
    shortest, reached, net = supervised_upper_bound(ROOMS, hidden=64, epochs=600)
    assert shortest >= 0.99 and reached >= 0.97
    (d,) = diagnose(net, [ROOMS], upper_bound_epochs=0)
    assert d.greedy_shortest == pytest.approx(shortest) and d.reached == pytest.approx(reached)
    assert d.mean_ratio == pytest.approx(1.0, abs=0.02)
    torch.manual_seed(0)
    (untrained,) = diagnose(SubgoalNet(6, 64), [ROOMS])
    assert untrained.greedy_shortest < 0.6 and untrained.reached < 0.5
    masked = diagnose(SubgoalNet(6, 64), [ROOMS], mask_walls=True)[0]
    assert masked.greedy_shortest >= untrained.greedy_shortest  # a masked move is never into a wall


def test_coverage_counts_the_pairs_ds_holds_and_those_with_a_shortest_move():
    corridor = GridMap.from_rows(["S.G"])  # cells 0, 1, 2: six ordered pairs
    config = TrainConfig(subgoal_capacity=64)
    learner = SubgoalLearner(SubgoalNet(6, 8), config, corridor, _inverse(), np.random.default_rng(0))
    # (cell 0, goal 2) by a shortest move (right); (cell 2, goal 0) only by a wrong one (right, into the edge)
    keys = np.array([[0, 0, 2], [0, 2, 0], [0, 2, 0]])
    learner.replay.add(keys, np.array([3, 3, 1]), np.ones(3, np.float32))
    flags = learner.pair_coverage()[0]
    assert flags[0, 2] == HELD | SHORTEST and flags[2, 0] == HELD and flags.sum() == 3 + 1
    held, shortest = ds_coverage(flags, Pairs.of(corridor))
    assert (held, shortest) == (pytest.approx(2 / 6), pytest.approx(1 / 6))


def _inverse():
    from steerable.agent.networks import InverseModule

    return InverseModule(2, 8)


def test_diagnose_command_prints_the_table_and_writes_json(tmp_path, capsys, map_file):
    config = tmp_path / "tiny.json"
    config.write_text(json.dumps({"episodes": 60, "max_steps": 30, "subgoal_updates_after": 10, "subgoal_batch": 64}))
    rooms = map_file(ROOMS, "rooms.txt")
    run = tmp_path / "run"
    assert main(["train", "grid", "--out", str(run), "--map", str(rooms), "--config", str(config)]) == 0
    assert load_run(run).subgoal_pairs is not None
    capsys.readouterr()
    assert main(["diagnose", str(run), "--json", str(tmp_path / "d.json")]) == 0
    out = capsys.readouterr().out
    assert "| stage | pairs | greedy move shortest" in out and "| 1 | " in out
    (row,) = json.loads((tmp_path / "d.json").read_text())
    assert row["pairs"] == len(Pairs.of(ROOMS)) and 0 < row["coverage"] <= 1
    assert main(["diagnose", str(tmp_path / "nothing")]) == 2
    assert "no such run directory" in capsys.readouterr().err
