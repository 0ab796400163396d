"""The web API with a train-maps run: it lists and opens like any run, steers on the map each request sends
(the same answer as `steerable evaluate` on that file), generates maps, and refuses bad ones in one line."""

import pytest

from steerable.evaluation.steering import steer_scenarios
from steerable.maps.generate import generate_map
from steerable.methods.registry import load_run
from tests.helpers import one_line_error
from tests.web.serving import client_of

MAZE = generate_map("maze", 17, 13, 8)
FILE = {
    "map": MAZE.to_rows(),
    "scenarios": [
        {"name": "m", "start": list(MAZE.free_cells[0]), "subgoals": [], "target": list(MAZE.free_cells[-1])}
    ],
}


@pytest.fixture(scope="module")
def served(small_maps_run):
    root = small_maps_run.parent
    with client_of(root) as client:
        yield root, client


def test_a_maps_run_lists_and_opens_with_a_map_to_start_from(served):
    _, client = served
    assert client.get("/api/runs").json() == [{"id": "maps", "task": "maps", "map": "any map", "seed": 0}]
    info = client.get("/api/runs/maps").json()
    assert info["task"] == "maps" and len(info["map"]) == info["height"] and len(info["map"][0]) == info["width"]


def test_steer_on_the_map_the_request_sends_is_the_cli_answer(served):
    root, client = served
    answer = client.post("/api/steer", json={"run": "maps", "scenarios": FILE})
    assert answer.status_code == 200, answer.text
    expected = steer_scenarios(FILE, run=load_run(root / "maps"), label="scenarios").to_json()
    assert answer.json() == expected and answer.json()["summary"]["success_rate"] == 1.0
    oracle = client.post("/api/steer", json={"run": "maps", "controller": "oracle", "scenarios": FILE}).json()
    assert oracle["scenarios"][0]["steps"] == answer.json()["scenarios"][0]["steps"]


def test_generate_a_map_and_refuse_bad_ones(served):
    _, client = served
    rows = client.get("/api/maps/generate", params={"kind": "maze", "size": "17x13", "seed": 8}).json()["map"]
    assert rows == MAZE.to_rows()
    assert "7 to 32" in one_line_error(client.get("/api/maps/generate", params={"size": "40"}), 400)
    assert "unknown map kind" in one_line_error(client.get("/api/maps/generate", params={"kind": "caves"}), 400)
    assert "whole number" in one_line_error(client.get("/api/maps/generate", params={"seed": "x"}), 400)
    assert "sub-goal network" in one_line_error(
        client.post("/api/steer", json={"run": "maps", "controller": "policy", "scenarios": FILE}), 400
    )
