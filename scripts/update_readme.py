"""Rewrite the generated blocks of README.md from the code and the committed results (``make readme``).

Tests check that the blocks are current, so the README never shows a number the code did not produce.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from steerable.evaluation.controllers import OracleController
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.scenarios import load_scenarios
from steerable.experiments.figures import format_eval_table
from steerable.experiments.grid_report import ablation_markdown, contrasts

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
GRID_RESULTS = ROOT / "results" / "grid" / "results.json"
KEYDOOR_RESULTS = ROOT / "results" / "keydoor" / "results.json"
KEYDOOR_RND_ONLY = ROOT / "results" / "keydoor-rnd-only" / "results.json"
WALLS_RESULTS = ROOT / "results" / "walls" / "results.json"
UNSEEN_RESULTS = ROOT / "results" / "unseen" / "results.json"


def oracle_block() -> str:
    """The closing summary line of ``steerable evaluate --oracle`` for every shipped grid set."""
    lines = []
    for name in ("grid-26", "grid-20", "four-rooms"):
        scenario_set = load_scenarios(name)
        report = evaluate(OracleController(scenario_set.grid_map), scenario_set, controller_name="oracle")
        lines.append(format_eval_table(report).splitlines()[-1])
    return "```\n" + "\n".join(lines) + "\n```"


def grid_block(results: dict[str, Any] | None = None) -> str:
    """The ablation table and contrasts of a grid reproduction (default: the committed one)."""
    results = results if results is not None else json.loads(GRID_RESULTS.read_text())
    budget = results["budget"]
    # Only what the seeds determine: the wall time differs from run to run and stays in report.md, so that
    # rerunning the main job leaves this block current.
    head = (
        f"{budget['seeds']} seeds x {budget['episodes']} episodes (mean over seeds, range in brackets; wall time "
        "in `results/grid/report.md`):"
    )
    return "\n".join([head, "", ablation_markdown(results), "", *[f"- {line}" for line in contrasts(results)]])


def keydoor_block(results: dict[str, Any] | None = None) -> str:
    """The key-door reproduction's table against the paper and its trials (default: the committed one)."""
    from steerable.experiments.keydoor_report import keydoor_markdown

    results = results if results is not None else json.loads(KEYDOOR_RESULTS.read_text())
    budget = results["budget"]
    head = (
        f"{budget['trials']} trials x {budget['episodes']:,} episodes of at most {results['config']['max_steps']} "
        "steps (wall time in `results/keydoor/report.md`):"
    )
    lines = [head, "", keydoor_markdown(results)]
    if KEYDOOR_RND_ONLY.exists():
        from steerable.experiments.keydoor_report import exploration_markdown

        runs = {
            "RND + count bonus (`count_bonus = 0.01`, `train keydoor`'s default)": results,
            "RND alone, the paper's (`--config configs/keydoor-rnd-only.json`, in `results/keydoor-rnd-only`)": (
                json.loads(KEYDOOR_RND_ONLY.read_text())
            ),
        }
        lines += ["", "The same reproduction with RND alone, as the paper explores:", "", exploration_markdown(runs)]
    return "\n".join(lines)


def walls_block(results: dict[str, Any] | None = None) -> str:
    """The walls reproduction's steering and diagnostic tables (default: the committed one)."""
    from steerable.experiments.walls_report import shaping_lines, walls_markdown

    results = results if results is not None else json.loads(WALLS_RESULTS.read_text())
    budget, held = results["budget"], results["held_out"]
    head = (
        f"{budget['seeds']} seeds x {budget['episodes']:,} episodes per map, {held['count']} held-out scenarios per "
        f"map (seed {held['seed']}); mean over seeds, range in brackets (times in `results/walls/report.md`):"
    )
    return "\n".join([head, "", walls_markdown(results), "", *[f"- {line}" for line in shaping_lines(results)]])


def unseen_block(results: dict[str, Any] | None = None) -> str:
    """The unseen-maps reproduction's tables: ours per kind of map, then every variant (default: the committed
    one)."""
    from steerable.experiments.unseen_report import ANCHORS, unseen_markdown

    results = results if results is not None else json.loads(UNSEEN_RESULTS.read_text())
    budget = results["budget"]
    sizes = ", ".join(f"{w} x {h}" for w, h in budget["sizes"])
    head = (
        f"{budget['seeds']} seeds x {budget['episodes']:,} training maps per variant; held-out maps at {sizes} and "
        f"imported Minigrid layouts, {budget['scenarios_per_map']} scenarios each; mean over seeds, range in "
        "brackets (times in `results/unseen/report.md`):"
    )
    return "\n".join([head, "", unseen_markdown(results), "", ANCHORS])


BLOCKS = {
    "oracle": oracle_block,
    "grid": grid_block,
    "keydoor": keydoor_block,
    "walls": walls_block,
    "unseen": unseen_block,
}


def render(text: str) -> str:
    for name, make in BLOCKS.items():
        start, end = f"<!-- generated:{name} -->", f"<!-- /generated:{name} -->"
        if start not in text:
            continue
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{start}\n{make()}\n{end}{tail}"
    return text


if __name__ == "__main__":
    README.write_text(render(README.read_text()))
    sys.stdout.write(f"updated {README}\n")
