"""Learning what ground does besides its cost (slip, hazards, one-way cells) from the agent's own steps, and
steering by the policy over it (docs/protocol.md, Effects)."""

import json
from pathlib import Path

import numpy as np
import pytest

from steerable.cli import main
from steerable.envs.world import world_of
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.rollouts import play_scenarios, rollout_summary
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.maps.terrain import read_terrain
from steerable.methods.registry import load_run, save_run
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.effects import KindEffectsLearner
from steerable.methods.terrain.run import terrain_run
from steerable.methods.terrain.train import train_terrain

ROWS = [  # ice under lava on the short way across; a ledge (entered only moving south) in the way up
    "S.............",
    "......FFF.....",
    ".LLLLLLLLLLLL.",
    ".IIIIIIIIIIII.",
    "..............",
    "....RRRR......",
    "..............",
    ".......FF.....",
]
WORLD = {
    "terrain": {
        ".": {"cost": 1.0},
        "F": {"cost": 2.0},
        "L": {"cost": 1.0, "hazard": True},
        "I": {"cost": 1.0, "slip": 0.25},
        "R": {"cost": 1.0, "one_way": "S"},
    },
    "noise": 0.1,
}


@pytest.fixture
def world_map(tmp_path: Path) -> tuple[Path, Path]:
    map_file = tmp_path / "ice.txt"
    map_file.write_text("\n".join(ROWS) + "\n")
    world_file = tmp_path / "ice.json"
    world_file.write_text(json.dumps(WORLD))
    return map_file, world_file


def scenarios_on(terrain, truth) -> ScenarioSet:
    drawn = random_scenarios(terrain.grid_map, count=16, seed=11, subgoals=(0, 2), round_trips=0.2)
    safe = tuple(s for s in drawn.scenarios if not any(truth.hazard[y, x] for x, y in (s.start, *s.subgoals, s.target)))
    crossings = (Scenario("along the ice", (0, 3), (), (13, 3)), Scenario("up the ledge", (5, 7), (), (5, 4)))
    return ScenarioSet(safe + crossings, terrain.grid_map, budget_per_subgoal=300)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_small_world_is_learned_end_to_end_and_its_policy_steers_at_the_optimum(world_map, seed):
    map_file, world_file = world_map
    terrain, world = read_terrain(map_file), world_of(WORLD, source=world_file)
    # the issue's bar: two steps a free cell of the start's region (112 cells); the default budget is at least
    # 3,000, and the walk stops once it knows every kind it can reach
    result = train_terrain(terrain, world, TerrainConfig(seed=seed, steps=224), start=(0, 0))
    assert isinstance(result.effects, KindEffectsLearner)
    s, learned = result.summary, result.effects.table()
    again = KindEffectsLearner.from_dict(result.effects.to_dict(), source="effects.json")
    assert again.table() == learned  # what a run saves is what it learned
    assert s["region_cells"] == 112 and s["env_steps"] <= 2 * s["region_cells"] and s["deaths"] <= 6, s
    full = train_terrain(terrain, world, TerrainConfig(seed=seed), start=(0, 0))
    assert full.summary["stopped"] == "learned" and full.summary["deaths"] <= 6, full.summary
    assert abs(full.effects.table()["I"]["slip"] - 0.25) < 0.08
    assert learned["L"]["hazard"] and not learned["I"]["hazard"] and not learned["."]["hazard"]
    assert learned["R"]["one_way"] == "S" and learned["."]["one_way"] is None and learned["I"]["one_way"] is None
    assert abs(learned["I"]["slip"] - 0.25) < 0.12 and learned["."]["slip"] == 0.0 and learned["F"]["slip"] == 0.0
    run = load_run(save_run(terrain_run(result), map_file.parent / f"run{seed}"))
    truth = world.cell_effects(terrain, 4)
    scenario_set = scenarios_on(terrain, truth)
    ours = play_scenarios(
        lambda: run.controller("expected", terrain.grid_map), truth, scenario_set, rollouts=30, seed=1
    )
    summary = rollout_summary(ours)
    assert summary["sure_scenarios"] == len(scenario_set.scenarios)
    assert summary["success_share"] >= 0.99 and summary["mean_cost_ratio"] <= 1.03, summary
    ice = next(r for r in ours if r.name == "along the ice")
    assert ice.optimal_cost == pytest.approx(15.0) and ice.cost == pytest.approx(15.0)
    # A* over the same learned costs, blind to the slip, walks the ice and dies on many rollouts
    astar = play_scenarios(lambda: run.controller("costs", terrain.grid_map), truth, scenario_set, rollouts=30, seed=1)
    assert rollout_summary(astar)["hazard_share"] > 0.2


def test_a_world_changed_where_the_walk_never_steps_changes_nothing_it_learned(world_map):
    map_file, _ = world_map
    rows = [*ROWS[:-1], ".......FF....Q"]
    rows[6] = rows[6][:12] + "@@"
    rows[7] = rows[7][:12] + "@Q"  # a kind in a pocket the walk can never reach
    map_file.write_text("\n".join(rows) + "\n")
    terrain = read_terrain(map_file)
    learned = []
    for q in ({"cost": 1.0}, {"cost": 5.0, "slip": 0.9, "one_way": "N"}):
        world = world_of({**WORLD, "terrain": {**WORLD["terrain"], "Q": q}}, source="w")
        result = train_terrain(terrain, world, TerrainConfig(seed=4), start=(0, 0))
        learned.append((result.path, result.effects.table(), result.model.to_dict()))
    assert learned[0] == learned[1]


def test_the_command_line_learns_diagnoses_and_measures_over_rollouts(world_map, tmp_path, capsys):
    map_file, world_file = world_map
    run = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "terrain",
                "--map",
                str(map_file),
                "--world",
                str(world_file),
                "--start",
                "0,0",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["diagnose", str(run)]) == 0
    out = capsys.readouterr().out
    assert "true cost" not in out and "death(s)" in out
    lines = {line.split()[0]: line.split() for line in out.splitlines() if line and line[0] in ".FLIR"}
    assert lines["L"][4] == "yes" and lines["R"][5] == "S"
    assert main(["diagnose", str(run), "--world", str(world_file)]) == 0
    assert "true one way" in capsys.readouterr().out
    scenarios = tmp_path / "s.json"
    scenarios.write_text(
        json.dumps({"scenarios": [{"name": "across", "start": [0, 3], "subgoals": [[5, 7]], "target": [13, 3]}]})
    )
    out_json = tmp_path / "r.json"
    argv = ["evaluate", str(run), "--scenarios", str(scenarios), "--map", str(map_file), "--world", str(world_file)]
    assert main([*argv, "--rollouts", "20", "--seed", "3", "--json", str(out_json)]) == 0
    data = json.loads(out_json.read_text())
    row = data["scenarios"][0]
    assert data["controller"] == "expected" and len(row["rollouts"]) == 20
    assert {"success_share", "mean_cost", "cost_std", "optimal_expected_cost", "rollouts"} <= set(row)
    assert row["success_share"] == 1.0 and set(row["rollouts"][0]) == {"path", "success", "cost"}
    assert row["success"] and row["subgoals_total"] == 1 and row["goals_given"] == [[5, 7], [13, 3]]
    assert row["steps"] == np.mean([len(r["path"]) - 1 for r in row["rollouts"]])
    assert main([*argv, "--rollouts", "20", "--seed", "3", "--json", str(tmp_path / "again.json")]) == 0
    assert json.loads((tmp_path / "again.json").read_text()) == data  # same seed, same rollouts
    drawn = tmp_path / "drawn.json"
    assert (
        main(
            [
                "scenarios",
                "random",
                "--map",
                str(map_file),
                "--world",
                str(world_file),
                "--count",
                "30",
                "--out",
                str(drawn),
            ]
        )
        == 0
    )
    cells = [c for s in json.loads(drawn.read_text())["scenarios"] for c in (s["start"], *s["subgoals"], s["target"])]
    assert len(cells) >= 60 and all(ROWS[y][x] != "L" for x, y in cells)  # never a goal that only death reaches
    capsys.readouterr()
    assert main(["evaluate", str(run), "--scenarios", str(scenarios), "--rollouts", "5"]) == 2
    assert "give --world WORLD" in capsys.readouterr().err


@pytest.mark.parametrize("seed", [0, 1])
def test_the_walk_keeps_off_a_bridge_where_every_move_could_slip_into_a_lake(seed):
    """The shipped bridge.map in thaw: a swamp bridge between two lakes beside the start, safe swamp far off.
    Stepping onto the bridge to learn swamp drowned the walk 36 times in 1,105 steps; learning the swamp on the
    safe patch instead costs the one death that tells it the lakes kill, and the one a slip on its first swamp
    moves can cost before it knows swamp slips."""
    from steerable.envs.terrain import shipped_map_path
    from steerable.envs.world import read_world

    terrain = read_terrain(shipped_map_path("bridge.map"))
    result = train_terrain(terrain, read_world("thaw"), TerrainConfig(steps=3000, seed=seed), start=(1, 3))
    assert result.effects is not None and result.summary["deaths"] <= 3
    table = result.effects.table()
    assert table["W"]["hazard"] and table["R"]["one_way"] == "S" and abs(table["S"]["slip"] - 0.3) < 0.1


def test_an_ascii_map_of_swamp_in_a_world_that_names_s_is_learned_and_steered_as_swamp(tmp_path):
    """ASCII rows whose S cells are swamp, in thaw (which names S): train terrain learns S as the slippery
    kind it is, the run reads its map back the same way, and steering goes round the lake it slides into."""
    rows = ["..........", ".SSSSSSSS.", ".WWWWWWWW.", ".........."]
    map_file = tmp_path / "swamp.txt"
    map_file.write_text("\n".join(rows) + "\n")
    run = tmp_path / "run"
    argv = ["train", "terrain", "--map", str(map_file), "--world", "thaw", "--start", "0,0", "--out", str(run)]
    assert main(argv) == 0
    loaded = load_run(run)
    assert loaded.terrain.labels == (".", "S", "W") and loaded.terrain.grid_map.start is None
    table = loaded.effects.table()
    assert table["W"]["hazard"] and abs(table["S"]["slip"] - 0.3) < 0.12
    scenarios = tmp_path / "s.json"
    scenarios.write_text(
        json.dumps({"scenarios": [{"name": "row", "start": [1, 1], "subgoals": [], "target": [8, 1]}]})
    )
    out = tmp_path / "r.json"
    argv = [
        "evaluate",
        str(run),
        "--scenarios",
        str(scenarios),
        "--world",
        "thaw",
        "--rollouts",
        "20",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    row = json.loads(out.read_text())["scenarios"][0]
    assert row["success_share"] == 1.0 and row["hazard_share"] == 0.0
    assert all(min(y for _, y in r["path"]) == 0 for r in row["rollouts"])  # up to the top row, off the swamp
