"""The command line's contract: exit codes, one-line errors, JSON output; in-process and through the script."""

import io
import json
import shutil
import subprocess
import sys

import pytest

from steerable.cli import main

GOOD = {"scenarios": [{"name": "a", "start": [0, 0], "subgoals": [[5, 5]], "target": [19, 19]}]}


def _write(tmp_path, name, content):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def test_oracle_table_and_json(tmp_path, cli):
    out_file = tmp_path / "res" / "oracle.json"
    code, out, err = cli("evaluate", "--oracle", "--scenarios", "grid-26", "--json", str(out_file))
    assert code == 0 and err == ""
    assert "success 100%" in out and "mean steps/optimal 1.000" in out
    data = json.loads(out_file.read_text())
    assert data["summary"]["n"] == 26 and data["summary"]["success_rate"] == 1.0
    assert all(s["steps"] == s["optimal_steps"] for s in data["scenarios"])


def test_oracle_on_a_walled_map_file(tmp_path, cli):
    map_file = _write(tmp_path, "m.txt", "S.#..\n..#..\n.....\n..#.G\n")
    scen = _write(
        tmp_path, "s.json", {"scenarios": [{"name": "w", "start": [0, 0], "subgoals": [[4, 0]], "target": [0, 3]}]}
    )
    code, out, _ = cli("evaluate", "--oracle", "--scenarios", str(scen), "--map", str(map_file), "--order", "optimal")
    assert code == 0 and "success 100%" in out


BAD_SCENARIOS = [
    ("malformed.json", '{"scenarios": [', "not valid JSON"),
    ("binary.json", b"\x00\xff\xfe\x89", "not a UTF-8"),
    ("empty.json", {"scenarios": []}, "empty"),
    ("unknown.json", {"scenarios": [{"name": "a", "start": [0, 0], "target": [1, 1], "speed": 2}]}, "'speed'"),
    ("type.json", {"scenarios": [{"name": "a", "start": "0,0", "target": [1, 1]}]}, "'start'"),
    ("off.json", {"scenarios": [{"name": "a", "start": [0, 0], "target": [20, 1]}]}, "off the 20x20 map"),
    (
        "mismatch.json",
        {"map": ["..", ".."], "scenarios": [{"name": "a", "start": [0, 0], "target": [1, 1]}]},
        "but the run uses",
    ),
]


@pytest.mark.parametrize(("name", "content", "fragment"), BAD_SCENARIOS)
def test_bad_scenario_files_exit_2_with_one_line(tmp_path, cli, name, content, fragment):
    path = _write(tmp_path, name, content)
    map_file = _write(tmp_path, "grid.txt", "\n".join(["." * 20] * 20))
    code, out, err = cli("evaluate", "--oracle", "--scenarios", str(path), "--map", str(map_file))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("steerable: error: ") and fragment in err
    assert name in err


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["evaluate", "--oracle", "--scenarios", "nope.json"], "no such file"),
        (["evaluate", "--oracle", "--scenarios", "grid-26", "--order", "fastest"], "invalid choice"),
        (["evaluate", "--oracle"], "--scenarios"),
        (["evaluate", "--scenarios", "grid-26"], "--oracle"),
        (["evaluate", "--oracle", "--scenarios", "grid-26", "--map", "missing.txt"], "no such map file"),
        (["fly"], "invalid choice"),
        ([], "required"),
        (["scenarios", "draw", "grid-26"], "--png"),
    ],
)
def test_bad_flags_exit_2_with_one_line(cli, argv, fragment):
    code, _out, err = cli(*argv)
    assert code == 2 and err.count("\n") == 1 and fragment in err and "Traceback" not in err


def test_bad_input_keeps_what_was_written(tmp_path, cli):
    out_file = _write(tmp_path, "keep.json", '{"kept": true}')
    bad = _write(tmp_path, "bad.json", "{")
    code, _, _ = cli("evaluate", "--oracle", "--scenarios", str(bad), "--json", str(out_file))
    assert code == 2 and out_file.read_text() == '{"kept": true}'


def test_scenarios_list_and_draw(tmp_path, cli):
    code, out, _ = cli("scenarios", "list")
    assert code == 0 and "grid-26" in out and "26 scenarios" in out and "grid-20" in out
    png = tmp_path / "g.png"
    code, _, _ = cli("scenarios", "draw", "four-rooms", "--png", str(png), "--oracle")
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_console_script_exit_codes_and_no_traceback(tmp_path):
    exe = shutil.which("steerable") or str(__import__("pathlib").Path(sys.executable).parent / "steerable")
    bad = _write(tmp_path, "bad.json", "[1, 2")
    proc = subprocess.run([exe, "evaluate", "--oracle", "--scenarios", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == "" and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr
    proc = subprocess.run([exe, "evaluate", "--oracle", "--scenarios", "grid-20"], capture_output=True, text=True)
    assert proc.returncode == 0 and "success 100%" in proc.stdout


def test_python_m_writes_everything_before_it_ends(tmp_path):
    """``python -m steerable.cli`` ends by os._exit (no interpreter teardown): what it printed and wrote is whole."""
    out = tmp_path / "report.json"
    argv = [sys.executable, "-m", "steerable.cli", "evaluate", "--oracle", "--scenarios", "grid-20", "--json", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.splitlines()[-1] == f"wrote {out}"
    assert len(json.loads(out.read_text())["scenarios"]) == 20


def test_a_reader_that_left_ends_the_command_quietly(monkeypatch, capsys):
    class LeftPipe(io.StringIO):
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", LeftPipe())
    assert main(["scenarios", "list"]) == 141
    assert capsys.readouterr().err == ""


def test_version_is_the_installed_package_version(capsys):
    import importlib.metadata

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"steerable {importlib.metadata.version('steerable')}"
