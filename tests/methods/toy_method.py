"""A toy method, defined outside the package: it walks the paper's grid at random, believes free every cell it
stood on, and steers by BFS over that belief. The registry test registers it with one line and drives it
through ``train``, ``evaluate`` and the page's API, none of which knows it."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from steerable.envs.registry import default_map
from steerable.errors import InputError
from steerable.evaluation.controllers import Controller, OracleController
from steerable.maps.grid_map import GridMap
from steerable.methods.flags import SEED_FLAG, Flag, whole_number
from steerable.methods.run_files import CONFIG_FILE, new_run_dir, write_header


@dataclass
class ToyRun:
    path: Path | None
    seed: int
    walked: GridMap
    """The map as the walk believes it: every cell it never stood on a wall."""

    kind = "toy"
    controllers = ("walked",)
    steers_any_map = False
    moves = 4

    @property
    def where(self) -> str:
        return self.walked.describe()

    @property
    def layout(self) -> GridMap:
        return self.walked

    def steering_map(self, map_file: str | Path | GridMap | None) -> GridMap:
        return self.walked

    def controller(self, which: str, grid_map: GridMap) -> Controller:
        return OracleController(self.walked)

    def default_budget(self, grid_map: GridMap) -> int:
        return 100

    def visit_counts(self, which: str) -> np.ndarray | None:
        return None

    def describe(self) -> dict[str, Any]:
        return {
            "task": "toy",
            "width": self.walked.width,
            "height": self.walked.height,
            "seed": self.seed,
            "controllers": list(self.controllers),
            "map": self.walked.to_rows(),
            "start": None,
            "target": None,
        }

    def save(self, out: str | Path) -> Path:
        out = new_run_dir(out)
        write_header(out, {"task": "toy", "seed": self.seed, "walked": self.walked.to_rows(marks=False)})
        self.path = self.path or out
        return out


class ToyMethod:
    name = "toy"
    help = "a toy: walk at random, steer by BFS over the cells stood on"
    settings_type = None
    flags = (
        Flag("--steps", {"type": whole_number(1), "metavar": "N", "help": "steps to walk (default 20,000)"}),
        SEED_FLAG,
    )

    def settings(self, args: argparse.Namespace) -> dict[str, int]:
        return {"steps": args.steps or 20000, "seed": args.seed or 0}

    def task(self, args: argparse.Namespace, config: dict[str, int]) -> GridMap:
        return default_map()

    def train(self, config: dict[str, int], task: GridMap, progress: Any = None) -> ToyRun:
        rng = np.random.default_rng(config["seed"])
        here, stood = (0, 0), {(0, 0)}
        for step in range(config["steps"]):
            here = task.step(here, int(rng.integers(4)))[0]
            stood.add(here)
            if progress is not None:
                progress({"episodes": step + 1})
        walls = {cell for cell in np.ndindex(task.width, task.height)} - stood
        return ToyRun(None, config["seed"], GridMap(task.width, task.height, walls))

    @contextlib.contextmanager
    def progress(self, config: dict[str, int]) -> Iterator[Any]:
        yield lambda info: None

    def report(self, run: ToyRun) -> str:
        return f"stood on {len(run.walked.free_cells)} cells"

    def load(self, path: Path, header: dict[str, Any]) -> ToyRun:
        rows = header.get("walked")
        if not isinstance(rows, list):
            raise InputError(f"{path / CONFIG_FILE}: corrupt (no walked map)")
        return ToyRun(path, int(header.get("seed", 0)), GridMap.from_rows(rows))


TOY = ToyMethod()
