"""The one result type in its three shapes (walked, through key-door stages, over rollouts), its JSON keys as
docs/protocol.md names them, its summaries, and the one table that prints them all."""

from importlib import resources

import pytest

from steerable.envs.world import read_world
from steerable.evaluation.controllers import OracleController, oracle_stages
from steerable.evaluation.drawing import format_eval_table
from steerable.evaluation.protocol import evaluate, evaluate_keydoor
from steerable.evaluation.results import (
    EvalReport,
    EvalSummary,
    RolloutPlay,
    RolloutStats,
    RolloutSummary,
    ScenarioResult,
)
from steerable.evaluation.scenarios import load_keydoor_scenarios, load_scenarios
from steerable.evaluation.steering import steer_rollouts

WALKED = [
    "name",
    "success",
    "subgoals_reached",
    "subgoals_total",
    "steps",
    "optimal_steps",
    "optimal_ratio",
    "optimal_tour_steps",
    "path",
    "left_grid",
    "reached",
    "goals_given",
    "subgoals_visited_in_training",
]
STAGED = [
    "name",
    "success",
    "stages_cleared",
    "subgoals_reached",
    "subgoals_total",
    "steps",
    "optimal_steps",
    "optimal_ratio",
    "stages",
    "path",
]
PLAYED = [
    "name",
    "success",
    "subgoals_total",
    "steps",
    "goals_given",
    "start",
    "goals",
    "success_share",
    "hazard_share",
    "mean_cost",
    "cost_std",
    "optimal_expected_cost",
    "optimal_success",
    "cost_ratio",
    "rollouts",
]


def _played(name, plays, *, optimal, sure):
    """A rollouts row built by hand: ``plays`` as (success, cost, hazard) on a scenario with one sub-goal."""
    rollouts = [RolloutPlay([(0, 0), (1, 0)], ok, cost, hazard, 1 if ok else 0) for ok, cost, hazard in plays]
    costs = [cost for ok, cost, _ in plays if ok]
    mean = sum(costs) / len(costs) if costs else None
    return ScenarioResult(
        name=name,
        success=all(ok for ok, _, _ in plays),
        subgoals_reached=min(p.subgoals_reached for p in rollouts),
        subgoals_total=1,
        steps=1.0 if costs else None,
        optimal_steps=None,
        optimal_ratio=mean / optimal if mean is not None and optimal else None,
        optimal_tour_steps=None,
        path=[(0, 0)],
        left_grid=False,
        reached=[False],
        goals_given=[(1, 0), (2, 0)],
        cost=mean,
        optimal_cost=optimal,
        rollouts=RolloutStats(rollouts, optimal_success=sure),
    )


def test_a_walked_row_writes_the_protocols_keys_and_prints_steps():
    scenario_set = load_scenarios("four-rooms")
    report = evaluate(OracleController(scenario_set.grid_map), scenario_set, controller_name="oracle")
    row = report.scenarios[0].to_json()
    assert list(row) == WALKED and row["subgoals_visited_in_training"] is None  # unknown
    assert row["steps"] == row["optimal_steps"] and row["path"][0] == list(scenario_set.scenarios[0].start)
    table = format_eval_table(report).splitlines()
    assert table[0].split() == ["scenario", "success", "subgoals", "steps", "optimal", "ratio"]
    assert len(table) == len(scenario_set.scenarios) + 4
    assert table[-1].startswith("four-rooms (oracle, order nearest): 6 scenarios, success 100%")
    assert format_eval_table(report, summary=False).splitlines() == table[:-2]


def test_a_key_door_row_holds_a_result_a_stage():
    scenario_set = load_keydoor_scenarios("keydoor")
    report = evaluate_keydoor(oracle_stages(scenario_set.stages), scenario_set, controller_name="oracle")
    result = report.scenarios[0]
    assert result.stages is not None and result.stages_cleared == len(result.stages) == 4
    assert result.steps == sum(s.steps for s in result.stages) == len(result.path) - len(result.stages)
    assert len(result.reached) == result.subgoals_total == 12 and all(result.reached)
    data = result.to_json()
    assert list(data) == STAGED
    assert list(data["stages"][0]) == WALKED
    assert data["path"][0] == [*scenario_set.stages[0].start, 0] and data["path"][-1][2] == 3  # [x, y, stage]
    assert format_eval_table(report).splitlines()[2].split()[1:3] == ["yes", "12/12"]


def test_rollout_rows_write_their_keys_and_their_summary_counts_the_sure_scenarios():
    sure = _played("sure", [(True, 10.0, False), (True, 12.0, False), (False, 3.0, True), (True, 14.0, False)],
                   optimal=10.0, sure=True)  # fmt: skip
    unsure = _played("unsure", [(False, 1.0, True), (False, 2.0, False)], optimal=None, sure=False)
    row = sure.to_json()
    assert list(row) == PLAYED
    assert row["success_share"] == 0.75 and row["hazard_share"] == 0.25
    assert row["mean_cost"] == 12.0 and row["cost_std"] == pytest.approx((8 / 3) ** 0.5)
    assert row["cost_ratio"] == pytest.approx(1.2) and row["start"] == [0, 0] and row["goals"] == [[1, 0], [2, 0]]
    assert row["rollouts"][2] == {"path": [[0, 0], [1, 0]], "success": False, "cost": 3.0}
    assert unsure.to_json()["mean_cost"] is None and unsure.to_json()["steps"] is None
    summary = RolloutSummary.of([sure, unsure])
    assert (summary.scenarios, summary.sure_scenarios, summary.success_share) == (2, 1, 0.75)
    assert summary.hazard_share == pytest.approx((0.25 + 0.5) / 2)
    assert summary.mean_cost_ratio == summary.max_cost_ratio == pytest.approx(1.2)
    table = format_eval_table(EvalReport([sure, unsure], summary, "policy")).splitlines()
    assert table[0].split() == [
        "scenario",
        "success",
        "subgoals",
        "mean",
        "cost",
        "std",
        "optimal",
        "expected",
        "ratio",
    ]
    assert table[2].split() == ["sure", "75.0%", "0/1", "12.00", "1.63", "10.00", "1.2000"]
    assert table[3].split() == ["unsure", "0.0%", "0/1", "-", "-", "unsure", "-"]
    assert table[-1] == (
        "policy, 4 rollout(s) a scenario: success 75.0% where the optimal policy is sure to arrive (1 of 2), "
        "mean cost / optimal expected 1.2000"
    )


def test_the_oracles_rollouts_are_one_report_with_their_plays():
    bridge = resources.files("steerable") / "data" / "maps" / "bridge.map"
    source = {"scenarios": [{"name": "bridge", "start": [1, 3], "subgoals": [], "target": [10, 3]}]}
    report = steer_rollouts(source, map_file=str(bridge), world=read_world("thaw"), rollouts=5, seed=2)
    assert isinstance(report.summary, RolloutSummary) and report.meta["controller"] == "oracle"
    (row,) = report.scenarios
    assert row.rollouts is not None and len(row.rollouts.plays) == 5
    assert row.success == all(p.success for p in row.rollouts.plays)
    assert report.summary.success_share == row.rollouts.success_share


def test_a_summary_of_walked_rows_averages_the_successes_only():
    def walked(name, success, steps):
        return ScenarioResult(name, success, 1, 2, steps, 4, steps / 4, 4, [(0, 0)], False, [True, False], [])

    summary = EvalSummary.of([walked("a", True, 4), walked("b", True, 6), walked("c", False, 1)])
    assert summary.mean_steps == 5.0 and summary.subgoal_hit_rate == 0.5 and summary.mean_optimal_ratio == 1.25
