"""``python -m steerable.cli``: the same as the ``steerable`` command."""

from steerable.cli import run

run()
