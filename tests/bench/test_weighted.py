"""The weighted A* benchmark on a small map: both planners answer every query, their costs agree (scaled),
and the summary holds the medians and means (not timed: no threshold on the seconds)."""

import numpy as np
import pytest

from steerable.bench.weighted import SIDE, bench_weighted, smooth_costs, tiled_passable
from tests.helpers import movingai, needs_movingai

pytest.importorskip("pyastar2d")


@pytest.mark.parametrize("moves", [4, 8])
def test_both_planners_answer_and_agree(moves):
    rng = np.random.default_rng(0)
    passable = rng.random((40, 60)) > 0.2
    costs = smooth_costs(passable.shape, 1, low=2.0, high=5.0, radius=3)
    free = np.argwhere(passable)
    queries = [((int(a[1]), int(a[0])), (int(b[1]), int(b[0]))) for a, b in free[rng.integers(len(free), size=(12, 2))]]
    data = bench_weighted(passable, costs, queries, moves=moves)
    assert len(data["queries"]) == 12 and data["costs_compared"] == (moves == 4)
    assert data["ratio_mean"] == pytest.approx(data["ours_mean_ms"] / data["pyastar2d_mean_ms"])
    assert all(r["ours"] > 0 and r["pyastar2d"] > 0 for r in data["queries"])


def test_smooth_costs_span_their_range():
    costs = smooth_costs((64, 48), 0, low=1.0, high=6.0, radius=4)
    assert costs.shape == (64, 48) and costs.min() == pytest.approx(1.0) and costs.max() == pytest.approx(6.0)
    assert np.abs(np.diff(costs, axis=0)).max() < 1.0  # smooth: neighbours differ by less than a fifth of it


@needs_movingai
def test_a_shared_map_tiles_to_the_side():
    passable = tiled_passable(movingai("maze512-32-0.map"))
    assert passable.shape == (SIDE, SIDE) and passable.dtype == bool
    assert np.array_equal(passable[:512, :512], passable[512:, 512:])
