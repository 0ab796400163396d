"""The Moving AI reproduction's report: per family the share of optimal queries with 8 moves and with 4, the
illegal moves, and the time per query beside pyastar2d; a figure of steered paths on three maps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from steerable.experiments.figures import draw_benchmark_paths
from steerable.experiments.movingai import FAMILIES, VARIANTS
from steerable.experiments.report import Report
from steerable.words import met, table

BAR = 0.999
"""The issue's bar: at least 99.9% of queries optimal, no illegal move."""


def summed(files: list[dict[str, Any]]) -> dict[str, Any]:
    """Over ``files``: maps, queries, and of each run the optimal share, illegal moves, ms a query and the moves
    of free cells its model has and gets wrong; pyastar2d's ms a query (None where it was not timed)."""
    queries = sum(f["queries"] for f in files)

    def ms_per_query(seconds: list[float]) -> float:
        return 1000 * sum(s * f["queries"] for s, f in zip(seconds, files, strict=True)) / queries

    row: dict[str, Any] = {"maps": len(files), "queries": queries}
    for key in VARIANTS:
        errors = [f[key]["model_errors"] for f in files]
        row[f"optimal_{key}"] = sum(f[key]["optimal"] for f in files) / queries
        row[f"illegal_{key}"] = sum(f[key]["illegal_moves"] for f in files)
        row[f"ms_{key}"] = ms_per_query([f[key]["seconds_per_query"] for f in files])
        row[f"wrong_{key}"] = sum(e["wall_moves_wrong"] + e["open_moves_wrong"] for e in errors)
        row[f"closed_wrongly_{key}"] = sum(e["open_moves_wrong"] for e in errors)
        row[f"moves_{key}"] = sum(e["wall_moves"] + e["open_moves"] for e in errors)
    for name in ("pyastar2d", "pyastar2d_diagonal"):
        timed = [f[f"{name}_seconds_per_query"] for f in files]
        row[f"ms_{name}"] = None if None in timed else ms_per_query(timed)
    return row


def family_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Per family (in `FAMILIES` order, those present): its files `summed`."""
    grouped = {family: [f for f in results["files"] if f["family"] == family] for family in FAMILIES}
    return [{"family": family, **summed(files)} for family, files in grouped.items() if files]


def movingai_markdown(results: dict[str, Any]) -> str:
    """The family table."""
    header = (
        "family; maps; queries; 8 moves: optimal; 4 moves: optimal; 8 moves, Bellman error alone (ablation): "
        "optimal; illegal moves; ms a query, 8 / 4 moves (evaluate, yardstick included); pyastar2d ms a query, 8 / 4 "
        "moves"
    )
    rows = []
    for r in family_rows(results):
        pyastar = " / ".join(
            "-" if r[f"ms_{name}"] is None else f"{r[f'ms_{name}']:.2f}" for name in ("pyastar2d_diagonal", "pyastar2d")
        )
        optimal = [f"{r[f'optimal_{key}']:.1%}" for key in VARIANTS]
        illegal = sum(r[f"illegal_{key}"] for key in VARIANTS)
        ms = f"{r['ms_moves_8']:.1f} / {r['ms_moves_4']:.1f}"
        rows.append([r["family"], r["maps"], r["queries"], *optimal, illegal, ms, pyastar])
    return table(header.split("; "), rows)


def model_errors_markdown(results: dict[str, Any]) -> str:
    """Per family, the moves (from free cells) each 8-move model gets wrong, and of those the open moves it
    believes blocked (those lengthen paths; a wall it believes open costs a bump, and the agent learns it)."""
    blocked = "of them open moves believed blocked"
    keys = ("moves_moves_8", "wrong_moves_8", "closed_wrongly_moves_8", "wrong_moves_8_bellman")
    return table(
        ["family", "moves of free cells", "wrong: ours", blocked, "wrong: Bellman error alone", blocked],
        (
            [r["family"], *(f"{r[key]:,}" for key in (*keys, "closed_wrongly_moves_8_bellman"))]
            for r in family_rows(results)
        ),
    )


def overall(results: dict[str, Any]) -> dict[str, Any]:
    """All queries together (`summed`), and whether the bar holds."""
    out = summed(results["files"])
    out["bar_met"] = all(out[f"optimal_{k}"] >= BAR and out[f"illegal_{k}"] == 0 for k in ("moves_8", "moves_4"))
    return out


def _fill(results: dict[str, Any], figures: Path, *, maps_dir: Path, **_: Any) -> dict[str, Any]:
    """Draws the figure (its maps from ``maps_dir``); the movingai template's values."""
    shown = [(f["map"], f["moves_8"]["paths"]) for f in results["files"]]  # 8 moves, the files' longest queries
    figure = draw_benchmark_paths(maps_dir, shown, figures / "movingai_paths.png")
    total = overall(results)
    return {
        "num_files": len(results["files"]),
        "table": movingai_markdown(results),
        "total": total,
        "illegal": total["illegal_moves_8"] + total["illegal_moves_4"],
        "bar": met(total["bar_met"]),
        "model_errors": model_errors_markdown(results),
        "figure": "\n\n![steered paths, 8 moves](figures/movingai_paths.png)" if figure is not None else "",
    }


MOVINGAI_REPORT = Report("movingai", _fill)
"""The Moving AI reproduction's report (``write`` takes the benchmark's ``maps_dir``, for the figure)."""
