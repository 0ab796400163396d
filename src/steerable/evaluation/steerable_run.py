"""`SteerableRun`: what every kind of trained run offers the callers that steer it (steering, the CLI, the web
API). A run says what it can do through these members, so no caller asks which kind of run it holds: the
paper's method's runs (`steerable.training.runs.Run`) and the map-conditioned method's
(`steerable.training.maps_run.MapsRun`) and the terrain runs that learn costs
(`steerable.training.terrain.TerrainRun`) each answer them in their own way."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from steerable.maps.grid_map import GridMap
from steerable.maps.stages import Stage
from steerable.maps.terrain import TerrainMap

if TYPE_CHECKING:
    from steerable.evaluation.controllers import Controller, StageControllers
    from steerable.subgoals.maps_net import MapsSubgoalNet


class SteerableRun(Protocol):
    """A loaded run, of either method: what steering, the CLI and the web API ask of it."""

    path: Path

    @property
    def kind(self) -> str:
        """What it was trained for, in words a person reads (``grid``, ``keydoor``, ``maps``): shown, never
        compared; ask the members below what it can do."""
        ...

    @property
    def steers_any_map(self) -> bool:
        """Whether it steers on any map it is given (a map-conditioned run), rather than only its own."""
        ...

    @property
    def steers_stages(self) -> bool:
        """Whether it steers key-door stages (and only those), rather than grid maps."""
        ...

    @property
    def plans_costs(self) -> bool:
        """Whether it steers by costs it learned over a terrain map (`terrain_map` reads one)."""
        ...

    @property
    def moves(self) -> int:
        """Its move set, 4 or 8: what it steers with, and the oracle beside it moves the same way."""
        ...

    def terrain_map(self, map_file: str | Path | TerrainMap | None) -> TerrainMap:
        """The terrain map it steers on: its own (``map_file`` None) or ``map_file``'s (a file, or a map read),
        refused where it holds a kind it never learned; refused by a run that learned no costs."""
        ...

    @property
    def move_model(self) -> MapsSubgoalNet | None:
        """The network whose learned move model its planner runs over, or None for a run without one."""
        ...

    @property
    def seed(self) -> int:
        """The seed it was trained with."""
        ...

    @property
    def where(self) -> str:
        """Where it steers, in words: its map's size, or "any map"."""
        ...

    @property
    def layout(self) -> GridMap | tuple[Stage, ...] | None:
        """The map or the key-door stages it steers on, or None for any map (the scenarios' own)."""
        ...

    @property
    def controllers(self) -> tuple[str, ...]:
        """What it can steer with, the default first: ``subgoal``, ``policy`` where it has a policy network,
        ``belief`` where its walks explored with memory."""
        ...

    def steering_map(self, map_file: str | Path | GridMap | None) -> GridMap | None:
        """The map a scenario set is steered on: the run's own (``map_file`` refused unless it is the same), or
        ``map_file``'s (a file, or a map already read), or None for the scenarios' own."""
        ...

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        """Its ``which`` network (``subgoal`` or ``policy``) steering on ``grid_map``."""
        ...

    def stage_controllers(self, stages: tuple[Stage, ...]) -> StageControllers:
        """Its sub-goal network on each key-door stage (refused by a run that steers grid maps only)."""
        ...

    def default_budget(self, grid_map: GridMap) -> int:
        """The steps per sub-goal it steers with on ``grid_map`` when a scenario file gives none."""
        ...

    def visit_counts(self, which: str) -> np.ndarray | None:
        """How often its ``which`` network's training visited each cell, where it trained on the map."""
        ...

    def describe(self) -> dict[str, Any]:
        """What a client is shown of it: the map it opens on, visit counts, what it was trained with."""
        ...
