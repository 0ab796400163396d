"""`steerable bench planning`: every planner answers every query on the same map with the same cost, each
timed; the learned move model's pass over the map is reported apart; bad input is one line, exit 2."""

import json

from steerable.maps.generate import generate_map


def test_every_planner_agrees_on_every_query(small_maps_run, cli, map_file, tmp_path):
    path = map_file(generate_map("maze", 24, 20, 5), "maze.txt")
    out = tmp_path / "plan.json"
    code, stdout, _ = cli("bench", "planning", small_maps_run, "--map", path, "--queries", "12", "--json", out)
    assert code == 0 and "ours / pyastar2d" in stdout
    data = json.loads(out.read_text())
    assert data["moves"] == 4 and data["model_seconds"] > 0 and len(data["queries"]) == 12
    for row in data["queries"]:
        costs = {name: row[name]["cost"] for name in ("ours", "astar", "pyastar2d", "bfs", "value_iteration")}
        assert len(set(costs.values())) == 1, costs  # a maze: one shortest length, whoever finds it
        assert all(row[name]["seconds"] > 0 for name in costs)
    summary = data["summary"]
    assert summary["ours"]["costs_equal_astar"] == summary["value_iteration"]["queries"] == 12
    assert summary["ours_over_pyastar2d"] == summary["ours"]["mean_ms"] / summary["pyastar2d"]["mean_ms"]


def test_bad_input_is_one_line_and_exit_2(small_grid_run, small_maps_run, cli_exit_2, map_file, tmp_path):
    path = map_file(generate_map("rooms", 16, 16, 1), "rooms.txt")
    out = str(tmp_path / "plan.json")
    cli_exit_2(["bench", "planning", str(small_grid_run), "--map", str(path), "--json", out], "not a train-maps run")
    cli_exit_2(["bench", "planning", str(small_maps_run), "--map", str(path), "--moves", "8", "--json", out], "--moves")
    cli_exit_2(["bench", "--quick"], "--out DIR is required")
    assert not (tmp_path / "plan.json").exists()


def test_the_summary_counts_what_each_planner_timed():
    from steerable.bench.planners import planning_summary

    rows = [
        {
            "astar": {"seconds": 0.002, "cost": 5.0},
            "ours": {"seconds": 0.004, "cost": 5.0},
            "pyastar2d": {"seconds": 0.001, "cost": 5.0},
            "value_iteration": {"seconds": 0.5, "cost": 5.0},
        },
        {
            "astar": {"seconds": 0.004, "cost": 7.0},
            "ours": {"seconds": 0.002, "cost": 9.0},
            "pyastar2d": {"seconds": 0.003, "cost": 7.0},
        },
    ]
    summary = planning_summary(rows, ["ours", "astar", "pyastar2d", "value_iteration"])
    assert summary["ours"] == {"median_ms": 3.0, "mean_ms": 3.0, "costs_equal_astar": 1, "queries": 2}
    assert summary["value_iteration"]["queries"] == 1 and summary["value_iteration"]["mean_ms"] == 500.0
    assert summary["ours_over_pyastar2d"] == 3.0 / 2.0 and summary["queries"] == 2
