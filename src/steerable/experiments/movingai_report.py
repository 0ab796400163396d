"""The Moving AI reproduction's report: per family the share of optimal queries with 8 moves and with 4, the
illegal moves, and the time per query beside pyastar2d; a figure of steered paths on three maps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from steerable.envs.maps import GridMap
from steerable.experiments.figures import save_figure
from steerable.experiments.movingai import FAMILIES
from steerable.files import write_json_atomic, write_text_atomic

BAR = 0.999
"""The issue's bar: at least 99.9% of queries optimal, no illegal move."""


def family_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Per family (in `FAMILIES` order, those present): maps, queries, optimal shares, illegal moves, ms a query."""
    rows = []
    for family in FAMILIES:
        files = [f for f in results["files"] if f["family"] == family]
        if not files:
            continue
        queries = sum(f["queries"] for f in files)
        row: dict[str, Any] = {"family": family, "maps": len(files), "queries": queries}
        for moves in (8, 4):
            key = f"moves_{moves}"
            row[f"optimal_{moves}"] = sum(f[key]["optimal"] for f in files) / queries
            row[f"illegal_{moves}"] = sum(f[key]["illegal_moves"] for f in files)
            row[f"ms_{moves}"] = 1000 * sum(f[key]["seconds_per_query"] * f["queries"] for f in files) / queries
        pyastar = [f["pyastar2d_seconds_per_query"] for f in files]
        row["ms_pyastar2d"] = (
            None
            if None in pyastar
            else 1000 * sum(p * f["queries"] for p, f in zip(pyastar, files, strict=True)) / queries
        )
        rows.append(row)
    return rows


def movingai_markdown(results: dict[str, Any]) -> str:
    """The family table."""
    lines = [
        "| family | maps | queries | 8 moves: optimal | 4 moves: optimal | illegal moves | ms a query, 8 / 4 moves "
        "(evaluate, yardstick included) | pyastar2d ms a query (4 moves) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in family_rows(results):
        pyastar = "-" if r["ms_pyastar2d"] is None else f"{r['ms_pyastar2d']:.2f}"
        lines.append(
            f"| {r['family']} | {r['maps']} | {r['queries']} | {r['optimal_8']:.1%} | {r['optimal_4']:.1%} | "
            f"{r['illegal_8'] + r['illegal_4']} | {r['ms_8']:.1f} / {r['ms_4']:.1f} | {pyastar} |"
        )
    return "\n".join(lines)


def overall(results: dict[str, Any]) -> dict[str, Any]:
    """All queries together: optimal shares, illegal moves, and whether the bar holds."""
    files = results["files"]
    queries = sum(f["queries"] for f in files)
    out: dict[str, Any] = {"queries": queries}
    for moves in (8, 4):
        out[f"optimal_{moves}"] = sum(f[f"moves_{moves}"]["optimal"] for f in files) / queries
        out[f"illegal_{moves}"] = sum(f[f"moves_{moves}"]["illegal_moves"] for f in files)
    out["bar_met"] = all(out[f"optimal_{m}"] >= BAR and out[f"illegal_{m}"] == 0 for m in (8, 4))
    return out


def draw_movingai_paths(results: dict[str, Any], maps_dir: Path, out: Path) -> Path | None:
    """Steered paths (8 moves, the files' last queries: their longest) on the figure maps."""
    shown = [f for f in results["files"] if f["moves_8"]["paths"]]
    if not shown:
        return None
    fig = Figure(figsize=(4 * len(shown), 4.3))
    for ax, entry in zip(fig.subplots(1, len(shown), squeeze=False)[0], shown, strict=True):
        grid_map = GridMap.from_file(maps_dir / f"{entry['map']}.map")
        ax.imshow(grid_map.wall_mask, cmap="Greys", interpolation="nearest")
        for path in entry["moves_8"]["paths"]:
            xs, ys = zip(*path, strict=True)
            ax.plot(xs, ys, linewidth=1.2)
            ax.plot([xs[0]], [ys[0]], "o", markersize=3, color="green")
            ax.plot([xs[-1]], [ys[-1]], "s", markersize=3, color="red")
        ax.set_title(f"{entry['map']} ({entry['size'][0]} x {entry['size'][1]})", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    return save_figure(fig, out)


def write_movingai_report(results: dict[str, Any], out_dir: str | Path, *, command: str, maps_dir: Path) -> Path:
    """Write results.json, the figure and report.md into ``out_dir``; returns the report's path."""
    out_dir = Path(out_dir)
    write_json_atomic(out_dir / "results.json", results, indent=None)
    figure = draw_movingai_paths(results, maps_dir, out_dir / "figures" / "movingai_paths.png")
    total = overall(results)
    budget = results["budget"]
    lines = [
        "# Reproduction: the Moving AI benchmark",
        "",
        f"Command: `{command}`. Two `train maps` runs ({budget['episodes']} generated maps of 7-12 cells a side "
        "each, seed 0; one with 4 moves, one with the benchmark's 8), never shown a benchmark map, steer up to "
        f"{budget['queries']} queries of each of the {len(results['files'])} scenario files (spread over each "
        "file, its longest bucket included) by A* over the move model they learned. Optimal: the cost equals "
        "the file's length to its tolerance (8 moves) or BFS's (4 moves). Wall time "
        f"{results['wall_seconds']:.0f} s on {results['machine'].get('cpus', '?')} CPU cores.",
        "",
        movingai_markdown(results),
        "",
        f"All {total['queries']} queries: {total['optimal_8']:.1%} optimal with 8 moves, {total['optimal_4']:.1%} "
        f"with 4; {total['illegal_8'] + total['illegal_4']} illegal moves. The bar (99.9% optimal, no illegal "
        f"move) is {'met' if total['bar_met'] else 'NOT met'}.",
        "",
        "The time per query is `steerable evaluate --scen`'s (the oracle's walk under the same protocol "
        "included, and the learned model's one pass over each map spread over the queries); pyastar2d plans 4 "
        "moves (its 8 cut corners).",
        "",
    ]
    if figure is not None:
        lines += ["![steered paths, 8 moves](figures/movingai_paths.png)", ""]
    return write_text_atomic(out_dir / "report.md", "\n".join(lines))
