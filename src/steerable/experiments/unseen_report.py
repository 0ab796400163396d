"""report.md, figures and the README's tables of `steerable reproduce unseen`, from its results (plain data)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from steerable.evaluation.drawing import draw_scenario, save_figure
from steerable.evaluation.scenarios import parse_scenarios
from steerable.experiments.figures import format_spread
from steerable.experiments.report import Report
from steerable.experiments.unseen import FAMILY_LABELS, VARIANT_LABELS, VARIANTS
from steerable.words import table


def _verdict(success: list[float | None], ratio: list[float | None]) -> str:
    worst_success = min((s for s in success if s is not None), default=0.0)
    worst_ratio = max((r for r in ratio if r is not None), default=float("inf"))
    if worst_success >= 0.97 and worst_ratio <= 1.05:
        return "aim met"
    if worst_success >= 0.90 and worst_ratio <= 1.15:
        return "bar met"
    return "below the bar"


def families_markdown(results: dict[str, Any], variant: str = "ours", *, timings: bool = True) -> str:
    """Per kind of held-out map: the variant's success and steps/optimal, against the bar (every seed)."""
    summary = results["summary"][variant]
    header = ["held-out maps", "scenarios per seed", "success", "steps/optimal (successful)", "bar (90%, 1.15)"]
    rows = []
    for family in [*results["families"], "all"]:
        m = summary[family]
        success, ratio = m["success_rate"], m["mean_optimal_ratio"]
        label = FAMILY_LABELS.get(family, family) if family != "all" else "**all**"
        row = [label, m["scenarios"][0], format_spread(success, ".1%"), format_spread(ratio, ".3f")]
        rows.append([*row, _verdict(success, ratio)] + [f"{max(m['max_seconds_per_scenario']):.2f} s"] * timings)
    return table(header + ["steering time per scenario, slowest map"] * timings, rows)


def variants_markdown(results: dict[str, Any], *, timings: bool = True) -> str:
    """Every variant over all held-out maps: what we tried, measured on the same maps."""
    header = ["sub-goal network", "success", "steps/optimal (successful)", "wall moves it believes open"]
    rows = []
    for name in VARIANTS:
        m, seconds = results["summary"][name]["all"], results["summary"][name]["train_seconds"]
        row = [VARIANT_LABELS[name], *(format_spread(m[k], f) for k, f in UNSEEN_COLUMNS.items())]
        rows.append(row + [f"{format_spread(seconds, '.0f')} s"] * timings)
    return table(header + ["training time"] * timings, rows)


UNSEEN_COLUMNS = {"success_rate": ".1%", "mean_optimal_ratio": ".3f", "wall_moves_wrong": ".1%"}
"""The numbers of a row of `variants_markdown`, in column order, with their formats."""


def unseen_markdown(results: dict[str, Any]) -> str:
    """The tables the README shows (no timings: a rerun leaves them current)."""
    return "\n".join([families_markdown(results, timings=False), "", variants_markdown(results, timings=False)])


def draw_unseen_figures(results: dict[str, Any], figures: Path) -> list[Path]:
    """Seed 0 of ours: the first scenario on the largest held-out map of every kind, with its steered path."""
    trial = next(t for t in results["trials"] if t["variant"] == "ours" and t["seed"] == 0)
    panels = [  # the largest map of each kind
        max((s for s in trial["sets"] if s["family"] == family), key=lambda s: s["size"][0] * s["size"][1])
        for family in results["families"]
    ]
    columns = min(3, len(panels))
    rows = -(-len(panels) // columns)
    fig = Figure(figsize=(3.4 * columns, 3.7 * rows))
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax in axes[len(panels) :]:
        ax.set_axis_off()
    for ax, entry in zip(axes, panels, strict=False):
        scenario_set = parse_scenarios(entry["scenario_file"], source=entry["map"])
        result = entry["scenarios"][0]
        draw_scenario(ax, scenario_set.grid_map, scenario_set.scenarios[0], path=result["path"])
        ok = "" if result["success"] else ", failed"
        ax.set_title(
            f"{FAMILY_LABELS.get(entry['family'], entry['family'])}\n{entry['size'][0]} x {entry['size'][1]}: "
            f"{result['steps']} steps (optimal {result['optimal_steps']}{ok})",
            fontsize=7,
        )
    fig.tight_layout()
    return [save_figure(fig, figures / "unseen_paths.png")]


def _fill(results: dict[str, Any], figures: Path, **_: Any) -> dict[str, Any]:
    """Draws the figure; the unseen template's values."""
    draw_unseen_figures(results, figures)
    budget = results["budget"]
    minigrid = [f for f in results["families"] if f.startswith("MiniGrid")]
    return {
        "sizes": ", ".join(f"{w} x {h}" for w, h in budget["sizes"]),
        "imported": (
            f" and {budget['minigrid_maps']} layouts each of {', '.join(minigrid)} (`steerable maps from-minigrid`)"
            if minigrid
            else " (Minigrid layouts left out: the `minigrid` extra was not installed)"
        ),
        "families": families_markdown(results),
        "variants": variants_markdown(results),
    }


def _trimmed(results: dict[str, Any]) -> dict[str, Any]:
    """Every number, but the paths and maps of ours, seed 0 only (the figure's): megabytes otherwise."""
    trimmed = copy.deepcopy(results)
    for trial in trimmed["trials"]:
        keep = trial["variant"] == "ours" and trial["seed"] == 0
        for entry in trial["sets"]:
            if not keep:
                entry.pop("scenario_file", None)
            for scenario in entry["scenarios"]:
                scenario.pop("goals_given", None)
                if not keep:
                    scenario.pop("path", None)
    return trimmed


UNSEEN_REPORT = Report("unseen", _fill, kept=_trimmed)
"""The unseen-maps reproduction's report; results.json keeps the paths and maps of ours, seed 0, alone."""
