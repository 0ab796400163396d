"""Random scenario sets, seeded (`steerable scenarios random`): held-out grid scenarios on any map, each drawn
inside one joined region (real maps have pockets), and key-door scenarios through the shipped stages; each a set as
`steerable.evaluation.scenarios` loads one from a file (`docs/protocol.md`, Scenario files)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from steerable.errors import InputError
from steerable.evaluation.scenarios import (
    DEFAULT_BUDGET,
    KeyDoorScenarioSet,
    Scenario,
    ScenarioSet,
    parse_keydoor_scenarios,
)
from steerable.maps.grid_map import GridMap
from steerable.maps.stages import Stage, default_stages
from steerable.planning.bfs import UNREACHABLE, distance_field, regions
from steerable.seeding import derive_seed


def random_scenarios(
    grid_map: GridMap,
    *,
    count: int,
    seed: int,
    subgoals: tuple[int, int] = (1, 3),
    round_trips: float = 0.25,
) -> ScenarioSet:
    """``count`` scenarios drawn on the free cells of ``grid_map``: a start, ``subgoals[0]`` to ``subgoals[1]``
    sub-goals, and a target that is the start for a share ``round_trips`` of them; all cells of a scenario
    distinct but a round trip's, and all in one joined region (on a map with pockets, a region drawn by its
    size among those large enough). Seeded from ``seed`` on a stream of its own
    (`steerable.seeding.derive_seed`), so a held-out set is a seed nobody tuned on. The sub-goal budget is
    `fitting_budget`'s."""
    low, high = subgoals
    if count < 1 or not 0 <= low <= high or not 0.0 <= round_trips <= 1.0:
        raise InputError(f"random scenarios: bad count {count}, sub-goals {low}-{high} or round-trip share")
    labels, sizes = regions(grid_map)
    large = np.flatnonzero(sizes >= high + 2)
    if not len(large):
        raise InputError(f"random scenarios: the {grid_map.describe()} has no region of {high + 2} free cells")
    region_cells = [[(int(x), int(y)) for y, x in np.argwhere(labels == r)] for r in large]
    rng = np.random.default_rng(derive_seed(seed, "scenarios"))
    out = []
    for k in range(count):
        # a map joined whole draws as it always did: no draw of a region
        cells = region_cells[0] if len(large) == 1 else region_cells[_draw_region(rng, sizes[large])]
        n = int(rng.integers(low, high + 1))
        picked = [cells[i] for i in rng.choice(len(cells), size=n + 2, replace=False)]
        start, target = picked[0], picked[-1]
        if rng.random() < round_trips:
            target = start
        out.append(Scenario(f"random-{k}", start, tuple(picked[1:-1]), target))
    return ScenarioSet(
        tuple(out), grid_map, budget_per_subgoal=fitting_budget(grid_map), source=f"random (seed {seed})"
    )


def _draw_region(rng: np.random.Generator, sizes: np.ndarray) -> int:
    return int(rng.choice(len(sizes), p=sizes / sizes.sum()))


def fitting_budget(grid_map: GridMap) -> int:
    """The default sub-goal budget, or twice the longest shortest path of the map when that is more: a leg
    across a big maze can be longer than 100 steps (the default is kept on every map up to 50 steps across).

    Up to `EXACT_BUDGET_CELLS` free cells the longest is exact (a BFS from every cell: time cells squared,
    memory linear); beyond, four times the farthest cell from each region's first: at least twice any shortest
    path (a cell's farthest is at least half the longest)."""
    from steerable.planning.bfs import longest_shortest_path

    if len(grid_map.free_cells) <= EXACT_BUDGET_CELLS:
        return max(DEFAULT_BUDGET, 2 * longest_shortest_path(grid_map))
    labels, sizes = regions(grid_map)
    firsts = [np.argwhere(labels == r)[0] for r in range(len(sizes))]
    farthest = max(int(distance_field(grid_map, (int(x), int(y))).max()) for y, x in firsts)
    return max(DEFAULT_BUDGET, 4 * farthest)


EXACT_BUDGET_CELLS = 4096
"""Up to this many free cells `fitting_budget` measures the longest shortest path exactly."""


def random_keydoor_scenarios(
    stages: Sequence[Stage] | None = None, *, count: int, seed: int, subgoals: tuple[int, int] = (1, 3)
) -> KeyDoorScenarioSet:
    """``count`` key-door scenarios: per stage, ``subgoals[0]`` to ``subgoals[1]`` user sub-goals on distinct
    free cells the stage's start reaches (its start, key, penalty point and door excluded), then the key and
    the door as every key-door scenario. Seeded as `random_scenarios`, on a stream of its own."""
    stage_list = tuple(stages) if stages is not None else default_stages()
    low, high = subgoals
    if count < 1 or not 0 <= low <= high:
        raise InputError(f"random key-door scenarios: bad count {count} or sub-goals {low}-{high}")
    rng = np.random.default_rng(derive_seed(seed, "keydoor-scenarios"))
    choices = []
    for stage in stage_list:
        reach = distance_field(stage.grid_map, stage.start)
        marked = {stage.start, stage.key, stage.penalty, stage.door}
        cells = [c for c in stage.grid_map.free_cells if c not in marked and reach[c[1], c[0]] != UNREACHABLE]
        if len(cells) < high:
            raise InputError(f"random key-door scenarios: a stage has fewer than {high} free cells")
        choices.append(cells)
    items = [
        {
            "name": f"random-{k}",
            "stages": [
                {
                    "subgoals": [
                        list(cells[i])
                        for i in rng.choice(len(cells), size=int(rng.integers(low, high + 1)), replace=False)
                    ]
                }
                for cells in choices
            ],
        }
        for k in range(count)
    ]
    data = {"env": "keydoor", "budget_per_subgoal": DEFAULT_BUDGET, "scenarios": items}
    return parse_keydoor_scenarios(data, source=f"random key-door (seed {seed})", stages=stage_list)
