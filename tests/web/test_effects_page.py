"""A policy in the page and the API, as a person uses it (headless Debian chromium driven by Playwright): on a
run that learned what its ground does (the shipped ``bridge.map`` in ``thaw``: a swamp bridge between two lakes,
the way round over a ledge), the move its policy takes from any cell clicked, drawn as arrows; and the scenario
played several times with the world's chance, every play drawn faint, its numbers those of the API."""

import numpy as np
import pytest

from steerable.envs.world import read_world
from steerable.evaluation.steering import steer_rollouts
from steerable.methods.registry import load_run
from tests.web.serving import client_of, serving
from tests.web.test_terrain_page import _clicker, _pixel, browser  # noqa: F401  (the fixture)


def json_rows(report):
    """A rollouts report's rows as ``evaluate --rollouts`` and the API write them."""
    return [row.to_json() for row in report.scenarios]


START, TARGET = (1, 3), (10, 3)
"""Either end of the bridge: across it is 9 moves on slippery swamp between lakes, round it 13 over the ledge."""
FILE = {"scenarios": [{"name": "bridge", "start": list(START), "subgoals": [], "target": list(TARGET)}]}
BOTH_WAYS = {"scenarios": [*FILE["scenarios"], {"name": "back", "start": [10, 3], "subgoals": [], "target": [1, 3]}]}


@pytest.fixture(scope="module")
def api(effects_served):
    runs, worlds = effects_served
    with client_of(runs, worlds_dir=worlds) as client:
        yield client


def test_the_policy_api_answers_the_move_from_a_cell_and_its_neighbours(effects_served, api):
    runs, _ = effects_served
    run = load_run(runs / "bridge")
    answer = api.post("/api/policy", json={"run": "bridge", "from": list(START), "goal": list(TARGET)})
    assert answer.status_code == 200, answer.text
    got = answer.json()
    leg = run.controller("expected", run.terrain.grid_map).policy(START, TARGET)
    assert got["action"] == leg.act(START)
    assert got["moves"][got["action"]] == [0, -1]  # round the bridge (up), not onto it (right)
    assert got["sure"] and got["expected_cost"] == pytest.approx(leg.value(START))
    rows = got["rows"]
    assert (got["x0"], got["y0"]) == (0, 0) and len(rows) == 9 and all(len(r) == 12 for r in rows)
    for y, row in enumerate(rows):
        for x, char in enumerate(row):
            expected = leg.actions[y, x]
            assert char == ("." if expected < 0 else str(expected))
    assert rows[3][2:10] == "." * 8  # no move from the bridge is part of a sure way: none is answered there

    for body, status, words in [
        ({"run": "bridge", "from": [1, 3]}, 400, "goal: a cell"),
        ({"run": "bridge", "from": [0, 0], "goal": list(TARGET)}, 400, "from: [0, 0] is off the map or on a wall"),
        ({"run": "bridge", "from": [1, 3], "goal": [1, 3], "speed": 1}, 400, "unknown key 'speed'"),
        ({"run": "nope", "from": [1, 3], "goal": list(TARGET)}, 404, "nope"),
    ]:
        answer = api.post("/api/policy", json=body)
        assert answer.status_code == status and words in answer.json()["error"], answer.text


def test_rollouts_through_the_api_are_those_of_evaluate(effects_served, api):
    runs, worlds = effects_served
    body = {"run": "bridge", "controller": "expected", "world": "thaw", "rollouts": 12, "seed": 3, "scenarios": FILE}
    answer = api.post("/api/steer", json=body)
    assert answer.status_code == 200, answer.text
    got = answer.json()
    rows = json_rows(
        steer_rollouts(FILE, run=load_run(runs / "bridge"), world=read_world(worlds / "thaw.json"), rollouts=12, seed=3)
    )
    assert got["rollouts"] == 12 and got["scenarios"] == rows
    assert rows[0]["success_share"] == 1.0 and rows[0]["cost_ratio"] == pytest.approx(1.0, abs=0.03)
    answer = api.post("/api/steer", json={**body, "scenarios": BOTH_WAYS})  # each play seeded as evaluate seeds it
    rows = json_rows(
        steer_rollouts(
            BOTH_WAYS, run=load_run(runs / "bridge"), world=read_world(worlds / "thaw.json"), rollouts=12, seed=3
        )
    )
    assert answer.json()["scenarios"] == rows and [r["name"] for r in rows] == ["bridge", "back"]

    for change, status, words in [
        ({"rollouts": 101}, 413, "101 rollouts a scenario: the limit is 100"),
        ({"rollouts": 0}, 400, "rollouts: a whole number"),
        ({"world": None}, 400, "rollouts: play a terrain run"),
        ({"rollouts": None, "seed": 2}, 400, "seed: the seed of the world's chance, with rollouts"),
    ]:
        answer = api.post("/api/steer", json={k: v for k, v in {**body, **change}.items() if v is not None})
        assert answer.status_code == status and words in answer.json()["error"], answer.text


def test_the_page_draws_the_policy_from_any_cell_and_plays_with_the_worlds_chance(effects_served, browser):  # noqa: F811
    runs, worlds = effects_served
    run = load_run(runs / "bridge")
    with serving(runs, worlds_dir=worlds) as url:
        page = browser
        page.goto(url + "#run=bridge")
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert page.is_visible("#policy-tools") and page.is_visible("#ask-mode")
        click, size = _clicker(page, 12, 9)
        click(START)
        page.check("input[name=mode][value=target]")
        click(TARGET)

        page.check("#arrows")  # the policy from the start, towards the target
        page.wait_for_selector("#policy-at[data-from='1,3']")
        assert page.inner_text("#policy-at").startswith("from 1,3 the policy moves up, expected cost")
        sand = _pixel(page, (5, 6), size)  # a cell of ground below the lakes, its arrow through its middle
        assert sand != run.terrain.colours[6, 5].tolist()

        page.check("input[name=mode][value=ask]")  # any cell clicked: the move from there
        for cell in [(5, 6), (10, 5), (1, 1)]:
            click(cell)
            page.wait_for_selector(f"#policy-at[data-from='{cell[0]},{cell[1]}']")
            leg = run.controller("expected", run.terrain.grid_map).policy(cell, TARGET)
            assert page.get_attribute("#policy-at", "data-action") == str(leg.act(cell))
            x, y = cell[0] * size + size // 2, cell[1] * size + size // 2
            dx, dy = [(0, -1), (0, 1), (-1, 0), (1, 0)][leg.act(cell)]
            tip = page.evaluate(
                f"Array.from($('map').getContext('2d').getImageData({x + dx * size * 0.4}, {y + dy * size * 0.4}, 1, 1)"
                ".data).slice(0, 3)"
            )
            assert np.abs(np.array(tip) - [230, 126, 34]).max() < 40  # the asked cell's arrow, orange, that way
        assert page.inner_text("#start-at") == "1,3" and page.inner_text("#target-at") == "10,3"  # nothing placed
        click((2, 3))  # on the bridge the policy has no sure move
        page.wait_for_selector("#policy-at[data-from='2,3']")
        assert "has no move" in page.inner_text("#policy-at") or "no way there is sure" in page.inner_text("#policy-at")

        page.click("#roll")  # without a world there is no chance to play
        assert page.inner_text("#error") == "choose a world: its chance decides where a move slips"
        page.select_option("#world", "thaw")
        page.select_option("#controller", "expected")
        page.fill("#rollouts", "12")
        page.fill("#roll-seed", "3")
        before = _pixel(page, (5, 1), size)
        page.click("#roll")
        page.wait_for_selector("#result[data-rollouts='12']")
        rows = json_rows(steer_rollouts(FILE, run=run, world=read_world(worlds / "thaw.json"), rollouts=12, seed=3))
        assert float(page.get_attribute("#result", "data-success-share")) == rows[0]["success_share"]
        assert page.get_attribute("#result", "data-mean-cost") == f"{rows[0]['mean_cost']:.4f}"
        assert page.get_attribute("#result", "data-optimal-expected") == f"{rows[0]['optimal_expected_cost']:.4f}"
        assert page.inner_text("#result").startswith("12 of 12 plays arrived (0% met a hazard), seed 3")
        after = _pixel(page, (5, 1), size)  # the plays went round by the top: drawn faint over its ground
        assert after != before and np.abs(np.array(after) - before).max() < 120
        assert page.inner_text("#error") == ""

        page.select_option("#controller", "costs")  # A* over the costs alone takes the bridge, and drowns
        page.fill("#rollouts", "20")
        page.click("#roll")
        page.wait_for_selector("#result[data-rollouts='20']")
        rows = json_rows(
            steer_rollouts(
                FILE, run=run, controller="costs", world=read_world(worlds / "thaw.json"), rollouts=20, seed=3
            )
        )
        assert float(page.get_attribute("#result", "data-hazard-share")) == rows[0]["hazard_share"] > 0.3
        assert "A* over the costs it learned" in page.inner_text("#result")
