"""The one exception type for bad input, which the command line turns into one line and exit status 2."""

from __future__ import annotations


class InputError(ValueError):
    """Input from a user (a file, a flag, a position) that cannot be used; the message is one line."""


def require_extra(module: str, extra: str, purpose: str) -> None:
    """An `InputError` naming the extra to install when ``module`` (an optional dependency) is missing."""
    from importlib.util import find_spec

    if find_spec(module) is None:
        raise InputError(f"{purpose} needs {module}, which is not installed: pip install -e '.[{extra}]'")
