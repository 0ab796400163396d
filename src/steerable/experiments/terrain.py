"""`steerable reproduce terrain`: costs learned from the agent's own steps, on real maps with kinds of ground.

Per map of the Moving AI benchmark (``--maps``), kinds of ground painted by `paint_terrain` (seed 1; the
transfer maps seed 2), two worlds (`WORLDS`), 4 and 8 moves: **learning** (`train_terrain`), **steering**
held-out scenarios by A* over the learned costs beside the terrain-blind planner and the oracle,
**transfer** to maps never stepped on, **appearance** (a shaded PNG: `shaded_case`) and **the paper's agent**
(`steerable.experiments.terrain_paper`). The report's text (``data/reports/terrain.md``) says how each is
measured.
"""

from __future__ import annotations

import json
import resource
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from steerable.envs.registry import TERRAIN
from steerable.envs.terrain import shipped_map_path
from steerable.envs.world import COST_WORLDS, World, shipped_world_path, world_of
from steerable.errors import InputError
from steerable.evaluation.controllers import WeightedController
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.evaluation.scenarios import ScenarioSet, map_budget
from steerable.evaluation.terrain_costs import measured
from steerable.experiments.parallel import Budget, Log, results_of
from steerable.experiments.terrain_paper import terrain_paper
from steerable.files import write_json_atomic
from steerable.machine import machine
from steerable.maps.grid_map import GridMap
from steerable.maps.terrain import LETTER_COLOURS, TerrainMap, paint_terrain, read_terrain, write_terrain
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.shade import ShadeCosts
from steerable.methods.terrain.train import first_cell_of_largest, train_terrain

WORLDS: dict[str, dict[str, Any]] = {
    name: json.loads(shipped_world_path(name).read_text("utf-8")) for name in COST_WORLDS
}
"""The two shipped worlds (``steerable/data/worlds``): what each painted kind costs, and the observation noise.
``roads`` has a kind cheaper than ground, where a heuristic not scaled by the least cost would lose
optimality."""

PAINT_SEED, TRANSFER_SEED, SCENARIO_SEED = 1, 2, 3000


BUDGETS: dict[str, dict[str, Any]] = {
    "full": {
        "learn_maps": ("Berlin_1_256", "den312d"),
        "transfer_maps": ("Boston_0_256", "Paris_1_256"),
        "scenarios": 200,
        "moves": (4, 8),
        "paper_episodes": 10_000,
        "paper_seeds": 3,
    },
    "quick": {
        "learn_maps": ("32room_000",),
        "transfer_maps": ("empty-32-32",),
        "scenarios": 40,
        "moves": (4, 8),
        "paper_episodes": 2000,
        "paper_seeds": 1,
    },
}
"""How much (`budget_of`): the maps learned and those for transfer, scenarios a map, the moves, and the paper's
agent's episodes and seeds (`steerable.experiments.terrain_paper`; the full row: the paper's grid budget)."""


def check_terrain_maps(maps_dir: Path, names: Iterable[str], experiment: str = "terrain") -> None:
    """Refuse, in one line, a maps folder without every benchmark map ``reproduce EXPERIMENT`` paints."""
    for name in names:
        if not (maps_dir / f"{name}.map").is_file():
            raise InputError(f"{maps_dir}: no {name}.map (reproduce {experiment} paints these benchmark maps)")


def painted(maps_dir: Path, name: str, seed: int, out: Path) -> TerrainMap:
    """The benchmark map ``name`` with kinds painted (seed ``seed``), written to ``out/maps`` and read back."""
    grid_map = GridMap.from_file(maps_dir / f"{name}.map")
    path = write_terrain(out / "maps" / f"{name}-terrain-{seed}.map", paint_terrain(grid_map, seed))
    return read_terrain(path)


def written_world(out: Path, name: str, data: dict[str, Any]) -> World:
    """The world ``data``, written to ``out/worlds/NAME.json`` and read from there (its source that file)."""
    return world_of(data, source=write_json_atomic(out / "worlds" / f"{name}.json", data))


def scenarios_on(grid_map: GridMap, count: int) -> ScenarioSet:
    """The held-out scenarios of a map: 0-2 sub-goals, a fifth round trips, seed `SCENARIO_SEED`."""
    drawn = random_scenarios(grid_map, count=count, seed=SCENARIO_SEED, subgoals=(0, 2), round_trips=0.2)
    return ScenarioSet(drawn.scenarios, grid_map, drawn.order, map_budget(grid_map), source=drawn.source)


def steered_over(
    terrain: TerrainMap, world: World, learned: dict[str, np.ndarray], moves: int, count: int
) -> dict[str, dict[str, Any]]:
    """A* over each of the ``learned`` cost grids, the terrain-blind planner (every move 1) and the oracle (the
    world's true costs) on the map's held-out scenarios, each measured at the true costs; by name."""
    true_costs = world.cell_costs(terrain)
    scenario_set = scenarios_on(terrain.grid_map, count)
    grids = {**learned, "blind": np.where(terrain.passable, 1.0, np.inf), "oracle": true_costs}
    return {
        name: measured(WeightedController(terrain.grid_map, costs, moves), scenario_set, true_costs)
        for name, costs in grids.items()
    }


def reproduce_terrain(maps_dir: Path, out: Path, *, budget: Budget, log: Log) -> dict[str, Any]:
    """Run the experiment (see the module's docstring); the painted maps and the worlds are written under
    ``out`` so that every number can be checked against them."""
    started = time.perf_counter()
    worlds = {name: written_world(out, name, data) for name, data in WORLDS.items()}
    transfer = [painted(maps_dir, name, TRANSFER_SEED, out) for name in budget.transfer_maps]
    rows, transfers = [], []
    for map_name in budget.learn_maps:
        terrain = painted(maps_dir, map_name, PAINT_SEED, out)
        start = first_cell_of_largest(terrain.grid_map)
        for world_name, world in worlds.items():
            for moves in budget.moves:
                result = train_terrain(terrain, world, TerrainConfig(moves=moves, effects=False), start=start)
                learned = result.model.cost_grid(terrain)
                steered = steered_over(terrain, world, {"ours": learned}, moves, budget.scenarios)
                row = {"map": map_name, "world": world_name, "moves": moves, **_walk(result.summary), **steered}
                rows.append(row)
                log(_line(row))
                for other in transfer:
                    moved = steered_over(other, world, {"ours": result.model.cost_grid(other)}, moves, budget.scenarios)
                    transfers.append(
                        {"learned_on": map_name, "map": other.source, "world": world_name, "moves": moves, **moved}
                    )
                    log(_line({**transfers[-1], "map": f"{map_name} -> {Path(other.source).stem}"}))
    appearance = shaded_case(maps_dir, budget.learn_maps[0], out, budget.scenarios, log)
    paper = paper_case(worlds["lakes"], budget, log)
    return results_of(
        "terrain",
        started,
        budget=dict(budget),
        worlds=WORLDS,
        rows=rows,
        transfer=transfers,
        appearance=appearance,
        paper=paper,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        machine=machine(),
    )


PAPER_START, PAPER_TARGET = (12, 6), (23, 12)
"""The paper's agent's task on the shipped 24 x 16 terrain map: from its middle to its far corner."""


def paper_case(world: World, budget: Budget, log: Log) -> list[dict[str, Any]]:
    """The paper's agent on the shipped small terrain map in ``world``, one entry a seed
    (`steerable.experiments.terrain_paper.terrain_paper`)."""
    terrain = read_terrain(shipped_map_path(TERRAIN.map_file))
    scenario_set = scenarios_on(terrain.grid_map, 40)
    seeds = []
    for seed in range(budget.paper_seeds):
        entry = terrain_paper(
            terrain, world, PAPER_START, PAPER_TARGET, scenario_set, episodes=budget.paper_episodes, seed=seed
        )
        seeds.append(entry)
        variants = ", ".join(f"{name} {v['success']:.0%}" for name, v in entry["variants"].items())
        log(f"the paper's agent, seed {seed}: sub-goal network steers {variants}; ours {entry['ours']['success']:.0%}")
    return seeds


def _walk(summary: dict[str, Any]) -> dict[str, Any]:
    keep = ("env_steps", "region_cells", "steps_per_free_cell", "train_seconds", "stopped", "kinds_stepped_on")
    return {key: summary[key] for key in keep}


def _line(row: dict[str, Any]) -> str:
    parts = [f"{row['map']} {row['world']} {row['moves']} moves:"]
    if "env_steps" in row:
        parts.append(f"{row['env_steps']} steps ({row['steps_per_free_cell']:.3f} a cell),")
    for name in ("ours", "blind", "oracle"):
        ratio = row[name]["mean_cost_ratio"]
        parts.append(f"{name} {ratio:.4f}" if ratio is not None else f"{name} -")
    return " ".join(parts)


def shaded_terrain(terrain: TerrainMap, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A shaded image of ``terrain`` and its cost grid: each cell its kind's colour times a shade in
    [0.85, 1.15], and its cost the `WORLDS` ``lakes`` cost of its kind times ``1 + 0.5 * s`` for the same shade
    ``s`` in [-1, 1]: what a cell costs shows in how light it is, and no two cells need look alike."""
    rng = np.random.default_rng(seed)
    shade = rng.uniform(-1.0, 1.0, (terrain.height, terrain.width))
    pixels = np.zeros((terrain.height, terrain.width, 3), dtype=np.uint8)
    costs = np.ones((terrain.height, terrain.width))
    base = {k: v["cost"] for k, v in WORLDS["lakes"]["terrain"].items()}
    for index, label in enumerate(terrain.labels):
        cells = terrain.kinds == index
        colour = np.array(LETTER_COLOURS[label], dtype=np.float64)
        pixels[cells] = np.clip(colour[None] * (1 + 0.15 * shade[cells][:, None]), 1, 255).astype(np.uint8)
        costs[cells] = base[label] * (1 + 0.5 * shade[cells])
    return pixels, costs


def colour_table(model: ShadeCosts, terrain: TerrainMap) -> np.ndarray:
    """A lookup table of colours from the same walk's observations: each colour's mean observed cost, and a
    colour never stepped on the mean of all (what a table can say of it)."""
    seen: dict[tuple[int, int, int], list[float]] = {}
    for colour, cost in zip(model.colours, model.costs, strict=True):
        seen.setdefault(colour, []).append(cost)
    fallback = float(np.mean(model.costs))
    flat = terrain.colours.reshape(-1, 3)
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    per_colour = np.array([np.mean(seen.get((int(r), int(g), int(b)), [fallback])) for r, g, b in unique])
    grid = per_colour[inverse.reshape(-1)].reshape(terrain.height, terrain.width)
    return np.where(terrain.passable, grid, np.inf)


def shaded_case(maps_dir: Path, name: str, out: Path, count: int, log: Log) -> dict[str, Any]:
    """The appearance case on map ``name`` (see the module's docstring), 4 moves."""
    letters = painted(maps_dir, name, PAINT_SEED, out)
    pixels, costs = shaded_terrain(letters, PAINT_SEED)
    image = out / "maps" / f"{name}-shaded.png"
    image.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(image)
    np.save(out / "worlds" / "shaded-costs.npy", costs)
    world = written_world(out, "shaded", {"costs": "shaded-costs.npy", "noise": 0.1})
    terrain = read_terrain(image)
    start = first_cell_of_largest(terrain.grid_map)
    result = train_terrain(terrain, world, TerrainConfig(model="shade", effects=False), start=start)
    model = result.model
    assert isinstance(model, ShadeCosts)
    true_costs = world.cell_costs(terrain)
    learned = {"network": model.cost_grid(terrain), "table": colour_table(model, terrain)}
    row: dict[str, Any] = {"map": name, "colours": len(terrain.labels), **_walk(result.summary)}
    row.update(steered_over(terrain, world, learned, 4, count))
    stepped = np.zeros_like(terrain.passable)
    for x, y in result.path:
        stepped[y, x] = True
    unseen = terrain.passable & ~stepped
    for label, grid in learned.items():
        error = np.abs(grid[unseen] - true_costs[unseen]) / true_costs[unseen]
        row[label]["mean_cost_error_unstepped"] = float(error.mean())
    log(
        f"{name} shaded: {row['env_steps']} steps; network {row['network']['mean_cost_ratio']:.4f}, table "
        f"{row['table']['mean_cost_ratio']:.4f}, blind {row['blind']['mean_cost_ratio']:.4f}"
    )
    return row
