"""The grid report's verdicts claim a difference only where every seed of one variant lies above every seed of
the other, and say so when one seed leaves the spread unknown."""

import pytest

from steerable.experiments.grid_contrasts import versus


def _table(**seeds):
    return {
        name: {"grid26": {"success_rate": sum(values) / len(values), "success_rate_seeds": values}}
        for name, values in seeds.items()
    }


@pytest.mark.parametrize(
    ("better", "worse", "verdict"),
    [
        ([1.0, 1.0, 0.9], [0.1, 0.5, 0.8], "holds, every seed above every seed"),
        ([1.0, 0.4, 0.9], [0.1, 0.5, 0.2], "within the seeds' spread (higher in the mean only: no finding)"),
        ([0.1, 0.2, 0.3], [0.4, 0.2, 0.3], "does NOT hold"),
        ([0.9], [0.1], "holds (one seed: its spread unknown)"),
        ([0.1], [0.9], "does NOT hold (one seed: its spread unknown)"),
    ],
)
def test_versus_states_a_difference_only_outside_the_spread(better, worse, verdict):
    assert versus(_table(a=better, b=worse), "a", "b") == verdict
