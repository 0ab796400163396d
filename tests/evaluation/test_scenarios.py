import json

import pytest

from steerable.envs import default_map
from steerable.errors import InputError
from steerable.evaluation.planning import Order
from steerable.evaluation.scenarios import load_scenarios, parse_scenarios, scenario_set_to_json, shipped_sets
from steerable.maps.grid_map import GridMap

GOOD = {
    "map": ["....", "....", "....", "...."],
    "order": "nearest",
    "budget_per_subgoal": 100,
    "scenarios": [{"name": "round-trip", "start": [0, 0], "subgoals": [[3, 0], [3, 3]], "target": [0, 0]}],
}


def _with(**changes):
    data = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if key.startswith("s_"):
            data["scenarios"][0][key[2:]] = value
        else:
            data[key] = value
    return data


def test_the_spec_example_loads():
    scenario_set = parse_scenarios(GOOD, source="ex.json")
    assert scenario_set.order is Order.NEAREST and scenario_set.budget_per_subgoal == 100
    (s,) = scenario_set.scenarios
    assert (s.name, s.start, s.subgoals, s.target, s.is_round_trip) == (
        "round-trip",
        (0, 0),
        ((3, 0), (3, 3)),
        (0, 0),
        True,
    )
    assert scenario_set.grid_map.same_layout(GridMap.open(4, 4))


def test_defaults_and_round_trip_through_json():
    data = {"scenarios": [{"name": "a", "start": [19, 19], "target": [0, 0]}]}
    scenario_set = parse_scenarios(data)
    assert scenario_set.grid_map.same_layout(default_map())
    assert scenario_set.order is Order.NEAREST and scenario_set.budget_per_subgoal == 100
    assert scenario_set.scenarios[0].subgoals == ()
    again = parse_scenarios(scenario_set_to_json(scenario_set))
    assert again.scenarios == scenario_set.scenarios


@pytest.mark.parametrize(
    ("data", "fragments"),
    [
        ([], ["top level"]),
        (_with(extra=1), ["'extra'", "unknown key"]),
        (_with(s_colour="red"), ["'round-trip' (#0)", "'colour'", "unknown key"]),
        (_with(scenarios=[]), ["'scenarios'", "empty"]),
        (_with(scenarios={"a": 1}), ["'scenarios'", "must be a list"]),
        (_with(scenarios=[5]), ["scenarios[0]", "must be an object"]),
        (_with(s_start=[4, 0]), ["'round-trip' (#0)", "'start'", "off the 4x4 map"]),
        (_with(s_target=[-1, 0]), ["'target'", "off the"]),
        (_with(s_subgoals=[[1, 1], [3, 9]]), ["'subgoals[1]'", "[3, 9]", "off the"]),
        (_with(s_start="0,0"), ["'start'", "[x, y]"]),
        (_with(s_start=[0.5, 1]), ["'start'", "two integers"]),
        (_with(s_start=[True, 1]), ["'start'", "two integers"]),
        (_with(s_subgoals="none"), ["'subgoals'", "list"]),
        (_with(s_name=""), ["'name'", "non-empty"]),
        (_with(order="random"), ["'order'", "'random'"]),
        (_with(budget_per_subgoal=0), ["'budget_per_subgoal'"]),
        (_with(budget_per_subgoal="10"), ["'budget_per_subgoal'"]),
        (_with(map=["...", ".."]), ["'map'", "row 1"]),
        (_with(map=["..#.", "....", "....", "...."], s_subgoals=[[2, 0]]), ["'subgoals[0]'", "on a wall"]),
    ],
)
def test_bad_files_name_file_scenario_and_field(data, fragments):
    with pytest.raises(InputError) as caught:
        parse_scenarios(data, source="bad.json")
    message = str(caught.value)
    assert message.startswith("bad.json: ") and "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_missing_required_field_and_duplicate_names():
    data = _with()
    del data["scenarios"][0]["target"]
    with pytest.raises(InputError, match="'target': missing"):
        parse_scenarios(data)
    data = _with()
    data["scenarios"].append(dict(data["scenarios"][0]))
    with pytest.raises(InputError, match=r"\(#1\).*used twice"):
        parse_scenarios(data)


def test_map_mismatch_against_the_run_map():
    with pytest.raises(InputError, match=r"'map'.*4x4 map.*20x20 map"):
        parse_scenarios(GOOD, grid_map=default_map())
    # S and G marks do not count.
    marked = GridMap.from_rows(["S...", "....", "....", "...G"])
    assert parse_scenarios(GOOD, grid_map=marked).grid_map == marked


def test_files_malformed_binary_missing(tmp_path):
    bad_json = tmp_path / "bad.json"
    bad_json.write_text('{"scenarios": [')
    with pytest.raises(InputError, match=r"bad.json: not valid JSON.*line 1"):
        load_scenarios(bad_json)
    binary = tmp_path / "bin.json"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(InputError, match="not a UTF-8 text file"):
        load_scenarios(binary)
    with pytest.raises(InputError, match="no such file"):
        load_scenarios(tmp_path / "nope.json")
    with pytest.raises(InputError, match=r"no such file or shipped scenario set.*grid-26"):
        load_scenarios("grid-99")
    with pytest.raises(InputError, match="is a directory"):
        load_scenarios(tmp_path)


def test_shipped_sets_are_listed_and_loaded_by_name():
    assert {"grid-26", "grid-20", "four-rooms"} <= set(shipped_sets("grid"))
    assert shipped_sets("keydoor") == ["keydoor"]
    assert set(shipped_sets()) == set(shipped_sets("grid")) | {"keydoor"}
    for name in shipped_sets("grid"):
        assert len(load_scenarios(name)) > 0
    with pytest.raises(InputError, match="key-door scenario file"):
        load_scenarios("keydoor")
