"""report.md and the figure of a sweep, from its results (plain data)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from steerable.evaluation.drawing import save_figure
from steerable.experiments.report import Report
from steerable.words import table


def _cell(stat: dict[str, Any], spec: str) -> str:
    if stat["mean"] is None:
        return "-"
    if stat["ci95"] is None:
        return format(stat["mean"], spec)
    return f"{format(stat['mean'], spec)} ± {format(stat['ci95'], spec)}"


def _on_map(spec: dict[str, Any]) -> str:
    if not spec["map"]:
        return ""
    from steerable.maps.grid_map import GridMap

    return f" on a {GridMap.from_rows(spec['map']).describe()}"


def varied_keys(results: dict[str, Any]) -> list[str]:
    """The grid's settings that take more than one value."""
    return [k for k, values in sorted(results["spec"]["grid"].items()) if len(values) > 1]


def sweep_markdown(results: dict[str, Any], *, timings: bool = True) -> str:
    """One row per setting: mean ± 95% interval over seeds of success, steps/optimal, training time."""
    keys = sorted(results["spec"]["grid"])
    sets = list(results["summary"][0]["sets"]) if results["summary"] else []
    header = [*keys, "seeds", "success", *(f"on {Path(name).stem}" for name in sets), "steps/optimal (successful)"]
    rows = [
        [f"`{row['setting'][k]}`" for k in keys]
        + [len(row["seeds"]), _cell(row["success_rate"], ".1%"), *(_cell(row["sets"][name], ".1%") for name in sets)]
        + [_cell(row["mean_optimal_ratio"], ".3f")]
        + [_cell(row["train_seconds"], ".0f")] * timings
        for row in results["summary"]
    ]
    return table(header + ["training time (s)"] * timings, rows)


def draw_sweep_figure(results: dict[str, Any], out: Path) -> Path | None:
    """Success and steps/optimal against the one setting that varies (None when not exactly one does)."""
    varied = varied_keys(results)
    if len(varied) != 1:
        return None
    key = varied[0]
    rows = results["summary"]
    labels = [str(r["setting"][key]) for r in rows]
    fig = Figure(figsize=(8, 3.2))
    axes = fig.subplots(1, 2)
    for ax, metric, title in (
        (axes[0], "success_rate", "success"),
        (axes[1], "mean_optimal_ratio", "steps/optimal (successful)"),
    ):
        means = [r[metric]["mean"] if r[metric]["mean"] is not None else float("nan") for r in rows]
        errors = [r[metric]["ci95"] or 0.0 for r in rows]
        ax.errorbar(range(len(rows)), means, yerr=errors, fmt="o-", capsize=4)
        ax.set_xticks(range(len(rows)), labels, fontsize=8)
        ax.set_xlabel(key)
        ax.set_title(f"{title}, mean and 95% interval over seeds", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, out)


def _fill(results: dict[str, Any], figures: Path, **_: Any) -> dict[str, Any]:
    """Draws the figure beside the report (not in ``figures``), when one setting varies; the sweep template's
    values."""
    figure = draw_sweep_figure(results, figures.parent / "sweep.png")
    spec, backend, resumed = results["spec"], results["backend"], results["resumed_trials"]
    return {
        "on_map": _on_map(spec),
        "num_settings": len(results["summary"]),
        "num_seeds": len(spec["seeds"]),
        "trials": len(results["trials"]),
        "address": ", at " + backend["address"] if backend["address"] else "",
        "resumed": f", {resumed} trial(s) read back from an earlier run" if resumed else "",
        "scenarios": ", ".join(f"`{s}`" for s in spec["scenarios"]),
        "table": sweep_markdown(results),
        "figure": f"\n\n![the sweep against {varied_keys(results)[0]}]({figure.name})" if figure is not None else "",
    }


SWEEP_REPORT = Report("sweep", _fill)
"""A sweep's report; its results.json holds the command that ran it (``results["command"]``)."""
