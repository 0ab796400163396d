"""The reports' own tables and figures: spreads over seeds, the shaping verdict, heat maps."""

import numpy as np

from steerable.experiments.figures import draw_heatmaps, format_spread, shaping_verdict, steered_paths
from steerable.maps.grid_map import GridMap


def test_a_spread_is_the_mean_with_the_range_where_there_are_several():
    assert format_spread([0.5], ".2f") == "0.50"
    assert format_spread([0.25, None, 0.75], ".2f") == "0.50 (0.25-0.75)"
    assert format_spread([None, None], ".2f") == "-"


def test_the_shaping_verdict_says_why_when_both_walk_shortest_paths():
    assert "does not hold here: the pairs" in shaping_verdict(1.0, 1.0)
    assert shaping_verdict(1.10, 1.30).endswith("holds here.")
    assert shaping_verdict(1.30, 1.10).endswith("does not hold here.")


def test_steered_paths_are_labelled_with_their_steps_and_failures():
    steered = [
        {"path": [[0, 0], [0, 1]], "steps": 1, "success": True},
        {"path": [[0, 0]], "steps": 7, "success": False},
    ]
    assert steered_paths(steered) == ([[[0, 0], [0, 1]], [[0, 0]]], ["1 steps", "7 steps (failed)"])


def test_heat_maps_are_drawn_to_a_png(tmp_path):
    grid_map = GridMap.from_rows(["S..", ".#.", "..G"])
    out = draw_heatmaps([("visits", grid_map, np.arange(9).reshape(3, 3))], tmp_path / "heat.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
