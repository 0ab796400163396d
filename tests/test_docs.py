"""The README's promises: two set-up commands, CI running exactly the test one, generated results current."""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import update_readme  # noqa: E402


def _setup_commands():
    section = ROOT.joinpath("README.md").read_text().split("## Set up", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", section, flags=re.S)


def test_readme_opens_with_exactly_two_setup_commands():
    commands = _setup_commands()
    assert len(commands) == 2 and all("\n" not in c for c in commands)
    assert "pip install -q torch==2.13.0" in commands[0] and "steerable reproduce grid" in commands[0]
    assert "'.[test]'" in commands[1] and "pytest" in commands[1]


def test_ci_runs_exactly_the_readme_test_command():
    ci_lines = [
        line
        for line in ROOT.joinpath(".ci/run").read_text().splitlines()
        if line and not line.startswith(("#", "set ", "cd "))
    ]
    assert ci_lines == [_setup_commands()[1]]


def test_generated_readme_blocks_are_current():
    text = ROOT.joinpath("README.md").read_text()
    assert "<!-- generated:grid -->" in text and "<!-- generated:oracle -->" in text
    assert update_readme.render(text) == text, "run `make readme`"


def test_committed_grid_results_match_their_report():
    import json

    results = json.loads((ROOT / "results" / "grid" / "results.json").read_text())
    report = (ROOT / "results" / "grid" / "report.md").read_text()
    from steerable.experiments.grid_report import ablation_markdown

    assert ablation_markdown(results) in report
    for name in ("fig4_heatmaps", "fig7_grid-20_shaped"):
        assert (ROOT / "results" / "grid" / "figures" / f"{name}.png").is_file()


def test_benchmarks_md_is_generated_from_the_committed_bench_json():
    import update_benchmarks

    assert update_benchmarks.render() == (ROOT / "BENCHMARKS.md").read_text(), "run `make benchmarks`"


def _slower(results, seconds):
    """The same results, as a slower machine writes them: every timing in ``seconds`` (paths of seed keys) up."""
    import json

    slower = json.loads(json.dumps(results))
    slower["wall_seconds"] += 123.0
    for seed in slower["seeds"]:
        for path in seconds:
            entry = seed
            for key in path[:-1]:
                entry = entry[key]
            entry[path[-1]] += 1.0
    return slower


def test_readme_blocks_do_not_depend_on_timings():
    """Rerunning a reproduction rewrites results.json with new timings; the README must stay current."""
    import json

    grid = json.loads(update_readme.GRID_RESULTS.read_text())
    assert update_readme.grid_block(_slower(grid, [("seconds",), ("train", "policy_seconds")])) == (
        update_readme.grid_block(grid)
    )
    walls = json.loads(update_readme.WALLS_RESULTS.read_text())
    assert update_readme.walls_block(_slower(walls, [("seconds",), ("policy_seconds",)])) == (
        update_readme.walls_block(walls)
    )


def test_committed_keydoor_results_match_their_report():
    import json

    from steerable.experiments.keydoor_report import keydoor_markdown

    folder = ROOT / "results" / "keydoor"
    results = json.loads((folder / "results.json").read_text())
    assert results["budget"] == {"trials": 10, "episodes": 50_000, "subgoal_updates": 3000}, "the full run"
    assert len(results["trials"]) == 10
    assert keydoor_markdown(results) in (folder / "report.md").read_text()
    for name in ("fig8ab_policy", "fig8_subgoal"):
        assert (folder / "figures" / f"{name}.png").is_file()


def test_committed_walls_results_match_their_report():
    import json

    from steerable.experiments.walls import MAPS, VARIANTS
    from steerable.experiments.walls_report import diagnosis_markdown, steering_markdown

    folder = ROOT / "results" / "walls"
    results = json.loads((folder / "results.json").read_text())
    assert results["budget"]["seeds"] == 3 and results["budget"]["episodes"] == 10_000, "the full run"
    report = (folder / "report.md").read_text()
    assert steering_markdown(results) in report and diagnosis_markdown(results) in report
    for map_name in MAPS:
        for name in VARIANTS:
            assert (folder / "figures" / f"{map_name}_{name}.png").is_file()


def test_pictures_under_docs_are_drawn_from_todays_inputs():
    """Each picture's inputs (maps, stages, scenario files, page files) hash as when it was drawn."""
    import json

    import figures

    recorded = json.loads(figures.SIDECAR.read_text())
    pictures = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").rglob("*.png")}
    assert pictures == set(figures.FIGURES), "a picture under docs/ that `make figures` does not know, or missing"
    for picture in sorted(pictures):
        hint = "run `make screenshot`" if figures.FIGURES[picture][1] is None else "run `make figures`"
        assert recorded.get(picture) == figures.input_hash(picture), f"{picture} is stale: {hint}"


def test_every_picture_the_readme_shows_exists():
    text = ROOT.joinpath("README.md").read_text()
    linked = re.findall(r"\]\(([^)\s]+\.png)\)", text)
    assert linked and [p for p in linked if not (ROOT / p).is_file()] == []


def test_committed_unseen_results_match_their_report_and_the_readme_block_ignores_timings():
    import copy
    import json

    from steerable.experiments.unseen_report import families_markdown, variants_markdown

    folder = ROOT / "results" / "unseen"
    results = json.loads((folder / "results.json").read_text())
    assert results["budget"]["seeds"] == 3 and results["budget"]["episodes"] == 1500, "the full run"
    report = (folder / "report.md").read_text()
    assert families_markdown(results) in report and variants_markdown(results) in report
    assert (folder / "figures" / "unseen_paths.png").is_file()
    slower = copy.deepcopy(results)
    slower["wall_seconds"] += 100.0
    for trial in slower["trials"]:
        trial["train"]["train_seconds"] += 5.0
        for entry in trial["sets"]:
            entry["seconds_per_scenario"] += 0.5
    from steerable.experiments.unseen import unseen_summary

    slower["summary"] = unseen_summary(slower["trials"], slower["families"])
    assert update_readme.unseen_block(slower) == update_readme.unseen_block(results)


def test_the_shipped_sweep_example_report_is_its_spec_run_whole():
    import json

    from steerable.experiments.sweep import load_sweep_spec
    from steerable.experiments.sweep_report import sweep_markdown

    folder = ROOT / "docs" / "sweeps" / "four-rooms-subgoal"
    results = json.loads((folder / "results.json").read_text())
    spec = load_sweep_spec(ROOT / "configs" / "sweeps" / "four-rooms-subgoal.toml")
    assert results["spec"]["grid"] == spec.to_json()["grid"] and results["spec"]["map"] == spec.to_json()["map"]
    assert len(results["trials"]) == len(spec.settings()) * len(spec.seeds) == 20
    assert sweep_markdown(results) in (folder / "report.md").read_text()
