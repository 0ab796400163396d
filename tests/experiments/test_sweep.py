"""Sweeps: the spec is checked before anything runs, trials land as they finish and --resume reruns none,
the report's intervals are Student's, and the local and Ray backends give the same numbers seed for seed."""

import json
import os

import pytest

from steerable.cli import main
from steerable.errors import InputError
from steerable.experiments.grid import reproduce_grid
from steerable.experiments.parallel import Budget, Runner, run_jobs
from steerable.experiments.sweep import mean_ci, parse_sweep_spec, run_sweep

TINY = {
    "task": "grid",
    "seeds": 2,
    "scenarios": ["grid-26"],
    "base": {"episodes": 200, "subgoal_updates_after": 100},
    "grid": {"subgoal_objective": ["paths", "sil"]},
}
TINY_GRID = Budget(episodes=120, subgoal_updates=20, seeds=1)
TIMINGS = ("train_seconds", "seconds", "started_at", "queued_seconds")


def _numbers(results):
    return [{k: v for k, v in t.items() if k not in TIMINGS} for t in results["trials"]]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"colour": "red"}, "field 'colour': unknown"),
        ({"task": "chess"}, "neither grid, keydoor, maps, a shipped map nor a map file"),
        ({"grid": {}}, "field 'grid': missing or empty"),
        ({"grid": {"subgoal_objective": []}}, "a non-empty list"),
        ({"grid": {"subgoal_objective": "paths"}}, "a non-empty list"),
        ({"grid": {"learning_rate": ["fast"]}}, "learning_rate"),
        ({"grid": {"no_such_setting": [1, 2]}}, "no_such_setting"),
        ({"seeds": 0}, "at least 1"),
        ({"seeds": [1, 1]}, "listed twice"),
        ({"seeds": True}, "a count or a list"),
        ({"scenarios": []}, "non-empty list"),
        ({"scenarios": ["keydoor"]}, "is a key-door set"),
        ({"base": {"seed": 3}}, "set by the sweep itself"),
    ],
)
def test_bad_specs_are_refused_in_one_line(change, message):
    with pytest.raises(InputError, match=message):
        parse_sweep_spec({**TINY, **change}, source="spec.toml")


def test_a_bad_spec_file_exits_2_with_one_line(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('task = "grid"\nseeds = 2\nscenarios = ["grid-26"]\n[grid]\nshaping = "yes"\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "grid.shaping" in err and not (tmp_path / "out").exists()


def test_mean_ci_is_students_interval():
    stat = mean_ci([1.0, 2.0, 3.0])
    assert stat["mean"] == 2.0 and stat["ci95"] == pytest.approx(4.303 * 1.0 / 3**0.5)
    assert mean_ci([0.5]) == {"mean": 0.5, "ci95": None, "n": 1}
    assert mean_ci([None, None])["mean"] is None


def test_trials_land_as_they_finish_and_resume_reruns_none(tmp_path):
    spec = parse_sweep_spec(TINY, source="tiny")
    out = tmp_path / "sweep"
    first = run_sweep(spec, out, runner=Runner(workers=2))
    files = sorted((out / "trials").glob("*.json"))
    assert len(files) == 4 and len(first["summary"]) == 2
    # a kill after two trials: the other two files are gone; resume runs exactly those
    for file in files[2:]:
        file.unlink()
    kept = {f.name: f.stat().st_mtime_ns for f in files[:2]}
    lines = []
    again = run_sweep(spec, out, runner=Runner(workers=2), resume=True, log=lines.append)
    assert again["resumed_trials"] == 2 and "2 trial(s) finished earlier" in lines[0]
    assert {f.name: f.stat().st_mtime_ns for f in files[:2]} == kept
    assert _numbers(again) == _numbers(first)  # the same seeds give the same numbers
    with pytest.raises(InputError, match="already holds a sweep"):
        run_sweep(spec, out)
    other = parse_sweep_spec({**TINY, "seeds": 3}, source="tiny")
    with pytest.raises(InputError, match="another spec"):
        run_sweep(other, out, resume=True)


def test_the_cli_writes_the_report_with_a_figure_for_one_varied_setting(tmp_path, capsys):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({**TINY, "seeds": 1}))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    report = (out / "report.md").read_text()
    assert "| `paths` | 1 |" in report and "sweep.png" in report and (out / "sweep.png").is_file()
    results = json.loads((out / "results.json").read_text())
    assert [r["setting"] for r in results["summary"]] == [{"subgoal_objective": "paths"}, {"subgoal_objective": "sil"}]


def test_ray_backend_without_the_extra_is_one_line(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(TINY))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--backend", "ray"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ".[ray]" in err


def test_local_and_ray_give_the_same_numbers_seed_for_seed(tmp_path):
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # before ray is imported, which reads it
    ray = pytest.importorskip("ray", reason="the ray extra")
    spec = parse_sweep_spec(TINY, source="tiny")
    local = run_sweep(spec, tmp_path / "local", runner=Runner(workers=2))
    import tempfile

    temp = tempfile.mkdtemp(prefix="ray-")  # short: Ray's socket paths must fit in 107 characters
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _temp_dir=temp)
    try:
        on_ray = run_sweep(spec, tmp_path / "ray-sweep", runner=Runner("ray", workers=2))
        grid_on_ray = reproduce_grid(budget=TINY_GRID, runner=Runner("ray", workers=2))
        with pytest.raises(InputError, match=r"^a bad scenario file$"):  # one line, not Ray's remote traceback
            run_jobs(_bad_input, [(0, 0)], runner=Runner("ray", workers=2))
    finally:
        ray.shutdown()
    assert on_ray["backend"]["backend"] == "ray"
    assert _numbers(on_ray) == _numbers(local)
    # the reproductions run on the same runner: the same grid numbers on Ray as on the local pool
    grid_local = reproduce_grid(budget=TINY_GRID, workers=1)
    assert grid_on_ray["ablations"] == grid_local["ablations"]


def _bad_input(_):
    raise InputError("a bad scenario file")


def _fails_on_two(x):
    if x == 2:
        raise ValueError("job 2 fails")
    return x * 10


def test_a_failing_job_lets_the_others_land_then_raises():
    landed = {}
    with pytest.raises(ValueError, match="job 2 fails"):
        run_jobs(_fails_on_two, [(k, k) for k in range(4)], runner=Runner(workers=2), on_done=landed.__setitem__)
    assert landed == {0: 0, 1: 10, 3: 30}


@pytest.mark.parametrize("content", [b"\xff\xfe not text", b"[]", b'{"name": "setting-000-seed-0"}', b'{"a": '])
def test_resume_reruns_a_torn_or_foreign_trial_file(tmp_path, content):
    spec = parse_sweep_spec({**TINY, "seeds": 1, "grid": {"subgoal_objective": ["paths"]}}, source="tiny")
    out = tmp_path / "sweep"
    first = run_sweep(spec, out, runner=Runner(workers=1))
    (out / "trials" / "setting-000-seed-0.json").write_bytes(content)
    again = run_sweep(spec, out, runner=Runner(workers=1), resume=True)
    assert again["resumed_trials"] == 0 and _numbers(again) == _numbers(first)


def test_a_maps_sweep_checks_its_scenario_maps_up_front(tmp_path):
    big = tmp_path / "big.json"
    big.write_text(
        json.dumps({"map": ["." * 4097] * 2, "scenarios": [{"name": "a", "start": [0, 0], "target": [5, 0]}]})
    )
    with pytest.raises(InputError, match="up to 4096 x 4096"):
        parse_sweep_spec({"task": "maps", "scenarios": [str(big)], "grid": {"episodes": [20, 30]}}, source="maps.toml")
