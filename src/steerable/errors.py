"""The one exception type for bad input, which the command line turns into one line and exit status 2."""

from __future__ import annotations


class InputError(ValueError):
    """Input from a user (a file, a flag, a position) that cannot be used; the message is one line."""
