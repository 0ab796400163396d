"""The places reproduction's report: per map over its seeds, coverage against the frontier explorer, steering
on the beliefs, the paper's variants, and figures of coverage curves and steered paths."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from steerable.evaluation.drawing import new_figure, save_figure
from steerable.experiments.figures import draw_benchmark_paths, format_spread
from steerable.experiments.places import TARGET_SHARE
from steerable.experiments.report import Report
from steerable.words import met, phrases, render, table

COVERAGE_GOAL = 2.0
"""The goal set for exploring: 95% coverage in at most twice the frontier explorer's steps."""
SUCCESS_BAR, RATIO_BAR = 0.99, 1.05
"""The bar for targets in the explored part: 99% of scenarios, mean steps / optimal at most 1.05."""


def _by_map(results: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    grouped: dict[str, list[dict[str, Any]]] = {}
    for place in results["places"]:
        grouped.setdefault(place["map"], []).append(place)
    return grouped


def _over_frontier(place: dict[str, Any]) -> float | None:
    ours = place["ours"]["steps_to"][str(TARGET_SHARE)]
    return None if ours is None else ours / place["frontier"]["steps_to"][str(TARGET_SHARE)]


def coverage_markdown(results: dict[str, Any]) -> str:
    """Per map: steps to 95% coverage, ours over the frontier explorer's, and the paper's coverage given
    twice the frontier's steps."""
    rows = []
    for name, places in _by_map(results).items():
        ratios = [r for r in map(_over_frontier, places) if r is not None]
        reached = [p["ours"]["steps_to"][str(TARGET_SHARE)] for p in places]
        ours_steps = format_spread([float(s) for s in reached if s is not None], ",.0f")
        if None in reached:
            ours_steps += f" ({reached.count(None)} never)"
        p0 = places[0]
        rows.append(
            [
                f"{name} ({p0['size'][0]} x {p0['size'][1]})",
                f"{p0['reachable']:,}",
                len(places),
                format_spread([float(p["frontier"]["steps_to"][str(TARGET_SHARE)]) for p in places], ",.0f"),
                ours_steps,
                f"{format_spread(ratios, '.2f')} x",
                format_spread([p["ours"]["coverage"][-1] for p in places], ".1%"),
                format_spread([p["paper"]["coverage"][-1] for p in places], ".1%"),
                format_spread([p["ours"]["train_seconds"] for p in places], ".0f"),
                f"{max(p['ours']['peak_rss_mb'] for p in places):.0f}",
            ]
        )
    return table(phrases("phrases")["places_coverage_header"].split("; "), rows)


def _steered(summaries: list[dict[str, Any]]) -> str:
    ratios = [s["mean_steps_over_optimal"] for s in summaries if s["mean_steps_over_optimal"] is not None]
    return f"{format_spread([s['success'] for s in summaries], '.0%')}, {format_spread(ratios, '.3f')} x"


def places_steering_markdown(results: dict[str, Any]) -> str:
    """Per map: success and mean steps over the optimum of ours on its belief (explored part, anywhere), and on
    half the frontier explorer's walk, beside that walk's known-map route."""
    rows = []
    for name, places in _by_map(results).items():
        steered = [[p["steering"]["explored"], p["steering"]["anywhere"]] for p in places]
        walked = [[p["half_walk"]["belief"], p["half_walk"]["known_map_route"]] for p in places]
        columns = [_steered([pair[k] for pair in pairs]) for pairs in (steered, walked) for k in (0, 1)]
        equal = all(p["ours"]["model_equals_belief"] for p in places)
        rows.append([name, places[0]["steering"]["explored"]["scenarios"], *columns, "yes" if equal else "no"])
    return table(phrases("phrases")["places_steering_header"].split("; "), rows)


def places_variants_markdown(results: dict[str, Any]) -> str | None:
    """The paper's agent and sub-goal network beside ours on the variant map (None: not measured)."""
    place = next((p for p in results["places"] if "variants" in p), None)
    if place is None:
        return None
    header = [f"{place['map']}, seed {place['seed']}: steered anywhere", "env steps", "visited", "success"]
    ours = place["steering"]["anywhere"]
    rows = [("ours: memory, the planner on its belief", place["ours"]["env_steps"], place["ours"]["visited"], ours)]
    rows += [(label, v["env_steps"], v["visited"], v) for label, v in place["variants"].items()]
    cells = []
    for label, steps, visited, row in rows:
        ratio = "-" if row["mean_steps_over_optimal"] is None else f"{row['mean_steps_over_optimal']:.3f}"
        seconds = row.get("train_seconds", place["ours"]["train_seconds"])
        shares = [f"{visited:.1%}", f"{row['success']:.0%}", f"{row['subgoals_reached']:.0%}"]
        cells.append([label, f"{steps:,}", *shares, ratio, f"{seconds:.0f}"])
    return table([*header, "sub-goals reached", "mean steps / optimal", "training s"], cells)


def bars(results: dict[str, Any]) -> dict[str, bool]:
    """Whether each of the issue's bars holds on every map and seed measured."""
    places = results["places"]
    explored = [p["steering"]["explored"] for p in places]
    return {
        "coverage": all((r := _over_frontier(p)) is not None and r <= COVERAGE_GOAL for p in places),
        "explored_steering": all(
            s["success"] >= SUCCESS_BAR and (s["mean_steps_over_optimal"] or np.inf) <= RATIO_BAR for s in explored
        ),
    }


def places_markdown(results: dict[str, Any]) -> str:
    """The report's tables, for the terminal and the README block."""
    parts = [coverage_markdown(results), "", places_steering_markdown(results)]
    variants = places_variants_markdown(results)
    if variants:
        parts += ["", variants]
    return "\n".join(parts)


def draw_coverage(results: dict[str, Any], out: Path) -> Path:
    """Coverage against env steps per map: ours, the paper's ASIL + RND and the frontier explorer, each seed."""
    grouped = _by_map(results)
    fig = new_figure((3.6 * len(grouped), 3.2))
    for ax, (name, places) in zip(fig.subplots(1, len(grouped), squeeze=False)[0], grouped.items(), strict=True):
        for i, place in enumerate(places):
            label = (lambda text: text) if i == 0 else (lambda text: None)
            ax.plot(place["ours"]["steps"], place["ours"]["coverage"], color="C0", label=label("ours"))
            ax.plot(place["paper"]["steps"], place["paper"]["coverage"], color="C3", label=label("paper: ASIL + RND"))
            ax.plot(place["frontier"]["steps"], place["frontier"]["coverage"], "k:", label=label("frontier explorer"))
        ax.axhline(TARGET_SHARE, color="grey", linewidth=0.5)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("env steps", fontsize=8)
        ax.set_ylim(0, 1.02)
        ax.tick_params(labelsize=7)
    fig.axes[0].set_ylabel("share of the region visited", fontsize=8)
    fig.axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, out)


def _fill(results: dict[str, Any], figures: Path, *, maps_dir: Path, **_: Any) -> dict[str, Any]:
    """Draws the figures (the paths' maps from ``maps_dir``); the places template's values."""
    coverage_figure = draw_coverage(results, figures / "places_coverage.png")
    shown = [(p["map"], p["steering"]["anywhere"]["paths"]) for p in results["places"]]  # over the true walls
    paths_figure = draw_benchmark_paths(maps_dir, shown, figures / "places_paths.png")
    held, variants = bars(results), places_variants_markdown(results)
    return {
        "num_maps": len(results["budget"]["maps"]),
        "coverage": coverage_markdown(results),
        "goal": COVERAGE_GOAL,
        "coverage_met": met(held["coverage"]),
        "coverage_figure": coverage_figure.name,
        "steering": places_steering_markdown(results),
        "success_bar": SUCCESS_BAR,
        "ratio_bar": RATIO_BAR,
        "steering_met": met(held["explored_steering"]),
        "paths": f"\n\n![steered paths on ours' belief](figures/{paths_figure.name})" if paths_figure else "",
        "variants": "\n\n" + render("places-variants", variants=variants).rstrip("\n") if variants else "",
    }


PLACES_REPORT = Report("places", _fill)
"""The places reproduction's report (``write`` takes the benchmark's ``maps_dir``, for the figure of paths)."""
