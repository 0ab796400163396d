"""The paper's setting on a real map: `train grid` takes a Moving AI ``.map`` with
``--start`` and with or without a target (without one the map is a place to explore), logs how much of the
place its walks have covered, and the agent it trains acts on what it sensed, never on the walls."""

import json
from pathlib import Path

import numpy as np

from steerable.cli import main
from steerable.config import read_settings_file
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import _steer
from steerable.evaluation.scenarios import Scenario
from steerable.maps.grid_map import GridMap
from steerable.methods.registry import load_run
from tests.helpers import movingai, needs_movingai

ROOT = Path(__file__).resolve().parents[2]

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
    opened = load_run(run)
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
    cli_exit_2(["train", "keydoor", "--start", "1,1", "--out", out], "--start is not a flag of it")
    assert not (tmp_path / "out").exists()


def test_the_agent_acts_on_what_it_sensed_not_on_the_walls(small_grid_run):
    """The same run steered on its map and on that map with a wall put across its path: the moves agree until
    the agent meets the new wall (its network reads its position and the goal, nothing of the map)."""
    run = load_run(small_grid_run)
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


def test_a_route_to_the_frontier_goes_by_known_moves_to_the_nearest_untried_one():
    from steerable.agent.belief import BLOCKED, UNTRIED, FrontierRoutes

    # states 0 - 1 - 2 in a row (moves: 0 up, 1 down, 2 left, 3 right); 2's "down" is the only one untried
    known = np.full((3, 4), BLOCKED)
    known[0, 3], known[1, 2], known[1, 3], known[2, 2] = 1, 0, 2, 1
    known[2, 1] = UNTRIED
    routes = FrontierRoutes(3)  # its workspaces serve one route after another
    assert routes.route_to_frontier(known, 0) == [3, 3, 1]  # right, right, then try down
    assert routes.route_to_frontier(known, 2) == [1]
    known[2, 1] = BLOCKED
    assert routes.route_to_frontier(known, 0) == []  # nothing left to try


def test_exploring_with_memory_covers_a_maze_that_the_paper_s_agent_does_not():
    """On a 32 x 32 maze with a fixed seed: the memory visits 95% of the region (the frontier rule on the agent's
    own moves and their reverses, episodes starting over at the start) within twice the frontier explorer's
    steps to 95%, where the paper's agent, in at least as many steps, covers a small part."""
    from steerable.agent.frontier import frontier_explore
    from steerable.config import TrainConfig
    from steerable.envs.vector import grid_task
    from steerable.maps.generate import generate_map
    from steerable.methods.paper.train import train
    from steerable.planning.bfs import regions

    grid_map = generate_map("maze", 32, 32, 4)
    labels, sizes = regions(grid_map)
    ys, xs = np.nonzero(labels == int(np.argmax(sizes)))
    start = (int(xs[0]), int(ys[0]))
    task = grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, None), 30.0)
    found = frontier_explore(grid_map, start)
    frontier_95 = int(np.sort(found.first_visit[found.first_visit >= 0])[int(np.ceil(0.95 * sizes.max())) - 1])
    budget = dict(max_steps=1000, num_envs=1, editing="none", log_every=1)
    ours = train(TrainConfig(explore_memory=True, episodes=6, **budget), task)
    ours_95 = next(row["global_step"] for row in ours.metrics if row["charts/coverage"] >= 0.95)
    assert ours_95 <= 2 * frontier_95
    paper = train(TrainConfig(episodes=400, **budget), task)
    assert paper.metrics[-1]["global_step"] >= ours_95
    at_same_steps = next(row for row in paper.metrics if row["global_step"] >= ours_95)
    assert at_same_steps["charts/coverage"] < 0.5


def test_exploring_with_memory_stops_when_nothing_is_left_and_keeps_each_cell_s_first_visit():
    """``stop_when_explored`` ends training at the update where no move is left to try: long before the
    episodes' cap, with every cell of the region visited, and each cell's first visit a step of the walk (the
    start's 0; a later step than the cell's BFS distance, a walk being no shorter than a shortest path)."""
    from steerable.agent.belief import Belief
    from steerable.config import TrainConfig
    from steerable.envs.vector import grid_task
    from steerable.maps.generate import generate_map
    from steerable.methods.paper.train import train
    from steerable.planning.bfs import bfs_distances, regions

    grid_map = generate_map("rooms", 24, 24, 2)
    labels, sizes = regions(grid_map)
    in_region = labels == int(np.argmax(sizes))
    ys, xs = np.nonzero(in_region)
    start = (int(xs[0]), int(ys[0]))
    task = grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, None), 30.0)
    config = TrainConfig(
        explore_memory=True, stop_when_explored=True, num_envs=1, max_steps=1000, episodes=50, editing="none"
    )
    result = train(config, task)
    steps = result.metrics[-1]["global_step"]
    assert steps < 50 * 1000 / 4
    first = result.first_visit.reshape(grid_map.height, grid_map.width)
    assert ((first >= 0) == in_region).all()
    assert first[start[1], start[0]] == 0 and first.max() <= steps
    distances = bfs_distances(grid_map.wall_mask, start)
    assert (first[in_region] >= distances[in_region]).all()
    belief = Belief.of_transitions(grid_map.width, grid_map.height, result.transitions, start)
    assert (belief.visited == in_region).all()
    assert result.metrics[-1]["charts/coverage"] <= 1.0


def test_a_move_remembered_tells_its_reverse_and_a_bump_blocks():
    from steerable.agent.belief import BLOCKED, UNTRIED, remember

    known = np.full((3, 4), UNTRIED)
    remember(known, np.array([0, 1]), np.array([3, 0]), np.array([1, 1]), np.array([False, True]))
    assert known[0, 3] == 1 and known[1, 2] == 0  # right from 0 reached 1, so left from 1 reaches 0
    assert known[1, 0] == BLOCKED  # up from 1 stayed put
    assert (known[2] == UNTRIED).all()


@needs_movingai
def test_a_real_32_x_32_map_learned_by_moving_through_it_then_steered_anywhere(small_maps_run):
    """End to end on the benchmark's maze-32-32-2, seeded: `train grid` exploring with memory, from a start and
    with no target, visits the whole region; its memory's belief, steered on by a `train maps` run's planner,
    takes held-out scenarios (1-3 sub-goals, round trips) to the end at the optimum, bumps counted."""
    from dataclasses import replace

    from steerable.agent.belief import Belief
    from steerable.config import TrainConfig
    from steerable.envs.vector import grid_task
    from steerable.evaluation.controllers import MapController
    from steerable.evaluation.protocol import evaluate
    from steerable.evaluation.random_scenarios import random_scenarios
    from steerable.methods.paper.train import train
    from steerable.planning.bfs import regions

    grid_map = GridMap.from_file(movingai("maze-32-32-2.map"))
    labels, sizes = regions(grid_map)
    region = labels == int(np.argmax(sizes))
    ys, xs = np.nonzero(region)
    start = (int(xs[0]), int(ys[0]))
    task = grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, None), 30.0)
    config = TrainConfig(explore_memory=True, episodes=4, max_steps=2000, num_envs=1, editing="none", seed=0)
    result = train(config, task)
    belief = Belief.of_transitions(grid_map.width, grid_map.height, result.transitions, start)
    assert belief.visited[region].all() and not belief.visited[~region].any()
    assert np.array_equal(belief.sensed_walls, belief.sensed_walls & grid_map.wall_mask)  # nothing sensed wrong
    drawn = random_scenarios(grid_map, count=60, seed=26)
    held_out = [s for s in drawn.scenarios if all(region[c[1], c[0]] for c in (s.start, *s.subgoals, s.target))]
    assert len(held_out) >= 20
    controller = MapController(load_run(small_maps_run).move_table, belief.grid_map())
    report = evaluate(controller, replace(drawn, scenarios=tuple(held_out[:30])))
    assert report.summary.success_rate >= 0.99
    assert report.summary.mean_optimal_ratio <= 1.05


def test_a_run_that_explored_with_memory_keeps_its_belief_and_steers_on_it(tmp_path, cli, cli_exit_2):
    """`train grid --config places` on a Moving AI map with a start and no target: the run keeps
    what its walks sensed, `steer` plans on that by default (the belief controller) to the optimum, the paper's
    sub-goal network is still there to compare, and a damaged belief file is one line, exit 2."""
    import shutil

    from steerable.experiments.places import MEMORY
    from steerable.maps.generate import generate_map
    from steerable.methods.paper.run import BELIEF_FILE

    assert read_settings_file("places") == MEMORY  # the preset that ships with the package
    grid_map = generate_map("maze", 24, 24, 5)
    rows = ["".join("@" if wall else "." for wall in row) for row in grid_map.wall_mask]
    (tmp_path / "m.map").write_text("type octile\nheight 24\nwidth 24\nmap\n" + "\n".join(rows) + "\n")
    run = tmp_path / "run"
    code, _, err = cli(
        "train",
        "grid",
        "--map",
        str(tmp_path / "m.map"),
        "--start",
        "0,0",
        "--config",
        "places",
        "--out",
        str(run),
    )
    assert code == 0, err
    assert (run / BELIEF_FILE).is_file()
    code, out, _ = cli("steer", str(run), "--start", "0,0", "--via", "22,0", "--target", "22,23")
    assert code == 0 and "success" in out and "ratio 1.00" in out
    code, out, _ = cli(
        "steer", str(run), "--start", "0,0", "--via", "22,0", "--target", "22,23", "--controller", "subgoal"
    )
    assert code == 0 and "FAILED" in out  # the sub-goal network was never trained (editing none)
    broken = tmp_path / "broken"
    shutil.copytree(run, broken)
    (broken / BELIEF_FILE).write_bytes(b"not a belief")
    cli_exit_2(["steer", str(broken), "--start", "0,0", "--target", "22,23"], BELIEF_FILE)


def test_a_map_too_large_for_the_paths_tables_is_refused_before_training(tmp_path, cli_exit_2):
    rows = ["S" + "." * 149] + ["." * 150] * 149
    (tmp_path / "big.txt").write_text("\n".join(rows) + "\n")
    argv = ["train", "grid", "--map", str(tmp_path / "big.txt"), "--out", str(tmp_path / "run")]
    line = cli_exit_2(argv, "cells x cells tables, 2.4 GB on this 150 x 150 map")
    assert "--config places" in line
    assert not (tmp_path / "run").exists()
