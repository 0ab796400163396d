"""The command line: the only place that parses arguments (`steerable.cli.parser`). Each command is a function
of `steerable.cli.commands` (the ``scenarios`` actions: `steerable.cli.scenarios_commands`), which calls library
functions.

Exit status: 0 ok, 2 bad input (one line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Sequence

from steerable.cli.commands import EXIT_INPUT, EXIT_INTERNAL
from steerable.cli.parser import build_parser
from steerable.errors import InputError


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``steerable`` console script; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.handler(args))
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
