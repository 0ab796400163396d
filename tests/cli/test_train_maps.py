"""`steerable train maps`, then `evaluate` and `steer` on maps the run never saw; bad input is one line, exit 2."""

import json

import pytest

from steerable.cli import main
from steerable.maps.generate import generate_map
from steerable.planning.bfs import distance


@pytest.fixture()
def maze(map_file):
    grid_map = generate_map("maze", 32, 32, 77)
    return grid_map, map_file(grid_map, "maze.txt")


def test_evaluate_steers_on_the_files_own_unseen_map(small_maps_run, maze, tmp_path, cli):
    grid_map, _ = maze
    far = max(grid_map.free_cells, key=lambda c: distance(grid_map, (0, 0), c))
    assert distance(grid_map, (0, 0), far) > 100  # longer than the default budget of 100 steps
    scenarios = {
        "map": grid_map.to_rows(),
        "scenarios": [
            {"name": "far", "start": [0, 0], "subgoals": [list(far)], "target": [0, 0]},
            {"name": "near", "start": [0, 0], "subgoals": [], "target": list(grid_map.free_cells[5])},
        ],
    }
    file = tmp_path / "s.json"
    file.write_text(json.dumps(scenarios))
    out_json = tmp_path / "r.json"
    code, _, err = cli("evaluate", small_maps_run, "--scenarios", file, "--json", out_json)
    assert code == 0, err
    summary = json.loads(out_json.read_text())["summary"]
    assert summary["success_rate"] == 1.0 and summary["mean_optimal_ratio"] == 1.0


def test_steer_on_a_map_file(small_maps_run, maze, cli):
    _, path = maze
    code, out, err = cli("steer", small_maps_run, "--map", path, "--start", "0,0", "--via", "30,30", "--target", "0,30")
    assert code == 0, err
    assert "success" in out and "ratio 1.00" in out


def test_a_run_for_one_map_still_refuses_another(small_grid_run, maze, cli):
    _, path = maze
    code, _, err = cli("steer", small_grid_run, "--map", path, "--start", "0,0", "--target", "2,0")
    assert code == 2 and "not the map the run was trained on" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "maps", "--out", "{tmp}/x", "--map", "{map}"], "--map is not a flag of it"),
        (["train", "maps", "--out", "{tmp}/x", "--config", "{bad_config}"], "unknown setting 'walkers'"),
        (
            ["steer", "{run}", "--map", "{map}", "--start", "0,0", "--target", "1,1", "--controller", "policy"],
            "steer: a maps run steers only by its sub-goal network (--controller subgoal)",
        ),
        (["steer", "{run}", "--map", "{big}", "--start", "0,0", "--target", "1,0"], "up to 4096 x 4096"),
        (["steer", "{run}", "--map", "{map}", "--start", "1,1", "--target", "0,0"], "--start"),
        (["evaluate", "{run}", "--scenarios", "keydoor"], "not key-door"),
        (["evaluate", "{run}", "--scenarios", "keydoor", "--controller", "policy"], "sub-goal network"),
        (["evaluate", "{run}", "--scenarios", "grid-26", "--controller", "policy"], "sub-goal network"),
        (["diagnose", "{run}"], "a maps run has no sub-goal network"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(small_maps_run, maze, tmp_path, cli, argv, message):
    _, path = maze
    bad_config = tmp_path / "c.json"
    bad_config.write_text('{"walkers": 3}')
    big = tmp_path / "big.txt"
    big.write_text("\n".join(["." * 4097] * 3) + "\n")
    fill = {"tmp": tmp_path, "map": path, "run": small_maps_run, "bad_config": bad_config, "big": big}
    code, _, err = cli(*[a.format(**fill) for a in argv])
    assert code == 2 and err.count("\n") == 1, err
    assert message in err


def test_a_corrupt_checkpoint_is_one_line(small_maps_run, tmp_path, cli):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(small_maps_run, copy)
    (copy / "subgoal.safetensors").write_bytes(b"not a checkpoint")
    code, _, err = cli("evaluate", copy, "--scenarios", "grid-26")
    assert code == 2 and "corrupt checkpoint" in err


def test_a_train_maps_run_steers_the_shipped_grid_too(small_maps_run, cli):
    code, out, err = cli("evaluate", small_maps_run, "--scenarios", "grid-26")
    assert code == 0, err
    assert "success 100%" in out


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ({"walk_factor": float("nan")}, "walk_factor"),
        ({"walk_factor": 0}, "walk_factor"),
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"explore_epsilon": 2.0}, "explore_epsilon"),
        ({"seed": -1}, "seed"),
        ({"task": "keydoor"}, "but training maps"),
    ],
)
def test_a_maps_config_out_of_range_is_one_line(tmp_path, cli, setting, message):
    config = tmp_path / "c.json"
    config.write_text(json.dumps(setting))
    code, _, err = cli("train", "maps", "--out", tmp_path / "r", "--config", config)
    assert code == 2 and err.count("\n") == 1 and message in err


def test_train_maps_accepts_its_own_task_in_a_config(tmp_path, cli):
    config = tmp_path / "c.toml"
    config.write_text('task = "maps"\nepisodes = 5\n')
    code, out, err = cli("train", "maps", "--out", tmp_path / "r", "--config", config)
    assert code == 0, err
    assert "trained on 5 maps" in out


def test_the_readme_flow_random_scenarios_on_a_big_maze_fit_their_budget(small_maps_run, tmp_path, cli):
    maze, scenarios = tmp_path / "maze.txt", tmp_path / "maze.json"
    assert main(["maps", "generate", "--kind", "maze", "--size", "32", "--seed", "7", "--out", str(maze)]) == 0
    assert main(["scenarios", "random", "--map", str(maze), "--count", "8", "--out", str(scenarios)]) == 0
    budget = json.loads(scenarios.read_text())["budget_per_subgoal"]
    assert budget > 100  # twice the maze's longest shortest path: no leg outruns it
    code, out, err = cli("evaluate", small_maps_run, "--scenarios", scenarios)
    assert code == 0, err
    assert "success 100%" in out and "mean steps/optimal 1.000" in out
