"""Random scenario sets: valid, seeded (same seed, same set; another seed, another), written by
`steerable scenarios random` and read back as any file, with a sub-goal budget that fits the map."""

import pytest

from steerable.cli import main
from steerable.envs import default_map
from steerable.errors import InputError
from steerable.evaluation.controllers import oracle_stages
from steerable.evaluation.protocol import evaluate_keydoor
from steerable.evaluation.random_scenarios import fitting_budget, random_keydoor_scenarios, random_scenarios
from steerable.evaluation.scenarios import load_keydoor_scenarios, load_scenarios
from steerable.maps.grid_map import GridMap
from steerable.maps.stages import default_stages


def test_random_scenarios_are_valid_seeded_and_hold_round_trips(tmp_path, capsys, map_file):
    grid_map = load_scenarios("four-rooms").grid_map
    drawn = random_scenarios(grid_map, count=200, seed=7)
    again = random_scenarios(grid_map, count=200, seed=7)
    assert drawn == again and drawn != random_scenarios(grid_map, count=200, seed=8)
    assert {len(s.subgoals) for s in drawn.scenarios} == {1, 2, 3}
    assert 0.15 < sum(s.is_round_trip for s in drawn.scenarios) / 200 < 0.35
    for s in drawn.scenarios:
        cells = [s.start, *s.subgoals] + ([] if s.is_round_trip else [s.target])
        assert len(set(cells)) == len(cells) and all(grid_map.is_free(c) for c in cells)
    # written by the command, read back as any scenario file
    out = tmp_path / "held-out.json"
    argv = ["scenarios", "random", "--map", str(map_file(grid_map, "four-rooms.txt")), "--count", "9", "--seed", "3"]
    assert main([*argv, "--out", str(out)]) == 0
    assert load_scenarios(out).scenarios == random_scenarios(grid_map, count=9, seed=3).scenarios
    assert main(argv) == 2 and "--out" in capsys.readouterr().err
    with pytest.raises(InputError, match="no region of 5 free cells"):  # two pockets of 4: too small for 3 sub-goals
        random_scenarios(GridMap.from_rows(["S.#.", "..#G"]), count=1, seed=0)


def test_random_keydoor_scenarios_are_valid_seeded_and_steerable_by_the_oracle(tmp_path, capsys):
    stages = default_stages()
    drawn = random_keydoor_scenarios(stages, count=30, seed=7)
    assert drawn == random_keydoor_scenarios(stages, count=30, seed=7)
    assert drawn != random_keydoor_scenarios(stages, count=30, seed=8)
    counts = set()
    for scenario in drawn.scenarios:
        for stage, played in zip(stages, scenario.stages, strict=True):
            user = played.subgoals[:-1]
            counts.add(len(user))
            assert played.subgoals[-1] == stage.key and played.target == stage.door and played.start == stage.start
            assert len(set(user)) == len(user) and not set(user) & {stage.start, stage.key, stage.penalty, stage.door}
    assert counts == {1, 2, 3}
    report = evaluate_keydoor(oracle_stages(stages), drawn)
    assert report.summary.success_rate == 1.0, "every drawn scenario can be steered"
    out = tmp_path / "keydoor-held-out.json"
    assert main(["scenarios", "random", "--env", "keydoor", "--count", "5", "--seed", "3", "--out", str(out)]) == 0
    assert load_keydoor_scenarios(out).scenarios == random_keydoor_scenarios(stages, count=5, seed=3).scenarios
    assert main(["scenarios", "random", "--env", "keydoor", "--map", "x.txt", "--out", str(out)]) == 2
    assert "--map is for the grid" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("rows", "budget"),
    [
        (None, 100),  # the default grid: 38 steps across at most, the default budget stays
        (["." * 60], 118),  # a 60-cell corridor: 59 steps end to end, twice that
    ],
)
def test_the_budget_fits_the_longest_shortest_path(rows, budget):
    grid_map = default_map() if rows is None else GridMap.from_rows(rows)
    assert fitting_budget(grid_map) == budget
    assert random_scenarios(grid_map, count=3, seed=0).budget_per_subgoal == budget


@pytest.mark.parametrize(
    "kwargs",
    [{"count": 0}, {"count": 5, "subgoals": (3, 1)}, {"count": 5, "round_trips": 1.5}],
)
def test_random_scenarios_refuse_bad_settings(kwargs):
    with pytest.raises(InputError, match="random scenarios: bad count"):
        random_scenarios(default_map(), seed=0, **kwargs)
