"""The experiments' shared machinery: a budget as a row of a table of settings, the report templates, the one
table writer and the one report writer."""

import json

import pytest

from steerable.experiments.effects_sb3 import SMALL_BUDGETS
from steerable.experiments.grid import BUDGETS
from steerable.experiments.parallel import Budget, budget_of, over_runs, runs_of
from steerable.experiments.report import write_report
from steerable.words import render, table


def test_a_budget_is_a_row_of_the_table_with_the_settings_given_in_their_place():
    quick = budget_of(BUDGETS, quick=True)
    assert quick == {"episodes": 3000, "subgoal_updates": 1500, "seeds": 1}
    assert quick.episodes == 3000 and budget_of(BUDGETS, quick=False).seeds == 3
    assert budget_of(BUDGETS, quick=True, seeds=4).seeds == 4 and budget_of(BUDGETS, quick=True, seeds=None).seeds == 1
    assert budget_of(SMALL_BUDGETS, quick=True) == Budget(sb3_steps=3000, eval_every=1000, rollouts=5)
    with pytest.raises(AttributeError, match="trials"):
        _ = quick.trials


def test_a_budget_is_plain_data_in_results_json():
    assert json.loads(json.dumps({"budget": budget_of(BUDGETS, quick=True)}))["budget"]["subgoal_updates"] == 1500


def test_a_summary_lists_each_number_over_the_runs_in_seed_order():
    runs = [{"map": "b", "seed": 1, "n": 3}, {"map": "a", "seed": 0, "n": 1}, {"map": "b", "seed": 0, "n": 2}]
    assert [r["n"] for r in runs_of(runs)] == [1, 2, 3]
    assert over_runs(runs_of(runs, map="b"), ["seed", "n"]) == {"seed": [0, 1], "n": [2, 3]}
    assert over_runs(runs_of(runs, map="c"), ["n"]) == {"n": []}


def test_a_table_has_its_header_a_rule_and_a_row_of_cells_each():
    assert table(["a", "b"], [(1, "x"), ("y", 2.5)]) == "| a | b |\n|---|---|\n| 1 | x |\n| y | 2.5 |"
    assert table(["only"], []) == "| only |\n|---|"


def test_a_template_is_filled_from_the_results_and_the_values_given():
    results = {"command": "overwritten", "budget": {"trials": 2, "episodes": 3000, "subgoal_updates": 9}}
    text = render(
        "keydoor",
        results,
        command="steerable reproduce keydoor",
        config={"max_steps": 200},
        wall_seconds=12.4,
        machine={"cpus": 2, "machine": "x86_64", "python": "3.11"},
        resumed="",
        reused="",
        tables="TABLES",
        held_out=40,
        held_out_seed=1000,
        diagnosis="DIAGNOSIS",
        shaping="SHAPING",
    )
    assert text.startswith("# Reproduction: the key-door domain\n\nCommand: `steerable reproduce keydoor`. Budget: 2 ")
    assert "3,000 episodes" in text and "Wall time 12 s on 2 CPU cores" in text and "\nTABLES\n" in text


def test_the_report_writer_writes_results_then_the_report_that_draws_its_figures(tmp_path):
    def markdown(figures):
        assert json.loads((tmp_path / "results.json").read_text()) == {"n": 1}
        return f"# drawn into {figures.name}\n"

    report = write_report(tmp_path, {"n": 1}, markdown)
    assert report == tmp_path / "report.md" and report.read_text() == "# drawn into figures\n"
