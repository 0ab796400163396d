"""The grid reproduction's report: ``report.md``, ``figures/*.png`` and ``results.json`` from results data."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from steerable.envs.registry import default_map
from steerable.evaluation.drawing import draw_scenario_set
from steerable.evaluation.scenarios import ScenarioSet, load_scenarios
from steerable.experiments.figures import draw_heatmaps, draw_training_curves, format_spread, steered_paths
from steerable.experiments.grid import ABLATIONS, LABELS, PAPER_GRID, SET_KEYS
from steerable.experiments.grid_contrasts import contrasts, spread_section
from steerable.experiments.report import Report
from steerable.machine import machine_info
from steerable.words import table

# The scenarios shown for the failure modes (the paper's Fig. 6).
FIG6_SCENARIOS = ("swap-direct", "round-trip-top-right", "unvisited-bottom-left", "border-walk-right")


ABLATION_COLUMNS = (
    ("grid26", "success_rate", ".2f"),
    ("grid26", "subgoal_hit_rate", ".2f"),
    ("grid26", "mean_optimal_ratio", ".3f"),
    ("grid20", "success_rate", ".2f"),
    ("grid20", "mean_steps", ".2f"),
    ("grid20", "mean_optimal_ratio", ".3f"),
)
"""The numbers of a row of `ablation_markdown` after its first three cells: the set, the metric, its format."""


def ablation_markdown(results: dict[str, Any]) -> str:
    """One row an ablation: the paper's claim, the training target, and the steering numbers over seeds."""
    header = "ablation; paper; training target reached; grid-26 success; grid-26 sub-goals hit; grid-26 steps/optimal"
    rows = []
    for name in (n for n in ABLATIONS if n in results["ablations"]):
        entry, reached = results["ablations"][name], results["ablations"][name]["train_target_reached_seeds"]
        cells = [format_spread(entry[key][f"{metric}_seeds"], spec) for key, metric, spec in ABLATION_COLUMNS]
        rows.append([f"{LABELS[name]} (`{name}`)", PAPER_GRID[name], f"{sum(reached)}/{len(reached)}", *cells])
    return table([*header.split("; "), "grid-20 success", "grid-20 mean steps", "grid-20 steps/optimal"], rows)


def late_markdown(results: dict[str, Any], name: str) -> str:
    """Per seed, the cells the walks behind D_s visited, and the sub-goals in cells they never did."""
    late, free = results["late"][name], results["late"]["cells_free"]
    seeds = zip(
        late["cells_visited_seeds"], late["unvisited_subgoals_seeds"], late["unvisited_reached_seeds"], strict=True
    )
    return (
        "; ".join(
            f"seed {k}: {visited} of {free} cells visited; {total} sub-goals of grid-26 and grid-20 in cells never "
            f"visited, {hits} of them reached"
            for k, (visited, total, hits) in enumerate(seeds)
        )
        + "."
    )


def unvisited_details(seed: dict[str, Any], name: str) -> list[str]:
    """Per scenario set, the never-visited sub-goal cells of a variant and whether each was reached."""
    lines = []
    for set_name in SET_KEYS:
        cells = []
        subgoals_of = {s.name: s.subgoals for s in load_scenarios(set_name).scenarios}
        for scenario in seed["variants"][name][set_name]["scenarios"]:
            flags = zip(
                subgoals_of[scenario["name"]],
                scenario["subgoals_visited_in_training"],
                scenario["reached"],
                strict=True,
            )
            cells += [f"{list(goal)} {'reached' if hit else 'MISSED'}" for goal, visited, hit in flags if not visited]
        lines.append(f"- {set_name} ({len(cells)}): " + (", ".join(cells) if cells else "none"))
    return lines


def without_later_paths(results: dict[str, Any], set_names: Sequence[str]) -> dict[str, Any]:
    """results.json keeps every number, but the steered paths of seed 0 only (the figures' seed): megabytes
    otherwise. ``set_names``: the keys of each variant's scenario sets."""
    import copy

    trimmed = copy.deepcopy(results)
    for seed in trimmed["seeds"]:
        if seed["seed"] == 0:
            continue
        for variant in seed["variants"].values():
            for key in set_names:
                for scenario in variant.get(key, {}).get("scenarios", []):
                    scenario.pop("path", None)
                    scenario.pop("goals_given", None)
    return trimmed


def read_kernel_spread(out_dir: str | Path) -> dict[str, Any] | None:
    """The kernel-spread file beside a grid reproduction, or None."""
    path = Path(out_dir) / KERNEL_SPREAD_FILE
    return json.loads(path.read_text("utf-8")) if path.is_file() else None


def draw_grid_figures(results: dict[str, Any], figures: Path) -> None:
    """The paper's Figs. 4 to 7 from seed 0, and every seed's training curves."""
    seed0 = results["seeds"][0]
    grid_map = default_map()
    panels = [("policy network alone: visits while training", grid_map, np.array(seed0["visits_all"]))]
    if "visits_shared" in seed0:
        panels.append(("policy network trained on D_s too (shared)", grid_map, np.array(seed0["visits_shared"])))
    draw_heatmaps(panels, figures / "fig4_heatmaps.png")
    grid26, grid20 = load_scenarios("grid-26"), load_scenarios("grid-20")

    _draw_failures(seed0, grid26, figures / "fig6_failures.png")
    for fig, scenario_set, set_name in (("fig5", grid26, "grid-26"), ("fig7", grid20, "grid-20")):
        for variant, tag in (("bidirectional", "unshaped"), ("bidirectional_shaped", "shaped")):
            paths, labels = steered_paths(seed0["variants"][variant][set_name]["scenarios"])
            out, title = figures / f"{fig}_{set_name}_{tag}.png", f"{set_name}: {LABELS[variant]}"
            draw_scenario_set(scenario_set, out, paths=paths, labels=labels, title=title)
    draw_training_curves([seed["metrics"] for seed in results["seeds"]], figures / "training_curves.png")


def _draw_failures(seed: dict[str, Any], grid26: ScenarioSet, out: Path) -> None:
    """Fig. 6: the shared network's and forward-only editing's paths on a few grid-26 scenarios."""
    index = [k for k, s in enumerate(grid26.scenarios) if s.name in FIG6_SCENARIOS]
    shown = [variant for variant in ("shared", "forward") if variant in seed["variants"]]
    paths, labels = [], []
    for variant in shown:
        all_paths, all_labels = steered_paths(seed["variants"][variant]["grid-26"]["scenarios"])
        paths += [all_paths[k] for k in index]
        labels += [f"{variant}: {all_labels[k]}" for k in index]
    if shown:  # a row of the picked scenarios each
        picked = ScenarioSet(tuple(grid26.scenarios[k] for k in index) * len(shown), grid26.grid_map)
        title = "shared network (top) and forward-only editing (bottom)"
        draw_scenario_set(picked, out, paths=paths, labels=labels, title=title, columns=len(index))


KERNEL_SPREAD_FILE = "kernel-spread.json"
"""Beside a grid reproduction's results.json: the same reproduction's ablation table under other BLAS kernels
(`scripts/kernel_spread.py`), shown in its report."""


def _fill(results: dict[str, Any], figures: Path, *, out: Path) -> dict[str, Any]:
    """Draws the figures; the grid template's values: the budget, the ablation table, the paper's contrasts,
    unvisited sub-goals; and with a kernel-spread file in ``out`` how far its numbers move."""
    draw_grid_figures(results, figures)
    spread = read_kernel_spread(out)
    return {
        **machine_info(),  # where the report was written
        "over_seeds": " (mean over seeds, range in brackets)" if results["budget"]["seeds"] > 1 else "",
        "ablations": ablation_markdown(results),
        "contrasts": "\n".join(f"- {line}" for line in contrasts(results)),
        "spread": "\n".join(spread_section(results, spread)) + "\n" if spread else "",
        "late_shaped": late_markdown(results, "bidirectional_shaped"),
        "late_all": late_markdown(results, "bidirectional_shaped_all"),
        "unvisited": "\n".join(unvisited_details(results["seeds"][0], "bidirectional_shaped")),
    }


GRID_REPORT = Report("grid", _fill, kept=lambda results: without_later_paths(results, list(SET_KEYS)))
"""The grid reproduction's report; results.json keeps seed 0's paths alone."""
