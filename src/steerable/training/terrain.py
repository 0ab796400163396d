"""``steerable train terrain``: learn what each kind of ground of a map costs from the agent's own steps, and the
run it writes, which steers by A* over the learned costs (docs/protocol.md, Terrain).

The environment (`steerable.envs.terrain.TerrainEnv`) holds the world; the agent
(`steerable.agent.terrain.TerrainExplorer` and its cost model) sees only the map, where it stands and each
step's observed cost. A terrain run holds::

    config.json     format, version, task "terrain", the TerrainConfig, the start, the map file's name
    map.map|.png    the map it learned on, as given (the world is not kept: the run never had it)
    costs.json      the learned cost model (each kind's mean observed cost, its count and spread)
    effects.json    what each kind was learned to do besides its cost (slip, hazard, one-way; with the counts
                    behind them), where the run learned it (``effects``)
    shade.json      the shade network's weights (model "shade" only)
    summary.json    env_steps, wall time, the start's region, steps per free cell, the kinds never stepped on,
                    deaths (the runs that ended on a hazard while it learned)
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable import __version__
from steerable.agent.effects import DIRECTIONS, KindEffectsLearner
from steerable.agent.terrain import CostModel, KindCosts, TerrainExplorer
from steerable.config import TerrainConfig, terrain_config_from_dict
from steerable.errors import InputError
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.stages import Stage
from steerable.maps.terrain import MARKS, TerrainMap, kinds_of_marks, read_terrain
from steerable.planning.bfs import regions
from steerable.planning.effects import Effects
from steerable.training.run_files import CONFIG_FILE, RUN_FORMAT, RUN_VERSION, new_run_dir, read_header

if TYPE_CHECKING:
    from steerable.envs.world import World
    from steerable.evaluation.controllers import Controller, StageControllers

TERRAIN_TASK = "terrain"


@dataclass
class TerrainResult:
    """What `train_terrain` returns: the learned model and what the walk did."""

    config: TerrainConfig
    terrain: TerrainMap
    start: Pos
    model: CostModel
    summary: dict[str, Any]
    path: list[Pos] = field(repr=False)
    """Every cell the walk stood on, the start first (after a death, the start again)."""
    effects: KindEffectsLearner | None = None
    """What it learned ground does besides its cost (``config.effects``)."""


def make_model(config: TerrainConfig) -> CostModel:
    """The cost model ``config`` names, untrained."""
    if config.model == "shade":
        from steerable.agent.shade_costs import ShadeCosts

        return ShadeCosts(seed=config.seed)
    return KindCosts(precision=config.precision, least=config.least)


def first_cell_of_largest(grid_map: GridMap) -> Pos:
    """The first cell, row by row, of the map's largest region: where a walk starts."""
    labels, sizes = regions(grid_map)
    y, x = np.argwhere(labels == int(np.argmax(sizes)))[0]
    return int(x), int(y)


EFFECTS_LEAST_BUDGET = 3000
"""The least default budget where the walk learns effects: a slip chance near 0.3 known to a standard error of
0.03 takes about 230 moves from its kind, whatever the map's size, so a tiny map's two steps a free cell would
stop it half-learned (on the shipped 12 x 9 bridge.map: 140 steps, swamp's slip 0.11 of 0.3, the ledge not
found). The walk stops sooner once everything it can reach is known (bridge.map: about 1,000 to 2,100 steps)."""


def train_terrain(
    terrain: TerrainMap | str | Path,
    world: World | str | Path,
    config: TerrainConfig,
    *,
    start: Pos | None = None,
    progress: Callable[[dict[str, float]], None] | None = None,
) -> TerrainResult:
    """Walk ``terrain`` in ``world`` from ``start`` (else the map's ``S``, else the first cell of its largest
    region: a Moving AI map's ``S`` is swamp, not a start), learning each kind's cost (and, with
    ``config.effects``, its slip, whether it kills and its one way), until the models want nothing more that it
    can reach or ``config.steps`` (default: one step per free cell of the start's region, two with effects)
    run out. A step onto a hazard ends the run: the walk goes on from the start, and the summary counts the
    deaths. Only the env reads ``world``'s costs and effects; the map is read with the letters it names as
    kinds (`read_terrain`: ``S`` among them is swamp, not the start)."""
    from steerable.envs.terrain import TerrainEnv
    from steerable.envs.world import World, read_world

    began = time.perf_counter()
    world = world if isinstance(world, World) else read_world(world)
    terrain = read_terrain(terrain, kinds=world.letters)
    if start is None and terrain.grid_map.start is None:
        start = first_cell_of_largest(terrain.grid_map)
    env = TerrainEnv(terrain_map=terrain, world=world, moves=config.moves, start=start, max_steps=2**62)
    env.reset(seed=config.seed)
    start = env.start
    labels, sizes = regions(terrain.grid_map)
    region = int(sizes[labels[start[1], start[0]]])
    learns_effects = config.effects and config.model == "table"  # a shade network's every colour is no kind
    budget = config.steps if config.steps is not None else region * (2 if learns_effects else 1)
    if config.steps is None and learns_effects:
        budget = max(budget, EFFECTS_LEAST_BUDGET)  # a slip chance asks its moves whatever the map's size
    model = make_model(config)
    effects = KindEffectsLearner(slip_error=config.slip_error) if learns_effects else None
    explorer = TerrainExplorer(terrain, model, config.moves, effects)
    position, path, steps, deaths = start, [start], 0, 0
    report_every = max(1, budget // 50)
    while steps < budget:
        action = explorer.act(position)
        if action is None:
            break
        _, _, ended, _, info = env.step(action)
        landed = info["position"]
        explorer.observe(position, action, landed, info["cost"], ended=ended)
        position = landed
        steps += 1
        if ended:  # a hazard (there is no target): the run goes on from the start
            deaths += 1
            env.reset()
            position = start
            explorer.restarted()
        path.append(position)
        if progress is not None and steps % report_every == 0:
            progress({"episodes": steps, "coverage": steps / budget, "sps": steps / (time.perf_counter() - began)})
    model.finish(terrain)
    reached = {terrain.label_at(p) for p in path}
    if effects is not None:
        reached |= {label for label, k in effects.kinds.items() if k.deaths}
    in_region = {terrain.labels[k] for k in np.unique(terrain.kinds[labels == labels[start[1], start[0]]])}
    summary = {
        "env_steps": steps,
        "train_seconds": time.perf_counter() - began,
        "region_cells": region,
        "steps_per_free_cell": steps / region,
        "budget": budget,
        "stopped": "learned" if steps < budget else "budget",
        "kinds": len(terrain.labels),
        "kinds_stepped_on": len(reached),
        "kinds_in_region_never_stepped_on": sorted(in_region - reached)[:20],
        "deaths": deaths,
    }
    return TerrainResult(config, terrain, start, model, summary, path, effects)


def save_terrain_run(result: TerrainResult, out: str | Path) -> Path:
    """Write ``result`` to a new run directory ``out``: the map copied in, the learned model, the summary."""
    out = new_run_dir(out)
    source = Path(result.terrain.source)
    map_name = "map.png" if source.suffix.lower() == ".png" else "map.map"
    if source.is_file():
        shutil.copyfile(source, out / map_name)
    else:
        raise InputError(f"{source}: the terrain map's file is gone; a run keeps a copy of it")
    write_json_atomic(out / "costs.json", result.model.to_dict())
    if result.effects is not None:
        write_json_atomic(out / "effects.json", result.effects.to_dict())
    write_json_atomic(out / "summary.json", result.summary)
    write_json_atomic(
        out / CONFIG_FILE,
        {
            "format": RUN_FORMAT,
            "version": RUN_VERSION,
            "steerable": __version__,
            "task": TERRAIN_TASK,
            "config": result.config.to_dict(),
            "start": list(result.start),
            "map": map_name,
            "marks_as_kinds": kinds_of_marks(result.terrain),
        },
    )
    return out


def load_model(data: Any, *, source: str) -> CostModel:
    """A cost model from its ``costs.json``."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: corrupt cost model")
    if data.get("model") == "shade":
        from steerable.agent.shade_costs import ShadeCosts

        return ShadeCosts.from_dict(data, source=source)
    return KindCosts.from_dict(data, source=source)


def load_terrain_run(path: str | Path) -> TerrainRun:
    """Read a ``train terrain`` run; a missing or corrupt part is an `InputError` naming the file."""
    path = Path(path)
    header = read_header(path)
    if header.get("task") != TERRAIN_TASK:
        raise InputError(f"{path}: not a train-terrain run")
    config = terrain_config_from_dict(header.get("config", {}), source=str(path / CONFIG_FILE))
    start = header.get("start")
    map_name = header.get("map")
    if map_name not in ("map.map", "map.png") or not isinstance(start, list) or len(start) != 2:
        raise InputError(f"{path / CONFIG_FILE}: corrupt (no map or start)")
    marks_as_kinds = header.get("marks_as_kinds", [])
    if not isinstance(marks_as_kinds, list) or not set(marks_as_kinds) <= set(MARKS):
        raise InputError(f"{path / CONFIG_FILE}: corrupt (marks_as_kinds)")
    terrain = read_terrain(path / map_name, kinds=marks_as_kinds)  # read as it was in training
    try:
        model_data = json.loads((path / "costs.json").read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path / 'costs.json'}: missing cost model") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise InputError(f"{path / 'costs.json'}: corrupt (not JSON)") from None
    model = load_model(model_data, source=str(path / "costs.json"))
    effects = None
    if (path / "effects.json").exists():
        try:
            effects_data = json.loads((path / "effects.json").read_text("utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise InputError(f"{path / 'effects.json'}: corrupt (not JSON)") from None
        effects = KindEffectsLearner.from_dict(effects_data, source=str(path / "effects.json"))
    try:
        summary = json.loads((path / "summary.json").read_text("utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        summary = {}
    return TerrainRun(path, config, terrain, (int(start[0]), int(start[1])), model, summary, effects)


@dataclass
class TerrainRun:
    """A loaded ``train terrain`` run (a `steerable.evaluation.steerable_run.SteerableRun`): it steers by A* over
    the costs it learned, on its own map or any map whose kinds it learned."""

    path: Path
    config: TerrainConfig
    terrain: TerrainMap
    """The map it learned on."""
    start: Pos
    model: CostModel
    summary: dict[str, Any]
    effects: KindEffectsLearner | None = None
    """What it learned ground does besides its cost (None: a run that learned costs alone)."""
    _terrains: dict[GridMap, TerrainMap] = field(default_factory=dict, repr=False)
    _solved: dict[GridMap, tuple[Effects, dict[Pos, Any]]] = field(default_factory=dict, repr=False)

    kind = TERRAIN_TASK
    steers_any_map = True
    steers_stages = False
    move_model = None
    plans_costs = True

    @property
    def controllers(self) -> tuple[str, ...]:
        """A* over the learned costs (``costs``, the default), and where it learned effects the policy of least
        expected cost over them (``policy``, `steerable.evaluation.policies`)."""
        return ("costs", "policy") if self.effects is not None else ("costs",)

    def learned_effects(self, grid_map: GridMap) -> Effects:
        """What it learned of ``grid_map``'s terrain, cell by cell: costs, and slip, hazards and one-way cells
        where it learned them."""
        terrain = self._terrain_of(grid_map)
        costs = self.model.cost_grid(terrain)
        if self.effects is None:
            return Effects.plain(costs, self.config.moves)
        return self.effects.effects(terrain, costs, self.config.moves)

    @property
    def moves(self) -> int:
        """4 or 8, as its config chose."""
        return self.config.moves

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def where(self) -> str:
        return f"its {self.terrain.width}x{self.terrain.height} terrain map, or any map of the kinds it learned"

    @property
    def layout(self) -> GridMap:
        return self.terrain.grid_map

    def terrain_map(self, map_file: str | Path | TerrainMap | None) -> TerrainMap:
        """The terrain it steers on: its own, or ``map_file``'s, refused where it holds a kind never learned."""
        if map_file is None:
            return self.terrain
        terrain = read_terrain(map_file, kinds=kinds_of_marks(self.terrain))  # its S a kind where the run's was
        unknown = self.model.unknown(terrain)
        if unknown and not (
            terrain.grid_map.same_layout(self.terrain.grid_map) and terrain.labels == self.terrain.labels
        ):
            x, y = terrain.first_cell(terrain.labels.index(unknown[0]))
            raise InputError(
                f"{terrain.source}: the kind {unknown[0]!r} (first at [{x}, {y}]) was never stepped on by the run "
                f"{self.path}"
            )
        self._terrains[terrain.grid_map] = terrain
        return terrain

    def steering_map(self, map_file: str | Path | GridMap | None) -> GridMap:
        if isinstance(map_file, GridMap):
            return map_file
        return self.terrain_map(map_file).grid_map

    def _terrain_of(self, grid_map: GridMap) -> TerrainMap:
        if grid_map.same_layout(self.terrain.grid_map) and grid_map not in self._terrains:
            return self.terrain
        found = self._terrains.get(grid_map) or next(
            (t for g, t in self._terrains.items() if g.same_layout(grid_map)), None
        )
        if found is None:
            raise InputError("a terrain run steers on a terrain map (give --map FILE)")
        return found

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        if which not in self.controllers:
            raise InputError(
                f"a train-terrain run steers by {' or '.join(self.controllers)} (A* over its learned costs"
                + (", or the policy over what it learned ground does)" if self.effects is not None else ")")
            )
        if which == "policy":
            from steerable.evaluation.policies import PolicyController

            # every controller of a map shares the policies solved over what the run learned of it
            if grid_map not in self._solved:
                self._solved[grid_map] = (self.learned_effects(grid_map), {})
            effects, solved = self._solved[grid_map]
            return PolicyController(grid_map, effects, shared=solved)
        from steerable.evaluation.controllers import WeightedController

        costs = self.model.cost_grid(self._terrain_of(grid_map))
        return WeightedController(grid_map, costs, self.config.moves)

    def stage_controllers(self, stages: tuple[Stage, ...]) -> StageControllers:
        raise InputError("a train-terrain run steers on terrain maps, not key-door stages")

    def default_budget(self, grid_map: GridMap) -> int:
        from steerable.evaluation.scenarios import map_budget

        return map_budget(grid_map)

    def visit_counts(self, which: str) -> np.ndarray | None:
        return None

    def describe(self) -> dict[str, Any]:
        """What a client is shown: its map, its kinds with their colours and learned costs."""
        terrain = self.terrain
        zeros = [[0] * terrain.width for _ in range(terrain.height)]
        learned = self.model.cost_grid(terrain)
        return {
            "task": TERRAIN_TASK,
            "width": terrain.width,
            "height": terrain.height,
            "episodes": self.summary.get("env_steps", 0),
            "seed": self.config.seed,
            "subgoal_objective": f"learned costs ({self.config.model})",
            "visits": zeros,
            "visits_subgoal": zeros,
            "reaches_target": False,
            "controllers": list(self.controllers),
            "map": terrain.grid_map.to_rows(marks=False),
            "start": list(self.start),
            "target": None,
            "moves": self.config.moves,
            "colours": terrain.colours.tolist(),
            "learned_costs": np.where(np.isfinite(learned), learned, -1.0).round(4).tolist(),
        }


def is_terrain_run(path: str | Path) -> bool:
    """Whether ``path`` holds a ``train terrain`` run (its config.json says so); a folder that is no run at all
    is left to the reader of other runs to refuse."""
    try:
        return read_header(Path(path)).get("task") == TERRAIN_TASK
    except InputError:
        return False


def ground_table(run: TerrainRun | TerrainResult, world: World | None = None) -> list[dict[str, Any]]:
    """Each kind of the run's map (a loaded run, or one just trained): what it learned (cost, and where it
    learned effects its slip chance, whether it kills, its one way, with the steps behind them); with
    ``world``, the truth beside it (read here, to measure: the run never had it)."""
    terrain = run.terrain
    learned = run.effects.table() if run.effects is not None else {}
    truth = world.cell_effects(terrain) if world is not None else None
    costs, unknown = run.model.cost_grid(terrain), set(run.model.unknown(terrain))
    rows = []
    for index, label in enumerate(terrain.labels):
        x, y = terrain.first_cell(index)
        steps = learned.get(label)
        row: dict[str, Any] = {
            "kind": label,
            "cells": int(terrain.counts[index]),
            "cost": float(costs[y, x]) if label not in unknown else None,
            "slip": steps["slip"] if steps else None,
            "hazard": steps["hazard"] if steps else None,
            "one_way": steps["one_way"] if steps else None,
            "moves_from": steps["moves"] if steps else 0,
        }
        if truth is not None:
            row["true"] = {
                "cost": float(truth.costs[y, x]),
                "slip": float(truth.slip[y, x]),
                "hazard": bool(truth.hazard[y, x]),
                "one_way": DIRECTIONS.get(int(truth.one_way[y, x])),
            }
        rows.append(row)
    return rows
