"""`steerable reproduce ogbench`'s report: ours against the issue's bars, beside OGBench's published numbers,
and figures of paths over the mazes, a tour, and the teleport maze with where the run saw jumps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from steerable.envs.pointmaze.env import maze_of
from steerable.evaluation.drawing import new_figure, save_figure
from steerable.evaluation.points import draw_points_on
from steerable.experiments.report import Report
from steerable.words import met, table

BARS = {"deterministic": (99.0, 1.0), "tenth": (95.0, None), "teleport": (95.0, 1.15)}
"""(success %, steps over the fair oracle's) each kind of row must reach."""


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}%"


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def kind_of_row(row: dict[str, Any]) -> str:
    if row["fraction"] < 1:
        return "tenth"
    return "teleport" if maze_of(row["dataset"]) == "teleport" else "deterministic"


def meets(row: dict[str, Any]) -> bool:
    """Whether ``row`` reaches its bars: success on the tasks (and pairs, tours where measured) and the steps."""
    success, ratio = BARS[kind_of_row(row)]
    ok = row["official"][0] >= success
    if kind_of_row(row) != "tenth":
        ok &= row.get("pairs", 100.0) >= success
        ok &= row["official_ratio"] is not None and row["official_ratio"] <= ratio
        tours = 100.0 if kind_of_row(row) == "deterministic" else 80.0
        ok &= row.get("tours", 100.0) >= tours
    return bool(ok)


def ogbench_markdown(results: dict[str, Any]) -> str:
    """Ours: a row a dataset (and its tenth), against its bars."""
    header = "dataset, data, official tasks, steps × oracle, pairs, × oracle, tours, × oracle, train s, peak MB, bars"
    rows = [
        [
            r["dataset"],
            f"{r['fraction']:.0%}",
            f"{r['official'][0]:.1f} ± {r['official'][1]:.1f}",
            _ratio(r["official_ratio"]),
            _pct(r.get("pairs")),
            _ratio(r.get("pairs_ratio")),
            _pct(r.get("tours")),
            _ratio(r.get("tours_ratio")),
            f"{r['train_seconds']:.1f}",
            f"{r['peak_mb']:.0f}",
            met(meets(r)),
        ]
        for r in results["rows"]
    ]
    return table(header.split(", "), rows)


def paper_variant_markdown(results: dict[str, Any]) -> str:
    """A row a dataset the paper's variant was trained on: its success and steps beside ours, its training."""
    trials = {t["dataset"]: t for t in results["trials"] if "paper" in t}
    if not trials:
        return "(not trained in this reproduction)"
    rows = []
    for name, t in trials.items():
        paper = t["paper"]
        steps = [s for task in paper["tasks"].values() for s in (task["ratio"],) if s is not None]
        rows.append(
            [
                name,
                f"{100 * paper['success']:.0f}%",
                "-" if not steps else f"{min(steps):.2f} to {max(steps):.2f}",
                f"{100 * t['official']['success']:.0f}%",
                f"{paper['train_seconds']:.0f}",
            ]
        )
    header = "dataset; the paper's: official tasks; its steps × oracle (tasks it reached); ours; train s (both)"
    return table(header.split("; "), rows)


def published_markdown(results: dict[str, Any]) -> str:
    """A row a dataset: ours on the official tasks, then each published method's mean ± std."""
    methods = ["GCBC", "GCIVL", "GCIQL", "QRL", "CRL", "HIQL", "ALPS", "SCoTS"]
    ours = {r["dataset"]: r for r in results["rows"] if r["fraction"] == 1}
    rows = []
    for name, published in results["published"].items():
        if name not in ours:
            continue
        cells = []
        for method in methods:
            value = published.get(method)
            cells.append("-" if value is None else f"{value[0]:g}" + ("" if value[1] is None else f" ± {value[1]:g}"))
        rows.append([name, f"**{ours[name]['official'][0]:.1f} ± {ours[name]['official'][1]:.1f}**", *cells])
    return table(["dataset", "ours", *methods], rows)


def _bar(results: dict[str, Any], kind: str) -> str:
    rows = [r for r in results["rows"] if kind_of_row(r) == kind]
    return met(all(map(meets, rows))) if rows else "not measured here"


def draw_ogbench(results: dict[str, Any], figures: Path) -> str:
    """The figures: the first task's path on each maze (navigate's run, else stitch's), a tour on giant, and the
    teleport maze with where the run saw jumps. Gives the report's lines for the last two."""
    drawn = {t["dataset"]: t["drawn"] for t in results["trials"] if "drawn" in t}
    if not drawn:
        return ""
    shown = {}
    for name in drawn:
        maze = maze_of(name)
        if maze not in shown or "navigate" in name:
            shown[maze] = name
    fig = new_figure((11.0, 8.5))
    for k, name in enumerate(shown.values()):
        d = drawn[name]
        ax = fig.add_subplot(2, 2, k + 1)
        draw_points_on(ax, name, coverage=d["coverage"], steered=[d["task"]], title=f"{name}: task 1")
    fig.tight_layout()
    save_figure(fig, figures / "ogbench_paths.png")
    lines = []
    tour = next((n for n in drawn if "giant" in n and "tour" in drawn[n]), None)
    if tour is not None:
        _draw_one(figures / "ogbench_tour.png", tour, drawn[tour], [drawn[tour]["tour"]], f"{tour}: a tour")
        lines.append("![a tour through four goals on giant](figures/ogbench_tour.png)")
    teleport = next((n for n in drawn if "teleport" in n), None)
    if teleport is not None:
        d = drawn[teleport]
        steered = [d["task"], *([d["tour"]] if "tour" in d else [])]
        title = f"{teleport}: the teleporters walked around (x: where the run saw jumps)"
        _draw_one(figures / "ogbench_teleport.png", teleport, d, steered, title, jump_sites=d["jump_sites"])
        lines.append(
            "The teleport maze: shaded, the env's teleporters (drawn from its truth for the reader); x, where the run "
            "saw jumps in its data; its paths walk around them, since one exit is walled in.\n\n"
            "![the teleport maze, teleporters walked around](figures/ogbench_teleport.png)"
        )
    return "\n\n".join(lines)


def _draw_one(out: Path, name: str, drawn: dict[str, Any], steered: list[Any], title: str, **marks: Any) -> None:
    """One maze's figure: the run's coverage and ``steered`` paths over it (``marks``: `draw_points_on`'s)."""
    fig = new_figure((7.0, 5.6))
    draw_points_on(fig.add_subplot(), name, coverage=drawn["coverage"], steered=steered, title=title, **marks)
    fig.tight_layout()
    save_figure(fig, out)


def fill_ogbench(results: dict[str, Any], figures: Path, **_: Any) -> dict[str, Any]:
    """The template's values: the tables, the bars met, what was learned, and the figures (drawn)."""
    first = results["trials"][0]["summary"]
    reversible = [t["summary"]["reversible"] for t in results["trials"]]
    budget = results["budget"]
    cost = all(r["train_seconds"] <= 120 and r["peak_mb"] <= 4096 for r in results["rows"])
    return {
        "num_datasets": len(budget["datasets"]),
        "share": "" if budget["data_share"] >= 1 else f", {budget['data_share']:.0%} of their episodes (--quick)",
        "step": " x ".join(f"{s:.3f}" for s in first["step_length"]),
        "bin_size": 0.5,
        "reversible": f"{min(reversible):.0%} to {max(reversible):.0%}",
        "table": ogbench_markdown(results),
        "bar_deterministic": _bar(results, "deterministic"),
        "bar_tenth": _bar(results, "tenth"),
        "bar_teleport": _bar(results, "teleport"),
        "bar_cost": met(cost),
        "published": published_markdown(results),
        "paper_table": paper_variant_markdown(results),
        "source": results["published_source"],
        "planners": "; ".join(f"{k}: {v['title']}, read from {v['read_from']}" for k, v in results["planners"].items()),
        "figures": draw_ogbench(results, figures),
    }


OGBENCH_REPORT = Report("ogbench", fill_ogbench)
"""`steerable reproduce ogbench`'s report (``OGBENCH_REPORT.write(results, out, command=...)``)."""
