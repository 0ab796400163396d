"""The map-conditioned method as the registry sees it: `MAPS_METHOD` (`steerable train maps`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from steerable.methods.flags import MOVES_FLAG, SEED_FLAG, Flag, config_flag, given, whole_number
from steerable.methods.maps.config import MapsConfig, maps_config_from_dict

if TYPE_CHECKING:
    from steerable.methods.log import ProgressBar, ProgressFn
    from steerable.methods.maps.run import MapsRun


class MapsMethod:
    """A novelty walker on a stream of generated maps; its walks teach a move model the planner steers by."""

    name = "maps"
    help = "the map-conditioned method on a stream of generated maps (it steers on any map)"
    settings_type = MapsConfig
    flags = (
        config_flag("MapsConfig"),
        Flag(
            "--episodes",
            {"type": whole_number(1), "metavar": "N", "help": "training maps, one walk each (default 1,500)"},
        ),
        SEED_FLAG,
        MOVES_FLAG,
    )

    def settings(self, args: argparse.Namespace) -> MapsConfig:
        from steerable.config import read_settings_file

        data = read_settings_file(args.config) if args.config else {}
        return maps_config_from_dict(
            {**data, **given(args, "episodes", "seed", "moves")}, source=args.config or "train maps"
        )

    def task(self, args: argparse.Namespace, config: MapsConfig) -> None:
        """None: it trains on the generated maps its config describes."""
        return None

    def train(self, config: MapsConfig, task: None = None, progress: ProgressFn | None = None) -> MapsRun:
        from steerable.methods.maps.run import MapsRun
        from steerable.methods.maps.train import train_maps

        return MapsRun.of_result(train_maps(config, progress=progress))

    def progress(self, config: MapsConfig) -> ProgressBar:
        from steerable.methods.log import ProgressBar

        return ProgressBar(config.episodes, "train maps", shown="coverage", shown_as="coverage")

    def report(self, run: Any) -> str:
        s = run.summary
        return (
            f"trained on {s['episodes']} maps ({s['env_steps']} env steps, {s['updates']} updates) in "
            f"{s['train_seconds']:.1f} s; exploration covered {s['mean_coverage']:.0%} of each map; "
            f"inverse module accuracy {s['inverse_accuracy']:.3f}"
        )

    def load(self, path: Path, header: dict[str, Any]) -> MapsRun:
        from steerable.methods.maps.run import read_maps_run

        return read_maps_run(path, header)


MAPS_METHOD = MapsMethod()
