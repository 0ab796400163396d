"""The web API with terrain: ``serve --worlds DIR`` names its worlds and opens nothing else, a terrain run steers by
its learned costs with each path's cost beside the optimum over the chosen world's true costs, and the oracle
moves as the run does (an 8-move run's optimum is diagonal)."""

import itertools

import numpy as np
import pytest

from steerable.cli import main
from steerable.envs.world import read_world
from steerable.evaluation.protocol import path_cost
from steerable.evaluation.steering import steer_scenarios
from steerable.maps.grid_map import GridMap
from steerable.methods.registry import load_run
from steerable.planning.astar import astar_path
from tests.helpers import one_line_error
from tests.web.serving import client_of

START, TARGET = (1, 1), (4, 2)
"""Both in the forest: through it costs 8 in ``plain``; around it 27 in ``heavy``, where through costs 80."""
FILE = {"scenarios": [{"name": "t", "start": list(START), "subgoals": [], "target": list(TARGET)}]}


@pytest.fixture(scope="module")
def served(terrain_served):
    runs, worlds = terrain_served
    with client_of(runs, worlds_dir=worlds) as client:
        yield runs, worlds, client


def _steer(client, **body):
    answer = client.post("/api/steer", json={"scenarios": FILE, **body})
    assert answer.status_code == 200, answer.text
    return answer.json()


def _true_cost(path, costs):
    """A path's cost by the terrain rule: each move's length times the cost of the cell it enters."""
    return sum(np.hypot(bx - ax, by - ay) * costs[by, bx] for (ax, ay), (bx, by) in itertools.pairwise(path))


def _cells_moved(path):
    """Each move's |dx| + |dy|: 1 straight, 2 diagonal."""
    return [abs(bx - ax) + abs(by - ay) for (ax, ay), (bx, by) in itertools.pairwise(path)]


def test_worlds_are_listed_by_name_and_a_terrain_run_by_its_kinds_and_moves(served):
    _, _, client = served
    assert client.get("/api/worlds").json() == [
        {"name": "heavy", "kinds": [".", "F", "M", "R", "W"]},
        {"name": "plain", "kinds": [".", "F", "M", "R", "W"]},
    ]
    info = client.get("/api/runs/t8").json()
    assert info["task"] == "terrain" and info["controllers"] == ["expected", "costs"] and info["moves"] == 8
    assert len(info["colours"]) == 8 and len(info["colours"][0]) == 14 and len(info["colours"][0][0]) == 3
    assert info["colours"][1][1] != info["colours"][0][0]  # forest is drawn apart from ground
    assert info["learned_costs"][1][1] == 2.0 and info["learned_costs"][3][5] == -1  # a forest cell; a wall
    assert client.get("/api/runs/t4").json()["moves"] == 4


def test_a_terrain_run_steers_with_its_cost_beside_the_optimum_of_the_world(served):
    runs, worlds, client = served
    for world in ("plain", "heavy"):
        answer = _steer(client, run="t4", controller="costs", world=world)
        expected = steer_scenarios(
            FILE,
            run=load_run(runs / "t4"),
            controller="costs",
            world=read_world(worlds / f"{world}.json"),
            label="scenarios",
        ).to_json()
        assert answer == expected
    plain = _steer(client, run="t4", controller="costs", world="plain")["scenarios"][0]
    heavy = _steer(client, run="t4", controller="costs", world="heavy")["scenarios"][0]
    assert plain["cost"] == plain["optimal_cost"] == 8.0 and plain["optimal_ratio"] == 1.0
    assert heavy["path"] == plain["path"]  # it plans on what it learned, whichever world measures it
    assert heavy["cost"] == 80.0 and heavy["optimal_cost"] == 27.0 and heavy["optimal_ratio"] == pytest.approx(80 / 27)
    without = _steer(client, run="t4", controller="costs")["scenarios"][0]
    assert without["path"] == plain["path"] and "optimal_cost" not in without
    # in a world without slip its policy over what it learned walks a least-cost path too
    policy = _steer(client, run="t4", controller="expected", world="plain")["scenarios"][0]
    assert policy["cost"] == policy["optimal_cost"] == 8.0


@pytest.mark.parametrize("moves", [4, 8])
def test_the_oracle_plans_over_the_true_costs_with_the_runs_moves(served, moves):
    runs, worlds, client = served
    heavy = read_world(worlds / "heavy.json").cell_costs(load_run(runs / f"t{moves}").terrain)
    oracle = _steer(client, run=f"t{moves}", controller="oracle", world="heavy")["scenarios"][0]
    passable = np.isfinite(heavy)
    best = astar_path(passable, START, TARGET, moves=moves, costs=np.where(passable, heavy, 1.0)).cost
    assert oracle["cost"] == pytest.approx(best) and oracle["optimal_cost"] == pytest.approx(best)
    assert _true_cost(oracle["path"], heavy) == pytest.approx(best)
    run = _steer(client, run=f"t{moves}", controller="costs", world="heavy")["scenarios"][0]
    assert run["optimal_cost"] == pytest.approx(best)  # the optimum the panel shows is the path drawn
    assert (2 in _cells_moved(oracle["path"])) == (moves == 8)


def test_a_world_goes_by_name_only(served, tmp_path):
    _, worlds, client = served
    (tmp_path / "cheap.json").write_text('{"terrain": {".": {"cost": 0.1}, "F": {"cost": 0.1}}}')
    for name in ("cheap", str(tmp_path / "cheap.json"), "../worlds/heavy", "heavy.json", str(worlds / "heavy.json")):
        message = one_line_error(
            client.post("/api/steer", json={"run": "t4", "controller": "costs", "scenarios": FILE, "world": name}), 404
        )
        assert message == f"no world {name!r} here (worlds: heavy, plain)"
    refused = client.post(
        "/api/steer", json={"run": "t4", "controller": "costs", "scenarios": FILE, "world_file": "x.json"}
    )
    assert "unknown key 'world_file'" in one_line_error(refused, 400)
    inline = {"run": "t4", "controller": "costs", "scenarios": FILE, "world": {"terrain": {".": {"cost": 0.1}}}}
    assert "world: a world's name from /api/worlds" in one_line_error(client.post("/api/steer", json=inline), 400)


def test_no_worlds_served_says_how_to_serve_them(terrain_served):
    runs, _ = terrain_served
    with client_of(runs) as client:
        assert client.get("/api/worlds").json() == []
        refused = client.post(
            "/api/steer", json={"run": "t4", "controller": "costs", "scenarios": FILE, "world": "plain"}
        )
        assert one_line_error(refused, 404) == "no world 'plain' here (worlds: none: serve with --worlds DIR)"


def test_bad_terrain_requests_are_one_line(served, small_maps_run):
    _, _, client = served
    on_wall = {"scenarios": [{"name": "w", "start": [5, 3], "subgoals": [], "target": list(TARGET)}]}
    message = one_line_error(
        client.post("/api/steer", json={"run": "t4", "controller": "costs", "scenarios": on_wall}), 400
    )
    assert "field 'start': [5, 3] is on a wall" in message
    oracle = {"run": "t4", "controller": "oracle", "world": "plain", "scenarios": on_wall}
    assert "is on a wall" in one_line_error(client.post("/api/steer", json=oracle), 400)
    assert "controller expected|costs" in one_line_error(
        client.post("/api/steer", json={"run": "t4", "controller": "subgoal", "scenarios": FILE}), 400
    )
    by_default = client.post("/api/steer", json={"run": "t4", "scenarios": FILE})  # the run's first: expected
    assert by_default.status_code == 200 and by_default.json()["controller"] == "expected"
    assert "moves: 4 or 8, got 6" in one_line_error(
        client.post("/api/steer", json={"run": "t4", "controller": "oracle", "scenarios": FILE, "moves": 6}), 400
    )
    assert "own 4 moves, not 8" in one_line_error(
        client.post("/api/steer", json={"run": "t4", "controller": "costs", "scenarios": FILE, "moves": 8}), 400
    )
    with client_of(small_maps_run.parent, worlds_dir=served[1]) as maps_client:
        rows = maps_client.get("/api/runs/maps").json()["map"]
        body = {"run": "maps", "world": "plain", "scenarios": {**FILE, "map": rows}}
        assert "a world measures a terrain run" in one_line_error(maps_client.post("/api/steer", json=body), 400)


def test_an_8_move_runs_oracle_is_diagonal_and_its_cost_is_the_8_move_optimum(diagonal_maps_run):
    with client_of(diagonal_maps_run.parent) as client:
        info = client.get("/api/runs/m8").json()
        assert info["task"] == "maps" and info["moves"] == 8
        grid_map = GridMap.from_rows(info["map"])
        free = grid_map.free_cells
        start, target = free[0], free[-1]
        scenarios = {
            "map": info["map"],
            "scenarios": [{"name": "d", "start": list(start), "subgoals": [], "target": list(target)}],
        }
        best = astar_path(~grid_map.wall_mask, start, target, moves=8).cost
        run = client.post("/api/steer", json={"run": "m8", "scenarios": scenarios}).json()["scenarios"][0]
        for body in (
            {"run": "m8", "controller": "oracle"},
            {"run": "m8", "controller": "oracle", "moves": 8},
            {"run": None, "controller": "oracle", "moves": 8},
        ):
            answer = client.post("/api/steer", json={**body, "scenarios": scenarios})
            assert answer.status_code == 200, answer.text
            oracle = answer.json()["scenarios"][0]
            assert path_cost(oracle["path"]) == pytest.approx(best) == pytest.approx(run["optimal_cost"])
            assert 2 in _cells_moved(oracle["path"])
        four = client.post(
            "/api/steer", json={"run": "m8", "controller": "oracle", "moves": 4, "scenarios": scenarios}
        ).json()
        steps = four["scenarios"][0]["path"]
        assert set(_cells_moved(steps)) == {1}  # the staircase the page drew before
        assert path_cost(steps) > best


def test_serve_refuses_a_worlds_folder_that_is_not_there(terrain_served, tmp_path, capsys):
    runs, _ = terrain_served
    assert main(["serve", str(runs), "--worlds", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--worlds" in err and "no such folder" in err and "\n" not in err
