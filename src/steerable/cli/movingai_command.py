"""`steerable reproduce movingai` and `steerable reproduce places`: the commands over
`steerable.experiments.movingai` and `steerable.experiments.places`, the two on the Moving AI maps."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from steerable.errors import InputError

DEFAULT_MAPS = Path("..") / "shared" / "maps" / "movingai"
"""Where a checkout of this project finds the benchmark's maps (beside the repository)."""


def _maps_dir(args: argparse.Namespace, *, needs_scen: bool) -> Path:
    """The folder of maps the reproduction reads (``--maps``, or `DEFAULT_MAPS`), checked; and ``--out`` free."""
    maps_dir = Path(args.maps) if args.maps else DEFAULT_MAPS
    if not maps_dir.is_dir():
        raise InputError(f"{maps_dir}: no such folder of Moving AI maps (give --maps DIR)")
    if needs_scen and not any(maps_dir.glob("*.scen")):
        raise InputError(f"{maps_dir}: no .scen files (the Moving AI maps and their scenario files)")
    if (args.out / "results.json").exists() and not args.force:
        raise InputError(f"{args.out}: already holds a reproduction; choose another --out, or --force to replace it")
    return maps_dir


def reproduce_movingai_command(args: argparse.Namespace) -> int:
    from steerable.experiments.movingai import MovingAIBudget, reproduce_movingai
    from steerable.experiments.movingai_report import movingai_markdown, write_movingai_report

    if args.trials or args.resume or args.seeds or args.config:
        raise InputError("reproduce movingai: --trials, --resume, --seeds and --config are for the other ones")
    maps_dir = _maps_dir(args, needs_scen=True)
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


def reproduce_places_command(args: argparse.Namespace) -> int:
    from steerable.experiments.places import PlacesBudget, check_maps, reproduce_places
    from steerable.experiments.places_report import places_markdown, write_places_report

    if args.trials or args.resume or args.config:
        raise InputError("reproduce places: --trials, --resume and --config are for the other ones")
    maps_dir = _maps_dir(args, needs_scen=False)
    budget = PlacesBudget.of(quick=args.quick, seeds=args.seeds)
    check_maps(maps_dir, budget)
    print(
        f"reproducing the paper's setting on real maps: {len(budget.maps)} maps x {budget.seeds} seed(s), "
        f"{budget.scenarios} scenarios a set, from {maps_dir}",
        file=sys.stderr,
    )
    from steerable.experiments.parallel import Runner

    log = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    results = reproduce_places(
        maps_dir, budget=budget, runner=Runner.of_flags(args.backend, args.workers, args.address), log=log
    )
    command = f"steerable reproduce places --out {args.out}" + (" --quick" if args.quick else "")
    command += f" --seeds {args.seeds}" if args.seeds else ""
    report = write_places_report(results, args.out, command=command, maps_dir=maps_dir)
    print(places_markdown(results))
    print(f"wrote {report}, {args.out / 'results.json'} and {args.out / 'figures'} in {results['wall_seconds']:.0f} s")
    return 0
