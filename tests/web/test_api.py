"""The web API as the page and outside scripts use it: the same answers as the CLI, and 4xx for bad input."""

import json
from urllib.parse import quote

import pytest

from steerable.cli import main
from steerable.web.app import MAX_BODY
from tests.helpers import one_line_error
from tests.web.serving import client_of

SCENARIO = {
    "order": "given",
    "budget_per_subgoal": 60,
    "scenarios": [{"name": "page", "start": [19, 19], "subgoals": [[10, 3], [2, 15]], "target": [0, 0]}],
}


@pytest.fixture(scope="module")
def runs_dir(small_grid_run):
    return small_grid_run.parent


@pytest.fixture(scope="module")
def client(runs_dir):
    with client_of(runs_dir) as client:
        yield client


def test_runs_and_a_run(client):
    runs = client.get("/api/runs").json()
    assert [r["id"] for r in runs] == ["small"] and runs[0]["task"] == "grid"
    info = client.get("/api/runs/small").json()
    assert info["width"] == info["height"] == 20 and len(info["map"]) == 20
    assert len(info["visits"]) == 20 and sum(map(sum, info["visits"])) > 0
    assert info["start"] == [19, 19] and info["target"] == [0, 0]


def test_one_run_served_alone(runs_dir, client):
    with client_of(runs_dir / "small") as alone:
        assert [r["id"] for r in alone.get("/api/runs").json()] == ["small"]  # named by its folder
        assert alone.get("/api/runs/small").json()["width"] == 20
        body = {"run": "small", "scenarios": SCENARIO}
        assert alone.post("/api/steer", json=body).json() == client.post("/api/steer", json=body).json()


@pytest.mark.parametrize("controller", ["subgoal", "policy"])
def test_steer_answers_exactly_what_evaluate_json_writes(client, runs_dir, tmp_path, controller):
    scenarios = tmp_path / "s.json"
    scenarios.write_text(json.dumps(SCENARIO))
    out = tmp_path / "out.json"
    argv = ["evaluate", str(runs_dir / "small"), "--scenarios", str(scenarios), "--json", str(out)]
    assert main([*argv, "--controller", controller]) == 0
    expected = json.loads(out.read_text())
    answer = client.post("/api/steer", json={"run": "small", "controller": controller, "scenarios": SCENARIO})
    assert answer.status_code == 200
    got = answer.json()
    assert got.pop("source") == "scenarios" and expected.pop("source") == str(scenarios)  # where it came from
    assert got == expected


def test_oracle_on_a_run_map_is_the_bfs_optimum(client):
    answer = client.post("/api/steer", json={"run": "small", "controller": "oracle", "scenarios": SCENARIO}).json()
    result = answer["scenarios"][0]
    assert result["success"] and result["steps"] == result["optimal_steps"]


def test_shipped_scenarios_are_the_files_the_cli_reads(client):
    names = {s["name"] for s in client.get("/api/scenarios").json()}
    assert {"grid-26", "grid-20", "keydoor"} <= names
    grid26 = client.get("/api/scenarios/grid-26").json()
    assert len(grid26["scenarios"]) == 26
    one_line_error(client.get("/api/scenarios/nope"), 404)


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"run": "small", "scenarios": {"scenarios": [{"name": "a", "start": [0, 0]}]}}, "target"),
        ({"run": "small", "scenarios": {"scenarios": [{"name": "a", "start": [0, 0], "target": [25, 3]}]}}, "off"),
        ({"run": "small", "controller": "telepathy", "scenarios": SCENARIO}, "steers only by its"),
        ({"run": "small", "order": "random", "scenarios": SCENARIO}, "order must be one of"),
        ({"run": "small", "controller": ["subgoal"], "scenarios": SCENARIO}, "steers only by its"),
        ({"run": "small", "order": ["given"], "scenarios": SCENARIO}, "order must be one of"),
        ({"run": "small", "scenarios": [1, 2]}, "scenarios: a scenario file"),
        ({"run": "small", "scenarios": SCENARIO, "extra": 1}, "unknown key 'extra'"),
        ({"run": None, "controller": "subgoal", "scenarios": SCENARIO}, "either a run's network or the oracle"),
        ([1, 2, 3], "a JSON object"),
        ({"run": None, "controller": "oracle", "scenarios": {"map": 1.0, "scenarios": []}}, "a map is a non-empty"),
    ],
)
def test_bad_steer_requests_are_400_withone_line_error(client, body, fragment):
    assert fragment in one_line_error(client.post("/api/steer", json=body), 400)


def test_malformed_json_oversized_body_and_unknown_routes(client):
    one_line_error(client.post("/api/steer", content=b"{not json", headers={"Content-Type": "application/json"}), 400)
    one_line_error(client.post("/api/steer", content=b" " * (MAX_BODY + 1)), 413)
    one_line_error(client.get("/api/nothing"), 404)
    one_line_error(client.delete("/api/runs"), 405)


@pytest.mark.parametrize("run_id", ["nope", "..", "../small", "small/..", "/etc", "../../etc/passwd", "small/../small"])
def test_only_runs_under_the_served_folder(client, run_id):
    # percent-encoded, so that no client tidies the dots away before the server sees them
    assert "no run" in one_line_error(client.get("/api/runs/" + quote(run_id, safe="").replace(".", "%2E")), 404)
    body = {"run": run_id, "scenarios": SCENARIO}
    assert "no run" in one_line_error(client.post("/api/steer", json=body), 404)


def test_the_page_and_its_files_are_served(client):
    page = client.get("/")
    assert page.status_code == 200 and "<canvas" in page.text and "/static/app.js" in page.text
    assert client.get("/static/app.js").status_code == 200
    assert client.get("/static/style.css").status_code == 200


def test_key_door_scenarios_through_the_oracle(client):
    keydoor = client.get("/api/scenarios/keydoor").json()
    answer = client.post("/api/steer", json={"run": None, "controller": "oracle", "scenarios": keydoor})
    assert answer.status_code == 200
    assert all(s["success"] and s["stages_cleared"] == 4 for s in answer.json()["scenarios"])
    refused = client.post("/api/steer", json={"run": "small", "scenarios": keydoor})
    message = one_line_error(refused, 400)
    assert "not a key-door run" in message and "/" not in message.split("scenarios:", 1)[1]  # no server path
    # the oracle where a grid run steers, on key-door scenarios: their own stages, no map added to the file
    beside = client.post("/api/steer", json={"run": "small", "controller": "oracle", "scenarios": keydoor})
    assert beside.status_code == 200 and beside.json() == answer.json()
