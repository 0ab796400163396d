import numpy as np
import pytest

from steerable.envs import default_map
from steerable.evaluation.controllers import OracleController, StepByStep
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import EvalSummary, evaluate, run_scenario
from steerable.evaluation.scenarios import Scenario, load_scenarios, shipped_sets
from steerable.maps.grid_map import Actions, GridMap

U, D, L, R = Actions.UP, Actions.DOWN, Actions.LEFT, Actions.RIGHT


class Scripted(StepByStep):
    """Plays a fixed list of actions whatever the goal, and records the goals it was given."""

    def __init__(self, actions):
        self.actions = list(actions)
        self.goals = []

    def act(self, position, goal):
        self.goals.append(goal)
        return self.actions.pop(0)


@pytest.mark.parametrize("name", shipped_sets("grid"))
@pytest.mark.parametrize("order", list(Order))
def test_oracle_walks_every_shipped_scenario_in_optimal_steps(name, order):
    scenario_set = load_scenarios(name)
    report = evaluate(OracleController(scenario_set.grid_map), scenario_set, order=order)
    for r in report.scenarios:
        assert r.success and r.steps == r.optimal_steps, r.name
        assert r.optimal_tour_steps <= r.optimal_steps
    assert report.summary.success_rate == 1.0 and report.summary.mean_optimal_ratio == 1.0


def test_shipped_sets_have_the_paper_sizes():
    assert len(load_scenarios("grid-26")) == 26 and len(load_scenarios("grid-20")) == 20
    walled = load_scenarios("four-rooms").grid_map
    assert walled.walls, "the walled demo set has walls"


def test_pending_subgoal_counts_when_passed_but_target_only_when_given():
    grid_map = GridMap.open(5, 1)
    scenario = Scenario("pass-target-first", (0, 0), ((3, 0),), (1, 0))
    controller = Scripted([R, R, R, L, L])
    result = run_scenario(controller, scenario, grid_map=grid_map)
    assert result.success and result.steps == 5 and result.optimal_steps == 5
    assert result.goals_given == [(3, 0), (1, 0)]
    assert controller.goals == [(3, 0)] * 3 + [(1, 0)] * 2


def test_subgoal_reached_on_the_way_to_another_is_not_given_again():
    grid_map = GridMap.open(6, 1)
    # Nearest first is (1, 0) but the listed order (given) asks for (4, 0) first; (1, 0) is passed on the way.
    scenario = Scenario("given", (0, 0), ((4, 0), (1, 0)), (5, 0))
    result = run_scenario(Scripted([R] * 5), scenario, grid_map=grid_map, order=Order.GIVEN)
    assert result.success and result.reached == [True, True] and result.goals_given == [(4, 0), (5, 0)]


def test_budget_runs_out_and_the_next_subgoal_is_given():
    grid_map = GridMap.from_rows(["S#..", "...."])
    scenario = Scenario("stuck", (0, 0), ((3, 0), (0, 1)), (1, 1))
    # Bump into the wall 3 times: (0, 1) is nearest and given first, missed; then (3, 0), missed; then the
    # target, on the way to which the agent stands on (0, 1): given up on, it still counts.
    controller = Scripted([R] * 6 + [D, R])
    result = run_scenario(controller, scenario, grid_map=grid_map, budget_per_subgoal=3)
    assert result.goals_given == [(0, 1), (3, 0), (1, 1)]
    assert result.reached == [False, True] and result.subgoals_reached == 1
    assert not result.success and result.steps == 8


def test_target_given_while_standing_on_it_takes_no_step():
    result = run_scenario(Scripted([]), Scenario("here", (2, 2), ((2, 2),), (2, 2)), grid_map=default_map())
    assert result.success and result.steps == 0 and result.optimal_steps == 0 and result.optimal_ratio == 1.0


def test_target_budget_running_out_ends_the_run():
    blocked = GridMap.from_rows(["S.", "#."])
    result = run_scenario(Scripted([D] * 2), Scenario("b", (0, 0), (), (1, 1)), grid_map=blocked, budget_per_subgoal=2)
    assert not result.success and result.steps == 2 and result.goals_given == [(1, 1)]


def test_leaving_the_grid_ends_the_run():
    scenario = Scenario("off", (0, 5), ((3, 5),), (10, 10))
    result = run_scenario(Scripted([L, R]), scenario, grid_map=default_map())
    assert result.left_grid and not result.success and result.steps == 1 and result.subgoals_reached == 0


def test_nearest_is_chosen_from_where_the_agent_stands():
    grid_map = default_map()
    scenario = Scenario("n", (10, 10), ((10, 7), (13, 10), (16, 10)), (19, 19))
    result = run_scenario(OracleController(grid_map), scenario, grid_map=grid_map)
    assert result.goals_given == [(10, 7), (13, 10), (16, 10), (19, 19)]


def test_visited_flags_and_json_shape():
    grid_map = default_map()
    visits = np.zeros((20, 20), dtype=np.int64)
    visits[0, 5] = 3
    scenario_set = load_scenarios("grid-26")
    report = evaluate(OracleController(grid_map), scenario_set, visit_counts=visits, controller_name="oracle")
    data = report.to_json()
    assert set(data["summary"]) == {"n", "success_rate", "subgoal_hit_rate", "mean_steps", "mean_optimal_ratio"}
    first = data["scenarios"][0]
    for key in ("name", "success", "subgoals_reached", "subgoals_total", "steps", "optimal_steps", "path"):
        assert key in first
    assert first["path"][0] == list(scenario_set.scenarios[0].start)
    flags = [r.subgoals_visited_in_training for r in report.scenarios]
    expected = [[(g[1], g[0]) == (0, 5) for g in s.subgoals] for s in scenario_set.scenarios]
    assert flags == expected


def test_summary_averages_successes_only():
    grid_map = default_map()
    ok = run_scenario(OracleController(grid_map), Scenario("ok", (0, 0), (), (3, 0)), grid_map=grid_map)
    bad = run_scenario(Scripted([U]), Scenario("bad", (0, 0), ((1, 1),), (3, 0)), grid_map=grid_map)
    summary = EvalSummary.of([ok, bad])
    assert summary.n == 2 and summary.success_rate == 0.5 and summary.subgoal_hit_rate == 0.0
    assert summary.mean_steps == 3.0 and summary.mean_optimal_ratio == 1.0
    assert EvalSummary.of([bad]).mean_steps is None
