"""A ``train terrain`` run: it steers by A* over the costs it learned, or by the policy of least expected cost
over what it learned ground does, and its directory.

A terrain run holds::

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable.errors import InputError
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.terrain import MARKS, TerrainMap, kinds_of_marks, read_terrain
from steerable.methods.run_files import CONFIG_FILE, new_run_dir, write_header
from steerable.methods.terrain.agent import CostModel, KindCosts
from steerable.methods.terrain.config import TerrainConfig, terrain_config_from_dict
from steerable.methods.terrain.effects import DIRECTIONS, KindEffectsLearner
from steerable.planning.effects import Effects

if TYPE_CHECKING:
    from steerable.envs.world import World
    from steerable.evaluation.controllers import Controller
    from steerable.methods.terrain.train import TerrainResult

TERRAIN_TASK = "terrain"


def terrain_run(result: TerrainResult) -> TerrainRun:
    """The run ``result`` trained, in memory."""
    return TerrainRun(
        None, result.config, result.terrain, result.start, result.model, dict(result.summary), result.effects
    )


def load_model(data: Any, *, source: str) -> CostModel:
    """A cost model from its ``costs.json``."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: corrupt cost model")
    if data.get("model") == "shade":
        from steerable.methods.terrain.shade import ShadeCosts

        return ShadeCosts.from_dict(data, source=source)
    return KindCosts.from_dict(data, source=source)


def read_terrain_run(path: Path, header: dict[str, Any]) -> TerrainRun:
    """Read the ``train terrain`` run ``path`` whose header is ``header``; a missing or corrupt part is an
    `InputError` naming the file."""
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

    path: Path | None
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

    @property
    def controllers(self) -> tuple[str, ...]:
        """Where it learned effects, the policy of least expected cost over them first (``expected``, the
        default: the ground may slip; `steerable.evaluation.policies`), then A* over the learned costs
        (``costs``); a run that learned costs alone, A* over them."""
        return ("expected", "costs") if self.effects is not None else ("costs",)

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

    def learned_costs(self, terrain: TerrainMap) -> np.ndarray:
        """What it learned each cell of ``terrain`` costs (inf on walls)."""
        return self.model.cost_grid(terrain)

    def ground(self, world: World | None = None) -> list[dict[str, Any]]:
        """What it learned of each kind of its map, with ``world``'s truth beside it (`ground_table`)."""
        return ground_table(self, world)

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
        if which == "expected":
            from steerable.evaluation.policies import ExpectedCostController

            # every controller of a map shares the policies solved over what the run learned of it
            if grid_map not in self._solved:
                self._solved[grid_map] = (self.learned_effects(grid_map), {})
            effects, solved = self._solved[grid_map]
            return ExpectedCostController(grid_map, effects, shared=solved)
        from steerable.evaluation.controllers import WeightedController

        costs = self.model.cost_grid(self._terrain_of(grid_map))
        return WeightedController(grid_map, costs, self.config.moves)

    def default_budget(self, grid_map: GridMap) -> int:
        from steerable.evaluation.scenarios import map_budget

        return map_budget(grid_map)

    def visit_counts(self, which: str) -> np.ndarray | None:
        return None

    def describe(self) -> dict[str, Any]:
        """What a client is shown: its map, its kinds with their colours and learned costs."""
        terrain = self.terrain
        learned = self.model.cost_grid(terrain)
        return {
            "task": TERRAIN_TASK,
            "width": terrain.width,
            "height": terrain.height,
            "env_steps": self.summary.get("env_steps", 0),
            "seed": self.config.seed,
            "model": self.config.model,
            "controllers": list(self.controllers),
            "map": terrain.grid_map.to_rows(marks=False),
            "start": list(self.start),
            "target": None,
            "moves": self.config.moves,
            "colours": terrain.colours.tolist(),
            "learned_costs": np.where(np.isfinite(learned), learned, -1.0).round(4).tolist(),
        }

    def save(self, out: str | Path) -> Path:
        """Write the run to the new directory ``out``: the map copied in, the learned model, the summary."""
        out = new_run_dir(out)
        source = Path(self.terrain.source)
        map_name = "map.png" if source.suffix.lower() == ".png" else "map.map"
        if source.is_file():
            shutil.copyfile(source, out / map_name)
        else:
            raise InputError(f"{source}: the terrain map's file is gone; a run keeps a copy of it")
        write_json_atomic(out / "costs.json", self.model.to_dict())
        if self.effects is not None:
            write_json_atomic(out / "effects.json", self.effects.to_dict())
        write_json_atomic(out / "summary.json", self.summary)
        write_header(
            out,
            {
                "task": TERRAIN_TASK,
                "config": self.config.to_dict(),
                "start": list(self.start),
                "map": map_name,
                "marks_as_kinds": kinds_of_marks(self.terrain),
            },
        )
        self.path = self.path or out
        return out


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
