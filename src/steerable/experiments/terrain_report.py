"""The terrain reproduction's report: tables of ours, the terrain-blind planner and the oracle (cost over the
optimum, steps used, time), transfer, the appearance case, and a figure of paths over coloured terrain."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from steerable.envs.world import read_world
from steerable.evaluation.controllers import WeightedController
from steerable.evaluation.drawing import format_value, new_figure, save_figure
from steerable.experiments.figures import format_spread
from steerable.experiments.report import Report
from steerable.experiments.terrain import PAINT_SEED
from steerable.maps.terrain import read_terrain
from steerable.planning.astar import astar_path
from steerable.words import labels, met, phrases, render, table

RATIO_BAR, WITHIN_BAR = 1.01, 0.99
"""The bars: mean cost over optimal at most 1.01, and at least 99% of scenarios within 1.02."""


def _ratios(cell: dict[str, Any]) -> str:
    return (
        f"{format_value(cell['mean_cost_ratio'], '.4f')} ({format_value(cell['within_1_02'], '.1%')} within 1.02, "
        f"max {format_value(cell['max_cost_ratio'], '.3f')})"
    )


def terrain_markdown(results: dict[str, Any]) -> str:
    """Per map, world and moves: the walk, then ours, the terrain-blind planner and the oracle."""
    header = "map, world, moves, env steps (per free cell), ours: cost / optimal, terrain-blind, oracle, learn s"
    return table(
        [*header.split(", "), "steer ms a scenario (ours)"],
        (
            [r["map"], r["world"], r["moves"], f"{r['env_steps']:,} ({r['steps_per_free_cell']:.3f})"]
            + [_ratios(r[name]) for name in ("ours", "blind", "oracle")]
            + [f"{r['train_seconds']:.1f}", f"{r['ours']['steer_ms_per_scenario']:.1f}"]
            for r in results["rows"]
        ),
    )


def transfer_markdown(results: dict[str, Any]) -> str:
    return table(
        ["learned on", "steered on (never stepped on)", "world", "moves", "ours: cost / optimal", "terrain-blind"],
        (
            (r["learned_on"], Path(r["map"]).stem, r["world"], r["moves"], _ratios(r["ours"]), _ratios(r["blind"]))
            for r in results["transfer"]
        ),
    )


def appearance_markdown(results: dict[str, Any]) -> str:
    a = results["appearance"]
    return table(
        ["cost model", "cost / optimal", "mean cost error on cells never stepped on"],
        (
            (name, _ratios(a[label]), format_value(a[label].get("mean_cost_error_unstepped"), ".1%"))
            for label, name in labels("terrain")["appearance"].items()
        ),
    )


def terrain_bars(results: dict[str, Any]) -> dict[str, bool]:
    """Whether ours meets the bars on every learned map and on every transfer map."""

    def met(rows: list[dict[str, Any]]) -> bool:
        return all(
            r["ours"]["success"] == 1.0
            and (r["ours"]["mean_cost_ratio"] or np.inf) <= RATIO_BAR
            and (r["ours"]["within_1_02"] or 0.0) >= WITHIN_BAR
            for r in rows
        )

    return {"learned": met(results["rows"]), "transfer": met(results["transfer"])}


def terrain_headline(results: dict[str, Any]) -> dict[str, float]:
    """Ours over every learned map, world and move set: the mean cost ratio, the worst share within 1.02 and
    the most steps per free cell; and the terrain-blind planner's mean ratio."""
    rows = results["rows"]
    return {
        "ours_ratio": float(np.mean([r["ours"]["mean_cost_ratio"] for r in rows])),
        "ours_within": float(min(r["ours"]["within_1_02"] for r in rows)),
        "steps_per_cell": float(max(r["steps_per_free_cell"] for r in rows)),
        "blind_ratio": float(np.mean([r["blind"]["mean_cost_ratio"] for r in rows])),
    }


PAPER_NAMES = labels("terrain")["paper"]
"""The paper's agent's sub-goal variants on terrain, in the table's words."""


def paper_markdown(results: dict[str, Any]) -> str:
    """The paper's agent beside ours on the small terrain map: per sub-goal network variant, success and cost
    over the optimum (mean over seeds, with the range), and how many reversed steps it mis-costs."""
    seeds = results.get("paper") or []
    if not seeds:
        return ""
    error = [s["reverse_cost_error"] for s in seeds]

    def cells(label: str, rows: list[dict[str, Any]], wrong: str) -> list[str]:
        def spread(key: str, spec: str) -> str:
            return format_spread([r[key] for r in rows if r[key] is not None], spec)

        return [label, spread("success", ".0%"), spread("mean_cost_ratio", ".3f"), spread("within_1_02", ".0%"), wrong]

    lines = []
    for name, label in PAPER_NAMES.items():
        rule = {"paper": "forward", "entered": "entered"}.get(name)
        wrong = (
            f"{format_spread([e[f'{rule}_wrong_share'] for e in error], '.1%')} "
            f"({format_spread([e[f'{rule}_mean_abs_error'] for e in error], '.3f')})"
            if rule
            else "- (none reversed)"
        )
        lines.append(cells(f"{label} (SIL sub-goal network)", [s["variants"][name] for s in seeds], wrong))
    for key, label in (("ours", "ours: A* over costs learned from its own steps"), ("blind", "terrain-blind A*")):
        lines.append(cells(label, [s[key] for s in seeds], "-"))
    header = "what steers; success; cost / optimal (successful); within 1.02; reversed steps costed wrong (mean error)"
    return table(header.split("; "), lines)


def _paper_finding(seeds: list[dict[str, Any]]) -> str:
    """What the variants' numbers say, in words drawn from them: the share steered, and the cost of what was
    steered, with whether the seeds' ranges of that cost overlap."""

    def of(name: str, key: str) -> list[float]:
        return [s["variants"][name][key] for s in seeds if s["variants"][name][key] is not None]

    success = {name: float(np.mean(of(name, "success"))) for name in PAPER_NAMES}
    ratio = {name: of(name, "mean_cost_ratio") for name in PAPER_NAMES}
    steered = ", ".join(f"{name} {value:.0%}" for name, value in success.items())
    costs = ", ".join(f"{name} {format_spread(values, '.3f')}" for name, values in ratio.items())
    paper, fixed = ratio["paper"], ratio["entered"]
    overlap = bool(paper and fixed and min(paper) <= max(fixed) and min(fixed) <= max(paper))
    spread = max(success.values()) - min(success.values())
    say = phrases("phrases")
    sentences = [say["terrain_paper_measured"].format(seeds=len(seeds), steered=steered, costs=costs)]
    if spread <= 0.1 and max(success.values()) < 0.5:
        sentences.append(say["terrain_paper_hardly"].format(spread=spread))
    dearer = np.mean(paper) > np.mean(fixed)
    key = "overlap" if overlap and dearer else "outside" if not overlap and dearer else "not_dearer"
    return " ".join([*sentences, say[f"terrain_paper_{key}"]])


def paper_section(results: dict[str, Any]) -> str:
    """The report's section on the paper's agent, a blank line after it (empty where the results hold none)."""
    seeds = results.get("paper") or []
    if not seeds:
        return ""
    return render(
        "terrain-paper",
        seeds=len(seeds),
        first=seeds[0],
        error=seeds[0]["reverse_cost_error"],
        policy=sum(s["policy_reaches_target"] for s in seeds),
        env_steps=format_spread([float(s["env_steps"]) for s in seeds], ",.0f"),
        policy_seconds=format_spread([s["policy_seconds"] for s in seeds], ".1f"),
        ours_steps=format_spread([float(s["ours"]["env_steps"]) for s in seeds], ",.0f"),
        finding=_paper_finding(seeds),
        table=paper_markdown(results),
    )


def painted_panels(out_dir: Path, name: str, count: int) -> tuple[Any, Any, Any]:
    """The learned map ``name`` as painted under ``out_dir/maps``, and a figure of ``count`` panels side by side,
    each that map in colour without ticks: (the terrain map, the figure, its axes)."""
    terrain = read_terrain(out_dir / "maps" / f"{name}-terrain-{PAINT_SEED}.map")
    fig = new_figure((6 * count, 6))
    axes = fig.subplots(1, count, squeeze=False)[0]
    for ax in axes:
        ax.imshow(terrain.colours, interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
    return terrain, fig, axes


def draw_terrain_paths(results: dict[str, Any], out_dir: Path, out: Path) -> Path:
    """One panel per world: the first learned map in colour, with ours and the terrain-blind planner's path of
    the longest scenario (8 moves where measured)."""
    first, worlds = results["budget"]["learn_maps"][0], list(results["worlds"])
    moves = max(results["budget"]["moves"])
    terrain, fig, axes = painted_panels(out_dir, first, len(worlds))
    free = np.argwhere(terrain.passable)
    start, goal = (int(free[0][1]), int(free[0][0])), (int(free[-1][1]), int(free[-1][0]))
    for ax, name in zip(axes, worlds, strict=True):
        costs = read_world(out_dir / "worlds" / f"{name}.json").cell_costs(terrain)
        passable = np.isfinite(costs)
        ours = astar_path(passable, start, goal, moves=moves, costs=np.where(passable, costs, 1.0))
        blind = WeightedController(terrain.grid_map, np.where(passable, 1.0, np.inf), moves).planned_path(start, goal)
        if len(ours.path):
            ax.plot(ours.path[:, 0], ours.path[:, 1], color="crimson", lw=1.5, label="least cost (ours = oracle here)")
        ax.plot(blind[:, 0], blind[:, 1], color="black", lw=1.0, ls="--", label="terrain-blind")
        ax.set_title(f"{first}, world {name}, {moves} moves")
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out)


def maps_named(results: dict[str, Any]) -> dict[str, str]:
    """The template's names of the maps learned and of those for transfer."""
    budget = results["budget"]
    return {"learn_maps": ", ".join(budget["learn_maps"]), "transfer_maps": ", ".join(budget["transfer_maps"])}


def _fill(results: dict[str, Any], figures: Path, *, out: Path) -> dict[str, Any]:
    """Draws the figure (over the painted map and worlds in ``out``); the terrain template's values."""
    figure = draw_terrain_paths(results, out, figures / "terrain_paths.png")
    held = terrain_bars(results)
    return {
        **maps_named(results),
        "worlds_line": "; ".join(
            f"`{name}`: " + ", ".join(f"{k} {v['cost']:g}" for k, v in w["terrain"].items()) + f", noise {w['noise']:g}"
            for name, w in results["worlds"].items()
        ),
        "learned": terrain_markdown(results),
        "ratio_bar": RATIO_BAR,
        "within_bar": WITHIN_BAR,
        "learned_met": met(held["learned"]),
        "transfer_table": transfer_markdown(results),
        "transfer_met": met(held["transfer"]),
        "appearance_table": appearance_markdown(results),
        "paper_section": paper_section(results),
        "figure": figure.name,
    }


TERRAIN_REPORT = Report("terrain", _fill)
"""The terrain reproduction's report."""
