"""A run of the point-maze method: its learned model (model.npz), the paper's networks where it trained them
(subgoal.npz), and its header; `PointRun.agent` steers in OGBench's agent interface."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from steerable.errors import InputError, require_extra
from steerable.methods.ogbench.config import PointConfig, point_config_from_dict
from steerable.methods.ogbench.model import PointModel
from steerable.methods.run_files import CONFIG_FILE, new_run_dir, write_header

OGBENCH_TASK = "ogbench"
MODEL_FILE = "model.npz"
SUBGOAL_FILE = "subgoal.npz"
GRAPH, SUBGOAL = "graph", "subgoal"
"""Its controllers: the plan over the learned graph, and the paper's sub-goal network with its inverse module."""


@dataclass
class PointRun:
    """What `steerable train ogbench` learned from one dataset."""

    config: PointConfig
    env_name: str
    """The OGBench env its dataset came from: where it steers (read by evaluation, never by the agent)."""
    model: PointModel
    summary: dict[str, Any]
    """What it learned from (``steps``, ``episodes``) and how long it took (``train_seconds``)."""
    subgoal: Any = None
    """The paper's networks (`steerable.methods.ogbench.subgoal.SubgoalNets`), or None."""
    path: Path | None = None
    _agents: dict[str, Any] = field(default_factory=dict, repr=False)

    kind = OGBENCH_TASK

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def where(self) -> str:
        return f"points in the plane of {self.env_name}"

    @property
    def controllers(self) -> tuple[str, ...]:
        return (GRAPH, SUBGOAL) if self.subgoal is not None else (GRAPH,)

    def agent(self, which: str | None = None) -> Any:
        """Its controller ``which`` (the first by default), with OGBench's ``sample_actions``."""
        which = which or self.controllers[0]
        if which not in self.controllers:
            raise InputError(f"this run steers with {', '.join(self.controllers)}, not {which!r}")
        if which not in self._agents:
            require_extra("scipy", "ogbench", "a point-maze run's agent")
            if which == GRAPH:
                from steerable.methods.ogbench.agent import GraphAgent

                self._agents[which] = GraphAgent(self.model, self.config.lookahead)
            else:
                from steerable.methods.ogbench.subgoal import SubgoalAgent

                self._agents[which] = SubgoalAgent(self.subgoal, self.model.step)
        return self._agents[which]

    def coverage(self) -> tuple[np.ndarray, np.ndarray]:
        """The centres of the bins the data stood in, and how many of its points stood in each."""
        stood = self.model.visits > 0
        return self.model.centres[stood], self.model.visits[stood]

    def describe(self) -> dict[str, Any]:
        return {
            "task": OGBENCH_TASK,
            "env": self.env_name,
            "seed": self.seed,
            "controllers": list(self.controllers),
            "config": self.config.to_dict(),
            "summary": self.summary,
        }

    def save(self, out: str | Path) -> Path:
        out = new_run_dir(out)
        np.savez_compressed(out / MODEL_FILE, **self.model.arrays())  # type: ignore[arg-type]
        if self.subgoal is not None:
            np.savez_compressed(out / SUBGOAL_FILE, **self.subgoal.arrays())
        write_header(out, self.describe())
        self.path = self.path or out
        return out


def read_point_run(path: Path, header: dict[str, Any]) -> PointRun:
    """The run in ``path`` (whose header is ``header``); a missing or corrupt part an `InputError` naming it."""
    config = point_config_from_dict(dict(header.get("config") or {}), source=str(path / CONFIG_FILE))
    env_name = header.get("env")
    if not isinstance(env_name, str):
        raise InputError(f"{path / CONFIG_FILE}: corrupt (no env)")
    try:
        model = PointModel.from_arrays(_read_arrays(path / MODEL_FILE))
    except KeyError as err:
        raise InputError(f"{path / MODEL_FILE}: corrupt (no {err.args[0]})") from None
    subgoal = None
    if (path / SUBGOAL_FILE).exists() or SUBGOAL in header.get("controllers", []):
        from steerable.methods.ogbench.subgoal import SubgoalNets

        try:
            subgoal = SubgoalNets.from_arrays(_read_arrays(path / SUBGOAL_FILE))
        except KeyError as err:
            raise InputError(f"{path / SUBGOAL_FILE}: corrupt (no {err.args[0]})") from None
    return PointRun(config, env_name, model, dict(header.get("summary") or {}), subgoal, path)


def _read_arrays(file: Path) -> dict[str, np.ndarray]:
    if not file.exists():
        raise InputError(f"{file}: missing")
    try:
        with np.load(file) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError) as err:
        raise InputError(f"{file}: corrupt ({type(err).__name__})") from None
