"""A run of the map-conditioned method (`steerable train maps`), which steers on any map, and its directory.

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
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable.errors import InputError
from steerable.evaluation.scenarios import map_budget
from steerable.files import write_json_atomic, write_text_atomic
from steerable.maps.grid_map import GridMap
from steerable.methods.maps.config import MapsConfig, maps_config_from_dict
from steerable.methods.run_files import (
    CONFIG_FILE,
    MAPS_TASK,
    new_run_dir,
    read_metrics,
    read_weights,
    weights_metadata,
    write_header,
)
from steerable.subgoals.move_table import MoveTable, expected_shapes

if TYPE_CHECKING:
    from steerable.evaluation.controllers import Controller
    from steerable.methods.maps.train import TrainMapsResult
    from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet


STARTING_MAP = ("rooms", 16, 16, 1)
"""The map a ``train maps`` run is shown on first, (kind, width, height, seed): it steers on any other."""


@dataclass
class MapsRun:
    """A ``train maps`` run: it steers on any map up to 4096 x 4096 (the benchmark's 1491 x 656 measured); a
    `steerable.evaluation.steerable_run.ModelSteering`.

    It holds the sub-goal network's weights; steering with the A* planner reads only the move model's table
    made from them (`move_table`), and the network itself (torch) is built on first use (`net`)."""

    path: Path | None
    config: MapsConfig
    weights: dict[str, np.ndarray]
    """The sub-goal network's state dict, as numpy arrays."""
    summary: dict[str, Any]
    inverse: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """The inverse module's state dict (saved with the run; steering never reads it)."""
    metrics: list[dict[str, float]] = field(default_factory=list, repr=False)
    _net: MapsSubgoalNet | PatchNet | None = field(default=None, repr=False, compare=False)

    kind = MAPS_TASK
    where = "any map"
    layout = None
    """No map of its own: it steers on the scenarios' map, whichever it is."""
    steers_any_map = True

    @property
    def moves(self) -> int:
        """4 or 8, as its config chose."""
        return self.config.moves

    @classmethod
    def of_result(cls, result: TrainMapsResult) -> MapsRun:
        """The run ``result`` trained, in memory."""
        weights = _numpy_state(result.net)
        return cls(
            None, result.config, weights, dict(result.summary), _numpy_state(result.inverse), result.metrics, result.net
        )

    @property
    def net(self) -> MapsSubgoalNet | PatchNet:
        """The sub-goal network, built from `weights` on first use."""
        if self._net is None:
            from steerable.methods.paper.run import load_weights  # torch: only a caller of the network needs it

            net = build_net(self.config)
            load_weights(net, self.weights, (self.path or Path(".")) / "subgoal.safetensors")
            self._net = net
        return self._net

    @property
    def move_model(self) -> MapsSubgoalNet | None:
        """The planner network (its learned move model); None for the patch network, which has none."""
        return self.net if self.config.network == "planner" else None  # type: ignore[return-value]

    @cached_property
    def move_table(self) -> MoveTable | None:
        """The learned move model as a table (`MoveTable`); None for the patch network, which has none."""
        return MoveTable.of_weights(self.weights) if self.config.network == "planner" else None

    @property
    def seed(self) -> int:
        return self.config.seed

    def steering_map(self, map_file: str | Path | GridMap | None) -> GridMap | None:
        """The map to steer on: ``map_file``'s (a file, or a map already read), or None for the scenarios' own."""
        return GridMap.of(map_file) if map_file else None

    controllers = ("subgoal",)
    """It has no policy network: the sub-goal network is what steers."""

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        if which != "subgoal":
            raise InputError("a train-maps run steers its sub-goal network (controller subgoal)")
        from steerable.evaluation.controllers import MapController

        return MapController(self.move_table or self.net, grid_map)

    def default_budget(self, grid_map: GridMap) -> int:
        return map_budget(grid_map)

    def visit_counts(self, which: str) -> np.ndarray | None:
        return None  # it never walked the maps it steers on

    def describe(self) -> dict[str, Any]:
        """What a client is shown: what it was trained with, and, having no map of its own, a generated one to
        start from."""
        from steerable.maps.generate import generate_map

        grid_map = generate_map(*STARTING_MAP)
        return {
            "task": MAPS_TASK,
            "width": grid_map.width,
            "height": grid_map.height,
            "episodes": self.config.episodes,
            "seed": self.config.seed,
            "subgoal_objective": f"{self.config.network}, {self.config.loss}",
            "controllers": list(self.controllers),
            "map": grid_map.to_rows(),
            "start": None,
            "target": None,
        }

    def save(self, out: str | Path) -> Path:
        """Write the run to the new directory ``out``."""
        out = new_run_dir(out)
        _save_weights(out / "subgoal.safetensors", "subgoal", self.weights)
        _save_weights(out / "inverse.safetensors", "inverse", self.inverse)
        write_text_atomic(out / "metrics.jsonl", "".join(json.dumps(row) + "\n" for row in self.metrics))
        write_json_atomic(out / "summary.json", self.summary)
        write_header(out, {"task": MAPS_TASK, "config": self.config.to_dict()})
        self.path = self.path or out
        return out


def _numpy_state(module: Any) -> dict[str, np.ndarray]:
    return {key: value.detach().numpy().copy() for key, value in module.state_dict().items()}


def _save_weights(file: Path, name: str, weights: dict[str, np.ndarray]) -> None:
    """One network's weights (numpy arrays) as safetensors, tagged as `read_weights` reads them."""
    from safetensors.numpy import save_file

    arrays = {key: np.ascontiguousarray(value) for key, value in weights.items()}
    save_file(arrays, str(file), metadata=weights_metadata(name))


def build_net(config: MapsConfig) -> MapsSubgoalNet | PatchNet:
    from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet

    return MapsSubgoalNet(config.hidden, config.moves) if config.network == "planner" else PatchNet()


def read_maps_run(path: Path, header: dict[str, Any]) -> MapsRun:
    """Read the ``train maps`` run ``path`` whose header is ``header``; a missing or corrupt part is an
    `InputError` naming the file."""
    config_data = header.get("config")
    if not isinstance(config_data, dict):
        raise InputError(f"{path / CONFIG_FILE}: corrupt (no config)")
    config = maps_config_from_dict(config_data, source=str(path / CONFIG_FILE))
    planner = config.network == "planner"
    shapes = expected_shapes(config.hidden, config.moves) if planner else None
    weights = read_weights(path / "subgoal.safetensors", "subgoal", shapes)
    inverse = read_weights(path / "inverse.safetensors", "inverse")  # present and whole; steering never reads it
    try:
        summary = json.loads((path / "summary.json").read_text("utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        summary = {}
    run = MapsRun(path, config, weights, summary, inverse, read_metrics(path / "metrics.jsonl"))
    if not planner:
        _ = run.net  # the patch network steers with torch: its weights are checked against it now
    return run
