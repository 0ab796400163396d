"""Maps whose free cells are not all joined (real maps have pockets): regions, random scenarios drawn inside
one region, and a query no path answers reported as such while the others are steered."""

import numpy as np

from steerable.evaluation.controllers import OracleController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import parse_scenarios
from steerable.maps.grid_map import GridMap
from steerable.planning.bfs import regions
from steerable.seeding import derive_seed

POCKETS = GridMap.from_rows(
    [
        "....#...",
        "....#...",
        "#####...",
        "..#.....",
        "..#.....",
    ]
)
"""Three regions: the 4 x 2 room at the top left (8 cells), the 2 x 2 pocket at the bottom left (4), and the
rest (the three columns on the right, rows 0-2, joined to the 5 x 2 block below: 9 + 10 = 19 cells)."""


def test_regions_label_every_pocket():
    labels, sizes = regions(POCKETS)
    assert sizes.tolist() == [8, 19, 4]  # numbered by their first cell, row by row
    assert labels[0, 0] == 0 and labels[0, 5] == 1 and labels[3, 0] == 2 and labels[3, 3] == 1
    assert (labels[POCKETS.wall_mask] == -1).all()
    assert int(sizes.sum()) == len(POCKETS.free_cells)


def bfs_regions(walls: np.ndarray) -> np.ndarray:
    """Labels by one BFS a region over the four moves, regions numbered by their first cell row by row."""
    height, width = walls.shape
    labels = np.full(walls.shape, -1)
    count = 0
    for y, x in np.argwhere(~walls):
        if labels[y, x] >= 0:
            continue
        labels[y, x], queue = count, [(y, x)]
        while queue:
            cy, cx = queue.pop()
            for ny, nx in ((cy - 1, cx), (cy + 1, cx), (cy, cx - 1), (cy, cx + 1)):
                if 0 <= ny < height and 0 <= nx < width and not walls[ny, nx] and labels[ny, nx] < 0:
                    labels[ny, nx] = count
                    queue.append((ny, nx))
        count += 1
    return labels


def test_regions_are_the_four_move_components_on_random_and_checkerboard_maps():
    rng = np.random.default_rng(11)
    checkerboard = (np.add.outer(np.arange(9), np.arange(3)) % 2).astype(bool)  # tall: most labels a row
    masks = [checkerboard, ~checkerboard, np.zeros((1, 7), bool), np.ones((3, 3), bool) ^ np.eye(3, dtype=bool)]
    masks += [rng.random(rng.integers(1, 15, size=2)) < rng.random() for _ in range(150)]
    for walls in masks:
        if walls.all():
            continue
        labels, sizes = regions(GridMap.from_rows(["".join("#" if w else "." for w in row) for row in walls]))
        expected = bfs_regions(walls)
        np.testing.assert_array_equal(labels, expected)
        assert sizes.tolist() == [int((expected == k).sum()) for k in range(expected.max() + 1)]


def test_random_scenarios_stay_inside_one_region():
    labels, _ = regions(POCKETS)
    scenario_set = random_scenarios(POCKETS, count=200, seed=3, subgoals=(1, 2))
    drawn_in = set()
    for s in scenario_set.scenarios:
        cells = [s.start, *s.subgoals, s.target]
        assert len({labels[y, x] for x, y in cells}) == 1, s
        drawn_in.add(int(labels[s.start[1], s.start[0]]))
    assert drawn_in == {0, 1, 2}  # every region large enough for 1-2 sub-goals is drawn from
    report = evaluate(OracleController(POCKETS), scenario_set)
    assert report.summary.success_rate == 1.0


def test_a_map_joined_whole_draws_as_before():
    """On a map with one region no region is drawn, so a seed gives the scenarios it always gave."""
    open_map = GridMap.open(6, 5)
    rng = np.random.default_rng(derive_seed(7, "scenarios"))
    cells = list(open_map.free_cells)
    first = random_scenarios(open_map, count=1, seed=7, subgoals=(1, 1), round_trips=0.0).scenarios[0]
    n = int(rng.integers(1, 2))
    picked = [cells[i] for i in rng.choice(len(cells), size=n + 2, replace=False)]
    assert (first.start, first.subgoals, first.target) == (picked[0], tuple(picked[1:-1]), picked[-1])


def test_a_query_no_path_answers_is_reported_and_the_others_are_steered():
    data = {
        "scenarios": [
            {"name": "across", "start": [0, 0], "subgoals": [], "target": [7, 4]},
            {"name": "inside", "start": [5, 0], "subgoals": [[3, 4]], "target": [7, 4]},
            {"name": "via-pocket", "start": [5, 0], "subgoals": [[0, 4]], "target": [7, 4]},
        ]
    }
    scenario_set = parse_scenarios(data, source="pockets", grid_map=POCKETS)
    report = evaluate(OracleController(POCKETS), scenario_set)
    across, inside, via = report.scenarios
    assert not across.success and across.optimal_steps is None and across.optimal_ratio is None
    assert across.reason == "no path: the target [7, 4] lies in a region the start [0, 0] does not join"
    assert via.reason.startswith("no path: the sub-goal [0, 4]") and via.path == [(5, 0)]
    assert (
        inside.success and inside.reason is None and inside.optimal_steps == 10
    )  # (5,0) to (3,4): 6, then to (7,4): 4
    assert report.summary.n == 3 and report.summary.success_rate == 1 / 3
    as_json = report.to_json()["scenarios"]
    assert as_json[0]["optimal_steps"] is None and "reason" in as_json[0] and "reason" not in as_json[1]
