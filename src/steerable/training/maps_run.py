"""A ``train maps`` run directory (the map-conditioned method), which steers on any map.

A maps run holds::

    config.json            format, version, task "maps", the resolved MapsConfig
    subgoal.safetensors    the map-conditioned sub-goal network
    inverse.safetensors    the inverse module
    metrics.jsonl          one row of metrics every 2% of training
    summary.json           wall time, exploration coverage, inverse-module accuracy, reverse-move errors
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable import __version__
from steerable.agent.inverse import CrossMapInverseLearner
from steerable.config import MapsConfig, maps_config_from_dict
from steerable.envs.keydoor import Stage
from steerable.envs.maps import GridMap
from steerable.errors import InputError
from steerable.evaluation.scenarios import DEFAULT_BUDGET
from steerable.files import write_json_atomic, write_text_atomic
from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet
from steerable.training.maps import TrainMapsResult
from steerable.training.runs import (
    CONFIG_FILE,
    MAPS_TASK,
    RUN_FORMAT,
    RUN_VERSION,
    load_module,
    new_run_dir,
    read_header,
    save_module,
)

if TYPE_CHECKING:
    from steerable.evaluation.controllers import Controller, StageControllers


STARTING_MAP = ("rooms", 16, 16, 1)
"""The map a ``train maps`` run is shown on first, (kind, width, height, seed): it steers on any other."""


@dataclass
class MapsRun:
    """A loaded ``train maps`` run: it steers on any map up to 4096 x 4096 (the benchmark's 1491 x 656
    measured). It implements
    `steerable.training.runs.SteerableRun`, as the paper's `Run` does."""

    path: Path
    config: MapsConfig
    net: MapsSubgoalNet | PatchNet
    summary: dict[str, Any]

    kind = MAPS_TASK
    where = "any map"
    layout = None
    """No map of its own: it steers on the scenarios' map, whichever it is."""

    @property
    def seed(self) -> int:
        return self.config.seed

    def steering_map(self, map_file: str | Path | None) -> GridMap | None:
        """The map to steer on: ``map_file``'s, or None for the scenarios' own."""
        return GridMap.from_file(map_file) if map_file else None

    controllers = ("subgoal",)
    """It has no policy network: the sub-goal network is what steers."""

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        if which != "subgoal":
            raise InputError("a train-maps run steers its sub-goal network (controller subgoal)")
        from steerable.evaluation.controllers import MapController

        return MapController(self.net, grid_map)

    def stage_controllers(self, stages: tuple[Stage, ...]) -> StageControllers:
        raise InputError("a train-maps run steers on grid maps, not key-door stages")

    def default_budget(self, grid_map: GridMap) -> int:
        return default_budget(grid_map)

    def visit_counts(self, which: str) -> np.ndarray | None:
        return None  # it never walked the maps it steers on

    def describe(self) -> dict[str, Any]:
        """What a client is shown: no map of its own, so a generated one to start from, and no visit counts."""
        from steerable.envs.generate import generate_map

        grid_map = generate_map(*STARTING_MAP)
        zeros = [[0] * grid_map.width for _ in range(grid_map.height)]
        return {
            "task": MAPS_TASK,
            "width": grid_map.width,
            "height": grid_map.height,
            "episodes": self.config.episodes,
            "seed": self.config.seed,
            "subgoal_objective": f"{self.config.network}, {self.config.loss}",
            "visits": zeros,
            "visits_subgoal": zeros,
            "reaches_target": False,
            "map": grid_map.to_rows(),
            "start": None,
            "target": None,
        }


def build_net(config: MapsConfig) -> MapsSubgoalNet | PatchNet:
    return MapsSubgoalNet(config.hidden, config.moves) if config.network == "planner" else PatchNet()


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
    load_module(
        path / "inverse.safetensors",
        "inverse",
        CrossMapInverseLearner(config.inverse_hidden, num_moves=config.moves).net,
    )
    try:
        summary = json.loads((path / "summary.json").read_text("utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        summary = {}
    return MapsRun(path, config, net, summary)


def default_budget(grid_map: GridMap) -> int:
    """The sub-goal budget a train-maps run steers with when none is given: the default 100, or the map's free
    cells when they are more (a leg of a 32 x 32 maze can be 300 steps)."""
    return max(DEFAULT_BUDGET, int((~grid_map.wall_mask).sum()))
