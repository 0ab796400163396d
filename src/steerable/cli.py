"""The command line: the only place that parses arguments. Each command calls library functions.

Exit status: 0 ok, 2 bad input (one line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

from steerable.envs.maps import GridMap
from steerable.errors import InputError
from steerable.evaluate import OracleController, evaluate
from steerable.files import write_json_atomic
from steerable.planning import Order
from steerable.report import draw_scenario_set, format_eval_table
from steerable.scenarios import load_scenarios, shipped_sets

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f"{self.prog}: {message} (see --help)")


def _cmd_evaluate(args: argparse.Namespace) -> int:
    if not args.oracle:
        raise InputError("evaluate: give --oracle (learned controllers come with `steerable train`)")
    grid_map = GridMap.from_file(args.map) if args.map else None
    scenario_set = load_scenarios(args.scenarios, grid_map=grid_map)
    order = Order(args.order) if args.order else None
    report = evaluate(OracleController(scenario_set.grid_map), scenario_set, order=order, controller_name="oracle")
    if args.json:
        write_json_atomic(args.json, report.to_json())
    print(format_eval_table(report))
    if args.json:
        print(f"wrote {args.json}")
    return EXIT_OK


def _cmd_scenarios(args: argparse.Namespace) -> int:
    if args.action == "list":
        for name in shipped_sets():
            scenario_set = load_scenarios(name)
            print(f"{name:<12} {len(scenario_set):>3} scenarios on a {scenario_set.grid_map.describe()}")
        return EXIT_OK
    if not args.source or not args.png:
        raise InputError("scenarios draw: give a scenario file or set name and --png FILE")
    scenario_set = load_scenarios(args.source)
    paths = labels = None
    if args.oracle:
        report = evaluate(OracleController(scenario_set.grid_map), scenario_set, controller_name="oracle")
        paths = [r.path for r in report.scenarios]
        labels = [f"BFS {r.steps} steps" for r in report.scenarios]
    draw_scenario_set(scenario_set, args.png, paths=paths, labels=labels, title=scenario_set.source)
    print(f"wrote {args.png}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="steerable", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ev = sub.add_parser("evaluate", help="steer a controller through a scenario file by the paper's protocol")
    ev.add_argument("--oracle", action="store_true", help="the BFS shortest-path controller (no training)")
    ev.add_argument("--scenarios", required=True, metavar="FILE|NAME", help="scenario file, or a shipped set")
    ev.add_argument("--map", metavar="FILE", help="ASCII map file (default: the file's map, else the default grid)")
    ev.add_argument("--json", metavar="OUT", help="also write the results as JSON to OUT")
    ev.add_argument("--order", choices=[o.value for o in Order], help="override the file's sub-goal order")
    ev.set_defaults(run=_cmd_evaluate)

    sc = sub.add_parser("scenarios", help="list the shipped scenario sets, or draw one")
    sc.add_argument("action", choices=["list", "draw"])
    sc.add_argument("source", nargs="?", metavar="FILE|NAME", help="with draw: the scenario set")
    sc.add_argument("--png", metavar="FILE", help="with draw: where to write the picture")
    sc.add_argument("--oracle", action="store_true", help="with draw: draw the BFS oracle's paths too")
    sc.set_defaults(run=_cmd_scenarios)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``steerable`` console script; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args))
    except InputError as err:
        print(f"steerable: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("steerable: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # an internal error: say so in one line, the traceback only on request
        if os.environ.get("STEERABLE_DEBUG"):
            traceback.print_exc()
        print(
            f"steerable: internal error: {type(err).__name__}: {err} (set STEERABLE_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
