"""report.md and the figure of a sweep, from its results (plain data)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from steerable.evaluation.drawing import save_figure
from steerable.files import write_json_atomic, write_text_atomic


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
    spec, backend = results["spec"], results["backend"]
    trials = len(results["trials"])
    lines = [
        "# Sweep",
        "",
        f"`{command}`: task `{spec['task']}`{_on_map(spec)}, {len(results['summary'])} "
        f"setting(s) x {len(spec['seeds'])} seed(s) = {trials} trials on the `{backend['backend']}` backend "
        f"({backend['workers']} workers{', at ' + backend['address'] if backend['address'] else ''}), "
        f"{results['wall_seconds']:.0f} s on {results['machine'].get('cpus', '?')} CPU cores"
        + (f", {results['resumed_trials']} trial(s) read back from an earlier run" if results["resumed_trials"] else "")
        + ".",
        "",
        f"Base settings: `{spec['base']}` over the task's defaults. Steered on: "
        f"{', '.join(f'`{s}`' for s in spec['scenarios'])}. Success is the mean over these sets, and steps/optimal "
        "the mean over them for a trial that succeeded somewhere in each ('-' when a setting never did). Each cell: "
        "mean ± the half-width of the 95% confidence interval over seeds (Student's t).",
        "",
        sweep_markdown(results),
        "",
    ]
    if figure is not None:
        lines += [f"![the sweep against {varied_keys(results)[0]}]({figure.name})", ""]
    return "\n".join(lines)


def write_sweep_report(results: dict[str, Any], out_dir: str | Path, *, command: str) -> Path:
    """Write results.json, the figure (when one setting varies) and report.md into ``out_dir``."""
    out_dir = Path(out_dir)
    results = {**results, "command": command}
    figure = draw_sweep_figure(results, out_dir / "sweep.png")
    write_json_atomic(out_dir / "results.json", results, indent=None)
    return write_text_atomic(out_dir / "report.md", sweep_report_markdown(results, command=command, figure=figure))
