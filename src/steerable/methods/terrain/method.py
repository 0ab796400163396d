"""The terrain method as the registry sees it: `TERRAIN_METHOD` (`steerable train terrain`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from steerable.errors import InputError
from steerable.methods.flags import MOVES_FLAG, SEED_FLAG, Flag, config_flag, given, position, whole_number
from steerable.methods.terrain.config import TerrainConfig, terrain_config_from_dict

if TYPE_CHECKING:
    from steerable.maps.grid_map import Pos
    from steerable.methods.log import ProgressBar, ProgressFn
    from steerable.methods.terrain.run import TerrainRun


class TerrainMethod:
    """What each kind of ground costs and does, learned from the agent's own steps in a world only the env
    reads."""

    name = "terrain"
    help = "what each kind of ground of --map costs and does, learned from the agent's own steps in --world"
    settings_type = TerrainConfig
    flags = (
        config_flag("TerrainConfig"),
        Flag("--map", {"metavar": "FILE", "help": "a map with kinds of ground (Moving AI .map, ASCII rows or PNG)"}),
        Flag(
            "--world",
            {"metavar": "WORLD", "help": "the world file (JSON): what each kind costs; only the env reads it"},
        ),
        Flag("--start", {"type": position, "metavar": "X,Y", "help": "where the walk starts"}),
        Flag(
            "--steps",
            {
                "type": whole_number(1),
                "metavar": "N",
                "help": "the step budget (default: one step per free cell of the start's region)",
            },
        ),
        SEED_FLAG,
        MOVES_FLAG,
    )

    def settings(self, args: argparse.Namespace) -> TerrainConfig:
        from steerable.config import read_settings_file

        data = read_settings_file(args.config) if args.config else {}
        overrides = given(args, "seed", "moves", "steps")
        return terrain_config_from_dict({**data, **overrides}, source=args.config or "train terrain")

    def task(self, args: argparse.Namespace, config: TerrainConfig) -> tuple[str, str, Pos | None]:
        """The map, the world and the start."""
        if not args.map or not args.world:
            raise InputError("train terrain: give --map FILE (the map, with kinds of ground) and --world WORLD")
        return args.map, args.world, args.start

    def train(
        self, config: TerrainConfig, task: tuple[str, str, Pos | None], progress: ProgressFn | None = None
    ) -> TerrainRun:
        from steerable.methods.terrain.run import terrain_run
        from steerable.methods.terrain.train import train_terrain

        terrain, world, start = task
        return terrain_run(train_terrain(terrain, world, config, start=start, progress=progress))

    def progress(self, config: TerrainConfig) -> ProgressBar:
        from steerable.methods.log import ProgressBar

        return ProgressBar(config.steps or 1, "train terrain", shown="coverage", shown_as="budget")

    def report(self, run: Any) -> str:
        s = run.summary
        return (
            f"walked {s['env_steps']} steps ({s['steps_per_free_cell']:.3f} per free cell of the start's region of "
            f"{s['region_cells']}) in {s['train_seconds']:.1f} s; stepped on {s['kinds_stepped_on']} of "
            f"{s['kinds']} kinds; stopped: {s['stopped']}"
        )

    def load(self, path: Path, header: dict[str, Any]) -> TerrainRun:
        from steerable.methods.terrain.run import read_terrain_run

        return read_terrain_run(path, header)


TERRAIN_METHOD = TerrainMethod()
