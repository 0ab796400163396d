"""Terrain learned from the agent's own steps: the env's observed costs, learning end to end, transfer, the shade
network, and the proof that nothing the agent decides with reads the world."""

import ast
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import steerable
from steerable.cli import main
from steerable.envs.terrain import TerrainEnv
from steerable.envs.world import world_of
from steerable.errors import InputError
from steerable.evaluation.controllers import WeightedController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.terrain_costs import with_costs
from steerable.experiments.terrain import colour_table, shaded_terrain
from steerable.maps.grid_map import GridMap
from steerable.maps.terrain import paint_terrain, read_terrain, terrain_of_colours, write_terrain
from steerable.methods.registry import load_run, save_run
from steerable.methods.terrain.agent import KindCosts, TerrainExplorer
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.run import terrain_run
from steerable.methods.terrain.shade import ShadeCosts
from steerable.methods.terrain.train import train_terrain
from steerable.planning.reach import path_to_nearest

LAKES = {
    "terrain": {".": {"cost": 1.0}, "F": {"cost": 2.0}, "R": {"cost": 4.5}, "S": {"cost": 3.2}, "W": {"cost": 6.0}},
    "noise": 0.15,
}
ROADS = {  # forest cheaper than ground
    "terrain": {".": {"cost": 1.0}, "F": {"cost": 0.5}, "R": {"cost": 3.0}, "S": {"cost": 2.0}, "W": {"cost": 8.0}},
    "noise": 0.1,
}


def painted(tmp_path: Path, name: str, seed: int, side: int = 48) -> Path:
    rows = ["." * side] * side
    rows[side // 2] = "." * 4 + "#" * (side - 8) + "." * 4  # a wall to go round
    return write_terrain(tmp_path / f"{name}.map", paint_terrain(GridMap.from_rows(rows), seed))


def world_file(tmp_path: Path, data: dict, name: str = "w") -> Path:
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return path


def ratios(terrain, world, learned, moves, count=60):
    scenario_set = random_scenarios(terrain.grid_map, count=count, seed=7, subgoals=(0, 2), round_trips=0.2)
    report = evaluate(WeightedController(terrain.grid_map, learned, moves), scenario_set, yardstick=False)
    report = with_costs(report, world.cell_costs(terrain), moves)
    assert all(r.success for r in report.scenarios)
    return np.array([r.optimal_ratio for r in report.scenarios])


def test_the_env_reports_each_step_at_its_cost_times_the_noise(tmp_path):
    terrain = read_terrain(painted(tmp_path, "m", 1))
    world = world_of({**LAKES, "noise": 0.0}, source="w")
    env = TerrainEnv(terrain_map=terrain, world=world, moves=8, start=(0, 0))
    env.reset(seed=0)
    costs = world.cell_costs(terrain)
    _, reward, _, _, info = env.step(7)  # down-right
    assert info["position"] == (1, 1) and reward == pytest.approx(-math.sqrt(2) * costs[1, 1])
    _, reward, _, _, info = env.step(0)
    assert info["position"] == (1, 0) and reward == pytest.approx(-costs[0, 1])
    _, reward, _, _, info = env.step(0)  # off the map: stays, costs nothing
    assert info["bumped"] and reward == 0.0
    noisy = TerrainEnv(terrain_map=terrain, world=world_of(LAKES, source="w"), start=(0, 0))
    noisy.reset(seed=1)
    seen = []
    for _ in range(200):
        _, _, _, _, info = noisy.step(3 if len(seen) % 2 == 0 else 2)
        cell = info["position"]
        seen.append(info["cost"] / costs[cell[1], cell[0]])
    assert min(seen) >= 0.85 and max(seen) <= 1.15 and np.std(seen) > 0.05


def test_the_env_is_registered_with_gymnasium(tmp_path):
    env = gym.make(
        "steerable/Terrain-v0", terrain_map=painted(tmp_path, "m", 1), world=world_file(tmp_path, LAKES), start=(0, 0)
    )
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2,) and env.action_space.n == 4
    _, reward, terminated, truncated, _ = env.step(1)
    assert reward < 0 and not terminated and not truncated


def test_a_nearest_wanted_cell_is_found_round_walls():
    passable = np.ones((3, 4), dtype=bool)
    passable[1, :3] = False
    wanted = np.zeros_like(passable)
    wanted[2, 0] = True
    path = path_to_nearest(passable, (0, 0), wanted, moves=4)
    assert path.tolist() == [[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [3, 2], [2, 2], [1, 2], [0, 2]]
    assert len(path_to_nearest(passable, (0, 0), wanted, moves=8)) == 9  # no corner cut round the wall's end
    assert len(path_to_nearest(np.ones((3, 3), dtype=bool), (0, 0), np.eye(3, dtype=bool)[::-1], moves=8)) == 2
    assert path_to_nearest(passable, (0, 0), np.zeros_like(passable)).shape == (0, 2)


@pytest.mark.parametrize(("world", "moves"), [(LAKES, 4), (ROADS, 8)])
def test_learning_a_small_world_steers_at_the_optimum(tmp_path, world, moves):
    terrain = read_terrain(painted(tmp_path, "m", 1))
    truth = world_of(world, source="w")
    result = train_terrain(terrain, truth, TerrainConfig(moves=moves), start=(0, 0))
    s = result.summary
    assert s["stopped"] == "learned" and s["env_steps"] <= s["region_cells"]  # within one step per free cell
    assert s["kinds_stepped_on"] == len(terrain.labels)
    found = ratios(terrain, truth, result.model.cost_grid(terrain), moves)
    assert found.mean() <= 1.01 and (found <= 1.02).mean() >= 0.99
    blind = ratios(terrain, truth, np.where(terrain.passable, 1.0, np.inf), moves)
    assert blind.mean() > 1.1  # the gap learning closes


def test_what_it_learned_transfers_to_a_map_never_stepped_on(tmp_path):
    truth = world_of(LAKES, source="w")
    result = train_terrain(read_terrain(painted(tmp_path, "a", 1)), truth, TerrainConfig(), start=(0, 0))
    other = read_terrain(painted(tmp_path, "b", 2, side=40))
    found = ratios(other, truth, result.model.cost_grid(other), 4)
    assert found.mean() <= 1.01 and (found <= 1.02).mean() >= 0.99


def test_the_agent_never_imports_the_world():
    src = Path(steerable.__file__).parent
    agent_modules = [  # what learns, and what steers by what it learned
        "steerable.methods.terrain.agent",
        "steerable.methods.terrain.shade",
        "steerable.methods.terrain.effects",
        "steerable.evaluation.policies",
    ]
    seen, todo = set(), list(agent_modules)
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        path = src.joinpath(*module.split(".")[1:]).with_suffix(".py")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("steerable."):
                todo.append(node.module)
            elif isinstance(node, ast.Import):
                todo += [a.name for a in node.names if a.name.startswith("steerable.")]
    assert {"steerable.maps.terrain", "steerable.planning.effects"} <= seen  # the walk follows imports
    assert not {m for m in seen if m.startswith("steerable.envs")}, sorted(seen)


def test_a_world_changed_after_training_changes_nothing_until_the_observed_costs_differ(tmp_path):
    map_file = painted(tmp_path, "m", 1)
    rows = map_file.read_text().splitlines()
    for y, pocket in ((40, "@@@"), (41, "@Q@"), (42, "@@@")):  # a kind in a pocket the walk can never reach
        rows[4 + y] = pocket + rows[4 + y][3:]
    map_file.write_text("\n".join(rows) + "\n")
    terrain = read_terrain(map_file)
    world = {**LAKES, "terrain": {**LAKES["terrain"], "Q": {"cost": 1.0}}}
    path = world_file(tmp_path, world)
    first = train_terrain(terrain, path, TerrainConfig(seed=3), start=(0, 0))
    run = load_run(save_run(terrain_run(first), tmp_path / "run"))
    planned = run.controller("costs", run.layout).planned_path((0, 0), (47, 47)).tolist()
    # the world file changed on disk: the run never reads it, its plan stays
    world_file(tmp_path, {**world, "terrain": {**world["terrain"], ".": {"cost": 9.0}}})
    assert load_run(tmp_path / "run").controller("costs", run.layout).planned_path((0, 0), (47, 47)).tolist() == planned
    # a world that differs where the walk never steps: the same observations, the same walk, the same costs
    pocket = train_terrain(
        terrain,
        world_of({**world, "terrain": {**world["terrain"], "Q": {"cost": 0.1}}}, source="w"),
        TerrainConfig(seed=3),
        start=(0, 0),
    )
    assert pocket.path == first.path and pocket.model.to_dict() == first.model.to_dict()
    # a world whose observed costs differ: learned and planned anew
    dearer = world_of({**world, "terrain": {**world["terrain"], "F": {"cost": 0.3}}}, source="w")
    changed = train_terrain(terrain, dearer, TerrainConfig(seed=3), start=(0, 0))
    assert changed.model.to_dict() != first.model.to_dict()
    replanned = WeightedController(terrain.grid_map, changed.model.cost_grid(terrain), 4).planned_path((0, 0), (47, 47))
    assert replanned.tolist() != planned


def test_a_run_refuses_a_map_with_a_kind_it_never_learned(tmp_path):
    truth = world_of({**LAKES, "terrain": {**LAKES["terrain"], "Q": {"cost": 1.0}}}, source="w")
    run = load_run(
        save_run(
            terrain_run(train_terrain(painted(tmp_path, "m", 1), truth, TerrainConfig(), start=(0, 0))), tmp_path / "r"
        )
    )
    other = tmp_path / "q.txt"
    other.write_text("S.Q\n...\n")
    with pytest.raises(InputError, match=r"the kind 'Q' \(first at \[2, 0\]\) was never stepped on"):
        run.terrain_map(other)


def test_the_explorer_stops_early_where_kinds_are_few_and_noiseless():
    terrain = terrain_of_colours(np.full((30, 30, 3), 120, dtype=np.uint8), "grey")
    model = KindCosts()
    explorer = TerrainExplorer(terrain, model, 4)
    position, steps = (0, 0), 0
    while (action := explorer.act(position)) is not None:
        landed = terrain.grid_map.step(position, action)[0]
        explorer.observe(position, action, landed, 2.0)
        position, steps = landed, steps + 1
    assert steps == model.least and model.learned("#787878") == 2.0


def test_the_shade_network_predicts_shades_it_never_stepped_on_where_a_table_cannot(tmp_path):
    letters = read_terrain(painted(tmp_path, "m", 1, side=64))
    pixels, costs = shaded_terrain(letters, 1)
    terrain = terrain_of_colours(pixels, "shaded")
    np.save(tmp_path / "c.npy", costs)
    (tmp_path / "w.json").write_text(json.dumps({"costs": "c.npy", "noise": 0.1}))
    truth = world_of({"costs": "c.npy", "noise": 0.1}, source=tmp_path / "w.json")
    result = train_terrain(terrain, truth, TerrainConfig(model="shade"), start=(0, 0))
    model = result.model
    assert isinstance(model, ShadeCosts) and result.summary["env_steps"] < 0.2 * result.summary["region_cells"]
    network = ratios(terrain, truth, model.cost_grid(terrain), 4)
    table = ratios(terrain, truth, colour_table(model, terrain), 4)
    assert network.mean() <= 1.01 and table.mean() > network.mean() + 0.02
    again = ShadeCosts.from_dict(json.loads(json.dumps(model.to_dict())), source="x")
    assert np.allclose(again.cost_grid(terrain)[terrain.passable], model.cost_grid(terrain)[terrain.passable])


def test_the_command_line_trains_steers_and_measures_a_terrain_run(tmp_path, capsys):
    map_file, world = painted(tmp_path, "m", 1), world_file(tmp_path, LAKES)
    run = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "terrain",
                "--map",
                str(map_file),
                "--world",
                str(world),
                "--start",
                "0,0",
                "--moves",
                "8",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    assert json.loads((run / "summary.json").read_text())["env_steps"] > 0
    scen = tmp_path / "s.json"
    scen.write_text(
        json.dumps({"scenarios": [{"name": "a", "start": [0, 0], "subgoals": [[40, 10]], "target": [47, 47]}]})
    )
    out = tmp_path / "e.json"
    assert main(["evaluate", str(run), "--scenarios", str(scen), "--world", str(world), "--json", str(out)]) == 0
    row = json.loads(out.read_text())["scenarios"][0]
    assert row["success"] and row["path"] and row["optimal_ratio"] == pytest.approx(row["cost"] / row["optimal_cost"])
    assert row["optimal_ratio"] <= 1.02
    assert (
        main(
            [
                "evaluate",
                "--oracle",
                "--map",
                str(map_file),
                "--scenarios",
                str(scen),
                "--world",
                str(world),
                "--moves",
                "8",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    oracle = json.loads(out.read_text())["scenarios"][0]
    assert oracle["optimal_ratio"] == pytest.approx(1.0) and oracle["cost"] == pytest.approx(row["optimal_cost"])
    weights = tmp_path / "w.npy"
    np.save(weights, world_of(LAKES, source="w").cell_costs(read_terrain(map_file)))
    assert (
        main(
            [
                "evaluate",
                "--oracle",
                "--map",
                str(map_file),
                "--scenarios",
                str(scen),
                "--weights",
                str(weights),
                "--world",
                str(world),
                "--moves",
                "8",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    assert json.loads(out.read_text())["scenarios"][0]["cost"] == pytest.approx(oracle["cost"])
    capsys.readouterr()
    assert main(["steer", str(run), "--start", "0,0", "--target", "47,47", "--world", str(world)]) == 0
    assert "optimal cost" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("world", "message"),
    [
        ({"terrain": {".": {"cost": 1.0}}}, "is not a kind the world"),
        ({"terrain": {".": {"cost": -1}}}, "needs a cost above 0"),
    ],
)
def test_bad_terrain_input_is_one_line_and_status_2(tmp_path, capsys, world, message):
    map_file = painted(tmp_path, "m", 1)
    code = main(
        [
            "train",
            "terrain",
            "--map",
            str(map_file),
            "--world",
            str(world_file(tmp_path, world)),
            "--start",
            "0,0",
            "--out",
            str(tmp_path / "r"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_maps_terrain_paints_a_map(tmp_path, capsys):
    (tmp_path / "in.txt").write_text("\n".join(["." * 30] * 20) + "\n")
    assert (
        main(["maps", "terrain", "--map", str(tmp_path / "in.txt"), "--seed", "2", "--out", str(tmp_path / "t.map")])
        == 0
    )
    assert read_terrain(tmp_path / "t.map").width == 30 and "kinds of ground" in capsys.readouterr().out


def test_a_painted_benchmark_map_trains_without_a_start_and_draws_its_scenarios_on_its_kinds(tmp_path, capsys):
    """A Moving AI map's S is swamp, not a start: the walk starts on the first cell of the largest region.
    `scenarios random --world` draws on every kind the world names (W included, which the benchmark's rules
    block), and refuses a map with a kind it does not name; `steer --png` draws the path over the kinds."""
    map_file, world = painted(tmp_path, "m", 3), world_file(tmp_path, ROADS)
    run, scen = tmp_path / "run", tmp_path / "s.json"
    assert main(["train", "terrain", "--map", str(map_file), "--world", str(world), "--out", str(run)]) == 0
    assert json.loads((run / "config.json").read_text())["start"] == [0, 0]
    argv = ["scenarios", "random", "--map", str(map_file), "--count", "20", "--seed", "1", "--out", str(scen)]
    assert main([*argv, "--world", str(world)]) == 0
    drawn = json.loads(scen.read_text())
    cells = [tuple(p) for s in drawn["scenarios"] for p in (s["start"], *s["subgoals"], s["target"])]
    terrain = read_terrain(map_file)
    assert all(terrain.grid_map.is_free(p) for p in cells)
    assert {terrain.label_at(p) for p in cells} >= {".", "F"}
    capsys.readouterr()
    assert main([*argv, "--world", str(world_file(tmp_path, {"terrain": {".": {"cost": 1}}}, "only"))]) == 2
    assert "is not a kind the world" in capsys.readouterr().err
    out = tmp_path / "e.json"
    assert main(["evaluate", str(run), "--scenarios", str(scen), "--world", str(world), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["summary"]["mean_optimal_ratio"] <= 1.01
    png = tmp_path / "p.png"
    steer = ["steer", str(run), "--start", "0,0", "--target", "47,47", "--world", str(world), "--png", str(png)]
    assert main(steer) == 0
    assert png.stat().st_size > 0 and "cost" in capsys.readouterr().out
