"""`steerable train` and `steerable evaluate RUN`: output, and bad runs, flags and files exiting 2."""

import json

import pytest

from steerable.cli import main

TINY = {"episodes": 60, "max_steps": 24, "subgoal_updates_after": 10, "subgoal_batch": 64}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    map_file = folder / "six.txt"
    map_file.write_text("......\n......\n......\n......\n......\n.....S\n".replace("......\n", "G.....\n", 1))
    config = folder / "tiny.json"
    config.write_text(json.dumps(TINY))
    code = main(
        ["train", "grid", "--out", str(folder / "run"), "--map", str(map_file), "--config", str(config), "--seed", "1"]
    )
    assert code == 0
    return folder


def test_train_writes_a_complete_run(trained):
    run = trained / "run"
    for name in (
        "config.json",
        "policy.safetensors",
        "subgoal.safetensors",
        "inverse.safetensors",
        "rnd.safetensors",
        "metrics.jsonl",
        "visits.json",
        "summary.json",
    ):
        assert (run / name).is_file(), name
    assert any((run / "tb").iterdir())
    header = json.loads((run / "config.json").read_text())
    assert header["config"]["episodes"] == 60 and header["config"]["seed"] == 1
    assert header["map"][0] == "G....." and len(header["map"]) == 6
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert rows and "charts/success_rate" in rows[-1] and "inverse/accuracy" in rows[-1]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["episodes"] == 60 and "policy_reaches_target" in summary


def test_evaluate_run_json_marks_visited_subgoals(trained, tmp_path, cli):
    scen = tmp_path / "s.json"
    scen.write_text(
        json.dumps({"scenarios": [{"name": "a", "start": [0, 0], "subgoals": [[5, 5], [0, 5]], "target": [5, 0]}]})
    )
    out_file = tmp_path / "r.json"
    code, out, _ = cli("evaluate", trained / "run", "--scenarios", scen, "--json", out_file)
    assert code == 0 and "(subgoal, order nearest)" in out
    result = json.loads(out_file.read_text())["scenarios"][0]
    assert result["subgoals_visited_in_training"][0] is True  # the training start
    code, out, _ = cli("evaluate", trained / "run", "--scenarios", scen, "--controller", "policy")
    assert code == 0 and "(policy," in out


def test_bad_runs_exit_2(trained, tmp_path, cli_exit_2):
    cli_exit_2(["evaluate", tmp_path / "none", "--scenarios", "grid-26"], "no such run directory")
    empty = tmp_path / "empty"
    empty.mkdir()
    cli_exit_2(["evaluate", empty, "--scenarios", "grid-26"], "not a run directory")
    # The run was trained on a 6 x 6 map: grid-26 (no map of its own) does not fit, four-rooms (13 x 13) differs.
    cli_exit_2(["evaluate", trained / "run", "--scenarios", "grid-26"], "off the 6x6 map")
    cli_exit_2(["evaluate", trained / "run", "--scenarios", "four-rooms"], "but the run uses")
    other_map = tmp_path / "other.txt"
    other_map.write_text("S....\n....G\n")
    cli_exit_2(["evaluate", trained / "run", "--scenarios", "grid-26", "--map", other_map], "not the map")
    cli_exit_2(["evaluate", trained / "run", "--oracle", "--scenarios", "grid-26"], "either")


@pytest.mark.parametrize("damage", ["missing", "corrupt", "foreign", "config"])
def test_damaged_checkpoints_exit_2_and_name_the_file(trained, tmp_path, cli_exit_2, damage):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(trained / "run", run)
    if damage == "missing":
        (run / "subgoal.safetensors").unlink()
        fragment = "subgoal.safetensors: missing"
    elif damage == "corrupt":
        (run / "subgoal.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}")
        fragment = "subgoal.safetensors: corrupt"
    elif damage == "foreign":
        shutil.copy(run / "policy.safetensors", run / "subgoal.safetensors")
        fragment = "not a steerable subgoal checkpoint"
    else:
        (run / "config.json").write_text("{")
        fragment = "config.json: corrupt"
    scen = tmp_path / "s.json"
    scen.write_text(json.dumps({"scenarios": [{"name": "a", "start": [0, 0], "target": [5, 0]}]}))
    cli_exit_2(["evaluate", run, "--scenarios", scen], fragment)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["train", "grid", "--out", "X", "--episodes", "0"], "1 or more"),
        (["train", "grid", "--out", "X", "--episodes", "many"], "whole number"),
        (["train", "grid", "--out", "X", "--seed", "-1"], "0 or more"),
        (["train", "maze", "--out", "X"], "invalid choice"),
        (["train", "grid"], "--out"),
        (["train", "grid", "--out", "X", "--map", "missing.txt"], "no such map file"),
        (["train", "grid", "--out", "X", "--config", "missing.json"], "no such config file"),
    ],
)
def test_bad_train_flags_exit_2(cli_exit_2, argv, fragment):
    cli_exit_2(argv, fragment)


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ('{"episodez": 3}', "unknown setting 'episodez'"),
        ('{"episodes": "3"}', "must be int"),
        ('{"editing": "sideways"}', "editing must be one of"),
        ('{"subgoal_objective": "td"}', "subgoal_objective must be one of paths, sil"),
        ('{"subgoal_schedule": "during"}', "the paths objective learns after policy training"),
        ('{"shared": true}', "the shared ablation imitates D_s by SIL"),
        ('{"shared_matched": true}', "shared_matched is a setting of the shared ablation"),
        ('{"count_bonus": -0.1}', "count_bonus must be at least 0"),
        ('{"inverse_inputs": "both"}', "inverse_inputs must be one of offset, pair"),
        ("{", "not valid JSON"),
    ],
)
def test_bad_config_files_exit_2(tmp_path, cli_exit_2, content, fragment):
    config = tmp_path / "c.json"
    config.write_text(content)
    cli_exit_2(["train", "grid", "--out", tmp_path / "r", "--config", config], fragment)
    assert not (tmp_path / "r").exists()


def test_training_into_an_existing_run_is_refused_and_keeps_it(trained, cli_exit_2):
    before = (trained / "run" / "config.json").read_text()
    cli_exit_2(["train", "grid", "--out", trained / "run", "--episodes", "5"], "already holds a run")
    assert (trained / "run" / "config.json").read_text() == before


def test_train_help_lists_every_setting(capsys):
    from dataclasses import fields

    from steerable.config import TrainConfig

    with pytest.raises(SystemExit) as stop:
        main(["train", "grid", "--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    for f in fields(TrainConfig):
        assert f"  {f.name} = " in out, f.name
    assert "near_fraction = 0.75: Share of the K goals drawn from the near future" in out


def test_a_map_larger_than_the_papers_with_its_defaults_says_what_the_run_will_do(cli, tmp_path):
    big = tmp_path / "big.txt"
    big.write_text("\n".join(["S" + "." * 20, *["." * 21] * 20]) + "\n")
    code, _, err = cli("train", "grid", "--map", big, "--episodes", "2", "--out", tmp_path / "paper")
    notice = err.splitlines()[0]
    assert code == 0 and notice.startswith("train grid: 21x21 map with 0 walls, larger than the paper's 20 x 20")
    assert "2 episodes of A2C with SIL and RND" in notice and "`--config places` explores it" in notice
    code, _, err = cli("train", "grid", "--map", big, "--config", "places", "--out", tmp_path / "places")
    assert code == 0 and "larger than the paper's" not in err  # a preset chosen: nothing to say
    assert json.loads((tmp_path / "places" / "config.json").read_text())["config"]["explore_memory"] is True
    code, _, err = cli("train", "grid", "--episodes", "2", "--out", tmp_path / "twenty")
    assert code == 0 and "larger than the paper's" not in err  # the paper's own map
