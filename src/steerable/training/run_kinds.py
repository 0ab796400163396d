"""Which kind of run a directory holds, and `open_run`, which reads either: the paper's method's (`Run`) or the
map-conditioned method's (`MapsRun`), both a `SteerableRun`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from steerable.training.maps_run import load_maps_run
from steerable.training.run_files import MAPS_TASK, read_header

if TYPE_CHECKING:
    from steerable.evaluation.steerable_run import SteerableRun


def open_run(path: str | Path) -> SteerableRun:
    """Read any run directory: the paper's method's (`load_run`) or the map-conditioned method's
    (`steerable.training.maps_run.load_maps_run`)."""
    path = Path(path)
    task = read_header(path).get("task")
    if task == MAPS_TASK:
        return load_maps_run(path)
    if task == "terrain":
        from steerable.training.terrain import load_terrain_run

        return load_terrain_run(path)
    from steerable.training.runs import load_run  # the paper's networks: torch, imported only for such a run

    return load_run(path)
