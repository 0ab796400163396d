"""The walled-maps reproduction's report: results.json, steered paths on both maps, and report.md.

Everything here is computed from the data `steerable.experiments.walls.reproduce_walls` returns.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from steerable.evaluation.drawing import draw_scenario_set, format_value
from steerable.evaluation.protocol import mean_of
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.experiments.figures import format_spread, shaping_verdict, steered_paths
from steerable.experiments.grid_report import without_later_paths
from steerable.experiments.parallel import runs_of
from steerable.experiments.report import Report
from steerable.experiments.walls import MAPS, VARIANT_LABELS, shipped_map
from steerable.words import phrases, table

DIAGNOSIS_COLUMNS = {
    "greedy_shortest": ".1%",
    "reached": ".1%",
    "mean_ratio": ".3f",
    "coverage": ".1%",
    "shortest_coverage": ".1%",
}
"""The diagnostic's numbers per row of `diagnosis_markdown`, in column order, with their formats."""
FIGURE_SCENARIOS = 12
"""Held-out scenarios drawn per map and variant (the first ones of the set)."""


def steering_markdown(results: dict[str, Any], *, timings: bool = True) -> str:
    """Per map and variant: the held-out scenarios, the shipped ones, and (``timings``) the training time."""
    header = "map, sub-goal network, held-out success, sub-goals hit, steps/optimal, shipped set: success"
    lines = []
    for map_name, variants in results["summary"].items():
        for name, entry in variants.items():
            held, shipped = entry["held_out"], entry.get("shipped")
            cells = [
                format_spread(held["success_rate"], ".0%"),
                format_spread(held["subgoal_hit_rate"], ".0%"),
                format_spread(held["mean_optimal_ratio"], ".3f"),
                format_spread(shipped["success_rate"], ".0%") if shipped else "-",
                *([format_spread(entry["train_seconds"], ".0f")] if timings else []),
            ]
            lines.append([map_name, VARIANT_LABELS[name], *cells])
    return table(header.split(", ") + ["training seconds (policy + sub-goals)"] * timings, lines)


def diagnosis_markdown(results: dict[str, Any]) -> str:
    """The diagnostic over every (cell, goal) pair, per map and variant, with each map's upper bound."""
    rows = []
    for map_name, variants in results["summary"].items():
        for name, entry in variants.items():
            cells = [format_spread(entry["diagnosis"][key], spec) for key, spec in DIAGNOSIS_COLUMNS.items()]
            rows.append([map_name, VARIANT_LABELS[name], *cells])
        bound = results["upper_bounds"].get(map_name)
        if bound:
            label = "supervised upper bound: the same network on BFS labels of every pair"
            rows.append([map_name, label, f"{bound['greedy_shortest']:.1%}", f"{bound['reached']:.1%}", "-", "-", "-"])
    return table(phrases("phrases")["walls_diagnosis_header"].split("; "), rows)


def shaping_lines(results: dict[str, Any]) -> list[str]:
    """The paper's shaping claim on walled maps: SIL's steps with and without shaping, and whether it holds."""
    lines = []
    for map_name, variants in results["summary"].items():
        shaped, plain = variants["sil_shaped"], variants["sil"]
        with_ratio = mean_of(shaped["diagnosis"]["mean_ratio"])
        without_ratio = mean_of(plain["diagnosis"]["mean_ratio"])
        with_steps, without_steps = mean_of(shaped["held_out"]["mean_steps"]), mean_of(plain["held_out"]["mean_steps"])
        if with_ratio is None or without_ratio is None:
            continue
        sentence = phrases("phrases")["walls_shaping"].format(
            map=map_name,
            with_ratio=with_ratio,
            without_ratio=without_ratio,
            with_steps=format_value(with_steps, ".1f"),
            without_steps=format_value(without_steps, ".1f"),
        )
        lines.append(sentence + " " + shaping_verdict(with_ratio, without_ratio))
    return lines


def draw_walls_figures(results: dict[str, Any], figures: Path) -> list[Path]:
    """Seed 0's steered paths through the first held-out scenarios, per map and variant."""
    out, held = [], results["held_out"]
    for map_name in MAPS:
        for seed0 in runs_of(results["seeds"], map=map_name, seed=0):  # none where the map was not run
            drawn = random_scenarios(shipped_map(map_name), count=held["count"], seed=held["seed"])
            shown = dataclasses.replace(drawn, scenarios=drawn.scenarios[:FIGURE_SCENARIOS])
            for name, variant in seed0["variants"].items():
                paths, labels = steered_paths(variant["held_out"]["scenarios"][:FIGURE_SCENARIOS])
                title = f"{map_name}: {VARIANT_LABELS[name]}, held-out scenarios, seed 0"
                file = figures / f"{map_name}_{name}.png"
                out.append(draw_scenario_set(shown, file, paths=paths, labels=labels, title=title))
    return out


def walls_markdown(results: dict[str, Any]) -> str:
    """The tables the README shows: steering, then the diagnostic (no timings: a rerun leaves them current)."""
    return "\n".join([steering_markdown(results, timings=False), "", diagnosis_markdown(results)])


def _fill(results: dict[str, Any], figures: Path, **_: Any) -> dict[str, Any]:
    """Draws the figures; the walls template's values."""
    draw_walls_figures(results, figures)
    return {
        "steering": steering_markdown(results),
        "diagnosis": diagnosis_markdown(results),
        "shaping": "\n".join(f"- {line}" for line in shaping_lines(results)),
        "figures": "\n".join(
            f"![{m} {n}](figures/{m}_{n}.png)" for m in MAPS for n in VARIANT_LABELS if m in results["summary"]
        ),
    }


WALLS_REPORT = Report("walls", _fill, kept=lambda results: without_later_paths(results, ["held_out", "shipped"]))
"""The walled-maps reproduction's report; results.json keeps seed 0's paths alone."""
