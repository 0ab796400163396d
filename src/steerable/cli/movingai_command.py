"""`steerable reproduce movingai`: the command over `steerable.experiments.movingai`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from steerable.errors import InputError

DEFAULT_MAPS = Path("..") / "shared" / "maps" / "movingai"
"""Where a checkout of this project finds the benchmark's maps (beside the repository)."""


def reproduce_movingai_command(args: argparse.Namespace) -> int:
    from steerable.experiments.movingai import MovingAIBudget, reproduce_movingai
    from steerable.experiments.movingai_report import movingai_markdown, write_movingai_report

    if args.trials or args.resume or args.seeds or args.config:
        raise InputError("reproduce movingai: --trials, --resume, --seeds and --config are for the other ones")
    maps_dir = Path(args.maps) if args.maps else DEFAULT_MAPS
    if not maps_dir.is_dir():
        raise InputError(f"{maps_dir}: no such folder of Moving AI maps (give --maps DIR)")
    if not any(maps_dir.glob("*.scen")):
        raise InputError(f"{maps_dir}: no .scen files (the Moving AI maps and their scenario files)")
    if (args.out / "results.json").exists() and not args.force:
        raise InputError(f"{args.out}: already holds a reproduction; choose another --out, or --force to replace it")
    budget = MovingAIBudget.of(quick=args.quick)
    print(
        f"reproducing the Moving AI benchmark: {budget.queries} queries a file, 4 and 8 moves, from {maps_dir}",
        file=sys.stderr,
    )
    results = reproduce_movingai(maps_dir, budget=budget, log=lambda line: print(line, file=sys.stderr, flush=True))
    command = f"steerable reproduce movingai --out {args.out}" + (" --quick" if args.quick else "")
    report = write_movingai_report(results, args.out, command=command, maps_dir=maps_dir)
    print(movingai_markdown(results))
    print(f"wrote {report} and {args.out / 'results.json'} in {results['wall_seconds']:.0f} s")
    return 0
