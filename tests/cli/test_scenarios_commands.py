"""`steerable scenarios list|draw|random`: each action works, and each takes only its own flags (another
action's flag is refused by the parser: exit 2, one line naming it, nothing written)."""

import json

import pytest

from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import load_keydoor_scenarios, load_scenarios, shipped_sets

PNG = b"\x89PNG\r\n\x1a\n"


def test_list_prints_one_line_per_shipped_set(cli):
    code, out, err = cli("scenarios", "list")
    lines = out.splitlines()
    assert code == 0 and err == "" and [line.split()[0] for line in lines] == shipped_sets()
    assert "grid-26       26 scenarios on a 20x20 map with 0 walls" in lines
    assert f"keydoor      {len(load_keydoor_scenarios('keydoor')):>3} scenarios through the 4 key-door stages" in lines


@pytest.mark.parametrize(("source", "oracle"), [("four-rooms", True), ("grid-26", False), ("keydoor", True)])
def test_draw_writes_a_picture(tmp_path, cli, source, oracle):
    png = tmp_path / "set.png"
    code, out, _ = cli("scenarios", "draw", source, "--png", png, *(["--oracle"] if oracle else []))
    assert code == 0 and out == f"wrote {png}\n" and png.read_bytes()[:8] == PNG


def test_random_writes_the_seeded_set(tmp_path, cli):
    out_file = tmp_path / "held-out.json"
    code, out, _ = cli("scenarios", "random", "--count", 7, "--seed", 5, "--out", out_file)
    assert code == 0 and out == f"wrote {out_file}: 7 scenarios on a 20x20 map with 0 walls (seed 5)\n"
    written = load_scenarios(out_file)
    assert written.scenarios == random_scenarios(written.grid_map, count=7, seed=5).scenarios
    code, _, _ = cli("scenarios", "random", "--out", tmp_path / "defaults.json")
    assert code == 0 and len(json.loads((tmp_path / "defaults.json").read_text())["scenarios"]) == 40


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["list", "--count", "3"], "unrecognized arguments: --count 3"),
        (["list", "--png", "x.png"], "unrecognized arguments: --png x.png"),
        (["draw", "grid-26", "--png", "x.png", "--seed", "3"], "unrecognized arguments: --seed 3"),
        (["draw", "grid-26", "--png", "x.png", "--env", "keydoor"], "unrecognized arguments: --env keydoor"),
        (["random", "--out", "x.json", "--oracle"], "unrecognized arguments: --oracle"),
        (["random", "--out", "x.json", "--png", "x.png"], "unrecognized arguments: --png x.png"),
        (["random", "grid-26", "--out", "x.json"], "unrecognized arguments: grid-26"),
        (["random", "--out", "x.json", "--count", "0"], "--count: must be 1 or more, got 0"),
        ([], "required: ACTION"),
        (["lst"], "invalid choice: 'lst'"),
        (["draw", "grid-26"], "give a scenario file or set name and --png FILE"),
        (["random"], "scenarios random: give --out FILE"),
    ],
)
def test_bad_flags_exit_2_with_one_line(tmp_path, cli_exit_2, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    assert cli_exit_2(["scenarios", *argv], fragment).startswith("steerable: error: ")
    assert list(tmp_path.iterdir()) == []


def test_random_in_a_world_with_ledges_draws_only_scenarios_that_can_be_walked(tmp_path, cli):
    """A row of rock entered only southwards (thaw's R) splits the map: down is a way, up is none. Drawn as if
    the ledge were two-way, some scenarios would ask for the way up; in a world with one-way cells every leg of
    every scenario drawn can be walked, in the file's order."""
    from steerable.envs.world import read_world
    from steerable.maps.terrain import read_terrain
    from steerable.planning.effects import walkable

    map_file = tmp_path / "ledge.txt"
    map_file.write_text("........\n........\nRRRRRRRR\n........\n........\n")
    terrain = read_terrain(map_file, kinds=read_world("thaw").letters)
    truth = read_world("thaw").cell_effects(terrain)
    legs = lambda s: [s.start, *s.subgoals, s.target]  # noqa: E731
    plain = random_scenarios(terrain.grid_map, count=12, seed=3)
    assert not all(walkable(truth, legs(s)) for s in plain.scenarios)  # the draw alone would ask for the way up
    out_file = tmp_path / "s.json"
    code, out, _ = cli(
        "scenarios", "random", "--map", map_file, "--world", "thaw", "--count", "12", "--seed", "3", "--out", out_file
    )
    assert code == 0 and out.startswith(f"wrote {out_file}: 12 scenarios")
    drawn = load_scenarios(str(out_file), grid_map=terrain.grid_map)
    assert len(drawn) == 12 and all(walkable(truth, legs(s)) for s in drawn.scenarios)
