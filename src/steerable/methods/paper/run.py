"""Runs of the paper's method: `GridRun` (`steerable train grid`) steers on the map it was trained on,
`KeyDoorRun` (`steerable train keydoor`) the stages; `write_run` and `read_paper_run` are their run directory
(`steerable.methods.registry.load_run` reads a run of any method).

A run directory holds::

    config.json            format, version, the resolved TrainConfig, the map rows
    policy.safetensors     every network, safetensors (never pickle), each tagged with format and version
    subgoal.safetensors
    inverse.safetensors
    rnd.safetensors
    int_return_rms.safetensors
    metrics.jsonl          one row of slash-grouped metrics every few updates
    tb/                    the same metrics as TensorBoard events
    visits.json            visit counts per cell: every training episode, and the trajectories behind D_s
    summary.json           wall times, throughput, inverse-module accuracy, reverse-action errors, greedy check
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from safetensors.torch import save_file

from steerable.agent.belief import Belief
from steerable.agent.networks import Networks, build_networks
from steerable.config import TrainConfig, config_from_dict
from steerable.envs.vector import Task, as_task, keydoor_task
from steerable.errors import InputError
from steerable.files import read_arrays, write_arrays, write_json_atomic, write_text_atomic
from steerable.maps.grid_map import GridMap
from steerable.maps.stages import Stage, parse_stages, stage_rows
from steerable.methods.paper.train import TrainResult
from steerable.methods.run_files import (
    CONFIG_FILE,
    new_run_dir,
    read_metrics,
    read_weights,
    weights_metadata,
    write_header,
)

if TYPE_CHECKING:
    from steerable.evaluation.controllers import Controller, StageControllers

PAIRS_FILE = "subgoal_pairs.safetensors"
PAIRS_FORMAT = "steerable-subgoal-pairs"
BELIEF_FILE = "belief.safetensors"
BELIEF_FORMAT = "steerable-belief"
"""A run that explored with memory (`TrainConfig.explore_memory`) keeps what its walks sensed here."""


@dataclass
class PaperRun:
    """A run of the paper's method, trained or read from its run directory: its networks, its visit counts
    and what its walks left (D_s's pairs, a belief). `GridRun` and `KeyDoorRun` steer it."""

    path: Path | None
    config: TrainConfig
    task: Task
    nets: Networks
    visits_all: np.ndarray
    visits_subgoal: np.ndarray
    summary: dict[str, Any]
    subgoal_pairs: np.ndarray | None = None
    """The (cell, goal) pairs D_s held (`SubgoalLearner.pair_coverage`); None for a run without D_s."""
    belief: Belief | None = None
    """What its walks sensed, for a run that explored with memory (`TrainConfig.explore_memory`): it steers
    on that (the ``belief`` controller)."""
    metrics: list[dict[str, float]] = field(default_factory=list, repr=False)
    """The metrics rows training logged (metrics.jsonl)."""

    @property
    def grid_map(self) -> GridMap:
        return self.task.grid_map

    @property
    def subgoal_network(self) -> torch.nn.Module:
        """The sub-goal network, what a user steers."""
        return self.nets.subgoal

    @property
    def trained_maps(self) -> list[GridMap]:
        """The grid's map, or each key-door stage's."""
        return list(self.task.maps)

    @property
    def kind(self) -> str:
        return self.config.task

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def where(self) -> str:
        return self.grid_map.describe()

    def visit_counts(self, which: str) -> np.ndarray | None:
        """How often the walks behind its sub-goal network visited each cell (each stage's, on key-door)."""
        return self.visits_subgoal if which == "subgoal" else None

    def save(self, out: str | Path) -> Path:
        """Write the run to the new directory ``out`` (refused where ``out`` already holds a run)."""
        out = write_run(self, out)
        self.path = self.path or out
        return out

    def _describe(self) -> dict[str, Any]:
        return {
            "task": self.config.task,
            "width": self.grid_map.width,
            "height": self.grid_map.height,
            "episodes": self.config.episodes,
            "seed": self.config.seed,
            "subgoal_objective": self.config.subgoal_objective,
            "visits": self.visits_all.tolist(),
            "visits_subgoal": self.visits_subgoal.tolist(),
            "reaches_target": bool(self.summary.get("policy_reaches_target", False)),
            "controllers": list(self.controllers),  # type: ignore[attr-defined]
        }


@dataclass
class GridRun(PaperRun):
    """A grid run of the paper's method (`steerable train grid`): it steers on the map it was trained on; a
    `steerable.evaluation.steerable_run.MapSteering`."""

    steers_any_map = False
    """It steers on the map it was trained on."""
    moves = 4
    """The paper's agents move four ways."""

    @property
    def layout(self) -> GridMap:
        return self.grid_map

    @property
    def controllers(self) -> tuple[str, ...]:
        """Its controllers, the one it steers with by default first: a run that explored with memory steers
        on its belief (its sub-goal network, where it trained one, stays the paper's to compare)."""
        return ("belief", "subgoal", "policy") if self.belief is not None else ("subgoal", "policy")

    def steering_map(self, map_file: str | Path | GridMap | None) -> GridMap:
        if map_file and not GridMap.of(map_file).same_layout(self.grid_map):
            named = map_file.describe() if isinstance(map_file, GridMap) else map_file
            raise InputError(f"{named}: not the map the run was trained on ({self.where})")
        return self.grid_map

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        """Its sub-goal network (steerable), policy network (goal-blind) or belief (A* over what its walks
        sensed), on the map it was trained on."""
        from steerable.methods.paper.controllers import PolicyController, SubgoalController

        if which == "policy":
            return PolicyController(self.nets.policy, self.grid_map)
        if which == "belief":
            from steerable.evaluation.controllers import MapController
            from steerable.subgoals.move_table import MoveTable

            if self.belief is None:
                raise InputError(f"{self.path}: no belief (the run did not explore with memory)")
            # A* over what the walks sensed, unknown cells taken for free, each bump believed from then on
            return MapController(MoveTable.rule(4), self.belief.grid_map())
        return SubgoalController(self.nets.subgoal, self.grid_map)

    def default_budget(self, grid_map: GridMap) -> int:
        from steerable.evaluation.scenarios import DEFAULT_BUDGET, map_budget

        # on a belief a leg may cross a real map: as many steps as the map has free cells
        return map_budget(grid_map) if self.belief is not None else DEFAULT_BUDGET

    def describe(self) -> dict[str, Any]:
        """Its map, visit counts, and what it was trained with."""
        grid_map = self.grid_map
        return {
            **self._describe(),
            "map": list(grid_map.to_rows()),
            "start": list(grid_map.start) if grid_map.start else None,
            "target": list(grid_map.target) if grid_map.target else None,
        }


@dataclass
class KeyDoorRun(PaperRun):
    """A key-door run of the paper's method (`steerable train keydoor`): it steers the stages it was trained
    on, stage by stage; a `steerable.evaluation.steerable_run.StageSteering`."""

    keydoor_stages: tuple[Stage, ...] = ()

    controllers = ("subgoal",)
    """Its sub-goal network steers each stage."""
    moves = 4
    """The paper's agents move four ways."""

    @property
    def stages(self) -> tuple[Stage, ...]:
        """The key-door stages the run was trained on."""
        return self.keydoor_stages

    def stage_controllers(self, stages: tuple[Stage, ...]) -> StageControllers:
        from steerable.methods.paper.controllers import subgoal_stages

        return subgoal_stages(self.nets.subgoal, stages)

    def describe(self) -> dict[str, Any]:
        """Its stages, visit counts per stage, and what it was trained with."""
        stages = [
            {
                "rows": stage_rows(stage),
                "start": list(stage.start),
                "key": list(stage.key),
                "penalty": list(stage.penalty),
                "door": list(stage.door),
            }
            for stage in self.stages
        ]
        return {**self._describe(), "stages": stages}


def paper_run(result: TrainResult, stages: Sequence[Stage] | None = None) -> GridRun | KeyDoorRun:
    """The run ``result`` trained, in memory; a key-door run needs the ``stages`` it was trained on."""
    grid_map = result.grid_map
    belief = None
    if result.transitions is not None and result.task.num_stages == 1 and grid_map.start is not None:
        belief = Belief.of_transitions(grid_map.width, grid_map.height, result.transitions, grid_map.start)
    common = (None, result.config, result.task, result.nets, result.visits_all, result.visits_subgoal)
    if stages is not None:
        return KeyDoorRun(*common, dict(result.summary), result.subgoal_pairs, None, result.metrics, tuple(stages))
    return GridRun(*common, dict(result.summary), result.subgoal_pairs, belief, result.metrics)


def task_layout(task: Task, stages: Sequence[Stage] | None) -> dict[str, Any]:
    """The ``map`` (grid) or ``stages`` (key-door, ASCII rows per stage) entry of config.json."""
    if stages is None:
        return {"map": task.grid_map.to_rows()}
    return {"stages": [stage_rows(stage) for stage in stages]}


def save_module(file: Path, name: str, module: torch.nn.Module) -> None:
    """One network's weights as safetensors, tagged with the run format and the network's name."""
    tensors = {k: v.detach().clone().contiguous() for k, v in module.state_dict().items()}
    save_file(tensors, str(file), metadata=weights_metadata(name))


def write_run(run: PaperRun, out: str | Path) -> Path:
    """Write ``run`` to a new run directory ``out`` (refused if ``out`` already holds a run)."""
    out = new_run_dir(out)
    for name, module in run.nets.modules().items():
        save_module(out / f"{name}.safetensors", name, module)
    write_text_atomic(out / "metrics.jsonl", "".join(json.dumps(row) + "\n" for row in run.metrics))
    _write_tensorboard(out / "tb", run.metrics)
    write_json_atomic(out / "visits.json", {"all": run.visits_all.tolist(), "subgoal": run.visits_subgoal.tolist()})
    if run.subgoal_pairs is not None:
        write_arrays(out / PAIRS_FILE, {"pairs": run.subgoal_pairs}, {}, kind=PAIRS_FORMAT)
    if run.belief is not None:
        belief = run.belief
        arrays = {"visited": belief.visited.astype(np.uint8), "sensed_walls": belief.sensed_walls.astype(np.uint8)}
        write_arrays(out / BELIEF_FILE, arrays, {}, kind=BELIEF_FORMAT)
    write_json_atomic(out / "summary.json", run.summary)
    stages = run.stages if isinstance(run, KeyDoorRun) else None
    write_header(out, {"config": run.config.to_dict(), **task_layout(run.task, stages)})
    return out


def _write_tensorboard(folder: Path, rows: list[dict[str, float]]) -> None:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # tensorboard is a dependency; without it the JSONL metrics still stand
        return
    writer = SummaryWriter(log_dir=str(folder))
    for row in rows:
        step = int(row.get("global_step", 0))
        for key, value in row.items():
            if key != "global_step" and np.isfinite(value):
                writer.add_scalar(key, value, step)
    writer.close()


def read_paper_run(path: Path, header: dict[str, Any]) -> GridRun | KeyDoorRun:
    """Read a run directory of the paper's method whose header is ``header``; any missing, foreign or corrupt
    part is an `InputError` naming the file."""
    config_path = path / CONFIG_FILE
    try:
        config = config_from_dict(header["config"], source=str(config_path))
        stages = None
        if config.task == "keydoor":
            stages = parse_stages("\n\n".join("\n".join(rows) for rows in header["stages"]))
            task = keydoor_task(stages)
        else:
            task = as_task(GridMap.from_rows(header["map"]))
    except (KeyError, TypeError):
        raise InputError(f"{config_path}: corrupt (missing config or map)") from None
    except InputError as err:
        raise InputError(f"{config_path}: {err}") from None
    grid_map = task.grid_map
    nets = build_networks(config, task)
    for name, module in nets.modules().items():
        load_module(path / f"{name}.safetensors", name, module)
    try:
        visits = json.loads((path / "visits.json").read_text("utf-8"))
        visits_all = np.asarray(visits["all"], dtype=np.int64)
        visits_subgoal = np.asarray(visits["subgoal"], dtype=np.int64)
    except (FileNotFoundError, json.JSONDecodeError, KeyError, TypeError, ValueError):
        raise InputError(f"{path / 'visits.json'}: missing or corrupt") from None
    shape = (
        (grid_map.height, grid_map.width)
        if task.num_stages == 1
        else (task.num_stages, grid_map.height, grid_map.width)
    )
    if visits_all.shape != shape or visits_subgoal.shape != visits_all.shape:
        raise InputError(f"{path / 'visits.json'}: visit counts do not fit the {grid_map.describe()}")
    try:
        summary = json.loads((path / "summary.json").read_text("utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        summary = {}
    pairs = None
    if (path / PAIRS_FILE).exists():
        arrays, _ = read_arrays(path / PAIRS_FILE, kind=PAIRS_FORMAT)
        pairs = arrays.get("pairs")
        num_cells = grid_map.width * grid_map.height
        if pairs is None or pairs.shape != (task.num_stages, num_cells, num_cells):
            raise InputError(f"{path / PAIRS_FILE}: does not fit the {grid_map.describe()}")
    belief = None
    if (path / BELIEF_FILE).exists():
        arrays, _ = read_arrays(path / BELIEF_FILE, kind=BELIEF_FORMAT)
        visited, sensed = arrays.get("visited"), arrays.get("sensed_walls")
        shape = (grid_map.height, grid_map.width)
        if visited is None or sensed is None or visited.shape != shape or sensed.shape != shape:
            raise InputError(f"{path / BELIEF_FILE}: does not fit the {grid_map.describe()}")
        belief = Belief(visited.astype(bool), sensed.astype(bool))
    metrics = read_metrics(path / "metrics.jsonl")
    common = (path, config, task, nets, visits_all, visits_subgoal, summary, pairs)
    if stages is not None:
        return KeyDoorRun(*common, None, metrics, stages)
    return GridRun(*common, belief, metrics)


def load_module(file: Path, name: str, module: torch.nn.Module) -> None:
    """Load ``module``'s weights from ``file`` (`steerable.methods.run_files.read_weights`)."""
    load_weights(module, read_weights(file, name), file)


def load_weights(module: torch.nn.Module, weights: dict[str, np.ndarray], file: Path) -> None:
    """Put ``weights`` (numpy arrays, as `read_weights` reads them from ``file``) into ``module``; weights that
    do not fit it are an `InputError` naming the file."""
    try:
        module.load_state_dict({key: torch.from_numpy(value) for key, value in weights.items()})
    except RuntimeError:
        raise InputError(f"{file}: does not fit the network its run's config describes") from None
