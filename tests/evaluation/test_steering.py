"""`steerable evaluate --scen`: a Moving AI query file, every query a scenario from start to goal in the file's
order, each row with its path, cost, optimum and ratio; pockets answered as such; bad input one line."""

import json

import pytest

from tests.helpers import movingai, needs_movingai

POCKET_MAP = "type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n"
POCKET_SCEN = "version 1\n0\tpocket.map\t5\t3\t0\t0\t1\t2\t2.41421356\n0\tpocket.map\t5\t3\t0\t0\t4\t0\t4.00000000\n"


@needs_movingai
def test_the_oracle_answers_every_query_in_the_files_order(cli, tmp_path):
    out = tmp_path / "q.json"
    code, stdout, _ = cli(
        "evaluate", "--oracle", "--scen", movingai("maze-32-32-2-random-1.scen"), "--limit", "20", "--json", out
    )
    assert code == 0 and "20 scenarios, success 100%" in stdout
    data = json.loads(out.read_text())
    rows = data["scenarios"]
    assert [r["name"] for r in rows] == [f"line-{k}" for k in range(2, 22)]
    lines = (movingai("maze-32-32-2-random-1.scen")).read_text().splitlines()[1:21]
    for row, line in zip(rows, lines, strict=True):
        fields = line.split("\t")
        assert row["path"][0] == [int(fields[4]), int(fields[5])] and row["path"][-1] == [
            int(fields[6]),
            int(fields[7]),
        ]
        assert row["cost"] == row["optimal_cost"] == len(row["path"]) - 1 and row["optimal_ratio"] == 1.0
        assert row["cost"] >= float(fields[8]) - 1e-6  # 4 moves never beat the file's 8-move optimum
    assert data["meta"]["moves"] == 4


def test_a_query_no_path_answers_is_its_own_row(cli, tmp_path):
    (tmp_path / "pocket.map").write_text(POCKET_MAP)
    scen = tmp_path / "pocket.scen"
    scen.write_text(POCKET_SCEN)
    out = tmp_path / "q.json"
    code, stdout, _ = cli("evaluate", "--oracle", "--scen", scen, "--json", out)
    assert code == 0 and "no path" in stdout
    inside, across = json.loads(out.read_text())["scenarios"]
    assert inside["success"] and inside["cost"] == inside["optimal_cost"] == 3.0
    assert not across["success"] and across["optimal_cost"] is None and across["optimal_ratio"] is None
    assert across["reason"] == "no path: the target [4, 0] lies in a region the start [0, 0] does not join"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--limit", "3", "--scenarios", "grid-26"], "not allowed with argument"),
        (["--order", "nearest"], "--order is for --scenarios"),
        (["--limit", "0"], "must be 1 or more"),
        (["--map", "{tmp}/absent.map"], "absent.map"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(cli_exit_2, tmp_path, extra, message):
    (tmp_path / "pocket.map").write_text(POCKET_MAP)
    scen = tmp_path / "pocket.scen"
    scen.write_text(POCKET_SCEN)
    argv = ["evaluate", "--oracle", "--scen", str(scen), *(a.format(tmp=tmp_path) for a in extra)]
    cli_exit_2(argv, message)


def test_a_scen_without_its_map_beside_it_is_refused(cli_exit_2, tmp_path):
    scen = tmp_path / "pocket.scen"
    scen.write_text(POCKET_SCEN)
    cli_exit_2(["evaluate", "--oracle", "--scen", str(scen)], "pocket.map")


@needs_movingai
@pytest.mark.slow
@pytest.mark.parametrize("name", ["room-64-64-8", "Berlin_1_256"])
def test_a_train_maps_run_steers_a_real_map_end_to_end(small_maps_run, cli, tmp_path, name):
    """Learned on generated maps of 7-12 cells a side, steered on the benchmark's maps, never seen: a room
    map and a 256 x 256 city (A* over the learned move model)."""
    out = tmp_path / "q.json"
    code, _, _ = cli(
        "evaluate", small_maps_run, "--scen", movingai(f"{name}-random-1.scen"), "--limit", "30", "--json", out
    )
    assert code == 0
    data = json.loads(out.read_text())
    assert data["summary"]["success_rate"] >= 0.95
    assert data["summary"]["mean_optimal_ratio"] <= 1.05
    for row in data["scenarios"]:  # every move legal: one step to a free cell
        for (x, y), (nx, ny) in zip(row["path"], row["path"][1:], strict=False):
            assert abs(nx - x) + abs(ny - y) == 1


@needs_movingai
def test_the_eight_move_oracle_walks_the_files_optimal_lengths(cli, tmp_path):
    from steerable.maps.movingai import read_scen

    out = tmp_path / "q.json"
    scen_path = movingai("den312d-random-1.scen")
    code, _, _ = cli("evaluate", "--oracle", "--scen", scen_path, "--moves", "8", "--limit", "60", "--json", out)
    assert code == 0
    data = json.loads(out.read_text())
    scen = read_scen(scen_path)
    assert data["meta"]["moves"] == 8
    for row, query in zip(data["scenarios"], scen.queries, strict=False):
        assert row["optimal_cost"] == query.optimal
        assert abs(row["cost"] - query.optimal) <= scen.tolerance_of(query.optimal)


@needs_movingai
@pytest.mark.slow
def test_an_eight_move_run_steers_a_real_map_at_the_files_optimum(cli, tmp_path):
    """`train maps --moves 8` (its default 1,500 maps, about 45 s here), then 30 queries of maze-32-32-2: the
    benchmark's move rules, its optimal lengths."""
    run = tmp_path / "run8"
    code, _, _ = cli("train", "maps", "--moves", "8", "--out", run)
    assert code == 0
    out = tmp_path / "q.json"
    code, _, _ = cli("evaluate", run, "--scen", movingai("maze-32-32-2-random-1.scen"), "--limit", "30", "--json", out)
    data = json.loads(out.read_text())
    assert code == 0 and data["meta"]["moves"] == 8
    assert data["summary"]["success_rate"] >= 0.95 and data["summary"]["mean_optimal_ratio"] <= 1.05
    from steerable.maps.grid_map import MOVES_8, GridMap

    grid_map = GridMap.from_file(movingai("maze-32-32-2.map"))
    for row in data["scenarios"]:  # every move legal: one of the eight, no corner cut
        for (x, y), (nx, ny) in zip(row["path"], row["path"][1:], strict=False):
            assert grid_map.step((x, y), MOVES_8.index((nx - x, ny - y))) == ((nx, ny), False)


def test_moves_are_the_runs_or_the_oracles(cli_exit_2, small_maps_run, tmp_path):
    (tmp_path / "pocket.map").write_text(POCKET_MAP)
    scen = tmp_path / "pocket.scen"
    scen.write_text(POCKET_SCEN)
    cli_exit_2(["evaluate", str(small_maps_run), "--scen", str(scen), "--moves", "8"], "moves it learned")
    cli_exit_2(["evaluate", "--oracle", "--scenarios", "grid-26", "--moves", "8"], "are for --scen")
    cli_exit_2(["train", "grid", "--out", str(tmp_path / "g"), "--moves", "8"], "--moves is not a flag of it")
    cli_exit_2(
        ["train", "maps", "--out", str(tmp_path / "m"), "--moves", "8", "--config", str(_sil(tmp_path))], "td loss"
    )


def _sil(tmp_path):
    path = tmp_path / "sil.json"
    path.write_text('{"loss": "sil"}')
    return path
