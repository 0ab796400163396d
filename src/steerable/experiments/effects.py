"""`steerable reproduce effects`: worlds that push back (slip, hazards, one-way cells), learned from the agent's own
steps and steered by a policy that acts from wherever it lands (docs/protocol.md, Effects).

Per map of the Moving AI benchmark (``--maps``), kinds of ground painted by `paint_terrain` (seed 1; the
transfer maps seed 2), in the shipped world ``thaw``: **learning** (`train_terrain` with effects, from the
first cell of the largest region of cells that do not kill: on den312d the largest region's first cell is on a
swamp island), **steering over rollouts** by every controller of `CONTROLLERS`, **transfer** to maps never
stepped on, and ours **beside SB3** on a small world (`steerable.experiments.effects_sb3`). The report's text
(``data/reports/effects.md``) says how each is measured.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from steerable.envs.world import shipped_world_path
from steerable.evaluation.controllers import Controller, WeightedController
from steerable.evaluation.policies import ExpectedCostController
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.rollouts import optimal_expected, play_scenarios, rollout_summary
from steerable.evaluation.scenarios import ScenarioSet, map_budget
from steerable.experiments.effects_sb3 import SMALL_BUDGETS, small_world
from steerable.experiments.parallel import Budget, Log, budget_of, results_of
from steerable.experiments.terrain import PAINT_SEED, TRANSFER_SEED, painted, written_world
from steerable.machine import machine
from steerable.maps.grid_map import GridMap
from steerable.maps.terrain import TerrainMap
from steerable.maps.wallset import WallSet
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.run import ground_table
from steerable.methods.terrain.train import first_cell_of_largest, train_terrain
from steerable.planning.effects import Effects
from steerable.words import labels

WORLD = "thaw"
SCENARIO_SEED = 4000
CONTROLLERS = labels("effects")["controllers"]
"""What steers each scenario's rollouts, ours first."""


BUDGETS: dict[str, dict[str, Any]] = {
    "full": {
        "learn_maps": ("Berlin_1_256", "den312d"),
        "transfer_maps": ("Boston_0_256", "Paris_1_256"),
        "scenarios": 30,
        "rollouts": 10,
        "small": budget_of(SMALL_BUDGETS, quick=False),
    },
    "quick": {
        "learn_maps": ("empty-48-48",),
        "transfer_maps": ("empty-32-32",),
        "scenarios": 16,
        "rollouts": 10,
        "small": budget_of(SMALL_BUDGETS, quick=True),
    },
}
"""How much (`budget_of`): the maps learned and those for transfer, scenarios a map, rollouts a scenario, and
``small``: ours beside SB3 DQN on the small world (`steerable.experiments.effects_sb3`)."""


def _without_hazards(truth: Effects) -> GridMap:
    """The map with every hazard a wall: where scenarios are drawn, and where a walk starts."""
    height, width = truth.shape
    return GridMap(width, height, WallSet(~(truth.passable & ~truth.hazard)), None, None)


def safe_scenarios(terrain: TerrainMap, truth: Effects, count: int) -> ScenarioSet:
    """Held-out scenarios on cells that do not kill (drawn as if hazards were walls), steered on the map."""
    grid_map = terrain.grid_map
    drawing = _without_hazards(truth)
    drawn = random_scenarios(drawing, count=count, seed=SCENARIO_SEED, subgoals=(0, 2), round_trips=0.2)
    budget = min(map_budget(grid_map), 4 * (grid_map.width + grid_map.height))  # a leg's steps, slips and all
    return ScenarioSet(drawn.scenarios, grid_map, drawn.order, budget, source=drawn.source)


def controllers_for(terrain: TerrainMap, learned: Effects, truth: Effects) -> dict[str, Callable[[], Controller]]:
    """A fresh controller of each kind (`CONTROLLERS`) for every rollout; the policies share what they solved."""
    grid_map, moves = terrain.grid_map, learned.moves
    no_slip = replace(learned, slip=np.zeros_like(learned.slip))
    solved: dict[str, dict[Any, Any]] = {"ours": {}, "no_slip": {}, "oracle": {}}
    blind = np.where(terrain.passable, 1.0, np.inf)
    return {
        "ours": lambda: ExpectedCostController(grid_map, learned, shared=solved["ours"]),
        "no_slip": lambda: ExpectedCostController(grid_map, no_slip, shared=solved["no_slip"]),
        "costs": lambda: WeightedController(grid_map, learned.costs, moves),
        "blind": lambda: WeightedController(grid_map, blind, moves),
        "oracle": lambda: ExpectedCostController(grid_map, truth, shared=solved["oracle"]),
    }


def steered(terrain: TerrainMap, learned: Effects, truth: Effects, budget: Budget, *, keep: int = 1) -> dict[str, Any]:
    """Every controller's rollouts on the map's held-out scenarios: each one's summary and seconds, and the rows
    of the first ``keep`` scenarios with their rollouts' paths (for the figures)."""
    scenario_set = safe_scenarios(terrain, truth, budget.scenarios)
    optima = [optimal_expected(truth, scenario) for scenario in scenario_set.scenarios]
    out: dict[str, Any] = {}
    for name, make in controllers_for(terrain, learned, truth).items():
        began = time.perf_counter()
        rows = play_scenarios(make, truth, scenario_set, rollouts=budget.rollouts, seed=SCENARIO_SEED, optima=optima)
        seconds = time.perf_counter() - began
        out[name] = {
            **rollout_summary(rows),
            "ms_per_rollout": 1000 * seconds / max(len(rows) * budget.rollouts, 1),
            "shown": [r.to_json() for r in rows[:keep]],
        }
    return out


def reproduce_effects(maps_dir: Path, out: Path, *, budget: Budget, log: Log) -> dict[str, Any]:
    """Run the experiment (see the module's docstring); the painted maps and the world are written under ``out``."""
    started = time.perf_counter()
    data = json.loads(shipped_world_path(WORLD).read_text("utf-8"))
    world = written_world(out, WORLD, data)
    transfer = [painted(maps_dir, name, TRANSFER_SEED, out) for name in budget.transfer_maps]
    rows: list[dict[str, Any]] = []
    transfers: list[dict[str, Any]] = []
    for map_name in budget.learn_maps:
        terrain = painted(maps_dir, map_name, PAINT_SEED, out)
        truth = world.cell_effects(terrain, 4)
        start = first_cell_of_largest(_without_hazards(truth))  # the experiment's choice of start, not the agent's
        result = train_terrain(terrain, world, TerrainConfig(moves=4), start=start)
        assert result.effects is not None
        summary = result.summary
        walk = {k: summary[k] for k in ("env_steps", "region_cells", "steps_per_free_cell", "deaths", "train_seconds")}
        learned = result.effects.effects(terrain, result.model.cost_grid(terrain), 4)
        row = {
            "map": map_name,
            **walk,
            "kinds": {row["kind"]: row for row in ground_table(result, world)},
            "steered": steered(terrain, learned, truth, budget, keep=1 if not rows else 0),  # the figure's
        }
        rows.append(row)
        log(_line(map_name, row))
        for other in transfer:
            other_learned = result.effects.effects(other, result.model.cost_grid(other), 4)
            moved = steered(other, other_learned, world.cell_effects(other, 4), budget, keep=0)
            transfers.append({"learned_on": map_name, "map": Path(other.source).stem, "steered": moved})
            log(_line(f"{map_name} -> {Path(other.source).stem}", transfers[-1]))
    small = small_world(world, budget.small)
    log(_small_line(small))
    return results_of(
        "effects",
        started,
        budget=dict(budget),
        world={"name": WORLD, **data},
        rows=rows,
        transfer=transfers,
        small_world=small,
        machine=machine(),
    )


def _small_line(small: dict[str, Any]) -> str:
    ours = small["ours"]
    parts = [f"{small['map']}: ours {ours['env_steps']:,} steps, {ours['deaths']} death(s),"]
    parts += [f"{t['task']} {t['success_share']:.0%}" for t in ours["tasks"]]
    for task in small["sb3_dqn"]:
        best = task["best"]
        parts.append(f"; SB3 DQN {task['task']} best {best['success_share']:.0%} at {task['steps_to_best']:,} steps")
    return " ".join(parts)


def _line(name: str, row: dict[str, Any]) -> str:
    parts = [f"{name}:"]
    if "env_steps" in row:
        parts.append(f"{row['env_steps']:,} steps ({row['steps_per_free_cell']:.2f} a cell), {row['deaths']} death(s);")
    for key, v in row["steered"].items():
        share, ratio = v["success_share"], v["mean_cost_ratio"]
        parts.append(
            f"{key} {share:.1%}" + (f" x{ratio:.3f}" if ratio is not None else "") if share is not None else f"{key} -"
        )
    return " ".join(parts)
