"""What OGBench's paper (its Table 2) and the planners' papers report on the point mazes, quoted beside
steerable's numbers with their protocol (`steerable/data/ogbench/published.json`)."""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files
from typing import Any

from steerable.envs.pointmaze.env import dataset_name


@cache
def published() -> dict[str, Any]:
    """The whole file: ``source`` (title, table, protocol), ``methods``, ``rows`` and ``planners``."""
    return json.loads(files("steerable").joinpath("data/ogbench/published.json").read_text("utf-8"))


def published_row(name: str) -> dict[str, tuple[float, float | None]]:
    """The published success (%, mean and std) of each method on the dataset ``name``: OGBench's six, then
    the planners that report it."""
    full = dataset_name(name)
    table = published()
    row = {method: tuple(value) for method, value in table["rows"][full].items()}
    for planner, entry in table["planners"].items():
        if full in entry["rows"]:
            row[planner] = tuple(entry["rows"][full])
    return row
