"""Any scenario file, on any map, ends in an answer or a one-line refusal: in the CLI (exit 0 or 2) and in the
API (2xx or 4xx), from the one parser both use."""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from steerable.cli import main
from tests.web.serving import client_of

junk = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 30), st.text(max_size=4), st.floats(allow_nan=False, allow_infinity=False)
)
position = st.one_of(st.lists(st.integers(-2, 24), min_size=2, max_size=2), st.lists(junk, max_size=3), junk)
scenario = st.one_of(
    st.fixed_dictionaries(
        {"name": st.text(min_size=1, max_size=5), "start": position, "target": position},
        optional={"subgoals": st.one_of(st.lists(position, max_size=4), junk), "extra": junk},
    ),
    junk,
)
rows = st.integers(1, 7).flatmap(lambda w: st.lists(st.text(alphabet=".#SGx", min_size=w, max_size=w), max_size=7))
scenario_file = st.fixed_dictionaries(
    {"scenarios": st.one_of(st.lists(scenario, max_size=3), junk)},
    optional={
        "map": st.one_of(rows, junk),
        "order": st.one_of(st.sampled_from(["nearest", "given", "optimal", "sideways"]), junk),
        "budget_per_subgoal": st.one_of(st.integers(-1, 60), junk),
        "env": st.sampled_from(["grid", "keydoor", "maze"]),
        "colour": junk,
    },
)
FUZZ = settings(
    max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@pytest.fixture(scope="module")
def client(small_grid_run):
    with client_of(small_grid_run.parent) as client:
        yield client


@FUZZ
@given(data=scenario_file, controller=st.sampled_from(["oracle", "subgoal"]))
def test_api_answers_or_refuses_in_one_line(client, data, controller):
    body = {"run": "small" if controller == "subgoal" else None, "controller": controller, "scenarios": data}
    response = client.post("/api/steer", json=json.loads(json.dumps(body, default=str)))
    assert response.status_code == 200 or 400 <= response.status_code < 500, response.text
    if response.status_code != 200:
        message = response.json()["error"]
        assert message and "\n" not in message


@FUZZ
@given(data=scenario_file)
def test_cli_answers_or_refuses_in_one_line(tmp_path_factory, capsys, data):
    path = tmp_path_factory.mktemp("fuzz") / "s.json"
    path.write_text(json.dumps(data, default=str))
    status = main(["evaluate", "--oracle", "--scenarios", str(path)])
    err = capsys.readouterr().err.strip()
    assert status in (0, 2), err
    if status == 2:
        assert err and "\n" not in err and "Traceback" not in err
