"""The paper's method as the registry sees it: `GRID_METHOD` (`steerable train grid`) and `KEYDOOR_METHOD`
(`steerable train keydoor`), one `PaperMethod` each."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from steerable.config import TrainConfig, default_config, load_config
from steerable.errors import InputError
from steerable.methods.flags import SEED_FLAG, Flag, given, position, whole_number

if TYPE_CHECKING:
    from steerable.envs.vector import Task
    from steerable.maps.grid_map import GridMap
    from steerable.maps.stages import Stage
    from steerable.methods.log import ProgressBar, ProgressFn
    from steerable.methods.paper.run import GridRun, KeyDoorRun, PaperRun

PAPER_CELLS = 20 * 20
"""The paper's grid: a map with more cells than this is one its defaults were not made for."""

CONFIG = Flag(
    "--config",
    {
        "metavar": "FILE|PRESET",
        "help": "JSON or TOML file with any of TrainConfig's settings (listed below), or a preset that ships with "
        "steerable: places (explore a map with memory, then steer on what the walks sensed: for real maps), "
        "keydoor-paper (key-door as the paper's agent: ASIL + RND with the count bonus, no memory), "
        "keydoor-rnd-only (the same with the paper's RND alone)",
    },
)


def _episodes(default: str) -> Flag:
    return Flag(
        "--episodes", {"type": whole_number(1), "metavar": "N", "help": f"training episodes (default {default})"}
    )


@dataclass(frozen=True)
class PaperMethod:
    """A2C with SIL and RND, memory editing, the sub-goal network (docs/method.md), on the grid or key-door."""

    name: str
    help: str
    flags: tuple[Flag, ...]
    settings_type = TrainConfig

    def settings(self, args: argparse.Namespace) -> TrainConfig:
        config = load_config(args.config, task=self.name) if args.config else default_config(self.name)
        overrides = given(args, "episodes", "seed")
        return config.replace(**overrides) if overrides else config

    def task(self, args: argparse.Namespace, config: TrainConfig) -> Task | tuple[Stage, ...]:
        """The grid's task (its map with a start), or key-door's stages."""
        from steerable.envs.registry import GRID, default_map
        from steerable.envs.vector import grid_task
        from steerable.maps.grid_map import GridMap
        from steerable.maps.stages import stages_or_default

        if self.name == "keydoor":
            return tuple(stages_or_default(args.map))
        grid_map = GridMap.from_file(args.map) if args.map else default_map()
        if args.start is not None or args.target is not None:
            grid_map = _marked(grid_map, args.start, args.target, args.map)
        if grid_map.start is None:
            raise InputError(f"{args.map}: the training map needs a start: an S in it, or --start X,Y")
        task = grid_task(grid_map, GRID.goal_reward)
        if args.config is None and grid_map.width * grid_map.height > PAPER_CELLS:
            from steerable.methods.paper.train import refuse_paths_on_large_maps

            refuse_paths_on_large_maps(config, task)  # a run that cannot start says that alone
            print(_large_map_notice(grid_map, config), file=sys.stderr)
        return task

    def train(
        self, config: TrainConfig, task: Task | tuple[Stage, ...], progress: ProgressFn | None = None
    ) -> PaperRun:
        """Train on the grid's ``task``, or on key-door's stages."""
        from steerable.envs.vector import keydoor_task
        from steerable.methods.paper.run import paper_run
        from steerable.methods.paper.train import train

        if isinstance(task, tuple):
            return paper_run(train(config, keydoor_task(task), progress=progress), task)
        return paper_run(train(config, task, progress=progress))

    def progress(self, config: TrainConfig) -> ProgressBar:
        from steerable.methods.log import ProgressBar

        return ProgressBar(config.episodes, "train")

    def report(self, run: Any) -> str:
        from steerable.methods.log import summary_line

        return summary_line(run.summary, num_stages=run.task.num_stages)

    def load(self, path: Path, header: dict[str, Any]) -> GridRun | KeyDoorRun:
        from steerable.methods.paper.run import read_paper_run  # the paper's networks: torch, only for such a run

        return read_paper_run(path, header)


def _marked(grid_map: GridMap, start: tuple[int, int] | None, target: tuple[int, int] | None, where: object) -> GridMap:
    """``grid_map`` with ``--start`` and ``--target``, where given, as its start and target."""
    from steerable.maps.grid_map import GridMap

    try:
        start = start if start is not None else grid_map.start
        target = target if target is not None else grid_map.target
        return GridMap(grid_map.width, grid_map.height, grid_map.walls, start, target)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None


def _large_map_notice(grid_map: GridMap, config: TrainConfig) -> str:
    """What ``train grid`` with the paper's defaults will do on a map larger than the paper's, and the preset
    that explores it."""
    return (
        f"train grid: {grid_map.describe()}, larger than the paper's 20 x 20, with the paper's defaults: "
        f"{config.episodes:,} episodes of A2C with SIL and RND, {config.max_steps} steps each, which explore "
        "little of a map this size and take long; `--config places` explores it with memory and "
        "steers on what the walks sensed"
    )


GRID_METHOD = PaperMethod(
    "grid",
    "the paper's method on its 2D grid (or any map with a start)",
    (
        CONFIG,
        Flag(
            "--map",
            {
                "metavar": "FILE",
                "help": "ASCII rows (S start, G target) or a Moving AI .map (default: the 20 x 20 grid)",
            },
        ),
        Flag(
            "--start",
            {
                "type": position,
                "metavar": "X,Y",
                "help": "the start, where the map has no S (or another); the agent is put there at every episode",
            },
        ),
        Flag(
            "--target",
            {
                "type": position,
                "metavar": "X,Y",
                "help": "the training target, where the map has no G; with none, the map is a place to explore (no "
                "goal reward: the agent learns from its intrinsic reward and its walks)",
            },
        ),
        _episodes("10,000"),
        SEED_FLAG,
    ),
)

KEYDOOR_METHOD = PaperMethod(
    "keydoor",
    "the paper's method on its four-stage key-door domain",
    (
        CONFIG,
        Flag(
            "--map",
            {"metavar": "FILE", "help": "stages with S K P D, separated by blank lines (default: the shipped four)"},
        ),
        _episodes("50,000"),
        SEED_FLAG,
    ),
)
