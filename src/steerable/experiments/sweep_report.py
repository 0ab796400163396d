"""report.md and the figure of a sweep, from its results (plain data)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from steerable.evaluation.drawing import save_figure
from steerable.experiments.report import render, write_report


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
    shown = [Path(name).stem for name in sets]
    head = "| " + " | ".join(keys) + " | seeds | success | " + "".join(f"on {n} | " for n in shown)
    head += "steps/optimal (successful) |"
    rule = "|" + "---|" * (len(keys) + 3 + len(sets))
    if timings:
        head, rule = head + " training time (s) |", rule + "---|"
    rows = [head, rule]
    for row in results["summary"]:
        line = (
            "| "
            + " | ".join(f"`{row['setting'][k]}`" for k in keys)
            + f" | {len(row['seeds'])} | {_cell(row['success_rate'], '.1%')} | "
            + "".join(f"{_cell(row['sets'][name], '.1%')} | " for name in sets)
            + f"{_cell(row['mean_optimal_ratio'], '.3f')} |"
        )
        if timings:
            line += f" {_cell(row['train_seconds'], '.0f')} |"
        rows.append(line)
    return "\n".join(rows)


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


def sweep_report_markdown(results: dict[str, Any], *, command: str, figure: Path | None) -> str:
    spec, backend, resumed = results["spec"], results["backend"], results["resumed_trials"]
    return render(
        "sweep",
        results,
        command=command,
        on_map=_on_map(spec),
        num_settings=len(results["summary"]),
        num_seeds=len(spec["seeds"]),
        trials=len(results["trials"]),
        address=", at " + backend["address"] if backend["address"] else "",
        cpus=results["machine"].get("cpus", "?"),
        resumed=f", {resumed} trial(s) read back from an earlier run" if resumed else "",
        scenarios=", ".join(f"`{s}`" for s in spec["scenarios"]),
        table=sweep_markdown(results),
        figure=f"\n\n![the sweep against {varied_keys(results)[0]}]({figure.name})" if figure is not None else "",
    )


def write_sweep_report(results: dict[str, Any], out_dir: str | Path, *, command: str) -> Path:
    """Write results.json, the figure (when one setting varies) and report.md into ``out_dir``."""
    results = {**results, "command": command}

    def markdown(figures: Path) -> str:
        figure = draw_sweep_figure(results, figures.parent / "sweep.png")  # beside the report, not in figures/
        return sweep_report_markdown(results, command=command, figure=figure)

    return write_report(out_dir, results, markdown)
