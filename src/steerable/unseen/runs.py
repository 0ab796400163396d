"""A ``train maps`` run directory, and its sub-goal network as a controller on any map.

A maps run holds::

    config.json            format, version, task "maps", the resolved MapsConfig
    subgoal.safetensors    the map-conditioned sub-goal network
    inverse.safetensors    the inverse module
    metrics.jsonl          one row of metrics every 2% of training
    summary.json           wall time, exploration coverage, inverse-module accuracy, reverse-move errors
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from steerable import __version__
from steerable.envs.generate import MAX_SIDE
from steerable.envs.maps import GridMap, Pos
from steerable.errors import InputError
from steerable.evaluation.scenarios import DEFAULT_BUDGET
from steerable.files import write_json_atomic, write_text_atomic
from steerable.training.runs import (
    CONFIG_FILE,
    MAPS_TASK,
    RUN_FORMAT,
    RUN_VERSION,
    Run,
    load_module,
    load_run,
    new_run_dir,
    read_header,
    save_module,
)
from steerable.unseen.net import MapPlanner, PatchNet
from steerable.unseen.train import InverseLearner, MapsConfig, TrainMapsResult, maps_config_from_dict, patch_q


@dataclass
class MapsRun:
    """A loaded ``train maps`` run: it steers on any map up to 64 x 64 (32 x 32 measured)."""

    path: Path
    config: MapsConfig
    net: MapPlanner | PatchNet
    summary: dict[str, Any]

    def controller(self, grid_map: GridMap) -> MapController:
        return MapController(self.net, grid_map)


def build_net(config: MapsConfig) -> MapPlanner | PatchNet:
    return MapPlanner(config.hidden) if config.network == "planner" else PatchNet()


def save_maps_run(result: TrainMapsResult, out: str | Path) -> Path:
    """Write ``result`` to a new run directory ``out``."""
    out = new_run_dir(out)
    save_module(out / "subgoal.safetensors", "subgoal", result.net)
    save_module(out / "inverse.safetensors", "inverse", result.inverse)
    write_text_atomic(out / "metrics.jsonl", "".join(json.dumps(row) + "\n" for row in result.metrics))
    write_json_atomic(out / "summary.json", result.summary)
    write_json_atomic(  # last: its presence marks a complete run
        out / CONFIG_FILE,
        {
            "format": RUN_FORMAT,
            "version": RUN_VERSION,
            "steerable": __version__,
            "task": MAPS_TASK,
            "config": result.config.to_dict(),
        },
    )
    return out


def open_run(path: str | Path) -> Run | MapsRun:
    """Read any run directory: one map's (`load_run`) or a map-conditioned ``train maps`` run."""
    path = Path(path)
    if read_header(path).get("task") == MAPS_TASK:
        return load_maps_run(path)
    return load_run(path)


def load_maps_run(path: str | Path) -> MapsRun:
    """Read a ``train maps`` run; a missing or corrupt part is an `InputError` naming the file."""
    path = Path(path)
    header = read_header(path)
    if header.get("task") != MAPS_TASK:
        raise InputError(f"{path}: not a train-maps run")
    config_data = header.get("config")
    if not isinstance(config_data, dict):
        raise InputError(f"{path / CONFIG_FILE}: corrupt (no config)")
    config = maps_config_from_dict(config_data, source=str(path / CONFIG_FILE))
    net = build_net(config)
    load_module(path / "subgoal.safetensors", "subgoal", net)
    load_module(path / "inverse.safetensors", "inverse", InverseLearner(config.inverse_hidden).net)
    try:
        summary = json.loads((path / "summary.json").read_text("utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        summary = {}
    return MapsRun(path, config, net, summary)


STEER_MAX_SIDE = 2 * MAX_SIDE
"""The largest map a train-maps run steers on: twice the generators' largest (planning cost grows with area
times path length; 32 x 32 is what we measure)."""


def default_budget(grid_map: GridMap) -> int:
    """The sub-goal budget a train-maps run steers with when none is given: the default 100, or the map's free
    cells when they are more (a leg of a 32 x 32 maze can be 300 steps)."""
    return max(DEFAULT_BUDGET, len(grid_map.free_cells))


def check_map_size(grid_map: GridMap) -> None:
    if grid_map.width > STEER_MAX_SIDE or grid_map.height > STEER_MAX_SIDE:
        raise InputError(
            f"a train-maps run steers on maps up to {STEER_MAX_SIDE} x {STEER_MAX_SIDE}, got a {grid_map.describe()}"
        )


@dataclass
class MapController:
    """The map-conditioned sub-goal network steering greedily on ``grid_map``: one plan per given goal."""

    net: MapPlanner | PatchNet
    grid_map: GridMap
    _plans: dict[Pos, np.ndarray] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_map_size(self.grid_map)
        self._walls = self.grid_map.wall_mask

    def q_map(self, goal: Pos) -> np.ndarray:
        """Q (4, H, W) of every cell for ``goal``: minus the steps the network expects to need."""
        if goal not in self._plans:
            assert isinstance(self.net, MapPlanner)
            walls = torch.from_numpy(self._walls[None])
            values, moves, _ = self.net.plan(walls, torch.tensor([goal]))
            q = self.net.q_values(moves, values, self.net.floor(walls))[0].numpy()
            if len(self._plans) > 64:  # a long session of many goals: start the cache again
                self._plans.clear()
            self._plans[goal] = q
        return self._plans[goal]

    def act(self, position: Pos, goal: Pos) -> int:
        if isinstance(self.net, PatchNet):
            return int(np.argmax(patch_q(self.net, self._walls, position, goal)))
        return int(np.argmax(self.q_map(goal)[:, position[1], position[0]]))
