"""Rewrite the generated block of README.md from the code (``make readme``); tests check it is current."""

from __future__ import annotations

import sys
from pathlib import Path

from steerable.evaluate import OracleController, evaluate
from steerable.report import format_eval_table
from steerable.scenarios import load_scenarios

README = Path(__file__).resolve().parent.parent / "README.md"
START, END = "<!-- generated:oracle -->", "<!-- /generated:oracle -->"


def oracle_block() -> str:
    """The closing summary line of ``steerable evaluate --oracle`` for every shipped grid set."""
    lines = []
    for name in ("grid-26", "grid-20", "four-rooms"):
        scenario_set = load_scenarios(name)
        report = evaluate(OracleController(scenario_set.grid_map), scenario_set, controller_name="oracle")
        lines.append(format_eval_table(report).splitlines()[-1])
    return "```\n" + "\n".join(lines) + "\n```"


def render(text: str) -> str:
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{oracle_block()}\n{END}{tail}"


if __name__ == "__main__":
    README.write_text(render(README.read_text()))
    sys.stdout.write(f"updated {README}\n")
