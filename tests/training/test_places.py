"""The paper's setting on a real map (issue 26, first part): `train grid` takes a Moving AI ``.map`` with
``--start`` and with or without a target (without one the map is a place to explore), logs how much of the
place its walks have covered, and the agent it trains acts on what it sensed, never on the walls."""

import json

import numpy as np

from steerable.cli import main
from steerable.envs.maps import GridMap
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import _steer
from steerable.evaluation.scenarios import Scenario
from steerable.training.run_kinds import open_run

ROWS = ["........", ".@@@@@..", "........", "..@.....", "..@..@@.", "........"]


def write_map(path):
    path.write_text("type octile\r\nheight 6\r\nwidth 8\r\nmap\r\n" + "\n".join(ROWS) + "\n")
    return path


def test_train_grid_on_a_movingai_map_with_a_start_and_no_target(tmp_path, capsys):
    run = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "grid",
                "--map",
                str(write_map(tmp_path / "m.map")),
                "--start",
                "0,0",
                "--episodes",
                "400",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    opened = open_run(run)
    assert opened.grid_map.start == (0, 0) and opened.grid_map.target is None
    metrics = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    coverage = [row["charts/coverage"] for row in metrics]
    free = ~opened.grid_map.wall_mask  # one region: every free cell joins the start
    assert coverage == sorted(coverage) and coverage[-1] == ((opened.visits_all > 0) & free).sum() / free.sum()
    assert 0.3 < coverage[-1] < 1.0  # from a corner, half the first moves leave the map and end the episode
    assert all(row["charts/success_rate"] == 0.0 for row in metrics)  # nothing to succeed at: a place


def test_the_start_and_target_flags_refuse_in_one_line(cli_exit_2, tmp_path):
    grid = str(write_map(tmp_path / "m.map"))
    out = str(tmp_path / "out")
    cli_exit_2(["train", "grid", "--map", grid, "--out", out], "needs a start: an S in it, or --start X,Y")
    cli_exit_2(["train", "grid", "--map", grid, "--start", "2,1", "--out", out], "[2, 1] is off the map or on a wall")
    cli_exit_2(["train", "grid", "--map", grid, "--start", "a,1", "--out", out], "argument --start: a position is X,Y")
    cli_exit_2(["train", "grid", "--map", grid, "--start", "0,0", "--target", "9,9", "--out", out], "target [9, 9]")
    cli_exit_2(["train", "keydoor", "--start", "1,1", "--out", out], "--start and --target are for train grid")
    assert not (tmp_path / "out").exists()


def test_the_agent_acts_on_what_it_sensed_not_on_the_walls(small_grid_run):
    """The same run steered on its map and on that map with a wall put across its path: the moves agree until
    the agent meets the new wall (its network reads its position and the goal, nothing of the map)."""
    run = open_run(small_grid_run)
    grid_map = run.grid_map
    scenario = Scenario("across", grid_map.start, (), grid_map.target)
    controller = run.controller("subgoal", grid_map)
    before = _steer(controller, scenario, grid_map, Order.GIVEN, 100).path
    block = next(p for p in before[3:] if p != grid_map.target)
    walled = GridMap(grid_map.width, grid_map.height, grid_map.walls | {block}, grid_map.start, grid_map.target)
    after = _steer(run.controller("subgoal", walled), scenario, walled, Order.GIVEN, 100).path
    meet = before.index(block)
    assert after[:meet] == before[:meet] and after[meet] == before[meet - 1]  # the same, then a bump
    assert np.array_equal(run.grid_map.wall_mask, grid_map.wall_mask)
