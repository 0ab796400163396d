"""The reports' and benchmarks' words, kept as data in ``steerable/data/reports/``: a Markdown template filled
with numbers and tables (`render`, `table`), the sentences of a phrase file (`phrases`) and the labels of
variants, controllers and claims (`labels`)."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from importlib import resources
from typing import Any


def _template(name: str) -> str:
    return (resources.files("steerable") / "data" / "reports" / f"{name}.md").read_text("utf-8")


def render(name: str, results: Mapping[str, Any] | None = None, **values: Any) -> str:
    """The report template ``name`` with its ``{placeholders}`` filled from ``results`` and ``values`` (these
    first), as `str.format` fills them: ``{budget[seeds]}``, ``{wall_seconds:.0f}``."""
    return _template(name).format_map({**(results or {}), **values})


def phrases(name: str) -> dict[str, str]:
    """The sentences of the phrase file ``name`` (``data/reports/NAME.md``), by key: each ``## KEY`` line opens
    one, whose text runs to the next, its line breaks joined with spaces; fill one with `str.format`."""
    out: dict[str, list[str]] = {}
    for line in _template(name).splitlines():
        if line.startswith("## "):
            out[line[3:].strip()] = []
        elif line and out:
            out[next(reversed(out))].append(line)
    return {key: " ".join(lines) for key, lines in out.items()}


@cache
def labels(experiment: str) -> dict[str, dict[str, str]]:
    """The reports' words for ``experiment``'s variants, controllers and claims (``data/reports/labels.toml``),
    each table in the order its rows are shown."""
    text = (resources.files("steerable") / "data" / "reports" / "labels.toml").read_text("utf-8")
    return tomllib.loads(text)[experiment]


def met(holds: bool) -> str:
    """How a report states a bar: met or NOT met."""
    return "met" if holds else "NOT met"


def table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown table: the header's cells, a rule, a row of cells each."""
    return "\n".join([row(header), "|" + "---|" * len(header), *map(row, rows)])


def row(cells: Iterable[Any]) -> str:
    """One row of a Markdown table."""
    return "| " + " | ".join(str(cell) for cell in cells) + " |"
