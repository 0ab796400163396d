"""Time to steer's bookkeeping: the checks of a learner (when it may stop, what its summary says) and the
summary over seeds, against numbers worked out by hand."""

import pytest

from steerable.bench.steer import CHECK_EVERY, STEER_THRESHOLD, SteerChecks, seeds_summary
from steerable.evaluation.controllers import OracleController, StepByStep
from steerable.evaluation.scenarios import load_scenarios


class StandStill(StepByStep):
    """Always the same move: it reaches no scenario of grid-26."""

    def act(self, position, goal):
        return 0


@pytest.fixture(scope="module")
def grid_26():
    return load_scenarios("grid-26")


def test_checks_stop_once_every_set_reached_the_threshold(grid_26):
    checks = SteerChecks({"grid-26": grid_26}, threshold=STEER_THRESHOLD, cap_seconds=1e9)
    assert not checks.check(StandStill(), CHECK_EVERY)
    assert checks.check(OracleController(grid_26.grid_map), 2 * CHECK_EVERY)
    summary = checks.summary()
    first = summary["sets"]["grid-26"]
    assert first["reached"] and first["env_steps"] == 2 * CHECK_EVERY
    assert first["success_rate"] == 1.0 and first["mean_optimal_ratio"] == 1.0
    assert [c["env_steps"] for c in summary["checks"]] == [CHECK_EVERY, 2 * CHECK_EVERY]
    assert summary["checks"][0]["sets"]["grid-26"]["success_rate"] < STEER_THRESHOLD
    assert 0.0 <= first["seconds"] == summary["checks"][1]["seconds"]


def test_checks_stop_at_the_cap_and_report_the_best_check(grid_26):
    checks = SteerChecks({"grid-26": grid_26}, threshold=STEER_THRESHOLD, cap_seconds=0.0)
    assert checks.check(StandStill(), CHECK_EVERY), "past the cap, the learner stops unreached"
    first = checks.summary()["sets"]["grid-26"]
    assert not first["reached"] and first["env_steps"] == CHECK_EVERY and first["success_rate"] < STEER_THRESHOLD


def _run(reached, seconds, env_steps, success_rate):
    return {
        "sets": {"a": {"reached": reached, "seconds": seconds, "env_steps": env_steps, "success_rate": success_rate}}
    }


def test_seeds_summary_spreads_the_seeds_that_reached():
    runs = [_run(True, 2.0, 10240, 1.0), _run(False, 30.0, 20480, 0.5), _run(True, 4.0, 30720, 0.96)]
    assert seeds_summary(runs) == {
        "a": {
            "reached_seeds": 2,
            "seeds": 3,
            "seconds": {"median": 3.0, "min": 2.0, "max": 4.0},
            "env_steps": {"median": 20480.0, "min": 10240.0, "max": 30720.0},
            "best_success_rates": [1.0, 0.5, 0.96],
        }
    }
    none = seeds_summary([_run(False, 30.0, 20480, 0.5)])["a"]
    assert none["reached_seeds"] == 0 and none["seconds"] is None and none["env_steps"] is None
